#include "dem/particle_state.h"

#include <stdexcept>
#include <string>

namespace granflow::dem
{
void ParticleState::add_particle(std::int64_t particle_id, const Vec3 &x, double particle_radius,
                                 double particle_mass, unsigned int species_id, bool is_fixed)
{
  if (!(particle_radius > 0.0) || !(particle_mass > 0.0))
    throw std::invalid_argument("granflow::dem: particle " + std::to_string(particle_id) +
                                " needs a positive radius and mass");
  if (species_id > 0xffffu)
    throw std::invalid_argument("granflow::dem: species id out of range");
  position.push_back(x);
  velocity.push_back({});
  angular_velocity.push_back({});
  force.push_back({});
  torque.push_back({});
  radius.push_back(particle_radius);
  mass.push_back(particle_mass);
  inverse_mass.push_back(is_fixed ? 0.0 : 1.0 / particle_mass);
  inverse_inertia.push_back(
    is_fixed ? 0.0 : 1.0 / (0.4 * particle_mass * particle_radius * particle_radius));
  species.push_back(static_cast<std::uint16_t>(species_id));
  fixed.push_back(is_fixed ? 1 : 0);
  id.push_back(particle_id);
}

std::size_t ParticleState::n_free() const
{
  std::size_t n = 0;
  for (auto f : fixed)
    n += (f == 0);
  return n;
}

void ParticleState::truncate(std::size_t n)
{
  if (n > size())
    throw std::logic_error("granflow::dem: truncate beyond the particle count");
  position.resize(n);
  velocity.resize(n);
  angular_velocity.resize(n);
  force.resize(n);
  torque.resize(n);
  radius.resize(n);
  mass.resize(n);
  inverse_mass.resize(n);
  inverse_inertia.resize(n);
  species.resize(n);
  fixed.resize(n);
  id.resize(n);
}

void ParticleState::append_copy(std::size_t i)
{
  // Copies first: push_back may reallocate the vector that holds the source.
  const Vec3 x = position[i], v = velocity[i], w = angular_velocity[i];
  position.push_back(x);
  velocity.push_back(v);
  angular_velocity.push_back(w);
  force.push_back({});
  torque.push_back({});
  radius.push_back(radius[i]);
  mass.push_back(mass[i]);
  inverse_mass.push_back(inverse_mass[i]);
  inverse_inertia.push_back(inverse_inertia[i]);
  species.push_back(species[i]);
  fixed.push_back(fixed[i]);
  id.push_back(id[i]);
}

namespace
{
template <typename T>
void apply_permutation(std::vector<T> &a, const std::vector<std::uint32_t> &new_to_old,
                       std::vector<T> &scratch)
{
  scratch.resize(a.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    scratch[i] = a[new_to_old[i]];
  a.swap(scratch);
}
} // namespace

void ParticleState::permute(const std::vector<std::uint32_t> &new_to_old)
{
  std::vector<Vec3> s3;
  apply_permutation(position, new_to_old, s3);
  apply_permutation(velocity, new_to_old, s3);
  apply_permutation(angular_velocity, new_to_old, s3);
  apply_permutation(force, new_to_old, s3);
  apply_permutation(torque, new_to_old, s3);
  std::vector<double> sd;
  apply_permutation(radius, new_to_old, sd);
  apply_permutation(mass, new_to_old, sd);
  apply_permutation(inverse_mass, new_to_old, sd);
  apply_permutation(inverse_inertia, new_to_old, sd);
  std::vector<std::uint16_t> s16;
  apply_permutation(species, new_to_old, s16);
  std::vector<std::uint8_t> s8;
  apply_permutation(fixed, new_to_old, s8);
  std::vector<std::int64_t> s64;
  apply_permutation(id, new_to_old, s64);
}
} // namespace granflow::dem

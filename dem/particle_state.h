// Particle state of the discrete particle method (DPM), structure of arrays.
//
// Every per-particle quantity lives in its own contiguous std::vector; vector
// quantities are stored as arrays of Vec3 so that one neighbour's position is
// one 24-byte load (the contact loop reads x, v, omega of a neighbour together).
//
// Index space: particles [0, size()) in whatever order the contact detection
// last chose (it sorts them spatially at every neighbour-list rebuild). The
// persistent identity of a particle is `id`, never its index. That is the
// contract with a future MPI layer: a deal.II Particles::ParticleHandler owns
// the particles (and ghosts) between rebuilds; at each rebuild its locally
// owned particles, followed by its ghosts, are copied into these arrays with
// their ids, and the contact history is re-attached by id pairs
// (NeighbourList::rebuild does exactly that already for the re-sorting).
#ifndef GRANFLOW_DEM_PARTICLE_STATE_H
#define GRANFLOW_DEM_PARTICLE_STATE_H

#include "dem/vec3.h"

#include <cstdint>
#include <vector>

namespace granflow::dem
{
struct ParticleState
{
  std::vector<Vec3> position;
  std::vector<Vec3> velocity;
  std::vector<Vec3> angular_velocity;
  std::vector<Vec3> force;
  std::vector<Vec3> torque;
  std::vector<double> radius;
  std::vector<double> mass;
  /// 1/m for integrated particles, 0 for fixed ones (infinitely heavy).
  std::vector<double> inverse_mass;
  /// 1/I with I = 2/5 m r^2 (solid sphere), 0 for fixed particles.
  std::vector<double> inverse_inertia;
  std::vector<std::uint16_t> species;
  std::vector<std::uint8_t> fixed;
  std::vector<std::int64_t> id;

  std::size_t size() const { return position.size(); }

  /// Appends one particle at rest. Fixed particles keep their mass (it enters
  /// only the pair constants through the species table) but are never moved
  /// by forces: their inverse mass and inverse inertia are zero. A fixed
  /// particle given a velocity moves with it (prescribed motion).
  void add_particle(std::int64_t particle_id, const Vec3 &x, double particle_radius,
                    double particle_mass, unsigned int species_id, bool is_fixed);

  std::size_t n_free() const;

  /// Keeps the first n particles.
  void truncate(std::size_t n);
  /// Appends a copy of particle i (same id: a ghost image of it).
  void append_copy(std::size_t i);

  /// Applies `new_to_old` (new index -> old index) to every per-particle array.
  void permute(const std::vector<std::uint32_t> &new_to_old);
};
} // namespace granflow::dem

#endif

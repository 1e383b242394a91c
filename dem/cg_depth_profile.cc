#include "dem/cg_depth_profile.h"

#include "dem/dem_system.h"

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace granflow::dem::cg
{
namespace
{
constexpr double pi = 3.14159265358979323846;

Grid make_grid(const DemSystem &system, const DepthProfileOptions &o)
{
  double z_hi = o.z_hi;
  if (std::isnan(z_hi))
    {
      const ParticleState &p = system.particles();
      double z_top = -std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < system.n_owned(); ++i)
        if (!p.fixed[i])
          z_top = std::max(z_top, p.position[i].z);
      z_top = system.global_max(z_top);
      if (!std::isfinite(z_top))
        throw std::invalid_argument("coarse graining: no flowing particles to profile");
      z_hi = std::ceil(z_top + 3.0);
    }
  return depth_profile_grid(system.domain(), o.z_lo, z_hi, o.dz);
}
} // namespace

DepthProfile::DepthProfile(const DemSystem &system, const DepthProfileOptions &o)
  : options_(o), cg_(make_grid(system, o), system.domain(), o.kernel, o.width), average_(cg_)
{
  if (o.interval == 0)
    throw std::invalid_argument("coarse graining: the snapshot interval must be positive");
  // Mean diameter and material density of the flowing particles (for I).
  const ParticleState &p = system.particles();
  double sums[2] = {0.0, 0.0}; // count, sum of diameters
  double mass = 0.0, volume = 0.0;
  for (std::size_t i = 0; i < system.n_owned(); ++i)
    if (!p.fixed[i])
      {
        sums[0] += 1.0;
        sums[1] += 2.0 * p.radius[i];
        mass += p.mass[i];
        volume += 4.0 / 3.0 * pi * std::pow(p.radius[i], 3);
      }
  double mv[2] = {mass, volume};
  system.global_sum(sums, 2);
  system.global_sum(mv, 2);
  if (sums[0] > 0.0)
    {
      diameter_ = sums[1] / sums[0];
      density_ = mv[0] / mv[1];
    }
}

bool DepthProfile::due(std::uint64_t step) const
{
  return step >= options_.start_step && step % options_.interval == 0;
}

void DepthProfile::observe(const DemSystem &system)
{
  if (due(system.steps_done()))
    average_.add(system);
}

void DepthProfile::write_csv(std::ostream &out) const
{
  const Grid &grid = cg_.grid();
  const Fields f = average_.mean();
  std::ostringstream base;
  cg::write_csv(base, grid, f);
  const std::size_t n = grid.size();
  std::vector<double> u(n), z(n);
  for (std::size_t k = 0; k < n; ++k)
    {
      u[k] = point_values(f, k).velocity.x;
      z[k] = grid.point(k).z;
    }
  std::istringstream lines(base.str());
  std::string line;
  std::getline(lines, line);
  out << line << ",gdot,I,mu\n" << std::setprecision(10);
  for (std::size_t k = 0; k < n && std::getline(lines, line); ++k)
    {
      const std::size_t a = k > 0 ? k - 1 : k, b = k + 1 < n ? k + 1 : k;
      const double gdot = b > a ? std::fabs(u[b] - u[a]) / (z[b] - z[a]) : 0.0;
      const PointValues v = point_values(f, k);
      const double I = gdot * diameter_ / std::sqrt(v.pressure / density_);
      const double mu = v.shear_stress / v.pressure;
      out << line << ',' << gdot << ',' << I << ',' << mu << '\n';
    }
}
} // namespace granflow::dem::cg

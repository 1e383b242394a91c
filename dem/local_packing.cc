#include "dem/local_packing.h"

#include "dem/power_voronoi.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granflow::dem
{
LocalPacking local_packing(const std::vector<Vec3> &centres, const std::vector<double> &radii,
                           const Domain &domain, std::size_t self, double self_volume,
                           double margin, double slab_half_width,
                           const std::function<bool(std::size_t)> &counts_as_bulk)
{
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  const double pi = 3.14159265358979323846;
  double r_max = 0.0;
  for (double r : radii)
    r_max = std::max(r_max, r);
  const double zp = centres[self].z;
  const double half = radii[self] + margin;
  std::vector<Vec3> c;
  std::vector<double> r;
  std::vector<std::size_t> queries;
  std::vector<double> bulk_volume;
  std::size_t me = 0;
  for (std::size_t i = 0; i < centres.size(); ++i)
    {
      const Vec3 &x = centres[i];
      if (std::fabs(x.z - zp) >= half)
        continue;
      if (i == self)
        {
          me = c.size();
          queries.push_back(me);
        }
      else if (std::fabs(x.z - zp) < slab_half_width && counts_as_bulk(i))
        {
          queries.push_back(c.size());
          bulk_volume.push_back(4.0 / 3.0 * pi * radii[i] * radii[i] * radii[i]);
        }
      c.push_back(x);
      r.push_back(radii[i]);
    }
  const std::vector<double> vol =
    periodic_power_cell_volumes(c, r, domain, queries, margin + 2.0 * r_max);
  LocalPacking out{nan, nan};
  double v_sum = 0.0, cell_sum = 0.0;
  std::size_t b = 0;
  for (std::size_t q = 0; q < queries.size(); ++q)
    {
      if (queries[q] == me)
        {
          if (std::isfinite(vol[q]) && vol[q] > 0.0)
            out.phi_p = self_volume / vol[q];
          continue;
        }
      if (std::isfinite(vol[q]) && vol[q] > 0.0)
        {
          v_sum += bulk_volume[b];
          cell_sum += vol[q];
        }
      ++b;
    }
  if (cell_sum > 0.0)
    out.phi_bulk = v_sum / cell_sum;
  return out;
}
} // namespace granflow::dem

#include "dem/coarse_graining.h"

#include "dem/dem_system.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <stdexcept>

namespace granflow::dem::cg
{
namespace
{
constexpr double pi = 3.14159265358979323846;

} // namespace

KernelType parse_kernel_type(const std::string &name)
{
  if (name == "heaviside")
    return KernelType::heaviside;
  if (name == "gaussian")
    return KernelType::gaussian;
  if (name == "lucy")
    return KernelType::lucy;
  throw std::invalid_argument("unknown coarse-graining kernel '" + name +
                              "' (expected heaviside, gaussian or lucy)");
}

std::string to_string(KernelType type)
{
  switch (type)
    {
      case KernelType::heaviside:
        return "heaviside";
      case KernelType::gaussian:
        return "gaussian";
      case KernelType::lucy:
        return "lucy";
    }
  return "?";
}

Kernel::Kernel(KernelType type, double width, unsigned int dim, double gaussian_cutoff)
  : type_(type), width_(width), dim_(dim)
{
  if (!(width > 0.0))
    throw std::invalid_argument("coarse-graining width must be positive");
  if (dim < 1 || dim > 3)
    throw std::invalid_argument("coarse-graining kernel dimension must be 1, 2 or 3");
  const double w = width;
  switch (type)
    {
      case KernelType::heaviside:
        cutoff_ = w;
        norm_ = dim == 1 ? 1.0 / (2.0 * w) : dim == 2 ? 1.0 / (pi * w * w)
                                                      : 3.0 / (4.0 * pi * w * w * w);
        break;
      case KernelType::gaussian:
        {
          if (!(gaussian_cutoff > 0.0))
            throw std::invalid_argument("Gaussian cut-off must be positive");
          cutoff_ = gaussian_cutoff * w;
          const double a = cutoff_ / (std::sqrt(2.0) * w);
          double z;
          if (dim == 1)
            z = std::sqrt(2.0 * pi) * w * std::erf(a);
          else if (dim == 2)
            z = 2.0 * pi * w * w * (1.0 - std::exp(-a * a));
          else
            z = std::pow(2.0 * pi, 1.5) * w * w * w *
                (std::erf(a) - 2.0 / std::sqrt(pi) * a * std::exp(-a * a));
          norm_ = 1.0 / z;
          break;
        }
      case KernelType::lucy:
        {
          cutoff_ = 2.0 * w;
          const double c = cutoff_;
          norm_ = dim == 1 ? 5.0 / (4.0 * c) : dim == 2 ? 5.0 / (pi * c * c)
                                                        : 105.0 / (16.0 * pi * c * c * c);
          break;
        }
    }
}

double Kernel::radial(double r) const
{
  switch (type_)
    {
      case KernelType::heaviside:
        return norm_;
      case KernelType::gaussian:
        return norm_ * std::exp(-r * r / (2.0 * width_ * width_));
      case KernelType::lucy:
        {
          const double q = r / cutoff_;
          const double q2 = q * q;
          return norm_ * (1.0 + q2 * (-6.0 + q * (8.0 - 3.0 * q)));
        }
    }
  return 0.0;
}

double Kernel::value(double r2) const
{
  if (r2 > cutoff_ * cutoff_)
    return 0.0;
  if (type_ == KernelType::gaussian)
    return norm_ * std::exp(-r2 / (2.0 * width_ * width_));
  return radial(std::sqrt(r2));
}

double Kernel::line_integral(const double *a, const double *b) const
{
  double aa = 0.0, ab = 0.0, bb = 0.0;
  for (unsigned int d = 0; d < dim_; ++d)
    {
      aa += a[d] * a[d];
      ab += a[d] * b[d];
      bb += b[d] * b[d];
    }
  const double c2 = cutoff_ * cutoff_;
  // Segment shorter than 1e-12 c in the resolved coordinates (e.g. a
  // horizontal branch in a depth profile): W is constant along it.
  if (bb <= 1e-24 * c2)
    return value(aa);
  const double s_star = -ab / bb;
  double d2 = 0.0; // squared closest approach of the line, computed directly
  for (unsigned int d = 0; d < dim_; ++d)
    {
      const double e = a[d] + s_star * b[d];
      d2 += e * e;
    }
  if (d2 >= c2)
    return 0.0;
  const double half = std::sqrt((c2 - d2) / bb);
  const double s0 = std::max(0.0, s_star - half), s1 = std::min(1.0, s_star + half);
  if (s1 <= s0)
    return 0.0;
  switch (type_)
    {
      case KernelType::heaviside:
        return norm_ * (s1 - s0);
      case KernelType::gaussian:
        {
          const double k = std::sqrt(bb / (2.0 * width_ * width_));
          return norm_ * std::exp(-d2 / (2.0 * width_ * width_)) * std::sqrt(pi) / (2.0 * k) *
                 (std::erf(k * (s1 - s_star)) - std::erf(k * (s0 - s_star)));
        }
      case KernelType::lucy:
        {
          // With t = s - s*, r^2 = d2 + bb t^2: the r^2 and r^4 terms are
          // polynomials in t, and int r^3 dt = G(sqrt(bb) t)/sqrt(bb) with
          // G(u) = u (2u^2 + 5 d2) sqrt(u^2 + d2)/8 + 3 d2^2/8 asinh(u/d).
          const double t0 = s0 - s_star, t1 = s1 - s_star;
          const double c = cutoff_, rb = std::sqrt(bb), d = std::sqrt(d2);
          const auto p3 = [](double t) { return t * t * t; };
          const auto p5 = [](double t) { return t * t * t * t * t; };
          const double i0 = t1 - t0;
          const double i2 = d2 * i0 + bb * (p3(t1) - p3(t0)) / 3.0;
          const double i4 =
            d2 * d2 * i0 + 2.0 * d2 * bb * (p3(t1) - p3(t0)) / 3.0 + bb * bb * (p5(t1) - p5(t0)) / 5.0;
          const auto G = [&](double t) {
            const double u = rb * t;
            const double g = u * (2.0 * u * u + 5.0 * d2) * std::sqrt(u * u + d2) / 8.0;
            return d > 0.0 ? g + 3.0 * d2 * d2 / 8.0 * std::asinh(u / d) : g;
          };
          const double i3 = (G(t1) - G(t0)) / rb;
          const double c2i = 1.0 / (c * c);
          return norm_ * (i0 - 6.0 * c2i * i2 + 8.0 * c2i / c * i3 - 3.0 * c2i * c2i * i4);
        }
    }
  return 0.0;
}

double Kernel::cumulative(double x) const
{
  if (dim_ != 1)
    throw std::logic_error("Kernel::cumulative is defined for 1D kernels only");
  const double c = cutoff_;
  if (x <= -c)
    return 0.0;
  if (x >= c)
    return 1.0;
  switch (type_)
    {
      case KernelType::heaviside:
        return (x + c) / (2.0 * c);
      case KernelType::gaussian:
        {
          const double s = std::sqrt(2.0) * width_;
          return norm_ * std::sqrt(pi / 2.0) * width_ * (std::erf(x / s) + std::erf(c / s));
        }
      case KernelType::lucy:
        {
          const double q = std::fabs(x) / c;
          const double g = q + q * q * q * (-2.0 + q * (2.0 - 0.6 * q));
          return 0.5 + (x < 0.0 ? -1.0 : 1.0) * norm_ * c * g;
        }
    }
  return 0.0;
}

unsigned int Grid::dim() const
{
  return static_cast<unsigned int>(resolved[0]) + resolved[1] + resolved[2];
}

std::size_t Grid::size() const
{
  return static_cast<std::size_t>(n[0]) * n[1] * n[2];
}

Vec3 Grid::point(std::size_t index) const
{
  const std::array<unsigned int, 3> k{{static_cast<unsigned int>(index % n[0]),
                                       static_cast<unsigned int>((index / n[0]) % n[1]),
                                       static_cast<unsigned int>(index / (std::size_t(n[0]) * n[1]))}};
  Vec3 x;
  for (int d = 0; d < 3; ++d)
    {
      if (!resolved[d])
        x[d] = 0.5 * (lo[d] + hi[d]);
      else if (periodic[d])
        x[d] = lo[d] + k[d] * (hi[d] - lo[d]) / n[d];
      else
        x[d] = n[d] > 1 ? lo[d] + k[d] * (hi[d] - lo[d]) / (n[d] - 1) : lo[d];
    }
  return x;
}

Grid depth_profile_grid(const Domain &domain, double z_lo, double z_hi, double dz)
{
  if (!(z_hi > z_lo) || !(dz > 0.0))
    throw std::invalid_argument("depth profile needs z_hi > z_lo and dz > 0");
  Grid g;
  g.resolved = {{false, false, true}};
  g.lo = {domain.lo.x, domain.lo.y, z_lo};
  g.hi = {domain.hi.x, domain.hi.y, z_hi};
  g.n = {{1, 1, static_cast<unsigned int>(std::lround((z_hi - z_lo) / dz)) + 1}};
  return g;
}

Grid box_grid(const Domain &domain, double z_lo, double z_hi, double h)
{
  if (!(z_hi > z_lo) || !(h > 0.0))
    throw std::invalid_argument("box grid needs z_hi > z_lo and h > 0");
  Grid g;
  g.resolved = {{true, true, true}};
  g.lo = {domain.lo.x, domain.lo.y, z_lo};
  g.hi = {domain.hi.x, domain.hi.y, z_hi};
  for (int d = 0; d < 2; ++d)
    {
      g.periodic[d] = domain.periodic[d];
      const double L = domain.length(d);
      g.n[d] = domain.periodic[d] ? std::max(1L, std::lround(L / h))
                                  : static_cast<unsigned int>(std::lround(L / h)) + 1;
    }
  g.n[2] = static_cast<unsigned int>(std::lround((z_hi - z_lo) / h)) + 1;
  return g;
}

void Fields::resize(std::size_t n)
{
  density.assign(n, 0.0);
  volume_fraction.assign(n, 0.0);
  momentum.assign(n, Vec3{});
  momentum_flux.assign(n, {});
  contact_stress.assign(n, {});
  boundary_force.assign(n, Vec3{});
  external_force.assign(n, Vec3{});
}

void Fields::scale(double s)
{
  for (std::size_t i = 0; i < density.size(); ++i)
    {
      density[i] *= s;
      volume_fraction[i] *= s;
      momentum[i] *= s;
      for (double &v : momentum_flux[i])
        v *= s;
      for (double &v : contact_stress[i])
        v *= s;
      boundary_force[i] *= s;
      external_force[i] *= s;
    }
}

void Fields::add(const Fields &o)
{
  if (o.density.size() != density.size())
    throw std::invalid_argument("Fields::add: different grids");
  for (std::size_t i = 0; i < density.size(); ++i)
    {
      density[i] += o.density[i];
      volume_fraction[i] += o.volume_fraction[i];
      momentum[i] += o.momentum[i];
      for (int c = 0; c < 6; ++c)
        momentum_flux[i][c] += o.momentum_flux[i][c];
      for (int c = 0; c < 9; ++c)
        contact_stress[i][c] += o.contact_stress[i][c];
      boundary_force[i] += o.boundary_force[i];
      external_force[i] += o.external_force[i];
    }
}

PointValues point_values(const Fields &f, std::size_t i)
{
  PointValues v;
  v.density = f.density[i];
  v.volume_fraction = f.volume_fraction[i];
  v.contact_stress = f.contact_stress[i];
  v.boundary_force = f.boundary_force[i];
  v.external_force = f.external_force[i];
  static constexpr int sym[3][3] = {{0, 3, 4}, {3, 1, 5}, {4, 5, 2}};
  if (v.density > 0.0)
    {
      const Vec3 j = f.momentum[i];
      v.velocity = (1.0 / v.density) * j;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          v.kinetic_stress[3 * a + b] = -(f.momentum_flux[i][sym[a][b]] - j[a] * j[b] / v.density);
    }
  for (int c = 0; c < 9; ++c)
    v.stress[c] = v.kinetic_stress[c] + v.contact_stress[c];
  v.pressure = -(v.stress[0] + v.stress[4] + v.stress[8]) / 3.0;
  double tt = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      {
        const double t = 0.5 * (v.stress[3 * a + b] + v.stress[3 * b + a]) + (a == b ? v.pressure : 0.0);
        tt += t * t;
      }
  v.shear_stress = std::sqrt(0.5 * tt);
  return v;
}

CoarseGrainer::CoarseGrainer(const Grid &grid, const Domain &domain, KernelType type,
                             double width, double gaussian_cutoff)
  : grid_(grid), domain_(domain), kernel_(type, width, std::max(1u, grid.dim()), gaussian_cutoff)
{
  if (grid.dim() == 0)
    throw std::invalid_argument("coarse-graining grid resolves no axis");
  int k = 0;
  for (int d = 0; d < 3; ++d)
    {
      if (grid.n[d] == 0)
        throw std::invalid_argument("coarse-graining grid has an axis without points");
      if (grid.resolved[d])
        {
          axis_of_[k++] = d;
          if (grid.periodic[d])
            {
              if (!domain.periodic[d] || grid.lo[d] != domain.lo[d] || grid.hi[d] != domain.hi[d])
                throw std::invalid_argument(
                  "a periodic grid axis must span the periodic domain exactly");
            }
          else if (domain.periodic[d] && grid.n[d] > 1 &&
                   (grid.hi[d] - grid.lo[d]) > domain.length(d))
            throw std::invalid_argument("open grid axis longer than the periodic domain");
        }
      else
        {
          if (grid.n[d] != 1)
            throw std::invalid_argument("an averaged grid axis must have one point");
          if (!domain.periodic[d])
            throw std::invalid_argument(
              "coarse graining averages only over periodic directions (axis " +
              std::to_string(d) + " is open)");
          averaged_measure_ *= domain.length(d);
        }
    }
}

namespace
{
struct AxisRange
{
  long k0 = 0, k1 = 0;
  double origin = 0.0, h = 0.0;
  bool periodic = false;
  unsigned int n = 1;
};

AxisRange axis_range(const Grid &g, int d, double lo, double hi)
{
  AxisRange r;
  r.n = g.n[d];
  r.periodic = g.periodic[d];
  r.origin = g.lo[d];
  if (r.periodic)
    r.h = (g.hi[d] - g.lo[d]) / g.n[d];
  else
    r.h = g.n[d] > 1 ? (g.hi[d] - g.lo[d]) / (g.n[d] - 1) : 0.0;
  if (r.h == 0.0)
    {
      r.k0 = 0;
      r.k1 = (lo <= g.lo[d] && g.lo[d] <= hi) ? 0 : -1;
      return r;
    }
  r.k0 = static_cast<long>(std::ceil((lo - r.origin) / r.h));
  r.k1 = static_cast<long>(std::floor((hi - r.origin) / r.h));
  if (!r.periodic)
    {
      r.k0 = std::max(r.k0, 0L);
      r.k1 = std::min(r.k1, static_cast<long>(g.n[d]) - 1);
    }
  return r;
}

inline unsigned int wrap_index(long k, unsigned int n)
{
  long m = k % static_cast<long>(n);
  return static_cast<unsigned int>(m < 0 ? m + n : m);
}

// Calls visit(grid index, displacement r - ref in kernel coordinates) for the
// grid points whose resolved coordinates lie in the box [lo, hi]. Periodic
// axes walk the unwrapped images, so a kernel wider than the box picks up
// every image (periodic summation).
template <typename Visit>
void for_points_in_box(const Grid &g, const std::array<int, 3> &axis_of, unsigned int dim,
                       const Vec3 &ref, const Vec3 &lo, const Vec3 &hi, Visit &&visit)
{
  std::array<AxisRange, 3> r;
  for (unsigned int c = 0; c < dim; ++c)
    {
      r[c] = axis_range(g, axis_of[c], lo[axis_of[c]], hi[axis_of[c]]);
      if (r[c].k1 < r[c].k0)
        return;
    }
  std::array<unsigned int, 3> idx{{0, 0, 0}};
  double disp[3] = {0.0, 0.0, 0.0};
  const auto coord = [&](unsigned int c, long k) {
    const int d = axis_of[c];
    idx[d] = r[c].periodic ? wrap_index(k, r[c].n) : static_cast<unsigned int>(k);
    disp[c] = r[c].origin + k * r[c].h - ref[d];
  };
  if (dim == 1)
    for (long a = r[0].k0; a <= r[0].k1; ++a)
      {
        coord(0, a);
        visit(g.index(idx[0], idx[1], idx[2]), disp);
      }
  else if (dim == 2)
    for (long b = r[1].k0; b <= r[1].k1; ++b)
      {
        coord(1, b);
        for (long a = r[0].k0; a <= r[0].k1; ++a)
          {
            coord(0, a);
            visit(g.index(idx[0], idx[1], idx[2]), disp);
          }
      }
  else
    for (long c3 = r[2].k0; c3 <= r[2].k1; ++c3)
      {
        coord(2, c3);
        for (long b = r[1].k0; b <= r[1].k1; ++b)
          {
            coord(1, b);
            for (long a = r[0].k0; a <= r[0].k1; ++a)
              {
                coord(0, a);
                visit(g.index(idx[0], idx[1], idx[2]), disp);
              }
          }
      }
}
} // namespace

Fields CoarseGrainer::evaluate(const Snapshot &s) const
{
  if (s.particles == nullptr)
    throw std::invalid_argument("coarse graining: snapshot without particles");
  const ParticleState &p = *s.particles;
  const unsigned int dim = grid_.dim();
  const double c = kernel_.cutoff();
  const double inv_measure = 1.0 / averaged_measure_;
  Fields f;
  f.resize(grid_.size());
  const Vec3 reach{c, c, c};

  for (std::size_t i = 0; i < std::min(p.size(), s.n_owned); ++i)
    {
      if (p.fixed[i])
        continue;
      const double m = p.mass[i];
      const double vol = 4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i];
      const Vec3 v = p.velocity[i];
      const Vec3 fe = s.external_force.empty() ? Vec3{} : s.external_force[i];
      const bool has_fe = fe.x != 0.0 || fe.y != 0.0 || fe.z != 0.0;
      const std::array<double, 6> vv{{v.x * v.x, v.y * v.y, v.z * v.z, v.x * v.y, v.x * v.z, v.y * v.z}};
      for_points_in_box(grid_, axis_of_, dim, p.position[i], p.position[i] - reach,
                        p.position[i] + reach, [&](std::size_t g, const double *d) {
                          const double w =
                            kernel_.value(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * inv_measure;
                          if (w == 0.0)
                            return;
                          f.density[g] += m * w;
                          f.volume_fraction[g] += vol * w;
                          f.momentum[g] += (m * w) * v;
                          for (int k = 0; k < 6; ++k)
                            f.momentum_flux[g][k] += m * w * vv[k];
                          if (has_fe)
                            f.external_force[g] += w * fe;
                        });
    }

  for (const Contact &ct : s.contacts)
    {
      const Vec3 xi = p.position[ct.i];
      // Segment from x_i along -seg: to x_j (flow pair) or to the contact point.
      const Vec3 seg = ct.j_fixed ? xi - ct.point : ct.branch;
      const Vec3 end = xi - seg;
      Vec3 lo, hi;
      for (int d = 0; d < 3; ++d)
        {
          lo[d] = std::min(xi[d], end[d]) - c;
          hi[d] = std::max(xi[d], end[d]) + c;
        }
      double b[3] = {0.0, 0.0, 0.0};
      for (unsigned int k = 0; k < dim; ++k)
        b[k] = seg[axis_of_[k]];
      std::array<double, 9> fr;
      for (int a = 0; a < 3; ++a)
        for (int bb = 0; bb < 3; ++bb)
          fr[3 * a + bb] = ct.force[a] * seg[bb];
      for_points_in_box(grid_, axis_of_, dim, xi, lo, hi, [&](std::size_t g, const double *d) {
        const double w = kernel_.line_integral(d, b) * inv_measure;
        if (w == 0.0)
          return;
        for (int k = 0; k < 9; ++k)
          f.contact_stress[g][k] -= fr[k] * w;
      });
      if (ct.j_fixed)
        for_points_in_box(grid_, axis_of_, dim, ct.point, ct.point - reach, ct.point + reach,
                          [&](std::size_t g, const double *d) {
                            const double w =
                              kernel_.value(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * inv_measure;
                            if (w != 0.0)
                              f.boundary_force[g] += w * ct.force;
                          });
    }
  return f;
}

Snapshot take_snapshot(const DemSystem &system)
{
  if (!system.is_set_up())
    throw std::logic_error("take_snapshot: the system has no force evaluation yet (call setup)");
  const ParticleState &p = system.particles();
  const NeighbourList &list = system.neighbour_list();
  const SpeciesTable &species = system.species();
  const std::size_t n = p.size();
  const std::size_t n_own = system.n_owned();
  Snapshot s;
  s.particles = &p;
  s.n_owned = n_own;
  s.external_force.assign(n, Vec3{});

  // The force evaluation of a step saw the half-step velocities: the owned
  // particles' are v - dt/2 F/m; a ghost's velocity is the one its owner
  // sent in the step's ghost update, after its first half kick.
  const double hdt = system.steps_done() > 0 ? 0.5 * system.settings().time_step : 0.0;
  std::vector<Vec3> v(n), w(n);
  for (std::size_t i = 0; i < n; ++i)
    {
      const double h = i < n_own ? hdt : 0.0;
      v[i] = p.velocity[i] - (h * p.inverse_mass[i]) * p.force[i];
      w[i] = p.angular_velocity[i] - (h * p.inverse_inertia[i]) * p.torque[i];
    }
  std::vector<Vec3> pair_force(n, Vec3{});
  const std::uint32_t *off = list.offsets();
  const std::uint32_t *ent = list.entries();
  const Vec3 *hist = list.history();
  const auto &shift = list.image_shifts();
  const std::size_t n_rows = std::min(n, list.n_particles());
  for (std::size_t i = 0; i < n_rows && (n_own < n || list.n_particles() == n); ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t j = ent[k] & NeighbourList::index_mask;
        const Vec3 d = p.position[i] - (p.position[j] + shift[ent[k] >> NeighbourList::index_bits]);
        const double rsq = norm_squared(d);
        const double rsum = p.radius[i] + p.radius[j];
        if (rsq >= rsum * rsum)
          continue;
        const double r = std::sqrt(rsq);
        const double delta = rsum - r;
        const Vec3 nrm = (1.0 / r) * d;
        Vec3 xi = hist[k];
        double fn;
        Vec3 ft;
        const Vec3 fc = contact_force(species(p.species[i], p.species[j]), nrm, delta, v[i] - v[j],
                                      p.radius[i] * w[i] + p.radius[j] * w[j], 0.0, xi, fn, ft);
        pair_force[i] += fc;
        pair_force[j] -= fc;
        // A pair across ranks is listed on both: counted where the owned
        // partner has the smaller id.
        const bool i_own = i < n_own, j_own = j < n_own;
        if (!(i_own && j_own) && !(i_own ? p.id[i] < p.id[j] : p.id[j] < p.id[i]))
          continue;
        Contact ct;
        if (!p.fixed[i])
          {
            ct.i = static_cast<std::uint32_t>(i);
            ct.j = j;
            ct.j_fixed = p.fixed[j] != 0;
            ct.force = fc;
            ct.branch = d;
            ct.point = p.position[i] - (p.radius[i] - 0.5 * delta) * nrm;
          }
        else
          {
            ct.i = j;
            ct.j = static_cast<std::uint32_t>(i);
            ct.j_fixed = true;
            ct.force = -fc;
            ct.branch = -d;
            ct.point = p.position[j] + (p.radius[j] - 0.5 * delta) * nrm;
          }
        s.contacts.push_back(ct);
      }
  const Vec3 g = system.settings().gravity;
  for (std::size_t i = 0; i < n_own && i < n; ++i)
    if (!p.fixed[i])
      s.external_force[i] = p.force[i] - p.mass[i] * g - pair_force[i];
  return s;
}

void TimeAveragedFields::add(const DemSystem &system)
{
  const auto t0 = std::chrono::steady_clock::now();
  const Snapshot s = take_snapshot(system);
  const auto t1 = std::chrono::steady_clock::now();
  snapshot_seconds_ += std::chrono::duration<double>(t1 - t0).count();
  if (!system.exchange())
    {
      add(s);
      return;
    }
  // Several ranks: each rank's sums, then their sum over the ranks.
  Fields f = cg_->evaluate(s);
  const std::size_t m = f.density.size();
  constexpr std::size_t per_point = 26;
  std::vector<double> flat(per_point * m);
  auto pack = [&](bool out) {
    for (std::size_t g = 0; g < m; ++g)
      {
        double *r = &flat[per_point * g];
        std::size_t c = 0;
        auto io = [&](double &x) {
          if (out)
            r[c++] = x;
          else
            x = r[c++];
        };
        io(f.density[g]);
        io(f.volume_fraction[g]);
        for (int d = 0; d < 3; ++d)
          io(f.momentum[g][d]);
        for (double &x : f.momentum_flux[g])
          io(x);
        for (double &x : f.contact_stress[g])
          io(x);
        for (int d = 0; d < 3; ++d)
          io(f.boundary_force[g][d]);
        for (int d = 0; d < 3; ++d)
          io(f.external_force[g][d]);
      }
  };
  pack(true);
  system.global_sum(flat.data(), static_cast<unsigned int>(flat.size()));
  pack(false);
  sum_.add(f);
  ++n_;
  evaluate_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
}

void TimeAveragedFields::add(const Snapshot &snapshot)
{
  const auto t0 = std::chrono::steady_clock::now();
  sum_.add(cg_->evaluate(snapshot));
  ++n_;
  evaluate_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Fields TimeAveragedFields::mean() const
{
  Fields m = sum_;
  if (n_ > 0)
    m.scale(1.0 / static_cast<double>(n_));
  return m;
}

void write_csv(std::ostream &out, const Grid &grid, const Fields &fields)
{
  static const char *axis_name[3] = {"x", "y", "z"};
  bool first = true;
  for (int d = 0; d < 3; ++d)
    if (grid.resolved[d])
      {
        out << (first ? "" : ",") << axis_name[d];
        first = false;
      }
  out << ",rho,phi,u_x,u_y,u_z,p,tau"
         ",s_xx,s_xy,s_xz,s_yx,s_yy,s_yz,s_zx,s_zy,s_zz"
         ",k_xx,k_yy,k_zz,k_xy,k_xz,k_yz,c_xz,c_zx,c_zz,b_x,b_y,b_z,e_x,e_y,e_z\n";
  out << std::setprecision(10);
  for (std::size_t i = 0; i < grid.size(); ++i)
    {
      const Vec3 x = grid.point(i);
      const PointValues v = point_values(fields, i);
      first = true;
      for (int d = 0; d < 3; ++d)
        if (grid.resolved[d])
          {
            out << (first ? "" : ",") << x[d];
            first = false;
          }
      out << ',' << v.density << ',' << v.volume_fraction << ',' << v.velocity.x << ','
          << v.velocity.y << ',' << v.velocity.z << ',' << v.pressure << ',' << v.shear_stress;
      for (int k = 0; k < 9; ++k)
        out << ',' << v.stress[k];
      const auto &ks = v.kinetic_stress;
      out << ',' << ks[0] << ',' << ks[4] << ',' << ks[8] << ',' << ks[1] << ',' << ks[2] << ','
          << ks[5];
      out << ',' << v.contact_stress[2] << ',' << v.contact_stress[6] << ',' << v.contact_stress[8];
      out << ',' << v.boundary_force.x << ',' << v.boundary_force.y << ',' << v.boundary_force.z
          << ',' << v.external_force.x << ',' << v.external_force.y << ',' << v.external_force.z
          << '\n';
    }
}
} // namespace granflow::dem::cg

#include "dem/split_bottom_wedge.h"

#include "dem/binary_io.h"
#include "dem/checkpoint.h"
#include "dem/memory_guard.h"
#include "dem/rough_wall.h"
#include "dem/wedge_exchange.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace granflow::dem
{
namespace
{
void require(bool ok, const std::string &what)
{
  if (!ok)
    throw std::invalid_argument("granflow::dem: split-bottom wedge: " + what);
}

Vec3 at_azimuth(double r, double theta, double z)
{
  return {r * std::cos(theta), r * std::sin(theta), z};
}

/// Squared distance between a and the nearest of b's wedge images.
double wedge_distance_squared(const Vec3 &a, const Vec3 &b, double c, double s)
{
  return std::min({norm_squared(a - b), norm_squared(a - rotate_about_z(b, c, s)),
                   norm_squared(a - rotate_about_z(b, c, -s))});
}
} // namespace

void validate(const SplitBottomWedgeParameters &q)
{
  require(q.inner_radius > 0.0, "Inner radius must be positive");
  require(q.split_radius > q.inner_radius && q.outer_radius > q.split_radius,
          "radii must satisfy 0 < R_i < R_s < R_o");
  require(q.fill_height > q.diameter, "Fill height must exceed one diameter");
  require(q.settled_packing_fraction > 0.3 && q.settled_packing_fraction < 0.75,
          "Settled solids fraction must be in (0.3, 0.75)");
  require(q.wedge_angle > 0.0 && q.wedge_angle <= 180.0,
          "Wedge angle must be in (0, 180] degrees");
  require(std::isfinite(q.omega) && q.omega != 0.0, "Angular velocity must be finite and non-zero");
  require(q.diameter > 0.0, "Particle diameter must be positive");
  require(q.polydispersity >= 0.0 && q.polydispersity < 0.5,
          "Polydispersity must be in [0, 0.5)");
  require(q.density >= 0.0, "Particle density must be positive (or 0 for chute units)");
  require(q.rough_diameter_ratio >= 1.0, "Rough diameter ratio must be at least 1");
  require(q.insertion_packing_fraction > 0.0 && q.insertion_packing_fraction <= 0.35,
          "Insertion solids fraction must be in (0, 0.35]");
  const std::string contact_error = contact_parameter_error(q.contact);
  require(contact_error.empty(), contact_error);
  require(q.gravity > 0.0, "Gravity must be positive");
  // The wedge must be wider than two contact ranges at the inner wall's
  // backing (WedgeExchange); say so before anything is built.
  const double r_rough = 0.5 * q.rough_diameter_ratio * q.diameter;
  const double range = 2.0 * r_rough + q.contact.skin;
  const double r_backing = q.inner_radius - (0.5 * r_rough + 0.5 * q.diameter);
  const double r_min = range / std::sin(0.5 * q.wedge_angle * M_PI / 180.0);
  require(r_backing > r_min, "the wedge of " + std::to_string(q.wedge_angle) +
                               " deg is narrower than two contact ranges at the inner wall "
                               "(needs Inner radius > " +
                               std::to_string(r_min + 0.5 * r_rough + 0.5 * q.diameter) +
                               " or a wider wedge)");
}

SplitBottomWedge::SplitBottomWedge(const SplitBottomWedgeParameters &parameters,
                                   const SplitBottomWedgeRunOptions &options,
                                   const std::vector<IntruderSpec> &intruders)
  : q_(parameters), o_(options)
{
  validate(q_);
  require(o_.start_step < o_.shear_steps || o_.shear_steps == 0,
          "Start step must be below the shear steps");
  require(o_.sample_interval > 0 && o_.radial_bin_width > 0.0 && o_.height_bin_width > 0.0 &&
            o_.top_layer > 0.0,
          "sample interval, bin widths and top layer must be positive");
  require(o_.release_step < o_.shear_steps || o_.shear_steps == 0 || intruders.empty(),
          "Intruders/Release step must be below Particles/Steps");
  require(o_.trajectory_interval > 0, "Intruders/Trajectory interval must be positive");
  resolve_time_step(q_.contact);
  // The azimuth is unwrapped from one sample to the next: a particle must
  // turn by less than a quarter wedge in between.
  require(static_cast<double>(o_.trajectory_interval) * q_.contact.time_step *
              std::fabs(q_.omega) < 0.25 * q_.wedge_angle * M_PI / 180.0,
          "Intruders/Trajectory interval is so long that the outer part turns by more than a "
          "quarter of the wedge between samples (lower it)");
  if (!(q_.density > 0.0))
    q_.density = 6.0 / M_PI;
  build(intruders);
}

void SplitBottomWedge::build(const std::vector<IntruderSpec> &specs)
{
  const double d = q_.diameter, theta = q_.wedge_angle * M_PI / 180.0;
  const double c = std::cos(theta), s = std::sin(theta);
  const double r_f = 0.5 * q_.rough_diameter_ratio * d;
  const double backing_offset = 0.5 * r_f + 0.5 * d;
  const double R_i = q_.inner_radius, R_s = q_.split_radius, R_o = q_.outer_radius;
  std::mt19937_64 rng(q_.seed);
  const double mass_b = q_.density * M_PI / 6.0 * d * d * d;

  // Intruders: checked against the settled cell and held at their z (free
  // in x and y) from the start, while the loose fill settles around them.
  // Letting them settle with the fill instead put them at 70-85 % of the
  // asked height, however they were inserted (measured, S = 2 with D = 0.25
  // and 4), and the user asks for a depth.
  intruders_.clear();
  double intruder_volume = 0.0;
  for (std::size_t k = 0; k < specs.size(); ++k)
    {
      Intruder in;
      in.spec = specs[k];
      const IntruderSpec &sp = in.spec;
      const std::string name = "intruder " + std::to_string(k + 1) + " (" + describe(sp) + "): ";
      require(std::isfinite(sp.size_ratio) && sp.size_ratio > 0.0 &&
                std::isfinite(sp.density_ratio) && sp.density_ratio > 0.0 &&
                std::isfinite(sp.friction_ratio) && sp.friction_ratio >= 0.0,
              name + "needs S > 0, D > 0 and M >= 0");
      require(sp.motion == IntruderMotion::free || sp.motion == IntruderMotion::z_fixed,
              name + "mode must be free or z_fixed in the wedge");
      in.radius = 0.5 * sp.size_ratio * d;
      in.volume = 4.0 / 3.0 * M_PI * std::pow(in.radius, 3);
      in.mass = sp.density_ratio * q_.density * in.volume;
      in.bulk_diameter = d;
      in.bulk_density = q_.density;
      in.weight_z = in.mass * q_.gravity;
      in.species = turning_species + 1 + static_cast<unsigned int>(k);
      const Vec3 &x = sp.position;
      const double rr = std::hypot(x.x, x.y), az = std::atan2(x.y, x.x);
      require(std::isfinite(rr) && std::isfinite(x.z) && az >= 0.0 && az < theta,
              name + "its azimuth must be in [0, Wedge angle)");
      require(rr - in.radius > R_i + r_f + 0.1 * d && rr + in.radius < R_o - r_f - 0.1 * d,
              name + "it must lie between the cylinders' rough layers (r - S/2 > R_i + " +
                std::to_string(r_f + 0.1 * d) + ", r + S/2 < R_o - " +
                std::to_string(r_f + 0.1 * d) + ")");
      require(x.z - in.radius > r_f && x.z < q_.fill_height,
              name + "its centre must be above the rough bottom (z > S/2 + " +
                std::to_string(r_f) + ") and below the Fill height");
      for (const Intruder &other : intruders_)
        require(wedge_distance_squared(x, other.spec.position, c, s) >=
                  std::pow(in.radius + other.radius, 2),
                name + "it overlaps an earlier intruder (or its image across the wedge's side)");
      intruder_volume += in.volume;
      intruders_.push_back(in);
    }

  // Bulk: N from the fill height, inserted loosely above the bottom.
  const double r_lo = R_i + r_f + 0.5 * d * (1.0 + q_.polydispersity) + 0.05;
  const double r_hi = R_o - r_f - 0.5 * d * (1.0 + q_.polydispersity) - 0.05;
  const double sector = sector_area(R_i, R_o);
  const double v_mean = M_PI / 6.0 * d * d * d * (1.0 + q_.polydispersity * q_.polydispersity);
  const double n_bulk =
    q_.settled_packing_fraction * (sector * q_.fill_height - intruder_volume) / v_mean;
  check_particles_fit_in_memory(n_bulk, "granflow::dem: split-bottom wedge: Cell/Fill height "
                                        "(with the Cell's radii and Wedge angle)");
  n_bulk_ = static_cast<std::size_t>(std::llround(n_bulk));
  const double z_lo = r_f + 0.5 * d * (1.0 + q_.polydispersity) + 0.05;
  const double z_hi =
    z_lo + n_bulk_ * v_mean / (q_.insertion_packing_fraction * sector_area(r_lo, r_hi));
  const double wall_top = z_hi + 2.0 * d;

  ParticleState p;
  std::int64_t id = 0;
  {
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<Vec3> centres;
    std::vector<double> radii;
    centres.reserve(n_bulk_);
    std::uint64_t tries = 0;
    while (centres.size() < n_bulk_)
      {
        require(++tries < 1000 * static_cast<std::uint64_t>(n_bulk_) + 100000,
                "random insertion failed: lower the Insertion solids fraction");
        const double rr = std::sqrt(r_lo * r_lo + u01(rng) * (r_hi * r_hi - r_lo * r_lo));
        const Vec3 x = at_azimuth(rr, u01(rng) * theta, z_lo + u01(rng) * (z_hi - z_lo));
        const double radius = 0.5 * d * (1.0 + q_.polydispersity * (2.0 * u01(rng) - 1.0));
        bool free = true;
        for (const Intruder &in : intruders_)
          free = free && wedge_distance_squared(x, in.spec.position, c, s) >=
                           std::pow(radius + in.radius, 2);
        for (std::size_t k = 0; k < centres.size() && free; ++k)
          {
            const double rs = radius + radii[k];
            free = std::fabs(centres[k].z - x.z) >= rs ||
                   wedge_distance_squared(x, centres[k], c, s) >= rs * rs;
          }
        if (free)
          {
            centres.push_back(x);
            radii.push_back(radius);
          }
      }
    for (std::size_t k = 0; k < centres.size(); ++k)
      p.add_particle(id++, centres[k], radii[k], q_.density * 4.0 / 3.0 * M_PI * std::pow(radii[k], 3),
                     bulk_species, false);
  }
  for (Intruder &in : intruders_)
    {
      in.id = id++;
      p.add_particle(in.id, in.spec.position, in.radius, in.mass, in.species, false);
    }

  auto add_fixed = [&](const Vec3 &x, double radius, bool turning) {
    p.add_particle(id++, x, radius, mass_b, turning ? turning_species : resting_species, true);
  };
  // Bottom: random monolayer on the annular sector (images across the sides
  // count as neighbours); the frictionless floor under it is added below.
  {
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<Vec3> centres;
    const double d2 = 4.0 * r_f * r_f;
    for (unsigned int failures = 0; failures < 500;)
      {
        const double rr = std::sqrt(R_i * R_i + u01(rng) * (R_o * R_o - R_i * R_i));
        const Vec3 x = at_azimuth(rr, u01(rng) * theta, 0.0);
        // A clearance at the split: resting and turning particles pass each
        // other a little more than the largest grain apart. Overlapping
        // there (fixed pairs do not interact) they would crush any grain
        // between them, and with a narrower slit (0.2 d_b, measured) a grain
        // on the floor spans it and is caught between a resting and a
        // turning particle, which no force can part: the run blew up. A
        // single grain never touches both sides of a slit wider than itself.
        const double slit = d * (1.0 + q_.polydispersity) + 0.1 * d;
        bool free = std::fabs(rr - R_s) >= r_f + 0.5 * slit;
        for (std::size_t k = 0; k < centres.size() && free; ++k)
          free = wedge_distance_squared(x, centres[k], c, s) >= d2;
        if (free)
          {
            centres.push_back(x);
            failures = 0;
          }
        else
          ++failures;
      }
    for (const Vec3 &x : centres)
      add_fixed(x, r_f, std::hypot(x.x, x.y) >= R_s);
  }
  // Cylinders: the monolayer and backing of the plate cell rolled onto
  // r = R_i (resting) and r = R_o (turning); arc length is the periodic x.
  for (const bool outer : {false, true})
    {
      const double R = outer ? R_o : R_i;
      const double R_back = outer ? R_o + backing_offset : R_i - backing_offset;
      for (const Vec3 &a : random_monolayer(R * theta, wall_top, 2.0 * r_f, 0.0, 3, rng))
        add_fixed(at_azimuth(R, a.x / R, a.y), r_f, outer);
      for (const Vec3 &a : backing_lattice(R_back * theta, wall_top, d, 0.0, 3))
        add_fixed(at_azimuth(R_back, a.x / R_back, a.y), 0.5 * d, outer);
    }

  Domain domain;
  domain.lo = {-R_o - 2.0 * d, -R_o - 2.0 * d, -d};
  domain.hi = {R_o + 2.0 * d, R_o + 2.0 * d, wall_top + d};
  domain.wedge_angle = theta;

  std::vector<double> masses{mass_b, mass_b, mass_b};
  for (const Intruder &in : intruders_)
    masses.push_back(in.mass);
  SpeciesTable species = species_table(q_.contact, masses);
  // Intruder - other friction M mu; between two intruders sqrt(M_a M_b) mu
  // (the chute's convention, dem/intruder.h).
  for (const Intruder &in : intruders_)
    for (unsigned int t = 0; t < species.n_species(); ++t)
      {
        PairConstants pc = species(in.species, t);
        const double M = in.spec.friction_ratio;
        pc.mu = (t > turning_species
                   ? std::sqrt(M * intruders_[t - turning_species - 1].spec.friction_ratio)
                   : M) *
                q_.contact.mu;
        species.set(in.species, t, pc);
      }
  const DemSettings settings = dem_settings(q_.contact, {0.0, 0.0, -q_.gravity});
  system_ = std::make_unique<DemSystem>(std::move(p), domain, species, settings);
  // The floor through the monolayer's centres: no grain gets below them, so
  // a grain caught between a resting and a turning bottom particle is always
  // squeezed upwards, never crushed (a backing lattice under the split let
  // grains sink into the slit and be crushed there, measured). Frictionless:
  // it only closes the monolayer's holes and drags nothing.
  PlaneWall floor;
  floor.point = {0.0, 0.0, 0.0};
  floor.normal = {0.0, 0.0, 1.0};
  floor.constants = species(bulk_species, bulk_species);
  floor.constants.mu = 0.0;
  floor.constants.mu_roll = 0.0;
  system_->add_wall(floor);
  system_->set_exchange(std::make_shared<WedgeExchange>(system_->settings().skin));
  for (const Intruder &in : intruders_)
    system_->add_vertical_tether(in.id, std::numeric_limits<double>::infinity(),
                                 in.spec.position.z);

  n_r_ = static_cast<unsigned int>(std::ceil((R_o - R_i) / o_.radial_bin_width));
  n_z_ = static_cast<unsigned int>(std::ceil((q_.fill_height + 2.0 * d) / o_.height_bin_width));
  top_.assign(n_r_, OmegaBin{});
  bins_.assign(static_cast<std::size_t>(n_r_) * n_z_, OmegaBin{});
  for (unsigned int i = 0; i < n_r_; ++i)
    {
      top_[i].r = R_i + (i + 0.5) * o_.radial_bin_width;
      top_[i].z = std::numeric_limits<double>::quiet_NaN();
      for (unsigned int k = 0; k < n_z_; ++k)
        {
          bins_[k * n_r_ + i].r = top_[i].r;
          bins_[k * n_r_ + i].z = (k + 0.5) * o_.height_bin_width;
        }
    }
  top_count_.assign(top_.size(), 0.0);
  bin_count_.assign(bins_.size(), 0.0);
  surface_ = packing_fraction_ = std::numeric_limits<double>::quiet_NaN();
}

int SplitBottomWedge::radial_bin(double r) const
{
  return static_cast<int>(std::floor((r - q_.inner_radius) / o_.radial_bin_width));
}

double SplitBottomWedge::sector_area(double r0, double r1) const
{
  return 0.5 * (q_.wedge_angle * M_PI / 180.0) * (r1 * r1 - r0 * r0);
}

void SplitBottomWedge::finish_settling()
{
  // The surface: per radial bin the mean of the highest 5 % of centres plus
  // a radius; the median over the bins (robust to the walls' layering).
  const auto &p = system_->particles();
  std::vector<std::vector<double>> z(n_r_);
  for (std::size_t i = 0; i < system_->n_owned(); ++i)
    if (p.species[i] == bulk_species)
      {
        const double r = std::hypot(p.position[i].x, p.position[i].y);
        const int b = radial_bin(r);
        if (b >= 0 && b < static_cast<int>(n_r_))
          z[b].push_back(p.position[i].z);
      }
  std::vector<double> heights;
  for (auto &zb : z)
    if (!zb.empty())
      {
        std::sort(zb.begin(), zb.end(), std::greater<double>());
        const std::size_t m = std::max<std::size_t>(1, zb.size() / 20);
        double sum = 0.0;
        for (std::size_t k = 0; k < m; ++k)
          sum += zb[k];
        heights.push_back(sum / m + 0.5 * q_.diameter);
      }
  require(!heights.empty(), "no bulk particle is left in the cell after settling");
  std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
  surface_ = heights[heights.size() / 2];

  const double d = q_.diameter;
  const double r0 = q_.inner_radius + 3.0 * d, r1 = q_.outer_radius - 3.0 * d;
  const double z0 = 1.5 * d, z1 = surface_ - 1.5 * d;
  double volume = 0.0;
  for (std::size_t i = 0; i < system_->n_owned(); ++i)
    {
      const Vec3 &x = p.position[i];
      const double r = std::hypot(x.x, x.y);
      if (p.species[i] == bulk_species && r > r0 && r < r1 && x.z > z0 && x.z < z1)
        volume += 4.0 / 3.0 * M_PI * std::pow(p.radius[i], 3);
    }
  packing_fraction_ = z1 > z0 ? volume / (sector_area(r0, r1) * (z1 - z0))
                              : std::numeric_limits<double>::quiet_NaN();
  system_->set_group_rotation(turning_species, q_.omega);
}

void SplitBottomWedge::sample_intruders()
{
  const auto &p = system_->particles();
  const double wedge = q_.wedge_angle * M_PI / 180.0;
  const bool released = k_ >= o_.settling_steps + o_.release_step;
  for (std::uint32_t k = 0; k < intruders_.size(); ++k)
    {
      std::size_t i = 0;
      while (i < system_->n_owned() && p.id[i] != intruders_[k].id)
        ++i;
      if (i == system_->n_owned())
        throw std::runtime_error("granflow::dem: split-bottom wedge: intruder " +
                                 std::to_string(k + 1) + " is lost at step " +
                                 std::to_string(k_));
      const Vec3 &x = p.position[i], &v = p.velocity[i];
      WedgeIntruderSample a;
      a.step = k_;
      a.time = system_->time();
      a.intruder = k;
      a.released = released && intruders_[k].spec.motion == IntruderMotion::free ? 1 : 0;
      a.r = std::hypot(x.x, x.y);
      a.z = x.z;
      const double raw = std::atan2(x.y, x.x);
      a.azimuth = raw;
      // Unwrap: the side crossings since the last sample turned it by a wedge.
      for (auto it = samples_.rbegin(); it != samples_.rend(); ++it)
        if (it->intruder == k)
          {
            const double last_raw = it->azimuth - wedge * std::floor(it->azimuth / wedge);
            double delta = raw - last_raw;
            delta -= wedge * std::round(delta / wedge);
            a.azimuth = it->azimuth + delta;
            break;
          }
      a.u_r = (x.x * v.x + x.y * v.y) / a.r;
      a.u_z = v.z;
      a.omega = (x.x * v.y - x.y * v.x) / (a.r * a.r * q_.omega);
      samples_.push_back(a);
    }
}

void SplitBottomWedge::sample()
{
  const auto &p = system_->particles();
  std::vector<double> top_sum(top_.size(), 0.0), top_n(top_.size(), 0.0);
  std::vector<double> sum(bins_.size(), 0.0), n(bins_.size(), 0.0);
  const double top_from = surface_ - o_.top_layer;
  for (std::size_t i = 0; i < system_->n_owned(); ++i)
    {
      if (p.fixed[i])
        continue;
      const Vec3 &x = p.position[i], &v = p.velocity[i];
      const double r = std::hypot(x.x, x.y);
      const int b = radial_bin(r);
      if (r > q_.outer_radius + 2.0 * q_.diameter || r < q_.inner_radius - 2.0 * q_.diameter ||
          x.z < -q_.diameter)
        {
          std::ostringstream m;
          m << "bulk particle " << p.id[i] << " left the cell (r = " << r << ", z = " << x.z
            << ") at step " << system_->steps_done();
          throw std::runtime_error("granflow::dem: split-bottom wedge: " + m.str());
        }
      if (b < 0 || b >= static_cast<int>(n_r_) || p.species[i] != bulk_species)
        continue;
      const double omega = (x.x * v.y - x.y * v.x) / (r * r * q_.omega);
      if (x.z >= top_from)
        {
          top_sum[b] += omega;
          top_n[b] += 1.0;
        }
      const int k = static_cast<int>(std::floor(x.z / o_.height_bin_width));
      if (k >= 0 && k < static_cast<int>(n_z_))
        {
          sum[k * n_r_ + b] += omega;
          n[k * n_r_ + b] += 1.0;
        }
    }
  for (std::size_t b = 0; b < top_.size(); ++b)
    if (top_n[b] > 0.0)
      {
        top_[b].omega.add(top_sum[b] / top_n[b]);
        top_count_[b] += top_n[b];
      }
  for (std::size_t b = 0; b < bins_.size(); ++b)
    if (n[b] > 0.0)
      {
        bins_[b].omega.add(sum[b] / n[b]);
        bin_count_[b] += n[b];
      }
  ++n_samples_;
  for (std::size_t b = 0; b < top_.size(); ++b)
    top_[b].particles_per_sample = top_count_[b] / n_samples_;
  for (std::size_t b = 0; b < bins_.size(); ++b)
    bins_[b].particles_per_sample = bin_count_[b] / n_samples_;
}

void SplitBottomWedge::advance(std::uint64_t until, std::ostream *progress,
                               std::uint64_t progress_every,
                               const std::function<void(const SplitBottomWedge &)> &after_step)
{
  until = std::min(until, total_steps());
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t k_begin = k_;
  while (k_ < until)
    {
      system_->step();
      ++k_;
      if (k_ == o_.settling_steps)
        finish_settling();
      if (k_ == o_.settling_steps + o_.release_step)
        for (const Intruder &in : intruders_)
          if (in.spec.motion == IntruderMotion::free)
            system_->release_tether(in.id);
      if (!intruders_.empty() && k_ % o_.trajectory_interval == 0)
        sample_intruders();
      if (k_ > o_.settling_steps)
        {
          const std::uint64_t shear = k_ - o_.settling_steps;
          if (shear > o_.start_step && shear % o_.sample_interval == 0)
            sample();
        }
      if (after_step)
        after_step(*this);
      if (progress && progress_every > 0 && k_ % progress_every == 0)
        {
          const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double eta = elapsed / (k_ - k_begin) * (total_steps() - k_);
          const double ke = system_->kinetic_energy() / std::max<std::size_t>(1, n_bulk_);
          *progress << "split-bottom wedge: " << (k_ <= o_.settling_steps ? "settling" : "shear")
                    << " step " << k_ << "/" << total_steps() << ", t = " << std::setprecision(5)
                    << system_->time() << ", KE/N = " << std::setprecision(3) << ke
                    << ", rebuilds " << system_->n_rebuilds() << ", ETA " << std::setprecision(3)
                    << eta << " s" << std::endl;
        }
    }
  wall_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void SplitBottomWedge::write_checkpoint(const std::string &path) const
{
  dem::write_checkpoint(path, *system_, [&](BinaryWriter &out) {
    out.tag("SBWEDGE2");
    out.value(q_);
    out.value(o_);
    out.value<std::uint64_t>(n_bulk_);
    out.value(surface_);
    out.value(packing_fraction_);
    out.value(n_r_);
    out.value(n_z_);
    out.value(k_);
    out.value(n_samples_);
    out.value(wall_seconds_);
    for (const auto *set : {&top_, &bins_})
      for (const OmegaBin &b : *set)
        {
          out.value(b.r);
          out.value(b.z);
          b.omega.save(out);
        }
    out.vector(top_count_);
    out.vector(bin_count_);
    out.vector(intruders_);
    out.vector(samples_);
  });
}

std::unique_ptr<SplitBottomWedge> SplitBottomWedge::read_checkpoint(const std::string &path,
                                                                    std::uint64_t shear_steps)
{
  std::unique_ptr<SplitBottomWedge> w(new SplitBottomWedge());
  bool has_payload = false;
  DemSystem system = dem::read_checkpoint(
    path,
    [&](BinaryReader &in) {
      in.tag("SBWEDGE2");
      in.value(w->q_);
      in.value(w->o_);
      w->n_bulk_ = static_cast<std::size_t>(in.value<std::uint64_t>());
      in.value(w->surface_);
      in.value(w->packing_fraction_);
      in.value(w->n_r_);
      in.value(w->n_z_);
      in.value(w->k_);
      in.value(w->n_samples_);
      in.value(w->wall_seconds_);
      if (w->n_r_ > 100000 || w->n_z_ > 100000)
        in.fail("implausible bin counts");
      w->top_.assign(w->n_r_, OmegaBin{});
      w->bins_.assign(static_cast<std::size_t>(w->n_r_) * w->n_z_, OmegaBin{});
      for (auto *set : {&w->top_, &w->bins_})
        for (OmegaBin &b : *set)
          {
            in.value(b.r);
            in.value(b.z);
            b.omega.load(in);
          }
      in.vector(w->top_count_);
      in.vector(w->bin_count_);
      if (w->top_count_.size() != w->top_.size() || w->bin_count_.size() != w->bins_.size())
        in.fail("bin counts of the wrong length");
      in.vector(w->intruders_, 1u << 16);
      in.vector(w->samples_);
    },
    &has_payload);
  if (!has_payload)
    throw CheckpointError("granflow::dem: '" + path + "' is not a split-bottom wedge checkpoint");
  require(shear_steps >= w->k_ - std::min(w->k_, w->o_.settling_steps),
          "Steps must not be below the checkpoint's shear steps done");
  w->o_.shear_steps = shear_steps;
  w->system_ = std::make_unique<DemSystem>(std::move(system));
  w->system_->set_exchange(std::make_shared<WedgeExchange>(w->system_->settings().skin));
  for (std::size_t b = 0; w->n_samples_ > 0 && b < w->top_.size(); ++b)
    w->top_[b].particles_per_sample = w->top_count_[b] / w->n_samples_;
  for (std::size_t b = 0; w->n_samples_ > 0 && b < w->bins_.size(); ++b)
    w->bins_[b].particles_per_sample = w->bin_count_[b] / w->n_samples_;
  return w;
}

void write_intruder_trajectories(std::ostream &out, const std::vector<Intruder> &intruders,
                                 const std::vector<WedgeIntruderSample> &samples)
{
  out << "intruder,S,D,step,time,released,r,z,azimuth,u_r,u_z,omega\n" << std::setprecision(9);
  for (const WedgeIntruderSample &a : samples)
    {
      const IntruderSpec &s = intruders.at(a.intruder).spec;
      out << a.intruder + 1 << ',' << s.size_ratio << ',' << s.density_ratio << ',' << a.step
          << ',' << a.time << ',' << a.released << ',' << a.r << ',' << a.z << ',' << a.azimuth
          << ',' << a.u_r << ',' << a.u_z << ',' << a.omega << '\n';
    }
}

void write_omega_profile(std::ostream &out, const std::vector<OmegaBin> &bins, bool with_z)
{
  out << "r,z,omega,ci95,particles_per_sample,n_samples\n";
  out << std::setprecision(8);
  for (const OmegaBin &b : bins)
    {
      if (b.omega.count() == 0)
        continue;
      out << b.r << ',';
      if (with_z)
        out << b.z;
      out << ',' << b.omega.mean() << ',' << b.omega.ci95() << ',' << b.particles_per_sample << ','
          << b.omega.count() << '\n';
    }
}
} // namespace granflow::dem

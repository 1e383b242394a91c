#include "dem/intruder_monitor.h"

#include "dem/binary_io.h"
#include "dem/local_packing.h"
#include "dem/power_voronoi.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <stdexcept>

namespace granflow::dem
{
namespace
{
const char *const names[n_quantities] = {
  "z",     "u_x",   "u_y",   "u_z",   "omega_x", "omega_y", "omega_z",      "F_cx",
  "F_cy",  "F_cz",  "F_nx",  "F_ny",  "F_nz",    "F_tx",    "F_ty",         "F_tz",
  "F_sp",  "Z",     "contact", "u_bulk_x", "lag_x", "phi_p", "phi_bulk",     "F_b"};

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

Vec3 min_image(Vec3 d, const Domain &domain)
{
  for (int k = 0; k < 3; ++k)
    if (domain.periodic[k])
      {
        const double L = domain.length(k);
        d[k] -= L * std::round(d[k] / L);
      }
  return d;
}
} // namespace

const char *quantity_name(unsigned int q)
{
  if (q >= n_quantities)
    throw std::out_of_range("granflow::dem: quantity index out of range");
  return names[q];
}

IntruderMonitor::IntruderMonitor(std::vector<Intruder> intruders, const MeasurementOptions &o)
  : intruders_(std::move(intruders)), options_(o), acc_(intruders_.size())
{
  if (options_.sample_interval == 0)
    throw std::invalid_argument("granflow::dem: measurement sample interval must be positive");
  if (!(options_.profile_bin_width > 0.0))
    throw std::invalid_argument("granflow::dem: profile bin width must be positive");
  if (options_.voronoi_interval > 0 && !power_voronoi_available())
    throw std::invalid_argument(
      "granflow::dem: Voronoi measurements need CGAL (configure with CGAL or set the Voronoi "
      "interval to 0)");
}

void IntruderMonitor::attach(DemSystem &system) const
{
  for (const auto &in : intruders_)
    system.track_particle(in.id);
}

std::size_t IntruderMonitor::slot_of(const DemSystem &system, std::int64_t id) const
{
  const auto &ids = system.tracked_ids();
  const auto it = std::find(ids.begin(), ids.end(), id);
  if (it == ids.end())
    throw std::logic_error("granflow::dem: intruder " + std::to_string(id) +
                           " is not tracked: call IntruderMonitor::attach");
  return static_cast<std::size_t>(it - ids.begin());
}

bool IntruderMonitor::excluded(const DemSystem &system, const Vec3 &x) const
{
  for (std::size_t k = 0; k < intruders_.size(); ++k)
    {
      const double r = intruders_[k].radius + options_.exclusion_distance;
      if (norm_squared(min_image(x - intruder_x_[k], system.domain())) < r * r)
        return true;
    }
  return false;
}

bool IntruderMonitor::due(std::uint64_t step) const
{
  if (step < options_.start_step || intruders_.empty())
    return false;
  const std::uint64_t s = step - options_.start_step;
  return s % options_.sample_interval == 0 ||
         (options_.voronoi_interval > 0 && s % options_.voronoi_interval == 0);
}

void IntruderMonitor::observe(const DemSystem &system)
{
  const std::uint64_t step = system.steps_done();
  if (step < options_.start_step || intruders_.empty())
    return;
  const std::uint64_t s = step - options_.start_step;
  if (s % options_.sample_interval == 0)
    sample(system);
  if (options_.voronoi_interval > 0 && s % options_.voronoi_interval == 0)
    sample_voronoi(system);
}

void IntruderMonitor::sample(const DemSystem &system)
{
  const ParticleState &p = system.particles();
  const std::size_t ni = intruders_.size();
  std::vector<std::size_t> idx(ni), slot(ni);
  intruder_x_.resize(ni);
  for (std::size_t k = 0; k < ni; ++k)
    {
      slot[k] = slot_of(system, intruders_[k].id);
      idx[k] = system.tracked_index(slot[k]);
      intruder_x_[k] = p.position[idx[k]];
    }
  auto is_intruder = [&](std::size_t i) {
    return std::find(idx.begin(), idx.end(), i) != idx.end();
  };

  // Bulk velocity profile of this sample.
  const double w = options_.profile_bin_width;
  if (!profile_origin_set_)
    {
      double zmin = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < p.size(); ++i)
        if (!p.fixed[i])
          zmin = std::min(zmin, p.position[i].z);
      profile_origin_ = std::floor(zmin / w) * w;
      profile_origin_set_ = true;
    }
  bin_sum_.assign(profile_.size(), 0.0);
  bin_count_.assign(profile_.size(), 0.0);
  for (std::size_t i = 0; i < p.size(); ++i)
    {
      if (p.fixed[i] || is_intruder(i))
        continue;
      const Vec3 &x = p.position[i];
      if (excluded(system, x))
        continue;
      const double b = std::floor((x.z - profile_origin_) / w);
      if (!(b >= 0.0) || b > 1e6)
        continue;
      const std::size_t bin = static_cast<std::size_t>(b);
      if (bin >= bin_sum_.size())
        {
          bin_sum_.resize(bin + 1, 0.0);
          bin_count_.resize(bin + 1, 0.0);
        }
      bin_sum_[bin] += p.velocity[i].x;
      bin_count_[bin] += 1.0;
    }
  if (profile_.size() < bin_sum_.size())
    {
      profile_.resize(bin_sum_.size());
      profile_count_sum_.resize(bin_sum_.size(), 0.0);
    }
  for (std::size_t b = 0; b < bin_sum_.size(); ++b)
    if (bin_count_[b] > 0.0)
      {
        profile_[b].add(bin_sum_[b] / bin_count_[b]);
        profile_count_sum_[b] += bin_count_[b];
      }
  ++n_profile_samples_;
  auto bin_mean = [&](long b) {
    return (b >= 0 && static_cast<std::size_t>(b) < bin_sum_.size() && bin_count_[b] > 0.0)
             ? bin_sum_[b] / bin_count_[b]
             : nan;
  };
  auto profile_at = [&](double z) {
    const long k0 = static_cast<long>(std::floor((z - profile_origin_) / w - 0.5));
    long lo = k0, hi = k0 + 1;
    while (std::isnan(bin_mean(lo)) && lo > k0 - 3)
      --lo;
    while (std::isnan(bin_mean(hi)) && hi < k0 + 4)
      ++hi;
    const double ul = bin_mean(lo), uh = bin_mean(hi);
    if (std::isnan(ul) || std::isnan(uh))
      return nan;
    const double zl = profile_origin_ + (lo + 0.5) * w, zh = profile_origin_ + (hi + 0.5) * w;
    return ul + (z - zl) / (zh - zl) * (uh - ul);
  };

  for (std::size_t k = 0; k < ni; ++k)
    {
      const std::size_t i = idx[k];
      const ContactSummary &c = system.contact_summary(slot[k]);
      const Vec3 fc = c.total();
      double spring = 0.0;
      for (const auto &t : system.tethers())
        if (t.id == intruders_[k].id)
          spring = t.force;
      auto &a = acc_[k];
      const Vec3 &x = p.position[i], &v = p.velocity[i], &om = p.angular_velocity[i];
      a[q_z].add(x.z);
      a[q_ux].add(v.x);
      a[q_uy].add(v.y);
      a[q_uz].add(v.z);
      a[q_wx].add(om.x);
      a[q_wy].add(om.y);
      a[q_wz].add(om.z);
      a[q_fcx].add(fc.x);
      a[q_fcy].add(fc.y);
      a[q_fcz].add(fc.z);
      a[q_fnx].add(c.normal_force.x);
      a[q_fny].add(c.normal_force.y);
      a[q_fnz].add(c.normal_force.z);
      a[q_ftx].add(c.tangential_force.x);
      a[q_fty].add(c.tangential_force.y);
      a[q_ftz].add(c.tangential_force.z);
      a[q_fsp].add(spring);
      a[q_coordination].add(c.n_contacts);
      a[q_contact].add(c.n_contacts > 0 ? 1.0 : 0.0);
      const double ub = profile_at(x.z);
      if (!std::isnan(ub))
        {
          a[q_u_bulk].add(ub);
          a[q_lag].add(v.x - ub);
        }
      if (timeseries_)
        {
          std::ostream &o = *timeseries_;
          if (!timeseries_header_)
            {
              o << "step,time,intruder,z,u_x,lag_x,F_cz,F_nz,F_tz,F_sp,Z\n";
              timeseries_header_ = true;
            }
          o << system.steps_done() << ',' << std::setprecision(10) << system.time() << ',' << k
            << ',' << x.z << ',' << v.x << ',' << (v.x - ub) << ',' << fc.z << ','
            << c.normal_force.z << ',' << c.tangential_force.z << ',' << spring << ','
            << c.n_contacts << '\n';
        }
    }
}

void IntruderMonitor::sample_voronoi(const DemSystem &system)
{
  const ParticleState &p = system.particles();
  const std::size_t ni = intruders_.size();
  std::vector<std::size_t> idx(ni);
  intruder_x_.resize(ni);
  for (std::size_t k = 0; k < ni; ++k)
    {
      idx[k] = system.tracked_index(slot_of(system, intruders_[k].id));
      intruder_x_[k] = p.position[idx[k]];
    }
  // Bulk: flowing particles that are no intruder, outside the exclusion zone.
  const auto bulk = [&](std::size_t i) {
    return !p.fixed[i] && std::find(idx.begin(), idx.end(), i) == idx.end() &&
           !excluded(system, p.position[i]);
  };
  for (std::size_t k = 0; k < ni; ++k)
    {
      const Intruder &in = intruders_[k];
      const LocalPacking f =
        local_packing(p.position, p.radius, system.domain(), idx[k], in.volume,
                      options_.voronoi_margin, options_.phi_slab_half_width, bulk);
      if (!std::isnan(f.phi_p))
        acc_[k][q_phi_p].add(f.phi_p);
      if (!std::isnan(f.phi_bulk))
        acc_[k][q_phi_bulk].add(f.phi_bulk);
      if (!std::isnan(f.phi_p) && !std::isnan(f.phi_bulk))
        acc_[k][q_fb].add(f.phi_bulk / f.phi_p * in.weight_z);
    }
}

IntruderResult IntruderMonitor::result(std::size_t k) const
{
  const auto &a = acc_.at(k);
  IntruderResult r;
  r.weight_z = intruders_[k].weight_z;
  r.z = estimate_of(a[q_z]);
  r.lag = estimate_of(a[q_lag]);
  r.spring = estimate_of(a[q_fsp]);
  r.fcz = estimate_of(a[q_fcz]);
  r.fnz = estimate_of(a[q_fnz]);
  r.ftz = estimate_of(a[q_ftz]);
  r.fb = estimate_of(a[q_fb]);
  r.lift = difference(r.fcz, r.fb);
  r.coordination = estimate_of(a[q_coordination]);
  r.contact_probability = estimate_of(a[q_contact]);
  r.phi_p = estimate_of(a[q_phi_p]);
  r.phi_bulk = estimate_of(a[q_phi_bulk]);
  r.wy = estimate_of(a[q_wy]);
  const double g = r.weight_z;
  r.fc_over_fgz = {r.fcz.mean / g, r.fcz.ci95 / g};
  r.fb_over_fgz = {r.fb.mean / g, r.fb.ci95 / g};
  r.lift_over_fgz = {r.lift.mean / g, r.lift.ci95 / g};
  const Estimate sum{r.fcz.mean + r.spring.mean, std::hypot(r.fcz.ci95, r.spring.ci95)};
  r.balance = {sum.mean - g, sum.ci95};
  r.n_samples = a[q_z].count();
  r.n_voronoi_samples = a[q_phi_p].count();
  for (unsigned int q : {q_z, q_fcz, q_fsp, q_lag})
    {
      const double r1 = a[q].batch_lag1_autocorrelation();
      if (r1 > r.worst_batch_lag1)
        r.worst_batch_lag1 = r1;
    }
  return r;
}

void IntruderMonitor::write_csv(std::ostream &out) const
{
  out << "intruder,S,D,M,mode,k_s,z0,quantity,mean,ci95,n_samples,n_batches,batch_size,"
         "batch_lag1,variance\n";
  out << std::setprecision(10);
  for (std::size_t k = 0; k < intruders_.size(); ++k)
    {
      const IntruderSpec &s = intruders_[k].spec;
      auto prefix = [&]() -> std::ostream & {
        return out << k << ',' << s.size_ratio << ',' << s.density_ratio << ','
                   << s.friction_ratio << ',' << to_string(s.motion) << ','
                   << (s.motion == IntruderMotion::tethered
                         ? s.spring_stiffness
                         : (s.motion == IntruderMotion::z_fixed
                              ? std::numeric_limits<double>::infinity()
                              : 0.0))
                   << ',' << s.position.z << ',';
      };
      for (unsigned int q = 0; q < n_quantities; ++q)
        {
          const BatchMeans &b = acc_[k][q];
          prefix() << names[q] << ',' << b.mean() << ',' << b.ci95() << ',' << b.count() << ','
                   << b.n_batches() << ',' << b.batch_size() << ','
                   << b.batch_lag1_autocorrelation() << ',' << b.variance() << '\n';
        }
      const IntruderResult r = result(k);
      auto derived = [&](const char *name, const Estimate &e, std::uint64_t n) {
        prefix() << name << ',' << e.mean << ',' << e.ci95 << ',' << n << ",,,,\n";
      };
      derived("F_gz", {r.weight_z, 0.0}, 0);
      derived("F_c_over_F_gz", r.fc_over_fgz, r.n_samples);
      derived("F_b_over_F_gz", r.fb_over_fgz, r.n_voronoi_samples);
      derived("F_L", r.lift, r.n_samples);
      derived("F_L_over_F_gz", r.lift_over_fgz, r.n_samples);
      derived("balance_F_cz_plus_F_sp_minus_F_gz", r.balance, r.n_samples);
    }
}

void IntruderMonitor::write_profile_csv(std::ostream &out) const
{
  out << "z,u_x,ci95,particles_per_sample,n_samples\n" << std::setprecision(10);
  for (std::size_t b = 0; b < profile_.size(); ++b)
    {
      if (profile_[b].count() == 0)
        continue;
      out << profile_origin_ + (b + 0.5) * options_.profile_bin_width << ','
          << profile_[b].mean() << ',' << profile_[b].ci95() << ','
          << profile_count_sum_[b] / static_cast<double>(n_profile_samples_) << ','
          << profile_[b].count() << '\n';
    }
}

void IntruderMonitor::save(BinaryWriter &out) const
{
  out.tag("MONITOR ");
  out.vector(intruders_);
  out.value(options_);
  for (const auto &a : acc_)
    for (const auto &b : a)
      b.save(out);
  out.value(profile_origin_);
  out.value<std::uint8_t>(profile_origin_set_ ? 1 : 0);
  out.value<std::uint64_t>(profile_.size());
  for (const auto &b : profile_)
    b.save(out);
  out.vector(profile_count_sum_);
  out.value(n_profile_samples_);
}

void IntruderMonitor::load(BinaryReader &in)
{
  in.tag("MONITOR ");
  in.vector(intruders_);
  in.value(options_);
  acc_.assign(intruders_.size(), {});
  for (auto &a : acc_)
    for (auto &b : a)
      b.load(in);
  in.value(profile_origin_);
  profile_origin_set_ = in.value<std::uint8_t>() != 0;
  const auto nb = in.value<std::uint64_t>();
  if (nb > (1u << 24))
    in.fail("implausible number of profile bins");
  profile_.assign(nb, {});
  for (auto &b : profile_)
    b.load(in);
  in.vector(profile_count_sum_);
  in.value(n_profile_samples_);
  if (profile_count_sum_.size() != profile_.size())
    in.fail("inconsistent velocity profile");
}
} // namespace granflow::dem

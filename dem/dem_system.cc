#include "dem/dem_system.h"

#include "dem/binary_io.h"

#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

namespace granflow::dem
{
namespace
{
constexpr std::uint32_t absent = std::numeric_limits<std::uint32_t>::max();

std::string blow_up_message(std::uint64_t step, std::int64_t id, const std::string &cause,
                            double time_step)
{
  std::ostringstream s;
  s << "granflow::dem: blow-up at step " << step << ", particle id " << id << ": " << cause;
  if (time_step > 0.0)
    s << ". The time step dt = " << time_step
      << " is likely too large for the contacts: lower Particles/Time step (at most t_c/50, "
         "0 selects it) or lengthen Contact/Contact duration, and check that no particles "
         "start overlapping and that no driving (a plate or wall Velocity, an Angular "
         "velocity) moves a particle by more than a small part of its size per step";
  return s.str();
}
} // namespace

BlowUpError::BlowUpError(std::uint64_t step_, std::int64_t particle_id_, const std::string &cause_,
                         double time_step)
  : std::runtime_error(blow_up_message(step_, particle_id_, cause_, time_step)), step(step_),
    particle_id(particle_id_), cause(cause_)
{}

DemSystem::DemSystem(ParticleState particles, const Domain &domain, const SpeciesTable &species,
                     const DemSettings &settings)
  : p_(std::move(particles)), domain_(domain), species_(species), settings_(settings),
    list_(settings.skin, settings.level_ratio)
{
  if (!(settings_.time_step > 0.0))
    throw std::invalid_argument("granflow::dem: time step must be positive");
  if (!(settings_.skin >= 0.0))
    throw std::invalid_argument("granflow::dem: skin must be non-negative");
  for (auto s : p_.species)
    if (s >= species_.n_species())
      throw std::invalid_argument("granflow::dem: particle species " + std::to_string(s) +
                                  " has no entry in the species table");
  for (int d = 0; d < 3; ++d)
    if (domain_.periodic[d] && !(domain_.length(d) > 0.0))
      throw std::invalid_argument("granflow::dem: periodic direction needs hi > lo");
}

void DemSystem::add_wall(const PlaneWall &wall)
{
  PlaneWall w = wall;
  const double len = norm(w.normal);
  if (!(len > 0.0))
    throw std::invalid_argument("granflow::dem: wall normal must be non-zero");
  w.normal *= 1.0 / len;
  walls_.push_back(w);
  wall_velocity_.emplace_back();
  wall_force_.emplace_back();
  wall_history_.emplace_back(p_.size(), Vec3{});
  wall_candidates_.emplace_back();
  needs_setup_ = true;
}

void DemSystem::move_wall(std::size_t w, const Vec3 &point, const Vec3 &velocity)
{
  if (w >= walls_.size() || !is_finite(point) || !is_finite(velocity))
    throw std::invalid_argument("granflow::dem: move_wall needs an existing wall and a finite "
                                "point and velocity");
  walls_[w].point = point;
  wall_velocity_[w] = velocity;
}

void DemSystem::add_vertical_tether(std::int64_t id, double stiffness, double z0)
{
  if (!(stiffness > 0.0) || !std::isfinite(z0))
    throw std::invalid_argument("granflow::dem: a vertical tether needs a positive stiffness "
                                "and a finite height");
  std::size_t i = 0;
  while (i < p_.size() && p_.id[i] != id)
    ++i;
  if (i == p_.size())
    throw std::invalid_argument("granflow::dem: no particle with id " + std::to_string(id) +
                                " to tether");
  if (p_.fixed[i])
    throw std::invalid_argument("granflow::dem: particle " + std::to_string(id) +
                                " is fixed and cannot be tethered");
  for (const auto &t : tethers_)
    if (t.id == id)
      throw std::invalid_argument("granflow::dem: particle " + std::to_string(id) +
                                  " is tethered twice");
  if (std::isinf(stiffness))
    {
      p_.position[i].z = z0;
      p_.velocity[i].z = 0.0;
    }
  VerticalTether t;
  t.id = id;
  t.stiffness = stiffness;
  t.z0 = z0;
  tethers_.push_back(t);
  needs_setup_ = true;
}

void DemSystem::release_tether(std::int64_t id)
{
  const auto it = std::find_if(tethers_.begin(), tethers_.end(),
                               [id](const VerticalTether &t) { return t.id == id; });
  if (it == tethers_.end())
    throw std::invalid_argument("granflow::dem: particle " + std::to_string(id) +
                                " is not tethered and cannot be released");
  const auto t = static_cast<std::size_t>(it - tethers_.begin());
  tethers_.erase(it);
  if (t < tether_index_.size())
    tether_index_.erase(tether_index_.begin() + static_cast<std::ptrdiff_t>(t));
}

void DemSystem::track_particle(std::int64_t id)
{
  if (std::find(tracked_ids_.begin(), tracked_ids_.end(), id) != tracked_ids_.end())
    return;
  if (std::find(p_.id.begin(), p_.id.end(), id) == p_.id.end())
    throw std::invalid_argument("granflow::dem: no particle with id " + std::to_string(id) +
                                " to track");
  tracked_ids_.push_back(id);
  tracked_summary_.emplace_back();
  needs_setup_ = true;
}

void DemSystem::locate_tethered_and_tracked()
{
  if (tethers_.empty() && tracked_ids_.empty())
    return;
  const std::size_t n = p_.size();
  const std::size_t n_own = n_owned();
  // On several ranks a tethered or tracked particle is handled by its owner.
  auto index_of = [&](std::int64_t id) {
    for (std::size_t i = 0; i < n_own; ++i)
      if (p_.id[i] == id)
        return static_cast<std::uint32_t>(i);
    if (exchange_)
      return absent;
    throw std::runtime_error("granflow::dem: tethered or tracked particle " +
                             std::to_string(id) + " is no longer in the system");
  };
  tether_index_.resize(tethers_.size());
  for (std::size_t t = 0; t < tethers_.size(); ++t)
    tether_index_[t] = index_of(tethers_[t].id);
  tracked_index_.resize(tracked_ids_.size());
  tracked_entries_.assign(tracked_ids_.size(), {});
  if (tracked_ids_.empty())
    return;
  // slot + 1 per index (0: not tracked); one pass over the list per rebuild.
  std::vector<std::uint32_t> slot_of(n, 0u);
  for (std::size_t s = 0; s < tracked_ids_.size(); ++s)
    {
      tracked_index_[s] = index_of(tracked_ids_[s]);
      if (tracked_index_[s] != absent)
        slot_of[tracked_index_[s]] = static_cast<std::uint32_t>(s + 1);
    }
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  for (std::uint32_t i = 0; i < n; ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t j = ent[k] & NeighbourList::index_mask;
        if (slot_of[i])
          tracked_entries_[slot_of[i] - 1].emplace_back(i, k);
        if (slot_of[j] && j != i)
          tracked_entries_[slot_of[j] - 1].emplace_back(i, k);
      }
}

void DemSystem::apply_tethers()
{
  for (std::size_t t = 0; t < tethers_.size(); ++t)
    {
      VerticalTether &tether = tethers_[t];
      const std::uint32_t i = tether_index_[t];
      if (i == absent)
        continue;
      if (std::isinf(tether.stiffness))
        {
          tether.force = -p_.force[i].z;
          p_.force[i].z = 0.0;
        }
      else
        {
          tether.force = -tether.stiffness * (p_.position[i].z - tether.z0);
          p_.force[i].z += tether.force;
        }
    }
}

void DemSystem::summarise_tracked()
{
  const Vec3 *x = p_.position.data();
  const Vec3 *v = p_.velocity.data();
  const Vec3 *w = p_.angular_velocity.data();
  const double *rad = p_.radius.data();
  const std::uint32_t *ent = list_.entries();
  const Vec3 *hist = list_.history();
  const auto &shift = list_.image_shifts();
  for (std::size_t s = 0; s < tracked_ids_.size(); ++s)
    {
      ContactSummary sum;
      const std::uint32_t me = tracked_index_[s];
      if (me == absent)
        {
          tracked_summary_[s] = sum;
          continue;
        }
      // Re-evaluates each contact from the history the force loop just stored,
      // without advancing it: the same forces to round-off.
      for (const auto &[i, k] : tracked_entries_[s])
        {
          const std::uint32_t e = ent[k];
          const std::uint32_t j = e & NeighbourList::index_mask;
          const Vec3 d = x[i] - (x[j] + shift[e >> NeighbourList::index_bits]);
          const double rsq = norm_squared(d);
          const double rsum = rad[i] + rad[j];
          if (rsq >= rsum * rsum)
            continue;
          const double r = std::sqrt(rsq);
          const Vec3 nrm = (1.0 / r) * d;
          Vec3 xi = hist[k];
          double fn;
          Vec3 ft;
          contact_force(species_(p_.species[i], p_.species[j]), nrm, rsum - r, v[i] - v[j],
                        rad[i] * w[i] + rad[j] * w[j], 0.0, xi, fn, ft);
          if (i == me)
            {
              sum.normal_force += fn * nrm;
              sum.tangential_force += ft;
              sum.torque -= rad[i] * cross(nrm, ft);
            }
          else
            {
              sum.normal_force -= fn * nrm;
              sum.tangential_force -= ft;
              sum.torque -= rad[j] * cross(nrm, ft);
            }
          ++sum.n_contacts;
        }
      for (std::size_t wi_ = 0; wi_ < walls_.size(); ++wi_)
        {
          const PlaneWall &wall = walls_[wi_];
          const double dist = dot(x[me] - wall.point, wall.normal);
          if (dist >= rad[me])
            continue;
          Vec3 xi = wall_history_[wi_][me];
          double fn;
          Vec3 ft;
          contact_force(wall.constants, wall.normal, rad[me] - dist, v[me] - wall_velocity_[wi_],
                        rad[me] * w[me], 0.0, xi, fn, ft);
          sum.normal_force += fn * wall.normal;
          sum.tangential_force += ft;
          sum.torque -= rad[me] * cross(wall.normal, ft);
          ++sum.n_contacts;
        }
      tracked_summary_[s] = sum;
    }
}

void DemSystem::set_group_velocity(unsigned int species, const Vec3 &velocity)
{
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.fixed[i] && p_.species[i] == species)
      {
        p_.velocity[i] = velocity;
        p_.angular_velocity[i] = Vec3{};
      }
}

void DemSystem::set_group_rotation(unsigned int species, double omega_z)
{
  if (!std::isfinite(omega_z))
    throw std::invalid_argument("granflow::dem: a group rotation needs a finite rate");
  GroupRotation *g = nullptr;
  for (auto &r : group_rotations_)
    if (r.species == species)
      g = &r;
  if (!g)
    {
      group_rotations_.push_back({species, 0, 0.0});
      g = &group_rotations_.back();
    }
  g->omega_z = omega_z;
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.fixed[i] && p_.species[i] == species)
      {
        const Vec3 &x = p_.position[i];
        p_.velocity[i] = {-omega_z * x.y, omega_z * x.x, 0.0};
        p_.angular_velocity[i] = {0.0, 0.0, omega_z};
      }
  if (!needs_setup_)
    collect_rotating(n_owned());
}

void DemSystem::collect_rotating(std::size_t n)
{
  rotating_index_.clear();
  for (const auto &g : group_rotations_)
    if (g.omega_z != 0.0)
      for (std::size_t i = 0; i < n; ++i)
        if (p_.fixed[i] && p_.species[i] == g.species)
          rotating_index_.push_back(static_cast<std::uint32_t>(i));
}

double DemSystem::turn_rotating_groups(std::size_t n, double dt)
{
  double d2_max = 0.0;
  if (rotating_index_.empty())
    return d2_max;
  for (const auto &g : group_rotations_)
    {
      if (g.omega_z == 0.0)
        continue;
      const double c = std::cos(g.omega_z * dt), sn = std::sin(g.omega_z * dt);
      for (const std::uint32_t i : rotating_index_)
        {
          if (i >= n || p_.species[i] != g.species)
            continue;
          Vec3 &x = p_.position[i];
          // Back to where the step started, then along the circle.
          x = rotate_about_z(x - dt * p_.velocity[i], c, sn);
          p_.velocity[i] = {-g.omega_z * x.y, g.omega_z * x.x, 0.0};
          d2_max = std::max(d2_max, norm_squared(x - position_at_build_[i]));
        }
    }
  return d2_max;
}

ParticleState &DemSystem::modify_particles()
{
  needs_setup_ = true;
  return p_;
}

void DemSystem::blow_up(std::uint32_t i, const std::string &cause) const
{
  throw BlowUpError(steps_ + 1, p_.id[i], cause, settings_.time_step);
}

void DemSystem::set_exchange(std::shared_ptr<ParticleExchange> exchange)
{
  if (!exchange)
    throw std::invalid_argument("granflow::dem: set_exchange needs an exchange");
  exchange_ = std::move(exchange);
  if (loaded_parallel_)
    {
      // Continue a parallel checkpoint exactly: same decomposition, same
      // arrays, same list; only the engine's own state is rebuilt.
      // The rank files are written one by one: a crash in between leaves a
      // set of different steps.
      const double step = static_cast<double>(steps_);
      if (exchange_->max(step) != -exchange_->max(-step))
        throw std::runtime_error("granflow::dem: the ranks' checkpoint files hold different "
                                 "steps (a run stopped while writing them)");
      exchange_->restore(p_, n_owned_, position_at_build_, loaded_exchange_state_);
      loaded_parallel_ = false;
      loaded_exchange_state_.clear();
      locate_tethered_and_tracked();
    }
  else
    {
      // Every rank holds the full system; the first rebuild distributes it.
      n_owned_ = p_.size();
      last_partition_step_ = steps_;
      needs_setup_ = true;
    }
}

bool DemSystem::owns_tether(std::size_t t) const
{
  return !exchange_ || (t < tether_index_.size() && tether_index_[t] != absent);
}

bool DemSystem::owns_tracked(std::size_t slot) const
{
  return !exchange_ || (slot < tracked_index_.size() && tracked_index_[slot] != absent);
}

void DemSystem::global_sum(double *values, unsigned int n) const
{
  if (exchange_)
    exchange_->sum(values, n);
}

double DemSystem::global_max(double local) const
{
  return exchange_ ? exchange_->max(local) : local;
}

std::size_t DemSystem::n_free_global() const
{
  std::size_t n = 0;
  for (std::size_t i = 0; i < n_owned(); ++i)
    n += p_.fixed[i] == 0;
  double c = static_cast<double>(n);
  global_sum(&c, 1);
  return static_cast<std::size_t>(c + 0.5);
}

std::unique_ptr<DemSystem> DemSystem::gather_snapshot() const
{
  if (!exchange_)
    return nullptr;
  // Owned particles of every rank, 16 numbers each (ids are exact in a
  // double below 2^53).
  constexpr std::size_t width = 16;
  const std::size_t n_own = n_owned();
  std::vector<double> local;
  local.reserve(width * n_own);
  for (std::size_t i = 0; i < n_own; ++i)
    {
      for (const Vec3 *v : {&p_.position[i], &p_.velocity[i], &p_.angular_velocity[i]})
        local.insert(local.end(), {v->x, v->y, v->z});
      local.insert(local.end(), {p_.radius[i], p_.mass[i], p_.inverse_mass[i],
                                 p_.inverse_inertia[i], static_cast<double>(p_.species[i]),
                                 static_cast<double>(p_.fixed[i]),
                                 static_cast<double>(p_.id[i])});
    }
  // Tether forces and tracked summaries: the owner contributes, others 0.
  std::vector<double> owned_values;
  for (std::size_t t = 0; t < tethers_.size(); ++t)
    owned_values.push_back(owns_tether(t) ? tethers_[t].force : 0.0);
  for (std::size_t s = 0; s < tracked_ids_.size(); ++s)
    {
      const bool mine = owns_tracked(s);
      const ContactSummary &c = tracked_summary_[s];
      for (const Vec3 *v : {&c.normal_force, &c.tangential_force, &c.torque})
        owned_values.insert(owned_values.end(),
                            {mine ? v->x : 0.0, mine ? v->y : 0.0, mine ? v->z : 0.0});
      owned_values.push_back(mine ? static_cast<double>(c.n_contacts) : 0.0);
    }
  if (!owned_values.empty())
    exchange_->sum(owned_values.data(), static_cast<unsigned int>(owned_values.size()));
  const std::vector<double> all = exchange_->gather_to_root(local);
  if (exchange_->rank() != 0)
    return nullptr;

  const std::size_t n = all.size() / width;
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i)
    order[i] = static_cast<std::uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return all[width * a + 15] < all[width * b + 15];
  });
  ParticleState q;
  for (const std::uint32_t k : order)
    {
      const double *r = &all[width * k];
      q.position.push_back({r[0], r[1], r[2]});
      q.velocity.push_back({r[3], r[4], r[5]});
      q.angular_velocity.push_back({r[6], r[7], r[8]});
      q.force.push_back({});
      q.torque.push_back({});
      q.radius.push_back(r[9]);
      q.mass.push_back(r[10]);
      q.inverse_mass.push_back(r[11]);
      q.inverse_inertia.push_back(r[12]);
      q.species.push_back(static_cast<std::uint16_t>(r[13]));
      q.fixed.push_back(static_cast<std::uint8_t>(r[14]));
      q.id.push_back(static_cast<std::int64_t>(r[15]));
    }
  auto snap = std::make_unique<DemSystem>(std::move(q), domain_, species_, settings_);
  snap->walls_ = walls_;
  snap->wall_velocity_ = wall_velocity_;
  snap->wall_force_.assign(walls_.size(), Vec3{});
  snap->tethers_ = tethers_;
  snap->tracked_ids_ = tracked_ids_;
  snap->tracked_summary_.assign(tracked_ids_.size(), ContactSummary{});
  std::size_t o = 0;
  for (std::size_t t = 0; t < tethers_.size(); ++t)
    snap->tethers_[t].force = owned_values[o++];
  for (std::size_t s = 0; s < tracked_ids_.size(); ++s)
    {
      ContactSummary &c = snap->tracked_summary_[s];
      for (Vec3 *v : {&c.normal_force, &c.tangential_force, &c.torque})
        {
          v->x = owned_values[o++];
          v->y = owned_values[o++];
          v->z = owned_values[o++];
        }
      c.n_contacts = static_cast<unsigned int>(owned_values[o++] + 0.5);
    }
  snap->tracked_index_.resize(tracked_ids_.size());
  for (std::size_t s = 0; s < tracked_ids_.size(); ++s)
    {
      const auto it = std::find(snap->p_.id.begin(), snap->p_.id.end(), tracked_ids_[s]);
      if (it == snap->p_.id.end())
        throw std::runtime_error("granflow::dem: tracked particle " +
                                 std::to_string(tracked_ids_[s]) + " is on no rank");
      snap->tracked_index_[s] = static_cast<std::uint32_t>(it - snap->p_.id.begin());
    }
  snap->steps_ = steps_;
  snap->time_ = time_;
  snap->n_rebuilds_ = n_rebuilds_;
  return snap;
}

void DemSystem::setup()
{
  if (domain_.is_wedge() && !exchange_)
    throw std::invalid_argument("granflow::dem: a wedge domain needs its images: "
                                "set_exchange(std::make_shared<WedgeExchange>())");
  for (auto &h : wall_history_)
    h.resize(p_.size(), Vec3{});
  rebuild();
  compute_forces(0.0);
  needs_setup_ = false;
}

void DemSystem::rebuild_distributed()
{
  const std::size_t n_own = n_owned();
  check_finite(n_own);

  // Springs by id pairs: this rank's own first (they win over the copies
  // that previous owners of immigrated particles send, see below).
  std::vector<HistoryRecord> saved = saved_pair_history();
  for (std::size_t w = 0; w < walls_.size(); ++w)
    for (std::size_t i = 0; i < n_own && i < wall_history_[w].size(); ++i)
      {
        const Vec3 &h = wall_history_[w][i];
        if (h.x != 0.0 || h.y != 0.0 || h.z != 0.0)
          saved.push_back({p_.id[i], -1 - static_cast<std::int64_t>(w),
                           spring_frame(h, p_.position[i], true)});
      }

  for (std::size_t i = 0; i < n_own; ++i)
    {
      domain_.wrap(p_.position[i]);
      if (const int k = domain_.wedge_turns(p_.position[i]))
        domain_.turn(p_.position[i], p_.velocity[i], p_.angular_velocity[i], k);
    }

  // The widest listed pair: two fixed particles are never listed, so a pair
  // has at least one flowing member (chute: 0.5 + 0.85 + skin instead of
  // twice the base's 0.85 + skin: an 18 % thinner ghost layer, measured
  // 3 % faster on 2 ranks).
  double r_free = 0.0, r_fixed = 0.0;
  for (std::size_t i = 0; i < n_own; ++i)
    (p_.fixed[i] ? r_fixed : r_free) = std::max(p_.fixed[i] ? r_fixed : r_free, p_.radius[i]);
  r_free = exchange_->max(r_free);
  r_fixed = exchange_->max(r_fixed);
  const double range = r_free + std::max(r_free, r_fixed) + settings_.skin;
  const bool repartition = settings_.repartition_every > 0 &&
                           steps_ >= last_partition_step_ + settings_.repartition_every;
  if (repartition)
    last_partition_step_ = steps_;
  exchange_->redistribute(p_, n_owned_, saved, domain_, range, repartition);

  const std::size_t n_new = p_.size();
  std::vector<std::uint32_t> order = list_.spatial_order(p_, domain_, 0, n_owned_);
  const std::vector<std::uint32_t> ghost_order =
    list_.spatial_order(p_, domain_, n_owned_, n_new);
  order.insert(order.end(), ghost_order.begin(), ghost_order.end());
  p_.permute(order);
  exchange_->permuted(order);

  list_.build(p_, domain_, n_owned_);
  attach_pair_history(saved);

  // Wall springs of owned particles; the first record of a particle wins.
  std::unordered_map<std::int64_t, std::uint32_t> index_of;
  index_of.reserve(2 * n_owned_);
  for (std::size_t i = 0; i < n_owned_; ++i)
    index_of.emplace(p_.id[i], static_cast<std::uint32_t>(i));
  for (auto &h : wall_history_)
    h.assign(n_new, Vec3{});
  std::vector<std::uint8_t> filled(walls_.size() * n_owned_, 0);
  for (const HistoryRecord &s : saved)
    {
      if (s.b >= 0)
        continue;
      const std::size_t w = static_cast<std::size_t>(-1 - s.b);
      const auto ia = index_of.find(s.a);
      if (w >= walls_.size() || ia == index_of.end() || filled[w * n_owned_ + ia->second])
        continue;
      filled[w * n_owned_ + ia->second] = 1;
      wall_history_[w][ia->second] = spring_frame(s.xi, p_.position[ia->second], false);
    }

  finish_rebuild(n_owned_);
}

void DemSystem::rebuild()
{
  if (exchange_)
    {
      rebuild_distributed();
      return;
    }
  const std::size_t n = p_.size();
  check_finite(n);

  // Contact history survives re-sorting keyed by particle-id pairs, never
  // by index.
  const std::vector<HistoryRecord> saved = saved_pair_history();

  for (auto &x : p_.position)
    domain_.wrap(x);

  const auto order = list_.spatial_order(p_, domain_);
  p_.permute(order);
  std::vector<Vec3> scratch(n);
  for (auto &h : wall_history_)
    {
      for (std::size_t i = 0; i < n; ++i)
        scratch[i] = h[order[i]];
      h.swap(scratch);
    }

  list_.build(p_, domain_);
  attach_pair_history(saved);

  finish_rebuild(n);
}

void DemSystem::check_finite(std::size_t n) const
{
  for (std::size_t i = 0; i < n; ++i)
    if (!is_finite(p_.position[i]) || !is_finite(p_.velocity[i]) ||
        !is_finite(p_.angular_velocity[i]))
      blow_up(static_cast<std::uint32_t>(i), "non-finite position or velocity");
}

std::vector<HistoryRecord> DemSystem::saved_pair_history() const
{
  std::vector<HistoryRecord> saved;
  if (list_.n_particles() != p_.size())
    return saved;
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  const Vec3 *hist = list_.history();
  const auto &shift = list_.image_shifts();
  for (std::size_t i = 0; i < p_.size(); ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      if (hist[k].x != 0.0 || hist[k].y != 0.0 || hist[k].z != 0.0)
        {
          const std::uint32_t j = ent[k] & NeighbourList::index_mask;
          Vec3 xi = hist[k];
          if (domain_.is_wedge())
            xi = spring_frame(xi,
                              0.5 * (p_.position[i] + p_.position[j] +
                                     shift[ent[k] >> NeighbourList::index_bits]),
                              true);
          saved.push_back({p_.id[i], p_.id[j], xi});
        }
  return saved;
}

Vec3 DemSystem::spring_frame(const Vec3 &xi, const Vec3 &m, bool to_local) const
{
  if (!domain_.is_wedge())
    return xi;
  // The contact's azimuth; a wedge keeps every particle off the axis.
  const double r = std::hypot(m.x, m.y);
  const double c = m.x / r, s = m.y / r;
  return rotate_about_z(xi, c, to_local ? -s : s);
}

void DemSystem::attach_pair_history(const std::vector<HistoryRecord> &saved)
{
  if (saved.empty())
    return;
  // Unordered id pair -> spring as seen from the smaller id.
  struct PairHash
  {
    std::size_t operator()(const std::pair<std::int64_t, std::int64_t> &k) const
    {
      return std::hash<std::int64_t>()(k.first * 0x9e3779b97f4a7c15ll ^ k.second);
    }
  };
  std::unordered_map<std::pair<std::int64_t, std::int64_t>, Vec3, PairHash> spring;
  spring.reserve(2 * saved.size());
  for (const HistoryRecord &s : saved)
    if (s.b >= 0)
      spring.emplace(std::make_pair(std::min(s.a, s.b), std::max(s.a, s.b)),
                     s.a < s.b ? s.xi : -s.xi);
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  Vec3 *hist = list_.history();
  const auto &shift = list_.image_shifts();
  for (std::size_t i = 0; i < p_.size(); ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t j = ent[k] & NeighbourList::index_mask;
        const std::int64_t a = p_.id[i], b = p_.id[j];
        const auto it = spring.find(std::make_pair(std::min(a, b), std::max(a, b)));
        if (it == spring.end())
          continue;
        const Vec3 xi = a < b ? it->second : -it->second;
        hist[k] = domain_.is_wedge()
                    ? spring_frame(xi,
                                   0.5 * (p_.position[i] + p_.position[j] +
                                          shift[ent[k] >> NeighbourList::index_bits]),
                                   false)
                    : xi;
      }
}

void DemSystem::finish_rebuild(std::size_t n_integrated)
{
  // Wall candidates among the first n_integrated (owned) particles; a
  // particle out of a wall's reach loses its spring on that wall.
  for (std::size_t w = 0; w < walls_.size(); ++w)
    {
      auto &cand = wall_candidates_[w];
      cand.clear();
      for (std::size_t i = 0; i < n_integrated; ++i)
        {
          if (p_.fixed[i])
            continue;
          const double d = dot(p_.position[i] - walls_[w].point, walls_[w].normal);
          if (d < p_.radius[i] + settings_.skin)
            cand.push_back(static_cast<std::uint32_t>(i));
          else
            wall_history_[w][i] = Vec3{};
        }
    }

  collect_rotating(n_integrated);
  position_at_build_ = p_.position;
  ++n_rebuilds_;
  locate_tethered_and_tracked();
}

void DemSystem::compute_forces(double dt_history)
{
  const std::size_t n = p_.size();
  Vec3 *__restrict f = p_.force.data();
  Vec3 *__restrict t = p_.torque.data();
  const Vec3 *__restrict x = p_.position.data();
  const Vec3 *__restrict v = p_.velocity.data();
  const Vec3 *__restrict w = p_.angular_velocity.data();
  const double *__restrict rad = p_.radius.data();
  const double *__restrict mass = p_.mass.data();
  const std::uint8_t *__restrict fix = p_.fixed.data();
  const std::uint16_t *__restrict spec = p_.species.data();
  const Vec3 g = settings_.gravity;
  for (std::size_t i = 0; i < n; ++i)
    {
      const double m = fix[i] ? 0.0 : mass[i];
      f[i] = m * g;
      t[i] = Vec3{};
    }

  const double max_frac = settings_.max_overlap_fraction;
  const std::uint32_t *__restrict off = list_.offsets();
  const std::uint32_t *__restrict ent = list_.entries();
  Vec3 *__restrict hist = list_.history();
  const auto &shift = list_.image_shifts();
  for (std::size_t i = 0; i < n; ++i)
    {
      const Vec3 xi = x[i], vi = v[i], wi = w[i];
      const double ri = rad[i];
      const unsigned int si = spec[i];
      Vec3 fi{}, ti{};
      for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
        {
          const std::uint32_t e = ent[k];
          const std::uint32_t j = e & NeighbourList::index_mask;
          // Most entries have no periodic image: skip the zero shift (a
          // well-predicted branch, 0.7 % faster on the chute; the same
          // arithmetic as xi - (x_j + shift), bit for bit).
          const std::uint32_t code = e >> NeighbourList::index_bits;
          const Vec3 d =
            code == NeighbourList::no_shift_code ? xi - x[j] : xi - (x[j] + shift[code]);
          const double rsq = norm_squared(d);
          const double rj = rad[j];
          const double rsum = ri + rj;
          if (rsq >= rsum * rsum)
            {
              hist[k] = Vec3{};
              continue;
            }
          const double r = std::sqrt(rsq);
          const double delta = rsum - r;
          if (!(delta <= max_frac * std::min(ri, rj)))
            {
              std::ostringstream s;
              s << "overlap " << delta << " with particle id " << p_.id[j] << " exceeds "
                << max_frac << " of the smaller radius " << std::min(ri, rj) << " (at ("
                << xi.x << ", " << xi.y << ", " << xi.z << ") and (" << x[j].x << ", "
                << x[j].y << ", " << x[j].z << ")" << (fix[j] ? ", the second fixed" : "")
                << ")";
              blow_up(static_cast<std::uint32_t>(i), s.str());
            }
          const Vec3 nrm = (1.0 / r) * d;
          double fn;
          Vec3 ft;
          const Vec3 fc = contact_force(species_(si, spec[j]), nrm, delta, vi - v[j],
                                        ri * wi + rj * w[j], dt_history, hist[k], fn, ft);
          fi += fc;
          f[j] -= fc;
          const Vec3 tq = cross(nrm, ft);
          ti -= ri * tq;
          t[j] -= rj * tq;
        }
      f[i] += fi;
      t[i] += ti;
    }

  for (std::size_t wi_ = 0; wi_ < walls_.size(); ++wi_)
    {
      const PlaneWall &wall = walls_[wi_];
      const Vec3 u = wall_velocity_[wi_];
      Vec3 on_wall;
      Vec3 *wh = wall_history_[wi_].data();
      for (const std::uint32_t i : wall_candidates_[wi_])
        {
          const double dist = dot(x[i] - wall.point, wall.normal);
          if (dist >= rad[i])
            {
              wh[i] = Vec3{};
              continue;
            }
          const double delta = rad[i] - dist;
          if (!(delta <= max_frac * rad[i]))
            {
              std::ostringstream s;
              s << "overlap " << delta << " with wall " << wi_ << " exceeds " << max_frac
                << " of its radius " << rad[i];
              blow_up(i, s.str());
            }
          double fn;
          Vec3 ft;
          const Vec3 fc = contact_force(wall.constants, wall.normal, delta, v[i] - u,
                                        rad[i] * w[i], dt_history, wh[i], fn, ft);
          f[i] += fc;
          on_wall -= fc;
          t[i] -= rad[i] * cross(wall.normal, ft);
        }
      wall_force_[wi_] = on_wall;
    }
  if (has_rolling_resistance())
    apply_rolling_resistance();
  if (!tethers_.empty())
    apply_tethers();
  if (!tracked_ids_.empty())
    summarise_tracked();
}

bool DemSystem::has_rolling_resistance() const
{
  for (unsigned int a = 0; a < species_.n_species(); ++a)
    for (unsigned int b = a; b < species_.n_species(); ++b)
      if (species_(a, b).mu_roll > 0.0)
        return true;
  for (const auto &wall : walls_)
    if (wall.constants.mu_roll > 0.0)
      return true;
  return false;
}

void DemSystem::apply_rolling_resistance()
{
  const std::size_t n = p_.size();
  Vec3 *t = p_.torque.data();
  const Vec3 *x = p_.position.data();
  const Vec3 *v = p_.velocity.data();
  const Vec3 *w = p_.angular_velocity.data();
  const double *rad = p_.radius.data();
  const std::uint16_t *spec = p_.species.data();
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  const auto &shift = list_.image_shifts();
  // |F_n| of the spring-dashpot normal force, as the Coulomb slider uses it.
  auto rolling_torque = [](const PairConstants &c, const Vec3 &nrm, double delta,
                           const Vec3 &v_rel, const Vec3 &w_rel, double r_roll) {
    const Vec3 wt = w_rel - dot(w_rel, nrm) * nrm;
    const double wt_norm = norm(wt);
    if (!(wt_norm > 0.0))
      return Vec3{};
    const double fn = std::fabs(c.k_n * delta - c.gamma_n * dot(v_rel, nrm));
    return (-c.mu_roll * r_roll * fn / wt_norm) * wt;
  };
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t e = ent[k];
        const std::uint32_t j = e & NeighbourList::index_mask;
        const PairConstants &c = species_(spec[i], spec[j]);
        if (!(c.mu_roll > 0.0))
          continue;
        const Vec3 d = x[i] - (x[j] + shift[e >> NeighbourList::index_bits]);
        const double rsq = norm_squared(d);
        const double rsum = rad[i] + rad[j];
        if (rsq >= rsum * rsum)
          continue;
        const double r = std::sqrt(rsq);
        const Vec3 m = rolling_torque(c, (1.0 / r) * d, rsum - r, v[i] - v[j], w[i] - w[j],
                                      rad[i] * rad[j] / rsum);
        t[i] += m;
        t[j] -= m;
      }
  for (std::size_t wi_ = 0; wi_ < walls_.size(); ++wi_)
    {
      const PlaneWall &wall = walls_[wi_];
      if (!(wall.constants.mu_roll > 0.0))
        continue;
      for (const std::uint32_t i : wall_candidates_[wi_])
        {
          const double dist = dot(x[i] - wall.point, wall.normal);
          if (dist >= rad[i])
            continue;
          t[i] += rolling_torque(wall.constants, wall.normal, rad[i] - dist, v[i], w[i], rad[i]);
        }
    }
}

void DemSystem::step_distributed()
{
  const std::size_t n = n_owned();
  const double dt = settings_.time_step;
  const double hdt = 0.5 * dt;
  double d2_max = 0.0;
  {
    Vec3 *__restrict x = p_.position.data();
    Vec3 *__restrict v = p_.velocity.data();
    Vec3 *__restrict w = p_.angular_velocity.data();
    const Vec3 *__restrict f = p_.force.data();
    const Vec3 *__restrict t = p_.torque.data();
    const double *__restrict im = p_.inverse_mass.data();
    const double *__restrict ii = p_.inverse_inertia.data();
    const Vec3 *__restrict x0 = position_at_build_.data();
    for (std::size_t i = 0; i < n; ++i)
      {
        v[i] += (hdt * im[i]) * f[i];
        w[i] += (hdt * ii[i]) * t[i];
        x[i] += dt * v[i];
        const double d2 = norm_squared(x[i] - x0[i]);
        d2_max = d2 > d2_max || d2 != d2 ? d2 : d2_max; // keeps a NaN
      }
  }
  if (!rotating_index_.empty())
    d2_max = std::max(d2_max, turn_rotating_groups(n, dt));
  // The ghost update comes first and carries each rank's largest
  // displacement: on two ranks that is the global maximum, and the rebuild
  // decision costs no synchronisation of its own (on more ranks, or when a
  // rank holds no ghost of the other, the engine answers NaN and the maximum
  // is reduced). After a rebuild the update was wasted (1 step in ~200).
  double local = rebuild_requested_ || d2_max != d2_max
                   ? std::numeric_limits<double>::infinity()
                   : d2_max;
  rebuild_requested_ = false;
  double global = exchange_->update_ghosts(p_, n_owned_, local);
  if (global != global)
    global = exchange_->max(local);
  if (!(global <= 0.25 * settings_.skin * settings_.skin))
    rebuild();
  compute_forces(dt);
  half_kick(n_owned(), hdt); // a rebuild may have changed n_owned()
  ++steps_;
  time_ += dt;
}

void DemSystem::half_kick(std::size_t n, double hdt)
{
  Vec3 *__restrict v = p_.velocity.data();
  Vec3 *__restrict w = p_.angular_velocity.data();
  const Vec3 *__restrict f = p_.force.data();
  const Vec3 *__restrict t = p_.torque.data();
  const double *__restrict im = p_.inverse_mass.data();
  const double *__restrict ii = p_.inverse_inertia.data();
  for (std::size_t i = 0; i < n; ++i)
    {
      v[i] += (hdt * im[i]) * f[i];
      w[i] += (hdt * ii[i]) * t[i];
    }
}

void DemSystem::step()
{
  if (loaded_parallel_ && !exchange_)
    // Its arrays are one rank's share: stepping them alone would index
    // particles this rank does not hold (the tethers, the ghosts).
    throw std::invalid_argument(
      "granflow::dem: this checkpoint file is one rank's share of a parallel run; restart it "
      "on as many MPI ranks as wrote it (Particles/Restart from names the common path, "
      "without .rank<R>)");
  if (needs_setup_)
    setup();
  if (exchange_)
    {
      step_distributed();
      return;
    }
  const std::size_t n = p_.size();
  const double dt = settings_.time_step;
  const double hdt = 0.5 * dt;
  {
    Vec3 *__restrict x = p_.position.data();
    Vec3 *__restrict v = p_.velocity.data();
    Vec3 *__restrict w = p_.angular_velocity.data();
    const Vec3 *__restrict f = p_.force.data();
    const Vec3 *__restrict t = p_.torque.data();
    const double *__restrict im = p_.inverse_mass.data();
    const double *__restrict ii = p_.inverse_inertia.data();
    const Vec3 *__restrict x0 = position_at_build_.data();
    const double limit2 = 0.25 * settings_.skin * settings_.skin;
    bool rebuild_needed = rebuild_requested_;
    rebuild_requested_ = false;
    for (std::size_t i = 0; i < n; ++i)
      {
        v[i] += (hdt * im[i]) * f[i];
        w[i] += (hdt * ii[i]) * t[i];
        x[i] += dt * v[i];
        const double d2 = norm_squared(x[i] - x0[i]);
        rebuild_needed |= !(d2 <= limit2); // NaN counts as "moved"
      }
    if (!rotating_index_.empty())
      rebuild_needed |= !(turn_rotating_groups(n, dt) <= limit2);
    if (rebuild_needed)
      rebuild();
  }
  compute_forces(dt);
  half_kick(n, hdt);
  ++steps_;
  time_ += dt;
}

void DemSystem::run(std::uint64_t n_steps)
{
  for (std::uint64_t s = 0; s < n_steps; ++s)
    step();
}

double DemSystem::kinetic_energy() const
{
  double e = 0.0;
  for (std::size_t i = 0; i < n_owned(); ++i)
    if (!p_.fixed[i])
      e += 0.5 * p_.mass[i] * norm_squared(p_.velocity[i]) +
           0.5 * 0.4 * p_.mass[i] * p_.radius[i] * p_.radius[i] *
             norm_squared(p_.angular_velocity[i]);
  global_sum(&e, 1);
  return e;
}

double DemSystem::elastic_energy() const
{
  double e = 0.0;
  if (list_.n_particles() != p_.size())
    return e;
  const std::size_t n_own = n_owned();
  // A pair of an owned particle and a ghost is listed on both ranks: it
  // counts where the smaller id is owned.
  auto counts = [&](std::size_t i, std::size_t j) {
    if (i < n_own && j < n_own)
      return true;
    const std::size_t owned = i < n_own ? i : j, ghost = i < n_own ? j : i;
    return p_.id[owned] < p_.id[ghost];
  };
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  const Vec3 *hist = list_.history();
  const auto &shift = list_.image_shifts();
  for (std::size_t i = 0; i < p_.size(); ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t j = ent[k] & NeighbourList::index_mask;
        const Vec3 d =
          p_.position[i] - (p_.position[j] + shift[ent[k] >> NeighbourList::index_bits]);
        const double delta = p_.radius[i] + p_.radius[j] - norm(d);
        if (delta > 0.0 && counts(i, j))
          {
            const PairConstants &c = species_(p_.species[i], p_.species[j]);
            e += 0.5 * c.k_n * delta * delta + 0.5 * c.k_t * norm_squared(hist[k]);
          }
      }
  for (std::size_t w = 0; w < walls_.size(); ++w)
    for (const std::uint32_t i : wall_candidates_[w])
      {
        const double delta =
          p_.radius[i] - dot(p_.position[i] - walls_[w].point, walls_[w].normal);
        if (delta > 0.0)
          e += 0.5 * walls_[w].constants.k_n * delta * delta +
               0.5 * walls_[w].constants.k_t * norm_squared(wall_history_[w][i]);
      }
  global_sum(&e, 1);
  return e;
}

std::size_t DemSystem::number_of_contacts() const
{
  std::size_t c = 0;
  if (list_.n_particles() != p_.size())
    return c;
  const std::size_t n_own = n_owned();
  const std::uint32_t *off = list_.offsets();
  const std::uint32_t *ent = list_.entries();
  const auto &shift = list_.image_shifts();
  for (std::size_t i = 0; i < p_.size(); ++i)
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k)
      {
        const std::uint32_t j = ent[k] & NeighbourList::index_mask;
        const Vec3 d =
          p_.position[i] - (p_.position[j] + shift[ent[k] >> NeighbourList::index_bits]);
        const double rs = p_.radius[i] + p_.radius[j];
        if (!(norm_squared(d) < rs * rs))
          continue;
        if (i < n_own && j < n_own)
          ++c;
        else
          c += p_.id[i < n_own ? i : j] < p_.id[i < n_own ? j : i];
      }
  if (exchange_)
    {
      double g = static_cast<double>(c);
      exchange_->sum(&g, 1);
      c = static_cast<std::size_t>(g + 0.5);
    }
  return c;
}

void DemSystem::save(BinaryWriter &out) const
{
  out.tag("DEMSYS  ");
  out.value(domain_);
  out.value(settings_);
  const unsigned int ns = species_.n_species();
  out.value(ns);
  for (unsigned int a = 0; a < ns; ++a)
    for (unsigned int b = 0; b < ns; ++b)
      out.value(species_(a, b));
  out.tag("PARTICLE");
  out.vector(p_.position);
  out.vector(p_.velocity);
  out.vector(p_.angular_velocity);
  out.vector(p_.force);
  out.vector(p_.torque);
  out.vector(p_.radius);
  out.vector(p_.mass);
  out.vector(p_.inverse_mass);
  out.vector(p_.inverse_inertia);
  out.vector(p_.species);
  out.vector(p_.fixed);
  out.vector(p_.id);
  out.tag("WALLS   ");
  out.vector(walls_);
  out.vector(wall_velocity_);
  for (std::size_t w = 0; w < walls_.size(); ++w)
    {
      out.vector(wall_history_[w]);
      out.vector(wall_candidates_[w]);
    }
  out.tag("ROTATION");
  out.vector(group_rotations_);
  out.tag("TETHERS ");
  out.vector(tethers_);
  out.vector(tracked_ids_);
  out.vector(tracked_summary_);
  out.tag("COUNTERS");
  out.vector(position_at_build_);
  out.value<std::uint8_t>(needs_setup_ ? 1 : 0);
  out.value<std::uint8_t>(rebuild_requested_ ? 1 : 0);
  out.value(steps_);
  out.value(n_rebuilds_);
  out.value(time_);
  if (!needs_setup_)
    list_.save(out);
  out.tag("PARALLEL");
  out.value<std::uint8_t>(exchange_ ? 1 : 0);
  out.value<std::uint64_t>(n_owned());
  out.string(exchange_ ? exchange_->state() : std::string());
  out.value(last_partition_step_);
}

DemSystem DemSystem::load(BinaryReader &in)
{
  in.tag("DEMSYS  ");
  const auto domain = in.value<Domain>();
  const auto settings = in.value<DemSettings>();
  const auto ns = in.value<unsigned int>();
  if (ns == 0 || ns > 0xffffu)
    in.fail("implausible number of species");
  SpeciesTable species(ns);
  for (unsigned int a = 0; a < ns; ++a)
    for (unsigned int b = 0; b < ns; ++b)
      {
        const auto c = in.value<PairConstants>();
        if (b >= a)
          species.set(a, b, c);
      }
  in.tag("PARTICLE");
  ParticleState p;
  in.vector(p.position);
  in.vector(p.velocity);
  in.vector(p.angular_velocity);
  in.vector(p.force);
  in.vector(p.torque);
  in.vector(p.radius);
  in.vector(p.mass);
  in.vector(p.inverse_mass);
  in.vector(p.inverse_inertia);
  in.vector(p.species);
  in.vector(p.fixed);
  in.vector(p.id);
  const std::size_t n = p.size();
  if (p.velocity.size() != n || p.angular_velocity.size() != n || p.force.size() != n ||
      p.torque.size() != n || p.radius.size() != n || p.mass.size() != n ||
      p.inverse_mass.size() != n || p.inverse_inertia.size() != n || p.species.size() != n ||
      p.fixed.size() != n || p.id.size() != n)
    in.fail("particle arrays of different lengths");
  DemSystem sys(std::move(p), domain, species, settings);
  in.tag("WALLS   ");
  in.vector(sys.walls_);
  in.vector(sys.wall_velocity_);
  if (sys.wall_velocity_.size() != sys.walls_.size())
    in.fail("wall velocities of the wrong length");
  sys.wall_force_.assign(sys.walls_.size(), Vec3{});
  sys.wall_history_.resize(sys.walls_.size());
  sys.wall_candidates_.resize(sys.walls_.size());
  for (std::size_t w = 0; w < sys.walls_.size(); ++w)
    {
      in.vector(sys.wall_history_[w]);
      in.vector(sys.wall_candidates_[w]);
      if (sys.wall_history_[w].size() != n)
        in.fail("wall history of the wrong length");
      for (auto i : sys.wall_candidates_[w])
        if (i >= n)
          in.fail("wall candidate out of range");
    }
  in.tag("ROTATION");
  in.vector(sys.group_rotations_);
  in.tag("TETHERS ");
  in.vector(sys.tethers_);
  in.vector(sys.tracked_ids_);
  in.vector(sys.tracked_summary_);
  if (sys.tracked_summary_.size() != sys.tracked_ids_.size())
    in.fail("tracked-particle summaries of the wrong length");
  in.tag("COUNTERS");
  in.vector(sys.position_at_build_);
  sys.needs_setup_ = in.value<std::uint8_t>() != 0;
  sys.rebuild_requested_ = in.value<std::uint8_t>() != 0;
  in.value(sys.steps_);
  in.value(sys.n_rebuilds_);
  in.value(sys.time_);
  if (!sys.needs_setup_)
    {
      if (sys.position_at_build_.size() != n)
        in.fail("positions at the last rebuild of the wrong length");
      sys.list_.load(in, sys.domain_);
      if (sys.list_.n_particles() != n)
        in.fail("neighbour list for a different number of particles");
    }
  in.tag("PARALLEL");
  sys.loaded_parallel_ = in.value<std::uint8_t>() != 0;
  const auto n_owned = in.value<std::uint64_t>();
  if (n_owned > n)
    in.fail("more owned particles than particles");
  sys.n_owned_ = static_cast<std::size_t>(n_owned);
  sys.loaded_exchange_state_ = in.string();
  in.value(sys.last_partition_step_);
  if (sys.loaded_parallel_ && sys.needs_setup_)
    in.fail("a parallel checkpoint must hold a set-up system");
  if (!sys.needs_setup_ && !sys.loaded_parallel_)
    sys.locate_tethered_and_tracked();
  if (!sys.needs_setup_)
    sys.collect_rotating(sys.loaded_parallel_ ? sys.n_owned_ : n);
  return sys;
}
} // namespace granflow::dem

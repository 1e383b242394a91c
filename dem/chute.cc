#include "dem/chute.h"

#include "dem/checkpoint.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <stdexcept>

namespace granflow::dem
{
double chute_wall_height(const ParticleState &particles, const ChuteParameters &prm)
{
  if (!std::isnan(prm.wall_z))
    return prm.wall_z;
  double zmin = std::numeric_limits<double>::infinity(), rmax = 0.0;
  for (std::size_t i = 0; i < particles.size(); ++i)
    if (particles.fixed[i])
      {
        zmin = std::min(zmin, particles.position[i].z);
        rmax = std::max(rmax, particles.radius[i]);
      }
  if (!std::isfinite(zmin))
    throw std::runtime_error("granflow::dem: chute has no fixed base particles to place "
                             "the flat wall under; set wall_z");
  return zmin - 0.5 * rmax;
}

DemSystem make_chute(const LammpsData &data, const ChuteParameters &prm)
{
  ParticleState particles = particles_from_lammps(data, prm.fixed_types);
  const std::vector<double> masses = species_masses_from_lammps(data);
  const SpeciesTable species =
    SpeciesTable::from_collision(masses, prm.contact_duration, prm.restitution, prm.mu,
                                 prm.kt_over_kn, prm.gammat_over_gamman);
  return make_chute(std::move(particles), species, data.lo, data.hi, prm);
}

DemSystem make_chute(ParticleState particles, const SpeciesTable &species, const Vec3 &lo,
                     const Vec3 &hi, const ChuteParameters &prm)
{
  Domain domain;
  domain.lo = lo;
  domain.hi = hi;
  domain.periodic = {{true, true, false}};

  DemSettings settings;
  settings.time_step = prm.time_step > 0.0 ? prm.time_step : prm.contact_duration / 50.0;
  const double th = prm.theta_degrees * 3.14159265358979323846 / 180.0;
  settings.gravity = {prm.gravity * std::sin(th), 0.0, -prm.gravity * std::cos(th)};
  settings.skin = prm.skin;
  settings.max_overlap_fraction = prm.max_overlap_fraction;
  settings.repartition_every = prm.repartition_every;

  const double wall_z = chute_wall_height(particles, prm);
  if (prm.wall_type < 1 || prm.wall_type > static_cast<int>(species.n_species()))
    throw std::invalid_argument("granflow::dem: chute wall_type out of range");

  DemSystem system(std::move(particles), domain, species, settings);
  PlaneWall wall;
  wall.point = {0.0, 0.0, wall_z};
  wall.normal = {0.0, 0.0, 1.0};
  wall.constants = species(prm.wall_type - 1, prm.wall_type - 1);
  system.add_wall(wall);
  return system;
}

FlowSample sample_flow(const DemSystem &system)
{
  const ParticleState &p = system.particles();
  FlowSample s;
  s.step = system.steps_done();
  s.time = system.time();
  std::size_t n_local = 0;
  double vx = 0.0, ke = 0.0, rot = 0.0;
  double ztop = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < system.n_owned(); ++i)
    if (!p.fixed[i])
      {
        ++n_local;
        vx += p.velocity[i].x;
        ke += 0.5 * p.mass[i] * norm_squared(p.velocity[i]);
        rot += 0.5 * 0.4 * p.mass[i] * p.radius[i] * p.radius[i] *
               norm_squared(p.angular_velocity[i]);
        ztop = std::max(ztop, p.position[i].z);
      }
  // Over all ranks (the sums' order differs with the decomposition: 1 and
  // 2 ranks agree to round-off only).
  double sums[4] = {static_cast<double>(n_local), vx, ke, rot};
  system.global_sum(sums, 4);
  const double n = sums[0];
  vx = sums[1];
  ke = sums[2];
  rot = sums[3];
  ztop = system.global_max(ztop);
  s.n_contacts = system.number_of_contacts();
  if (n > 0)
    {
      s.mean_vx = vx / n;
      s.kinetic_energy = ke / n;
    }
  s.rotational_energy = rot;
  s.z_top = ztop;
  return s;
}

void write_csv_header(std::ostream &out)
{
  out << "step,time,mean_vx,ke_per_flowing,erot_total,z_top,contacts\n";
}

void write_csv_row(std::ostream &out, const FlowSample &s)
{
  out << s.step << ',' << std::setprecision(10) << s.time << ',' << s.mean_vx << ','
      << s.kinetic_energy << ',' << s.rotational_energy << ',' << s.z_top << ','
      << s.n_contacts << '\n';
}

RunReport run(DemSystem &system, const RunOptions &options)
{
  RunReport report;
  report.n_steps = options.n_steps;
  if (!system.is_set_up())
    system.setup();
  report.n_flowing = system.n_free_global();
  const std::uint64_t rebuilds0 = system.n_rebuilds();
  if (options.csv && options.csv_header)
    write_csv_header(*options.csv);
  auto take = [&](bool write = true) {
    report.samples.push_back(sample_flow(system));
    if (options.csv && write)
      write_csv_row(*options.csv, report.samples.back());
  };
  // A run of zero steps (a restart that ends at its checkpoint's step) has
  // its end sample here: written even where the schedule would skip it.
  take(options.csv_first || options.n_steps == 0);
  const auto t0 = std::chrono::steady_clock::now();
  if (options.checkpoint_every > 0 && options.checkpoint_path.empty())
    throw std::invalid_argument("granflow::dem: checkpoints requested without a path");
  for (std::uint64_t s = 1; s <= options.n_steps; ++s)
    {
      system.step();
      if (options.after_step)
        options.after_step(system);
      // On the system's step count, so that a restart keeps the schedule.
      if ((options.sample_every > 0 && system.steps_done() % options.sample_every == 0) ||
          s == options.n_steps)
        take();
      if (options.checkpoint_every > 0 && system.steps_done() % options.checkpoint_every == 0)
        {
          write_checkpoint(checkpoint_path_for(options.checkpoint_path, system), system,
                           options.checkpoint_payload);
          ++report.n_checkpoints;
          if (options.after_checkpoint)
            options.after_checkpoint(system);
        }
      if (options.progress && options.progress_every > 0 && s % options.progress_every == 0)
        {
          const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          *options.progress << "granflow_dem: step " << system.steps_done() << " (" << s << "/"
                            << options.n_steps << "), t = " << system.time() << ", <v_x> = "
                            << report.samples.back().mean_vx << ", " << std::fixed
                            << std::setprecision(0) << el << " s, ETA "
                            << el / double(s) * double(options.n_steps - s) << " s"
                            << std::defaultfloat << std::setprecision(6) << std::endl;
        }
    }
  const auto t1 = std::chrono::steady_clock::now();
  report.wall_seconds = std::chrono::duration<double>(t1 - t0).count();
  report.n_rebuilds = system.n_rebuilds() - rebuilds0;
  if (report.wall_seconds > 0.0)
    report.flowing_particle_steps_per_second =
      static_cast<double>(report.n_flowing) * options.n_steps / report.wall_seconds;
  return report;
}
} // namespace granflow::dem

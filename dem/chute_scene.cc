#include "dem/chute_scene.h"

#include "dem/checkpoint.h"
#include "dem/output_check.h"
#include "dem/particle_snapshots.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace granflow::dem
{
namespace
{
void write_results(const ChuteSceneSettings &s, const IntruderMonitor &monitor)
{
  if (!s.measurements_csv.empty())
    {
      std::ostringstream o;
      monitor.write_csv(o);
      write_file_atomically(s.measurements_csv, o.str());
    }
  if (!s.profile_csv.empty())
    {
      std::ostringstream o;
      monitor.write_profile_csv(o);
      write_file_atomically(s.profile_csv, o.str());
    }
}
} // namespace

ChuteSceneResult run_chute_scene(const ChuteSceneSettings &s, std::ostream *flow_out,
                                 std::ostream *log)
{
  ChuteSceneResult result;
  std::unique_ptr<DemSystem> system;
  IntruderMonitor monitor;
  bool have_monitor = false;
  const std::shared_ptr<ParticleExchange> exchange =
    s.make_exchange ? s.make_exchange() : nullptr;
  const bool root = !exchange || exchange->rank() == 0;
  if (!root)
    {
      flow_out = nullptr;
      log = nullptr;
    }
  if (!s.restart_from.empty())
    {
      if (!s.intruders.empty())
        throw std::invalid_argument(
          "granflow::dem: a restart takes its intruders from the checkpoint; do not add any");
      const std::string file =
        exchange ? checkpoint_path_for(s.restart_from, exchange->rank(), exchange->n_ranks())
                 : s.restart_from;
      system = std::make_unique<DemSystem>(read_checkpoint(file, [&](BinaryReader &in) {
        monitor.load(in);
        have_monitor = true;
      }));
      if (exchange)
        system->set_exchange(exchange);
      result.restarted = true;
      if (log)
        *log << "granflow_dem: restarted from " << s.restart_from << " at step "
             << system->steps_done() << " (t = " << system->time() << ")\n";
    }
  else
    {
      if (!s.initial_state && s.data_file.empty())
        throw std::invalid_argument(
          "granflow::dem: chute scene needs an initial state, a data file or a restart");
      const LammpsData data = s.initial_state ? *s.initial_state : read_lammps_data(s.data_file);
      ChuteWithIntruders chute = make_chute_with_intruders(data, s.chute, s.intruders);
      result.n_removed = chute.n_removed;
      system = std::make_unique<DemSystem>(std::move(chute.system));
      if (!chute.intruders.empty())
        {
          monitor = IntruderMonitor(chute.intruders, s.measurements);
          monitor.attach(*system);
          have_monitor = true;
        }
      if (exchange)
        system->set_exchange(exchange);
      if (log && !chute.intruders.empty())
        {
          *log << "granflow_dem: " << chute.intruders.size() << " intruder(s), "
               << chute.n_removed << " overlapping flowing particles removed\n";
          for (const auto &in : chute.intruders)
            *log << "  id " << in.id << ": " << describe(in.spec) << ", mass " << in.mass
                 << ", F_gz " << in.weight_z << "\n";
        }
    }

  std::unique_ptr<cg::DepthProfile> profile;
  if (!s.cg_profile_csv.empty())
    {
      if (!system->is_set_up())
        system->setup(); // distributes the particles on several ranks
      profile = std::make_unique<cg::DepthProfile>(*system, s.coarse_graining);
    }
  auto write_profile = [&]() {
    if (!profile || !root)
      return;
    std::ostringstream o;
    profile->write_csv(o);
    write_file_atomically(s.cg_profile_csv, o.str());
  };

  std::ofstream flow_file, timeseries_file;
  RunOptions opt;
  const std::uint64_t at = system->steps_done();
  if (s.end_at_step && s.n_steps < at)
    throw std::invalid_argument("granflow::dem: the run ends at step " + std::to_string(s.n_steps) +
                                ", before the checkpoint's step " + std::to_string(at));
  opt.n_steps = s.end_at_step ? s.n_steps - at : s.n_steps;
  opt.sample_every = s.flow_sample_every;
  opt.progress_every = s.progress_every;
  opt.progress = log;
  if (!s.flow_csv.empty() && root)
    {
      // Rows before the checkpoint's step stay; its own is written again
      // where a straight run sampled it (the interrupted run's last row may
      // be its end sample).
      if (result.restarted && continue_csv(s.flow_csv, at, flow_file))
        {
          opt.csv_header = false;
          opt.csv_first  = s.flow_sample_every > 0 && at % s.flow_sample_every == 0;
        }
      else
        flow_file.open(s.flow_csv);
      if (!flow_file)
        throw std::runtime_error("granflow::dem: cannot write " + s.flow_csv);
      opt.csv = &flow_file;
    }
  else
    opt.csv = flow_out;
  if (have_monitor)
    {
      if (!s.timeseries_csv.empty() && root)
        {
          // Rows up to the checkpoint's own step came before it.
          const bool continued =
            result.restarted && continue_csv(s.timeseries_csv, at + 1, timeseries_file);
          if (!continued)
            timeseries_file.open(s.timeseries_csv);
          if (!timeseries_file)
            throw std::runtime_error("granflow::dem: cannot write " + s.timeseries_csv);
          monitor.set_timeseries(&timeseries_file, continued);
        }
      if (!exchange)
        opt.after_step = [&](const DemSystem &sys) { monitor.observe(sys); };
      else
        // Measurements on a serial copy gathered on rank 0 when one is due.
        opt.after_step = [&](const DemSystem &sys) {
          if (!monitor.due(sys.steps_done()))
            return;
          const std::unique_ptr<DemSystem> snapshot = sys.gather_snapshot();
          if (snapshot)
            monitor.observe(*snapshot);
        };
    }
  if (profile)
    opt.after_step = [&, monitor_step = opt.after_step](const DemSystem &sys) {
      if (monitor_step)
        monitor_step(sys);
      profile->observe(sys); // collective on several ranks, on every rank alike
    };
  // Snapshots read the state only (after the measurements of the step).
  std::string snapshot_dir = s.snapshot_dir;
  if (snapshot_dir.empty() && !s.flow_csv.empty())
    {
      snapshot_dir = std::filesystem::path(s.flow_csv).parent_path().string();
      if (snapshot_dir.empty())
        snapshot_dir = ".";
    }
  std::unique_ptr<SnapshotSeries> snapshots;
  if (s.snapshot_every > 0 && !snapshot_dir.empty())
    {
      snapshots = std::make_unique<SnapshotSeries>(snapshot_dir, "particles", root);
      if (result.restarted)
        snapshots->restart(at);
      opt.after_step = [&, previous = opt.after_step](const DemSystem &sys) {
        if (previous)
          previous(sys);
        if (sys.steps_done() % s.snapshot_every == 0)
          snapshots->write(sys.steps_done(), sys.time(), sys); // collective
      };
    }
  opt.checkpoint_every = s.checkpoint.every;
  opt.checkpoint_path = s.checkpoint.path;
  if (have_monitor)
    opt.checkpoint_payload = [&](BinaryWriter &out) { monitor.save(out); };
  opt.after_checkpoint = [&](const DemSystem &) {
    if (have_monitor && root)
      write_results(s, monitor);
    write_profile();
    flush_checked(timeseries_file, s.timeseries_csv);
    flush_checked(flow_file, s.flow_csv);
  };

  result.run = run(*system, opt);
  close_checked(flow_file, s.flow_csv);
  close_checked(timeseries_file, s.timeseries_csv);
  if (!s.checkpoint.path.empty() &&
      (s.checkpoint.every == 0 || system->steps_done() % s.checkpoint.every != 0))
    write_checkpoint(checkpoint_path_for(s.checkpoint.path, *system), *system,
                     opt.checkpoint_payload);
  if (have_monitor)
    {
      result.intruders = monitor.intruders();
      if (root)
        {
          write_results(s, monitor);
          for (std::size_t k = 0; k < monitor.intruders().size(); ++k)
            result.results.push_back(monitor.result(k));
        }
    }
  write_profile();
  if (!s.state_file.empty())
    {
      // On several ranks a serial copy gathered on rank 0 (null elsewhere).
      const std::unique_ptr<DemSystem> gathered = exchange ? system->gather_snapshot() : nullptr;
      const DemSystem *whole = exchange ? gathered.get() : system.get();
      if (whole && root)
        {
          std::ostringstream o;
          write_lammps_data(o, lammps_data_from_particles(
                                 whole->particles(), whole->n_owned(), whole->domain(),
                                 "granflow chute state at step " +
                                   std::to_string(system->steps_done()) + ", t = " +
                                   std::to_string(system->time()) + ", theta " +
                                   std::to_string(s.chute.theta_degrees)));
          write_file_atomically(s.state_file, o.str());
        }
    }
  if (snapshots)
    write_particles_vtu(snapshot_dir + "/particles_final.vtu", *system); // collective
  if (profile)
    result.n_profile_snapshots = profile->n_snapshots();
  result.final_step = system->steps_done();
  return result;
}
} // namespace granflow::dem

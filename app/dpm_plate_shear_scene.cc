#include "dpm_plate_shear_scene.h"

#include "cg_parameters.h"
#include "dpm_common_parameters.h"
#include "output_folder.h"

#include "dem/cg_depth_profile.h"
#include "dem/checkpoint.h"
#include "dem/memory_guard.h"
#include "dem/output_check.h"
#include "dem/particle_handler_exchange.h"
#include "dem/particle_snapshots.h"
#include "dem/plate_shear.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace granflow
{
  using namespace dealii::Patterns;

  void declare_dpm_plate_shear_parameters(dealii::ParameterHandler &prm)
  {
    // Units are the user's; the defaults are chute units (d_b = 1, a mean
    // particle has mass 1, g = 1). Range checks with named messages happen in
    // run_dpm_plate_shear (Double() here so that e = 0 or a negative density
    // gets a clear message instead of a pattern mismatch).
    declare_dpm_common_parameters(
      prm,
      {"0.2",
       "Mass per volume (3D) or per area (2D, disks); 0: a mean particle has mass 1 "
       "[m_b/d_b^3 (3D), m_b/d_b^2 (2D)]",
       "Diameter of the base's and plate's random monolayer particles / d_b [-]",
       "Continue this checkpoint (relative to the scene file): the cell, its parameters and "
       "statistics come from it; Steps may be raised, the Settling steps and the "
       "Measurements entries must be the checkpoint's"});
    prm.enter_subsection("Particles");
    prm.declare_entry("Dimension", "3", Integer(2, 3),
                      "3: spheres; 2: disks in the x-z plane (per unit thickness: m = rho pi r^2, "
                      "I = m r^2/2, forces and P0 per unit thickness)");
    prm.declare_entry("Number", "500", Integer(1), "Number of bulk particles");
    prm.declare_entry("Insertion solids fraction", "0", Double(),
                      "Solids fraction of the random insertion before settling (0: 0.3 in 3D, "
                      "0.5 in 2D) [-]");
    prm.declare_entry("Settling steps", "40000", Integer(0),
                      "Time steps of settling before the shear: plate at rest in x, |w| "
                      "capped, gravity and P0 on");
    prm.declare_entry("Steps", "100000", Integer(0), "Shear steps after settling (time steps)");
    prm.declare_entry("Repartition every", "0", Integer(0),
                      "Several MPI ranks: new z-slab decomposition (by the current particle "
                      "heights) at the first rebuild this many steps after the last; 0: only "
                      "at the start");
    prm.leave_subsection();

    prm.enter_subsection("Cell");
    prm.declare_entry("Length x", "10", Double(), "Periodic length in x (flow direction) [d_b]");
    prm.declare_entry("Length y", "5", Double(), "Periodic length in y (3D only) [d_b]");
    prm.declare_entry("Gravity", "1", Double(),
                      "|g|, >= 0 (chute units: 1, the g of the time unit sqrt(d_b/g)) [g]");
    prm.declare_entry("Gravity angle", "0", Double(0., 90.),
                      "Direction of g from -z towards +x: 0 vertical (g_x = 0), 90 horizontal "
                      "along the flow (g_z = 0) [degrees]");
    prm.leave_subsection();

    prm.enter_subsection("Plates");
    prm.declare_entry("Velocity", "1", Double(), "V of the top plate in x [sqrt(g d_b)]");
    prm.declare_entry("Pressure", "10", Double(),
                      "P0 > 0 on the top plate (2D: per unit thickness) [m_b g/d_b^2]");
    prm.declare_entry("Mass", "0", Double(),
                      "Plate mass M (0: the summed mass of its particles at the bulk density) "
                      "[m_b]");
    prm.declare_entry("Damping", "0", Double(),
                      "c in M dw/dt = F_z - P0 A - c w, >= 0 [m_b sqrt(g/d_b)]");
    prm.declare_entry("Settling speed limit", "0", Double(),
                      "|w| cap of the plate while settling (0: 0.02 d_b / t_c) [sqrt(g d_b)]");
    prm.leave_subsection();

    prm.enter_subsection("Intruders");
    prm.declare_entry("Intruders", "", Anything(),
                      "';'-separated specs 'S=2,D=1,M=1,mode=tethered,k=20,x=..,y=..,z=5' "
                      "(mode: free | tethered | z_fixed | fixed; z above the base's centre "
                      "plane, also the tether height z0)");
    prm.declare_entry("Insert intruders", "before settling",
                      Selection("before settling|after settling"),
                      "before settling: placed in the loose inserted packing, which settles "
                      "around them (and carries them down); after settling: the bed settles "
                      "without them, then each is placed at its z (= z0) and the bulk particles "
                      "overlapping it are removed");
    prm.declare_entry("Exclusion distance", "3", Double(),
                      "Bulk particles closer than r_p + this to an intruder are left out of "
                      "the velocity profile (the undisturbed flow for the lag) [d_b]");
    prm.leave_subsection();

    prm.enter_subsection("Measurements");
    prm.declare_entry("Start step", "20000", Integer(0),
                      "First sampled shear step (skip the start-up of the flow)");
    prm.declare_entry("Sample interval", "10", Integer(1),
                      "Time steps between samples of the profile and the intruders");
    prm.declare_entry("Profile bin width", "1", Double(),
                      "Height of the bins of u_x(z), from z = 0 [d_b]");
    prm.declare_entry("Voronoi interval", "0", Integer(0),
                      "Shear steps between the intruders' radical-Voronoi samples (phi_p, the "
                      "bulk phi at their height, F_b/weight = phi/phi_p; a multiple of the "
                      "sample interval; 3D, one rank; 0: none)");
    prm.leave_subsection();

    declare_coarse_graining_parameters(
      prm, "First shear step averaged (settling steps not counted); a restart averages anew, "
           "from its first step on");
    prm.enter_subsection("Checkpoint");
    prm.declare_entry("File", "checkpoint.bin", Anything(),
                      "Checkpoint file, relative to the output directory; written atomically, "
                      "so a crash or blow-up leaves the last one intact");
    prm.declare_entry("Every", "0", Integer(0), "Steps between checkpoints (0: none)");
    prm.leave_subsection();

    declare_dpm_cell_output_parameters(prm, "output/dpm_plate_shear");
  }

  namespace
  {
    void check(bool ok, const std::string &message)
    {
      if (!ok)
        throw std::invalid_argument(message);
    }

    /// dem::validate with the entry a user sets in front of its message
    /// (it names the cell's parameters, not the scene file's entries).
    void validate_naming_entries(const dem::PlateShearParameters &q)
    {
      try
        {
          dem::validate(q);
        }
      catch (const std::invalid_argument &e)
        {
          const std::string prefix = "granflow::dem plate shear: ";
          std::string what = e.what();
          if (what.rfind(prefix, 0) == 0)
            what.erase(0, prefix.size());
          // First match wins: longer phrases before their parts.
          static const std::vector<std::pair<std::string, std::string>> entries = {
            {"intruder ", "Intruders/Intruders"},
            {"length x", "Cell/Length x"},
            {"length y", "Cell/Length y"},
            {"exclusion distance", "Intruders/Exclusion distance"},
            {"rough diameter ratio", "Particles/Rough diameter ratio"},
            {"insertion solids fraction", "Particles/Insertion solids fraction"},
            {"at least one bulk particle", "Particles/Number"},
            {"dimension", "Particles/Dimension"},
            {"polydispersity", "Particles/Polydispersity"},
            {"diameter", "Particles/Particle diameter"},
            {"density", "Particles/Particle density"},
            {"gravity", "Cell/Gravity, Cell/Gravity angle"},
            {"plate velocity", "Plates/Velocity"},
            {"plate pressure", "Plates/Pressure"},
            {"plate mass", "Plates/Mass"},
            {"plate damping", "Plates/Damping"},
            {"settling speed limit", "Plates/Settling speed limit"},
            {"contact duration", "Contact/Contact duration"},
            {"restitution", "Contact/Restitution"},
            {"rolling friction", "Contact/Rolling friction"},
            {"friction", "Contact/Friction"},
            {"stiffness and damping ratios", "Contact/kt over kn, gammat over gamman"},
            {"time step", "Particles/Time step"},
            {"skin", "Particles/Skin"},
            {"max overlap fraction", "Particles/Max overlap fraction"}};
          for (const auto &[phrase, entry] : entries)
            if (what.find(phrase) != std::string::npos)
              throw std::invalid_argument(entry + ": " + what);
          throw;
        }
    }
  } // namespace

  namespace
  {
    void run_dpm_plate_shear_on_ranks(dealii::ParameterHandler &prm,
                                      const std::string &scene_file, MPI_Comm comm);
  }

  void run_dpm_plate_shear(dealii::ParameterHandler &prm, const std::string &scene_file,
                           MPI_Comm comm)
  {
    const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    if (n_ranks == 1)
      {
        run_dpm_plate_shear_on_ranks(prm, scene_file, comm);
        return;
      }
    // Input errors are found alike on every rank before any collective
    // call, and granflow reports them once: those propagate. An error during
    // the run (a blow-up, a lost particle) happens on one rank and would
    // leave the others waiting in the next collective call: end them all.
    try
      {
        run_dpm_plate_shear_on_ranks(prm, scene_file, comm);
      }
    catch (const std::invalid_argument &)
      {
        throw;
      }
    catch (const std::exception &e)
      {
        std::cerr << "granflow: error on rank "
                  << dealii::Utilities::MPI::this_mpi_process(comm) << ": " << e.what()
                  << std::endl;
        MPI_Abort(comm, 1);
      }
  }

  namespace
  {
  void run_dpm_plate_shear_on_ranks(dealii::ParameterHandler &prm,
                                    const std::string &scene_file, MPI_Comm comm)
  {
    namespace fs = std::filesystem;
    dem::PlateShearParameters q;
    dem::PlateShearRunOptions o;
    const DpmCommonParameters common = read_dpm_common_parameters(prm, scene_file);
    common.assign_to(q);
    const std::string &restart_from = common.restart_from;
    prm.enter_subsection("Particles");
    q.dimension                  = prm.get_integer("Dimension");
    q.n_particles                = prm.get_integer("Number");
    dem::check_particles_fit_in_memory(q.n_particles, "Particles/Number");
    q.insertion_packing_fraction = prm.get_double("Insertion solids fraction");
    o.settling_steps             = prm.get_integer("Settling steps");
    o.shear_steps                = prm.get_integer("Steps");
    q.repartition_every          = prm.get_integer("Repartition every");
    prm.leave_subsection();
    prm.enter_subsection("Cell");
    q.length_x         = prm.get_double("Length x");
    q.length_y         = prm.get_double("Length y");
    const double g     = prm.get_double("Gravity");
    const double angle = prm.get_double("Gravity angle") * M_PI / 180.0;
    prm.leave_subsection();
    prm.enter_subsection("Plates");
    q.plate_velocity       = prm.get_double("Velocity");
    q.plate_pressure       = prm.get_double("Pressure");
    q.plate_mass           = prm.get_double("Mass");
    q.plate_damping        = prm.get_double("Damping");
    q.settling_speed_limit = prm.get_double("Settling speed limit");
    prm.leave_subsection();
    prm.enter_subsection("Intruders");
    for (const auto &spec : dealii::Utilities::split_string_list(prm.get("Intruders"), ';'))
      if (!spec.empty())
        q.intruders.push_back(parse_intruder_entry(spec));
    q.exclusion_distance = prm.get_double("Exclusion distance");
    q.insert_intruders_after_settling = prm.get("Insert intruders") == "after settling";
    prm.leave_subsection();
    prm.enter_subsection("Measurements");
    o.start_step        = prm.get_integer("Start step");
    o.sample_interval   = prm.get_integer("Sample interval");
    o.profile_bin_width = prm.get_double("Profile bin width");
    o.voronoi_interval  = prm.get_integer("Voronoi interval");
    prm.leave_subsection();
    const CoarseGrainingParameters cgp = read_coarse_graining_parameters(prm);
    prm.enter_subsection("Output");
    const std::string dir        = prm.get("Directory");
    o.progress_every             = prm.get_integer("Progress every");
    const std::uint64_t snapshot_every = prm.get_integer("Snapshot every");
    prm.leave_subsection();
    prm.enter_subsection("Checkpoint");
    const std::uint64_t checkpoint_every = prm.get_integer("Every");
    const std::string   checkpoint_path  = (fs::path(dir) / prm.get("File")).string();
    prm.leave_subsection();

    // The checks a user trips over most, with the entry's full name (the
    // contact ones in read_dpm_common_parameters).
    check(q.density >= 0.0, "Particles/Particle density must be positive (0: chute units), got " +
                              std::to_string(q.density));
    check(q.diameter > 0.0, "Particles/Particle diameter must be positive");
    check(q.plate_pressure > 0.0,
          "Plates/Pressure (P0) must be positive, got " + std::to_string(q.plate_pressure));
    check(g >= 0.0, "Cell/Gravity must be non-negative (its direction is the Gravity angle)");
    check(o.start_step <= o.shear_steps, "Measurements/Start step exceeds Particles/Steps");
    check(o.profile_bin_width > 0.0, "Measurements/Profile bin width must be positive");
    check(!cgp.enabled || q.dimension == 3,
          "Coarse graining/Enable: the CG depth profile needs the 3D cell (Particles/Dimension = "
          "3; the disks' box is not periodic in y)");
    q.gravity = {g * std::sin(angle), 0.0, -g * std::cos(angle)};
    if (std::fabs(q.gravity.x) < 1e-15 * g)
      q.gravity.x = 0.0;
    if (std::fabs(q.gravity.z) < 1e-15 * g)
      q.gravity.z = 0.0;
    validate_naming_entries(q); // everything else

    const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    const unsigned int rank    = dealii::Utilities::MPI::this_mpi_process(comm);
    const bool         root    = rank == 0;
    if (n_ranks > 1 && q.dimension != 3)
      throw std::invalid_argument(
        "Particles/Dimension = 2: the 2D (disk) plate-shear cell runs on one MPI rank only "
        "(the z-slab decomposition needs a box periodic in x and y; the disks' box is one "
        "particle thick and not periodic in y); run it without mpirun or with -np 1");
    if (checkpoint_every > 0)
      {
        refuse_overwriting_own_files(
          "Checkpoint/File", checkpoint_path,
          own_files(dir, {"plate_timeseries.csv", "profile.csv", "summary.csv", "intruders.csv",
                          "cg_profile.csv", "particles_final.vtu", "particles.pvd"}));
        check_output_file_folder("Checkpoint/File", checkpoint_path);
      }
    // A restart continues its checkpoint's physics: refuse entries that
    // would silently not apply, and a checkpoint of another rank count.
    dem::PlateShearRestart restart;
    if (!restart_from.empty())
      {
        const std::string file = dem::checkpoint_file_to_restart(restart_from, rank, n_ranks);
        restart = read_restart_checkpoint(file, [&] { return dem::read_plate_checkpoint(file, o); });
        if (restart.cell->system().awaits_parallel_restore() && n_ranks == 1)
          throw std::invalid_argument(
            "Particles/Restart from: " + restart_from +
            " is one rank's file of a checkpoint a parallel run wrote; restart it on as many "
            "ranks as wrote it, with Restart from naming the common path (without .rank<R>)");
        const dem::PlateShearParameters &k = restart.cell->parameters();
        check_restart_entries(
          {{"Particles/Dimension", double(q.dimension), double(k.dimension)},
           {"Particles/Particle diameter", q.diameter, k.diameter},
           {"Particles/Polydispersity", q.polydispersity, k.polydispersity},
           {"Contact/Contact duration", q.contact.contact_duration, k.contact.contact_duration},
           {"Contact/Restitution", q.contact.restitution, k.contact.restitution},
           {"Contact/Friction", q.contact.mu, k.contact.mu},
           {"Contact/Rolling friction", q.contact.rolling_friction, k.contact.rolling_friction},
           {"Particles/Time step (0: t_c/50)", resolved_dt(q.contact), resolved_dt(k.contact)},
           {"Cell/Gravity (x component)", q.gravity.x, k.gravity.x},
           {"Cell/Gravity (z component)", q.gravity.z, k.gravity.z},
           {"Plates/Velocity", q.plate_velocity, k.plate_velocity},
           {"Plates/Pressure", q.plate_pressure, k.plate_pressure}},
          restart_from);
        inputs_checked(); // every rank alike; the results start here
      }

    std::function<std::shared_ptr<dem::ParticleExchange>()> make_exchange;
    if (n_ranks > 1)
      make_exchange = [comm]() { return dem::make_particle_handler_exchange(comm); };

    std::error_code ec; // all ranks: the folder may appear under another rank
    fs::create_directories(dir, ec);
    std::unique_ptr<dem::PlateShearCell> cell_ptr;
    std::unique_ptr<dem::PlateShearRun>  run;
    std::ofstream                        ts;
    // Snapshots: on several ranks a serial copy gathered on rank 0
    // (collective; rank 0 writes).
    dem::SnapshotSeries snapshots(dir, "particles", root);
    auto snapshot = [&, snapshot_every](const dem::PlateShearCell &c, std::uint64_t step) {
      if (snapshot_every > 0 && step % snapshot_every == 0)
        snapshots.write(step, c.time(), c.system());
    };
    // The CG depth profile of the shear steps from Coarse graining/Start
    // step on, this invocation's only (a restart averages anew), set up at
    // its first snapshot (the bed settled, intruders inserted); collective.
    std::unique_ptr<dem::cg::DepthProfile> cg_profile;
    const std::uint64_t settling = o.settling_steps;
    auto observe = [&, snapshot, settling](const dem::PlateShearCell &c, std::uint64_t step) {
      snapshot(c, step);
      if (!cgp.enabled || step <= settling)
        return;
      const std::uint64_t ks = step - settling;
      if (ks < cgp.options.start_step || ks % cgp.options.interval != 0)
        return;
      if (!cg_profile)
        cg_profile = std::make_unique<dem::cg::DepthProfile>(c.system(), cgp.options);
      cg_profile->add(c.system());
    };
    auto write_cg_profile = [&]() {
      if (!cg_profile || !root)
        return;
      std::ostringstream out;
      cg_profile->write_csv(out);
      dem::write_file_atomically(dir + "/cg_profile.csv", out.str());
    };
    std::ostream *progress = root ? &std::cout : nullptr;
    if (!restart_from.empty())
      {
        dem::PlateShearRestart r = std::move(restart);
        cell_ptr = std::move(r.cell);
        run      = std::move(r.run);
        if (snapshot_every > 0)
          snapshots.restart(run->steps_done());
        if (n_ranks > 1)
          cell_ptr->distribute(make_exchange);
        if (root)
          {
            // The interrupted run may have written rows past its last
            // checkpoint: those are dropped (the restart writes them again).
            if (!dem::continue_csv(dir + "/plate_timeseries.csv", run->steps_done() + 1, ts))
              ts.open(dir + "/plate_timeseries.csv");
            check_opened(ts, dir + "/plate_timeseries.csv");
          }
        run->attach(root ? &ts : nullptr, progress, observe);
        if (root)
          std::cout << "plate shear: restarted from " << restart_from << " at step "
                    << run->steps_done() << std::endl;
      }
    else
      {
        cell_ptr = std::make_unique<dem::PlateShearCell>(q); // its own checks (intruders)
        inputs_checked(); // every rank alike; the results start here
        if (n_ranks > 1)
          cell_ptr->distribute(make_exchange);
        if (root)
          {
            ts.open(dir + "/plate_timeseries.csv");
            check_opened(ts, dir + "/plate_timeseries.csv");
            o.timeseries = &ts;
          }
        o.progress   = progress;
        o.after_step = observe;
        run          = std::make_unique<dem::PlateShearRun>(*cell_ptr, o);
      }
    dem::PlateShearCell &cell = *cell_ptr;
    const auto &cq = cell.parameters();
    const std::size_t n_integrated = cell.system().n_free_global(); // collective
    if (root)
      std::cout << "plate shear: " << cq.dimension << "D, " << cell.n_bulk()
                << " bulk particles, " << n_integrated << " integrated, on " << n_ranks
                << " rank(s), A = " << cell.area() << ", plate mass "
                << cell.plate_mass() << ", dt = " << cell.time_step() << ", gravity ("
                << cq.gravity.x << ", " << cq.gravity.z << ")" << std::endl;
    while (run->steps_done() < run->total_steps())
      {
        const std::uint64_t next =
          checkpoint_every > 0 ?
            std::min(run->total_steps(),
                     (run->steps_done() / checkpoint_every + 1) * checkpoint_every) :
            run->total_steps();
        run->advance(cell, next);
        if (root)
          flush_checked(ts, dir + "/plate_timeseries.csv");
        if (checkpoint_every > 0)
          {
            dem::write_plate_checkpoint(dem::checkpoint_path_for(checkpoint_path, cell.system()),
                                        cell, *run);
            write_cg_profile();
          }
      }
    write_cg_profile();
    const dem::PlateShearSummary s = run->summary(cell); // collective
    dem::write_particles_vtu(dir + "/particles_final.vtu", cell.system()); // collective
    // mu = tau / P needs a loaded plate: without one the summary's mu is
    // NaN or meaningless, and the run must not end as if it had a result.
    std::string unloaded;
    if (s.P_top.count() == 0)
      unloaded = "no shear step was sampled: Particles/Steps does not reach past "
                 "Measurements/Start step";
    else if (!(s.P_top.mean() > 0.))
      {
        std::ostringstream m;
        m << "the top plate carried no load over the sampled steps (mean P_top = "
          << s.P_top.mean() << ", P0 = " << s.pressure_set
          << "): the bed never reached the plate. Raise Particles/Settling steps so that "
             "the plate comes to rest on the bed, or Particles/Number for a taller bed";
        unloaded = m.str();
      }
    if (!root)
      {
        if (!unloaded.empty())
          throw std::runtime_error("plate shear: " + unloaded);
        return;
      }
    close_checked(ts, dir + "/plate_timeseries.csv");
    // Whole or not at all (a full disk names the file).
    const auto write = [&](const std::string &name, auto &&fill) {
      std::ostringstream out;
      fill(out);
      dem::write_file_atomically(dir + "/" + name, out.str());
    };
    write("profile.csv", [&](std::ostream &out) { dem::write_plate_profile(out, s); });
    write("summary.csv", [&](std::ostream &out) { dem::write_plate_summary(out, s); });
    if (!s.intruders.empty())
      write("intruders.csv", [&](std::ostream &out) { dem::write_plate_intruders(out, s); });
    dem::print_plate_summary(std::cout, s);
    std::cout << "plate shear: " << n_ranks << " rank(s); results in " << dir
              << "/ (plate_timeseries.csv, profile.csv, summary.csv, "
              << (s.intruders.empty() ? "" : "intruders.csv, ")
              << (cg_profile ? "cg_profile.csv, " : "")
              << (snapshots.entries().empty() ? "" : "particles.pvd, ") << "particles_final.vtu)"
              << std::endl;
    if (!unloaded.empty())
      throw std::runtime_error("plate shear: " + unloaded + ". The files in " + dir +
                               " are written for inspection, but mu_top is undefined.");
  }
  } // namespace
} // namespace granflow

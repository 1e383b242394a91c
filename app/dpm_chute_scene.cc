#include "dpm_chute_scene.h"

#include "cg_parameters.h"
#include "dpm_common_parameters.h"
#include "output_folder.h"

#include "dem/checkpoint.h"
#include "dem/chute_bed.h"
#include "dem/memory_guard.h"
#include "dem/chute_scene.h"
#include "dem/particle_handler_exchange.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <iostream>

namespace granflow
{
  using namespace dealii::Patterns;

  namespace
  {
    // A data file brings its own box; these defaults tell "not set" apart.
    constexpr const char *default_length_x = "20", *default_length_y = "8.9";
  } // namespace

  void declare_dpm_chute_parameters(dealii::ParameterHandler &prm)
  {
    // Chute units (docs/physics.md 1): d_b = 1, rho_p = 6/pi, g = 1.
    prm.enter_subsection("Particles");
    prm.declare_entry("Data file", "", Anything(),
                      "LAMMPS data file (atom_style sphere; types 1 flowing, 2 base) of the "
                      "initial state, relative to the scene file, e.g. the repository's "
                      "data/chute_t20.data (a flowing 22-degree state). Empty: granflow builds "
                      "the bed itself (Number, Seed, Initial inertial number, Chute/Length x, "
                      "Length y, Base particle diameter)");
    prm.declare_entry("Number", "6000", Integer(1),
                      "Flowing particles (d_b = 1) of a generated bed; the flow depth is "
                      "about Number (pi/6) / (0.577 Lx Ly) [d_b] (31 for 6000 in 20 x 8.9)");
    prm.declare_entry("Seed", "1", Integer(0),
                      "Random seed of a generated bed (base positions, lattice jitter, "
                      "initial velocity noise)");
    prm.declare_entry("Initial inertial number", "0.0645", Double(0.),
                      "A generated bed starts with the Bagnold profile of this inertial "
                      "number (particle density; 0.0645 is the steady 22-degree value), "
                      "which shortens the spin-up; 0: at rest [-]");
    prm.declare_entry("Settling steps", "80000", Integer(0),
                      "A generated bed first settles under gravity normal to the base "
                      "(no downhill pull) for this many steps, then gets the Bagnold "
                      "profile of Initial inertial number and is tilted; 0: it starts "
                      "tilted from the lattice (it then gains ~2 u_x units while falling)");
    prm.declare_entry("Spin-up steps", "-1", Integer(-1),
                      "Steps run before the intruders are inserted and the measured run "
                      "starts (the spun-up state is written to spun_up.data in the output "
                      "directory); -1: 100000 (t = 10) for a generated bed, 0 for a Data file");
    prm.declare_entry("Restart from", "", Anything(),
                      "Continue this checkpoint (relative to the scene file) instead of "
                      "starting from a bed or a data file; no spin-up then");
    prm.declare_entry("Steps", "20000", Integer(0),
                      "The step (the system's count, spin-up not included) at which the run "
                      "ends; a restart runs the steps still missing and continues flow.csv "
                      "and the intruder time series");
    prm.declare_entry("Time step", "0", Double(0.), "Time step dt; 0: t_c / 50 [sqrt(d_b/g)]");
    prm.declare_entry("Skin", "0.2", Double(0.), "Verlet-list skin [d_b]");
    prm.declare_entry("Repartition every", "0", Integer(0),
                      "Several MPI ranks: new decomposition (by the current particle heights) "
                      "at the first rebuild this many steps after the last; 0: only at the start");
    prm.declare_entry("Max overlap fraction", "0.1", Double(0., 1.),
                      "Overlap / radius beyond which a step counts as blown up [-]");
    prm.leave_subsection();
    prm.enter_subsection("Contact");
    prm.declare_entry("Contact duration", "0.005", Double(0.),
                      "t_c of a contact between two bulk particles; sets k_n and gamma_n with the "
                      "restitution (docs/physics.md 6) [sqrt(d_b/g)]");
    prm.declare_entry("Restitution", "0.1", Double(0., 1.), "Normal restitution e in (0, 1] [-]");
    prm.declare_entry("Friction", "0.5", Double(0.), "Coulomb friction mu_bb [-]");
    prm.declare_entry("kt over kn", "0.285714285714", Double(0.),
                      "Tangential over normal stiffness (2/7) [-]");
    prm.declare_entry("gammat over gamman", "0.285714285714", Double(0.),
                      "Tangential over normal damping (2/7) [-]");
    prm.leave_subsection();
    prm.enter_subsection("Chute");
    prm.declare_entry("Inclination", "22", Double(0., 90.), "theta [degrees]");
    prm.declare_entry("Gravity", "1", Double(0.), "g [chute units: 1]");
    prm.declare_entry("Length x", default_length_x, Double(0.),
                      "Periodic length along the flow of a generated bed; with a Data file "
                      "the file's box is used, and a value other than the default must match "
                      "it [d_b]");
    prm.declare_entry("Length y", default_length_y, Double(0.),
                      "Periodic length across the flow of a generated bed; with a Data file "
                      "as Length x [d_b]");
    prm.declare_entry("Base particle diameter", "1.7", Double(0.),
                      "Diameter of the fixed spheres of a generated bed's rough base [d_b]");
    prm.leave_subsection();
    prm.enter_subsection("Intruders");
    prm.declare_entry("Intruders", "", Anything(),
                      "';'-separated specs, each 'S=2,D=1,M=1,mode=tethered,k=20,x=..,y=..,z=15' "
                      "(mode: free | tethered | z_fixed | fixed); not read on a restart, which "
                      "continues the checkpoint's intruders");
    prm.leave_subsection();
    prm.enter_subsection("Measurements");
    prm.declare_entry("Sample interval", "10", Integer(1),
                      "Steps between intruder and profile samples");
    prm.declare_entry("Start step", "0", Integer(0),
                      "First sampled step (skip the insertion transient)");
    prm.declare_entry("Profile bin width", "1", Double(0.),
                      "Height of the undisturbed profile's bins [d_b]");
    prm.declare_entry("Exclusion distance", "3", Double(0.),
                      "Bulk particles closer than r_p + this to an intruder are left out of "
                      "the undisturbed profile [d_b]");
    prm.declare_entry("Voronoi interval", "1000", Integer(0),
                      "Steps between radical-Voronoi volume fractions phi_p of the intruders; "
                      "0: none");
    prm.leave_subsection();
    declare_coarse_graining_parameters(
      prm, "First step (the system's count, a restart's included) averaged");
    prm.enter_subsection("Checkpoint");
    prm.declare_entry("File", "checkpoint.bin", Anything(),
                      "Checkpoint file, relative to the output directory; written "
                      "atomically, so a crash or blow-up leaves the last one intact");
    prm.declare_entry("Every", "0", Integer(0), "Steps between checkpoints (0: none)");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    prm.declare_entry("Directory", "output/dpm_chute", Anything(),
                      "Output folder (relative to the working directory)");
    prm.declare_entry("Flow sample every", "1000", Integer(1),
                      "Steps between rows of flow.csv");
    prm.declare_entry("State file", "", Anything(),
                      "Also write the end state as a LAMMPS data file (relative to the output "
                      "directory; no contact history), e.g. a flowing state other runs start "
                      "from with Particles/Data file; empty: none");
    prm.declare_entry("Snapshot every", "10000", Integer(0),
                      "Steps between particle snapshots [steps]: particles_<step>.vtu (binary "
                      "VTU) in the Directory, listed in particles.pvd, and particles_final.vtu "
                      "at the end; 0: none (10000: one per time unit at t_c = 0.005, ~0.9 MB "
                      "for 6000 particles); the spin-up writes none");
    prm.declare_entry("Progress every", "100000", Integer(0),
                      "Steps between progress lines (step, time, <v_x>, elapsed, ETA); 0: none");
    prm.leave_subsection();
  }

  namespace
  {
    dem::ChuteSceneResult run_and_end_all_on_error(const dem::ChuteSceneSettings &s,
                                                   MPI_Comm                        comm)
    {
      try
        {
          return dem::run_chute_scene(s, nullptr, &std::cout);
        }
      catch (const std::exception &e)
        {
          // An error on one rank (a blow-up, a lost particle) would leave
          // the others waiting in the next collective call: end them all.
          if (dealii::Utilities::MPI::n_mpi_processes(comm) == 1)
            throw;
          std::cerr << "granflow: error on rank "
                    << dealii::Utilities::MPI::this_mpi_process(comm) << ": " << e.what()
                    << std::endl;
          MPI_Abort(comm, 1);
        }
      return {};
    }

    /// A run of the state alone before the measured one (the settling of a
    /// generated bed, the spin-up): no intruders, checkpoints, coarse
    /// graining or snapshots, at inclination theta, flow samples to
    /// flow_csv; its end state is written to state_file by rank 0 and read
    /// back on every rank.
    dem::LammpsData run_alone(const dem::ChuteSceneSettings &s, dem::LammpsData state,
                              double theta_degrees, std::uint64_t steps,
                              const std::string &flow_csv, const std::string &state_file,
                              MPI_Comm comm)
    {
      dem::ChuteSceneSettings alone = s;
      alone.initial_state       = std::make_shared<const dem::LammpsData>(std::move(state));
      alone.chute.theta_degrees = theta_degrees;
      alone.intruders.clear();
      alone.n_steps     = steps;
      alone.end_at_step = true;
      alone.checkpoint  = {};
      alone.cg_profile_csv.clear();
      alone.measurements_csv.clear();
      alone.profile_csv.clear();
      alone.timeseries_csv.clear();
      alone.snapshot_every = 0;
      alone.flow_csv       = flow_csv;
      alone.state_file     = state_file;
      run_and_end_all_on_error(alone, comm);
      MPI_Barrier(comm); // rank 0 has written the state
      return dem::read_lammps_data(state_file);
    }

    std::size_t count_type(const dem::LammpsData &d, int type)
    {
      return std::count_if(d.atoms.begin(), d.atoms.end(),
                           [type](const dem::LammpsAtom &a) { return a.type == type; });
    }

    /// The bed's own errors name its option; here they name the entry.
    dem::LammpsData make_bed_checked(const dem::ChuteBedOptions &bed)
    {
      if (!(bed.base_diameter > 0.))
        throw std::invalid_argument("Chute/Base particle diameter must be positive");
      if (!(bed.length_x >= 2. * std::max(1., bed.base_diameter)) ||
          !(bed.length_y >= 2. * std::max(1., bed.base_diameter)))
        throw std::invalid_argument(
          "Chute/Length x and Length y must be at least two particle diameters (of the bulk "
          "and of the base, Chute/Base particle diameter)");
      return dem::make_chute_bed(bed);
    }

    /// A restart continues its checkpoint: refuse one that this run cannot
    /// continue (another rank count) or whose physics the scene's entries
    /// would silently change (the checkpoint's are used).
    void check_restart(const dem::ChuteSceneSettings &s, MPI_Comm comm)
    {
      const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
      const std::string file = dem::checkpoint_file_to_restart(
        s.restart_from, dealii::Utilities::MPI::this_mpi_process(comm), n_ranks);
      dem::IntruderMonitor monitor;
      bool                 has_monitor = false;
      const dem::DemSystem sys = read_restart_checkpoint(file, [&] {
        return dem::read_checkpoint(file, [&](dem::BinaryReader &in) {
          monitor.load(in);
          has_monitor = true;
        });
      });
      if (sys.awaits_parallel_restore() && n_ranks == 1)
        throw std::invalid_argument(
          "Particles/Restart from: " + s.restart_from +
          " is one rank's file of a checkpoint a parallel run wrote; restart it on as many "
          "ranks as wrote it (mpirun -np N granflow ...) with Restart from naming the common "
          "path, without .rank<R>");
      if (s.end_at_step && s.n_steps < sys.steps_done())
        throw std::invalid_argument(
          "Particles/Steps = " + std::to_string(s.n_steps) + " ends before the step of the "
          "checkpoint " + s.restart_from + " (" + std::to_string(sys.steps_done()) +
          "): Steps is the system's step count at which the run ends; set it above that");
      const auto &c = s.chute;
      const dem::Vec3 g = sys.settings().gravity;
      const double gravity = std::sqrt(g.x * g.x + g.y * g.y + g.z * g.z);
      const double theta = std::atan2(g.x, -g.z) * 180.0 / M_PI;
      // The bulk pair (species 0, of mean mass m, reduced mass m/2):
      // k_n = m_r (pi^2 + ln^2 e) / t_c^2, gamma_n = -2 m_r ln e / t_c.
      double mass = 0.;
      std::size_t n = 0;
      const auto &p = sys.particles();
      for (std::size_t i = 0; i < p.size(); ++i)
        if (p.species[i] == 0)
          {
            mass += p.mass[i];
            ++n;
          }
      const dem::PairConstants &pc = sys.species()(0, 0);
      const double m_r = n > 0 ? 0.5 * mass / n : 0.5;
      const double half_rate = pc.gamma_n / (2. * m_r);
      const double t_c = M_PI / std::sqrt(std::max(pc.k_n / m_r - half_rate * half_rate, 1e-300));
      const double e = std::exp(-half_rate * t_c);
      const double dt = c.time_step > 0. ? c.time_step : c.contact_duration / 50.;
      check_restart_entries({{"Chute/Inclination", c.theta_degrees, theta},
                             {"Chute/Gravity", c.gravity, gravity},
                             {"Contact/Contact duration", c.contact_duration, t_c},
                             {"Contact/Restitution", c.restitution, e},
                             {"Contact/Friction", c.mu, pc.mu},
                             {"Particles/Time step (0: t_c/50)", dt, sys.settings().time_step}},
                            s.restart_from, 1e-4);
      // The intruders are measured as the checkpoint's run measured them.
      if (has_monitor)
        {
          const dem::MeasurementOptions &m = monitor.options(), &given = s.measurements;
          check_restart_entries(
            {{"Measurements/Sample interval", double(given.sample_interval), double(m.sample_interval)},
             {"Measurements/Start step", double(given.start_step), double(m.start_step)},
             {"Measurements/Profile bin width", given.profile_bin_width, m.profile_bin_width},
             {"Measurements/Exclusion distance", given.exclusion_distance, m.exclusion_distance},
             {"Measurements/Voronoi interval", double(given.voronoi_interval),
              double(m.voronoi_interval)}},
            s.restart_from);
        }
    }

    /// An intruder placed above the flowing layer would fall onto it or fly
    /// off: refuse it before the run. The layer's top: `settled_top` if
    /// positive (a generated bed that has not settled yet), else the highest
    /// flowing particle of the initial state.
    void check_intruders_in_layer(const dem::ChuteSceneSettings &s, double settled_top)
    {
      double top = settled_top;
      if (!(top > 0.))
        for (const auto &a : s.initial_state->atoms)
          if (a.type == 1)
            top = std::max(top, a.position.z);
      // The base: the highest base particle (type 2) of the initial state.
      double base = -std::numeric_limits<double>::infinity();
      if (s.initial_state)
        for (const auto &a : s.initial_state->atoms)
          if (a.type == 2)
            base = std::max(base, a.position.z + 0.5 * a.diameter);
      const double box_x = s.initial_state ? s.initial_state->hi.x - s.initial_state->lo.x : 0.,
                   box_y = s.initial_state ? s.initial_state->hi.y - s.initial_state->lo.y : 0.;
      for (std::size_t k = 0; k < s.intruders.size(); ++k)
        {
          const double z = s.intruders[k].position.z, r = 0.5 * s.intruders[k].size_ratio;
          const std::string which = "Intruders/Intruders: intruder " + std::to_string(k + 1) +
                                    " (S = " + std::to_string(s.intruders[k].size_ratio) + ")";
          if (z - r < base)
            throw std::invalid_argument(which + " at z = " + std::to_string(z) +
                                        " reaches into the rough base, whose top is at z = " +
                                        std::to_string(base) + "; place it higher (z - S/2 above "
                                        "the base)");
          // The neighbour search meets one periodic image only: each length
          // at least twice the largest contact range, 2 (2 r + skin).
          const double span = 2. * (2. * r + s.chute.skin);
          if (box_x > 0. && (box_x < span || box_y < span))
            throw std::invalid_argument(
              which + " is too large for the periodic box (" + std::to_string(box_x) + " x " +
              std::to_string(box_y) + ", Chute/Length x and Length y or the Data file's box): "
              "each periodic length must be at least 2 (S + Particles/Skin) = " +
              std::to_string(span) + "; use a smaller S or a larger box");
          if (z + r > top)
            throw std::invalid_argument(
              "Intruders/Intruders: intruder " + std::to_string(k + 1) + " (z = " +
              std::to_string(z) + ", radius " + std::to_string(r) +
              ") reaches above the flowing layer, whose top is at z = " + std::to_string(top) +
              "; place it lower (z + S/2 below the top)");
        }
    }
  } // namespace

  void run_dpm_chute(dealii::ParameterHandler &prm, const std::string &scene_file,
                     MPI_Comm comm)
  {
    namespace fs = std::filesystem;
    const fs::path base = fs::path(scene_file).parent_path();
    const auto resolve = [&](const std::string &p) {
      return p.empty() || fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string();
    };
    dem::ChuteSceneSettings s;
    dem::ChuteBedOptions    bed;
    prm.enter_subsection("Particles");
    s.data_file                       = resolve(prm.get("Data file"));
    s.restart_from                    = resolve(prm.get("Restart from"));
    bed.n_flowing                     = prm.get_integer("Number");
    bed.seed                          = prm.get_integer("Seed");
    bed.inertial_number               = prm.get_double("Initial inertial number");
    const long spin_up_entry          = prm.get_integer("Spin-up steps");
    const std::uint64_t settling_steps = prm.get_integer("Settling steps");
    s.n_steps                         = prm.get_integer("Steps");
    s.end_at_step                     = true;
    s.chute.time_step                 = prm.get_double("Time step");
    s.chute.skin                      = prm.get_double("Skin");
    s.chute.max_overlap_fraction      = prm.get_double("Max overlap fraction");
    s.chute.repartition_every         = prm.get_integer("Repartition every");
    prm.leave_subsection();
    prm.enter_subsection("Contact");
    s.chute.contact_duration   = prm.get_double("Contact duration");
    s.chute.restitution        = prm.get_double("Restitution");
    s.chute.mu                 = prm.get_double("Friction");
    s.chute.kt_over_kn         = prm.get_double("kt over kn");
    s.chute.gammat_over_gamman = prm.get_double("gammat over gamman");
    prm.leave_subsection();
    prm.enter_subsection("Chute");
    s.chute.theta_degrees = prm.get_double("Inclination");
    s.chute.gravity       = prm.get_double("Gravity");
    bed.length_x          = prm.get_double("Length x");
    bed.length_y          = prm.get_double("Length y");
    bed.base_diameter     = prm.get_double("Base particle diameter");
    prm.leave_subsection();
    bed.theta_degrees = s.chute.theta_degrees;
    bed.gravity       = s.chute.gravity;
    // A restart continues the checkpoint's intruders (and its chute and
    // measurement settings): the scene's own list is not read then.
    prm.enter_subsection("Intruders");
    if (s.restart_from.empty())
      for (const auto &spec : dealii::Utilities::split_string_list(prm.get("Intruders"), ';'))
        if (!spec.empty())
          s.intruders.push_back(parse_intruder_entry(spec));
    prm.leave_subsection();
    prm.enter_subsection("Measurements");
    s.measurements.sample_interval    = prm.get_integer("Sample interval");
    s.measurements.start_step         = prm.get_integer("Start step");
    s.measurements.profile_bin_width  = prm.get_double("Profile bin width");
    s.measurements.exclusion_distance = prm.get_double("Exclusion distance");
    s.measurements.voronoi_interval   = prm.get_integer("Voronoi interval");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    const std::string dir = prm.get("Directory");
    s.flow_sample_every   = prm.get_integer("Flow sample every");
    s.progress_every      = prm.get_integer("Progress every");
    const std::string state_file = prm.get("State file");
    s.snapshot_every      = prm.get_integer("Snapshot every"); // in the Directory
    prm.leave_subsection();
    const CoarseGrainingParameters cgp = read_coarse_graining_parameters(prm);
    const bool coarse_graining          = cgp.enabled;
    s.coarse_graining                   = cgp.options;
    prm.enter_subsection("Checkpoint");
    s.checkpoint.every = prm.get_integer("Every");
    if (s.checkpoint.every > 0)
      s.checkpoint.path = (fs::path(dir) / prm.get("File")).string();
    prm.leave_subsection();

    if (!(s.chute.restitution > 0.))
      throw std::invalid_argument("Contact/Restitution must be in (0, 1]");
    if (!(s.chute.contact_duration > 0.))
      throw std::invalid_argument("Contact/Contact duration must be positive");
    check_time_step(s.chute.time_step, s.chute.contact_duration);
    if (!(s.chute.max_overlap_fraction > 0.))
      throw std::invalid_argument("Particles/Max overlap fraction must be positive (the overlap "
                                  "over radius at which a step counts as blown up; 0.1 is usual)");
    // A run whose measurements start after its end has no intruder results
    // (a restart measures as its checkpoint says).
    if (s.restart_from.empty() && !s.intruders.empty() &&
        s.measurements.start_step >= s.n_steps)
      throw std::invalid_argument(
        "Measurements/Start step = " + std::to_string(s.measurements.start_step) +
        " is not below Particles/Steps = " + std::to_string(s.n_steps) +
        ": the intruders would not be measured at all (intruders.csv of NaNs); lower the start "
        "step or run longer");
    const bool generated = s.data_file.empty() && s.restart_from.empty(); // before it is read
    if (generated)
      dem::check_particles_fit_in_memory(bed.n_flowing, "Particles/Number");
    const std::uint64_t spin_up_steps =
      !s.restart_from.empty() ? 0 : spin_up_entry >= 0 ? spin_up_entry : generated ? 100000 : 0;
    if (!s.restart_from.empty() && spin_up_entry > 0)
      throw std::invalid_argument("Particles/Spin-up steps: a restart continues its checkpoint "
                                  "and has no spin-up; leave the entry out (or -1, 0)");
    if (!s.data_file.empty() && !fs::exists(s.data_file))
      throw std::invalid_argument("Particles/Data file: no file " + s.data_file);
    if (!s.restart_from.empty() && !s.data_file.empty())
      {
        // The checkpoint holds the whole state: the data file is not read.
        if (dealii::Utilities::MPI::this_mpi_process(comm) == 0)
          std::cout << "DPM chute: restart from " << s.restart_from
                    << "; Particles/Data file is not read" << std::endl;
        s.data_file.clear();
      }

    const unsigned int n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    const bool         root    = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
    if (n_ranks > 1)
      s.make_exchange = [comm]() { return dem::make_particle_handler_exchange(comm); };
    std::error_code ec; // all ranks: the folder may appear under another rank
    fs::create_directories(dir, ec);
    if (!state_file.empty())
      s.state_file = (fs::path(dir) / state_file).string();
    // A data file is read once: the intruder check, the spin-up and the run
    // all start from it.
    const std::string data_file = s.data_file; // cleared once read
    if (!s.data_file.empty())
      {
        try
          {
            s.initial_state =
              std::make_shared<const dem::LammpsData>(dem::read_lammps_data(s.data_file));
          }
        catch (const std::runtime_error &e)
          {
            throw std::invalid_argument(std::string("Particles/Data file: ") + e.what());
          }
        // The file's box is the run's: a length set to something else would
        // be shown in parameters.prm but not used.
        const double file_length[2] = {s.initial_state->hi.x - s.initial_state->lo.x,
                                       s.initial_state->hi.y - s.initial_state->lo.y};
        const double entry_length[2] = {bed.length_x, bed.length_y};
        const char  *entry_name[2]   = {"Length x", "Length y"};
        const double default_length[2] = {std::stod(default_length_x), std::stod(default_length_y)};
        for (int k = 0; k < 2; ++k)
          if (entry_length[k] != default_length[k] &&
              std::abs(entry_length[k] - file_length[k]) > 1e-9 * file_length[k])
            throw std::invalid_argument(
              "Chute/" + std::string(entry_name[k]) + " = " + std::to_string(entry_length[k]) +
              " but the box of Particles/Data file " + s.data_file + " is " +
              std::to_string(file_length[k]) +
              " long: a data file's box is used as it is; leave the entry out or set it to " +
              std::to_string(file_length[k]));
        s.data_file.clear();
      }
    if (!s.restart_from.empty())
      {
        // Each rank reads its own file: the first rank's refusal for all.
        std::string refusal;
        try
          {
            check_restart(s, comm);
          }
        catch (const std::invalid_argument &e)
          {
            refusal = e.what();
          }
        throw_if_any_rank(refusal, comm);
      }
    auto own = own_files(dir, {"flow.csv", "settling_flow.csv", "settled.data",
                               "spin_up_flow.csv", "spun_up.data", "cg_profile.csv",
                               "intruders.csv", "profile.csv", "intruder_timeseries.csv",
                               "particles.pvd"});
    own.emplace_back("the run's input Particles/Data file", data_file);
    if (!s.checkpoint.path.empty())
      {
        refuse_overwriting_own_files("Checkpoint/File", s.checkpoint.path, own);
        check_output_file_folder("Checkpoint/File", s.checkpoint.path);
      }
    if (!s.state_file.empty())
      {
        own.emplace_back("the run's checkpoint (Checkpoint/File)", s.checkpoint.path);
        own.emplace_back("the checkpoint it restarts from (Particles/Restart from)",
                         s.restart_from);
        refuse_overwriting_own_files("Output/State file", s.state_file, own);
        check_output_file_folder("Output/State file", s.state_file);
      }
    // Intruders against the layer they start in: here if that is the data
    // file's or the generated bed's unsettled one, after the spin-up if that
    // makes it (the spin-up writes files first).
    const bool layer_known = spin_up_steps == 0 && (!generated || settling_steps == 0);
    if (s.restart_from.empty() && !s.intruders.empty() && layer_known)
      check_intruders_in_layer(s, generated ? dem::chute_bed_settled_height(bed) : -1.);
    inputs_checked(); // every rank alike; the results start here

    // The initial state: the generated bed or the data file, then the
    // spin-up on it alone, whose end state the measured run starts from.
    if (generated)
      {
        // Settled first without the downhill pull: a lattice falling onto a
        // tilted base would gain speed along the slope as it falls, a
        // transient the flow then takes long to lose.
        dem::ChuteBedOptions lattice = bed;
        if (settling_steps > 0)
          lattice.inertial_number = 0.;
        dem::LammpsData state = make_bed_checked(lattice);
        if (root)
          std::cout << "DPM chute: generated bed of " << bed.n_flowing << " flowing and "
                    << count_type(state, 2) << " base particles (seed " << bed.seed
                    << "), settled depth ~" << dem::chute_bed_settled_height(bed) << std::endl;
        if (settling_steps > 0)
          {
            if (root)
              std::cout << "DPM chute: settling for " << settling_steps
                        << " steps with gravity normal to the base" << std::endl;
            state = run_alone(s, std::move(state), 0., settling_steps, dir + "/settling_flow.csv",
                              dir + "/settled.data", comm);
            dem::set_bagnold_velocity(state, bed);
          }
        s.initial_state = std::make_shared<const dem::LammpsData>(std::move(state));
      }
    if (spin_up_steps > 0)
      {
        if (root)
          std::cout << "DPM chute: spin-up of " << spin_up_steps << " steps without intruders"
                    << std::endl;
        s.initial_state = std::make_shared<const dem::LammpsData>(
          run_alone(s, *s.initial_state, s.chute.theta_degrees, spin_up_steps,
                    dir + "/spin_up_flow.csv", dir + "/spun_up.data", comm));
      }
    if (s.restart_from.empty() && !s.intruders.empty() && !layer_known)
      check_intruders_in_layer(s, generated && spin_up_steps == 0 && settling_steps == 0 ?
                                    dem::chute_bed_settled_height(bed) :
                                    -1.);
    s.flow_csv = dir + "/flow.csv";
    if (coarse_graining)
      s.cg_profile_csv = dir + "/cg_profile.csv";
    if (!s.intruders.empty() || !s.restart_from.empty()) // a restart continues its intruders
      {
        s.measurements_csv = dir + "/intruders.csv";
        s.profile_csv      = dir + "/profile.csv";
        s.timeseries_csv   = dir + "/intruder_timeseries.csv";
      }
    const dem::ChuteSceneResult r = run_and_end_all_on_error(s, comm);
    if (root)
      std::cout << "DPM chute: " << r.run.n_steps << " steps of " << r.run.n_flowing
                << " flowing particles on " << n_ranks << " rank(s) in " << r.run.wall_seconds
                << " s, " << r.run.flowing_particle_steps_per_second
                << " flowing-particle-steps/s (" << r.run.flowing_particle_steps_per_second / n_ranks
                << " per rank); results in " << dir << "/"
                << (s.cg_profile_csv.empty() ?
                      std::string() :
                      " (cg_profile.csv: " + std::to_string(r.n_profile_snapshots) +
                        " CG snapshots)")
                << std::endl;
    // An intruder's lag needs the undisturbed bulk velocity at its height:
    // with every bulk particle of its bin within the exclusion distance of
    // some intruder it is undefined, and intruders.csv would hold NaN.
    if (root)
      for (std::size_t k = 0; k < r.results.size(); ++k)
        if (r.results[k].n_samples > 0 && !std::isfinite(r.results[k].lag.mean))
          throw std::runtime_error(
            "Intruders: intruder " + std::to_string(k + 1) +
            " has no undisturbed bulk velocity at its height (lag_x = NaN in " + dir +
            "/intruders.csv): every bulk particle there lies within Measurements/Exclusion "
            "distance of an intruder. Use fewer or more widely spaced intruders, or a smaller "
            "Exclusion distance; the files are written for inspection");
  }
} // namespace granflow

#include "dpm_split_bottom_scene.h"

#include "dpm_common_parameters.h"
#include "output_folder.h"

#include "continuum/shear_band_fit.h"
#include "dem/checkpoint.h"
#include "dem/particle_snapshots.h"
#include "dem/split_bottom_wedge.h"

#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace granflow
{
  using namespace dealii::Patterns;

  void declare_dpm_split_bottom_parameters(dealii::ParameterHandler &prm)
  {
    // Chute units (d_b = 1, a mean particle has mass 1, g = 1) by default;
    // Double() patterns so that range errors get a named message from
    // dem::validate instead of a pattern mismatch.
    declare_dpm_common_parameters(
      prm, {"0.1", "Mass per volume; 0: a mean particle has mass 1 [m_b/d_b^3]",
            "Diameter of the bottom's and cylinders' random monolayer particles / d_b [-]",
            "Continue this checkpoint (relative to the scene file): cell, parameters and "
            "statistics come from it; only Steps may be raised"});
    prm.enter_subsection("Particles");
    prm.declare_entry("Insertion solids fraction", "0.3", Double(),
                      "Solids fraction of the loose random insertion before settling, in (0, "
                      "0.35] [-]");
    prm.declare_entry("Settled solids fraction", "0.6", Double(),
                      "Assumed solids fraction of the settled bed, in (0.3, 0.75): turns the "
                      "Fill height into a particle number [-]");
    prm.declare_entry("Settling steps", "30000", Integer(1),
                      "Time steps with everything at rest, gravity on; then the outer part "
                      "turns");
    prm.declare_entry("Steps", "200000", Integer(0), "Shear steps after settling (time steps)");
    prm.leave_subsection();

    prm.enter_subsection("Cell");
    prm.declare_entry("Inner radius", "12", Double(), "R_i of the fixed inner cylinder [d_b]");
    prm.declare_entry("Split radius", "30", Double(),
                      "R_s: the bottom turns with the outer cylinder for r >= R_s [d_b]");
    prm.declare_entry("Outer radius", "39", Double(), "R_o of the turning outer cylinder [d_b]");
    prm.declare_entry("Fill height", "7.2", Double(),
                      "Fill height H, > one diameter (sets the particle number with the "
                      "Settled solids fraction) [d_b]");
    prm.declare_entry("Wedge angle", "22.5", Double(),
                      "Angle of the ring simulated (rotationally periodic), in (0, 180] "
                      "[degrees]");
    prm.declare_entry("Angular velocity", "0.002", Double(),
                      "Omega of the outer bottom and cylinder, non-zero; its sign is the sense "
                      "of rotation [rad/sqrt(d_b/g)]");
    prm.declare_entry("Gravity", "1", Double(),
                      "|g|, along -z, > 0 (chute units: 1, the g of the time unit sqrt(d_b/g)) "
                      "[g]");
    prm.leave_subsection();

    prm.enter_subsection("Measurements");
    prm.declare_entry("Start step", "50000", Integer(0),
                      "First sampled shear step (the band needs a strain of order one)");
    prm.declare_entry("Sample interval", "100", Integer(1),
                      "Time steps between samples of the omega(r, z) profiles");
    prm.declare_entry("Radial bin width", "1", Double(),
                      "Radial width of the omega(r, z) bins (omega_profiles.csv, top_omega.csv) "
                      "[d_b]");
    prm.declare_entry("Height bin width", "1", Double(),
                      "Height of the omega(r, z) bins (omega_profiles.csv) [d_b]");
    prm.declare_entry("Top layer", "1.5", Double(),
                      "Thickness of the top layer below the settled surface: its omega(r) is "
                      "top_omega.csv and the band fit band_fit.csv [d_b]");
    prm.leave_subsection();

    prm.enter_subsection("Intruders");
    prm.declare_entry("Intruders", "", Anything(),
                      "';'-separated specs, each 'S=2,D=1,M=1,mode=free,r=29,theta=11.25,z=3' "
                      "(S, D, M: diameter, density and intruder-bulk friction over the bulk's; "
                      "mode free or z_fixed; r and theta (degrees, in [0, Wedge angle); "
                      "default: spread evenly) and z place the centre [d_b]); held at z from "
                      "the start (the fill settles around it) until the Release step; empty: "
                      "none. Not read on a restart, which continues "
                      "the checkpoint's intruders");
    prm.declare_entry("Release step", "0", Integer(0),
                      "Shear step at which free intruders are let go; until then each is held "
                      "at its z (free in r and theta) while the band forms");
    prm.declare_entry("Trajectory interval", "1000", Integer(1),
                      "Steps between samples of the intruders' paths "
                      "(intruder_trajectories.csv)");
    prm.leave_subsection();

    prm.enter_subsection("Checkpoint");
    prm.declare_entry("File", "checkpoint.bin", Anything(),
                      "Relative to the output directory; written atomically, so a crash or "
                      "blow-up leaves the last one intact");
    prm.declare_entry("Every", "0", Integer(0), "Steps between checkpoints (0: none)");
    prm.leave_subsection();

    declare_dpm_cell_output_parameters(prm, "output/dpm_split_bottom");
  }

  namespace
  {
    /// One Intruders/Intruders spec of the wedge: the chute's keys (S, D, M,
    /// mode, z) and r, theta (degrees) in place of x, y; mode free by default.
    dem::IntruderSpec parse_wedge_intruder(const std::string &text, std::size_t k,
                                           std::size_t n, double wedge_angle)
    {
      double r = NAN, theta = (k + 0.5) / n * wedge_angle;
      std::string rest;
      bool has_mode = false;
      for (const std::string &item : dealii::Utilities::split_string_list(text, ','))
        {
          const auto eq = item.find('=');
          const std::string key = item.substr(0, eq);
          if (key == "x" || key == "y" || key == "k")
            throw std::invalid_argument("Intruders/Intruders: '" + text + "': the wedge places "
                                        "intruders by r and theta (degrees), not '" + key + "'");
          if (key != "S" && key != "D" && key != "M" && key != "mode" && key != "r" &&
              key != "theta" && key != "z")
            throw std::invalid_argument("Intruders/Intruders: '" + text + "': unknown key '" +
                                        key + "' (the wedge's keys: S, D, M, mode, r, theta, z)");
          if ((key == "r" || key == "theta") && eq != std::string::npos)
            {
              double v = 0.0;
              try
                {
                  std::size_t used = 0;
                  v = std::stod(item.substr(eq + 1), &used);
                  if (used != item.size() - eq - 1)
                    throw std::invalid_argument("trailing characters");
                }
              catch (const std::exception &)
                {
                  throw std::invalid_argument("Intruders/Intruders: '" + text + "': " + key +
                                              " is not a number");
                }
              (key == "r" ? r : theta) = v;
              continue;
            }
          has_mode = has_mode || key == "mode";
          rest += (rest.empty() ? "" : ",") + item;
        }
      dem::IntruderSpec spec = parse_intruder_entry(rest);
      if (!has_mode)
        spec.motion = dem::IntruderMotion::free;
      if (!std::isfinite(r))
        throw std::invalid_argument("Intruders/Intruders: '" + text + "': give its radius r");
      if (!(theta >= 0.0 && theta < wedge_angle))
        {
          std::ostringstream m;
          m << "Intruders/Intruders: '" << text << "': theta must be in [0, " << wedge_angle
            << ") degrees (Cell/Wedge angle)";
          throw std::invalid_argument(m.str());
        }
      const double t = theta * M_PI / 180.0;
      spec.position.x = r * std::cos(t);
      spec.position.y = r * std::sin(t);
      return spec;
    }

    /// Erf fit of the top layer's profile, with 95 % intervals of R_c and W
    /// from refits of profiles drawn within each bin's interval (parametric
    /// bootstrap, 400 draws, normal bins).
    void write_band_fit(const std::string &path, const std::vector<dem::OmegaBin> &top,
                        double surface, double packing_fraction, std::ostream &log)
    {
      std::vector<double> r, omega, sd;
      for (const auto &b : top)
        if (b.omega.count() > 0 && std::isfinite(b.omega.mean()))
          {
            r.push_back(b.r);
            omega.push_back(b.omega.mean());
            const double ci = b.omega.ci95();
            sd.push_back(std::isfinite(ci) ? ci / 1.96 : 0.0);
          }
      // Noisy bins near 0 and 1 carry no information in erfinv space.
      const double band = 0.05;
      const ShearBandFit fit = fit_shear_band(r, omega, band);
      std::mt19937_64 rng(12345);
      std::normal_distribution<double> normal(0.0, 1.0);
      double sc = 0, sc2 = 0, sw = 0, sw2 = 0;
      unsigned int n = 0;
      for (int k = 0; k < 400 && fit.valid; ++k)
        {
          std::vector<double> o(omega);
          for (std::size_t i = 0; i < o.size(); ++i)
            o[i] += sd[i] * normal(rng);
          const ShearBandFit f = fit_shear_band(r, o, band);
          if (!f.valid)
            continue;
          sc += f.centre, sc2 += f.centre * f.centre, sw += f.width, sw2 += f.width * f.width;
          ++n;
        }
      auto ci = [n](double s, double s2) {
        return n > 1 ? 1.96 * std::sqrt(std::max(0.0, (s2 - s * s / n) / (n - 1))) : NAN;
      };
      std::ostringstream out;
      out << "quantity,value,ci95\n" << std::setprecision(8);
      // No fit: NaN, not the fit's zero-initialised centre and width.
      out << "R_c_top," << (fit.valid ? fit.centre : NAN) << ',' << ci(sc, sc2) << '\n';
      out << "W_top," << (fit.valid ? fit.width : NAN) << ',' << ci(sw, sw2) << '\n';
      out << "residual_rms," << fit.residual_symmetric << ",\n";
      out << "n_points," << fit.n_points << ",\n";
      out << "surface_height," << surface << ",\n";
      out << "packing_fraction," << packing_fraction << ",\n";
      dem::write_file_atomically(path, out.str()); // whole or not at all
      if (fit.valid)
        log << "split-bottom wedge: top layer erf fit R_c = " << fit.centre << " +- "
            << ci(sc, sc2) << ", W = " << fit.width << " +- " << ci(sw, sw2)
            << " (rms residual " << fit.residual_symmetric << ", " << fit.n_points
            << " bins)" << std::endl;
      else
        log << "split-bottom wedge: too few bins inside (0.05, 0.95) for an erf fit"
            << std::endl;
    }
  } // namespace

  void run_dpm_split_bottom(dealii::ParameterHandler &prm, const std::string &scene_file)
  {
    namespace fs = std::filesystem;
    dem::SplitBottomWedgeParameters    q;
    dem::SplitBottomWedgeRunOptions    o;
    const DpmCommonParameters common = read_dpm_common_parameters(prm, scene_file);
    common.assign_to(q);
    const std::string &restart_from = common.restart_from;
    prm.enter_subsection("Particles");
    q.insertion_packing_fraction = prm.get_double("Insertion solids fraction");
    q.settled_packing_fraction   = prm.get_double("Settled solids fraction");
    o.settling_steps             = prm.get_integer("Settling steps");
    o.shear_steps                = prm.get_integer("Steps");
    prm.leave_subsection();
    prm.enter_subsection("Cell");
    q.inner_radius = prm.get_double("Inner radius");
    q.split_radius = prm.get_double("Split radius");
    q.outer_radius = prm.get_double("Outer radius");
    q.fill_height  = prm.get_double("Fill height");
    q.wedge_angle  = prm.get_double("Wedge angle");
    q.omega        = prm.get_double("Angular velocity");
    q.gravity      = prm.get_double("Gravity");
    prm.leave_subsection();
    prm.enter_subsection("Measurements");
    o.start_step       = prm.get_integer("Start step");
    o.sample_interval  = prm.get_integer("Sample interval");
    o.radial_bin_width = prm.get_double("Radial bin width");
    o.height_bin_width = prm.get_double("Height bin width");
    o.top_layer        = prm.get_double("Top layer");
    prm.leave_subsection();
    prm.enter_subsection("Output");
    const std::string   dir            = prm.get("Directory");
    const std::uint64_t progress_every = prm.get_integer("Progress every");
    const std::uint64_t snapshot_every = prm.get_integer("Snapshot every");
    prm.leave_subsection();
    std::vector<dem::IntruderSpec> intruders;
    prm.enter_subsection("Intruders");
    o.release_step        = prm.get_integer("Release step");
    o.trajectory_interval = prm.get_integer("Trajectory interval");
    if (restart_from.empty())
      {
        std::vector<std::string> specs;
        for (const auto &spec : dealii::Utilities::split_string_list(prm.get("Intruders"), ';'))
          if (!spec.empty())
            specs.push_back(spec);
        for (std::size_t k = 0; k < specs.size(); ++k)
          intruders.push_back(parse_wedge_intruder(specs[k], k, specs.size(), q.wedge_angle));
      }
    prm.leave_subsection();
    prm.enter_subsection("Checkpoint");
    const std::uint64_t checkpoint_every = prm.get_integer("Every");
    const std::string   checkpoint_path  = (fs::path(dir) / prm.get("File")).string();
    prm.leave_subsection();
    if (o.start_step >= o.shear_steps && o.shear_steps > 0)
      throw std::invalid_argument("Measurements/Start step must be below Particles/Steps");
    if (!intruders.empty() && o.release_step >= o.shear_steps)
      throw std::invalid_argument("Intruders/Release step must be below Particles/Steps");

    fs::create_directories(dir);
    if (checkpoint_every > 0)
      {
        refuse_overwriting_own_files(
          "Checkpoint/File", checkpoint_path,
          own_files(dir, {"intruder_trajectories.csv", "particles_final.vtu", "top_omega.csv",
                          "omega_profiles.csv", "band_fit.csv", "particles.pvd"}));
        check_output_file_folder("Checkpoint/File", checkpoint_path);
      }
    std::unique_ptr<dem::SplitBottomWedge> cell;
    if (!restart_from.empty())
      {
        cell = read_restart_checkpoint(restart_from, [&] {
          return dem::SplitBottomWedge::read_checkpoint(
            dem::checkpoint_file_to_restart(restart_from, 0, 1), o.shear_steps);
        });
        std::cout << "split-bottom wedge: restarted from " << restart_from << " at step "
                  << cell->steps_done() << std::endl;
      }
    else
      cell = std::make_unique<dem::SplitBottomWedge>(q, o, intruders);
    if (!restart_from.empty())
      {
        // The checkpoint's physics is continued: entries that differ from it
        // would silently not apply.
        const auto &k = cell->parameters();
        check_restart_entries(
          {{"Cell/Inner radius", q.inner_radius, k.inner_radius},
           {"Cell/Split radius", q.split_radius, k.split_radius},
           {"Cell/Outer radius", q.outer_radius, k.outer_radius},
           {"Cell/Wedge angle", q.wedge_angle, k.wedge_angle},
           {"Cell/Angular velocity", q.omega, k.omega},
           {"Cell/Gravity", q.gravity, k.gravity},
           {"Contact/Contact duration", q.contact.contact_duration, k.contact.contact_duration},
           {"Contact/Restitution", q.contact.restitution, k.contact.restitution},
           {"Contact/Friction", q.contact.mu, k.contact.mu},
           {"Particles/Time step (0: t_c/50)", resolved_dt(q.contact), resolved_dt(k.contact)},
           {"Intruders/Release step", static_cast<double>(o.release_step),
            static_cast<double>(cell->options().release_step)},
           {"Intruders/Trajectory interval", static_cast<double>(o.trajectory_interval),
            static_cast<double>(cell->options().trajectory_interval)}},
          restart_from);
      }
    inputs_checked(); // the results start here
    // Snapshots of the owned particles (the wedge's ghost images left out).
    dem::SnapshotSeries snapshots(dir, "particles");
    if (!restart_from.empty() && snapshot_every > 0)
      snapshots.restart(cell->steps_done());
    std::function<void(const dem::SplitBottomWedge &)> after_step;
    if (snapshot_every > 0)
      after_step = [&](const dem::SplitBottomWedge &c) {
        if (c.steps_done() % snapshot_every == 0)
          snapshots.write(c.steps_done(), c.system().time(), c.system());
      };
    const auto &cq = cell->parameters();
    std::cout << "split-bottom wedge: " << cq.wedge_angle << " deg of the ring, R_i = "
              << cq.inner_radius << ", R_s = " << cq.split_radius << ", R_o = "
              << cq.outer_radius << ", H = " << cq.fill_height << ", Omega = " << cq.omega
              << "; " << cell->n_bulk() << " bulk particles, "
              << cell->system().n_owned() - cell->n_bulk() - cell->intruders().size()
              << " wall particles, " << cell->intruders().size() << " intruders, dt = "
              << cell->system().settings().time_step << std::endl;
    const std::string trajectories = dir + "/intruder_trajectories.csv";
    auto write_trajectories = [&] {
      if (cell->intruders().empty())
        return;
      std::ostringstream out; // whole or not at all
      dem::write_intruder_trajectories(out, cell->intruders(), cell->intruder_samples());
      dem::write_file_atomically(trajectories, out.str());
    };
    while (cell->steps_done() < cell->total_steps())
      {
        const std::uint64_t next =
          checkpoint_every > 0 ?
            std::min(cell->total_steps(),
                     (cell->steps_done() / checkpoint_every + 1) * checkpoint_every) :
            cell->total_steps();
        cell->advance(next, &std::cout, progress_every, after_step);
        if (checkpoint_every > 0)
          {
            cell->write_checkpoint(checkpoint_path);
            write_trajectories(); // the paths so far, beside their checkpoint
          }
      }
    write_trajectories();
    for (std::size_t k = 0; k < cell->intruders().size(); ++k)
      {
        // First and last samples after the release, and the mean velocities between.
        const dem::WedgeIntruderSample *first = nullptr, *last = nullptr;
        for (const auto &a : cell->intruder_samples())
          if (a.intruder == k && (a.released || cell->intruders()[k].spec.motion !=
                                                  dem::IntruderMotion::free))
            {
              if (!first)
                first = &a;
              last = &a;
            }
        if (!first || last == first)
          continue;
        const double dt = last->time - first->time;
        std::cout << "split-bottom wedge: intruder " << k + 1 << " ("
                  << dem::describe(cell->intruders()[k].spec) << ") from (r, z) = ("
                  << first->r << ", " << first->z << ") at t = " << first->time << " to ("
                  << last->r << ", " << last->z << ") at t = " << last->time
                  << ": mean dz/dt = " << (last->z - first->z) / dt
                  << ", dr/dt = " << (last->r - first->r) / dt << std::endl;
      }
    dem::write_particles_vtu(dir + "/particles_final.vtu", cell->system());
    {
      std::ostringstream out; // whole or not at all
      dem::write_omega_profile(out, cell->top_profile(), false);
      dem::write_file_atomically(dir + "/top_omega.csv", out.str());
    }
    {
      std::ostringstream out;
      dem::write_omega_profile(out, cell->profile(), true);
      dem::write_file_atomically(dir + "/omega_profiles.csv", out.str());
    }
    write_band_fit(dir + "/band_fit.csv", cell->top_profile(), cell->surface_height(),
                   cell->packing_fraction(), std::cout);
    std::cout << "split-bottom wedge: " << cell->n_samples() << " samples, surface at z = "
              << cell->surface_height() << ", bed packing fraction "
              << cell->packing_fraction() << ", " << cell->wall_seconds()
              << " s of stepping; results in " << dir
              << "/ (top_omega.csv, omega_profiles.csv, band_fit.csv, "
              << (cell->intruders().empty() ? "" : "intruder_trajectories.csv, ")
              << (snapshots.entries().empty() ? "" : "particles.pvd, ") << "particles_final.vtu)"
              << std::endl;
  }
} // namespace granflow

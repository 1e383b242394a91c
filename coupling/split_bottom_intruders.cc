#include "split_bottom_intruders.h"

#include "intruder/output.h"
#include "intruder/paths_vtp.h"

#include "dem/output_check.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/timer.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

namespace granflow::coupling
{
  using namespace intruder;

  namespace
  {

    std::string trim(const std::string &s)
    {
      const auto b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
      return b == std::string::npos ? "" : s.substr(b, e - b + 1);
    }
  } // namespace

  std::vector<std::pair<double, double>> parse_release_points(const std::string &text)
  {
    std::vector<std::pair<double, double>> pts;
    std::stringstream                      all(text);
    std::string                            item;
    while (std::getline(all, item, ';'))
      {
        if (trim(item).empty())
          continue;
        std::istringstream in(item);
        double             r = NAN, z = NAN;
        std::string        rest;
        if (!(in >> r >> z) || (in >> rest))
          throw std::invalid_argument("Intruders/Release points: '" + trim(item) +
                                      "' is not a pair 'r z' (pairs separated by ';')");
        pts.emplace_back(r, z);
      }
    return pts;
  }

  void declare_intruder_parameters(dealii::ParameterHandler &prm)
  {
    using namespace dealii::Patterns;
    prm.enter_subsection("Intruders");
    prm.declare_entry("Release points", "", Anything(),
                      "Release positions 'r z' [m] separated by ';' (e.g. '0.07 0.015; 0.09 "
                      "0.015'), at theta = 0, i.e. (x, y, z) = (r, 0, z). Empty: no intruder "
                      "stage. Every intruder starts with the base-flow velocity (no lag).");
    prm.declare_entry("Size ratio", "2", Double(0.),
                      "S = d_p/d_b: intruder over bulk (Material/Particle diameter) diameter; "
                      "the dissertation force model takes 1 <= S <= 3.2, the intruders its "
                      "buoyancy B(S) was fitted on (docs/physics.md 5; checked before the "
                      "flow is solved) [-]");
    prm.declare_entry("Density ratio", "1", Double(0.),
                      "D = rho_intruder/rho_p: intruder over bulk particle density [-]");
    prm.declare_entry("Friction ratio", "1", Double(0.),
                      "M = mu_pb/mu_bb (carried to the output; no force term uses it) [-]");
    prm.declare_entry("Force model", "dissertation", Selection("dissertation|northwestern"),
                      "dissertation: gravity, buoyancy -(phi B/D) F_g, viscosity-gradient lift, "
                      "Stokes drag (1 <= S <= 3.2); northwestern: gravity, -f_g V grad p, f_k V "
                      "(p/gdot) grad gdot, drag c_d(R, I) pi eta d_p, and (V/phi) div tau only "
                      "with Northwestern/Stress reference = true (intruder/README.md)");
    prm.declare_entry("Integrator", "overdamped", Selection("overdamped|inertial"),
                      "overdamped: terminal velocity v = u + F/K (Dormand-Prince 5(4)); "
                      "inertial: exponential integrator, exact in the linear drag");
    prm.declare_entry("Tolerance", "1e-6", Double(0.),
                      "Per-step error control, relative: |dx| <= tol H, |dv| <= tol Omega R_o + "
                      "tol |v| [-]");
    prm.declare_entry("End time", "3000", Double(0.),
                      "t_end of every trajectory (a turn of the outer wall takes 2 pi / |Omega|) "
                      "[s]");
    prm.declare_entry("Output interval", "10", Double(),
                      "Samples at multiples of this; 0: every accepted step; < 0: first "
                      "and last only [s]");
    prm.declare_entry("Maximum steps", "200000", Integer(1),
                      "Integrator steps per trajectory at most");
    prm.declare_entry("Minimum shear rate", "1e-4", Double(0.),
                      "|gdot| below this times |Omega| counts as static (the trajectory ends "
                      "with entered_undefined_flow) [-]");
    prm.enter_subsection("Dissertation");
    // Defaults: the calibration on granflow's own DPM chute runs
    // (benchmarks/validation, report sections 2 and 7), the best-supported
    // values there are; none is refitted on split-bottom runs
    // (benchmarks/validation/intruders checks them there).
    prm.declare_entry("Voronoi exponent", "-1.253", Double(),
                      "c of phi_p(S) = (phi - 1) S^c + 1; default: DPM chute calibration, -1.253 "
                      "+- 0.010 (95 %) (the dissertation's 3D fit, Eq. 2.6: -1.2) [-]");
    prm.declare_entry("c_Lx", "4.51", Double(),
                      "Along-flow lift coefficient; default: C = 4.51 +- 0.45 (95 %) of the "
                      "default Lift law, fitted on the DPM chute and plate-shear tethered "
                      "intruders together (a constant c_L: 6.6 +- 0.9 in the chute, 2.1 +- 0.3 "
                      "in the plate cell; benchmarks/validation/lift_law); 0: off [-]");
    prm.declare_entry("c_Lz", "4.51", Double(),
                      "Lift coefficient along -grad eta; default as c_Lx; 0: off [-]");
    prm.declare_entry("c_d", "2.563", Double(0.),
                      "Stokes drag coefficient (every axis); default: DPM chute free intruders, "
                      "2.563 +- 0.849 (95 %) [-]");
    prm.declare_entry("Lift law", "gradient_power",
                      Selection(DissertationCoefficients::lift_law_names),
                      "constant: c_Lx, c_Lz as set; gradient_power (default: of the laws tried, "
                      "the one that errs least on the DPM chute and plate data together, and on "
                      "the split-bottom intruders; none carries over within the intervals, "
                      "benchmarks/validation/lift_law): both times (G/0.5)^n, G = |gdot| |grad "
                      "eta| / (phi rho_p |g|) clamped to [0.19, 7], the fitted range");
    prm.declare_entry("Lift exponent", "-0.373", Double(),
                      "n of Lift law = gradient_power (fit: -0.373 +- 0.063, 95 %; not drawn "
                      "for the bands) [-]");
    prm.leave_subsection();
    prm.enter_subsection("Uncertainty");
    prm.declare_entry("Samples", "0", Integer(0),
                      "Draws of the dissertation model's calibrated coefficients (normal within "
                      "the 95 % half-widths below) integrated beside the nominal path: 5/50/95 % "
                      "bands of r(t), z(t) and the arrival time (intruders_bands.csv, "
                      "intruders_band_summary.csv); 0: none");
    prm.declare_entry("Seed", "1", Integer(0), "Seed of the draws");
    prm.declare_entry("Voronoi exponent half-width", "0.010", Double(0.),
                      "95 % half-width of the buoyancy exponent c (DPM chute calibration: c = "
                      "-1.253 +- 0.010) [-]");
    prm.declare_entry("c_L half-width", "0.45", Double(0.),
                      "95 % half-width of c_L = c_Lx = c_Lz (default: the gradient-power law's "
                      "C = 4.51 +- 0.45; the chute's constant c_L: 5.671 +- 2.022); drawn around "
                      "the c_Lx and c_Lz set (none when they are 0) [-]");
    prm.declare_entry("c_d half-width", "0.849", Double(0.),
                      "95 % half-width of c_d (DPM chute free intruders: 2.563 +- 0.849) [-]");
    prm.leave_subsection();
    prm.enter_subsection("Northwestern");
    const NorthwesternCoefficients nw;
    const std::pair<const char *, double> entries[] = {
      {"g1", nw.g1}, {"g2", nw.g2}, {"g3", nw.g3}, {"g4", nw.g4}, {"k1", nw.k1}, {"k2", nw.k2},
      {"k3", nw.k3}, {"k4", nw.k4}, {"d0", nw.d0}, {"d1", nw.d1}, {"d2", nw.d2}, {"d3", nw.d3}};
    for (const auto &[n, v] : entries)
      {
        std::ostringstream s;
        s << std::setprecision(17) << v;
        prm.declare_entry(n, s.str(), Double(),
                          "f_g = [1 - g1 e^(-R/g2)] [1 + g3 e^(-R/g4)], f_k = k1 tanh((R - "
                          "1)/k2) [1 + k3 e^(-R/k4)], c_d = d0 - d1 e^(-d2 R) + d3 I R, with R "
                          "the size ratio S (Force model = northwestern) [-]");
      }
    prm.declare_entry("Stress reference", "false", Bool(),
                      "Add the along-flow reference force (V_p/phi) div tau to the northwestern "
                      "model: granflow's borrowing of the x-row of the dissertation's reference "
                      "force (Eq. 5.13), not part of Jing et al.'s model. Default false: the "
                      "published model (docs/physics.md 5)");
    prm.leave_subsection();
    prm.leave_subsection();
  }

  IntruderStageSettings parse_intruder_parameters(dealii::ParameterHandler &prm,
                                                  const AnnulusGeometry &g, double omega,
                                                  double grain_diameter)
  {
    IntruderStageSettings s;
    prm.enter_subsection("Intruders");
    s.release_rz    = parse_release_points(prm.get("Release points"));
    s.intruder.S    = prm.get_double("Size ratio");
    s.intruder.D    = prm.get_double("Density ratio");
    s.intruder.M    = prm.get_double("Friction ratio");
    // Checked here, before the flow is solved: the integrator would refuse
    // every intruder only after it.
    if (!(s.intruder.S > 0.))
      throw std::invalid_argument("Intruders/Size ratio = " + std::to_string(s.intruder.S) +
                                  ": the intruder-to-grain diameter ratio S must be positive");
    if (!(s.intruder.D > 0.))
      throw std::invalid_argument("Intruders/Density ratio = " + std::to_string(s.intruder.D) +
                                  ": the intruder-to-grain density ratio D must be positive");
    const bool nw   = prm.get("Force model") == "northwestern";
    s.model         = nw ? ForceModelConfig::northwestern_model() :
                           ForceModelConfig::dissertation_model();
    s.model.dimension = 3;
    auto &I           = s.integrator;
    I.mode = prm.get("Integrator") == "inertial" ? Mode::inertial : Mode::overdamped;
    const double tol = prm.get_double("Tolerance");
    I.abs_tol_x       = tol * (g.z_top - g.z_bottom);
    I.abs_tol_v       = tol * omega * g.outer_radius;
    I.rel_tol         = tol;
    I.t_end           = prm.get_double("End time");
    I.output_interval = prm.get_double("Output interval");
    I.max_steps       = prm.get_integer("Maximum steps");
    I.gdot_min        = prm.get_double("Minimum shear rate") * omega;
    I.initial_step    = 1e-3 / omega;
    prm.enter_subsection("Dissertation");
    s.model.dissertation.voronoi_exponent = prm.get_double("Voronoi exponent");
    s.model.dissertation.c_Lx             = prm.get_double("c_Lx");
    s.model.dissertation.c_Lz             = prm.get_double("c_Lz");
    const double cd                       = prm.get_double("c_d");
    s.model.dissertation.c_d              = {cd, cd, cd};
    s.model.dissertation.lift_law =
      DissertationCoefficients::lift_law_from_string(prm.get("Lift law"));
    s.model.dissertation.lift_exponent = prm.get_double("Lift exponent");
    prm.leave_subsection();
    prm.enter_subsection("Uncertainty");
    s.uncertainty.samples             = prm.get_integer("Samples");
    s.uncertainty.seed                = prm.get_integer("Seed");
    s.uncertainty.voronoi_exponent_ci = prm.get_double("Voronoi exponent half-width");
    s.uncertainty.c_L_ci              = prm.get_double("c_L half-width");
    s.uncertainty.c_d_ci              = prm.get_double("c_d half-width");
    prm.leave_subsection();
    validate(s.uncertainty); // before the flow is solved
    prm.enter_subsection("Northwestern");
    auto &c = s.model.northwestern;
    double *targets[] = {&c.g1, &c.g2, &c.g3, &c.g4, &c.k1, &c.k2,
                         &c.k3, &c.k4, &c.d0, &c.d1, &c.d2, &c.d3};
    const char *names[] = {"g1", "g2", "g3", "g4", "k1", "k2", "k3", "k4", "d0", "d1", "d2", "d3"};
    for (int k = 0; k < 12; ++k)
      *targets[k] = prm.get_double(names[k]);
    if (nw)
      s.model.enable(ForceTerm::nw_stress_reference, prm.get_bool("Stress reference"));
    prm.leave_subsection();
    const std::string model_name = prm.get("Force model");
    prm.leave_subsection();
    // What the force model would refuse for every release (an S outside the
    // buoyancy fit's range, ...) stops the run here, before the flow solve.
    try
      {
        ForceModel(s.model).check_intruder(s.intruder);
      }
    catch (const std::invalid_argument &e)
      {
        std::ostringstream m;
        m << "Intruders (Size ratio = " << s.intruder.S << ", Density ratio = " << s.intruder.D
          << ", Force model = " << model_name << "): " << e.what();
        throw std::invalid_argument(m.str());
      }
    if (!(tol > 0.))
      throw std::invalid_argument("Intruders/Tolerance must be positive");
    if (!(I.t_end > 0.))
      throw std::invalid_argument("Intruders/End time must be positive");
    for (const auto &[r, z] : s.release_rz)
      if (!(r > g.inner_radius && r < g.outer_radius && z > g.z_bottom && z < g.z_top))
        {
          std::ostringstream m;
          m << "Intruders/Release points: (" << r << ", " << z << ") is outside the cell ("
            << g.inner_radius << " < r < " << g.outer_radius << ", " << g.z_bottom << " < z < "
            << g.z_top << ")";
          throw std::invalid_argument(m.str());
        }
    // The intruder's sphere (diameter S d) must start clear of the bottom and
    // the surface: checked here, before the flow is solved, as the
    // integrator would check it after.
    const double r_p = 0.5 * s.intruder.S * grain_diameter;
    for (const auto &[r, z] : s.release_rz)
      if (grain_diameter > 0. && !(z - r_p > g.z_bottom && z + r_p < g.z_top))
        {
          std::ostringstream m;
          m << "Intruders/Release points: the intruder released at (" << r << ", " << z
            << ") has radius S d / 2 = " << r_p << " m (Intruders/Size ratio = "
            << s.intruder.S << ", Material/Particle diameter = " << grain_diameter
            << " m) and must start with " << g.z_bottom + r_p << " < z < " << g.z_top - r_p
            << ", clear of the bottom and the surface";
          throw std::invalid_argument(m.str());
        }
    return s;
  }

  void write_annulus_paths_vtp(const std::string &file, const std::vector<Trajectory> &trs)
  {
    std::vector<std::vector<double>> th;
    for (const auto &tr : trs)
      th.push_back(unwrapped_theta(tr));
    intruder::write_paths_vtp(
      file, trs,
      {{"r",
        [&](std::size_t i, std::size_t k) {
          return std::hypot(trs[i].samples[k].x.x, trs[i].samples[k].x.y);
        }},
       {"theta", [&](std::size_t i, std::size_t k) { return th[i][k]; }}});
  }

  IntruderStageResult run_intruder_stage(const SolutionBaseFlow      &flow,
                                         const IntruderStageSettings &settings,
                                         const std::string &directory, MPI_Comm comm, bool print)
  {
    IntruderStageResult res;
    if (settings.release_rz.empty())
      return res;
    const bool       root = dealii::Utilities::MPI::this_mpi_process(comm) == 0;
    dealii::Timer    timer;
    const ForceModel model(settings.model);
    const std::size_t evals0 = flow.n_evaluations();
    // Redundant on every rank, same order: the base flow's collective
    // evaluations match call for call.
    for (std::size_t k = 0; k < settings.release_rz.size(); ++k)
      {
        IntruderSpec spec;
        spec.intruder = settings.intruder;
        spec.x0       = {settings.release_rz[k].first, 0., settings.release_rz[k].second};
        spec.id       = int(k);
        try
          {
            res.trajectories.push_back(integrate(flow, model, spec, settings.integrator));
          }
        catch (const std::invalid_argument &e)
          {
            res.refused.push_back("intruder " + std::to_string(k) + ": " + e.what());
          }
      }
    if (settings.uncertainty.samples > 0 && !has_calibration_intervals(settings.model) &&
        print && root)
      std::cout << "Intruders: no calibration bands (Intruders/Uncertainty/Samples = "
                << settings.uncertainty.samples
                << "): the Northwestern model's published coefficients carry no intervals"
                << std::endl;
    if (settings.uncertainty.samples > 0 && has_calibration_intervals(settings.model) &&
        res.refused.empty())
      {
        const auto models = draw_models(settings.model, settings.uncertainty);
        for (const auto &tr : res.trajectories)
          {
            IntruderSpec spec;
            spec.intruder = settings.intruder;
            spec.x0       = tr.samples.front().x;
            spec.id       = tr.id;
            const double t0 = timer.wall_time();
            if (print && root)
              std::cout << "Intruder " << tr.id << ": integrating " << models.size()
                        << " calibration draws for its bands ..." << std::flush;
            try
              {
                res.bands.push_back(propagate(flow, models, spec, settings.integrator));
                if (print && root)
                  std::cout << " " << timer.wall_time() - t0 << " s" << std::endl;
              }
            catch (const std::invalid_argument &e)
              {
                res.refused.push_back("intruder " + std::to_string(tr.id) +
                                      ", a draw of its calibration band: " + e.what());
              }
          }
      }
    res.wall_time   = timer.wall_time();
    res.evaluations = flow.n_evaluations() - evals0;
    if (!root)
      return res;

    if (!directory.empty())
      {
        std::filesystem::create_directories(directory);
        // Trajectories: the intruder module's columns, then r and theta
        // (unwrapped) of the same sample.
        std::ostringstream csv;
        csv << std::setprecision(12);
        write_trajectory_csv(csv, res.trajectories, model);
        std::istringstream lines(csv.str());
        std::ofstream      out(directory + "/intruders.csv");
        out << std::setprecision(12);
        std::string line;
        std::getline(lines, line);
        out << line << ",r,theta\n";
        for (const auto &tr : res.trajectories)
          {
            const auto th = unwrapped_theta(tr);
            for (std::size_t k = 0; k < tr.samples.size() && std::getline(lines, line); ++k)
              out << line << ',' << std::hypot(tr.samples[k].x.x, tr.samples[k].x.y) << ','
                  << th[k] << '\n';
          }
        close_checked(out, directory + "/intruders.csv"); // a full disk names the file
        std::ostringstream ev;
        ev << std::setprecision(12);
        write_events_csv(ev, res.trajectories);
        std::istringstream ev_lines(ev.str());
        std::ofstream      ev_out(directory + "/intruders_events.csv");
        ev_out << std::setprecision(12);
        std::getline(ev_lines, line);
        ev_out << line << ",r,theta\n";
        for (const auto &tr : res.trajectories)
          if (std::getline(ev_lines, line))
            ev_out << line << ',' << std::hypot(tr.samples.back().x.x, tr.samples.back().x.y)
                   << ',' << unwrapped_theta(tr).back() << '\n';
        close_checked(ev_out, directory + "/intruders_events.csv");
        if (!res.bands.empty())
          {
            std::ostringstream b, m;
            write_bands_csv(b, res.bands);
            write_band_summary_csv(m, res.bands);
            for (const auto &[file, text] : {std::pair{"/intruders_bands.csv", b.str()},
                                             std::pair{"/intruders_band_summary.csv", m.str()}})
              {
                std::ofstream f(directory + file);
                f << text;
                close_checked(f, directory + file);
              }
          }
        write_annulus_paths_vtp(directory + "/intruder_paths.vtp", res.trajectories);
        intruder::write_paths_pvd(directory + "/intruder_paths.pvd", "intruder_paths.vtp");
      }
    if (print)
      {
        const auto &g = flow.geometry();
        std::cout << "Intruders (S = " << settings.intruder.S << ", D = " << settings.intruder.D
                  << ", "
                  << (model.decomposition() == Decomposition::dissertation ? "dissertation" :
                                                                             "northwestern")
                  << " model, "
                  << (settings.integrator.mode == Mode::inertial ? "inertial" : "overdamped")
                  << "): " << res.evaluations << " base-flow evaluations, " << res.wall_time
                  << " s\n";
        for (const auto &tr : res.trajectories)
          {
            const auto  &a = tr.samples.front(), &b = tr.samples.back();
            const double r0 = std::hypot(a.x.x, a.x.y), r1 = std::hypot(b.x.x, b.x.y);
            std::string  where;
            const double radius = 0.5 * tr.intruder.S * flow.grain().diameter;
            if (tr.event.type == EventType::entered_undefined_flow)
              where = r1 - radius < g.inner_radius + radius ? " (at the inner cylinder)" :
                      r1 + radius > g.outer_radius - radius ? " (at the outer cylinder)" :
                                                              "";
            std::cout << "  intruder " << tr.id << ": (r, z) = (" << r0 << ", " << a.x.z
                      << ") -> (" << r1 << ", " << b.x.z << ") m, theta = "
                      << unwrapped_theta(tr).back() << " rad, t = " << b.t << " s: "
                      << name(tr.event.type) << where
                      << (tr.event.detail.empty() ? "" : " [" + tr.event.detail + "]") << '\n';
          }
        for (const auto &b : res.bands)
          std::cout << "  intruder " << b.id << ", 5/50/95 % of " << b.draws
                    << " calibration draws: ends at r = " << b.r_end.q05 << " / " << b.r_end.q50
                    << " / " << b.r_end.q95 << " m, z = " << b.z_end.q05 << " / " << b.z_end.q50
                    << " / " << b.z_end.q95 << " m; " << b.arrived << " arrive ("
                    << name(b.most_common_event) << " the most common end), t = "
                    << b.t_arrival.q05 << " / " << b.t_arrival.q50 << " / " << b.t_arrival.q95
                    << " s (inf: not arrived by the End time)\n";
        for (const auto &m : res.refused)
          std::cout << "  refused: " << m << '\n';
        std::cout << std::flush;
      }
    // A refused intruder is a wrong input, not a result: the run must not
    // end with exit 0 and an incomplete intruders.csv.
    if (!res.refused.empty())
      throw std::invalid_argument("Intruders: " + std::to_string(res.refused.size()) +
                                  " intruder(s) refused, the first: " + res.refused.front());
    return res;
  }
} // namespace granflow::coupling

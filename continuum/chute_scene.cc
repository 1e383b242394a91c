#include "chute_scene.h"

#include "flow_solver.h"
#include "rheology_parameters.h"

#include "dem/output_check.h"

#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/tria.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/numerics/vector_tools_boundary.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>

namespace granflow
{
  using namespace dealii;

  ChuteDepthProfile::ChuteDepthProfile(const Rheology &law, const Regularisation &reg,
                                       double rho_b, double g, double theta, double h,
                                       unsigned int n)
    : depth(h), dz(h / n), p_gradient(rho_b * g * std::cos(theta)), gdot(n + 1, 0.), u(n + 1, 0.)
  {
    const double tan_theta = std::tan(theta);
    for (unsigned int k = 0; k <= n; ++k)
      {
        const double p   = p_gradient * (h - k * dz);
        const double tau = tan_theta * p;
        if (!(tau > 0.))
          continue; // the free surface: no stress, no shear
        // tau(gdot) = eta(gdot_reg, p_reg) gdot rises monotonically for the
        // friction laws: bisect in ln(gdot) over 40 decades.
        const auto stress = [&](double rate) {
          return regularised_viscosity(law, reg, rate * rate, p).eta * rate;
        };
        double lo = std::log(1e-30), hi = std::log(1e10);
        if (stress(std::exp(hi)) < tau)
          throw std::runtime_error(
            "Geometry/Inclination = " + std::to_string(theta * 180. / M_PI) +
            " degrees is above the law's friction limit: its stress cannot reach tan(theta) p "
            "at any shear rate (no steady chute flow); lower the inclination or choose a law "
            "with a larger limiting friction (Rheology/Model)");
        for (int it = 0; it < 200 && hi - lo > 1e-14; ++it)
          {
            const double mid = 0.5 * (lo + hi);
            (stress(std::exp(mid)) < tau ? lo : hi) = mid;
          }
        gdot[k] = std::exp(0.5 * (lo + hi));
      }
    // Trapezoidal integration from the no-slip base; the profile is smooth
    // (gdot ~ sqrt(h - z) near the surface), 4000 intervals give ~1e-7.
    for (unsigned int k = 1; k <= n; ++k)
      u[k] = u[k - 1] + 0.5 * dz * (gdot[k - 1] + gdot[k]);
  }

  double ChuteDepthProfile::interpolate(const std::vector<double> &f, double z) const
  {
    const double s = std::clamp(z / dz, 0., double(f.size() - 1));
    const auto   k = std::min<std::size_t>(std::size_t(s), f.size() - 2);
    return f[k] + (s - k) * (f[k + 1] - f[k]);
  }
  double ChuteDepthProfile::velocity(double z) const { return interpolate(u, z); }
  double ChuteDepthProfile::shear_rate(double z) const { return interpolate(gdot, z); }
  double ChuteDepthProfile::pressure(double z) const
  {
    return p_gradient * std::max(0., depth - z);
  }

  namespace
  {
    struct ChuteSetup
    {
      double       inclination = 22. * M_PI / 180., depth = 30., length = 4.;
      unsigned int along_cells = 1, depth_cells = 8, profile_points = 201;
    };

    class ChuteScene : public FlowScene<2>
    {
    public:
      ChuteScene(const ChuteSetup &s, const Material &m, double eta_start)
        : setup(s), material(m), eta_start(eta_start)
      {}

      Formulation formulation() const override { return Formulation::cartesian; }

      /// (x, z) box, x along the slope (periodic), z normal to it.
      void make_grid(Triangulation<2> &tria) const override
      {
        GridGenerator::subdivided_hyper_rectangle(tria, {setup.along_cells, setup.depth_cells},
                                                  Point<2>(0., 0.),
                                                  Point<2>(setup.length, setup.depth), true);
        std::vector<GridTools::PeriodicFacePair<Triangulation<2>::cell_iterator>> faces;
        GridTools::collect_periodic_faces(tria, 0, 1, 0, faces);
        tria.add_periodicity(faces);
      }

      void add_velocity_constraints(const DoFHandler<2> &dof, AffineConstraints<double> &c,
                                    double) const override
      {
        // Periodic in x for velocity and pressure, then no slip on the base
        // (boundary ids of the colorized box: 0/1 the periodic ends, 2 the
        // base, 3 the free surface).
        DoFTools::make_periodicity_constraints(dof, 0, 1, 0, c);
        const unsigned int               nc = dof.get_fe().n_components();
        const Functions::ZeroFunction<2> zero(nc);
        std::vector<bool>                velocity(nc, true);
        velocity[nc - 1] = false;
        VectorTools::interpolate_boundary_values(MappingQ<2>(2), dof, 2, zero, c,
                                                 ComponentMask(velocity));
      }

      double density() const override { return material.bulk_density(); }
      std::array<double, 3> body_force(const Point<2> &) const override
      {
        const double rho_g = material.bulk_density() * material.grain.gravity;
        return {{rho_g * std::sin(setup.inclination), -rho_g * std::cos(setup.inclination), 0.}};
      }
      bool   pressure_needs_pin() const override { return false; }
      /// The granular rate sqrt(g/d) scales eps (eps = eps_hat sqrt(g/d)).
      double reference_shear_rate() const override
      {
        return std::sqrt(material.grain.gravity / material.grain.diameter);
      }
      double reference_viscosity() const override { return eta_start; }

    private:
      ChuteSetup setup;
      Material   material;
      double     eta_start;
    };

    ChuteSetup parse_setup(ParameterHandler &prm)
    {
      ChuteSetup s;
      prm.enter_subsection("Geometry");
      s.inclination = prm.get_double("Inclination") * M_PI / 180.;
      s.depth       = prm.get_double("Depth");
      s.length      = prm.get_double("Length x");
      s.along_cells = prm.get_integer("Cells along the slope");
      s.depth_cells = prm.get_integer("Cells over the depth");
      prm.leave_subsection();
      prm.enter_subsection("Output");
      s.profile_points = prm.get_integer("Profile points");
      prm.leave_subsection();
      if (!(s.inclination > 0.) || !(s.inclination < 0.5 * M_PI))
        throw std::invalid_argument("Geometry/Inclination must be in (0, 90) degrees");
      if (!(s.depth > 0.) || !(s.length > 0.))
        throw std::invalid_argument("Geometry: Depth and Length x must be positive");
      return s;
    }
  } // namespace

  void declare_chute_parameters(ParameterHandler &prm)
  {
    using namespace Patterns;
    prm.enter_subsection("Geometry");
    // Any consistent units: those of Material (scenes/chute.prm: chute units,
    // d_b = 1, rho_p = 6/pi, g = 1).
    // The defaults are those of the default Material and rheology (Table
    // 6.2, SI): a steady flow needs mu_s < tan(theta) < mu_s + dmu, i.e.
    // 9.1 to 21.8 degrees, and a layer of some 30 grains of 2.2 mm.
    prm.declare_entry("Inclination", "20", Double(0., 90.),
                      "Slope angle theta, in (0, 90); a steady flow needs mu_s < tan(theta) < "
                      "mu_s + dmu of the rheology (the default law: 9.1 to 21.8 degrees) "
                      "[degrees]");
    prm.declare_entry("Depth", "0.066", Double(0.),
                      "Flow depth h, normal to the base, in the length unit of Material/"
                      "Particle diameter (default: 30 grains of the default 2.2 mm; "
                      "scenes/chute.prm: chute units, h = 30 d_b) [m]");
    prm.declare_entry("Length x", "0.0088", Double(0.),
                      "Periodic length along the slope (the steady flow does not depend on it), "
                      "in the length unit of Material/Particle diameter (default: 4 grains) "
                      "[m]");
    prm.declare_entry("Cells along the slope", "1", Integer(1), "Coarse cells along x");
    prm.declare_entry("Cells over the depth", "8", Integer(1), "Coarse cells over h");
    prm.leave_subsection();
    declare_material_parameters(prm);
    declare_rheology_parameters(prm);
    // The chute's shipped solution (scenes/chute.prm): a 1D profile over the
    // depth, small enough for the direct solver on any sensible mesh.
    FlowSettings defaults;
    defaults.eps_hat            = 1e-4;
    defaults.global_refinements = 2;
    defaults.linear_solver      = LinearSolverType::direct;
    declare_flow_settings(prm, defaults);
    prm.enter_subsection("Output");
    prm.declare_entry("Profile points", "201", Integer(2), "Points of profile.csv over the depth");
    prm.leave_subsection();
  }

  void run_chute(ParameterHandler &prm, MPI_Comm comm)
  {
    const bool         root     = Utilities::MPI::this_mpi_process(comm) == 0;
    const ChuteSetup   setup    = parse_setup(prm);
    const Material     material = parse_material(prm);
    const FlowSettings settings = parse_flow_settings(prm);
    const auto         rheology = create_rheology(prm, material);
    const double       rho_b = material.bulk_density(), g = material.grain.gravity;
    const double       rate  = std::sqrt(g / material.grain.diameter);
    // Below the law's yield friction the bed has no steady flow: it is
    // static, and the regularised solver returns a slow creep (eps's
    // artefact, ~1e8 times the unregularised profile). Said loudly; not an
    // error, because the validation's inclination trend runs the continuum
    // chute below the friction angle on purpose (the particles flow there).
    if (const auto *friction = dynamic_cast<const FrictionRheology *>(rheology.get()))
      {
        const double p_mid = 0.5 * rho_b * g * std::cos(setup.inclination) * setup.depth;
        const double mu_0  = friction->friction(1e-12, p_mid).mu;
        if (root && std::tan(setup.inclination) <= mu_0)
          std::cerr << "granflow: warning: Geometry/Inclination = "
                    << setup.inclination * 180. / M_PI << " degrees: tan(theta) = "
                    << std::tan(setup.inclination)
                    << " is not above the law's quasi-static friction mu(I -> 0) = " << mu_0
                    << ": the bed is static (no steady chute flow), and the velocities below are "
                       "the regularisation's creep, not a flow. Set the inclination above atan(mu) = "
                    << std::atan(mu_0) * 180. / M_PI << " degrees for a flowing chute."
                    << std::endl;
      }

    const Regularisation reg  = make_regularisation(settings, rate, settings.eps_hat);
    const Regularisation none = make_regularisation(settings, rate, 0.);
    // The law's own depth profile (same regularisation) and, for friction
    // laws, the unregularised one (Bagnold's for mu(I)).
    const ChuteDepthProfile reference(*rheology, reg, rho_b, g, setup.inclination, setup.depth);
    const ChuteDepthProfile unregularised(*rheology, none, rho_b, g, setup.inclination,
                                          setup.depth);

    const double p_mid     = 0.5 * rho_b * g * std::cos(setup.inclination) * setup.depth;
    const double eta_start = rheology->viscosity(reference.shear_rate(0.5 * setup.depth), p_mid).eta;
    const ChuteScene scene(setup, material, eta_start);
    FlowSolver<2>    solver(scene, *rheology, settings, comm);
    solver.run();

    double sums[4] = {0, 0, 0, 0};
    solver.for_each_quadrature_point(5, [&](const Point<2> &x, double w, const PointFields &pf) {
      const double e = pf.u[0] - reference.velocity(x[1]), eu = pf.u[0] - unregularised.velocity(x[1]);
      sums[0] += w * e * e;
      sums[1] += w * std::pow(reference.velocity(x[1]), 2);
      sums[2] += w * eu * eu;
      sums[3] += w * std::pow(unregularised.velocity(x[1]), 2);
    });
    Utilities::MPI::sum(ArrayView<const double>(sums, 4), comm, ArrayView<double>(sums, 4));
    const double l2_rel = std::sqrt(sums[0] / sums[1]), l2_rel_unr = std::sqrt(sums[2] / sums[3]);

    const unsigned int    n = setup.profile_points;
    std::vector<Point<2>> points;
    for (unsigned int k = 0; k < n; ++k)
      points.emplace_back(0.5 * setup.length, setup.depth * (1e-9 + (1. - 2e-9) * k / (n - 1.)));
    const auto profile = solver.evaluate(points);

    if (root)
      {
        const std::string dir = settings.output_directory;
        std::ofstream     csv(dir + "/profile.csv");
        csv << "z,u_x,u_x_ref,u_x_ref_unregularised,u_z,p,p_ref,gdot,gdot_ref,eta,I,mu\n"
            << std::setprecision(12);
        for (unsigned int k = 0; k < n; ++k)
          {
            const double z  = points[k][1];
            const auto  &pf = profile[k];
            csv << z << ',' << pf.u[0] << ',' << reference.velocity(z) << ','
                << unregularised.velocity(z) << ',' << pf.u[1] << ',' << pf.p_solution << ','
                << reference.pressure(z) << ',' << pf.gdot << ',' << reference.shear_rate(z)
                << ',' << pf.eta << ',' << pf.I << ',' << pf.mu << '\n';
          }
        std::ofstream sum(dir + "/summary.csv");
        sum << "rheology,inclination_deg,depth,eps_hat,n_cells,n_dofs,l2_rel_u,"
               "l2_rel_u_unregularised,u_surface,u_surface_ref,I_mid,wall_time_s\n"
            << std::setprecision(10) << rheology->name() << ','
            << setup.inclination * 180. / M_PI << ',' << setup.depth << ',' << settings.eps_hat
            << ',' << solver.n_cells() << ',' << solver.n_dofs() << ',' << l2_rel << ','
            << l2_rel_unr << ',' << profile.back().u[0] << ','
            << reference.velocity(setup.depth) << ',' << profile[n / 2].I << ','
            << solver.total_wall_time() << '\n';
        close_checked(csv, dir + "/profile.csv"); // a full disk names the file
        close_checked(sum, dir + "/summary.csv");
        std::cout << "Chute (" << rheology->name() << ", theta = "
                  << setup.inclination * 180. / M_PI << " deg, h = " << setup.depth
                  << "): surface velocity " << profile.back().u[0] << " (depth profile "
                  << reference.velocity(setup.depth) << "), I at mid-depth " << profile[n / 2].I
                  << "\n  relative L2 error of u_x " << l2_rel << " (vs eps = 0: " << l2_rel_unr
                  << "), " << solver.n_dofs() << " DoFs, " << solver.total_wall_time() << " s"
                  << std::endl;
      }
  }
} // namespace granflow

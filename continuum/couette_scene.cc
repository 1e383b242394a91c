#include "couette_scene.h"

#include "couette_reference.h"
#include "nonlocal_couette_reference.h"
#include "flow_solver.h"
#include "rheology_parameters.h"

#include "dem/output_check.h"

#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/fe/fe.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/numerics/vector_tools_boundary.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <optional>

namespace granflow
{
  using namespace dealii;

  namespace
  {
    struct CouetteSetup
    {
      Formulation     formulation = Formulation::axisymmetric;
      CouetteGeometry geometry;
      double          height            = 0.0125; // axisymmetric slab height
      unsigned int    radial_cells      = 4;
      unsigned int    axial_cells       = 1;
      unsigned int    circumferential_cells = 8;
      double          skewness          = 0.;
      unsigned int    profile_points    = 201;
    };

    /// Rigid rotation of the inner wall, in the components of the formulation.
    class WallVelocity : public Function<2>
    {
    public:
      WallVelocity(Formulation f, double omega, unsigned int n_components)
        : Function<2>(n_components), formulation(f), omega(omega)
      {}
      double value(const Point<2> &x, unsigned int c) const override
      {
        if (formulation == Formulation::axisymmetric)
          return c == 2 ? omega * x[0] : 0.;
        return c == 0 ? -omega * x[1] : c == 1 ? omega * x[0] : 0.;
      }

    private:
      Formulation formulation;
      double      omega;
    };

    class CouetteScene : public FlowScene<2>
    {
    public:
      CouetteScene(const CouetteSetup &s, const Material &m, double eta_start)
        : setup(s), material(m), eta_start(eta_start)
      {}

      Formulation formulation() const override { return setup.formulation; }

      void make_grid(Triangulation<2> &tria) const override
      {
        const auto &g = setup.geometry;
        if (setup.formulation == Formulation::cartesian)
          GridGenerator::concentric_hyper_shells(tria, Point<2>(), g.inner_radius,
                                                 g.outer_radius, setup.radial_cells,
                                                 setup.skewness, setup.circumferential_cells,
                                                 true);
        else
          GridGenerator::subdivided_hyper_rectangle(
            tria, {setup.radial_cells, setup.axial_cells}, Point<2>(g.inner_radius, 0.),
            Point<2>(g.outer_radius, setup.height), true);
      }

      void add_velocity_constraints(const DoFHandler<2> &dof, AffineConstraints<double> &c,
                                    double driving) const override
      {
        const unsigned int  nc = dof.get_fe().n_components();
        const MappingQ<2>   mapping(2);
        const WallVelocity  wall(setup.formulation, driving * setup.geometry.omega_inner, nc);
        const Functions::ZeroFunction<2> zero(nc);
        // The velocity components come first; pressure (and the nonlocal
        // model's fluidity) follow and have no Dirichlet values.
        const unsigned int  n_vel = setup.formulation == Formulation::axisymmetric ? 3 : 2;
        std::vector<bool>   velocity(nc, false);
        std::fill(velocity.begin(), velocity.begin() + n_vel, true);
        VectorTools::interpolate_boundary_values(mapping, dof, 0, wall, c, ComponentMask(velocity));
        VectorTools::interpolate_boundary_values(mapping, dof, 1, zero, c, ComponentMask(velocity));
        if (setup.formulation == Formulation::axisymmetric)
          {
            // Top and bottom of the slab: no axial flow, traction-free
            // otherwise, which the z-independent exact solution satisfies.
            std::vector<bool> axial(nc, false);
            axial[1] = true;
            for (const types::boundary_id b : {2, 3})
              VectorTools::interpolate_boundary_values(mapping, dof, b, zero, c,
                                                       ComponentMask(axial));
          }
      }

      double density() const override { return material.bulk_density(); }
      bool   has_prescribed_pressure() const override { return true; }
      double prescribed_pressure(const Point<2> &) const override
      {
        return setup.geometry.pressure;
      }
      bool   pressure_needs_pin() const override { return true; }
      double pressure_level() const override { return setup.geometry.pressure; }
      double reference_shear_rate() const override { return setup.geometry.omega_inner; }
      double reference_viscosity() const override { return eta_start; }
      double angular_velocity() const override { return setup.geometry.omega_inner; }

    private:
      CouetteSetup setup;
      Material     material;
      double       eta_start;
    };

    /// Reference profile: the semi-analytic granular solution, or the
    /// closed form A r + B / r of a Newtonian fluid.
    struct Reference
    {
      std::optional<CouetteReference> granular;
      // The nonlocal model: the 1D fluidity reference replaces `granular`.
      std::optional<NonlocalCouetteReference> nonlocal;
      CouetteGeometry                 g;
      double                          newtonian_eta = 0.;

      double u_theta(double r) const
      {
        if (nonlocal)
          return nonlocal->u_theta(r);
        if (granular)
          return granular->u_theta(r);
        const double a = g.inner_radius, b = g.outer_radius, W = g.omega_inner;
        return W * a * a / (b * b - a * a) * (b * b / r - r);
      }
      double shear_rate(double r) const
      {
        if (nonlocal)
          return nonlocal->shear_rate(r);
        if (granular)
          return granular->shear_rate(r);
        const double a = g.inner_radius, b = g.outer_radius, W = g.omega_inner;
        return 2. * W * a * a * b * b / ((b * b - a * a) * r * r);
      }
      double viscosity(double r) const
      {
        return nonlocal ? nonlocal->viscosity(r) : granular ? granular->viscosity(r) : newtonian_eta;
      }
    };

    CouetteSetup parse_setup(ParameterHandler &prm)
    {
      CouetteSetup s;
      prm.enter_subsection("Geometry");
      s.formulation = prm.get("Formulation") == "planar" ? Formulation::cartesian :
                                                           Formulation::axisymmetric;
      s.geometry.inner_radius  = prm.get_double("Inner radius");
      s.geometry.outer_radius  = prm.get_double("Outer radius");
      s.height                 = prm.get_double("Height");
      if (!(s.height > 0.))
        throw std::invalid_argument("Geometry: Height must be positive (the axisymmetric slab's "
                                    "height; any positive value gives the same solution)");
      s.radial_cells           = prm.get_integer("Radial cells");
      if (s.radial_cells == 0)
        s.radial_cells = s.formulation == Formulation::axisymmetric ? 64 : 8;
      s.axial_cells            = prm.get_integer("Axial cells");
      s.circumferential_cells  = prm.get_integer("Azimuthal cells");
      s.skewness               = prm.get_double("Radial grading");
      if (s.skewness != 0. && s.formulation == Formulation::axisymmetric)
        throw std::invalid_argument("Geometry/Radial grading = " + std::to_string(s.skewness) +
                                    " applies to the planar annulus only (Formulation = "
                                    "planar); the axisymmetric strip's cells are uniform: "
                                    "leave it at 0, or refine with Solver/Adaptive cycles");
      prm.leave_subsection();
      prm.enter_subsection("Driving");
      s.geometry.omega_inner = prm.get_double("Inner angular velocity");
      prm.leave_subsection();
      prm.enter_subsection("Pressure");
      s.geometry.pressure = prm.get_double("Value");
      prm.leave_subsection();
      prm.enter_subsection("Output");
      s.profile_points = prm.get_integer("Profile points");
      prm.leave_subsection();
      if (!(s.geometry.inner_radius > 0.) || !(s.geometry.outer_radius > s.geometry.inner_radius))
        throw std::invalid_argument("Geometry: need 0 < Inner radius < Outer radius");
      if (!(s.geometry.omega_inner > 0.))
        throw std::invalid_argument("Driving: Inner angular velocity must be positive");
      if (!(s.geometry.pressure > 0.))
        throw std::invalid_argument("Pressure: Value must be positive");
      return s;
    }

    double radius(Formulation f, const Point<2> &x)
    {
      return f == Formulation::axisymmetric ? x[0] : x.norm();
    }

    double u_theta(Formulation f, const Point<2> &x, const PointFields &pf)
    {
      if (f == Formulation::axisymmetric)
        return pf.u[2];
      return (-pf.u[0] * x[1] + pf.u[1] * x[0]) / x.norm();
    }
  } // namespace

  void declare_couette_parameters(ParameterHandler &prm)
  {
    using namespace Patterns;
    prm.enter_subsection("Geometry");
    prm.declare_entry("Formulation", "axisymmetric", Selection("planar|axisymmetric"),
                      "planar: 2D annulus in (x, y); axisymmetric: (r, z) slab with swirl.");
    prm.declare_entry("Inner radius", "0.05", Double(0.),
                      "R_i of the turning inner wall, 0 < R_i < R_o [m]");
    prm.declare_entry("Outer radius", "0.1", Double(0.), "R_o of the outer wall at rest [m]");
    prm.declare_entry("Height", "0.0125", Double(0.),
                      "Height of the (r, z) slab (axisymmetric only; the solution does not "
                      "depend on z) [m]");
    prm.declare_entry("Radial cells", "0", Integer(0),
                      "Coarse cells across the gap; 0 = automatic: 64 for the axisymmetric "
                      "strip (with one axial cell it resolves only r, which is all the "
                      "solution depends on), 8 for the planar annulus");
    prm.declare_entry("Axial cells", "1", Integer(1), "Coarse cells over the height (axisymmetric)");
    prm.declare_entry("Azimuthal cells", "16", Integer(3), "Coarse cells around (planar)");
    prm.declare_entry("Radial grading", "0", Double(0., 10.),
                      "Skewness of the concentric shells towards the inner wall (planar only; "
                      "0 = uniform) [-]");
    prm.leave_subsection();
    prm.enter_subsection("Driving");
    prm.declare_entry("Inner angular velocity", "0.5", Double(0.),
                      "Omega of the inner wall, > 0; also the reference shear rate of "
                      "Regularisation [rad/s]");
    prm.leave_subsection();
    prm.enter_subsection("Pressure");
    prm.declare_entry("Value", "100", Double(0.),
                      "Constant pressure p the rheology sees (no gravity), > 0 [Pa]");
    prm.leave_subsection();
    declare_material_parameters(prm);
    declare_rheology_parameters(prm);
    // Measured on this cell (benchmarks/couette): the exact solution does not
    // depend on z, so the axisymmetric strip is one coarse cell high and 64
    // wide, and Kelly cycles refine at the yield radius: relative L2 error
    // 2e-7 in ~2 s at eps_hat = 1e-4, against 1.3e-4 in ~11 s on the old
    // uniform 64 x 16 mesh.
    FlowSettings defaults;
    defaults.eps_hat            = 1e-4;
    defaults.global_refinements = 0;
    defaults.adaptive_cycles    = 4;
    declare_flow_settings(prm, defaults);
    prm.enter_subsection("Output");
    prm.declare_entry("Profile points", "201", Integer(2),
                      "Points of profile.csv across the gap");
    prm.leave_subsection();
  }

  void run_couette(ParameterHandler &prm, MPI_Comm comm)
  {
    const bool          root     = Utilities::MPI::this_mpi_process(comm) == 0;
    const CouetteSetup  setup    = parse_setup(prm);
    const Material      material = parse_material(prm);
    const FlowSettings  settings = parse_flow_settings(prm);
    const auto          rheology = create_rheology(prm, material);
    const auto          &g       = setup.geometry;

    // Stokes start: the law's viscosity at the driving shear rate.
    const double eta_start = rheology->viscosity(g.omega_inner, g.pressure).eta;
    const CouetteScene scene(setup, material, eta_start);

    const auto *friction = dynamic_cast<const FrictionRheology *>(rheology.get());
    Reference   reference, unregularised;
    reference.g = unregularised.g = g;
    reference.newtonian_eta = unregularised.newtonian_eta = eta_start;
    const auto *fluidity = dynamic_cast<const NonlocalFluidityRheology *>(rheology.get());
    if (fluidity)
      {
        // Reference: the nonlocal 1D solution; "unregularised": its local
        // limit mu = mu_s + b I without eps (how far the nonlocal flow is
        // from the local law).
        reference.nonlocal.emplace(*fluidity, g, fluidity->coefficients().friction_smoothing);
        unregularised.granular.emplace(*friction, g, 0.);
        if (root)
          std::cout << "Reference: nonlocal 1D solution, torque/length T = "
                    << reference.nonlocal->torque() << " N; local limit mu_s + b I: T = "
                    << unregularised.granular->torque() << " N, yield radius "
                    << unregularised.granular->yield_radius() << " m" << std::endl;
      }
    else if (friction)
      {
        reference.granular.emplace(*friction, g, settings.eps_hat * g.omega_inner);
        unregularised.granular.emplace(*friction, g, 0.);
        if (root)
          std::cout << "Reference: torque/length T = " << reference.granular->torque()
                    << " N (regularised), " << unregularised.granular->torque()
                    << " N (eps = 0); unregularised yield radius "
                    << unregularised.granular->yield_radius() << " m" << std::endl;
      }

    FlowSolver<2> solver(scene, *rheology, settings, comm);
    const std::string dir = settings.output_directory;
    solver.run();

    // Errors over the domain (measure dx in planar, r dr dz axisymmetric).
    const Formulation f = setup.formulation;
    // One pass: squared errors and norms, ill-posed and total volume.
    double sums[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    double max_err[2] = {0., 0.};
    solver.for_each_quadrature_point(5, [&](const Point<2> &x, double w, const PointFields &pf) {
      const double r = radius(f, x), u = u_theta(f, x, pf);
      const double u_reg = reference.u_theta(r), u_unr = unregularised.u_theta(r);
      const double gdot_ref = reference.shear_rate(r), eta_ref = reference.viscosity(r);
      const double e_reg = u - u_reg, e_unr = u - u_unr;
      sums[0] += w * e_reg * e_reg;
      sums[1] += w * u_reg * u_reg;
      sums[2] += w * e_unr * e_unr;
      sums[3] += w * u_unr * u_unr;
      sums[4] += w * std::pow(pf.gdot - gdot_ref, 2);
      sums[5] += w * gdot_ref * gdot_ref;
      sums[6] += w * std::pow(pf.eta - eta_ref, 2);
      sums[7] += w * eta_ref * eta_ref;
      sums[8] += (pf.barker >= 0.) ? w : 0.;
      sums[9] += w;
      max_err[0] = std::max(max_err[0], std::abs(e_reg));
      max_err[1] = std::max(max_err[1], std::abs(e_unr));
    });
    Utilities::MPI::sum(ArrayView<const double>(sums, 10), comm, ArrayView<double>(sums, 10));
    Utilities::MPI::max(ArrayView<const double>(max_err, 2), comm, ArrayView<double>(max_err, 2));
    const double wall_speed = g.omega_inner * g.inner_radius;
    const double l2_rel     = std::sqrt(sums[0] / sums[1]);
    const double l2_rel_unr = std::sqrt(sums[2] / sums[3]);
    const double l2_gdot    = std::sqrt(sums[4] / sums[5]);
    const double l2_eta     = std::sqrt(sums[6] / sums[7]);
    const double ill_posed  = friction ? sums[8] / sums[9] : 0.;

    // Profile across the gap.
    const unsigned int       n = setup.profile_points;
    std::vector<Point<2>>    points;
    std::vector<double>      xi;
    const double             gap = g.outer_radius - g.inner_radius;
    for (unsigned int k = 0; k < n; ++k)
        {
          // Inset from the walls so every point lies inside the mapped mesh
          // (the Q2 arcs of the planar annulus deviate ~1e-4 gap from the circle).
          const double inset = f == Formulation::axisymmetric ? 1e-9 : 1e-3;
          const double s     = inset + (1. - 2. * inset) * k / (n - 1.);
          const double r = g.inner_radius + s * gap;
          xi.push_back(s);
          points.push_back(f == Formulation::axisymmetric ?
                             Point<2>(r, 0.5 * setup.height) :
                             Point<2>(r * std::cos(0.3), r * std::sin(0.3)));
        }
    const auto profile = solver.evaluate(points);

    unsigned int newton_total = 0, newton_max = 0, linear_total = 0;
    for (const auto &s : solver.stages())
      {
        newton_total += s.newton_iterations;
        linear_total += s.linear_iterations;
        if (s.name != "stokes start")
          newton_max = std::max(newton_max, s.newton_iterations);
      }
    const double h_min = solver.min_cell_diameter();

    if (root)
      {
        std::ofstream csv(dir + "/profile.csv");
        csv << "xi,r,u_theta,u_theta_ref,u_theta_ref_unregularised,gdot,gdot_ref,eta,eta_ref,"
               "I,mu,well_posed,g,g_ref\n"
            << std::setprecision(12);
        for (unsigned int k = 0; k < n; ++k)
          {
            const double r = g.inner_radius + xi[k] * gap;
            const auto  &pf = profile[k];
            csv << xi[k] << ',' << r << ',' << u_theta(f, points[k], pf) << ','
                << reference.u_theta(r) << ',' << unregularised.u_theta(r) << ',' << pf.gdot
                << ',' << reference.shear_rate(r) << ',' << pf.eta << ','
                << reference.viscosity(r) << ',' << pf.I << ',' << pf.mu << ','
                << (pf.barker < 0. ? 1 : 0) << ',' << pf.g << ','
                << (reference.nonlocal ? reference.nonlocal->fluidity(r) : NAN) << '\n';
          }

        std::ofstream sum(dir + "/summary.csv");
        sum << "formulation,rheology,jacobian,eps_hat,refinements,n_cells,n_dofs,h_min,"
               "ranks,stages,newton_total,newton_max_per_stage,linear_total,wall_time_s,"
               "l2_rel_u,max_rel_u,l2_rel_u_unregularised,max_rel_u_unregularised,"
               "l2_rel_gdot,l2_rel_eta,ill_posed_fraction\n"
            << std::setprecision(10)
            << (f == Formulation::axisymmetric ? "axisymmetric" : "planar") << ','
            << rheology->name() << ','
            << jacobian_name(settings.jacobian) << ','
            << settings.eps_hat << ',' << settings.global_refinements << ',' << solver.n_cells()
            << ',' << solver.n_dofs() << ',' << h_min << ','
            << Utilities::MPI::n_mpi_processes(comm) << ',' << solver.stages().size() << ','
            << newton_total << ',' << newton_max << ',' << linear_total << ','
            << solver.total_wall_time() << ',' << l2_rel << ',' << max_err[0] / wall_speed << ','
            << l2_rel_unr << ',' << max_err[1] / wall_speed << ',' << l2_gdot << ',' << l2_eta
            << ',' << ill_posed << '\n';
        close_checked(csv, dir + "/profile.csv"); // a full disk names the file
        close_checked(sum, dir + "/summary.csv");

        std::cout << "Couette (" << (f == Formulation::axisymmetric ? "axisymmetric" : "planar")
                  << ", " << rheology->name() << ", eps_hat = " << settings.eps_hat
                  << "): relative L2 error of u_theta " << l2_rel
                  << " (vs eps = 0: " << l2_rel_unr << "), max " << max_err[0] / wall_speed
                  << " of the wall speed; gdot " << l2_gdot << ", eta " << l2_eta << "\n"
                  << "Newton: " << newton_total << " iterations in " << solver.stages().size()
                  << " stages (at most " << newton_max << " per stage), " << linear_total
                  << " linear iterations, " << solver.total_wall_time() << " s\n";
        if (ill_posed > 0.)
          std::cout << "Well-posedness: the mu(I) equations are ill-posed (Barker et al. 2015) "
                       "on "
                    << 100. * ill_posed
                    << " % of the domain (field well_posed = 0 in the VTU); results there "
                       "may depend on the mesh."
                    << std::endl;
      }
    // The scene is a verification: a solution far from its own
    // (same-eps) reference is a wrong answer, not a result.
    if (!(l2_rel <= 0.1))
      {
        std::ostringstream m;
        m << "Couette: the solution differs from its semi-analytic reference (same eps) by "
          << l2_rel << " in relative L2 of u_theta (more than 10 %). The files in " << dir
          << " are written for inspection, but this is no verified result: check "
             "Driving/Inner angular velocity and Pressure/Value (at the extremes the whole "
             "gap creeps or the reference's integral is not resolved) or refine the mesh "
             "(Solver/Global refinements, Solver/Adaptive cycles)";
        throw std::runtime_error(m.str());
      }
  }
} // namespace granflow

#include "split_bottom_scene.h"

#include "flow_solver.h"
#include "rheology_parameters.h"
#include "shear_band_fit.h"
#include "split_bottom_cell.h"
#include "split_bottom_setup.h"

#include "coupling/split_bottom_intruders.h"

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

namespace granflow
{
  using namespace dealii;

  namespace
  {
    BandProfiles measure_bands(const FlowSolver<2> &solver, const SplitBottomSetup &setup)
    {
      const std::vector<double>        r = profile_radii(setup);
      std::vector<std::vector<double>> omega;
      for (const double zh : setup.profile_heights)
        {
          std::vector<Point<2>> points;
          const double          z = setup.height * std::clamp(zh, 1e-9, 1. - 1e-9);
          for (const double rk : r)
            points.emplace_back(rk, z);
          const auto          pf = solver.evaluate(points);
          std::vector<double> w(r.size());
          for (std::size_t k = 0; k < r.size(); ++k)
            w[k] = pf[k].u[2] / (r[k] * setup.omega);
          omega.push_back(std::move(w));
        }
      return fit_band_profiles(setup, r, std::move(omega));
    }

    /// u_theta on the walls: inner cylinder and inner bottom at rest, outer
    /// bottom (r >= R_s) and outer cylinder turning rigidly (Eqs. 6.15-6.17).
    class WallSwirl : public Function<2>
    {
    public:
      WallSwirl(double omega, double split, unsigned int n_components)
        : Function<2>(n_components), omega(omega), split(split)
      {}
      double value(const Point<2> &x, unsigned int c) const override
      {
        return (c == 2 && x[0] >= split * (1. - 1e-12)) ? omega * x[0] : 0.;
      }

    private:
      double omega, split;
    };

    class SplitBottomScene : public SplitBottomCell<2>
    {
    public:
      using SplitBottomCell<2>::SplitBottomCell;

      Formulation formulation() const override { return Formulation::axisymmetric; }

      void make_grid(Triangulation<2> &tria) const override
      {
        // Cells of about equal width on both sides of the split, so that
        // R_s is a mesh line; then refine towards the split corner, where
        // the wall velocity jumps.
        const auto &s  = setup;
        const double h = (s.outer_radius - s.inner_radius) / s.radial_cells;
        std::vector<std::vector<double>> steps(2);
        steps[0] = radial_steps(s);
        steps[1].assign(s.axial_cells, s.height / s.axial_cells);
        GridGenerator::subdivided_hyper_rectangle(tria, steps, Point<2>(s.inner_radius, 0.),
                                                  Point<2>(s.outer_radius, s.height), true);
        const Point<2> corner(s.split_radius, 0.);
        for (unsigned int k = 0; k < s.split_refinements; ++k)
          {
            const double reach = 1.5 * h / (1u << k);
            for (const auto &cell : tria.active_cell_iterators())
              if (cell->center().distance(corner) < reach + cell->diameter())
                cell->set_refine_flag();
            tria.execute_coarsening_and_refinement();
          }
      }

      void add_velocity_constraints(const DoFHandler<2> &dof, AffineConstraints<double> &c,
                                    double driving) const override
      {
        const unsigned int nc = dof.get_fe().n_components();
        const MappingQ<2>  mapping(2);
        const WallSwirl    swirl(driving * setup.omega, setup.split_radius, nc);
        // (u_r, u_z, u_theta) first; pressure (and the nonlocal model's
        // fluidity) follow and have no Dirichlet values.
        std::vector<bool>  velocity(nc, false);
        std::fill(velocity.begin(), velocity.begin() + 3, true);
        // Boundary ids of the colorized rectangle: 0 inner cylinder,
        // 1 outer cylinder, 2 bottom, 3 free top (natural: sigma n = 0).
        for (const types::boundary_id b : {0, 1, 2})
          VectorTools::interpolate_boundary_values(mapping, dof, b, swirl, c, ComponentMask(velocity));
      }
    };

  } // namespace

  double split_bottom_reference_shear_rate(const SplitBottomSetup &setup, const Material &m)
  {
    // eps = eps_hat Omega (docs/physics.md 2); at rest the granular rate sqrt(g/d).
    return setup.at_rest() ? std::sqrt(m.grain.gravity / m.grain.diameter) : std::abs(setup.omega);
  }

  void declare_split_bottom_parameters(ParameterHandler &prm)
  {
    using namespace Patterns;
    prm.enter_subsection("Geometry");
    prm.declare_entry("Dimension", "2", Integer(2, 3),
                      "2: axisymmetric with swirl on the meridional (r, z) plane; 3: the "
                      "full ring in Cartesian (x, y, z) on a distributed 3D mesh");
    prm.declare_entry("Inner radius", "0.0147", Double(0.), "R_i of the inner cylinder at rest [m]");
    prm.declare_entry("Outer radius", "0.11", Double(0.), "R_o of the turning outer cylinder [m]");
    prm.declare_entry("Split radius", "0.085", Double(0.), "R_s: the bottom turns with the outer cylinder for r >= R_s [m]");
    prm.declare_entry("Fill height", "0.02", Double(0.), "Fill height H (Table 6.1: 0.01 - 0.08) [m]");
    prm.declare_entry("Radial cells", "24", Integer(2), "Coarse cells across R_o - R_i");
    prm.declare_entry("Axial cells", "6", Integer(1), "Coarse cells over H");
    prm.declare_entry("Azimuthal cells", "48", Integer(8),
                      "Dimension 3 only: coarse cells around the ring");
    prm.declare_entry("Split refinements", "3", Integer(0, 10),
                      "Extra refinement levels around the split corner (R_s, 0)");
    prm.leave_subsection();
    prm.enter_subsection("Driving");
    prm.declare_entry("Angular velocity", "0.01", Double(),
                      "Omega of the outer cylinder and the bottom for r >= R_s (Table 6.1); the "
                      "sign is the sense of rotation, 0 is the cell at rest (hydrostatic; no "
                      "profiles or fits) [rad/s]");
    prm.leave_subsection();
    declare_material_parameters(prm);
    declare_rheology_parameters(prm);
    // Measured on this cell (benchmarks/split_bottom): the coarse mesh of
    // Geometry refined once, Kelly cycles until the band fits settle, and
    // FGMRES with the block preconditioner (mu_e 6 s; KLU 170 s), for every
    // rheology including the nonlocal one (its fluidity block).
    FlowSettings defaults;
    defaults.eps_hat            = 1e-4;
    defaults.global_refinements = 1;
    defaults.adaptive_cycles    = 4;
    defaults.linear_solver      = LinearSolverType::iterative;
    declare_flow_settings(prm, defaults);
    prm.enter_subsection("Output");
    prm.declare_entry("Profile heights", "0.25, 0.5, 0.75, 1", List(Double(0., 1.)),
                      "z/H of the omega(r) profiles and band fits, comma-separated (1 = free "
                      "surface) [-]");
    prm.declare_entry("Profile points", "301", Integer(4), "Points per profile across R_o - R_i");
    prm.leave_subsection();
    prm.enter_subsection("Adaptivity");
    prm.declare_entry("Band tolerance", "0.01", Double(0.),
                      "Adaptive refinement (Solver/Adaptive cycles) stops when R_c and W "
                      "change by less than this fraction of W at every profile height [-]");
    prm.leave_subsection();
    coupling::declare_intruder_parameters(prm);
  }

  namespace
  {
    /// Stokes start: the law's viscosity at the reference rate and the
    /// mid-depth pressure.
    double start_viscosity(const SplitBottomSetup &setup, const Material &m, const Rheology &law)
    {
      const double p_mid = 0.5 * m.bulk_density() * m.grain.gravity * setup.height;
      return law.viscosity(split_bottom_reference_shear_rate(setup, m), p_mid).eta;
    }
  } // namespace

  SplitBottomProblem make_split_bottom_problem(ParameterHandler &prm, MPI_Comm comm)
  {
    SplitBottomProblem     p;
    const SplitBottomSetup setup = parse_split_bottom_setup(prm);
    if (setup.dimension != 2)
      throw std::invalid_argument("make_split_bottom_problem: the axisymmetric cell only");
    p.material                   = parse_material(prm);
    const FlowSettings settings  = parse_flow_settings(prm);
    p.rheology                   = create_rheology(prm, p.material);
    p.scene  = std::make_unique<SplitBottomScene>(setup, p.material,
                                                 start_viscosity(setup, p.material, *p.rheology));
    p.solver = std::make_unique<FlowSolver<2>>(*p.scene, *p.rheology, settings, comm);
    p.inner_radius = setup.inner_radius;
    p.outer_radius = setup.outer_radius;
    p.split_radius = setup.split_radius;
    p.height       = setup.height;
    p.omega        = setup.omega;
    return p;
  }

  void run_split_bottom(ParameterHandler &prm, MPI_Comm comm)
  {
    const SplitBottomSetup setup = parse_split_bottom_setup(prm);
    if (setup.dimension == 3)
      return run_split_bottom_3d(prm, comm);

    const bool         root     = Utilities::MPI::this_mpi_process(comm) == 0;
    const Material     material = parse_material(prm);
    const FlowSettings settings = parse_flow_settings(prm);
    const auto         rheology = create_rheology(prm, material);
    coupling::AnnulusGeometry annulus;
    annulus.inner_radius = setup.inner_radius;
    annulus.outer_radius = setup.outer_radius;
    annulus.z_bottom     = 0.;
    annulus.z_top        = setup.height;
    // Before the solve, so that a bad Intruders section stops the run early.
    const coupling::IntruderStageSettings intruders =
      coupling::parse_intruder_parameters(prm, annulus,
                                          split_bottom_reference_shear_rate(setup, material),
                                          material.grain.diameter);

    const SplitBottomScene scene(setup, material, start_viscosity(setup, material, *rheology));
    FlowSolver<2>          solver(scene, *rheology, settings, comm);
    const std::string      dir = settings.output_directory;
    if (root)
      std::filesystem::create_directories(dir); // before the mesh-convergence log
    // Mesh convergence: after each mesh, the band fits; stop refining when
    // R_c and W move by less than band_tolerance * W at every height.
    std::ofstream history;
    if (root)
      {
        history.open(dir + "/mesh_convergence.csv");
        history << "cycle,n_cells,n_dofs,z_over_H,R_c,W,change_R_c_over_W,change_W_over_W\n"
                << std::setprecision(10);
      }
    BandProfiles previous;
    std::size_t  measured_dofs = 0;
    unsigned int next_cycle    = 0;
    const auto   mesh_converged = [&](unsigned int cycle) {
      measured_dofs = solver.n_dofs();
      next_cycle    = cycle + 1;
      if (setup.at_rest())
        return true; // no band to converge
      BandProfiles current = measure_bands(solver, setup);
      const double change  = band_change(previous, current, setup, cycle, solver.n_cells(),
                                         solver.n_dofs(), root ? &history : nullptr);
      previous = std::move(current);
      if (root && settings.adaptive_cycles > 0)
        std::cout << "Mesh cycle " << cycle << ": largest change of R_c, W over W = " << change
                  << " (tolerance " << setup.band_tolerance << ")" << std::endl;
      return change < setup.band_tolerance;
    };
    solver.run(mesh_converged);

    if (setup.at_rest())
      {
        if (root)
          std::cout << "Split-bottom cell at rest (Omega = 0): hydrostatic solution, "
                    << solver.n_cells() << " cells, " << solver.n_dofs() << " DoFs, "
                    << solver.total_wall_time() << " s" << std::endl;
      }
    else
      {
        // The final mesh's profiles (and its line in mesh_convergence.csv).
        if (measured_dofs != solver.n_dofs())
          mesh_converged(next_cycle);
        if (root)
          write_band_results(dir, setup, previous,
                             rheology->name() + ", " + std::to_string(solver.n_cells()) +
                               " cells, " + std::to_string(solver.n_dofs()) + " DoFs, " +
                               std::to_string(solver.total_wall_time()) + " s");
      }
    if (root)
      close_checked(history, dir + "/mesh_convergence.csv"); // a full disk names the file

    // Intruders in the converged base flow: every rank integrates the same
    // intruders in the same order (collective evaluations), rank 0 writes.
    if (!intruders.release_rz.empty())
      {
        const coupling::SolutionBaseFlow flow(solver, material, annulus, "split-bottom FE solution");
        coupling::run_intruder_stage(flow, intruders, dir, comm, root);
      }
  }
} // namespace granflow

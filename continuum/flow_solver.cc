#include "flow_solver.h"

#include "rheology.h"

#include <deal.II/base/conditional_ostream.h>
#include <deal.II/base/index_set.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/timer.h>
#include <deal.II/base/utilities.h>
#include <deal.II/distributed/grid_refinement.h>
#include <deal.II/distributed/solution_transfer.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_renumbering.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q.h>
#include <deal.II/base/bounding_box.h>
#include <deal.II/grid/filtered_iterator.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/grid/grid_tools_cache.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/block_sparsity_pattern.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/full_matrix.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/solver_cg.h>
#include <deal.II/lac/solver_gmres.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_block_sparse_matrix.h>
#include <deal.II/lac/trilinos_parallel_block_vector.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/data_postprocessor.h>
#include <deal.II/numerics/error_estimator.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace granflow
{
  using namespace dealii;

  namespace
  {
    using Tensor3  = Tensor<2, 3>;
    using Vector3  = Tensor<1, 3>;

    /// The single switch between the formulations: the physical velocity
    /// gradient L_ij = du_i/dx_j (3x3) of a field with values u and
    /// coordinate gradients grad_u at a point of radius r. In the
    /// axisymmetric form (r, z, theta) with d/dtheta = 0 the hoop terms are
    /// L_r,theta = -u_theta/r and L_theta,theta = u_r/r; then
    /// D = sym(L) has D_r,theta = (du_theta/dr - u_theta/r)/2,
    /// D_theta,theta = u_r/r, div u = tr L, and (u.grad)u = L u carries the
    /// centrifugal -u_theta^2/r and Coriolis u_r u_theta/r terms.
    struct Kinematics
    {
      Formulation  formulation;
      unsigned int n_velocity;

      double weight(const Point<2> &x) const
      {
        return formulation == Formulation::axisymmetric ? x[0] : 1.;
      }
      double weight(const Point<3> &) const { return 1.; }

      template <int dim>
      void add_hoop_terms(const Vector3 &u, const Point<dim> &x, Tensor3 &L) const
      {
        if (formulation != Formulation::axisymmetric)
          return;
        const double r = x[0];
        L[0][2] -= u[2] / r;
        L[2][2] += u[0] / r;
      }

      /// Velocity (physical components) and its gradient L from the FE
      /// values and coordinate gradients of all components at x.
      template <int dim>
      void velocity_and_gradient(const Vector<double> &value,
                                 const std::vector<Tensor<1, dim>> &gradient,
                                 const Point<dim> &x, Vector3 &u, Tensor3 &L) const
      {
        u = Vector3();
        L = Tensor3();
        for (unsigned int c = 0; c < n_velocity; ++c)
          {
            u[c] = value[c];
            for (unsigned int j = 0; j < dim; ++j)
              L[c][j] = gradient[c][j];
          }
        add_hoop_terms(u, x, L);
      }

      /// Gradient of one primitive shape function of velocity component c.
      template <int dim>
      Tensor3 shape_gradient(unsigned int c, double phi, const Tensor<1, dim> &grad,
                             const Point<dim> &x) const
      {
        Tensor3 L;
        for (unsigned int j = 0; j < dim; ++j)
          L[c][j] = grad[j];
        Vector3 u;
        u[c] = phi;
        add_hoop_terms(u, x, L);
        return L;
      }
    };

    Tensor3 sym(const Tensor3 &L)
    {
      Tensor3 D;
      for (unsigned int i = 0; i < 3; ++i)
        for (unsigned int j = 0; j < 3; ++j)
          D[i][j] = 0.5 * (L[i][j] + L[j][i]);
      return D;
    }

    /// Parts of the local system the assembler is asked for.
    enum AssemblyFlags : unsigned int
    {
      assemble_residual       = 1,
      assemble_jacobian       = 2,
      assemble_preconditioner = 4
    };
  } // namespace

  template <int dim>
  struct FlowSolver<dim>::Impl
  {
    Impl(const FlowScene<dim> &scene, const Rheology &rheology,
         const FlowSettings &settings, MPI_Comm comm);

    // Stages
    void setup_dofs();
    void make_constraints(double driving);
    void apply_boundary_values();
    /// Newton at the stage's eps and driving; throws NewtonFailure after
    /// max_iterations (default: Solver/Newton/Max iterations).
    /// crawl_check > 0: also fails when |R| has not halved after that many
    /// iterations (a start outside Newton's basin, seen early).
    void solve_stage(StageRecord &stage, unsigned int max_iterations = 0,
                     unsigned int crawl_check = 0);
    void refine_mesh();
    void run(const std::function<bool(unsigned int)> &mesh_converged);
    /// The eps_hat descent of the continuation, with step-size control.
    void descend_eps(const std::string &prefix, double eps_start,
                     const std::function<double(double)> &smoothing_at);

    /// Nonlocal: g at every fluidity DoF set to the flowing local root of
    /// g = g_loc(G / g, P), g = S G / (b G + S mu_s) with S = sqrt(P/rho_s)/d,
    /// from the current flow (the start of the fluidity stage).
    void set_local_fluidity();

    // Pieces of Newton
    void assemble(unsigned int flags, const TrilinosWrappers::MPI::Vector &state);
    double residual_norm(const TrilinosWrappers::MPI::Vector &state);
    /// Newton update by the linear solver; returns its (outer) iterations.
    unsigned int solve_linear(double tolerance);
    /// CG iterations of the inner velocity solves of the last solve_linear.
    unsigned int velocity_cg_iterations = 0;

    // Velocity-stress Newton (Solver/Newton/Jacobian = stress). The dual
    // variable is the stress direction Shat ~ D / |gdot|_reg at every
    // quadrature point of the owned cells (index active_cell_index * n_q +
    // q). The derivative terms take their direction from Shat instead of
    // the iterate's D / |gdot|_reg: where the flow nearly stops, the
    // iterate's direction swings from step to step and the primal
    // linearisation holds only for tiny steps (Rudi, Shih & Stadler 2020).
    // Shat is set from the iterate (D / |gdot|_reg: a primal first step) by
    // the first Jacobian on a new mesh, after a Stokes start and after
    // Picard steps; otherwise it is carried from stage to stage, and a
    // failed stage restores it with the converged state.
    std::vector<Tensor3> dual;
    bool                 dual_set = false;
    bool uses_dual() const
    {
      return settings.jacobian == JacobianMode::stress && !nonlocal && !stokes_start &&
             picard_steps_left == 0;
    }
    /// Shat += alpha dShat, the Newton step of Shat |gdot|_reg = D at the
    /// iterate `state` along the velocity step `step`, then Shat scaled back
    /// into the unit ball 2 Shat:Shat <= 1 (where D / |gdot|_reg lies).
    void update_dual(const TrilinosWrappers::MPI::Vector &state,
                     const TrilinosWrappers::MPI::Vector &step, double alpha);

    PointFields fields(const Point<dim> &x, const Vector<double> &value,
                       const std::vector<Tensor<1, dim>> &gradient) const;
    bool use_iterative() const;

    const FlowScene<dim> &scene;
    const Rheology       &rheology;
    const FrictionRheology *friction_law; // null for non-granular laws
    // Non-null for the nonlocal fluidity model: the FE system then carries
    // the fluidity g as one more scalar Q2 component (block 2).
    const NonlocalFluidityRheology *nonlocal;
    FlowSettings          settings;
    /// Newton steps still to take with the rheology's derivatives zeroed
    /// (Picard, defect correction) after the line search found no decrease.
    unsigned int picard_steps_left = 0;
    MPI_Comm              comm;
    ConditionalOStream    pcout;
    Kinematics            kinematics;
    unsigned int          n_components; // velocity, pressure (, fluidity)
    unsigned int          g_component;  // = n_velocity + 1 when nonlocal

    parallel::distributed::Triangulation<dim> tria;
    MappingQ<dim>                             mapping;
    FE_Q<dim>                                 fe_q2{2}, fe_q1{1};
    FESystem<dim>                             fe;
    DoFHandler<dim>                           dof;

    IndexSet              owned, relevant;
    std::vector<IndexSet> owned_blocks, relevant_blocks;
    types::global_dof_index n_u = 0, n_p = 0, n_g = 0;
    // Fluidity floor g_min [1/s] and the factor on the fluidity equation
    // (reference viscosity times d) that puts its residual on the scale of
    // the momentum residual in the Newton norm.
    double g_min = 0., fluidity_scale = 1.;
    // Factor on the continuity rows (reference viscosity / smallest cell of
    // the first mesh): puts their residual on the momentum residual's scale,
    // so that |R|, the line search and the linear tolerance see both. The
    // unscaled continuity residual is ~h/eta of the momentum one and an
    // iterative solve to 1e-2 in |R| left div u unresolved.
    double continuity_scale = 1.;
    double smoothing = 0.; // friction smoothing delta of the current stage

    AffineConstraints<double> constraints, update_constraints;
    TrilinosWrappers::SparseMatrix      jacobian;
    TrilinosWrappers::BlockSparseMatrix preconditioner_matrix;
    TrilinosWrappers::MPI::Vector       solution, ghosted, update, residual;

    Regularisation regularisation;
    bool   stokes_start   = false; // assemble with the Newtonian start viscosity
    bool   freeze_fluidity = false; // nonlocal: g rows are dg = 0 (first Stokes solve)
    double current_driving = 1.;
    double residual_scale  = 0.;
    unsigned int current_stage = 0;

    std::vector<StageRecord>  stages;
    std::vector<NewtonRecord> history;
    Timer                     timer;

    // Recovered log(eta), log(|gdot|_reg) (continuous Q2, ghosted), see
    // FlowSolver::recover_fields().
    FE_Q<dim>                     fe_scalar{2};
    DoFHandler<dim>               dof_scalar{tria};
    TrilinosWrappers::MPI::Vector recovered_log_eta, recovered_log_gdot;
    // Their gradients, each component L2-projected onto the same continuous
    // space (a global gradient recovery): continuous across cell faces.
    std::array<TrilinosWrappers::MPI::Vector, dim> recovered_grad_log_eta, recovered_grad_log_gdot;
    bool                          recovered = false;
    void recover_fields();

    // Point location: one cache for the solver's life (it rebuilds itself
    // when the triangulation changes) and the last cell found as a hint.
    mutable GridTools::Cache<dim> cache{tria, mapping};
    mutable typename Triangulation<dim>::active_cell_iterator hint;
    // Boxes around this rank's owned cells (rebuilt when the mesh changes):
    // a point outside them is skipped without a cell search, which on
    // several ranks otherwise dominates evaluate() (each rank searched
    // every point twice).
    mutable std::vector<BoundingBox<dim>> owned_boxes;
    mutable std::pair<types::global_dof_index, unsigned int> boxes_for{0, 0};
    bool may_own(const Point<dim> &x) const;
  };

  namespace
  {
    template <int dim>
    std::vector<const FiniteElement<dim> *> base_elements(const FE_Q<dim> &q2, const FE_Q<dim> &q1,
                                                          bool with_fluidity)
    {
      if (with_fluidity)
        return {&q2, &q1, &q2};
      return {&q2, &q1};
    }
    std::vector<unsigned int> multiplicities(unsigned int n_velocity, bool with_fluidity)
    {
      if (with_fluidity)
        return {n_velocity, 1, 1};
      return {n_velocity, 1};
    }
  } // namespace

  template <int dim>
  FlowSolver<dim>::Impl::Impl(const FlowScene<dim> &scene_, const Rheology &rheology_,
                              const FlowSettings &settings_, MPI_Comm comm_)
    : scene(scene_)
    , rheology(rheology_)
    , friction_law(dynamic_cast<const FrictionRheology *>(&rheology_))
    , nonlocal(dynamic_cast<const NonlocalFluidityRheology *>(&rheology_))
    , settings(settings_)
    , comm(comm_)
    , pcout(std::cout, settings_.verbose && Utilities::MPI::this_mpi_process(comm_) == 0)
    , kinematics{scene_.formulation(),
                 scene_.formulation() == Formulation::axisymmetric ? 3u : unsigned(dim)}
    , n_components(kinematics.n_velocity + 1 + (nonlocal ? 1 : 0))
    , g_component(nonlocal ? kinematics.n_velocity + 1 : numbers::invalid_unsigned_int)
    , tria(comm_, Triangulation<dim>::limit_level_difference_at_vertices)
    , mapping(2)
    , fe(base_elements(fe_q2, fe_q1, nonlocal != nullptr),
         multiplicities(kinematics.n_velocity, nonlocal != nullptr))
    , dof(tria)
  {
    if (scene.formulation() == Formulation::axisymmetric && dim != 2)
      throw std::invalid_argument("the axisymmetric formulation is two-dimensional");
    const double ref_rate = scene.reference_shear_rate();
    if (!(ref_rate > 0.))
      throw std::invalid_argument("the scene's reference shear rate must be positive");
    regularisation = make_regularisation(settings, ref_rate, settings.eps_hat_start);
    if (nonlocal)
      {
        g_min          = nonlocal->coefficients().fluidity_floor * ref_rate;
        fluidity_scale = scene.reference_viscosity() * nonlocal->grain().diameter;
      }
  }

  template <int dim>
  bool FlowSolver<dim>::Impl::use_iterative() const
  {
    return settings.linear_solver == LinearSolverType::iterative ||
           (settings.linear_solver == LinearSolverType::automatic &&
            dof.n_dofs() > settings.direct_max_dofs);
  }

  template <int dim>
  void FlowSolver<dim>::Impl::setup_dofs()
  {
    const unsigned int n_vel = kinematics.n_velocity;
    recovered = false;
    dual_set  = false; // a new mesh: the first Jacobian sets Shat afresh
    hint      = typename Triangulation<dim>::active_cell_iterator();
    dof.distribute_dofs(fe);
    const unsigned int nc = n_components;
    std::vector<unsigned int> block_component(nc, 0);
    block_component[n_vel] = 1;
    if (nonlocal)
      block_component[g_component] = 2;
    DoFRenumbering::component_wise(dof, block_component);
    const auto dofs_per_block = DoFTools::count_dofs_per_fe_block(dof, block_component);
    n_u = dofs_per_block[0];
    n_p = dofs_per_block[1];
    n_g = nonlocal ? dofs_per_block[2] : 0;

    owned = dof.locally_owned_dofs();
    DoFTools::extract_locally_relevant_dofs(dof, relevant);
    owned_blocks    = {owned.get_view(0, n_u), owned.get_view(n_u, n_u + n_p)};
    relevant_blocks = {relevant.get_view(0, n_u), relevant.get_view(n_u, n_u + n_p)};
    if (nonlocal)
      {
        owned_blocks.push_back(owned.get_view(n_u + n_p, n_u + n_p + n_g));
        relevant_blocks.push_back(relevant.get_view(n_u + n_p, n_u + n_p + n_g));
      }

    make_constraints(current_driving);

    // Continuity (pressure rows) sees neither p nor g; everything else
    // couples (the fluidity equation sees u through mu and p through g_loc).
    Table<2, DoFTools::Coupling> coupling(nc, nc);
    for (unsigned int i = 0; i < nc; ++i)
      for (unsigned int j = 0; j < nc; ++j)
        coupling[i][j] = (i == n_vel && j >= n_vel) ? DoFTools::none : DoFTools::always;
    DynamicSparsityPattern dsp(relevant);
    DoFTools::make_sparsity_pattern(dof, coupling, dsp, update_constraints, false);
    SparsityTools::distribute_sparsity_pattern(dsp, owned, comm, relevant);
    jacobian.reinit(owned, owned, dsp, comm);

    // The block preconditioner's matrices exist only where they are used.
    if (use_iterative())
      {
        // Blocks (velocity, pressure, fluidity): each couples only within.
        const auto block_of = [&](unsigned int c) { return c < n_vel ? 0 : c == n_vel ? 1 : 2; };
        for (unsigned int i = 0; i < nc; ++i)
          for (unsigned int j = 0; j < nc; ++j)
            coupling[i][j] = block_of(i) == block_of(j) ? DoFTools::always : DoFTools::none;
        BlockDynamicSparsityPattern bdsp(relevant_blocks);
        DoFTools::make_sparsity_pattern(dof, coupling, bdsp, update_constraints, false);
        SparsityTools::distribute_sparsity_pattern(bdsp, owned, comm, relevant);
        preconditioner_matrix.reinit(owned_blocks, bdsp, comm);
      }

    solution.reinit(owned, comm);
    update.reinit(owned, comm);
    residual.reinit(owned, comm);
    ghosted.reinit(owned, relevant, comm);
  }

  template <int dim>
  void FlowSolver<dim>::Impl::make_constraints(double driving)
  {
    const auto build = [&](AffineConstraints<double> &c, double s, double level) {
      c.clear();
      c.reinit(relevant);
      DoFTools::make_hanging_node_constraints(dof, c);
      if (!nonlocal)
        scene.add_velocity_constraints(dof, c, s);
      else
        {
          // Only velocity DoFs (the first block) take the scene's values:
          // a scene's mask "all but the last component" would otherwise
          // constrain the pressure, and the fluidity has natural (zero
          // flux) conditions. As interpolate_boundary_values does, a DoF
          // already constrained (hanging) keeps its constraint.
          AffineConstraints<double> wall;
          wall.reinit(relevant);
          scene.add_velocity_constraints(dof, wall, s);
          for (const auto &line : wall.get_lines())
            if (line.index < n_u && !c.is_constrained(line.index))
              {
                c.add_line(line.index);
                c.add_entries(line.index, line.entries);
                c.set_inhomogeneity(line.index, line.inhomogeneity);
              }
        }
      if (scene.pressure_needs_pin() && relevant.is_element(n_u))
        {
          // The first pressure DoF sits on a vertex of the coarsest cells'
          // numbering; it must not be a hanging node.
          if (c.is_constrained(n_u))
            throw std::logic_error("pressure pin DoF is constrained");
          c.add_line(n_u);
          c.set_inhomogeneity(n_u, level);
        }
      c.close();
    };
    build(constraints, driving, scene.pressure_level());
    build(update_constraints, 0., 0.);
  }

  template <int dim>
  void FlowSolver<dim>::Impl::apply_boundary_values()
  {
    constraints.distribute(solution);
    ghosted = solution;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::assemble(unsigned int flags,
                                       const TrilinosWrappers::MPI::Vector &state)
  {
    const bool want_R = flags & assemble_residual, want_J = flags & assemble_jacobian,
               want_P = flags & assemble_preconditioner;
    ghosted = state;
    if (want_R)
      residual = 0.;
    if (want_J)
      jacobian = 0.;
    if (want_P)
      preconditioner_matrix = 0.;

    const unsigned int n_vel = kinematics.n_velocity;
    const QGauss<dim>  quadrature(fe.degree + 1);
    FEValues<dim>      fev(mapping, fe, quadrature,
                      update_values | update_gradients | update_quadrature_points |
                        update_JxW_values);
    const unsigned int dpc = fe.n_dofs_per_cell(), nq = quadrature.size();

    FullMatrix<double> cell_J(dpc, dpc), cell_P(dpc, dpc);
    Vector<double>     cell_R(dpc);
    std::vector<types::global_dof_index>     indices(dpc);
    const unsigned int nc = n_components;
    std::vector<Vector<double>>              values(nq, Vector<double>(nc));
    std::vector<std::vector<Tensor<1, dim>>> grads(nq, std::vector<Tensor<1, dim>>(nc));
    // kind: 0 velocity, 1 pressure, 2 fluidity
    std::vector<unsigned int> component(dpc), kind(dpc);
    for (unsigned int i = 0; i < dpc; ++i)
      {
        component[i] = fe.system_to_component_index(i).first;
        kind[i]      = component[i] < n_vel ? 0 : component[i] == n_vel ? 1 : 2;
      }
    std::vector<Vector3> v(dpc), Lv_u(dpc);
    std::vector<Tensor3> Li(dpc), Di(dpc);
    std::vector<double>  div(dpc), psi(dpc), DDi(dpc), SDi(dpc);
    std::vector<Tensor<1, dim>> grad_psi(dpc);
    const bool exact_jacobian = settings.jacobian != JacobianMode::zeroed && picard_steps_left == 0;
    // Velocity-stress Newton: the Jacobian reads Shat; the first Jacobian
    // of a stage sets it from this iterate.
    const bool dual_jacobian = want_J && uses_dual();
    const bool set_dual      = dual_jacobian && !dual_set;
    if (set_dual)
      dual.assign(tria.n_active_cells() * quadrature.size(), Tensor3());

    const bool   prescribed_p = scene.has_prescribed_pressure();
    const double rho          = stokes_start ? 0. : scene.density();
    const double eta_start    = scene.reference_viscosity();

    for (const auto &cell : dof.active_cell_iterators())
      {
        if (!cell->is_locally_owned())
          continue;
        fev.reinit(cell);
        fev.get_function_values(ghosted, values);
        fev.get_function_gradients(ghosted, grads);
        cell_J = 0.;
        cell_P = 0.;
        cell_R = 0.;

        for (unsigned int q = 0; q < nq; ++q)
          {
            const Point<dim> &x = fev.quadrature_point(q);
            const double      w = fev.JxW(q) * kinematics.weight(x);
            Vector3           u;
            Tensor3           L;
            kinematics.velocity_and_gradient(values[q], grads[q], x, u, L);
            const Tensor3 D    = sym(L);
            const double  s    = 2. * scalar_product(D, D);
            const double  divu = trace(L);
            const double  p_h  = values[q][n_vel];

            double eta = eta_start, deta_ds = 0., deta_dp = 0., deta_dg = 0., gdot = 0.;
            // Fluidity equation at this point: residual coefficient f and
            // its Jacobian coefficients (zero unless nonlocal).
            double         g_h = 0., f_g = 0., f_u = 0., f_p = 0., f_res = 0.;
            Tensor<1, dim> grad_g;
            if (nonlocal)
              {
                g_h    = values[q][g_component];
                grad_g = grads[q][g_component];
                const double p_rheo = prescribed_p ? scene.prescribed_pressure(x) : p_h;
                // An absolute eps inside G, mu = sqrt(|gdot|^2 + eps^2) / g,
                // would give the creeping zone mu ~ eps / g, a stress ratio
                // that follows eps and g rather than the flow: as eps fell,
                // xi^-2 and g_loc there changed by orders of magnitude and
                // Newton stalled (Omega = 0.001, eps_hat < 1e-3). The
                // stress ratio itself is regularised instead, with eps_hat.
                const double G       = floored_gdot(regularisation, s);
                const bool   floored = !(G > regularisation.gdot_floor);
                const double P       = std::max(p_rheo, 0.) + regularisation.p_floor;
                const double dG_ds   = floored ? 0. : 0.5 / G;
                const double dP_dp   = (!prescribed_p && p_rheo > 0.) ? 1. : 0.;
                const auto   nl =
                  nonlocal->evaluate(G, P, g_h, g_min, smoothing, regularisation.eps_hat);
                f_res = nl.f;
                // Picard (zeroed) keeps the linear part k g of the source.
                f_g = exact_jacobian ? nl.df_dg : nl.k;
                f_u = exact_jacobian ? 4. * nl.df_dG * dG_ds : 0.; // d s = 4 D : dD
                f_p = exact_jacobian ? nl.df_dP * dP_dp : 0.;
                if (!stokes_start)
                  {
                    eta     = nl.eta;
                    deta_dp = nl.deta_dP * dP_dp;
                    deta_dg = nl.deta_dg;
                  }
              }
            else if (!stokes_start)
              {
                const double p_rheo = prescribed_p ? scene.prescribed_pressure(x) : p_h;
                const auto   rv     = regularised_viscosity(rheology, regularisation, s, p_rheo);
                eta     = rv.eta;
                deta_ds = rv.deta_ds;
                deta_dp = prescribed_p ? 0. : rv.deta_dp;
                gdot    = rv.gdot;
              }

            // Newton coefficients of the viscosity derivatives. The
            // velocity block's term 2 eta I + 8 deta_ds D (x) D has the
            // eigenvalue 2 eta (1 - ratio) along D, ratio = -2 deta_ds s/eta.
            // For a friction law increasing in I, ratio <= 1 (the exact
            // block is positive semi-definite; test_rheology checks it).
            // Where a law makes ratio > 1 the rank-one part is scaled to
            // safety/ratio so the block stays SPD (Fraters et al. 2019).
            //
            // Velocity-stress Newton: with Shat in place of D / |gdot|_reg
            // the terms are 4 gdot deta_ds (Shat (x) D + D (x) Shat) (made
            // symmetric, as Rudi et al. do) and 2 deta_dp gdot Shat dp. The
            // symmetric pair has the smallest eigenvalue 2 eta (1 - ratio),
            // ratio = -4 gdot deta_ds (|D| |Shat| + D:Shat) / (2 eta) in
            // Frobenius norms; the same safeguard applies. With Shat =
            // D / gdot both reduce to the primal terms.
            double c_s = 0., c_p = 0., c_g = 0.;
            Tensor3 dir = D; // the direction of the derivative terms
            if (exact_jacobian && !stokes_start)
              {
                c_s = 8. * deta_ds;
                c_p = 2. * deta_dp;
                c_g = 2. * deta_dg;
                double ratio = deta_ds < 0. && s > 0. ? -2. * deta_ds * s / eta : 0.;
                if (dual_jacobian && gdot > 0.)
                  {
                    Tensor3 &shat = dual[cell->active_cell_index() * nq + q];
                    if (set_dual)
                      shat = D / gdot;
                    dir = gdot * shat;
                    const double dd = std::sqrt(scalar_product(D, D)),
                                 ds = std::sqrt(scalar_product(dir, dir));
                    ratio = deta_ds < 0. ? -c_s * (dd * ds + scalar_product(D, dir)) / (4. * eta) : 0.;
                  }
                if (ratio > 1.)
                  c_s *= settings.spd_safety / ratio;
              }

            const auto   f  = scene.body_force(x);
            const Vector3 force({f[0], f[1], f[2]});
            const Vector3 Lu = L * u;

            for (unsigned int i = 0; i < dpc; ++i)
              {
                if (kind[i] != 0)
                  {
                    psi[i] = fev.shape_value(i, q);
                    if (kind[i] == 2)
                      grad_psi[i] = fev.shape_grad(i, q);
                    continue;
                  }
                const double phi = fev.shape_value(i, q);
                v[i]             = Vector3();
                v[i][component[i]] = phi;
                Li[i]  = kinematics.shape_gradient(component[i], phi, fev.shape_grad(i, q), x);
                Di[i]  = sym(Li[i]);
                div[i] = trace(Li[i]);
                DDi[i] = scalar_product(D, Di[i]);
                SDi[i] = scalar_product(dir, Di[i]);
                Lv_u[i] = Li[i] * u + L * v[i];
              }

            // Rows: momentum (kind 0), continuity (1) and the fluidity
            // equation (2), int grad g . grad v + xi^-2 (g - g_loc) v,
            // times fluidity_scale (the r weight is in w).
            const double wg = w * fluidity_scale, wc = w * continuity_scale;
            for (unsigned int i = 0; i < dpc; ++i)
              {
                const unsigned int ki = kind[i];
                if (want_R)
                  cell_R(i) += ki == 0 ? w * (2. * eta * DDi[i] + rho * (Lu * v[i]) -
                                              p_h * div[i] - force * v[i]) :
                               ki == 1     ? -wc * psi[i] * divu :
                               freeze_fluidity ? 0. :
                                             wg * (grad_g * grad_psi[i] + f_res * psi[i]);
                if (!want_J && !want_P)
                  continue;
                for (unsigned int j = 0; j < dpc; ++j)
                  {
                    const unsigned int kj = kind[j];
                    double             a  = 0.;
                    if (ki == 0)
                      {
                        if (kj == 0)
                          {
                            // The preconditioner's velocity block drops the
                            // advection: SPD, for AMG and the inner CG.
                            const double a_sym =
                              w * (2. * eta * scalar_product(Di[j], Di[i]) +
                                   0.5 * c_s * (SDi[j] * DDi[i] + DDi[j] * SDi[i]));
                            a = a_sym + w * rho * (Lv_u[j] * v[i]);
                            if (want_P)
                              cell_P(i, j) += a_sym;
                          }
                        else if (kj == 1)
                          a = w * psi[j] * (c_p * SDi[i] - div[i]);
                        else
                          a = w * c_g * psi[j] * DDi[i];
                      }
                    else if (ki == 1)
                      {
                        // The Schur complement of the scaled rows is
                        // continuity_scale B A^-1 B^T ~ continuity_scale M_p / eta.
                        if (kj == 0)
                          a = -wc * psi[i] * div[j];
                        else if (kj == 1 && want_P)
                          cell_P(i, j) += wc * psi[i] * psi[j] / eta;
                      }
                    else
                      {
                        if (freeze_fluidity)
                          a = kj == 2 ? wg * psi[j] * psi[i] : 0.;
                        else
                          a = kj == 0 ? wg * f_u * DDi[j] * psi[i] :
                              kj == 1 ? wg * f_p * psi[j] * psi[i] :
                                        wg * (grad_psi[j] * grad_psi[i] + f_g * psi[j] * psi[i]);
                        // The fluidity block of the preconditioner: the
                        // g-g part of the Jacobian (screened Poisson).
                        if (want_P && kj == 2)
                          cell_P(i, j) += a;
                      }
                    cell_J(i, j) += a;
                  }
              }
          }

        cell->get_dof_indices(indices);
        if (want_J && want_R)
          update_constraints.distribute_local_to_global(cell_J, cell_R, indices, jacobian, residual);
        else if (want_J)
          update_constraints.distribute_local_to_global(cell_J, indices, jacobian);
        else if (want_R)
          update_constraints.distribute_local_to_global(cell_R, indices, residual);
        if (want_P)
          update_constraints.distribute_local_to_global(cell_P, indices, preconditioner_matrix);
      }
    if (want_R)
      residual.compress(VectorOperation::add);
    if (want_J)
      jacobian.compress(VectorOperation::add);
    if (want_P)
      preconditioner_matrix.compress(VectorOperation::add);
    if (set_dual)
      dual_set = true;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::update_dual(const TrilinosWrappers::MPI::Vector &state,
                                          const TrilinosWrappers::MPI::Vector &step,
                                          double                               alpha)
  {
    if (!uses_dual())
      {
        dual_set = false; // a Picard step: the next Jacobian sets Shat afresh
        return;
      }
    if (!dual_set)
      return;
    // Newton step of Shat gdot = D at the old iterate: gdot dShat =
    // dD - Shat (d gdot) + (D - gdot Shat), d gdot = 2 D:dD / gdot.
    TrilinosWrappers::MPI::Vector step_ghosted(owned, relevant, comm);
    step_ghosted = step;
    ghosted      = state;
    const QGauss<dim> quadrature(fe.degree + 1);
    FEValues<dim>     fev(mapping, fe, quadrature,
                      update_values | update_gradients | update_quadrature_points);
    const unsigned int nq = quadrature.size();
    std::vector<Vector<double>>              values(nq, Vector<double>(n_components)),
                                             step_values(nq, Vector<double>(n_components));
    std::vector<std::vector<Tensor<1, dim>>> grads(nq, std::vector<Tensor<1, dim>>(n_components)),
      step_grads(nq, std::vector<Tensor<1, dim>>(n_components));
    for (const auto &cell : dof.active_cell_iterators())
      {
        if (!cell->is_locally_owned())
          continue;
        fev.reinit(cell);
        fev.get_function_values(ghosted, values);
        fev.get_function_gradients(ghosted, grads);
        fev.get_function_values(step_ghosted, step_values);
        fev.get_function_gradients(step_ghosted, step_grads);
        for (unsigned int q = 0; q < nq; ++q)
          {
            const Point<dim> &x = fev.quadrature_point(q);
            Vector3           u, du;
            Tensor3           L, dL;
            kinematics.velocity_and_gradient(values[q], grads[q], x, u, L);
            kinematics.velocity_and_gradient(step_values[q], step_grads[q], x, du, dL);
            const Tensor3 D = sym(L), dD = sym(dL);
            const double  gdot  = regularised_gdot(regularisation, 2. * scalar_product(D, D));
            Tensor3      &shat  = dual[cell->active_cell_index() * nq + q];
            const double  dgdot = 2. * scalar_product(D, dD) / gdot;
            const Tensor3 dshat = (dD - dgdot * shat + (D - gdot * shat)) / gdot;
            shat += alpha * dshat;
            const double norm = std::sqrt(2. * scalar_product(shat, shat));
            if (norm > 1.)
              shat /= norm;
          }
      }
    ghosted = solution;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::set_local_fluidity()
  {
    ghosted = solution;
    const auto  &g_fe = fe.base_element(2);
    FEValues<dim> fev(mapping, fe, Quadrature<dim>(g_fe.get_unit_support_points()),
                      update_values | update_gradients | update_quadrature_points);
    const unsigned int nq = g_fe.n_dofs_per_cell(), dpc = fe.n_dofs_per_cell();
    std::vector<Vector<double>>              values(nq, Vector<double>(n_components));
    std::vector<std::vector<Tensor<1, dim>>> grads(nq, std::vector<Tensor<1, dim>>(n_components));
    std::vector<types::global_dof_index>     indices(dpc);
    const auto  &c   = nonlocal->coefficients();
    const double d   = nonlocal->grain().diameter, rho = nonlocal->grain().particle_density;
    for (const auto &cell : dof.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fev.reinit(cell);
          fev.get_function_values(ghosted, values);
          fev.get_function_gradients(ghosted, grads);
          cell->get_dof_indices(indices);
          for (unsigned int i = 0; i < dpc; ++i)
            {
              const auto ci = fe.system_to_component_index(i);
              if (ci.first != g_component || !owned.is_element(indices[i]))
                continue;
              const unsigned int q = ci.second; // the g element's support point
              Vector3            u;
              Tensor3            L;
              kinematics.velocity_and_gradient(values[q], grads[q], fev.quadrature_point(q), u, L);
              const Tensor3 D = sym(L);
              const double  G = regularised_gdot(regularisation, 2. * scalar_product(D, D));
              const double  p_rheo = scene.has_prescribed_pressure() ?
                                       scene.prescribed_pressure(fev.quadrature_point(q)) :
                                       values[q][kinematics.n_velocity];
              const double  P = std::max(p_rheo, 0.) + regularisation.p_floor;
              const double  S = std::sqrt(P / rho) / d;
              solution(indices[i]) = S * G / (c.b * G + S * c.mu_s);
            }
        }
    solution.compress(VectorOperation::insert);
    constraints.distribute(solution);
    ghosted = solution;
  }

  template <int dim>
  double FlowSolver<dim>::Impl::residual_norm(const TrilinosWrappers::MPI::Vector &state)
  {
    assemble(assemble_residual, state);
    return residual.l2_norm();
  }

  namespace
  {
    /// Upper block-triangular preconditioner [A B^T; 0 S]^-1 for the
    /// monolithic Jacobian: S ~ -M_p/eta (viscosity-weighted pressure mass
    /// matrix), A^-1 ~ one AMG cycle (step-55/57 style). The monolithic
    /// vectors' local entries are the velocity block's followed by the
    /// pressure block's, so the split is two contiguous copies.
    class BlockTriangularPreconditioner
    {
    public:
      /// Upper block-triangular [A B^T C; 0 S 0; 0 0 K]^-1 for the
      /// monolithic Jacobian, the fluidity block (C, K) present for the
      /// nonlocal model only: g = K^-1 r_g (one AMG cycle on the screened
      /// Poisson block), p = -S^-1 r_p with S ~ continuity_scale M_p / eta,
      /// u = A^-1 (r_u - B^T p - C g). The dependence of the fluidity on u
      /// and p (lower blocks) is left to the outer FGMRES.
      ///
      /// A_tolerance = 0: one AMG cycle stands for A^-1; otherwise CG on the
      /// SPD velocity block A, preconditioned by that cycle, to this relative
      /// tolerance (the outer FGMRES is flexible, so an inexact inner solve
      /// is allowed). One cycle degrades with the viscosity contrast of a
      /// creeping plug (mu(I): FGMRES did not converge in 2000 iterations);
      /// the inner solve keeps the outer count at a few.
      ///
      /// The monolithic vectors' local entries are the velocity block's,
      /// then the pressure block's (then the fluidity block's), so the split
      /// is contiguous copies.
      BlockTriangularPreconditioner(const TrilinosWrappers::SparseMatrix    &J,
                                    const TrilinosWrappers::SparseMatrix    &A,
                                    const TrilinosWrappers::PreconditionAMG &A_inv,
                                    const TrilinosWrappers::PreconditionILU &S_inv,
                                    const TrilinosWrappers::PreconditionAMG *K_inv,
                                    const std::vector<IndexSet>             &owned_blocks,
                                    double A_tolerance, MPI_Comm comm)
        : J(J), A(A), A_inv(A_inv), S_inv(S_inv), K_inv(K_inv), A_tolerance(A_tolerance)
      {
        u_in.reinit(owned_blocks[0], comm);
        u_out.reinit(owned_blocks[0], comm);
        p_in.reinit(owned_blocks[1], comm);
        p_out.reinit(owned_blocks[1], comm);
        if (K_inv)
          {
            g_in.reinit(owned_blocks[2], comm);
            g_out.reinit(owned_blocks[2], comm);
          }
      }

      void vmult(TrilinosWrappers::MPI::Vector &dst,
                 const TrilinosWrappers::MPI::Vector &src) const
      {
        const std::size_t nu = u_in.locally_owned_size(), np = p_in.locally_owned_size(),
                          ng = K_inv ? g_in.locally_owned_size() : 0;
        const double *s = src.trilinos_vector()[0];
        std::copy(s + nu, s + nu + np, p_in.trilinos_vector()[0]);
        S_inv.vmult(p_out, p_in);
        p_out *= -1.;
        if (K_inv)
          {
            std::copy(s + nu + np, s + nu + np + ng, g_in.trilinos_vector()[0]);
            K_inv->vmult(g_out, g_in);
          }
        // u = A^-1 (r_u - B^T p - C g): the coupling terms from the Jacobian
        // applied to (0, p, g).
        if (tmp.size() == 0)
          {
            tmp.reinit(src, true);
            tmp2.reinit(src, true);
          }
        double *t = tmp.trilinos_vector()[0];
        std::fill(t, t + nu, 0.);
        std::copy(p_out.trilinos_vector()[0], p_out.trilinos_vector()[0] + np, t + nu);
        if (K_inv)
          std::copy(g_out.trilinos_vector()[0], g_out.trilinos_vector()[0] + ng, t + nu + np);
        J.vmult(tmp2, tmp);
        const double *t2 = tmp2.trilinos_vector()[0];
        double       *ui = u_in.trilinos_vector()[0];
        for (std::size_t k = 0; k < nu; ++k)
          ui[k] = s[k] - t2[k];
        if (A_tolerance > 0.)
          {
            u_out = 0.;
            SolverControl control(inner_max, A_tolerance * u_in.l2_norm(), false, false);
            SolverCG<TrilinosWrappers::MPI::Vector> cg(control);
            try
              {
                cg.solve(A, u_out, u_in, A_inv);
              }
            catch (const SolverControl::NoConvergence &)
              {
                // Keep the inexact result: FGMRES only needs a fair approximation.
              }
            inner_iterations += control.last_step();
          }
        else
          A_inv.vmult(u_out, u_in);
        double *d = dst.trilinos_vector()[0];
        std::copy(u_out.trilinos_vector()[0], u_out.trilinos_vector()[0] + nu, d);
        std::copy(p_out.trilinos_vector()[0], p_out.trilinos_vector()[0] + np, d + nu);
        if (K_inv)
          std::copy(g_out.trilinos_vector()[0], g_out.trilinos_vector()[0] + ng, d + nu + np);
      }

      /// CG iterations of all inner velocity solves so far.
      mutable unsigned int inner_iterations = 0;

    private:
      static constexpr unsigned int            inner_max = 200;
      const TrilinosWrappers::SparseMatrix    &J, &A;
      const TrilinosWrappers::PreconditionAMG &A_inv;
      const TrilinosWrappers::PreconditionILU &S_inv;
      const TrilinosWrappers::PreconditionAMG *K_inv;
      const double                             A_tolerance;
      mutable TrilinosWrappers::MPI::Vector    u_in, u_out, p_in, p_out, g_in, g_out, tmp, tmp2;
    };
  } // namespace

  template <int dim>
  unsigned int FlowSolver<dim>::Impl::solve_linear(double tolerance)
  {
    TrilinosWrappers::MPI::Vector rhs(residual);
    rhs *= -1.;
    update = 0.;
    unsigned int iterations = 1;
    velocity_cg_iterations  = 0;
    if (!use_iterative())
      {
        SolverControl                            control(1, 0.);
        TrilinosWrappers::SolverDirect::AdditionalData data(false, settings.direct_package);
        TrilinosWrappers::SolverDirect           direct(control, data);
        direct.solve(jacobian, update, rhs);
      }
    else
      {
        TrilinosWrappers::PreconditionAMG                 A_inv;
        TrilinosWrappers::PreconditionAMG::AdditionalData amg;
        std::vector<std::vector<bool>>                    modes;
        ComponentMask velocity(n_components, false);
        for (unsigned int c = 0; c < kinematics.n_velocity; ++c)
          velocity.set(c, true);
        DoFTools::extract_constant_modes(dof, velocity, modes);
        amg.constant_modes        = modes;
        amg.elliptic              = true;
        amg.higher_order_elements = true;
        amg.smoother_sweeps       = 2;
        amg.aggregation_threshold = 0.02;
        A_inv.initialize(preconditioner_matrix.block(0, 0), amg);
        TrilinosWrappers::PreconditionILU S_inv;
        S_inv.initialize(preconditioner_matrix.block(1, 1));
        TrilinosWrappers::PreconditionAMG K_inv;
        if (nonlocal)
          {
            TrilinosWrappers::PreconditionAMG::AdditionalData scalar;
            scalar.elliptic              = true;
            scalar.higher_order_elements = true;
            K_inv.initialize(preconditioner_matrix.block(2, 2), scalar);
          }

        const BlockTriangularPreconditioner P(jacobian, preconditioner_matrix.block(0, 0), A_inv,
                                              S_inv, nonlocal ? &K_inv : nullptr, owned_blocks,
                                              settings.velocity_block_tolerance, comm);
        SolverControl control(settings.max_linear_iterations, tolerance * rhs.l2_norm());
        SolverFGMRES<TrilinosWrappers::MPI::Vector> gmres(
          control,
          SolverFGMRES<TrilinosWrappers::MPI::Vector>::AdditionalData(settings.krylov_vectors));
        try
          {
            gmres.solve(jacobian, update, rhs, P);
          }
        catch (const SolverControl::NoConvergence &e)
          {
            std::ostringstream msg;
            msg << "linear solver: FGMRES did not converge in " << e.last_step
                << " iterations (residual " << e.last_residual << ")";
            throw NewtonFailure(msg.str());
          }
        iterations = control.last_step();
        velocity_cg_iterations = P.inner_iterations;
      }
    update_constraints.distribute(update);
    return iterations;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::solve_stage(StageRecord &stage, unsigned int max_iterations,
                                          unsigned int crawl_check)
  {
    if (max_iterations == 0)
      max_iterations = settings.max_newton_iterations;
    Timer stage_timer;
    regularisation.eps     = stage.eps_hat * scene.reference_shear_rate();
    regularisation.eps_hat = stage.eps_hat;
    const unsigned int preconditioner = use_iterative() ? assemble_preconditioner : 0;
    picard_steps_left                 = 0; // every stage starts with Newton
    // Shat is not reset here: Shat of the state converged at the larger
    // eps_hat is the start with which every stage of mu(I) on the
    // split-bottom cell converges in 7-8 full or half steps (set afresh
    // from the iterate at each stage start, it needed line-search steps of
    // 1/32 to 1/128 and 10-20 iterations).

    assemble(assemble_residual | assemble_jacobian | preconditioner, solution);
    double res = residual.l2_norm();
    if (residual_scale == 0.)
      residual_scale = res > 0. ? res : 1.;
    // A stage before the end of the continuation only has to give the next
    // one a start inside Newton's basin: its residual need fall by
    // Stage tolerance only (the next stage starts ~1e3 above that anyway).
    const bool intermediate =
      stage.eps_hat > settings.eps_hat * (1. + 1e-9) || stage.driving < 1. - 1e-12;
    const double target = std::max(settings.newton_tolerance * residual_scale,
                                   intermediate ? settings.stage_tolerance * res : 0.);
    pcout << "Stage " << current_stage << " (" << stage.name << ", eps_hat = " << stage.eps_hat
          << ", driving = " << stage.driving;
    if (nonlocal)
      pcout << ", friction smoothing " << smoothing;
    pcout << "): |R| = " << res << ", target " << target << std::endl;

    double       previous  = res;
    const double stage_start_residual = res;
    unsigned int stalled   = 0;
    // Picard rescue: at most this many rounds of picard_steps per stage.
    constexpr unsigned int picard_steps = 5, max_picard_rounds = 2;
    unsigned int           picard_rounds = 0;
    for (unsigned int it = 0;; ++it)
      {
        history.push_back({current_stage, it, 0, res, 0., timer.wall_time()});
        if (!std::isfinite(res))
          throw NewtonFailure("Newton diverged in stage " + stage.name +
                              ": the residual is not finite (NaN or inf)");
        if (res <= target)
          {
            stage.converged = true;
            break;
          }
        if (crawl_check > 0 && it == crawl_check && res > 0.5 * stage_start_residual)
          {
            std::ostringstream msg;
            msg << "Newton crawls in stage " << stage.name << " (eps_hat = " << stage.eps_hat
                << "): |R| = " << res << " after " << it << " iterations, from "
                << stage_start_residual << ".";
            throw NewtonFailure(msg.str());
          }
        if (it == max_iterations)
          {
            std::ostringstream msg;
            msg << "Newton did not converge in stage " << stage.name << " (eps_hat = "
                << stage.eps_hat << ") within " << it << " iterations: |R| = " << res
                << ", target " << target
                << ". Try more continuation stages (Regularisation/eps_hat start, "
                   "Solver/Continuation/Velocity stages) or a larger eps_hat.";
            throw NewtonFailure(msg.str());
          }

        // Eisenstat-Walker (choice 2) forcing term for the iterative solver.
        // The linear residual need not fall below a tenth of the Newton
        // target: near convergence (res/previous)^2 asks for an absolute
        // tolerance far below round-off, which FGMRES cannot reach.
        const double forcing = std::min(
          settings.linear_tolerance_max,
          std::max(it == 0 ? settings.linear_tolerance_max :
                             std::max(0.9 * std::pow(res / previous, 2), 1e-10),
                   0.1 * target / res));
        const unsigned int lin = solve_linear(forcing);

        // Nonlocal model: g spans decades and must stay positive (a negative
        // g drops to the floor, eta = p / g_min, and the residual explodes):
        // no fluidity DoF may lose more than 90 % in one step: the whole
        // step is shortened (the Newton direction is kept; clipping single
        // DoFs instead made the line search stall).
        double alpha_max = 1.;
        if (nonlocal)
          {
            for (const auto i : owned)
              if (i >= n_u + n_p)
                {
                  const double g = solution(i), dg = update(i);
                  if (g > 0. && dg < -0.9 * g)
                    {
                      alpha_max = std::min(alpha_max, -0.9 * g / dg);
                    }
                }
            alpha_max = Utilities::MPI::min(alpha_max, comm);
          }
        // Armijo backtracking on |R|.
        TrilinosWrappers::MPI::Vector trial(solution);
        double                        alpha = alpha_max, trial_res = 0.;
        unsigned int                  backtracks = 0;
        for (;;)
          {
            trial = solution;
            trial.add(alpha, update);
            trial_res = residual_norm(trial);
            if (!settings.line_search || trial_res <= (1. - 1e-4 * alpha) * res ||
                backtracks == settings.max_backtracks)
              break;
            alpha *= 0.5;
            ++backtracks;
          }
        const bool no_decrease = settings.line_search && !(trial_res <= (1. - 1e-4 * alpha) * res);
        if (no_decrease && picard_steps_left == 0 && picard_rounds < max_picard_rounds &&
            settings.jacobian != JacobianMode::zeroed)
          {
            // Newton has left its basin: a few defect-correction (Picard)
            // steps, whose Jacobian drops the viscosity's derivatives, bring
            // the iterate back towards it; then Newton again.
            ++picard_rounds;
            picard_steps_left = picard_steps;
            pcout << "  line search found no decrease: " << picard_steps
                  << " Picard steps, then Newton again" << std::endl;
          }
        else if (no_decrease)
          {
            if (++stalled == 3 && intermediate && res <= 30. * target)
              {
                // A stage before the end only gives the next one its start:
                // |R| at 3e-3 of the stage start is one (the next stage
                // starts ~1e3 above its own target anyway). The deep nonlocal
                // cells (H = 0.08 m) stalled there, at 1e-3 of the start.
                pcout << "  the line search stalled at " << res / stage_start_residual
                      << " of the stage start, within 30x of the intermediate target: "
                         "accepted as this stage's end" << std::endl;
                stage.converged = true;
                stage.newton_iterations = it;
                break;
              }
            if (stalled == 3)
              {
                std::ostringstream msg;
                msg << "Newton stalled in stage " << stage.name << " (eps_hat = " << stage.eps_hat
                    << "): the line search found no decrease of |R| = " << std::scientific
                    << std::setprecision(3) << res << " three times in a row (stage start "
                    << stage_start_residual << ", target " << target
                    << "). At small eps the viscosity spans ~1/eps_hat decades and the "
                       "residual meets its round-off floor above the target: use a larger "
                       "eps_hat or a looser Solver/Newton/Tolerance.";
                throw NewtonFailure(msg.str());
              }
          }
        else
          stalled = 0;
        update_dual(solution, update, alpha);
        solution = trial;
        if (picard_steps_left > 0 && !no_decrease)
          --picard_steps_left;

        previous = res;
        assemble(assemble_residual | assemble_jacobian | preconditioner, solution);
        res = residual.l2_norm();
        history.back().linear_iterations = lin;
        history.back().step_length       = alpha;
        stage.newton_iterations          = it + 1;
        stage.linear_iterations += lin;

        const double rate = res / previous;
        const double per_it = stage_timer.wall_time() / (it + 1);
        const double remaining =
          (rate > 0. && rate < 1. && res > target) ? std::log(target / res) / std::log(rate) : 0.;
        pcout << "  Newton " << std::setw(2) << it + 1 << "  |R| = " << std::scientific
              << std::setprecision(3) << res << "  step " << std::defaultfloat << alpha
              << "  linear its " << lin;
        if (velocity_cg_iterations > 0)
          pcout << " (velocity CG " << velocity_cg_iterations << ")";
        pcout << "  t = " << std::fixed << std::setprecision(2)
              << timer.wall_time() << " s  stage ETA " << std::max(0., remaining) * per_it
              << " s" << std::defaultfloat << std::setprecision(6) << std::endl;
      }
    stage.residual    = res;
    stage.wall_time   = stage_timer.wall_time();
    picard_steps_left = 0;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::descend_eps(const std::string                    &prefix,
                                          double                                eps_start,
                                          const std::function<double(double)> &smoothing_at)
  {
    // eps_hat from eps_start down to its target in steps of a factor in
    // log eps. A stage whose Newton fails (stall, no convergence, a failed
    // linear solve) goes back to the last converged state and is retried
    // with the square root of the factor; a stage that converges in a few
    // iterations lets the factor grow back (squared, up to eps_hat factor).
    // The run stops only when the factor would fall below its floor.
    constexpr unsigned int easy_stage = 5;
    double                 eps_done = eps_start, factor = settings.eps_hat_factor;
    while (eps_done > settings.eps_hat * (1. + 1e-9))
      {
        const double eps_next = std::max(settings.eps_hat, eps_done / factor);
        const TrilinosWrappers::MPI::Vector converged_state(solution);
        const std::vector<Tensor3>          converged_dual(dual);
        const bool                          converged_dual_set = dual_set;
        const double                        converged_smoothing = smoothing;
        ++current_stage;
        std::ostringstream name;
        name << prefix << "eps_hat " << eps_next;
        stages.push_back({name.str(), eps_next, 1.});
        smoothing = smoothing_at(eps_next);
        try
          {
            solve_stage(stages.back());
          }
        catch (const NewtonFailure &failure)
          {
            solution  = converged_state;
            dual      = converged_dual;
            dual_set  = converged_dual_set;
            smoothing = converged_smoothing;
            const double smaller = std::sqrt(factor);
            if (smaller < settings.eps_hat_factor_min)
              {
                std::ostringstream msg;
                msg << failure.what() << " The continuation cut its step from the last "
                    << "converged eps_hat = " << eps_done << " to a factor of " << factor
                    << " and would go below Regularisation/Min eps_hat factor = "
                    << settings.eps_hat_factor_min << ".";
                throw NewtonFailure(msg.str());
              }
            pcout << "  -> stage failed; back to the converged eps_hat = " << eps_done
                  << ", step factor " << factor << " -> " << smaller << std::endl;
            factor = smaller;
            continue;
          }
        eps_done = eps_next;
        if (stages.back().newton_iterations <= easy_stage)
          factor = std::min(settings.eps_hat_factor, factor * factor);
      }
  }

  template <int dim>
  void FlowSolver<dim>::Impl::run(const std::function<bool(unsigned int)> &mesh_converged)
  {
    timer.restart();
    scene.make_grid(tria);
    tria.refine_global(settings.global_refinements);
    continuity_scale = scene.reference_viscosity() /
                       Utilities::MPI::min(GridTools::minimal_cell_diameter(tria, mapping), comm);

    // Continuation plan: Stokes start, velocity ramp at the first eps_hat,
    // then eps_hat down to its target.
    // Raised (times 10, at most 3 times) when the first stage fails.
    double eps_first = std::max(settings.eps_hat, settings.eps_hat_start);
    // Nonlocal model: the friction smoothing follows eps,
    // delta = max(target, start sqrt(eps_hat / eps_hat start)), and is at
    // its target in the last eps_hat stage and the adaptive cycles. (A
    // schedule spread evenly over the stages instead made the split-bottom
    // continuation stall when the eps_hat target was lowered.)
    const auto smoothing_at = [&](double eps_hat) {
      if (!nonlocal)
        return 0.;
      const auto &c = nonlocal->coefficients();
      if (eps_hat <= settings.eps_hat * (1. + 1e-9))
        return c.friction_smoothing;
      return std::max(c.friction_smoothing,
                      c.friction_smoothing_start * std::sqrt(eps_hat / eps_first));
    };
    smoothing = smoothing_at(eps_first);

    const unsigned int n_ramp = settings.velocity_stages;
    // Stokes start, velocity ramp at the first eps_hat, eps_hat down to its
    // target; `prefix` names the stages of a repeat on a refined mesh.
    const auto continuation = [&](const std::string &prefix) {
      // A first stage that fails (the nonlocal model at a small Omega: the
      // driving stage at eps_hat start) is retried from a Stokes start at a
      // ten times larger eps_hat, at most 3 times.
      for (unsigned int attempt = 0;; ++attempt)
        try
          {
            current_driving = 1. / n_ramp;
            smoothing       = smoothing_at(eps_first);
            make_constraints(current_driving);
            solution = 0.;
            dual_set = false;
            apply_boundary_values();
            if (nonlocal)
              {
                // Start the fluidity at the reference shear rate: the Stokes stage
                // solves the (nonlinear) fluidity equation in the Stokes flow.
                for (const auto i : owned)
                  if (i >= n_u + n_p)
                    solution(i) = scene.reference_shear_rate();
                solution.compress(VectorOperation::insert);
                ghosted = solution;
              }

            // Nonlocal model: the Stokes flow with g frozen, then g set to the
            // local flowing root of that flow (set_local_fluidity); every later
            // stage is coupled. (One Newton from u = 0 for both, or the fluidity
            // equation solved alone in the Stokes flow, stalled on the deeper
            // cells.)
            stokes_start    = true;
            freeze_fluidity = nonlocal != nullptr;
            ++current_stage;
            stages.push_back({prefix + "stokes start", eps_first, current_driving});
            solve_stage(stages.back());
            if (nonlocal)
              {
                freeze_fluidity = false;
                set_local_fluidity();
              }
            stokes_start = false;

            for (unsigned int k = 1; k <= n_ramp; ++k)
              {
                current_driving = double(k) / n_ramp;
                make_constraints(current_driving);
                apply_boundary_values();
                ++current_stage;
                stages.push_back({prefix + "driving " + std::to_string(k) + "/" +
                                    std::to_string(n_ramp),
                                  eps_first, current_driving});
                solve_stage(stages.back());
              }
            break;
          }
        catch (const NewtonFailure &failure)
          {
            if (attempt == 3)
              throw NewtonFailure(std::string(failure.what()) +
                                  " The first stage failed from eps_hat start up to " +
                                  std::to_string(eps_first) + " as well.");
            eps_first *= 10.;
            pcout << "  -> the first stage failed: from a Stokes start again at eps_hat = "
                  << eps_first << std::endl;
          }
      descend_eps(prefix, eps_first, smoothing_at);
    };

    setup_dofs();
    pcout << "Mesh: " << tria.n_global_active_cells() << " cells, " << dof.n_dofs()
          << " DoFs (" << n_u << " velocity, " << n_p << " pressure) on "
          << Utilities::MPI::n_mpi_processes(comm) << " rank(s); linear solver: "
          << (use_iterative() ? "FGMRES + AMG/Schur block preconditioner" :
                              "direct (" + settings.direct_package + ")")
          << std::endl;
    current_stage = std::numeric_limits<unsigned int>::max(); // the first ++ gives 0
    continuation("");
    ghosted = solution;
    pcout << "Converged in " << stages.size() << " stages, wall time " << timer.wall_time()
          << " s" << std::endl;

    for (unsigned int cycle = 1; cycle <= settings.adaptive_cycles; ++cycle)
      {
        if (mesh_converged && mesh_converged(cycle - 1))
          break;
        refine_mesh();
        // Newton from the interpolated solution. Where the new mesh resolves
        // what the old one could not (the split corner, a thin creeping
        // layer at small eps), that start can lie outside Newton's basin;
        // then the whole continuation is repeated on the new mesh, which is
        // what converged on the first one. (Repeating only the last eps
        // decades from the interpolated field was tried first: for mu(I) at
        // eps_hat = 1e-3 it stalls as well, and so it did from eps_hat = 1e-2
        // for a target of 1e-4 with the continuity rows scaled, and from the
        // state converged at eps_hat = 1e-2 on the old mesh carried along:
        // on the refined split-bottom mesh mu(I), ill-posed at the free
        // surface's large I, needs sqrt(10) steps already below 1e-1. With
        // the velocity-stress Newton, eps_hat 1e-2 -> 1e-4 from the
        // interpolated field converges but costs as much as the whole
        // continuation from a Stokes start, whose early stages are cheap.)
        const std::string prefix = "adaptive cycle " + std::to_string(cycle);
        ++current_stage;
        stages.push_back({prefix, settings.eps_hat, 1.});
        try
          {
            // A start inside the basin converges in a handful of
            // iterations (mu_e: 3-6); give up early on a crawling one:
            // after 4 iterations that have not halved |R|, or after 25.
            // (The nonlocal model's refined meshes need up to ~20 full and
            // damped steps from the interpolated field, 0.3-0.5 s each;
            // the continuation they would otherwise repeat costs ~40 s.)
            solve_stage(stages.back(), std::min(25u, settings.max_newton_iterations), 4);
          }
        catch (const NewtonFailure &failure)
          {
            pcout << "Adaptive cycle " << cycle << ": " << failure.what() << "\n"
                  << "  -> the continuation again, from a Stokes start on the new mesh"
                  << std::endl;
            continuation(prefix + ", ");
          }
        ghosted = solution;
        pcout << "Adaptive cycle " << cycle << ": " << tria.n_global_active_cells() << " cells, "
              << dof.n_dofs() << " DoFs, wall time " << timer.wall_time() << " s" << std::endl;
      }
  }

  template <int dim>
  void FlowSolver<dim>::Impl::refine_mesh()
  {
    // Kelly jump indicator of the velocity gradient (all velocity
    // components), then the solution is carried to the new mesh, where the
    // constraints (hanging nodes, boundary values) are applied again.
    Vector<float> indicator(tria.n_active_cells());
    ComponentMask velocity(n_components, false);
    for (unsigned int c = 0; c < kinematics.n_velocity; ++c)
      velocity.set(c, true);
    KellyErrorEstimator<dim>::estimate(mapping, dof, QGauss<dim - 1>(fe.degree + 1), {}, ghosted,
                                       indicator, velocity, nullptr, numbers::invalid_unsigned_int,
                                       tria.locally_owned_subdomain());
    parallel::distributed::GridRefinement::refine_and_coarsen_fixed_number(
      tria, indicator, settings.refine_fraction, 0.);
    tria.prepare_coarsening_and_refinement();
    parallel::distributed::SolutionTransfer<dim, TrilinosWrappers::MPI::Vector> transfer(dof);
    transfer.prepare_for_coarsening_and_refinement(ghosted);
    tria.execute_coarsening_and_refinement();
    setup_dofs();
    transfer.interpolate(solution);
    constraints.distribute(solution);
    ghosted = solution;
  }

  template <int dim>
  PointFields FlowSolver<dim>::Impl::fields(const Point<dim> &x, const Vector<double> &value,
                                            const std::vector<Tensor<1, dim>> &gradient) const
  {
    const unsigned int n_vel = kinematics.n_velocity;
    PointFields        pf;
    Vector3            u;
    Tensor3            L;
    kinematics.velocity_and_gradient(value, gradient, x, u, L);
    const Tensor3 D = sym(L);
    const double  s = 2. * scalar_product(D, D);
    for (unsigned int i = 0; i < 3; ++i)
      {
        pf.u[i] = u[i];
        for (unsigned int j = 0; j < 3; ++j)
          pf.L[i][j] = L[i][j];
      }
    pf.p_solution     = value[n_vel];
    for (unsigned int j = 0; j < dim; ++j)
      pf.grad_p[j] = gradient[n_vel][j];
    const double p_rh = scene.has_prescribed_pressure() ? scene.prescribed_pressure(x) : pf.p_solution;
    const auto   rv   = regularised_viscosity(rheology, regularisation, s, p_rh);
    pf.p              = rv.p;
    pf.gdot           = std::sqrt(s);
    pf.eta            = rv.eta;
    if (nonlocal)
      {
        // eta = p / g_e: the same values the assembler uses.
        const auto nl = nonlocal->evaluate(floored_gdot(regularisation, s), rv.p,
                                           value[g_component], g_min, smoothing,
                                           regularisation.eps_hat);
        pf.eta        = nl.eta;
        pf.g          = value[g_component];
        pf.g_loc      = nl.g_loc;
      }
    pf.mu             = pf.eta * rv.gdot / rv.p;
    if (friction_law)
      {
        pf.I = friction_law->inertial_number(rv.gdot, rv.p);
        // Barker's criterion is for local mu(I) laws; NaN for the nonlocal one.
        pf.barker = nonlocal ? std::numeric_limits<double>::quiet_NaN() :
                               barker_indicator(*friction_law, pf.I, rv.p);
      }
    else
      pf.I = pf.barker = std::numeric_limits<double>::quiet_NaN();
    return pf;
  }

  namespace
  {
    template <int dim>
    class FieldPostprocessor : public DataPostprocessor<dim>
    {
    public:
      using Evaluate = std::function<PointFields(const Point<dim> &, const Vector<double> &,
                                                 const std::vector<Tensor<1, dim>> &)>;
      /// angular_velocity != 0: also omega = u_theta / (r Omega), the
      /// normalised angular velocity of the rotating cells (docs/physics.md 1).
      FieldPostprocessor(Evaluate f, bool with_g_loc, Formulation formulation,
                         double angular_velocity)
        : evaluate(std::move(f))
        , with_g_loc(with_g_loc)
        , formulation(formulation)
        , angular_velocity(angular_velocity)
      {}

      void evaluate_vector_field(const DataPostprocessorInputs::Vector<dim> &in,
                                 std::vector<Vector<double>> &out) const override
      {
        for (unsigned int q = 0; q < in.solution_values.size(); ++q)
          {
            const PointFields pf =
              evaluate(in.evaluation_points[q], in.solution_values[q], in.solution_gradients[q]);
            out[q][0] = pf.gdot;
            out[q][1] = pf.eta;
            out[q][2] = pf.mu;
            out[q][3] = pf.I;
            out[q][4] = std::isnan(pf.barker) ? pf.barker : pf.barker < 0. ? 1. : 0.;
            unsigned int k = 5;
            if (with_g_loc)
              out[q][k++] = pf.g_loc;
            if (angular_velocity != 0.)
              out[q][k++] = omega(in.evaluation_points[q], pf);
          }
      }
      std::vector<std::string> get_names() const override
      {
        std::vector<std::string> names = {"gdot", "eta", "mu", "I", "well_posed"};
        if (with_g_loc)
          names.push_back("g_loc");
        if (angular_velocity != 0.)
          names.push_back("omega");
        return names;
      }
      UpdateFlags get_needed_update_flags() const override
      {
        return update_values | update_gradients | update_quadrature_points;
      }

    private:
      /// u_theta / (r Omega): (r, z, theta) components, or about the z
      /// (3D) / out-of-plane (2D) axis through the origin in Cartesian.
      double omega(const Point<dim> &x, const PointFields &pf) const
      {
        if (formulation == Formulation::axisymmetric)
          return pf.u[2] / (x[0] * angular_velocity);
        const double r2 = x[0] * x[0] + x[1] * x[1];
        return (x[0] * pf.u[1] - x[1] * pf.u[0]) / (r2 * angular_velocity);
      }

      Evaluate    evaluate;
      bool        with_g_loc;
      Formulation formulation;
      double      angular_velocity;
    };
  } // namespace

  template <int dim>
  FlowSolver<dim>::FlowSolver(const FlowScene<dim> &scene, const Rheology &rheology,
                              const FlowSettings &settings, MPI_Comm comm)
    : impl(std::make_unique<Impl>(scene, rheology, settings, comm))
  {}

  template <int dim>
  FlowSolver<dim>::~FlowSolver() = default;

  template <int dim>
  void FlowSolver<dim>::run(const std::function<bool(unsigned int)> &mesh_converged)
  {
    // The Newton history is written also when Newton fails, and nothing
    // else is touched then: earlier results in the folder stay intact.
    const std::string dir = impl->settings.output_directory;
    if (Utilities::MPI::this_mpi_process(impl->comm) == 0)
      std::filesystem::create_directories(dir);
    try
      {
        impl->run(mesh_converged);
      }
    catch (...)
      {
        write_newton_history(dir + "/newton_history.csv");
        throw;
      }
    write_newton_history(dir + "/newton_history.csv");
    // The viscosity contrast is what the linear solver has to bridge (a
    // creeping plug under mu(I) spans ~1/eps_hat): printed so that a run's
    // iteration counts can be read against it (benchmarks/solver).
    double eta_lo = std::numeric_limits<double>::infinity(), eta_hi = 0.;
    for_each_quadrature_point(impl->fe.degree + 1,
                              [&](const Point<dim> &, double, const PointFields &pf) {
                                eta_lo = std::min(eta_lo, pf.eta);
                                eta_hi = std::max(eta_hi, pf.eta);
                              });
    eta_lo = Utilities::MPI::min(eta_lo, impl->comm);
    eta_hi = Utilities::MPI::max(eta_hi, impl->comm);
    impl->pcout << "Viscosity at the quadrature points: " << eta_lo << " to " << eta_hi
                << " Pa s (contrast " << eta_hi / eta_lo << ")" << std::endl;
    if (impl->settings.write_vtu)
      write_vtu(dir);
    recover_fields();
  }

  template <int dim>
  unsigned int FlowSolver<dim>::n_velocity_components() const
  {
    return impl->kinematics.n_velocity;
  }

  template <int dim>
  std::size_t FlowSolver<dim>::n_dofs() const
  {
    return impl->dof.n_dofs();
  }

  template <int dim>
  std::size_t FlowSolver<dim>::n_cells() const
  {
    return impl->tria.n_global_active_cells();
  }

  template <int dim>
  double FlowSolver<dim>::min_cell_diameter() const
  {
    return GridTools::minimal_cell_diameter(impl->tria, impl->mapping);
  }

  template <int dim>
  const std::vector<StageRecord> &FlowSolver<dim>::stages() const
  {
    return impl->stages;
  }

  template <int dim>
  const std::vector<NewtonRecord> &FlowSolver<dim>::newton_history() const
  {
    return impl->history;
  }

  template <int dim>
  double FlowSolver<dim>::total_wall_time() const
  {
    return impl->timer.wall_time();
  }

  template <int dim>
  MPI_Comm FlowSolver<dim>::communicator() const
  {
    return impl->comm;
  }

  template <int dim>
  bool FlowSolver<dim>::Impl::may_own(const Point<dim> &x) const
  {
    if (Utilities::MPI::n_mpi_processes(comm) == 1)
      return true;
    const std::pair<types::global_dof_index, unsigned int> mesh{dof.n_dofs(),
                                                                tria.n_active_cells()};
    if (boxes_for != mesh)
      {
        // Level-1 boxes of the owned cells, widened by a quarter of the
        // largest owned cell: curved (Q2-mapped) cells bulge beyond their
        // vertices' box, and a wider box only costs a search.
        owned_boxes = GridTools::compute_mesh_predicate_bounding_box(
          tria, IteratorFilters::LocallyOwnedCell(), 1, true, 8);
        double largest = 0.;
        for (const auto &cell : tria.active_cell_iterators())
          if (cell->is_locally_owned())
            largest = std::max(largest, cell->diameter());
        for (auto &box : owned_boxes)
          box.extend(0.25 * largest);
        boxes_for = mesh;
      }
    for (const auto &box : owned_boxes)
      if (box.point_inside(x))
        return true;
    return false;
  }

  template <int dim>
  std::vector<PointFields> FlowSolver<dim>::evaluate(const std::vector<Point<dim>> &points) const
  {
    // Each point is evaluated by the lowest rank that owns a cell around
    // it, then shared: the points must be the same on every rank.
    const Impl        &m    = *impl;
    const unsigned int rank = Utilities::MPI::this_mpi_process(m.comm);
    const unsigned int nc   = m.n_components;
    const GridTools::Cache<dim> &cache = m.cache;
    std::vector<std::pair<typename Triangulation<dim>::active_cell_iterator, Point<dim>>> hits(
      points.size());
    std::vector<unsigned int> owner(points.size(), numbers::invalid_unsigned_int);
    for (std::size_t k = 0; k < points.size(); ++k)
      {
        // The hint (last cell found) makes a path of nearby points cheap; on
        // a miss or a cell this rank does not own, the search is repeated
        // without it (in parallel the hinted search may stop at a ghost or
        // artificial cell).
        if (!m.may_own(points[k]))
          continue;
        std::pair<typename Triangulation<dim>::active_cell_iterator, Point<dim>> hit;
        if (m.hint.state() == IteratorState::valid)
          {
            hit = GridTools::find_active_cell_around_point(cache, points[k], m.hint);
            if (hit.first.state() != IteratorState::valid || !hit.first->is_locally_owned())
              hit = GridTools::find_active_cell_around_point(cache, points[k]);
          }
        else
          hit = GridTools::find_active_cell_around_point(cache, points[k]);
        if (hit.first.state() == IteratorState::valid && hit.first->is_locally_owned())
          {
            hits[k]  = hit;
            owner[k] = rank;
            m.hint   = hit.first;
          }
      }
    MPI_Allreduce(MPI_IN_PLACE, owner.data(), int(owner.size()), MPI_UNSIGNED, MPI_MIN, m.comm);

    constexpr unsigned int  n_doubles = 3 + 9 + 7 + 3 + 8 + 2;
    std::vector<double>     packed(points.size() * n_doubles, 0.);
    Vector<double>          value(nc);
    std::vector<Tensor<1, dim>> gradient(nc);
    for (std::size_t k = 0; k < points.size(); ++k)
      {
        if (owner[k] == numbers::invalid_unsigned_int)
          throw std::invalid_argument("evaluation point outside the mesh");
        if (owner[k] != rank)
          continue;
        const typename DoFHandler<dim>::active_cell_iterator cell(&m.tria, hits[k].first->level(),
                                                                  hits[k].first->index(), &m.dof);
        FEValues<dim> fev(m.mapping, m.fe, Quadrature<dim>(hits[k].second),
                          update_values | update_gradients);
        fev.reinit(cell);
        std::vector<Vector<double>>              v(1, Vector<double>(nc));
        std::vector<std::vector<Tensor<1, dim>>> g(1, std::vector<Tensor<1, dim>>(nc));
        fev.get_function_values(m.ghosted, v);
        fev.get_function_gradients(m.ghosted, g);
        const PointFields pf = m.fields(points[k], v[0], g[0]);
        double *out = &packed[k * n_doubles];
        for (unsigned int i = 0; i < 3; ++i)
          {
            out[i] = pf.u[i];
            for (unsigned int j = 0; j < 3; ++j)
              out[3 + 3 * i + j] = pf.L[i][j];
          }
        const double scalars[7] = {pf.p_solution, pf.p, pf.gdot, pf.eta, pf.mu, pf.I, pf.barker};
        std::copy(scalars, scalars + 7, out + 12);
        std::copy(pf.grad_p.begin(), pf.grad_p.end(), out + 19);
        double rec[8];
        std::fill(rec, rec + 8, std::numeric_limits<double>::quiet_NaN());
        if (m.recovered)
          {
            const typename DoFHandler<dim>::active_cell_iterator scell(
              &m.tria, hits[k].first->level(), hits[k].first->index(), &m.dof_scalar);
            FEValues<dim> sfev(m.mapping, m.fe_scalar, Quadrature<dim>(hits[k].second),
                               update_values | update_gradients);
            sfev.reinit(scell);
            std::vector<double>         q(1);
            const TrilinosWrappers::MPI::Vector *fields_[2] = {&m.recovered_log_eta,
                                                               &m.recovered_log_gdot};
            const std::array<TrilinosWrappers::MPI::Vector, dim> *grads_[2] = {
              &m.recovered_grad_log_eta, &m.recovered_grad_log_gdot};
            for (unsigned int f = 0; f < 2; ++f)
              {
                sfev.get_function_values(*fields_[f], q);
                const double value_ = std::exp(q[0]);
                rec[4 * f] = value_;
                for (unsigned int j = 0; j < 3; ++j)
                  {
                    rec[4 * f + 1 + j] = 0.;
                    if (j < dim)
                      {
                        sfev.get_function_values((*grads_[f])[j], q);
                        rec[4 * f + 1 + j] = value_ * q[0];
                      }
                  }
              }
          }
        std::copy(rec, rec + 8, out + 22);
        out[30] = pf.g;
        out[31] = pf.g_loc;
      }
    MPI_Allreduce(MPI_IN_PLACE, packed.data(), int(packed.size()), MPI_DOUBLE, MPI_SUM, m.comm);
    std::vector<PointFields> result(points.size());
    for (std::size_t k = 0; k < points.size(); ++k)
      {
        const double *in = &packed[k * n_doubles];
        PointFields  &pf = result[k];
        for (unsigned int i = 0; i < 3; ++i)
          {
            pf.u[i] = in[i];
            for (unsigned int j = 0; j < 3; ++j)
              pf.L[i][j] = in[3 + 3 * i + j];
          }
        pf.p_solution = in[12];
        pf.p          = in[13];
        pf.gdot       = in[14];
        pf.eta        = in[15];
        pf.mu         = in[16];
        pf.I          = in[17];
        pf.barker     = in[18];
        for (unsigned int j = 0; j < 3; ++j)
          {
            pf.grad_p[j]    = in[19 + j];
            pf.grad_eta[j]  = in[23 + j];
            pf.grad_gdot[j] = in[27 + j];
          }
        pf.eta_recovered  = in[22];
        pf.gdot_recovered = in[26];
        pf.g              = in[30];
        pf.g_loc          = in[31];
      }
    return result;
  }

  template <int dim>
  void FlowSolver<dim>::Impl::recover_fields()
  {
    // M q = b with M the (r-weighted) Q2 mass matrix and b_i = int f phi_i,
    // f = log(eta) or log(|gdot|_reg) at the quadrature points; CG with
    // Jacobi (the diagonal absorbs the local cell size: the condition
    // number stays O(1) on the locally refined mesh).
    dof_scalar.distribute_dofs(fe_scalar);
    const IndexSet s_owned = dof_scalar.locally_owned_dofs();
    IndexSet       s_relevant;
    DoFTools::extract_locally_relevant_dofs(dof_scalar, s_relevant);
    AffineConstraints<double> hanging;
    hanging.reinit(s_relevant);
    DoFTools::make_hanging_node_constraints(dof_scalar, hanging);
    hanging.close();
    DynamicSparsityPattern dsp(s_relevant);
    DoFTools::make_sparsity_pattern(dof_scalar, dsp, hanging, false);
    SparsityTools::distribute_sparsity_pattern(dsp, s_owned, comm, s_relevant);
    TrilinosWrappers::SparseMatrix mass;
    mass.reinit(s_owned, s_owned, dsp, comm);
    TrilinosWrappers::MPI::Vector b_eta(s_owned, comm), b_gdot(s_owned, comm);

    const unsigned int nc = n_components;
    const QGauss<dim>  quadrature(fe_scalar.degree + 2);
    FEValues<dim>      fev(mapping, fe, quadrature,
                      update_values | update_gradients | update_quadrature_points |
                        update_JxW_values);
    FEValues<dim>      sfev(mapping, fe_scalar, quadrature, update_values);
    const unsigned int n_q = quadrature.size(), n_s = fe_scalar.n_dofs_per_cell();
    std::vector<Vector<double>>              values(n_q, Vector<double>(nc));
    std::vector<std::vector<Tensor<1, dim>>> grads(n_q, std::vector<Tensor<1, dim>>(nc));
    FullMatrix<double>                       cell_mass(n_s, n_s);
    Vector<double>                           cell_eta(n_s), cell_gdot(n_s);
    std::vector<types::global_dof_index>     indices(n_s);
    for (const auto &cell : dof.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fev.reinit(cell);
          const typename DoFHandler<dim>::active_cell_iterator scell(&tria, cell->level(),
                                                                     cell->index(), &dof_scalar);
          sfev.reinit(scell);
          fev.get_function_values(ghosted, values);
          fev.get_function_gradients(ghosted, grads);
          cell_mass = 0.;
          cell_eta  = 0.;
          cell_gdot = 0.;
          for (unsigned int q = 0; q < n_q; ++q)
            {
              const Point<dim> &x   = fev.quadrature_point(q);
              const PointFields pf  = fields(x, values[q], grads[q]);
              const double      gdr = pf.mu * pf.p / pf.eta; // |gdot|_reg
              const double      le = std::log(pf.eta), lg = std::log(gdr);
              const double      w  = fev.JxW(q) * kinematics.weight(x);
              for (unsigned int i = 0; i < n_s; ++i)
                {
                  const double phi_i = sfev.shape_value(i, q);
                  for (unsigned int j = 0; j < n_s; ++j)
                    cell_mass(i, j) += phi_i * sfev.shape_value(j, q) * w;
                  cell_eta(i) += phi_i * le * w;
                  cell_gdot(i) += phi_i * lg * w;
                }
            }
          scell->get_dof_indices(indices);
          hanging.distribute_local_to_global(cell_mass, cell_eta, indices, mass, b_eta);
          hanging.distribute_local_to_global(cell_gdot, indices, b_gdot);
        }
    mass.compress(VectorOperation::add);
    b_eta.compress(VectorOperation::add);
    b_gdot.compress(VectorOperation::add);

    TrilinosWrappers::PreconditionJacobi jacobi;
    jacobi.initialize(mass);
    const std::pair<TrilinosWrappers::MPI::Vector *, TrilinosWrappers::MPI::Vector *> fields_[2] = {
      {&b_eta, &recovered_log_eta}, {&b_gdot, &recovered_log_gdot}};
    for (const auto &f : fields_)
      {
        TrilinosWrappers::MPI::Vector x(s_owned, comm);
        SolverControl control(5000, 1e-13 * f.first->l2_norm());
        SolverCG<TrilinosWrappers::MPI::Vector> cg(control);
        cg.solve(mass, x, *f.first, jacobi);
        hanging.distribute(x);
        f.second->reinit(s_owned, s_relevant, comm);
        *f.second = x;
      }

    // The gradient of a continuous Q2 field jumps across cell faces, and a
    // force built on it (the lift along grad eta) then jumps too: an
    // adaptive integrator halves its step at such a face without end, and
    // a path whose force changes sign there sticks to the face. Each
    // component of grad q is therefore projected onto the same continuous
    // space, with the same mass matrix: M d_j = int (dq/dx_j) phi.
    FEValues<dim> gfev(mapping, fe_scalar, quadrature, update_values | update_gradients |
                                                          update_quadrature_points |
                                                          update_JxW_values);
    std::vector<Tensor<1, dim>> dq_eta(n_q), dq_gdot(n_q);
    std::array<TrilinosWrappers::MPI::Vector, dim> bg_eta, bg_gdot;
    for (unsigned int j = 0; j < dim; ++j)
      {
        bg_eta[j].reinit(s_owned, comm);
        bg_gdot[j].reinit(s_owned, comm);
      }
    std::array<Vector<double>, dim> cell_g_eta, cell_g_gdot;
    for (unsigned int j = 0; j < dim; ++j)
      {
        cell_g_eta[j].reinit(n_s);
        cell_g_gdot[j].reinit(n_s);
      }
    for (const auto &scell : dof_scalar.active_cell_iterators())
      if (scell->is_locally_owned())
        {
          gfev.reinit(scell);
          gfev.get_function_gradients(recovered_log_eta, dq_eta);
          gfev.get_function_gradients(recovered_log_gdot, dq_gdot);
          for (unsigned int j = 0; j < dim; ++j)
            {
              cell_g_eta[j]  = 0.;
              cell_g_gdot[j] = 0.;
            }
          for (unsigned int q = 0; q < n_q; ++q)
            {
              const double w = gfev.JxW(q) * kinematics.weight(gfev.quadrature_point(q));
              for (unsigned int i = 0; i < n_s; ++i)
                {
                  const double phi_w = gfev.shape_value(i, q) * w;
                  for (unsigned int j = 0; j < dim; ++j)
                    {
                      cell_g_eta[j](i) += phi_w * dq_eta[q][j];
                      cell_g_gdot[j](i) += phi_w * dq_gdot[q][j];
                    }
                }
            }
          scell->get_dof_indices(indices);
          for (unsigned int j = 0; j < dim; ++j)
            {
              hanging.distribute_local_to_global(cell_g_eta[j], indices, bg_eta[j]);
              hanging.distribute_local_to_global(cell_g_gdot[j], indices, bg_gdot[j]);
            }
        }
    for (unsigned int j = 0; j < dim; ++j)
      {
        const std::pair<TrilinosWrappers::MPI::Vector *, TrilinosWrappers::MPI::Vector *> g_[2] = {
          {&bg_eta[j], &recovered_grad_log_eta[j]}, {&bg_gdot[j], &recovered_grad_log_gdot[j]}};
        for (const auto &f : g_)
          {
            f.first->compress(VectorOperation::add);
            TrilinosWrappers::MPI::Vector x(s_owned, comm);
            const double norm_b = f.first->l2_norm();
            if (norm_b > 0.)
              {
                SolverControl control(5000, 1e-13 * norm_b);
                SolverCG<TrilinosWrappers::MPI::Vector> cg(control);
                cg.solve(mass, x, *f.first, jacobi);
              }
            hanging.distribute(x);
            f.second->reinit(s_owned, s_relevant, comm);
            *f.second = x;
          }
      }
    recovered = true;
  }

  template <int dim>
  void FlowSolver<dim>::recover_fields()
  {
    impl->recover_fields();
  }

  template <int dim>
  bool FlowSolver<dim>::has_recovered_fields() const
  {
    return impl->recovered;
  }

  template <int dim>
  void FlowSolver<dim>::for_each_quadrature_point(
    unsigned int n_points_1d,
    const std::function<void(const Point<dim> &, double, const PointFields &)> &f) const
  {
    const Impl        &m = *impl;
    const unsigned int nc = m.n_components;
    const QGauss<dim>  quadrature(n_points_1d);
    FEValues<dim>      fev(m.mapping, m.fe, quadrature,
                      update_values | update_gradients | update_quadrature_points |
                        update_JxW_values);
    std::vector<Vector<double>> values(quadrature.size(), Vector<double>(nc));
    std::vector<std::vector<Tensor<1, dim>>> grads(quadrature.size(),
                                                   std::vector<Tensor<1, dim>>(nc));
    for (const auto &cell : m.dof.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          fev.reinit(cell);
          fev.get_function_values(m.ghosted, values);
          fev.get_function_gradients(m.ghosted, grads);
          for (unsigned int q = 0; q < quadrature.size(); ++q)
            {
              const Point<dim> &x = fev.quadrature_point(q);
              f(x, fev.JxW(q) * m.kinematics.weight(x), m.fields(x, values[q], grads[q]));
            }
        }
  }

  template <int dim>
  void FlowSolver<dim>::write_vtu(const std::string &directory) const
  {
    const Impl        &m     = *impl;
    const unsigned int n_vel = m.kinematics.n_velocity;
    std::vector<std::string> names;
    std::vector<DataComponentInterpretation::DataComponentInterpretation> kinds;
    for (unsigned int c = 0; c < dim; ++c)
      {
        names.push_back("u");
        kinds.push_back(DataComponentInterpretation::component_is_part_of_vector);
      }
    if (n_vel > dim)
      {
        names.push_back("u_theta");
        kinds.push_back(DataComponentInterpretation::component_is_scalar);
      }
    names.push_back("p");
    kinds.push_back(DataComponentInterpretation::component_is_scalar);
    if (m.nonlocal)
      {
        names.push_back("g"); // the granular fluidity [1/s]
        kinds.push_back(DataComponentInterpretation::component_is_scalar);
      }

    const FieldPostprocessor<dim> derived(
      [&m](const Point<dim> &x, const Vector<double> &v, const std::vector<Tensor<1, dim>> &g) {
        return m.fields(x, v, g);
      },
      m.nonlocal != nullptr, m.scene.formulation(), m.scene.angular_velocity());
    // deal.II 9.4's DataOut hangs on more than one rank with the solver's
    // block-wise numbering (its ghost set-up, ComputeIndexOwner, on
    // non-contiguous owned sets). The output therefore goes through a DoF
    // handler with the natural, per-rank contiguous numbering: same
    // element, values copied cell by cell.
    DoFHandler<dim> output_dof(m.tria);
    output_dof.distribute_dofs(m.fe);
    IndexSet output_relevant;
    DoFTools::extract_locally_relevant_dofs(output_dof, output_relevant);
    TrilinosWrappers::MPI::Vector owned_values(output_dof.locally_owned_dofs(), m.comm);
    std::vector<types::global_dof_index> from(m.fe.n_dofs_per_cell()), to(m.fe.n_dofs_per_cell());
    for (const auto &cell : output_dof.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          cell->get_dof_indices(to);
          typename DoFHandler<dim>::active_cell_iterator(&m.tria, cell->level(), cell->index(),
                                                         &m.dof)
            ->get_dof_indices(from);
          for (unsigned int i = 0; i < to.size(); ++i)
            if (owned_values.in_local_range(to[i]))
              owned_values(to[i]) = m.ghosted(from[i]);
        }
    owned_values.compress(VectorOperation::insert);
    TrilinosWrappers::MPI::Vector values(output_dof.locally_owned_dofs(), output_relevant, m.comm);
    values = owned_values;

    DataOut<dim> out;
    out.attach_dof_handler(output_dof);
    out.add_data_vector(values, names, DataOut<dim>::type_dof_data, kinds);
    out.add_data_vector(values, derived);
    Vector<float> subdomain(m.tria.n_active_cells());
    for (const auto &cell : m.tria.active_cell_iterators())
      if (cell->is_locally_owned())
        subdomain(cell->active_cell_index()) = m.tria.locally_owned_subdomain();
    out.add_data_vector(subdomain, "subdomain");
    out.build_patches(m.mapping, 2, DataOut<dim>::curved_inner_cells);
    std::filesystem::create_directories(directory);
    out.write_vtu_with_pvtu_record(directory + "/", "solution", 0, m.comm, 1, 0);
  }

  template <int dim>
  std::array<double, 3> FlowSolver<dim>::jacobian_check(double step, unsigned int seed)
  {
    Impl &m = *impl;
    const types::global_dof_index starts[4] = {0, m.n_u, m.n_u + m.n_p, m.n_u + m.n_p + m.n_g};
    const auto block_of = [&](types::global_dof_index i) {
      return i < starts[1] ? 0u : i < starts[2] ? 1u : 2u;
    };
    // Per-block scale: the largest entry of the solution in that block.
    double scale[3] = {0., 0., 0.};
    for (const auto i : m.owned)
      scale[block_of(i)] = std::max(scale[block_of(i)], std::abs(m.solution(i)));
    Utilities::MPI::max(ArrayView<const double>(scale, 3), m.comm, ArrayView<double>(scale, 3));
    TrilinosWrappers::MPI::Vector direction(m.owned, m.comm);
    std::uint64_t                 state = 0x9E3779B97F4A7C15ull * (seed + 1);
    for (const auto i : m.owned)
      {
        // xorshift: the same direction whatever the platform.
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        const double uniform = double(state >> 11) / double(1ull << 53);
        // Relative to each entry (g spans decades: a block-wide scale would
        // push the small fluidities through zero), plus 1e-8 of the block.
        const double b = scale[block_of(i)] > 0. ? scale[block_of(i)] : 1.;
        direction(i)   = (2. * uniform - 1.) * (std::abs(m.solution(i)) + 1e-8 * b);
      }
    direction.compress(VectorOperation::insert);
    m.update_constraints.distribute(direction);

    const TrilinosWrappers::MPI::Vector x(m.solution);
    m.assemble(assemble_jacobian, x);
    TrilinosWrappers::MPI::Vector jv(m.owned, m.comm), plus(x), minus(x), fd(m.owned, m.comm);
    m.jacobian.vmult(jv, direction);
    plus.add(step, direction);
    minus.add(-step, direction);
    m.assemble(assemble_residual, plus);
    fd = m.residual;
    m.assemble(assemble_residual, minus);
    fd.add(-1., m.residual);
    fd *= 1. / (2. * step);
    m.assemble(assemble_residual, x); // restore residual and ghosted
    double sums[6] = {0., 0., 0., 0., 0., 0.};
    for (const auto i : m.owned)
      if (!m.update_constraints.is_constrained(i))
        {
          const unsigned int b = block_of(i);
          sums[b] += std::pow(jv(i) - fd(i), 2);
          sums[3 + b] += fd(i) * fd(i);
        }
    Utilities::MPI::sum(ArrayView<const double>(sums, 6), m.comm, ArrayView<double>(sums, 6));
    std::array<double, 3> errors;
    for (unsigned int b = 0; b < 3; ++b)
      errors[b] = sums[3 + b] > 0. ? std::sqrt(sums[b] / sums[3 + b]) :
                                     std::numeric_limits<double>::quiet_NaN();
    return errors;
  }

  template <int dim>
  void FlowSolver<dim>::write_newton_history(const std::string &file) const
  {
    if (Utilities::MPI::this_mpi_process(impl->comm) != 0)
      return;
    std::ofstream out(file);
    out << "stage,stage_name,eps_hat,iteration,residual,step_length,linear_iterations,wall_time_s\n";
    out << std::setprecision(10);
    for (const auto &h : impl->history)
      {
        const auto &s = impl->stages[h.stage];
        out << h.stage << ",\"" << s.name << "\"," << s.eps_hat << ',' << h.iteration << ','
            << h.residual << ',' << h.step_length << ',' << h.linear_iterations << ','
            << h.wall_time << '\n';
      }
  }

  // flow_solver_3d.cc includes this file with GRANFLOW_FLOW_SOLVER_DIM = 3,
  // so the two instantiations compile in parallel.
#ifndef GRANFLOW_FLOW_SOLVER_DIM
#  define GRANFLOW_FLOW_SOLVER_DIM 2
#endif
  template class FlowSolver<GRANFLOW_FLOW_SOLVER_DIM>;
} // namespace granflow

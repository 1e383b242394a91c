#include "flow_settings.h"

#include <deal.II/base/parameter_handler.h>

#include <iomanip>
#include <sstream>

namespace granflow
{
  using dealii::Patterns::Anything;
  using dealii::Patterns::Bool;
  using dealii::Patterns::Double;
  using dealii::Patterns::Integer;
  using dealii::Patterns::Selection;

  namespace
  {
    /// A declared default as ParameterHandler text (shortest exact form).
    template <typename T>
    std::string text(T value)
    {
      std::ostringstream out;
      out << std::setprecision(12) << value;
      return out.str();
    }

    std::string linear_solver_name(LinearSolverType t)
    {
      return t == LinearSolverType::direct    ? "direct" :
             t == LinearSolverType::iterative ? "iterative" :
                                                "automatic";
    }
  } // namespace

  void declare_flow_settings(dealii::ParameterHandler &prm, const FlowSettings &d)
  {
    prm.enter_subsection("Regularisation");
    prm.declare_entry("eps_hat", text(d.eps_hat), Double(0.),
                      "Shear-rate regularisation |gdot|_reg = sqrt(|gdot|^2 + "
                      "eps^2), eps = eps_hat * the scene's reference shear rate (couette, "
                      "split_bottom: |Omega|; chute and a split-bottom cell at rest: sqrt(g/d)). "
                      "0 switches it off (mu_e, mu_f) [-]");
    prm.declare_entry("eps_hat start", text(d.eps_hat_start), Double(0.),
                      "Continuation starts at this eps_hat (or at eps_hat if "
                      "smaller) and divides by 'eps_hat factor' per stage; a first stage "
                      "that fails is retried from a ten times larger value, at most 3 "
                      "times [-]");
    prm.declare_entry("eps_hat factor", text(d.eps_hat_factor), Double(1.0000001),
                      "eps_hat is divided by this (> 1) from one continuation stage to the "
                      "next, down to eps_hat [-]");
    prm.declare_entry("Min eps_hat factor", text(d.eps_hat_factor_min), Double(1.0000001),
                      "Continuation step control: a stage whose Newton fails is retried from "
                      "the last converged eps_hat with the square root of the step factor, "
                      "which grows back (squared, up to eps_hat factor) after a stage that "
                      "converges in at most 5 Newton iterations; the run stops with a "
                      "message only when the factor would fall below this floor [-]");
    prm.declare_entry("gdot floor", text(d.gdot_floor_relative), Double(0.),
                      "Absolute floor on |gdot|_reg, relative to the reference "
                      "shear rate: keeps eta finite where eps = 0 and gdot = 0 [-]");
    prm.declare_entry("Pressure floor", text(d.pressure_floor), Double(0.),
                      "p_eps of p_reg = max(p, 0) + p_eps, the pressure the rheology sees "
                      "(Eq. 6.30) [Pa]");
    prm.leave_subsection();

    prm.enter_subsection("Solver");
    prm.declare_entry("Global refinements", text(d.global_refinements), Integer(0, 12),
                      "Uniform refinements of the scene's coarse mesh before the continuation "
                      "(each halves the cell size)");
    prm.declare_entry("Adaptive cycles", text(d.adaptive_cycles), Integer(0, 20),
                      "After the continuation: at most this many cycles of Kelly-"
                      "indicator refinement (on the velocity) and Newton on the new "
                      "mesh; the scene stops earlier when its quantities of interest "
                      "change by less than its tolerance.");
    prm.declare_entry("Refine fraction", text(d.refine_fraction), Double(0., 1.),
                      "Fraction of the cells refined per adaptive cycle (largest Kelly "
                      "indicator first), in [0, 1] [-]");
    prm.enter_subsection("Newton");
    prm.declare_entry("Max iterations", text(d.max_newton_iterations), Integer(1),
                      "Newton iterations per continuation stage at most");
    prm.declare_entry("Tolerance", text(d.newton_tolerance), Double(0.),
                      "Stop when |R| < Tolerance * |R| of the first stage's "
                      "start (relative) [-]");
    prm.declare_entry("Stage tolerance", text(d.stage_tolerance), Double(0., 1.),
                      "A continuation stage before the target (eps_hat above its target, or "
                      "a driving ramp below 1) stops when its |R| has fallen by this factor "
                      "(or below Tolerance); the last stage and the adaptive cycles converge "
                      "to Tolerance [-]");
    prm.declare_entry("Jacobian", jacobian_name(d.jacobian), Selection("stress|exact|zeroed"),
                      "exact: consistent Jacobian with d eta/d|gdot| and "
                      "d eta/dp, SPD-safeguarded. stress: the same terms with the stress "
                      "direction D/|gdot|_reg as a dual variable updated by its own Newton "
                      "step (velocity-stress Newton, Rudi, Shih & Stadler 2020): same "
                      "solution, far fewer line-search cuts where the flow nearly stops; "
                      "the nonlocal model uses exact. zeroed: both derivatives "
                      "dropped, as in the dissertation's solver.");
    prm.declare_entry("SPD safety factor", text(d.spd_safety), Double(0., 1.),
                      "Jacobian = exact: where a law makes the rank-one d eta/d|gdot| term "
                      "indefinite (ratio -2 s deta_ds / eta > 1), it is scaled by this / ratio "
                      "so that the velocity block stays SPD (Fraters et al. 2019) [-]");
    prm.declare_entry("Line search", d.line_search ? "true" : "false", Bool(),
                      "Armijo backtracking on |R|: halve the Newton step until |R| falls by "
                      "the Armijo factor");
    prm.declare_entry("Max backtracks", text(d.max_backtracks), Integer(0),
                      "Step halvings of the line search at most");
    prm.leave_subsection();
    prm.enter_subsection("Continuation");
    prm.declare_entry("Velocity stages", text(d.velocity_stages), Integer(1),
                      "Ramp the driving velocity in this many equal steps at "
                      "the starting eps_hat.");
    prm.leave_subsection();
    prm.enter_subsection("Linear solver");
    prm.declare_entry("Type", linear_solver_name(d.linear_solver), Selection("direct|iterative|automatic"),
                      "direct: Trilinos Amesos (Direct solver package), any number of ranks; "
                      "iterative: FGMRES with a block-triangular preconditioner (AMG on the "
                      "velocity, 1/eta pressure mass matrix); automatic: direct up to Direct "
                      "solver max dofs, iterative above");
    prm.declare_entry("Direct solver max dofs", text(d.direct_max_dofs), Integer(1),
                      "Type = automatic: the largest number of degrees of freedom solved "
                      "directly");
    prm.declare_entry("Direct solver package", d.direct_package,
                      Selection("Amesos_Mumps|Amesos_Klu"),
                      "Trilinos Amesos package of the direct solver. MUMPS (multifrontal) "
                      "scales far better with mesh size than KLU on these matrices "
                      "(Couette, 13k DoFs: 0.3 s against ~9 s per factorisation).");
    prm.declare_entry("Max tolerance", text(d.linear_tolerance_max), Double(0., 1.),
                      "Cap of the Eisenstat-Walker relative tolerance of the "
                      "iterative solver [-]");
    prm.declare_entry("Max iterations", text(d.max_linear_iterations), Integer(1),
                      "FGMRES iterations per linear solve at most (iterative solver)");
    prm.declare_entry("Krylov vectors", text(d.krylov_vectors), Integer(2),
                      "FGMRES restart length: Krylov vectors kept (iterative solver)");
    prm.declare_entry("Velocity block tolerance", text(d.velocity_block_tolerance), Double(0., 1.),
                      "Iterative solver: 0 applies one AMG cycle for the velocity block's "
                      "inverse; > 0 solves that block by CG with the AMG cycle to this "
                      "relative tolerance inside each FGMRES iteration [-]");
    prm.leave_subsection();
    prm.leave_subsection();

    prm.enter_subsection("Output");
    prm.declare_entry("Directory", "output", Anything(),
                      "Folder of the results (created if missing; relative to the working "
                      "directory) and of parameters.prm, the resolved parameters");
    prm.declare_entry("VTU", "true", Bool(), "Write solution.pvtu for ParaView.");
    prm.declare_entry("Verbose", "true", Bool(), "Print Newton progress.");
    prm.leave_subsection();
  }

  FlowSettings parse_flow_settings(dealii::ParameterHandler &prm)
  {
    FlowSettings s;
    prm.enter_subsection("Regularisation");
    s.eps_hat             = prm.get_double("eps_hat");
    s.eps_hat_start       = prm.get_double("eps_hat start");
    s.eps_hat_factor      = prm.get_double("eps_hat factor");
    s.eps_hat_factor_min  = prm.get_double("Min eps_hat factor");
    s.gdot_floor_relative = prm.get_double("gdot floor");
    s.pressure_floor      = prm.get_double("Pressure floor");
    prm.leave_subsection();

    prm.enter_subsection("Solver");
    s.global_refinements = prm.get_integer("Global refinements");
    s.adaptive_cycles    = prm.get_integer("Adaptive cycles");
    s.refine_fraction    = prm.get_double("Refine fraction");
    prm.enter_subsection("Newton");
    s.max_newton_iterations = prm.get_integer("Max iterations");
    s.newton_tolerance      = prm.get_double("Tolerance");
    s.stage_tolerance       = prm.get_double("Stage tolerance");
    const std::string jacobian = prm.get("Jacobian");
    s.jacobian   = jacobian == "stress" ? JacobianMode::stress :
                   jacobian == "exact"  ? JacobianMode::exact :
                                          JacobianMode::zeroed;
    s.spd_safety = prm.get_double("SPD safety factor");
    s.line_search    = prm.get_bool("Line search");
    s.max_backtracks = prm.get_integer("Max backtracks");
    prm.leave_subsection();
    prm.enter_subsection("Continuation");
    s.velocity_stages = prm.get_integer("Velocity stages");
    prm.leave_subsection();
    prm.enter_subsection("Linear solver");
    const std::string type = prm.get("Type");
    s.linear_solver        = type == "direct"    ? LinearSolverType::direct :
                             type == "iterative" ? LinearSolverType::iterative :
                                                   LinearSolverType::automatic;
    s.direct_max_dofs       = prm.get_integer("Direct solver max dofs");
    s.direct_package        = prm.get("Direct solver package");
    s.linear_tolerance_max  = prm.get_double("Max tolerance");
    s.max_linear_iterations = prm.get_integer("Max iterations");
    s.krylov_vectors        = prm.get_integer("Krylov vectors");
    s.velocity_block_tolerance = prm.get_double("Velocity block tolerance");
    prm.leave_subsection();
    prm.leave_subsection();

    prm.enter_subsection("Output");
    s.output_directory = prm.get("Directory");
    s.write_vtu        = prm.get_bool("VTU");
    s.verbose          = prm.get_bool("Verbose");
    prm.leave_subsection();
    return s;
  }
} // namespace granflow

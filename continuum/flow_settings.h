// Settings of the steady Navier-Stokes solver, parsed from a scene's
// "Solver" and "Regularisation" sections (flow_settings.cc).
#pragma once

#include "rheology.h"

#include <string>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow
{
  /// How the viscosity derivatives enter the Newton Jacobian.
  enum class JacobianMode
  {
    /// Newton on the velocity-stress form (Rudi, Shih & Stadler 2020): the
    /// direction of the stress D/|gdot|_reg in the derivative terms is a
    /// dual variable at every quadrature point, updated by its own Newton
    /// step and kept in the unit ball, instead of the current iterate's.
    /// Same residual and same solution as exact; the linearisation stays
    /// valid far further where the flow nearly stops (local laws only: the
    /// nonlocal model, whose viscosity is p / g, uses exact).
    stress,
    exact,  ///< d eta/d|gdot| and d eta/dp, SPD-safeguarded (see flow_solver.cc)
    zeroed  ///< both dropped, as in the dissertation's solver (Picard-like)
  };

  enum class LinearSolverType
  {
    direct,    ///< Trilinos Amesos (MUMPS or KLU), any number of ranks
    iterative, ///< FGMRES + block-triangular preconditioner (AMG, 1/eta M_p)
    automatic  ///< direct below Direct solver max dofs, else iterative
  };

  /// "stress", "exact" or "zeroed": the prm and CSV name.
  inline const char *jacobian_name(JacobianMode m)
  {
    return m == JacobianMode::stress ? "stress" : m == JacobianMode::exact ? "exact" : "zeroed";
  }

  struct FlowSettings
  {
    // Newton
    unsigned int max_newton_iterations = 30;
    double       newton_tolerance      = 1e-10; // relative to the stage-0 residual
    double       stage_tolerance       = 1e-4;  // reduction of an intermediate stage
    JacobianMode jacobian              = JacobianMode::stress;
    double       spd_safety            = 0.9;
    bool         line_search           = true;
    unsigned int max_backtracks        = 12;
    // Continuation
    double       eps_hat               = 1e-3; // target
    double       eps_hat_start         = 1.;
    double       eps_hat_factor        = 10.;
    /// A stage that fails is retried from the last converged eps_hat with
    /// the square root of the factor, down to this floor.
    double       eps_hat_factor_min    = 1.1;
    unsigned int velocity_stages       = 1;
    // Regularisation
    double gdot_floor_relative = 1e-12; // times the scene's reference shear rate
    double pressure_floor      = 1e-8;  // [Pa]
    // Linear solver
    LinearSolverType linear_solver        = LinearSolverType::automatic;
    unsigned int     direct_max_dofs      = 150000;
    std::string      direct_package       = "Amesos_Mumps";
    double           linear_tolerance_max = 1e-2; // Eisenstat-Walker cap
    unsigned int     max_linear_iterations = 2000;
    unsigned int     krylov_vectors        = 100;  // FGMRES restart length
    double           velocity_block_tolerance = 0.1; // 0: one AMG cycle for A^-1
    // Mesh
    unsigned int global_refinements = 3;
    unsigned int adaptive_cycles    = 0;
    double       refine_fraction    = 0.3;  // of the cells, by Kelly indicator
    // Output
    std::string output_directory = "output";
    bool        write_vtu        = true;
    bool        verbose          = true;
  };

  /// Declares the Regularisation, Solver and Output sections with a scene's
  /// own defaults: what works best for that scene, so that a prm naming
  /// only the scene, its geometry and the rheology runs as well as the
  /// shipped scene file.
  void declare_flow_settings(dealii::ParameterHandler &prm,
                             const FlowSettings       &defaults = FlowSettings());
  FlowSettings parse_flow_settings(dealii::ParameterHandler &prm);

  /// The regularisation the solver applies at eps_hat for a scene whose
  /// shear rates scale with reference_rate (eps = eps_hat reference_rate,
  /// the gdot floor relative to the same rate): one place, so that a
  /// reference profile can use exactly what the solver does.
  inline Regularisation make_regularisation(const FlowSettings &s, double reference_rate,
                                            double eps_hat)
  {
    Regularisation r;
    r.eps        = eps_hat * reference_rate;
    r.eps_hat    = eps_hat;
    r.gdot_floor = s.gdot_floor_relative * reference_rate;
    r.p_floor    = s.pressure_floor;
    return r;
  }
} // namespace granflow

// Steady incompressible Navier-Stokes with a granular viscosity:
// Taylor-Hood Q2/Q1, monolithic, Newton with line search and continuation,
// Cartesian or axisymmetric-with-swirl through one assembler (flow_solver.cc).
#pragma once

#include "flow_scene.h"
#include "flow_settings.h"

#include <mpi.h>

#include <array>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace dealii
{
  template <int dim, int spacedim>
  class Mapping;
  namespace TrilinosWrappers
  {
    namespace MPI
    {
      class Vector;
    }
  } // namespace TrilinosWrappers
} // namespace dealii

namespace granflow
{
  class Rheology;

  /// Physical fields of the solution at one point.
  struct PointFields
  {
    std::array<double, 3> u{};             // (x, y, z) or (r, z, theta)
    std::array<std::array<double, 3>, 3> L{}; // velocity gradient, physical
    double p_solution = 0.;  // the finite-element pressure
    double p          = 0.;  // the pressure the rheology sees (regularised)
    double gdot       = 0.;  // sqrt(2 D:D), unregularised
    double eta        = 0.;
    double mu         = 0.;  // eta gdot_reg / p
    double I          = 0.;  // NaN for non-granular laws
    double barker     = 0.;  // < 0: well posed (NaN for non-granular laws)
    /// Nonlocal model only (NaN otherwise): the fluidity field g [1/s] and
    /// its local value g_loc(mu, p).
    double g     = std::numeric_limits<double>::quiet_NaN();
    double g_loc = std::numeric_limits<double>::quiet_NaN();
    /// Gradient of the finite-element pressure, physical components in the
    /// same order as u ((x, y, z) or (r, z, theta); the theta entry is 0).
    std::array<double, 3> grad_p{};
    /// Recovered (continuous) viscosity and shear rate and their gradients,
    /// filled by evaluate() once recover_fields() has run (NaN before):
    /// log(eta) and log(|gdot|_reg) are L2-projected onto a continuous Q2
    /// field, eta_recovered = exp(q_eta), grad_eta = eta_recovered d_eta
    /// with d_eta the L2 projection of grad q_eta onto the same continuous
    /// field (so grad_eta has no jumps across cell faces), likewise for gdot.
    double eta_recovered = std::numeric_limits<double>::quiet_NaN();
    std::array<double, 3> grad_eta{};
    double gdot_recovered = std::numeric_limits<double>::quiet_NaN();
    std::array<double, 3> grad_gdot{};
  };

  struct StageRecord
  {
    std::string  name;
    double       eps_hat = 0., driving = 1.;
    unsigned int newton_iterations = 0, linear_iterations = 0;
    double       residual = 0., wall_time = 0.;
    bool         converged = false;
  };

  struct NewtonRecord
  {
    unsigned int stage = 0, iteration = 0, linear_iterations = 0;
    double       residual = 0., step_length = 0., wall_time = 0.;
  };

  /// Thrown when Newton fails: the message says where and why.
  class NewtonFailure : public std::runtime_error
  {
  public:
    using std::runtime_error::runtime_error;
  };

  template <int dim>
  class FlowSolver
  {
  public:
    FlowSolver(const FlowScene<dim> &scene,
               const Rheology       &rheology,
               const FlowSettings   &settings,
               MPI_Comm              comm);
    ~FlowSolver();

    /// Grid, Stokes start, continuation, Newton, then up to
    /// Solver/Adaptive cycles of Kelly refinement + Newton on the new mesh.
    /// After each converged mesh, mesh_converged(cycle) is asked whether the
    /// scene's quantities of interest have stopped changing (stop if true).
    /// Writes newton_history.csv (also on failure) and, if Output/VTU, the
    /// solution into Output/Directory. Throws NewtonFailure.
    void run(const std::function<bool(unsigned int cycle)> &mesh_converged = {});

    unsigned int n_velocity_components() const;
    std::size_t  n_dofs() const;
    std::size_t  n_cells() const;
    /// Smallest cell diameter over the mesh.
    double       min_cell_diameter() const;
    const std::vector<StageRecord>  &stages() const;
    const std::vector<NewtonRecord> &newton_history() const;
    double total_wall_time() const;

    /// Fields at points (collective: every rank passes the same points and
    /// gets all values).
    std::vector<PointFields> evaluate(const std::vector<dealii::Point<dim, double>> &points) const;

    /// Calls f(x, weight, fields) at every quadrature point of the locally
    /// owned cells; weight is JxW, times r in the axisymmetric formulation.
    void for_each_quadrature_point(
      unsigned int n_points_1d,
      const std::function<void(const dealii::Point<dim, double> &, double,
                               const PointFields &)> &f) const;

    /// L2 projection (weighted by r in the axisymmetric form) of log(eta)
    /// and log(|gdot|_reg) onto a continuous Q2 field; run() calls it after
    /// the last converged mesh. Collective. Smooth gradients of eta and
    /// |gdot| for the intruder stage: the raw fields come from grad u and
    /// jump across cells; the logarithm keeps eta (orders of magnitude
    /// between the band and the quasi-static zone) positive and free of
    /// projection over/undershoot.
    void recover_fields();
    bool has_recovered_fields() const;

    /// Finite-difference check of the Newton Jacobian at the current
    /// solution (after run()): J v against (R(x + h v) - R(x - h v)) / 2h
    /// for a random direction v (entries scaled by |x_i| + 1e-8 of the
    /// block's largest |x|; constrained rows left out). Returns, per block
    /// (velocity, pressure, fluidity), |J v - FD| / |FD| (fluidity: NaN for
    /// the local laws). Meaningful for Solver/Newton/Jacobian = exact.
    std::array<double, 3> jacobian_check(double step = 1e-6, unsigned int seed = 1);

    void write_vtu(const std::string &directory) const;
    void write_newton_history(const std::string &file) const;

    MPI_Comm communicator() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl;
  };
} // namespace granflow

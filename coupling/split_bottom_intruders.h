// The intruder stage of the split-bottom scene: after the base flow has
// converged, integrate each intruder of the `Intruders` section in the FE
// base flow (SolutionBaseFlow) and write intruders.csv, intruders_events.csv
// and intruder_paths.pvd/.vtp into the output directory.
#pragma once

#include "solution_base_flow.h"

#include "intruder/calibration_bands.h"
#include "intruder/force_model.h"
#include "intruder/integrator.h"

#include <mpi.h>

#include <string>
#include <utility>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow::coupling
{
  struct IntruderStageSettings
  {
    std::vector<std::pair<double, double>> release_rz; // empty: no intruder stage
    intruder::Intruder                      intruder;   // S, D, M (same for every release)
    intruder::ForceModelConfig              model = intruder::ForceModelConfig::dissertation_model();
    intruder::IntegratorSettings            integrator;
    /// Bands from the calibration's intervals (samples = 0: none).
    intruder::CalibrationUncertainty        uncertainty;
  };

  /// Declares subsection `Intruders` (the split-bottom scene only).
  void declare_intruder_parameters(dealii::ParameterHandler &prm);
  /// Reads it; tolerances are made dimensional with the cell: abs_tol_x =
  /// tol H, abs_tol_v = tol Omega R_o, rel_tol = tol; gdot_min = (Minimum
  /// shear rate) Omega. Throws std::invalid_argument for release points
  /// outside the annulus or a malformed list, and (grain_diameter > 0) for
  /// an intruder of diameter S grain_diameter that would start touching the
  /// bottom or the surface.
  IntruderStageSettings parse_intruder_parameters(dealii::ParameterHandler &prm,
                                                  const AnnulusGeometry    &geometry,
                                                  double                    omega,
                                                  double                    grain_diameter = 0.);

  /// "r z; r z; ..." -> pairs. Throws std::invalid_argument.
  std::vector<std::pair<double, double>> parse_release_points(const std::string &text);

  struct IntruderStageResult
  {
    std::vector<intruder::Trajectory> trajectories;
    std::vector<std::string>          refused; // releases the integrator refused (message)
    std::vector<intruder::IntruderBands> bands; // per trajectory, if uncertainty.samples > 0
    double                            wall_time = 0.;
    std::size_t                       evaluations = 0;
  };

  /// Integrates every release redundantly on every rank (collective base-flow
  /// calls in lockstep) and writes the files on rank 0 into `directory`
  /// (nothing is written when `directory` is empty). Prints one line per
  /// intruder on rank 0 when `print`.
  IntruderStageResult run_intruder_stage(const SolutionBaseFlow      &flow,
                                         const IntruderStageSettings &settings,
                                         const std::string &directory, MPI_Comm comm,
                                         bool print = true);

  /// ParaView polylines of the paths: intruder::write_paths_vtp's arrays
  /// plus r and the unwrapped theta.
  void write_annulus_paths_vtp(const std::string &file,
                               const std::vector<intruder::Trajectory> &trs);
} // namespace granflow::coupling

// subsection Coarse graining of the DPM scenes that write a time-averaged
// CG depth profile (dem/cg_depth_profile.h): dpm_chute and dpm_plate_shear
// declare it alike; only the meaning of Start step differs (the chute counts
// the system's steps, the plate cell its shear steps), so each scene passes
// that entry's documentation.
#ifndef GRANFLOW_APP_CG_PARAMETERS_H
#define GRANFLOW_APP_CG_PARAMETERS_H

#include "dem/cg_depth_profile.h"

#include <string>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow
{
  /// Declares subsection Coarse graining (Enable, Kernel, Width, Z min,
  /// Z max, Spacing, Start step, Interval); call at the top level.
  void declare_coarse_graining_parameters(dealii::ParameterHandler &prm,
                                          const std::string &start_step_doc);

  struct CoarseGrainingParameters
  {
    bool enabled = false;
    dem::cg::DepthProfileOptions options; ///< z_hi NaN: automatic
  };

  /// Reads it back; a non-positive Width or Spacing, or Z max <= Z min
  /// (other than 0, automatic), is an error naming the entry when enabled.
  CoarseGrainingParameters read_coarse_graining_parameters(dealii::ParameterHandler &prm);
} // namespace granflow

#endif

// A periodic wedge of the split-bottom ring shear cell with the DPM as a
// `granflow SCENE.prm` scene (set Scene = dpm_split_bottom): parameters into
// dem::SplitBottomWedgeParameters, settle and shear (dem/split_bottom_wedge.h),
// omega(r) profiles and the top layer's shear-band fit.
#pragma once

#include <string>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow
{
  void declare_dpm_split_bottom_parameters(dealii::ParameterHandler &prm);
  /// scene_file: a relative Restart from is relative to its folder.
  void run_dpm_split_bottom(dealii::ParameterHandler &prm, const std::string &scene_file);
} // namespace granflow

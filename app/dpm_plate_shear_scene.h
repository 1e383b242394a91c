// The plate-driven shear cell of chapter 5 as a `granflow SCENE.prm` scene
// (set Scene = dpm_plate_shear): parameters into dem::PlateShearParameters,
// then dem::run_plate_shear (dem/plate_shear.h).
#pragma once

#include <mpi.h>

#include <string>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow
{
  void declare_dpm_plate_shear_parameters(dealii::ParameterHandler &prm);
  /// scene_file: a relative Restart from is relative to its folder. On
  /// several ranks (3D only) the particles are distributed in z-slabs through
  /// deal.II's ParticleHandler (dem/particle_handler_exchange.h); rank 0
  /// writes the results, each rank its own checkpoint file (FILE.rank<R>).
  void run_dpm_plate_shear(dealii::ParameterHandler &prm, const std::string &scene_file,
                           MPI_Comm comm);
} // namespace granflow

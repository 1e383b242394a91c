// Entries every DPM cell scene with a species table from one collision
// declares alike (dpm_plate_shear, dpm_split_bottom): subsection Contact and
// the grain and integrator entries of subsection Particles. Names and
// documentation are shared; where a scene's default or wording differs it
// passes its own (DpmParticleEntryText), so each scene prints as before.
#ifndef GRANFLOW_APP_DPM_COMMON_PARAMETERS_H
#define GRANFLOW_APP_DPM_COMMON_PARAMETERS_H

#include "dem/contact_parameters.h"
#include "dem/intruder.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace dealii
{
  class ParameterHandler;
}

namespace granflow
{
  /// A scene's own default and wording of the shared Particles entries.
  struct DpmParticleEntryText
  {
    std::string polydispersity_default; ///< Particles/Polydispersity
    std::string density;                ///< documentation of Particles/Particle density
    std::string rough_diameter_ratio;   ///< documentation of Particles/Rough diameter ratio
    std::string restart_from;           ///< documentation of Particles/Restart from
  };

  /// Declares subsection Contact (Contact duration, Restitution, Friction,
  /// kt over kn, gammat over gamman, Rolling friction) and, in subsection
  /// Particles, Particle diameter, Polydispersity, Particle density, Rough diameter ratio,
  /// Seed, Time step, Skin, Max overlap fraction and Restart from. Call at
  /// the top level; the scene declares its other Particles entries itself.
  void declare_dpm_common_parameters(dealii::ParameterHandler &prm,
                                     const DpmParticleEntryText &text);

  /// Declares subsection Output of a DPM cell scene (Directory with this
  /// default, Progress every, Snapshot every).
  void declare_dpm_cell_output_parameters(dealii::ParameterHandler &prm,
                                          const std::string        &default_directory);

  struct DpmCommonParameters
  {
    dem::ContactParameters contact;
    double diameter = 1.0, polydispersity = 0.0, density = 0.0, rough_diameter_ratio = 1.7;
    std::uint64_t seed = 1;
    /// Empty, or the checkpoint path made absolute against the scene file's
    /// folder.
    std::string restart_from;

    /// Copies the grain entries and the contact parameters into a cell's
    /// parameter struct (fields diameter, polydispersity, density,
    /// rough_diameter_ratio, seed, contact).
    template <typename CellParameters> void assign_to(CellParameters &q) const
    {
      q.contact = contact;
      q.diameter = diameter;
      q.polydispersity = polydispersity;
      q.density = density;
      q.rough_diameter_ratio = rough_diameter_ratio;
      q.seed = seed;
    }
  };

  /// Refuses a time step `dt` (Particles/Time step; 0 selects t_c / 50)
  /// above t_c / 10: the linear spring-dashpot contact of duration t_c
  /// (Contact/Contact duration, every pair's) is then resolved by fewer than
  /// ten steps, and overlaps grow until the run blows up or, worse, runs
  /// on with wrong forces. The message names both entries and t_c.
  void check_time_step(double dt, double contact_duration);

  /// The time step a run uses: Particles/Time step, or t_c / 50 for 0.
  inline double resolved_dt(const dem::ContactParameters &c)
  {
    return c.time_step > 0.0 ? c.time_step : c.contact_duration / 50.0;
  }

  /// Refuses an output file (entry `entry`, e.g. Checkpoint/File) whose
  /// folder does not exist once the output folder is there: found before
  /// the run, not at its first checkpoint hours later.
  void check_output_file_folder(const std::string &entry, const std::string &path);

  /// Refuses the output file `path` of `entry` where it is one the run
  /// writes itself or reads: `others` lists (what it is, its path), e.g.
  /// ("the run's own flow.csv", OUTPUT/flow.csv), ("its input Particles/Data
  /// file", ...). An end state written over flow.csv or over the data file
  /// the run started from would lose a result or the run's own input.
  void refuse_overwriting_own_files(
    const std::string &entry, const std::string &path,
    const std::vector<std::pair<std::string, std::string>> &others);
  /// The (what, path) pairs of the files every run writes into `dir`, and
  /// of `names` there (the scene's own result files).
  std::vector<std::pair<std::string, std::string>>
  own_files(const std::string &dir, const std::vector<std::string> &names);

  /// parse_intruder_spec with the entry (Intruders/Intruders) in its errors.
  dem::IntruderSpec parse_intruder_entry(const std::string &spec);

  /// A restart's checkpoint read with "Particles/Restart from: " before its
  /// errors (a file that is no checkpoint, a damaged one).
  template <typename Read> auto read_restart_checkpoint(const std::string &path, Read &&read)
  {
    try
      {
        return read();
      }
    catch (const std::invalid_argument &)
      {
        throw;
      }
    catch (const std::exception &e)
      {
        throw std::invalid_argument("Particles/Restart from: " + path +
                                    " cannot be continued: " + e.what());
      }
  }

  /// An entry of a restarted run and the value its checkpoint holds.
  struct RestartEntry
  {
    std::string name; ///< "Chute/Inclination"
    double given, in_checkpoint;
  };

  /// A restart continues the checkpoint's physics (and measurements):
  /// entries whose value differs from the checkpoint's (relative tolerance
  /// `tolerance`) would not apply and are refused, all named in one
  /// std::invalid_argument.
  void check_restart_entries(const std::vector<RestartEntry> &entries,
                             const std::string &checkpoint, double tolerance = 1e-6);

  /// Reads what declare_dpm_common_parameters declared (call at the top
  /// level). Contact/Restitution outside (0, 1] and a non-positive
  /// Contact/Contact duration are errors naming the entry.
  DpmCommonParameters read_dpm_common_parameters(dealii::ParameterHandler &prm,
                                                 const std::string &scene_file);
} // namespace granflow

#endif

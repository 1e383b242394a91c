#include "dpm_common_parameters.h"

#include "output_folder.h"

#include <deal.II/base/parameter_handler.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace granflow
{
  using namespace dealii::Patterns;

  void declare_dpm_common_parameters(dealii::ParameterHandler &prm,
                                     const DpmParticleEntryText &text)
  {
    // Double() patterns: range errors get a named message (read_... and the
    // cells' validate) instead of a pattern mismatch.
    prm.enter_subsection("Particles");
    // Units: chute units by default (length d_b, time sqrt(d_b/g), mass m_b
    // of a mean bulk particle).
    prm.declare_entry("Particle diameter", "1", Double(),
                      "Mean bulk diameter d_b, > 0 (chute units: 1) [d_b]");
    prm.declare_entry("Polydispersity", text.polydispersity_default, Double(),
                      "p: diameters uniform in d_b (1 - p, 1 + p) [-]");
    prm.declare_entry("Particle density", "0", Double(), text.density);
    prm.declare_entry("Rough diameter ratio", "1.7", Double(), text.rough_diameter_ratio);
    prm.declare_entry("Seed", "1", Integer(0),
                      "Seed of the random numbers of the insertion and the rough layers");
    prm.declare_entry("Time step", "0", Double(), "Integration time step; 0: t_c / 50 [sqrt(d_b/g)]");
    prm.declare_entry("Skin", "0.2", Double(), "Verlet-list skin [d_b]");
    prm.declare_entry("Max overlap fraction", "0.1", Double(),
                      "Overlap / radius beyond which a step counts as blown up [-]");
    prm.declare_entry("Restart from", "", Anything(), text.restart_from);
    prm.leave_subsection();

    prm.enter_subsection("Contact");
    prm.declare_entry("Contact duration", "0.005", Double(),
                      "Duration t_c of a binary collision, > 0: with Restitution it sets k_n "
                      "and gamma_n of every pair (linear spring-dashpot) [sqrt(d_b/g)]");
    prm.declare_entry("Restitution", "0.1", Double(),
                      "Normal coefficient of restitution e, in (0, 1] [-]");
    prm.declare_entry("Friction", "0.5", Double(), "Coulomb friction coefficient mu (every pair) [-]");
    prm.declare_entry("kt over kn", "0.285714285714", Double(),
                      "Tangential over normal spring stiffness k_t/k_n (default 2/7) [-]");
    prm.declare_entry("gammat over gamman", "0.285714285714", Double(),
                      "Tangential over normal damping gamma_t/gamma_n (default 2/7) [-]");
    prm.declare_entry("Rolling friction", "0", Double(),
                      "mu_r of the constant directional torque model (0: off) [-]");
    prm.leave_subsection();
  }

  void check_time_step(double dt, double contact_duration)
  {
    if (!(dt >= 0.0))
      throw std::invalid_argument("Particles/Time step must be positive (0: t_c / 50), got " +
                                  std::to_string(dt));
    if (dt > contact_duration / 10.0)
      {
        std::ostringstream s;
        s << "Particles/Time step = " << dt << " is too large for the contacts: a collision "
          << "lasts t_c = " << contact_duration << " (Contact/Contact duration) and needs at "
          << "least 10 steps, so dt <= t_c/10 = " << contact_duration / 10.0
          << "; set Particles/Time step = 0 for t_c/50 = " << contact_duration / 50.0;
        throw std::invalid_argument(s.str());
      }
  }

  void check_output_file_folder(const std::string &entry, const std::string &path)
  {
    namespace fs = std::filesystem;
    const fs::path folder = fs::path(path).parent_path();
    std::error_code ec;
    if (!folder.empty() && !fs::is_directory(folder, ec))
      throw std::invalid_argument(entry + ": the folder " + folder.string() + " of " + path +
                                  " does not exist (a relative path is relative to "
                                  "Output/Directory)");
    check_output_file_outside_folder(entry, path);
  }

  void refuse_overwriting_own_files(
    const std::string &entry, const std::string &path,
    const std::vector<std::pair<std::string, std::string>> &others)
  {
    namespace fs = std::filesystem;
    std::error_code ea;
    const fs::path  file = fs::weakly_canonical(fs::absolute(path), ea);
    for (const auto &[what, other] : others)
      {
        std::error_code eb;
        if (other.empty() || ea)
          continue;
        if (fs::weakly_canonical(fs::absolute(other), eb) == file && !eb)
          throw std::invalid_argument(entry + " = " + path + " is " + what +
                                      ", which the run would overwrite: choose another file");
      }
  }

  std::vector<std::pair<std::string, std::string>>
  own_files(const std::string &dir, const std::vector<std::string> &names)
  {
    std::vector<std::pair<std::string, std::string>> files = {
      {"the run's record parameters.prm", dir + "/parameters.prm"},
      {"the run's marker run_complete", dir + "/run_complete"}};
    for (const auto &n : names)
      files.emplace_back("the run's own " + n, dir + "/" + n);
    return files;
  }

  dem::IntruderSpec parse_intruder_entry(const std::string &spec)
  {
    try
      {
        return dem::parse_intruder_spec(spec);
      }
    catch (const std::exception &e)
      {
        throw std::invalid_argument("Intruders/Intruders: '" + spec + "': " + e.what());
      }
  }

  void check_restart_entries(const std::vector<RestartEntry> &entries,
                             const std::string &checkpoint, double tolerance)
  {
    std::ostringstream s;
    s.precision(10);
    unsigned int n = 0;
    for (const auto &e : entries)
      if (std::fabs(e.given - e.in_checkpoint) >
          tolerance * std::max({std::fabs(e.given), std::fabs(e.in_checkpoint), 1e-300}))
        s << (n++ ? "; " : "") << e.name << " = " << e.given << " (the checkpoint's: "
          << e.in_checkpoint << ")";
    if (n > 0)
      throw std::invalid_argument(
        "Particles/Restart from: a restart continues its checkpoint " + checkpoint +
        " as that run set it up, but " + (n == 1 ? "this entry differs: " : "these entries differ: ") +
        s.str() + ". Set them as the run that wrote the checkpoint had them, or start a new "
        "run without Restart from");
  }

  DpmCommonParameters read_dpm_common_parameters(dealii::ParameterHandler &prm,
                                                 const std::string &scene_file)
  {
    namespace fs = std::filesystem;
    DpmCommonParameters c;
    prm.enter_subsection("Particles");
    c.diameter = prm.get_double("Particle diameter");
    c.polydispersity = prm.get_double("Polydispersity");
    c.density = prm.get_double("Particle density");
    c.rough_diameter_ratio = prm.get_double("Rough diameter ratio");
    c.seed = prm.get_integer("Seed");
    c.contact.time_step = prm.get_double("Time step");
    c.contact.skin = prm.get_double("Skin");
    c.contact.max_overlap_fraction = prm.get_double("Max overlap fraction");
    c.restart_from = prm.get("Restart from");
    if (!c.restart_from.empty() && !fs::path(c.restart_from).is_absolute())
      c.restart_from =
        (fs::path(scene_file).parent_path() / c.restart_from).lexically_normal().string();
    prm.leave_subsection();

    prm.enter_subsection("Contact");
    c.contact.contact_duration = prm.get_double("Contact duration");
    c.contact.restitution = prm.get_double("Restitution");
    c.contact.mu = prm.get_double("Friction");
    c.contact.kt_over_kn = prm.get_double("kt over kn");
    c.contact.gammat_over_gamman = prm.get_double("gammat over gamman");
    c.contact.rolling_friction = prm.get_double("Rolling friction");
    prm.leave_subsection();

    // The checks a user trips over most, with the entry's full name.
    const double e = c.contact.restitution;
    if (!(e > 0.0 && e <= 1.0))
      throw std::invalid_argument("Contact/Restitution must be in (0, 1], got " +
                                  std::to_string(e));
    if (!(c.contact.contact_duration > 0.0))
      throw std::invalid_argument("Contact/Contact duration must be positive");
    check_time_step(c.contact.time_step, c.contact.contact_duration);
    if (!(c.contact.max_overlap_fraction > 0.0))
      throw std::invalid_argument("Particles/Max overlap fraction must be positive (the overlap "
                                  "over radius at which a step counts as blown up; 0.1 is usual)");
    return c;
  }

  void declare_dpm_cell_output_parameters(dealii::ParameterHandler &prm,
                                          const std::string        &default_directory)
  {
    using namespace dealii::Patterns;
    prm.enter_subsection("Output");
    prm.declare_entry("Directory", default_directory, Anything(),
                      "Folder of the results (created if missing; relative to the working "
                      "directory) and of parameters.prm, the resolved parameters");
    prm.declare_entry("Progress every", "10000", Integer(0),
                      "Steps between progress lines (0: none)");
    prm.declare_entry("Snapshot every", "10000", Integer(0),
                      "Steps between particle snapshots [steps] (settling steps counted): "
                      "particles_<step>.vtu (binary VTU) in the Directory, listed in "
                      "particles.pvd; 0: none. particles_final.vtu is always written");
    prm.leave_subsection();
  }
} // namespace granflow

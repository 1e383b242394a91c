// The contact model's parameters and the integrator's, shared by the DPM
// cells that build their species table from one collision (plate shear,
// split-bottom wedge): every pair has the constants of two reference masses
// from t_c and e (contact_law.h), friction mu and rolling friction mu_r.
#ifndef GRANFLOW_DEM_CONTACT_PARAMETERS_H
#define GRANFLOW_DEM_CONTACT_PARAMETERS_H

#include "dem/contact_law.h"
#include "dem/dem_system.h"

#include <string>
#include <type_traits>
#include <vector>

namespace granflow::dem
{
/// Written as bytes into the cells' checkpoints: doubles only (no padding).
struct ContactParameters
{
  double contact_duration = 0.005; ///< t_c
  double restitution = 0.1;        ///< e in (0, 1]
  double mu = 0.5;                 ///< Coulomb friction, every pair
  double kt_over_kn = 2.0 / 7.0;
  double gammat_over_gamman = 2.0 / 7.0;
  double rolling_friction = 0.0; ///< mu_r (0: off), every pair
  double time_step = 0.0;        ///< 0: t_c / 50 (resolve_time_step)
  double skin = 0.2;             ///< Verlet skin
  double max_overlap_fraction = 0.1;
};
static_assert(std::is_trivially_copyable_v<ContactParameters> &&
                sizeof(ContactParameters) == 9 * sizeof(double),
              "ContactParameters is written to checkpoints as bytes");

/// The first violated range (lower case, naming the parameter), or "".
std::string contact_parameter_error(const ContactParameters &c);

/// time_step = t_c / 50 where it is 0.
void resolve_time_step(ContactParameters &c);

/// One species per reference mass, every pair from the collision of its two
/// masses (t_c, e, mu, kt/kn, gammat/gamman) with rolling friction mu_r.
SpeciesTable species_table(const ContactParameters &c, const std::vector<double> &masses);

/// Time step (resolved), skin and overlap threshold; gravity as given.
DemSettings dem_settings(const ContactParameters &c, const Vec3 &gravity);
} // namespace granflow::dem

#endif

#include "dem/contact_parameters.h"

namespace granflow::dem
{
std::string contact_parameter_error(const ContactParameters &c)
{
  if (!(c.contact_duration > 0.0))
    return "contact duration must be positive";
  if (!(c.restitution > 0.0 && c.restitution <= 1.0))
    return "restitution must be in (0, 1]; got " + std::to_string(c.restitution);
  if (!(c.mu >= 0.0))
    return "friction must be non-negative";
  if (!(c.kt_over_kn >= 0.0 && c.gammat_over_gamman >= 0.0))
    return "tangential stiffness and damping ratios must be non-negative";
  if (!(c.rolling_friction >= 0.0))
    return "rolling friction must be non-negative";
  if (!(c.time_step >= 0.0))
    return "time step must be non-negative (0: t_c / 50)";
  if (!(c.skin >= 0.0))
    return "skin must be non-negative";
  if (!(c.max_overlap_fraction > 0.0))
    return "max overlap fraction must be positive";
  return "";
}

void resolve_time_step(ContactParameters &c)
{
  if (c.time_step == 0.0)
    c.time_step = c.contact_duration / 50.0;
}

SpeciesTable species_table(const ContactParameters &c, const std::vector<double> &masses)
{
  SpeciesTable species = SpeciesTable::from_collision(masses, c.contact_duration, c.restitution,
                                                      c.mu, c.kt_over_kn, c.gammat_over_gamman);
  const auto n = static_cast<unsigned int>(masses.size());
  for (unsigned int a = 0; a < n; ++a)
    for (unsigned int b = a; b < n; ++b)
      {
        PairConstants pc = species(a, b);
        pc.mu_roll = c.rolling_friction;
        species.set(a, b, pc);
      }
  return species;
}

DemSettings dem_settings(const ContactParameters &c, const Vec3 &gravity)
{
  ContactParameters r = c;
  resolve_time_step(r);
  DemSettings s;
  s.time_step = r.time_step;
  s.gravity = gravity;
  s.skin = r.skin;
  s.max_overlap_fraction = r.max_overlap_fraction;
  return s;
}
} // namespace granflow::dem

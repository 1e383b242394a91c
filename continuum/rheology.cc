#include "rheology.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace granflow
{
  FrictionRheology::FrictionRheology(const Grain &grain) : grain_(grain)
  {
    if (!(grain.diameter > 0.))
      throw std::invalid_argument("grain diameter must be positive");
    if (!(grain.particle_density > 0.))
      throw std::invalid_argument("particle density must be positive");
  }

  double FrictionRheology::inertial_number(double gdot, double p) const
  {
    return gdot * grain_.diameter * std::sqrt(grain_.particle_density / p);
  }

  double FrictionRheology::shear_rate(double I, double p) const
  {
    return I / (grain_.diameter * std::sqrt(grain_.particle_density / p));
  }

  Viscosity FrictionRheology::viscosity(double gdot, double p) const
  {
    // eta = mu(I(gdot, p), p) p / gdot with dI/dgdot = I/gdot, dI/dp = -I/(2p).
    const double   I = inertial_number(gdot, p);
    const Friction f = friction(I, p);
    Viscosity      v;
    v.eta        = f.mu * p / gdot;
    v.deta_dgdot = p / (gdot * gdot) * (f.dmu_dI * I - f.mu);
    v.deta_dp    = (f.mu + p * f.dmu_dp - 0.5 * f.dmu_dI * I) / gdot;
    return v;
  }

  MuIRheology::MuIRheology(const Grain &grain, double mu_s, double dmu, double I0)
    : FrictionRheology(grain), mu_s_(mu_s), dmu_(dmu), I0_(I0)
  {
    if (!(mu_s > 0.) || !(dmu >= 0.) || !(I0 > 0.))
      throw std::invalid_argument("mu(I) needs mu_s > 0, dmu >= 0, I0 > 0");
  }

  Friction MuIRheology::friction(double I, double) const
  {
    // dmu / (I0/I + 1) = dmu I / (I0 + I): finite at I = 0.
    const double s = I0_ + I;
    return {mu_s_ + dmu_ * I / s, dmu_ * I0_ / (s * s), 0.};
  }

  MuERheology::MuERheology(const MuIRheology &base, double alpha, double I_star)
    : FrictionRheology(base.grain()), base_(base), alpha_(alpha), I_star_(I_star)
  {
    if (!(alpha > 0.) || !(I_star > 0.))
      throw std::invalid_argument("mu_e(I) needs alpha > 0 and I* > 0");
  }

  Friction MuERheology::friction(double I, double p) const
  {
    const Friction b = base_.friction(I, p);
    if (I <= 0.)
      return {0., 0., 0.}; // unreachable with a regularised |gdot| > 0
    const double x      = std::pow(I / I_star_, alpha_);
    const double e      = std::exp(-x);
    const double factor = -std::expm1(-x); // 1 - exp(-x), accurate for small x
    const double dfactor_dI = e * alpha_ * x / I;
    return {b.mu * factor, b.dmu_dI * factor + b.mu * dfactor_dI, 0.};
  }

  MuFRheology::MuFRheology(const MuERheology &base, const Coefficients &c)
    : FrictionRheology(base.grain()), base_(base), c_(c)
  {
    if (c.softness && (!(grain_.stiffness > 0.) || !(c.p0 > 0.)))
      throw std::invalid_argument("mu_f softness factor needs k > 0 and p0 > 0");
    if (c.surface && (!(grain_.gravity > 0.) || !(c.pg0 > 0.)))
      throw std::invalid_argument("mu_f surface factor needs g > 0 and p_g0 > 0");
  }

  Friction MuFRheology::friction(double I, double p) const
  {
    const Friction e = base_.friction(I, p);
    double         fk = 1., dfk_dp = 0., fg = 1., dfg_dp = 0.;
    if (c_.softness)
      {
        const double pk = p * grain_.diameter / grain_.stiffness;
        const double q  = std::pow(pk / c_.p0, c_.beta);
        fk              = 1. - q;
        dfk_dp          = -c_.beta * q / p;
      }
    if (c_.surface)
      {
        const double pg = 6. * p /
                          (M_PI * grain_.particle_density * grain_.diameter *
                           grain_.gravity);
        const double x = std::exp(-pg / c_.pg0);
        fg             = 1. - c_.a_prime * x;
        dfg_dp         = c_.a_prime * x * (pg / c_.pg0) / p;
      }
    return {e.mu * fk * fg,
            e.dmu_dI * fk * fg,
            e.dmu_dp * fk * fg + e.mu * (dfk_dp * fg + fk * dfg_dp)};
  }

  NonlocalFluidityRheology::NonlocalFluidityRheology(const Grain &grain, const Coefficients &c)
    : FrictionRheology(grain), c_(c)
  {
    if (!(c.mu_s > 0.) || !(c.b > 0.) || !(c.A > 0.))
      throw std::invalid_argument("Rheology/nonlocal: mu_s, b and A must be positive");
    if (!(c.fluidity_floor > 0.))
      throw std::invalid_argument("Rheology/nonlocal: the fluidity floor must be positive "
                                  "(eta = p / g needs g > 0)");
    if (!(c.friction_smoothing >= 0.) || !(c.friction_smoothing_start >= c.friction_smoothing))
      throw std::invalid_argument("Rheology/nonlocal: need 0 <= Friction smoothing <= "
                                  "Friction smoothing start");
  }

  Friction NonlocalFluidityRheology::friction(double I, double) const
  {
    return {c_.mu_s + c_.b * I, c_.b, 0.};
  }

  double NonlocalFluidityRheology::cooperativity_length(double mu) const
  {
    return c_.A * grain_.diameter / std::sqrt(std::abs(mu - c_.mu_s));
  }

  double NonlocalFluidityRheology::local_fluidity(double mu, double p) const
  {
    if (!(mu > c_.mu_s))
      return 0.;
    const double d = grain_.diameter;
    return std::sqrt(p / (grain_.particle_density * d * d)) * (mu - c_.mu_s) / (c_.b * mu);
  }

  NonlocalFluidityRheology::Terms
  NonlocalFluidityRheology::terms(double mu, double P, double delta) const
  {
    Terms        q;
    const double d = grain_.diameter;
    // Both kinks at mu = mu_s are smoothed over delta: |x| -> a =
    // sqrt(x^2 + delta^2) in xi^-2 and max(x, 0) -> (x + a)/2 in g_loc
    // (x = mu - mu_s). Unsmoothed Newton stalls there (d xi^-2/d mu jumps
    // by 2/(A d)^2).
    const double Ad2 = c_.A * c_.A * d * d, x = mu - c_.mu_s;
    const double a   = std::sqrt(x * x + delta * delta);
    const double da  = a > 0. ? x / a : (x > 0. ? 1. : -1.);
    const double xp  = delta > 0. ? 0.5 * (x + a) : std::max(x, 0.);
    const double dxp = delta > 0. ? 0.5 * (1. + da) : (x > 0. ? 1. : 0.);
    if (xp > 0.)
      {
        const double scale = std::sqrt(P / (grain_.particle_density * d * d)) / c_.b;
        q.g_loc     = scale * xp / mu;
        q.dgloc_dmu = scale * (dxp / mu - xp / (mu * mu));
        q.dgloc_dP  = P > 0. ? 0.5 * q.g_loc / P : 0.;
      }
    q.k      = a / Ad2;
    q.dk_dmu = da / Ad2;
    return q;
  }

  NonlocalFluidityRheology::PointValues
  NonlocalFluidityRheology::evaluate(double G, double P, double g, double g_min,
                                     double delta, double mu_eps) const
  {
    PointValues  q;
    q.g_e    = std::max(g, 0.) + g_min;
    q.dge_dg = g > 0. ? 1. : 0.;
    q.eta    = P / q.g_e;
    q.deta_dP = 1. / q.g_e;
    q.deta_dg = -q.eta / q.g_e * q.dge_dg;
    // The stress ratio |tau| / p = G / g_e, regularised as a ratio:
    // mu = sqrt((G / g_e)^2 + mu_eps^2) >= mu_eps.
    const double m0  = G / q.g_e;
    q.mu             = std::sqrt(m0 * m0 + mu_eps * mu_eps);
    const double dm0 = q.mu > 0. ? m0 / q.mu : 1.; // d mu / d m0
    q.dmu_dG         = dm0 / q.g_e;
    q.dmu_dg         = -dm0 * m0 / q.g_e * q.dge_dg;
    const Terms t = terms(q.mu, P, delta);
    q.k         = t.k;
    q.dk_dmu    = t.dk_dmu;
    q.g_loc     = t.g_loc;
    q.dgloc_dmu = t.dgloc_dmu;
    q.dgloc_dP  = t.dgloc_dP;
    const double diff = g - q.g_loc;
    q.f               = q.k * diff;
    const double df_dmu = q.dk_dmu * diff - q.k * q.dgloc_dmu;
    q.df_dg = q.k + df_dmu * q.dmu_dg;
    q.df_dG = df_dmu * q.dmu_dG;
    q.df_dP = -q.k * q.dgloc_dP;
    return q;
  }

  double floored_gdot(const Regularisation &reg, double two_D_D)
  {
    const double g = std::sqrt(std::max(two_D_D, 0.));
    return g > reg.gdot_floor ? g : reg.gdot_floor;
  }

  double regularised_gdot(const Regularisation &reg, double two_D_D)
  {
    return floored_gdot(reg, std::max(two_D_D, 0.) + reg.eps * reg.eps);
  }

  RegularisedViscosity regularised_viscosity(const Rheology &rheology,
                                             const Regularisation &reg,
                                             double two_D_D, double p)
  {
    RegularisedViscosity r;
    r.gdot                       = regularised_gdot(reg, two_D_D);
    const bool           floored = !(r.gdot > reg.gdot_floor);
    r.p                          = std::max(p, 0.) + reg.p_floor;
    const Viscosity v            = rheology.viscosity(r.gdot, r.p);
    r.eta                        = v.eta;
    // d gdot / d s = 1 / (2 gdot) for s = 2 D:D.
    r.deta_ds = floored ? 0. : v.deta_dgdot / (2. * r.gdot);
    r.deta_dp = p > 0. ? v.deta_dp : 0.;
    return r;
  }

  double barker_indicator(const FrictionRheology &rheology, double I, double p)
  {
    const Friction f  = rheology.friction(I, p);
    const double   nu = I * f.dmu_dI / f.mu;
    const double   m  = f.mu * (1. - 0.5 * nu);
    return 4. * nu * nu - 4. * nu + m * m;
  }
} // namespace granflow

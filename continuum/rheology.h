// Granular rheologies: viscosity eta(|gdot|, p) and its two derivatives.
//
// Conventions (docs/physics.md 1-2): |gdot| = sqrt(2 D:D), eta = mu p / |gdot|,
// I = |gdot| d / sqrt(p / rho_p). The arguments passed here are already
// regularised (|gdot| > 0, p > 0); regularised_viscosity() below applies the
// regularisation, the same for every law.
#pragma once

#include <memory>
#include <string>

namespace granflow
{
  /// eta and its partial derivatives with respect to |gdot| and p.
  struct Viscosity
  {
    double eta        = 0.;
    double deta_dgdot = 0.;
    double deta_dp    = 0.;
  };

  /// Friction coefficient mu(I, p) and its partial derivatives.
  struct Friction
  {
    double mu     = 0.;
    double dmu_dI = 0.;
    double dmu_dp = 0.;
  };

  /// Grain properties that turn (|gdot|, p) into dimensionless numbers.
  struct Grain
  {
    double diameter         = 2.2e-3; // d [m], Table 6.2 material
    double particle_density = 2000.;  // rho_p [kg/m^3]
    double stiffness        = 120.;   // k [N/m], for p_k = p d / k
    double gravity          = 9.81;   // |g| [m/s^2], for p_g
  };

  class Rheology
  {
  public:
    virtual ~Rheology() = default;
    virtual std::string name() const = 0;
    /// gdot > 0 and p > 0 (regularised values).
    virtual Viscosity viscosity(double gdot, double p) const = 0;
  };

  /// Any law of the form eta = mu(I, p) p / |gdot|.
  class FrictionRheology : public Rheology
  {
  public:
    explicit FrictionRheology(const Grain &grain);
    virtual Friction friction(double I, double p) const = 0;
    Viscosity viscosity(double gdot, double p) const override;
    double inertial_number(double gdot, double p) const;
    /// |gdot| that gives inertial number I at pressure p.
    double shear_rate(double I, double p) const;
    const Grain &grain() const { return grain_; }

  protected:
    Grain grain_;
  };

  /// mu(I) = mu_s + dmu / (I0 / I + 1) (Jop et al. 2006; Eq. 6.20).
  class MuIRheology : public FrictionRheology
  {
  public:
    MuIRheology(const Grain &grain, double mu_s, double dmu, double I0);
    std::string name() const override { return "mu_I"; }
    Friction friction(double I, double p) const override;
    double mu_s() const { return mu_s_; }
    double dmu() const { return dmu_; }
    double I0() const { return I0_; }

  private:
    double mu_s_, dmu_, I0_;
  };

  /// mu_e(I) = mu(I) [1 - exp(-(I/I*)^alpha)] (Eq. 6.21): no yield stress.
  class MuERheology : public FrictionRheology
  {
  public:
    MuERheology(const MuIRheology &base, double alpha, double I_star);
    std::string name() const override { return "mu_e"; }
    Friction friction(double I, double p) const override;

  private:
    MuIRheology base_;
    double alpha_, I_star_;
  };

  /// mu_f(I, p_k, p_g) = mu_e(I) [1 - (p_k/p0)^beta] [1 - a' exp(-p_g/p_g0)]
  /// (Eq. 6.24). Either factor can be switched off to separate their effects.
  class MuFRheology : public FrictionRheology
  {
  public:
    struct Coefficients
    {
      double beta = 0.5, p0 = 0.90, a_prime = 0.75, pg0 = 2.30;
      bool   softness = true, surface = true;
    };
    MuFRheology(const MuERheology &base, const Coefficients &c);
    std::string name() const override { return "mu_f"; }
    Friction friction(double I, double p) const override;

  private:
    MuERheology  base_;
    Coefficients c_;
  };

  /// Nonlocal granular fluidity (NGF) of Henann & Kamrin, PNAS 110, 6730
  /// (2013): |gdot| = g mu, i.e. eta = p / g, with the fluidity g solving
  ///   nabla^2 g = xi^-2 (g - g_loc),
  ///   g_loc = sqrt(p / (rho_s d^2)) (mu - mu_s) / (b mu) for mu > mu_s, else 0,
  ///   xi^-2 = |mu - mu_s| / (A d)^2.
  /// The flow solver carries g as an extra finite-element field (zero normal
  /// flux on all boundaries) and solves it coupled with (u, p). Defaults are
  /// the glass-bead calibration of Henann & Kamrin 2013: mu_s = 0.3819,
  /// b = 0.9377, A = 0.48. As a FrictionRheology it is its own local limit,
  /// mu(I) = mu_s + b I (homogeneous simple shear, g = g_loc), which gives
  /// the Stokes-start viscosity, I and the Barker indicator.
  class NonlocalFluidityRheology : public FrictionRheology
  {
  public:
    struct Coefficients
    {
      double mu_s = 0.3819, b = 0.9377, A = 0.48;
      /// g_e = max(g, 0) + fluidity_floor * (scene reference shear rate):
      /// keeps eta = p / g_e finite where g decays in the creeping zone.
      double fluidity_floor = 1e-6;
      /// delta: |mu - mu_s| -> sqrt((mu - mu_s)^2 + delta^2) in xi^-2 and
      /// (mu - mu_s)_+ -> (mu - mu_s + sqrt(...))/2 in g_loc: smooth Newton
      /// derivatives at mu = mu_s; bounds xi by A d / sqrt(delta).
      double friction_smoothing = 1e-4;
      /// The flow solver starts its continuation at this delta and lowers
      /// it with eps: max(friction_smoothing, start sqrt(eps_hat/eps_hat_0)).
      double friction_smoothing_start = 1e-2;
    };

    /// Everything the assembler needs at a point, with the derivatives of
    /// the coupled Newton Jacobian. Inputs: regularised |gdot| G, regularised
    /// pressure P, finite-element fluidity g, absolute floor g_min.
    struct PointValues
    {
      double g_e = 0., dge_dg = 0.;       // effective fluidity and d/dg
      double eta = 0., deta_dP = 0., deta_dg = 0.;
      double mu = 0., dmu_dG = 0., dmu_dg = 0.; // mu = sqrt((G / g_e)^2 + mu_eps^2)
      double g_loc = 0., dgloc_dmu = 0., dgloc_dP = 0.;
      double k = 0., dk_dmu = 0.;         // k = xi^-2 [1/m^2]
      /// Source of the fluidity equation: f = k (g - g_loc), and its
      /// partial derivatives (with mu's dependence on G and g included).
      double f = 0., df_dg = 0., df_dG = 0., df_dP = 0.;
    };

    /// xi^-2 = k and g_loc at stress ratio mu and pressure P (smoothing
    /// delta), with their derivatives.
    struct Terms
    {
      double k = 0., dk_dmu = 0., g_loc = 0., dgloc_dmu = 0., dgloc_dP = 0.;
    };
    Terms terms(double mu, double P, double delta) const;

    NonlocalFluidityRheology(const Grain &grain, const Coefficients &c);
    std::string name() const override { return "nonlocal"; }
    Friction friction(double I, double p) const override;
    /// delta: the friction smoothing to use (the solver's continuation
    /// value; coefficients().friction_smoothing once converged).
    /// G is the unregularised |gdot|; mu_eps regularises the stress ratio
    /// itself, mu = sqrt((G / g_e)^2 + mu_eps^2), so that mu stays smooth
    /// at G = 0 (the flow solver passes eps_hat; see docs/solver.md).
    PointValues evaluate(double G, double P, double g, double g_min, double delta,
                         double mu_eps = 0.) const;
    /// xi = A d / sqrt(|mu - mu_s|) (unsmoothed; infinite at mu = mu_s).
    double cooperativity_length(double mu) const;
    /// g_loc(mu, p) of the local limit.
    double local_fluidity(double mu, double p) const;
    const Coefficients &coefficients() const { return c_; }

  private:
    Coefficients c_;
  };

  /// Constant viscosity: the Stokes start of every continuation and a
  /// classical check of the solver.
  class NewtonianRheology : public Rheology
  {
  public:
    explicit NewtonianRheology(double eta) : eta_(eta) {}
    std::string name() const override { return "newtonian"; }
    Viscosity viscosity(double, double) const override { return {eta_, 0., 0.}; }

  private:
    double eta_;
  };

  /// Regularisation shared by all laws (docs/physics.md 2, Eq. 6.30):
  /// |gdot|_reg = max(sqrt(|gdot|^2 + eps^2), gdot_floor),
  /// p_reg = max(p, 0) + p_floor.
  struct Regularisation
  {
    double eps        = 0.;     // absolute [1/s]: eps_hat * reference shear rate
    double eps_hat    = 0.;     // dimensionless: the nonlocal law's stress-ratio mu_eps
    double gdot_floor = 1e-300; // keeps eps = 0 finite where gdot is exactly 0
    double p_floor    = 1e-8;   // [Pa], Eq. 6.30's p_eps
  };

  /// |gdot| = sqrt(2 D:D), floored at gdot_floor only: the nonlocal law's G
  /// (it regularises the stress ratio instead, with eps_hat).
  double floored_gdot(const Regularisation &reg, double two_D_D);

  /// |gdot|_reg of the raw strain-rate invariant s = 2 D:D: the one formula
  /// that the viscosity, the nonlocal model's start fluidity and the
  /// velocity-stress dual of the flow solver share (it is floored where
  /// !(value > gdot_floor)). The nonlocal stress ratio uses floored_gdot.
  double regularised_gdot(const Regularisation &reg, double two_D_D);

  /// eta as a function of the raw strain-rate invariant s = 2 D:D and the
  /// raw pressure, with the derivatives the Newton Jacobian needs.
  struct RegularisedViscosity
  {
    double eta     = 0.;
    double deta_ds = 0.; // d eta / d(2 D:D)
    double deta_dp = 0.; // d eta / d p (0 where the pressure floor is active)
    double gdot    = 0.; // regularised |gdot|
    double p       = 0.; // regularised p
  };

  RegularisedViscosity regularised_viscosity(const Rheology &rheology,
                                             const Regularisation &reg,
                                             double two_D_D, double p);

  /// Barker et al. (JFM 2015) well-posedness indicator for the incompressible
  /// mu(I) equations: 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2 with
  /// nu = I mu'(I) / mu; the equations are well posed where it is negative.
  double barker_indicator(const FrictionRheology &rheology, double I, double p);
} // namespace granflow

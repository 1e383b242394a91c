// Integrators: convergence orders on problems with known solutions, the
// overdamped closed form in the Bagnold chute, agreement of the two modes,
// tether equilibrium, extreme parameters (stiffness up to h/t_d >= 1e6),
// events and bad input.
#include "intruder/base_flows.h"
#include "intruder/force_model.h"
#include "intruder/integrator.h"
#include "intruder/output.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <sstream>

using namespace granflow::intruder;

namespace
{
  constexpr double pi  = 3.14159265358979323846;
  constexpr double deg = pi / 180.;
  using cplx           = std::complex<double>;

  /// m z'' = F - K z' - k_s (z - z_a), m v_x' = -K (v_x - gdot z): the tethered
  /// intruder in uniform simple shear (no gradients), z(0) = z0, w(0) = 0,
  /// v_x(0) = gdot z0. Exact, also for k >> omega (roots computed stably).
  struct Oscillator
  {
    double k, w2, zeq, z0, gdot;
    cplx   r1, r2, A, B;
    Oscillator(double k_, double w2_, double zeq_, double z0_, double gdot_)
      : k(k_), w2(w2_), zeq(zeq_), z0(z0_), gdot(gdot_)
    {
      const cplx disc = std::sqrt(cplx(k * k - 4. * w2, 0.));
      r1              = -(k + disc) / 2.; // fast
      r2              = w2 / r1;          // slow (r1 r2 = w2)
      const double d  = z0 - zeq;
      A               = d * r2 / (r2 - r1);
      B               = -d * r1 / (r2 - r1);
    }
    double z(double t) const { return zeq + std::real(A * std::exp(r1 * t) + B * std::exp(r2 * t)); }
    double w(double t) const
    {
      return std::real(A * r1 * std::exp(r1 * t) + B * r2 * std::exp(r2 * t));
    }
    /// int_0^t e^{-k(t-s)} e^{r s} ds with r + k given explicitly.
    cplx J(cplx r, cplx rpk, double t) const
    {
      const cplx x = rpk * t;
      if (std::abs(x) < 1e-4)
        return std::exp(-k * t) * t * (1. + x / 2. + x * x / 6.);
      return (std::exp(r * t) - std::exp(-k * t)) / rpk;
    }
    double vx(double t) const
    {
      const double ekt = std::exp(-k * t);
      const cplx   s   = zeq * (-std::expm1(-k * t)) / k + A * J(r1, -r2, t) + B * J(r2, r2 + k, t);
      return ekt * gdot * z0 + k * gdot * std::real(s);
    }
  };

  struct OscCase
  {
    SimpleShear       flow;
    ForceModel        model;
    IntruderSpec      spec;
    Oscillator        exact;
  };

  /// Uniform-p simple shear with gdot tuned to a target viscosity; no
  /// gravity; tether anchored at z0 + 1 (release at z0 = 0 at rest in the flow).
  OscCase make_oscillator(double S, double D, double eta_target, double gdot_sign = 1.)
  {
    SimpleShear::Parameters p;
    p.p0 = 10., p.z_bottom = -200., p.z_top = 200., p.g = {0., 0., 0.};
    // eta = mu(I) p / gdot decreases monotonically with gdot: bisect in log gdot.
    double lo = -40., hi = 40.;
    for (int i = 0; i < 200; ++i)
      {
        const double mid = 0.5 * (lo + hi);
        p.gdot           = std::exp(mid);
        (SimpleShear(p).evaluate({0, 0, 0}).eta > eta_target ? lo : hi) = mid;
      }
    p.gdot *= gdot_sign;
    SimpleShear      flow(p);
    ForceModelConfig cfg;
    cfg.enable(ForceTerm::stokes_drag).enable(ForceTerm::tether);
    ForceModel   model(cfg);
    IntruderSpec spec;
    spec.intruder  = {S, D, 1.};
    spec.x0        = {0., 0., 0.};
    spec.tether_z0 = 1.;
    const double    eta  = flow.evaluate({0, 0, 0}).eta;
    const double    mass = D * p.grain.density * pi * S * S * S / 6.;
    const double    K    = pi * eta * S;
    Oscillator      ex(K / mass, cfg.tether.k_s / mass, 1., 0., p.gdot);
    return {flow, model, spec, ex};
  }

  IntegratorSettings fixed(Mode mode, double h, double T)
  {
    IntegratorSettings s;
    s.mode            = mode;
    s.adaptive        = false;
    s.initial_step    = h;
    s.t_end           = T;
    s.output_interval = -1.;
    return s;
  }

  /// Closed-form overdamped trajectory in the Bagnold chute (dissertation
  /// model, constant F_z since gdot deta/dz is uniform): with s = h - z,
  /// w = C/sqrt(s), s^(3/2) = s0^(3/2) - 1.5 C t; lag_x = Cx/sqrt(s).
  struct ChuteClosedForm
  {
    BagnoldChute::Parameters cp;
    double S, D, cL, cd, C, Cx, A, s0, x0;
    ChuteClosedForm(const BagnoldChute::Parameters &p, double S_, double D_, double cL_, double cd_,
                    double z0)
      : cp(p), S(S_), D(D_), cL(cL_), cd(cd_)
    {
      const double th = cp.theta_deg * deg, rho = cp.grain.density, g = cp.g;
      const double V = pi * S * S * S / 6., m = D * rho * V;
      const double B    = 1. / ((cp.phi - 1.) * std::pow(S, -1.2) + 1.);
      const double FL   = cL * cp.phi * B * V * cp.phi * rho * g * std::sin(th) / 2.;
      const double Fz   = -(1. - cp.phi * B / D) * m * g * std::cos(th) + FL;
      const double Fx   = (1. - cp.phi * B / D) * m * g * std::sin(th) + FL;
      const double eta1 = std::tan(th) * cp.grain.diameter * rho * std::sqrt(cp.phi * g * std::cos(th)) / cp.I;
      C  = Fz / (cd * pi * S * eta1);
      Cx = Fx / (cd * pi * S * eta1);
      A  = (2. / 3.) * (cp.I / cp.grain.diameter) * std::sqrt(cp.phi * g * std::cos(th));
      s0 = cp.h - z0;
      x0 = 0.;
    }
    double s(double t) const { return std::pow(std::pow(s0, 1.5) - 1.5 * C * t, 2. / 3.); }
    double z(double t) const { return cp.h - s(t); }
    double x(double t) const
    {
      const double st = s(t), h15 = std::pow(cp.h, 1.5);
      return x0 + (A / C) * ((2. / 3.) * h15 * (std::pow(s0, 1.5) - std::pow(st, 1.5)) -
                             (s0 * s0 * s0 - st * st * st) / 3.) +
             (Cx / C) * (s0 - st);
    }
    /// time at which s reaches s_end
    double time_to(double s_end) const { return (std::pow(s0, 1.5) - std::pow(s_end, 1.5)) / (1.5 * C); }
  };

  ForceModel chute_model(double cL, double cd = 1.)
  {
    ForceModelConfig cfg  = ForceModelConfig::dissertation_model();
    cfg.dissertation.c_Lx = cfg.dissertation.c_Lz = cL;
    cfg.dissertation.c_d  = {cd, cd, cd};
    return ForceModel(cfg);
  }

  double saffman_cL(double S)
  {
    BagnoldChute::Parameters cp;
    return lift_coefficient_from_saffman_fit(S, cp.theta_deg, cp.phi, cp.I * std::sqrt(cp.phi), cp.grain, cp.g);
  }

  void expect_finite(const Trajectory &tr)
  {
    for (const Sample &s : tr.samples)
      {
        ASSERT_TRUE(isfinite(s.x) && isfinite(s.v)) << "t = " << s.t;
        for (const Vec3 &F : s.force)
          ASSERT_TRUE(isfinite(F)) << "t = " << s.t;
      }
  }
} // namespace

TEST(Integrator, ExponentialTrapezoidIsSecondOrder)
{
  // Non-stiff (kh <= 0.03) and stiff (kh = 20..170) damped tethered
  // intruders; error in z, w and v_x against the exact solution.
  struct Case
  {
    double D, eta, h0;
  };
  // stiff case: D = 0.01 gives t_d = 6e-4 while the tether relaxes at k_s/K ~ 1
  for (const Case cs : {Case{2., 0.4, 0.04}, Case{0.01, 5., 0.1}})
    {
      OscCase      c = make_oscillator(1., cs.D, cs.eta);
      const double T = 4.;
      double       prev = 0., order = 0.;
      for (double h = cs.h0; h > cs.h0 / 9.; h /= 2.)
        {
          const Trajectory tr = integrate(c.flow, c.model, c.spec, fixed(Mode::inertial, h, T));
          ASSERT_EQ(tr.event.type, EventType::end_time);
          const Sample &e   = tr.samples.back();
          const double  err = std::abs(e.x.z - c.exact.z(T)) + std::abs(e.v.z - c.exact.w(T)) +
                             std::abs(e.v.x - c.exact.vx(T));
          if (prev > 0.)
            {
              order = std::log2(prev / err);
              EXPECT_GT(order, 1.8) << "eta " << cs.eta << " h " << h << " err " << err;
              EXPECT_LT(order, 2.4) << "eta " << cs.eta << " h " << h << " err " << err;
            }
          std::cout << "  ETD2 eta = " << cs.eta << " kh = " << c.exact.k * h << ": error " << err
                    << (prev > 0. ? ", order " + std::to_string(order) : std::string()) << "\n";
          prev = err;
        }
    }
}

TEST(Integrator, OverdampedDormandPrinceIsFifthOrder)
{
  BagnoldChute::Parameters cp;
  BagnoldChute             chute(cp);
  const double             S = 2., cL = saffman_cL(S);
  const ForceModel         m = chute_model(cL);
  ChuteClosedForm          cf(cp, S, 1., cL, 1., 5.);
  IntruderSpec             spec;
  spec.intruder = {S, 1., 1.};
  spec.x0       = {0., 0., 5.};
  const double T = 1200.;
  double       prev = 0.;
  for (double h : {100., 50., 25.})
    {
      const Trajectory tr = integrate(chute, m, spec, fixed(Mode::overdamped, h, T));
      ASSERT_EQ(tr.event.type, EventType::end_time);
      const double err = std::abs(tr.samples.back().x.z - cf.z(T)) + std::abs(tr.samples.back().x.x - cf.x(T));
      if (prev > 0.)
        {
          const double order = std::log2(prev / err);
          std::cout << "  DP5 h = " << h << " error " << err << " order " << order << "\n";
          EXPECT_GT(order, 4.5);
          EXPECT_LT(order, 6.5);
        }
      prev = err;
    }
}

TEST(Integrator, ChuteClosedFormAndModesAgree)
{
  BagnoldChute::Parameters cp;
  BagnoldChute             chute(cp);
  const double             S = 2., cL = saffman_cL(S);
  const ForceModel         m = chute_model(cL);
  ChuteClosedForm          cf(cp, S, 1., cL, 1., 5.);
  ASSERT_GT(cf.C, 0.); // rises
  IntruderSpec spec;
  spec.intruder = {S, 1., 1.};
  spec.x0       = {0., 0., 5.};
  IntegratorSettings s;
  s.t_end           = 1000.;
  s.output_interval = 100.;
  s.abs_tol_x = s.abs_tol_v = s.rel_tol = 1e-9;
  s.mode                                = Mode::overdamped;
  const Trajectory od                   = integrate(chute, m, spec, s);
  s.mode                                = Mode::inertial;
  const Trajectory in                   = integrate(chute, m, spec, s);
  ASSERT_EQ(od.event.type, EventType::end_time);
  ASSERT_EQ(in.event.type, EventType::end_time);
  ASSERT_EQ(od.samples.size(), 11u);
  ASSERT_EQ(in.samples.size(), 11u);
  const FlowState f0    = chute.evaluate(spec.x0);
  const double    t_d   = S * S * S / (pi * f0.eta * S); // m / (c_d pi eta d_p), m = S^3
  const double    w0    = cf.C / std::sqrt(cf.s0);
  for (std::size_t k = 0; k < od.samples.size(); ++k)
    {
      const double t = od.samples[k].t;
      EXPECT_NEAR(od.samples[k].x.z, cf.z(t), 1e-7) << "t = " << t;
      EXPECT_NEAR(od.samples[k].x.x, cf.x(t), 1e-6 * (1. + std::abs(cf.x(t)))) << "t = " << t;
      // inertial: released without lag, it trails the terminal-velocity path
      // by about w t_d (t_d ~ 0.04 here, rise time ~ 1e3).
      EXPECT_NEAR(in.samples[k].x.z, od.samples[k].x.z, 3. * w0 * t_d + 1e-7) << "t = " << t;
      // ... and is carried by a flow slower by gdot times that offset.
      EXPECT_NEAR(in.samples[k].x.x, od.samples[k].x.x,
                  3. * w0 * t_d * f0.gdot * t + 3. * std::abs(cf.Cx / std::sqrt(cf.s0)) * t_d + 1e-6)
        << "t = " << t;
    }
  std::cout << "  chute S=2: t_d = " << t_d << ", terminal w0 = " << w0 << ", z(1000) = " << cf.z(1000.)
            << ", inertial - overdamped dz = " << in.samples.back().x.z - od.samples.back().x.z << "\n";
  // They differ by the first inertial correction: the inertial intruder
  // trails by t_d w at the current height (t_d and w both grow as it rises).
  {
    const double z_end = od.samples.back().x.z;
    const double t_d_end = S * S * S / (pi * chute.evaluate({0, 0, z_end}).eta * S);
    const double w_end   = cf.C / std::sqrt(cp.h - z_end);
    const double dz      = in.samples.back().x.z - z_end;
    EXPECT_NEAR(dz, -t_d_end * w_end, 0.05 * t_d_end * w_end);
  }
  // the drag in the output balances the other terms in the overdamped mode
  const Sample &sm = od.samples[5];
  Vec3          sum;
  for (const Vec3 &F : sm.force)
    sum += F;
  EXPECT_NEAR(norm(sum), 0., 1e-10);
}

TEST(Integrator, TetherEquilibrium)
{
  BagnoldChute::Parameters cp;
  BagnoldChute             chute(cp);
  const double             S = 2., cL = saffman_cL(S);
  ForceModelConfig         cfg = ForceModelConfig::dissertation_model();
  cfg.dissertation.c_Lx = cfg.dissertation.c_Lz = cL;
  cfg.enable(ForceTerm::tether);
  const ForceModel m(cfg);
  ChuteClosedForm  cf(cp, S, 1., cL, 1., 15.);
  const double     Fz  = cf.C * pi * S * (chute.evaluate({0, 0, 15}).eta / std::sqrt(cp.h - 15.));
  const double     zeq = 15. + Fz / cfg.tether.k_s; // (1 - phi B/D) F_gz + F_Lz = k_s (z - z0)
  IntruderSpec     spec;
  spec.intruder = {S, 1., 1.};
  spec.x0       = {0., 0., 15.};
  for (Mode mode : {Mode::inertial, Mode::overdamped})
    {
      IntegratorSettings s;
      s.mode            = mode;
      s.t_end           = 400.;
      s.output_interval = -1.;
      const Trajectory tr = integrate(chute, m, spec, s);
      ASSERT_EQ(tr.event.type, EventType::end_time);
      const Sample &e = tr.samples.back();
      EXPECT_NEAR(e.x.z, zeq, 1e-6) << name(EventType::end_time);
      EXPECT_NEAR(e.force[static_cast<int>(ForceTerm::tether)].z, -Fz, 2e-5);
      EXPECT_NEAR(e.lag.z, 0., 1e-7);
    }
}

TEST(Integrator, ExtremeParametersStableAndWithinTolerance)
{
  // S 0.5..10, D 0.01..100, eta 1e-3..1e4; the linear drag is exact, so the
  // step is limited by accuracy only: h / t_d reaches >= 1e6.
  double     max_ratio = 0.;
  const double tol     = 1e-8;
  for (double S : {0.5, 2., 10.})
    for (double D : {0.01, 1., 100.})
      for (double eta : {1e-3, 1., 1e4})
        {
          OscCase            c = make_oscillator(S, D, eta);
          IntegratorSettings s;
          s.t_end           = 5.;
          s.output_interval = -1.;
          s.abs_tol_x = s.abs_tol_v = s.rel_tol = tol;
          const Trajectory tr = integrate(c.flow, c.model, c.spec, s);
          ASSERT_EQ(tr.event.type, EventType::end_time) << S << " " << D << " " << eta;
          expect_finite(tr);
          const Sample &e  = tr.samples.back();
          const double  ez = std::abs(e.x.z - c.exact.z(5.)), ew = std::abs(e.v.z - c.exact.w(5.));
          const double  ev = std::abs(e.v.x - c.exact.vx(5.));
          // local control bounds the global error by ~ tol per step (no growth
          // for this damped problem); the velocity scale is 1 (tether offset).
          const double bound = 2. * tol * (10. + tr.accepted);
          EXPECT_LT(ez, bound) << "S " << S << " D " << D << " eta " << eta << " steps " << tr.accepted;
          EXPECT_LT(ew, bound * std::max(1., std::sqrt(c.exact.w2))) << "S " << S << " D " << D << " eta " << eta;
          EXPECT_LT(ev, bound * std::max(1., std::abs(c.exact.gdot))) << "S " << S << " D " << D << " eta " << eta;
          max_ratio = std::max(max_ratio, tr.max_step_over_relaxation);
        }
  EXPECT_GT(max_ratio, 1e6);
}

TEST(Integrator, ToleranceProportionality)
{
  OscCase c = make_oscillator(2., 1., 1.);
  double  prev = 0.;
  for (double tol : {1e-5, 1e-7, 1e-9})
    {
      IntegratorSettings s;
      s.t_end           = 5.;
      s.output_interval = -1.;
      s.abs_tol_x = s.abs_tol_v = s.rel_tol = tol;
      const Trajectory tr = integrate(c.flow, c.model, c.spec, s);
      const double     err = std::abs(tr.samples.back().x.z - c.exact.z(5.));
      EXPECT_LT(err, 2. * tol * tr.accepted) << "tol " << tol; // local control: <= tol per step
      std::cout << "  tol " << tol << ": error " << err << ", " << tr.accepted << " steps\n";
      if (prev > 0.)
        {
          EXPECT_LT(err, prev);
        }
      prev = err;
    }
}

TEST(Integrator, EventsFreeSurfaceAndBottomWall)
{
  BagnoldChute::Parameters cp;
  BagnoldChute             chute(cp);
  // Rising large intruder reaches the free surface (its top at z = h).
  {
    const double     S = 2., cL = saffman_cL(S);
    const ForceModel m = chute_model(cL);
    ChuteClosedForm  cf(cp, S, 1., cL, 1., 25.);
    IntruderSpec     spec;
    spec.intruder = {S, 1., 1.};
    spec.x0       = {0., 0., 25.};
    for (Mode mode : {Mode::overdamped, Mode::inertial})
      {
        IntegratorSettings s;
        s.mode  = mode;
        s.t_end = 1e4;
        const Trajectory tr = integrate(chute, m, spec, s);
        EXPECT_EQ(tr.event.type, EventType::reached_free_surface);
        const double t_cf = cf.time_to(0.5 * S);
        EXPECT_NEAR(tr.event.t, t_cf, (mode == Mode::overdamped ? 1e-5 : 1e-2) * t_cf);
        EXPECT_NEAR(tr.samples.back().x.z, cp.h - 0.5 * S, 1e-6);
        expect_finite(tr);
      }
  }
  // Heavy same-size intruder sinks to the base.
  {
    const ForceModel m = chute_model(0.);
    ChuteClosedForm  cf(cp, 1., 3., 0., 1., 5.);
    ASSERT_LT(cf.C, 0.);
    IntruderSpec spec;
    spec.intruder = {1., 3., 1.};
    spec.x0       = {0., 0., 5.};
    IntegratorSettings s;
    s.mode              = Mode::overdamped;
    s.t_end             = 1e4;
    const Trajectory tr = integrate(chute, m, spec, s);
    EXPECT_EQ(tr.event.type, EventType::reached_bottom_wall);
    EXPECT_NEAR(tr.event.t, cf.time_to(cp.h - 0.5), 1e-5 * cf.time_to(cp.h - 0.5));
  }
}

TEST(Integrator, EventsUndefinedFlowAndLeavingTheDomain)
{
  // Shear box whose pressure vanishes at z = 5 inside the walls: a light
  // intruder rises into p -> 0 (eta -> 0) and stops there, no NaN.
  SimpleShear::Parameters p;
  p.p0 = 5., p.dp_dz = -1., p.z_bottom = -20., p.z_top = 20.;
  SimpleShear      box(p);
  const ForceModel m = chute_model(0.);
  IntruderSpec     spec;
  spec.intruder = {1., 0.2, 1.};
  spec.x0       = {0., 0., 0.};
  for (Mode mode : {Mode::inertial, Mode::overdamped})
    {
      IntegratorSettings s;
      s.mode  = mode;
      s.t_end = 1e3;
      s.p_min = 1e-6;
      const Trajectory tr = integrate(box, m, spec, s);
      EXPECT_EQ(tr.event.type, EventType::entered_undefined_flow) << tr.event.detail;
      std::cout << "  p -> 0: " << name(tr.event.type) << " at t = " << tr.event.t << ", z = "
                << tr.samples.back().x.z << ", " << tr.accepted << " steps\n";
      EXPECT_LT(tr.samples.back().x.z, 5.);
      EXPECT_GT(tr.samples.back().x.z, 4.9);
      expect_finite(tr);
    }
  // Bounded x: carried out by the flow.
  SimpleShear::Parameters q;
  q.lateral.bounded_x = true, q.lateral.x_lo = -1., q.lateral.x_hi = 50.;
  SimpleShear flow(q);
  spec.intruder = {1., 1., 1.};
  spec.x0       = {0., 0., 10.};
  IntegratorSettings s;
  s.t_end             = 1e3;
  const Trajectory tr = integrate(flow, m, spec, s);
  EXPECT_EQ(tr.event.type, EventType::left_domain);
  EXPECT_NEAR(tr.event.t, 50., 1e-6); // u = gdot z = 1
  // Heavy intruder sinking toward the static bottom zone of a deep plate
  // shear: eta diverges there; the trajectory stays finite above z_c.
  PlaneShearVerticalGravity::Parameters pv;
  pv.H = 30., pv.V = 1.;
  PlaneShearVerticalGravity deep(pv);
  spec.intruder = {1., 3., 1.};
  spec.x0       = {0., 0., deep.static_zone_top() + 3.};
  s.t_end       = 1e4;
  for (Mode mode : {Mode::inertial, Mode::overdamped})
    {
      s.mode               = mode;
      const Trajectory trd = integrate(deep, m, spec, s);
      expect_finite(trd);
      std::cout << "  static zone (z_c = " << deep.static_zone_top() << "): " << name(trd.event.type)
                << " at t = " << trd.event.t << ", z = " << trd.samples.back().x.z << ", "
                << trd.accepted << " steps\n";
      EXPECT_GE(trd.samples.back().x.z, deep.static_zone_top());
      EXPECT_LT(trd.samples.back().x.z, spec.x0.z);
    }
}

TEST(Integrator, BadInputThrowsWithClearMessage)
{
  BagnoldChute       chute({});
  const ForceModel   m = chute_model(0.);
  IntegratorSettings s;
  auto               message = [&](IntruderSpec spec) -> std::string {
    try
      {
        integrate(chute, m, spec, s);
      }
    catch (const std::invalid_argument &e)
      {
        return e.what();
      }
    return "";
  };
  IntruderSpec spec;
  spec.x0       = {0., 0., 10.};
  spec.intruder = {0., 1., 1.};
  EXPECT_NE(message(spec).find("size ratio S"), std::string::npos);
  spec.intruder = {1., -1., 1.};
  EXPECT_NE(message(spec).find("density ratio D"), std::string::npos);
  spec.intruder = {2., 1., 1.};
  spec.x0       = {0., 0., 29.5}; // radius 1: pokes through the free surface
  EXPECT_NE(message(spec).find("outside the domain"), std::string::npos) << message(spec);
  spec.x0 = {0., 0., -3.};
  EXPECT_NE(message(spec).find("outside the domain"), std::string::npos);
  spec.x0 = {NAN, 0., 10.};
  EXPECT_NE(message(spec).find("non-finite"), std::string::npos);
  // released inside the walls but in the static zone of a plate shear
  PlaneShearVerticalGravity::Parameters pv;
  pv.H = 30., pv.V = 1.;
  PlaneShearVerticalGravity deep(pv);
  spec.intruder = {1., 1., 1.};
  spec.x0       = {0., 0., 0.5 * deep.static_zone_top()};
  EXPECT_THROW(
    {
      try
        {
          integrate(deep, m, spec, s);
        }
      catch (const std::invalid_argument &e)
        {
          EXPECT_NE(std::string(e.what()).find("undefined"), std::string::npos) << e.what();
          EXPECT_NE(std::string(e.what()).find("bed at rest"), std::string::npos) << e.what();
          throw;
        }
    },
    std::invalid_argument);
  // overdamped without drag
  ForceModelConfig nodrag;
  nodrag.enable(ForceTerm::gravity);
  s.mode = Mode::overdamped;
  spec.x0 = {0., 0., 10.};
  EXPECT_THROW(integrate(chute, ForceModel(nodrag), spec, s), std::invalid_argument);
}

TEST(Output, CsvColumnsAndStatus)
{
  BagnoldChute       chute({});
  const ForceModel   m = chute_model(saffman_cL(2.));
  IntruderSpec       spec;
  spec.intruder = {2., 1., 1.};
  spec.x0       = {0., 0., 27.};
  spec.id       = 7;
  IntegratorSettings s;
  s.t_end           = 1e4;
  s.output_interval = 10.;
  const auto trs    = integrate_many(chute, m, {spec}, s);
  std::ostringstream os, ev;
  write_trajectory_csv(os, trs, m);
  write_events_csv(ev, trs);
  std::string line;
  std::istringstream in(os.str());
  std::getline(in, line);
  EXPECT_EQ(line, "id,S,D,M,t,x,y,z,u,v,w,lag_x,lag_y,lag_z,F_gravity_x,F_gravity_y,F_gravity_z,"
                  "F_buoyancy_x,F_buoyancy_y,F_buoyancy_z,F_viscosity_lift_x,F_viscosity_lift_y,"
                  "F_viscosity_lift_z,F_stokes_drag_x,F_stokes_drag_y,F_stokes_drag_z,status");
  std::size_t rows = 0;
  std::string last;
  while (std::getline(in, line))
    {
      ++rows;
      last = line;
      EXPECT_EQ(line.rfind("7,", 0), 0u);
    }
  EXPECT_EQ(rows, trs[0].samples.size());
  EXPECT_NE(last.find("reached_free_surface"), std::string::npos);
  EXPECT_NE(ev.str().find("7,2,1,1,reached_free_surface,"), std::string::npos) << ev.str();
}

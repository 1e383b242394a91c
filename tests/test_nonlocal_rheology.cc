// The nonlocal granular fluidity law (Henann & Kamrin 2013) at a point and
// its 1D Couette reference: derivatives against finite differences, the
// homogeneous-shear (local) limit, the local limit of the Couette
// reference as A -> 0, and the creeping decay g ~ exp(-x / xi).
#include "continuum/couette_reference.h"
#include "continuum/nonlocal_couette_reference.h"
#include "continuum/rheology.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

using namespace granflow;

namespace
{
  const Grain grain{};
  NonlocalFluidityRheology law(double A = 0.48)
  {
    NonlocalFluidityRheology::Coefficients c;
    c.A = A;
    return NonlocalFluidityRheology(grain, c);
  }
} // namespace

TEST(NonlocalRheology, PointDerivativesMatchFiniteDifferences)
{
  const auto   nl = law();
  const double g_min = 1e-8, delta = 1e-3;
  // Points on both sides of mu_s (mu = G / g ~ 0.2 and ~ 0.6), without and
  // with the stress-ratio regularisation mu_eps.
  for (const double mu_eps : {0., 0.05})
  for (const double G : {0.02, 0.06})
    for (const double P : {5., 150.})
      {
        const double g = 0.1;
        const auto   q = nl.evaluate(G, P, g, g_min, delta, mu_eps);
        const auto   f = [&](double G_, double P_, double g_) {
          return nl.evaluate(G_, P_, g_, g_min, delta, mu_eps);
        };
        const double hG = 1e-6 * G, hP = 1e-6 * P, hg = 1e-6 * g;
        EXPECT_NEAR(q.df_dG, (f(G + hG, P, g).f - f(G - hG, P, g).f) / (2 * hG),
                    1e-6 * std::abs(q.df_dG) + 1e-9);
        EXPECT_NEAR(q.df_dP, (f(G, P + hP, g).f - f(G, P - hP, g).f) / (2 * hP),
                    1e-6 * std::abs(q.df_dP) + 1e-9);
        EXPECT_NEAR(q.df_dg, (f(G, P, g + hg).f - f(G, P, g - hg).f) / (2 * hg),
                    1e-6 * std::abs(q.df_dg) + 1e-9);
        EXPECT_NEAR(q.deta_dg, (f(G, P, g + hg).eta - f(G, P, g - hg).eta) / (2 * hg),
                    1e-6 * std::abs(q.deta_dg));
        EXPECT_NEAR(q.deta_dP, (f(G, P + hP, g).eta - f(G, P - hP, g).eta) / (2 * hP),
                    1e-6 * std::abs(q.deta_dP));
      }
}

TEST(NonlocalRheology, StressRatioRegularisationIsSmoothAtRest)
{
  // mu = sqrt((G / g_e)^2 + mu_eps^2): at rest (G = 0) mu = mu_eps and its
  // G-derivative vanishes; far from rest mu -> G / g_e, whatever eps the
  // flow solver uses for the viscosity (no absolute eps enters mu).
  const auto   nl = law();
  const double g = 0.1, P = 50., mu_eps = 1e-3;
  const auto   rest = nl.evaluate(0., P, g, 0., 1e-4, mu_eps);
  EXPECT_DOUBLE_EQ(rest.mu, mu_eps);
  EXPECT_DOUBLE_EQ(rest.dmu_dG, 0.);
  EXPECT_TRUE(std::isfinite(rest.df_dG));
  const auto flowing = nl.evaluate(0.05, P, g, 0., 1e-4, mu_eps);
  EXPECT_NEAR(flowing.mu, 0.5, 0.5 * 0.5 * (mu_eps / 0.5) * (mu_eps / 0.5));
}

TEST(NonlocalRheology, HomogeneousShearIsTheLocalLaw)
{
  // Uniform mu > mu_s: nabla^2 g = 0, so g = g_loc and gdot = mu g_loc,
  // which is mu = mu_s + b I with I = gdot d / sqrt(p / rho_s).
  const auto nl = law();
  for (const double mu : {0.4, 0.5, 0.7})
    {
      const double p = 80., g = nl.local_fluidity(mu, p), gdot = mu * g;
      const double I = nl.inertial_number(gdot, p);
      EXPECT_NEAR(mu, 0.3819 + 0.9377 * I, 1e-12);
      EXPECT_NEAR(nl.friction(I, p).mu, mu, 1e-12);
      // The point evaluation agrees: the source vanishes at g = g_loc.
      const auto q = nl.evaluate(gdot, p, g, 0., 0.);
      EXPECT_NEAR(q.mu, mu, 1e-12);
      EXPECT_NEAR(q.f, 0., 1e-12 * q.k * g);
      EXPECT_NEAR(q.eta * gdot, mu * p, 1e-9 * mu * p); // |tau| = mu p
    }
  EXPECT_EQ(nl.local_fluidity(0.3, 80.), 0.); // no local flow below mu_s
}

TEST(NonlocalRheology, BadParametersAreErrors)
{
  NonlocalFluidityRheology::Coefficients c;
  c.A = 0.;
  EXPECT_THROW(NonlocalFluidityRheology(grain, c), std::invalid_argument);
  c = {};
  c.fluidity_floor = 0.;
  EXPECT_THROW(NonlocalFluidityRheology(grain, c), std::invalid_argument);
  c = {};
  c.friction_smoothing = 0.1; // above the continuation start 1e-2
  EXPECT_THROW(NonlocalFluidityRheology(grain, c), std::invalid_argument);
  c = {};
  c.b = -1.;
  EXPECT_THROW(NonlocalFluidityRheology(grain, c), std::invalid_argument);
}

TEST(NonlocalCouetteReference, SmallAGivesTheLocalLaw)
{
  // xi -> 0 as A -> 0: the torque of the 1D nonlocal solution tends to the
  // torque of the local law mu = mu_s + b I (independent solver,
  // couette_reference.cc). Mesh: xi(A = 0.01) ~ 0.1 mm >> grid 2.5 um.
  CouetteGeometry geo{0.05, 0.1, 0.5, 100.};
  const auto      local_law = law();
  const CouetteReference local(local_law, geo, 0.);
  const auto             nl_small = law(0.01);
  const NonlocalCouetteReference nl(nl_small, geo, 0.);
  EXPECT_NEAR(nl.torque() / local.torque(), 1., 2e-3);
  // Close to the inner wall; near the yield radius xi diverges and even a
  // small A leaves a nonlocal correction (2 % at 0.053 m, 66 % at 0.055 m).
  for (const double r : {0.0505, 0.051, 0.052})
    EXPECT_NEAR(nl.u_theta(r) / local.u_theta(r), 1., 2e-2) << r;
  // With A = 0.48 the nonlocal flow is far from the local one: the local
  // law has a plug beyond R_y ~ 0.0556 m; the nonlocal one creeps there.
  const auto                     nl_glass = law();
  const NonlocalCouetteReference full(nl_glass, geo, 0.);
  EXPECT_LT(local.u_theta(0.065), 1e-12);
  EXPECT_GT(full.u_theta(0.065), 1e-3 * 0.5 * 0.05); // > 0.1 % of the wall speed
}

TEST(NonlocalCouetteReference, FluidityDecaysOverXiInTheCreepingZone)
{
  // Where mu < mu_s, g'' + g'/r = g / xi^2: g ~ exp(-x / xi) with the local
  // xi (WKB, xi varies slowly), away from the zero-flux outer wall.
  CouetteGeometry geo{0.05, 0.1, 0.5, 100.};
  const auto      nl = law();
  const NonlocalCouetteReference ref(nl, geo, 1e-4);
  for (const double r : {0.07, 0.075, 0.08})
    {
      const double h     = 1e-4;
      const double slope = (std::log(ref.fluidity(r + h)) - std::log(ref.fluidity(r - h))) / (2 * h);
      const double xi    = nl.cooperativity_length(ref.stress_ratio(r));
      EXPECT_LT(ref.stress_ratio(r), 0.3819);
      EXPECT_NEAR(-1. / slope / xi, 1., 0.1) << "r = " << r;
    }
  // Grid convergence of the reference itself.
  const NonlocalCouetteReference coarse(nl, geo, 1e-4, 4000);
  EXPECT_NEAR(coarse.torque() / ref.torque(), 1., 1e-5);
  EXPECT_NEAR(coarse.u_theta(0.07) / ref.u_theta(0.07), 1., 1e-3);
}

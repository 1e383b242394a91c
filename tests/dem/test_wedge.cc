// Rotational periodicity (Domain::wedge_angle, WedgeExchange) and rotating
// groups of fixed particles: a wedge is exact when a system that crosses its
// sides moves exactly like the same system turned into the wedge's interior.
#include "dem/dem_system.h"
#include "dem/wedge_exchange.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

using namespace granflow::dem;
using namespace granflow::dem::testing;

namespace
{
constexpr double wedge = M_PI / 4.0;

Domain wedge_domain()
{
  Domain d;
  d.lo = {-60.0, -60.0, -10.0};
  d.hi = {60.0, 60.0, 20.0};
  d.wedge_angle = wedge;
  return d;
}

Vec3 turned(const Vec3 &a, double angle)
{
  return rotate_about_z(a, std::cos(angle), std::sin(angle));
}

/// Components in the local (r, theta, z) frame at x.
Vec3 local(const Vec3 &a, const Vec3 &x)
{
  const double r = std::hypot(x.x, x.y);
  return rotate_about_z(a, x.x / r, -x.y / r);
}

/// A frictional cluster on a flat frictional floor, all at radius ~20: three
/// touching spheres sliding and rolling in -theta, pressed together by
/// gravity along z (the floor) and by an initial squeeze. Built at azimuth
/// `phi` (of the first sphere).
DemSystem sliding_cluster(double phi)
{
  const SpeciesTable table = SpeciesTable::from_collision({1.0}, 0.005, 0.1, 0.5);
  ParticleState p;
  // Two spheres side by side on the floor, a third resting on both. Every
  // contact starts with a definite overlap (near the equilibrium one): a
  // contact at exactly zero overlap would be decided by round-off.
  const double z0 = 0.5 - 6e-6, gap = 1.02, dr = 0.05;
  const double h = std::sqrt((1.0 - 1e-5) * (1.0 - 1e-5) - 0.25 * gap * gap - dr * dr);
  const std::vector<Vec3> at = {{20.0, 0.0, z0}, {20.0, gap, z0}, {20.0 + dr, 0.5 * gap, z0 + h}};
  for (std::size_t k = 0; k < at.size(); ++k)
    {
      p.add_particle(static_cast<std::int64_t>(k + 1), turned(at[k], phi), 0.5, 1.0, 0, false);
      // Sliding towards -theta (across the side theta = 0 when phi is small),
      // each with its own spin so that the springs load.
      p.velocity[k] = turned({0.05 * k, -2.0, 0.0}, phi);
      p.angular_velocity[k] = turned({0.5, -1.0 + k, 2.0 * k}, phi);
    }
  DemSettings s;
  s.time_step = 1e-4;
  s.gravity = {0.0, 0.0, -1.0};
  DemSystem sys(p, wedge_domain(), table, s);
  PlaneWall floor;
  floor.point = {0.0, 0.0, 0.0};
  floor.normal = {0.0, 0.0, 1.0};
  floor.constants = table(0, 0);
  sys.add_wall(floor);
  sys.set_exchange(std::make_shared<WedgeExchange>());
  return sys;
}
} // namespace

TEST(Wedge, TurnsBringPositionsIntoTheWedge)
{
  const Domain d = wedge_domain();
  for (double theta : {-3.0, -0.1, 0.0, 0.3, wedge, 1.0, 2.5, M_PI})
    {
      Vec3 x{10.0 * std::cos(theta), 10.0 * std::sin(theta), 1.0}, v{1.0, 0.0, 0.0}, w{};
      const int k = d.wedge_turns(x);
      d.turn(x, v, w, k);
      const double t = std::atan2(x.y, x.x);
      EXPECT_GE(t, -1e-12) << theta;
      EXPECT_LT(t, wedge + 1e-12) << theta;
      EXPECT_NEAR(std::fabs(theta + k * wedge - t), 0.0, 1e-12) << theta;
      EXPECT_NEAR(norm(v), 1.0, 1e-15);
    }
}

// The cluster crosses theta = 0 (and wraps to theta ~ wedge) within the run;
// its copy turned by wedge/2 stays inside. Every invariant of the motion
// (r, z, speeds and spins in the local frame, azimuth differences) agrees to
// 1e-6, as two interior copies at different azimuths do (1e-9 measured): the
// images, the turned velocities and the springs kept in the contact's local
// frame across the wraps are exact. (Springs left in the global frame at a
// wrap, turned wrongly by 45 deg, fail this by orders of magnitude.)
TEST(Wedge, CrossingTheSidesEqualsTheInteriorMotion)
{
  // The first sphere starts 0.1 from the side: within the run all three
  // cross it. Beyond ~0.7 time units the cluster's collisions amplify
  // round-off (two interior copies then differ as much as these two).
  DemSystem crossing = sliding_cluster(0.005);
  DemSystem interior = sliding_cluster(0.005 + 0.5 * wedge);
  crossing.run(6400);
  interior.run(6400);
  crossing.request_rebuild(); // wraps what crossed since the last rebuild
  crossing.step();
  interior.step();
  for (std::int64_t id = 1; id <= 3; ++id)
    {
      const Vec3 &x = crossing.particles().position[index_of(crossing, id)];
      ASSERT_GT(std::atan2(x.y, x.x), 0.5 * wedge) << "sphere " << id << " did not cross";
    }
  EXPECT_GT(crossing.n_rebuilds(), 3u);
  for (std::int64_t id = 1; id <= 3; ++id)
    {
      const auto &pc = crossing.particles(), &pi = interior.particles();
      const std::size_t a = index_of(crossing, id), b = index_of(interior, id);
      const Vec3 xa = pc.position[a], xb = pi.position[b];
      EXPECT_NEAR(std::hypot(xa.x, xa.y), std::hypot(xb.x, xb.y), 1e-7) << id;
      EXPECT_NEAR(xa.z, xb.z, 1e-7) << id;
      // Azimuths differ by wedge/2 modulo the wedge.
      const double dphi = std::remainder(std::atan2(xb.y, xb.x) - std::atan2(xa.y, xa.x) -
                                           0.5 * wedge,
                                         wedge);
      EXPECT_NEAR(dphi, 0.0, 1e-8) << id;
      for (int d = 0; d < 3; ++d)
        {
          EXPECT_NEAR(local(pc.velocity[a], xa)[d], local(pi.velocity[b], xb)[d], 1e-6) << id;
          EXPECT_NEAR(local(pc.angular_velocity[a], xa)[d],
                      local(pi.angular_velocity[b], xb)[d], 1e-6)
            << id;
        }
    }
  // The cluster is in contact throughout (the comparison tests the springs).
  EXPECT_GE(crossing.number_of_contacts(), 2u);
  EXPECT_NEAR(crossing.kinetic_energy(), interior.kinetic_energy(), 1e-6);
}

TEST(Wedge, RefusesParticlesTooCloseToTheAxis)
{
  const SpeciesTable table = SpeciesTable::from_collision({1.0}, 0.005, 0.5, 0.5);
  ParticleState p;
  p.add_particle(1, turned({1.0, 0.0, 0.0}, 0.1), 0.5, 1.0, 0, false);
  DemSystem sys(p, wedge_domain(), table, no_gravity(1e-4));
  sys.set_exchange(std::make_shared<WedgeExchange>());
  EXPECT_THROW(sys.setup(), std::invalid_argument);
  DemSystem bare(p, wedge_domain(), table, no_gravity(1e-4));
  EXPECT_THROW(bare.setup(), std::invalid_argument); // a wedge without its images
}

// A rotating ring of fixed particles stays on its circle (exact rotation, no
// outward drift) across many wraps, keeps v = Omega e_z x x, and drags a
// resting free particle along by friction.
TEST(Wedge, RotatingGroupStaysOnItsCircleAndDragsParticles)
{
  const SpeciesTable table = SpeciesTable::from_collision({1.0, 1.0}, 0.005, 0.5, 0.5);
  ParticleState p;
  const double R = 20.0;
  std::int64_t id = 1;
  for (int k = 0; k < 15; ++k) // a row of touching fixed spheres along the arc
    p.add_particle(id++, turned({R, 0.0, 0.0}, (k + 0.5) * wedge / 15.0), 0.5, 1.0, 1, true);
  p.add_particle(id, turned({R, 0.0, 0.99}, 0.5 * wedge), 0.5, 1.0, 0, false);
  DemSettings s;
  s.time_step = 1e-4;
  s.gravity = {0.0, 0.0, -1.0};
  DemSystem sys(p, wedge_domain(), table, s);
  sys.set_exchange(std::make_shared<WedgeExchange>());
  // Slow enough that friction holds the free sphere (omega^2 R << mu g).
  const double omega = 0.05;
  sys.set_group_rotation(1, omega);
  sys.run(100000); // 10 time units: 0.5 rad, 2/3 of the row wraps
  const auto &q = sys.particles();
  double r_err = 0.0, v_err = 0.0;
  for (std::size_t i = 0; i < sys.n_owned(); ++i)
    if (q.fixed[i])
      {
        r_err = std::max(r_err, std::fabs(std::hypot(q.position[i].x, q.position[i].y) - R));
        v_err = std::max(v_err, norm(q.velocity[i] - Vec3{-omega * q.position[i].y,
                                                          omega * q.position[i].x, 0.0}));
      }
  EXPECT_LT(r_err, 1e-10);
  EXPECT_LT(v_err, 1e-12);
  // The free sphere sits on the turning row (friction 0.5): it turns with it.
  const std::size_t f = index_of(sys, id);
  const Vec3 xf = q.position[f];
  const double u_theta = local(q.velocity[f], xf).y;
  EXPECT_NEAR(u_theta / (omega * std::hypot(xf.x, xf.y)), 1.0, 0.05);
}

// Plate-driven shear cell (plate_shear.h) on small cells: in steady state the
// plate's time-averaged pressure is P0 (its force balance), the bulk's
// momentum balance holds (tau_top = tau_base with vertical gravity; the
// weight goes to the base), and the velocity profile rises monotonically
// from 0 at the base to V at the plate.
#include "dem/plate_shear.h"
#include "dem/rough_wall.h"
#include "dem/binary_io.h"
#include "dem/power_voronoi.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

using namespace granflow::dem;

namespace
{
PlateShearParameters small_cell(unsigned int dim)
{
  PlateShearParameters q;
  q.dimension = dim;
  q.n_particles = 150;
  q.length_x = dim == 2 ? 15.0 : 4.0;
  q.length_y = 4.0;
  q.polydispersity = 0.2;
  q.plate_velocity = 1.0;
  q.plate_pressure = 5.0;
  q.gravity = {0.0, 0.0, -1.0};
  q.seed = 7;
  return q;
}

void check_steady_shear(const PlateShearSummary &s, double V, double P0)
{
  // Every force on the bulk is accounted for by gravity and the summed forces
  // on the base and plate groups: the bulk's momentum change over the window
  // equals their impulse (to round-off).
  EXPECT_LT(norm(s.momentum_residual), 1e-9 * P0);
  // Plate force balance: <F_z> / A = P0 (the 4 x 4 3D plate resolves it to
  // ~12 % in this short run, the 2D one to ~10 %).
  EXPECT_LT(s.P_top.ci95(), 0.15 * P0);
  EXPECT_NEAR(s.P_top.mean(), P0, 3.0 * s.P_top.ci95()) << "ci " << s.P_top.ci95();
  // Bulk momentum balance in x (g_x = 0): the shear stress the plate applies
  // reaches the base. Sampled means within their confidence interval, and the
  // exact time average (tau_base - tau_top = -momentum_rate_x) within 10 %
  // (what is left is the bulk's momentum fluctuation over a short window:
  // stick-slip at the plate in these small cells).
  EXPECT_GT(s.tau_top.mean(), 0.2 * P0) << "the plate must shear the bulk";
  EXPECT_NEAR(s.tau_top.mean(), s.tau_base.mean(), 3.0 * s.balance_x.ci95());
  EXPECT_LT(s.balance_x.ci95(), 0.25 * s.tau_top.mean());
  EXPECT_LT(std::fabs(s.momentum_rate.x), 0.1 * s.tau_top.mean());
  // ... and in z: the base carries P0 plus the bulk's weight
  // (P_base - P_top - weight = momentum_rate_z exactly).
  const double weight = s.bulk_mass / s.area;
  EXPECT_NEAR(s.P_base.mean() - s.P_top.mean(), weight, 3.0 * s.balance_z.ci95());
  EXPECT_LT(std::fabs(s.momentum_rate.z), 0.02 * weight);

  // Velocity profile: ~0 at the base, rising to ~V at the plate, monotone
  // within the bins' confidence intervals. Bins with less than one
  // particle per sample (inside the plate's rough layer) are left out.
  std::vector<const ProfileBin *> bins;
  for (const auto &b : s.profile)
    if (b.particles_per_sample >= 1.0)
      bins.push_back(&b);
  ASSERT_GE(bins.size(), 5u);
  EXPECT_LT(std::fabs(bins.front()->u_x.mean()), 0.05 * V);
  EXPECT_GT(bins.back()->u_x.mean(), 0.6 * V);
  for (std::size_t k = 0; k < bins.size(); ++k)
    {
      EXPECT_LE(bins[k]->u_x.mean(), V * 1.02) << "z = " << bins[k]->z;
      EXPECT_GE(bins[k]->u_x.mean(), -0.02 * V) << "z = " << bins[k]->z;
      if (k > 0)
        EXPECT_GE(bins[k]->u_x.mean() + bins[k]->u_x.ci95() + bins[k - 1]->u_x.ci95(),
                  bins[k - 1]->u_x.mean())
          << "profile not monotone at z = " << bins[k]->z;
    }
}
} // namespace

TEST(PlateShear, Disks2DSteadyStateBalances)
{
  const PlateShearParameters q = small_cell(2);
  PlateShearCell cell(q);
  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 150000;
  o.start_step = 40000;
  const PlateShearSummary s = run_plate_shear(cell, o);
  check_steady_shear(s, q.plate_velocity, q.plate_pressure);
  // The plate stays where it settled (no drift): mean dz/dt ~ 0.
  EXPECT_NEAR(s.plate_w.mean(), 0.0, 3.0 * s.plate_w.ci95());
}

TEST(PlateShear, Spheres3DSteadyStateBalances)
{
  const PlateShearParameters q = small_cell(3);
  PlateShearCell cell(q);
  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 120000;
  o.start_step = 50000;
  const PlateShearSummary s = run_plate_shear(cell, o);
  check_steady_shear(s, q.plate_velocity, q.plate_pressure);
}

// Horizontal gravity (along the flow, g_z = 0): no pressure gradient, so the
// base sees P0 too, and the base carries the plate's shear plus the weight.
TEST(PlateShear, HorizontalGravityMomentumBalance)
{
  PlateShearParameters q = small_cell(2);
  q.gravity = {0.1, 0.0, 0.0};
  q.plate_pressure = 10.0;
  PlateShearCell cell(q);
  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 120000;
  o.start_step = 40000;
  const PlateShearSummary s = run_plate_shear(cell, o);
  EXPECT_LT(norm(s.momentum_residual), 1e-9 * q.plate_pressure);
  EXPECT_LT(s.P_top.ci95(), 0.1 * q.plate_pressure);
  EXPECT_NEAR(s.P_top.mean(), q.plate_pressure, 3.0 * s.P_top.ci95());
  // No pressure gradient: P_base = P_top (exactly up to momentum_rate_z).
  EXPECT_NEAR(s.P_base.mean(), s.P_top.mean(), 3.0 * s.balance_z.ci95());
  EXPECT_LT(std::fabs(s.momentum_rate.z), 0.02 * q.plate_pressure);
  // The base carries the plate's shear stress plus the weight along x.
  const double gx_weight = s.bulk_mass * q.gravity.x / s.area;
  EXPECT_NEAR(s.tau_base.mean() - s.tau_top.mean(), gx_weight, 3.0 * s.balance_x.ci95());
  // Steady state: the exact window average of that balance is the bulk's
  // mean-velocity change over the window, momentum_rate_x = M dU / (A T).
  // The weight alone would change U by g_x T (0.8 here); the walls must hold
  // most of it. U has slow modes (its value at 10000-step intervals wanders
  // between 0.3 and 0.73 over 240000 steps, with the backing lattice as with
  // the flat walls), so over T = 8 the window average can be off by
  // ~0.2 gx_weight from them alone (seeds 7-10: 0.02-0.38): a bound of half
  // the weight's push, not of 5 %, which only a lucky seed met.
  EXPECT_LT(std::fabs(s.momentum_rate.x), 0.5 * gx_weight);
}

TEST(PlateShear, BadInputIsRefusedWithTheParameterNamed)
{
  auto message = [](auto change) {
    PlateShearParameters q = small_cell(2);
    change(q);
    try
      {
        validate(q);
      }
    catch (const std::invalid_argument &e)
      {
        return std::string(e.what());
      }
    return std::string();
  };
  EXPECT_NE(message([](auto &q) { q.contact.restitution = 0.0; }).find("restitution"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.contact.restitution = 1.2; }).find("restitution"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.density = -1.0; }).find("density"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.plate_pressure = 0.0; }).find("P0"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.plate_pressure = -2.0; }).find("P0"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.dimension = 4; }).find("dimension"), std::string::npos);
  EXPECT_NE(message([](auto &q) { q.length_x = 2.0; }).find("length x"), std::string::npos);
  EXPECT_EQ(message([](auto &) {}), "");
  PlateShearParameters bad = small_cell(2);
  bad.contact.restitution = -0.1;
  EXPECT_THROW(PlateShearCell{bad}, std::invalid_argument);
}

// The rough layers: random sequential addition without overlaps (periodic),
// stopped after 500 failures, covers about half the plane (the 2D jamming
// limit of RSA is 0.547; the peers' chute base has 0.47) and ~0.7 of a line
// (Renyi's limit 0.748).
TEST(RoughWall, RandomMonolayerIsDisorderedAndNonOverlapping)
{
  std::mt19937_64 rng(3);
  const double Ly = 8.9, d = 1.7;
  for (unsigned int dim : {2u, 3u})
    {
      const double Lx = dim == 3 ? 20.0 : 400.0;
      const auto c = random_monolayer(Lx, Ly, d, 0.0, dim, rng);
      for (std::size_t i = 0; i < c.size(); ++i)
        for (std::size_t j = i + 1; j < c.size(); ++j)
          {
            double dx = c[i].x - c[j].x, dy = c[i].y - c[j].y;
            dx -= Lx * std::round(dx / Lx);
            if (dim == 3)
              dy -= Ly * std::round(dy / Ly);
            EXPECT_GE(dx * dx + dy * dy, d * d);
          }
      const double coverage = dim == 3 ? c.size() * M_PI * d * d / 4.0 / (Lx * Ly)
                                       : c.size() * d / Lx;
      if (dim == 3)
        EXPECT_TRUE(coverage > 0.40 && coverage < 0.547) << coverage;
      else
        EXPECT_TRUE(coverage > 0.6 && coverage < 0.748) << coverage;
    }
}

// A tethered intruder in the cell: placed without overlaps (the bulk
// particles in its way removed), its spring force enters the momentum
// bookkeeping (residual at round-off), the reported spring force is the
// spring's (-k_s (<z> - z0)), and the lag is measured against the profile.
TEST(PlateShear, TetheredIntruderIsPlacedAndAccountedFor)
{
  PlateShearParameters q = small_cell(2);
  q.intruders.push_back(parse_intruder_spec("S=3,D=1,M=1,mode=tethered,k=200,z=5"));
  PlateShearCell cell(q);
  ASSERT_EQ(cell.intruders().size(), 1u);
  const Intruder &it = cell.intruders()[0];
  EXPECT_LT(cell.n_bulk(), q.n_particles) << "bulk particles in the intruder's way are removed";
  EXPECT_NEAR(it.radius, 1.5, 1e-12);
  EXPECT_NEAR(it.mass, 9.0, 1e-12); // a disk of diameter 3 at the density giving d = 1 mass 1
  const ParticleState &p = cell.system().particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.species[i] == PlateShearCell::bulk_species)
      {
        std::size_t k = 0;
        while (p.id[k] != it.id)
          ++k;
        Vec3 d = p.position[i] - p.position[k];
        d.x -= q.length_x * std::round(d.x / q.length_x);
        EXPECT_GE(norm(d), p.radius[i] + it.radius);
      }
  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 60000;
  o.start_step = 20000;
  const PlateShearSummary s = run_plate_shear(cell, o);
  EXPECT_LT(norm(s.momentum_residual), 1e-9 * q.plate_pressure);
  ASSERT_EQ(s.intruders.size(), 1u);
  const PlateIntruderSummary &is = s.intruders[0];
  EXPECT_NEAR(is.spring_force.mean(), -200.0 * (is.z.mean() - 5.0),
              1e-9 * std::fabs(is.spring_force.mean()) + 1e-9);
  EXPECT_LT(std::fabs(is.z.mean() - 5.0), 0.5) << "the tether holds it near z0";
  EXPECT_TRUE(std::isfinite(is.lag) && std::isfinite(is.lag_ci95));
  EXPECT_NEAR(is.lag, is.u_x.mean() - is.u_bulk, 1e-15);
  EXPECT_NEAR(is.weight_z, 9.0, 1e-12);
}

// The intruder's radical-Voronoi packing (local_packing.h) in the sheared
// 3D cell: a large intruder (S = 2) sits in a denser cell than the bulk's,
// phi_p = 1 + (phi - 1) S^c (dissertation Eq. 2.6, c = -1.2, fitted on the
// chute; ~0.81 at phi ~ 0.57, so phi_p - phi ~ 0.24), and F_b/weight =
// phi/phi_p per sample.
TEST(PlateShear, VoronoiPackingAroundATetheredIntruder)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  PlateShearParameters q = small_cell(3);
  q.length_x = q.length_y = 6.0;
  q.n_particles = 340;
  q.exclusion_distance = 1.0; // a bulk ring beyond r_p + 1 in the 6 x 6 slab
  q.intruders.push_back(parse_intruder_spec("S=2,mode=tethered,k=200,z=4.5"));
  PlateShearCell cell(q);
  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 40000;
  o.start_step = 10000;
  o.voronoi_interval = 1000;
  const PlateShearSummary s = run_plate_shear(cell, o);
  const PlateIntruderSummary &is = s.intruders[0];
  EXPECT_EQ(is.phi_p.count(), 31u);
  EXPECT_EQ(is.phi_bulk.count(), 31u);
  EXPECT_GT(is.phi_bulk.mean(), 0.5);
  EXPECT_LT(is.phi_bulk.mean(), 0.66);
  EXPECT_GT(is.phi_p.mean() - is.phi_bulk.mean(), 0.1) << "phi_p " << is.phi_p.mean();
  const double phi = is.phi_bulk.mean();
  EXPECT_NEAR(is.phi_p.mean(), 1.0 + (phi - 1.0) * std::pow(2.0, -1.2), 0.03);
  EXPECT_NEAR(is.buoyancy_over_weight.mean(), phi / is.phi_p.mean(), 0.03 * phi / is.phi_p.mean());
  std::ostringstream csv;
  write_plate_intruders(csv, s);
  EXPECT_NE(csv.str().find(",phi_p,"), std::string::npos);
  EXPECT_NE(csv.str().find(",F_b_over_weight,"), std::string::npos);
  // Disks have no 3D cells: refused, with the way out named.
  PlateShearParameters q2 = small_cell(2);
  q2.intruders.push_back(parse_intruder_spec("S=2,mode=tethered,k=200,z=4"));
  PlateShearCell disks(q2);
  try
    {
      PlateShearRun run(disks, o);
      ADD_FAILURE() << "2D Voronoi accepted";
    }
  catch (const std::invalid_argument &e)
    {
      EXPECT_NE(std::string(e.what()).find("Voronoi interval of 0"), std::string::npos) << e.what();
    }
}

// Checkpoint in the middle of the sampled shear phase and restart: the
// trajectory and every accumulated statistic continue bit for bit.
TEST(PlateShear, RestartContinuesBitForBit)
{
  PlateShearParameters q = small_cell(2);
  q.intruders.push_back(parse_intruder_spec("S=2,mode=tethered,k=100,z=4"));
  PlateShearRunOptions o;
  o.settling_steps = 3000;
  o.shear_steps = 5000;
  o.start_step = 1000;

  PlateShearCell a(q);
  PlateShearRun run_a(a, o);
  run_a.advance(a, run_a.total_steps());
  const PlateShearSummary sa = run_a.summary(a);

  const std::string path = ::testing::TempDir() + "plate_restart.ckpt";
  {
    PlateShearCell b(q);
    PlateShearRun run_b(b, o);
    run_b.advance(b, 5500);
    write_plate_checkpoint(path, b, run_b);
  }
  PlateShearRestart r = read_plate_checkpoint(path, o);
  EXPECT_EQ(r.run->steps_done(), 5500u);
  r.run->advance(*r.cell, r.run->total_steps());
  const PlateShearSummary sb = r.run->summary(*r.cell);

  const ParticleState &pa = a.system().particles(), &pb = r.cell->system().particles();
  ASSERT_EQ(pa.size(), pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i)
    {
      ASSERT_EQ(pa.id[i], pb.id[i]);
      EXPECT_EQ(pa.position[i].x, pb.position[i].x);
      EXPECT_EQ(pa.position[i].z, pb.position[i].z);
      EXPECT_EQ(pa.velocity[i].x, pb.velocity[i].x);
      EXPECT_EQ(pa.angular_velocity[i].y, pb.angular_velocity[i].y);
    }
  EXPECT_EQ(a.plate_height(), r.cell->plate_height());
  EXPECT_EQ(a.plate_vertical_velocity(), r.cell->plate_vertical_velocity());
  EXPECT_EQ(sa.P_top.mean(), sb.P_top.mean());
  EXPECT_EQ(sa.P_top.ci95(), sb.P_top.ci95());
  EXPECT_EQ(sa.tau_base.mean(), sb.tau_base.mean());
  EXPECT_EQ(sa.momentum_rate.x, sb.momentum_rate.x);
  EXPECT_EQ(sa.momentum_residual.z, sb.momentum_residual.z);
  ASSERT_EQ(sa.profile.size(), sb.profile.size());
  for (std::size_t k = 0; k < sa.profile.size(); ++k)
    {
      EXPECT_EQ(sa.profile[k].u_x.count(), sb.profile[k].u_x.count());
      if (sa.profile[k].u_x.count() > 0) // an empty bin's mean is NaN
        EXPECT_EQ(sa.profile[k].u_x.mean(), sb.profile[k].u_x.mean());
    }
  ASSERT_EQ(sb.intruders.size(), 1u);
  EXPECT_EQ(sa.intruders[0].spring_force.mean(), sb.intruders[0].spring_force.mean());
  EXPECT_EQ(sa.intruders[0].lag, sb.intruders[0].lag);
  EXPECT_EQ(sa.settled_height, sb.settled_height);

  // A changed sampling set-up is refused.
  PlateShearRunOptions other = o;
  other.sample_interval = 20;
  EXPECT_THROW(read_plate_checkpoint(path, other), CheckpointError);
}

// Intruders inserted after settling (PlateShearParameters::
// insert_intruders_after_settling): the bed settles without them, then each
// is placed at z0 in the settled bed with the overlapping bulk particles
// removed. The tethered intruder then stays at z0 within what its spring
// allows, the run does not blow up, and every force stays accounted for.
TEST(PlateShear, IntruderInsertedAfterSettlingStaysAtItsTetherHeight)
{
  PlateShearParameters q = small_cell(3);
  q.length_x = q.length_y = 5.0; // room for S = 2 (2 r_p + skin < L / 2)
  q.n_particles = 230;
  q.exclusion_distance = 1.0; // leaves bulk outside it in the 5 x 5 box (the lag)
  const double z0 = 4.0, k_s = 200.0;
  q.intruders.push_back(parse_intruder_spec("S=2,D=1,M=1,mode=tethered,k=200,z=4"));
  q.insert_intruders_after_settling = true;
  PlateShearCell cell(q);
  EXPECT_TRUE(cell.intruders_pending());
  EXPECT_EQ(cell.n_bulk(), q.n_particles) << "nothing removed before settling";
  for (std::size_t i = 0; i < cell.system().particles().size(); ++i)
    EXPECT_LT(cell.system().particles().species[i], 3u) << "no intruder in the settling bed";

  PlateShearRunOptions o;
  o.settling_steps = 40000;
  o.shear_steps = 40000;
  o.start_step = 10000;
  PlateShearRun run(cell, o);
  run.advance(cell, o.settling_steps);
  EXPECT_TRUE(cell.intruders_pending());
  const double t_settled = cell.time();
  const double h_settled = cell.plate_height();
  ASSERT_LT(z0 + 1.0, h_settled - 0.85) << "z0 must lie inside the settled bed";
  run.advance(cell, o.settling_steps + 1); // inserts, then one step
  ASSERT_FALSE(cell.intruders_pending());
  EXPECT_NEAR(cell.time(), t_settled + cell.time_step(), 1e-12) << "the clock goes on";
  EXPECT_LT(cell.n_bulk(), q.n_particles) << "bulk particles in the intruder's way are removed";
  const Intruder &it = cell.intruders()[0];
  const ParticleState &p = cell.system().particles();
  std::size_t at = p.size();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.id[i] == it.id)
      at = i;
  ASSERT_LT(at, p.size());
  EXPECT_NEAR(p.position[at].z, z0, 1e-3) << "placed at z0";
  // No overlap at placement: after one step at most what one step of the
  // bulk's settled jiggling gives.
  for (std::size_t i = 0; i < p.size(); ++i)
    if (i != at)
      {
        Vec3 d = p.position[i] - p.position[at];
        d.x -= q.length_x * std::round(d.x / q.length_x);
        d.y -= q.length_y * std::round(d.y / q.length_y);
        EXPECT_GT(norm(d) - p.radius[i] - it.radius, -1e-3) << "particle " << p.id[i];
      }

  run.advance(cell, run.total_steps());
  const PlateShearSummary s = run.summary(cell);
  EXPECT_LT(norm(s.momentum_residual), 1e-9 * q.plate_pressure);
  EXPECT_EQ(s.n_bulk, cell.n_bulk());
  ASSERT_EQ(s.intruders.size(), 1u);
  const PlateIntruderSummary &is = s.intruders[0];
  EXPECT_NEAR(is.spring_force.mean(), -k_s * (is.z.mean() - z0),
              1e-9 * std::fabs(is.spring_force.mean()) + 1e-9);
  // The spring holds it at z0 against its weight and the bed's push: the
  // mean offset is the mean net force over k_s; here a few F_gz at most
  // (placed before settling, the bed carries an intruder down by ~1 d_b,
  // plate_shear.md).
  EXPECT_LT(std::fabs(is.z.mean() - z0), 3.0 * is.weight_z / k_s + 0.05)
    << "<z> = " << is.z.mean() << ", F_sp = " << is.spring_force.mean();
  EXPECT_TRUE(std::isfinite(is.lag));
}

// A checkpoint written while intruders still wait for the end of settling:
// the restarted run inserts them at the same step and continues bit for bit.
TEST(PlateShear, RestartBeforeInsertionAfterSettlingContinuesBitForBit)
{
  PlateShearParameters q = small_cell(2);
  q.intruders.push_back(parse_intruder_spec("S=2,mode=tethered,k=100,z=4"));
  q.insert_intruders_after_settling = true;
  PlateShearRunOptions o;
  o.settling_steps = 3000;
  o.shear_steps = 3000;
  o.start_step = 1000;

  PlateShearCell a(q);
  PlateShearRun run_a(a, o);
  run_a.advance(a, run_a.total_steps());
  const PlateShearSummary sa = run_a.summary(a);

  const std::string path = ::testing::TempDir() + "plate_restart_pending.ckpt";
  {
    PlateShearCell b(q);
    PlateShearRun run_b(b, o);
    run_b.advance(b, 2500);
    ASSERT_TRUE(b.intruders_pending());
    write_plate_checkpoint(path, b, run_b);
  }
  PlateShearRestart r = read_plate_checkpoint(path, o);
  EXPECT_TRUE(r.cell->intruders_pending());
  r.run->advance(*r.cell, r.run->total_steps());
  const PlateShearSummary sb = r.run->summary(*r.cell);
  EXPECT_FALSE(r.cell->intruders_pending());
  EXPECT_EQ(a.time(), r.cell->time());
  EXPECT_EQ(a.plate_height(), r.cell->plate_height());
  EXPECT_EQ(sa.n_bulk, sb.n_bulk);
  EXPECT_EQ(sa.P_top.mean(), sb.P_top.mean());
  ASSERT_EQ(sb.intruders.size(), 1u);
  EXPECT_EQ(sa.intruders[0].z.mean(), sb.intruders[0].z.mean());
  EXPECT_EQ(sa.intruders[0].spring_force.mean(), sb.intruders[0].spring_force.mean());
}

// No bulk grain gets behind a rough layer, and none rides with the plate.
// With a backing lattice behind the monolayers (before the flat walls),
// grains sat in the bumps' gaps with their centres behind the base's centre
// plane, and the settling plate, overtaking grains that fall slower than it
// comes down, rammed one into a gap between its bumps where friction held it
// (three contacts, their normals within the friction cone of the
// horizontal): it rode with the plate, P_top = -m g / A. This cell (300
// spheres, seed 11) had such a rider for 28000 settling steps; the shipped 3D
// scene one for 21000. The flat frictionless walls through the monolayers'
// centres keep every grain's centre at least its radius in front of them.
TEST(PlateShear, NoGrainBehindARoughLayerOrRidingWithThePlate)
{
  PlateShearParameters q = small_cell(3);
  q.n_particles = 300;
  q.seed = 11;
  PlateShearCell cell(q);
  PlateShearRunOptions o;
  o.settling_steps = 60000;
  o.shear_steps = 10000;
  o.start_step = 2000;
  std::size_t behind = 0;
  std::uint64_t run_length = 0, longest_pull = 0;
  double deepest = 0.0;
  o.after_step = [&](const PlateShearCell &c, std::uint64_t) {
    const ParticleState &p = c.system().particles();
    for (std::size_t i = 0; i < c.system().n_owned(); ++i)
      if (p.species[i] == PlateShearCell::bulk_species)
        {
          const double z = p.position[i].z;
          const double beyond = std::max(-z, z - c.plate_height());
          if (beyond > 0.0)
            ++behind;
          deepest = std::max(deepest, beyond);
        }
    // The bulk pulls the plate down: a contact's dashpot at separation (a
    // fraction of t_c; a light plate leaves the bed for tens of steps), or a
    // grain hanging on it (for as long as it rides).
    run_length = c.force_on_plate().z < 0.0 ? run_length + 1 : 0;
    longest_pull = std::max(longest_pull, run_length);
  };
  const PlateShearSummary s = run_plate_shear(cell, o);
  EXPECT_EQ(behind, 0u) << "bulk particle-steps with the centre behind a rough layer's centre "
                           "plane; deepest "
                        << deepest;
  const auto t_c_steps = static_cast<std::uint64_t>(q.contact.contact_duration / cell.time_step());
  EXPECT_LT(longest_pull, 10 * t_c_steps)
    << "the bulk pulled the plate down for " << longest_pull << " steps in a row";
  EXPECT_GT(s.P_top.mean(), 0.5 * q.plate_pressure) << "the plate presses on the bed";
  EXPECT_LT(norm(s.momentum_residual), 1e-9 * q.plate_pressure);
}

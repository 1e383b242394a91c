// Radical (power) Voronoi volumes on lattices with known cells.
#include "dem/local_packing.h"
#include "dem/power_voronoi.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace granflow::dem;

namespace
{
const double pi = 3.14159265358979323846;
}

TEST(PowerVoronoi, SimpleCubicTouchingSpheres)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  // 6 x 6 x 6 touching d = 1 spheres, periodic in x and y only: the cells of
  // the middle layers are unit cubes, phi = pi/6. A small jitter of the
  // weights' positions must not matter for the unjittered lattice query.
  std::vector<Vec3> c;
  std::vector<double> r;
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i)
        {
          c.push_back({i + 0.5, j + 0.5, k + 0.5});
          r.push_back(0.5);
        }
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {6, 6, 6};
  d.periodic = {{true, true, false}};
  std::vector<std::size_t> q;
  for (std::size_t i = 0; i < c.size(); ++i)
    q.push_back(i);
  const auto v = periodic_power_cell_volumes(c, r, d, q, 2.0);
  for (std::size_t i = 0; i < c.size(); ++i)
    {
      const int layer = static_cast<int>(c[i].z);
      if (layer >= 1 && layer <= 4)
        {
          EXPECT_NEAR(v[i], 1.0, 1e-9) << i;
          EXPECT_NEAR(4.0 / 3.0 * pi * 0.125 / v[i], pi / 6.0, 1e-9);
        }
      if (layer == 0 || layer == 5)
        {
          EXPECT_TRUE(std::isinf(v[i])) << "hull cells are unbounded";
        }
    }
}

TEST(PowerVoronoi, EqualWeightsGiveOrdinaryVoronoiOfScaledLattice)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  // Equal radii: the power diagram is the ordinary Voronoi diagram, which
  // does not depend on the radius (even non-touching spheres).
  std::vector<Vec3> c;
  std::vector<double> r;
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 5; ++i)
        {
          c.push_back({1.3 * i, 1.3 * j, 1.3 * k});
          r.push_back(0.2);
        }
  const auto v = power_cell_volumes(c, r, {62}); // the centre (2,2,2)
  EXPECT_NEAR(v[0], 1.3 * 1.3 * 1.3, 1e-9);
}

TEST(PowerVoronoi, RockSaltTwoSizes)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  // Simple cubic lattice (spacing a = 1) with alternating radii R = 0.6 and
  // r = 0.4 (NaCl arrangement, R + r = a: every pair of axis neighbours
  // touches). The radical plane between touching spheres passes through
  // the contact point, so the small sphere's cell is the cube of side 2r
  // (no other plane cuts it for R >= r), V_small = 8 r^3 and phi_small = pi/6
  // whatever r; the large sphere gets the rest of the 2 a^3 per pair:
  // V_large = 2 - 8 r^3 = 1.488, phi_large = (4/3 pi R^3) / 1.488 = 0.608050.
  const double R = 0.6, rs = 0.4;
  std::vector<Vec3> c;
  std::vector<double> rad;
  const int n = 6;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        {
          c.push_back({i + 0.5, j + 0.5, k + 0.5});
          rad.push_back((i + j + k) % 2 == 0 ? R : rs);
        }
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {n, n, n};
  d.periodic = {{true, true, true}};
  std::vector<std::size_t> q;
  for (std::size_t i = 0; i < c.size(); ++i)
    q.push_back(i);
  const auto v = periodic_power_cell_volumes(c, rad, d, q, 2.5);
  double total = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    {
      total += v[i];
      if (rad[i] == rs)
        {
          EXPECT_NEAR(v[i], 8.0 * rs * rs * rs, 1e-9);
          EXPECT_NEAR(4.0 / 3.0 * pi * rs * rs * rs / v[i], pi / 6.0, 1e-9);
        }
      else
        {
          EXPECT_NEAR(v[i], 2.0 - 8.0 * rs * rs * rs, 1e-9);
          EXPECT_NEAR(4.0 / 3.0 * pi * R * R * R / v[i], 0.6080502, 1e-6);
        }
    }
  EXPECT_NEAR(total, n * n * n, 1e-7); // the cells tile the periodic box
}

TEST(LocalPacking, RockSaltAroundALargeSphere)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  // The rock-salt lattice above (cells: 8 r^3 small, 2 - 8 r^3 large),
  // periodic in x, y only; the large sphere at (2.5, 2.5, 2.5) as the
  // intruder. phi_p = 0.6080502; the bulk phi over a slab is the ratio of the
  // counted spheres' volumes to their cells': only the small ones give
  // pi/6; all in the intruder's layer (18 small, 17 large), or in three
  // layers (54 small, 53 large) give the closed forms below.
  const double R = 0.6, rs = 0.4;
  const int n = 6;
  std::vector<Vec3> c;
  std::vector<double> rad;
  std::size_t self = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        {
          if (i == 2 && j == 2 && k == 2)
            self = c.size();
          c.push_back({i + 0.5, j + 0.5, k + 0.5});
          rad.push_back((i + j + k) % 2 == 0 ? R : rs);
        }
  ASSERT_EQ(rad[self], R);
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {n, n, n};
  d.periodic = {{true, true, false}};
  const double vs = 4.0 / 3.0 * pi * rs * rs * rs, vl = 4.0 / 3.0 * pi * R * R * R;
  const double cs = 8.0 * rs * rs * rs, cl = 2.0 - cs;
  const auto small = [&](std::size_t i) { return rad[i] == rs; };
  const auto others = [&](std::size_t i) { return i != self; };
  const LocalPacking a = local_packing(c, rad, d, self, vl, 2.0, 0.5, small);
  EXPECT_NEAR(a.phi_p, 0.6080502, 1e-6);
  EXPECT_NEAR(a.phi_bulk, pi / 6.0, 1e-9);
  const LocalPacking b = local_packing(c, rad, d, self, vl, 2.0, 0.5, others);
  EXPECT_NEAR(b.phi_bulk, (18 * vs + 17 * vl) / (18 * cs + 17 * cl), 1e-9);
  const LocalPacking t = local_packing(c, rad, d, self, vl, 2.0, 1.5, others);
  EXPECT_NEAR(t.phi_bulk, (54 * vs + 53 * vl) / (54 * cs + 53 * cl), 1e-9);
  EXPECT_NEAR(t.phi_p, a.phi_p, 1e-12);
}

TEST(PowerVoronoi, RandomPackingTilesThePeriodicBox)
{
  if (!power_voronoi_available())
    GTEST_SKIP() << "built without CGAL";
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Vec3> c;
  std::vector<double> r;
  for (int i = 0; i < 400; ++i)
    {
      c.push_back({8.0 * u(rng), 8.0 * u(rng), 8.0 * u(rng)});
      r.push_back(0.2 + 0.4 * u(rng));
    }
  Domain d;
  d.lo = {0, 0, 0};
  d.hi = {8, 8, 8};
  d.periodic = {{true, true, true}};
  std::vector<std::size_t> q(c.size());
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] = i;
  const auto v = periodic_power_cell_volumes(c, r, d, q, 3.0);
  double total = 0.0;
  for (double x : v)
    {
      EXPECT_TRUE(std::isfinite(x));
      total += x;
    }
  EXPECT_NEAR(total, 512.0, 1e-6);
}

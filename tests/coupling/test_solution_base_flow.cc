// The FE-backed intruder base flow on a coarse split-bottom cell: hydrostatic
// pressure, Cartesian rotation of vectors and of the velocity gradient (with
// the hoop terms) against finite differences, the recovered grad eta and
// grad |gdot| against finite differences, and an intruder run that ends
// with a reported event.
#include "app/scene_input.h"
#include "continuum/split_bottom_scene.h"
#include "coupling/solution_base_flow.h"
#include "coupling/split_bottom_intruders.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace granflow;
using intruder::Vec3;

namespace
{
  struct Cell
  {
    dealii::ParameterHandler  prm;
    SplitBottomProblem        problem;
    coupling::AnnulusGeometry annulus;
    std::unique_ptr<coupling::SolutionBaseFlow> flow;

    explicit Cell(const std::string &dir)
    {
      declare_scene(prm, "split_bottom");
      read_scene(prm, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom.prm",
                 {"Output/Directory=" + dir, "Output/VTU=false", "Output/Verbose=false",
                  "Geometry/Radial cells=12", "Geometry/Axial cells=3",
                  "Geometry/Split refinements=1", "Solver/Global refinements=1",
                  "Solver/Adaptive cycles=0", "Regularisation/eps_hat=1e-3"});
      problem = make_split_bottom_problem(prm, MPI_COMM_WORLD);
      problem.solver->run();
      annulus.inner_radius = problem.inner_radius;
      annulus.outer_radius = problem.outer_radius;
      annulus.z_top        = problem.height;
      flow = std::make_unique<coupling::SolutionBaseFlow>(*problem.solver, problem.material,
                                                          annulus, "test");
    }
    Vec3 at(double r, double z, double theta) const
    {
      return {r * std::cos(theta), r * std::sin(theta), z};
    }
  };

  double rel(double a, double b, double scale) { return std::abs(a - b) / scale; }
} // namespace

TEST(SolutionBaseFlow, HydrostaticPressureAwayFromTheBand)
{
  const Cell   c("test_output/hydrostatic");
  const double rho_g = c.problem.material.bulk_density() * c.problem.material.grain.gravity;
  const double H     = c.problem.height;
  for (const double r : {0.025, 0.04})
    for (const double zh : {0.2, 0.5, 0.8})
      {
        const double z  = zh * H;
        const auto   pf = c.flow->cylindrical_fields(r, z);
        EXPECT_LT(std::abs(pf.grad_p[0]) / rho_g, 1e-3) << r << ' ' << z;
        EXPECT_LT(rel(pf.grad_p[1], -rho_g, rho_g), 1e-3) << r << ' ' << z;
        EXPECT_EQ(pf.grad_p[2], 0.);
        EXPECT_LT(rel(pf.p_solution, rho_g * (H - z), rho_g * H), 2e-3) << r << ' ' << z;
        // The same in Cartesian components at some angle.
        const auto s = c.flow->evaluate(c.at(r, z, 2.1));
        ASSERT_TRUE(s.defined);
        EXPECT_LT(std::abs(s.grad_p.x) / rho_g, 1e-3);
        EXPECT_LT(std::abs(s.grad_p.y) / rho_g, 1e-3);
        EXPECT_LT(rel(s.grad_p.z, -rho_g, rho_g), 1e-3);
        // div tau from the momentum balance: ~0 where the flow is hydrostatic.
        EXPECT_LT(intruder::norm(s.div_tau) / rho_g, 2e-3);
      }
}

TEST(SolutionBaseFlow, RotationGivesTheSameCylindricalComponents)
{
  const Cell c("test_output/rotation");
  for (const double r : {0.06, 0.083, 0.1})
    {
      const double z = 0.013;
      const double t0 = 0.4, t1 = t0 + M_PI / 2.;
      const auto   a = c.flow->evaluate(c.at(r, z, t0)), b = c.flow->evaluate(c.at(r, z, t1));
      ASSERT_TRUE(a.defined && b.defined);
      const auto check = [&](const Vec3 &va, const Vec3 &vb, double scale, const char *what) {
        const auto ca = coupling::to_cylindrical_components(va, t0);
        const auto cb = coupling::to_cylindrical_components(vb, t1);
        for (int k = 0; k < 3; ++k)
          EXPECT_LT(std::abs(ca[k] - cb[k]), 1e-12 * scale) << what << " component " << k;
      };
      check(a.u, b.u, 1e-3, "u");
      check(a.grad_p, b.grad_p, 1e3, "grad p");
      check(a.grad_eta, b.grad_eta, 1e9, "grad eta");
      // Rotating a by +pi/2 about z gives b: (x, y) -> (-y, x).
      EXPECT_NEAR(b.u.x, -a.u.y, 1e-15);
      EXPECT_NEAR(b.u.y, a.u.x, 1e-15);
      // Invariants of the velocity gradient survive the rotation (the raw
      // |gdot| of the solver; FlowState::gdot is the recovered one).
      const auto pf = c.flow->cylindrical_fields(r, z);
      EXPECT_NEAR(intruder::shear_rate_magnitude(a.grad_u), pf.gdot, 1e-10 * (pf.gdot + 1e-9));
      EXPECT_NEAR(intruder::shear_rate_magnitude(b.grad_u), pf.gdot, 1e-10 * (pf.gdot + 1e-9));
      EXPECT_NEAR(a.gdot, pf.gdot_recovered, 1e-12 * pf.gdot_recovered);
      // Swirl: u . e_theta = u_theta (cylindrical frame)
      EXPECT_NEAR(coupling::to_cylindrical_components(a.u, t0)[2], pf.u[2], 1e-15);
    }
}

TEST(SolutionBaseFlow, CartesianVelocityGradientMatchesFiniteDifferences)
{
  // The hoop terms: at theta = 0, du_x/dy = -u_theta/r; the FD of the rotated
  // Cartesian velocity must reproduce the whole rotated L.
  const Cell c("test_output/grad_u");
  for (const double theta : {0., 0.7})
    for (const double r : {0.05, 0.0812, 0.095})
      {
        const Vec3   x = c.at(r, 0.0117, theta);
        const auto   s = c.flow->evaluate(x);
        const double h = 1e-7;
        double       scale = 0.;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            scale = std::max(scale, std::abs(s.grad_u(i, j)));
        for (int j = 0; j < 3; ++j)
          {
            Vec3 xp = x, xm = x;
            xp[j] += h;
            xm[j] -= h;
            const Vec3 up = c.flow->evaluate(xp).u, um = c.flow->evaluate(xm).u;
            for (int i = 0; i < 3; ++i)
              EXPECT_LT(std::abs((up[i] - um[i]) / (2. * h) - s.grad_u(i, j)), 1e-5 * scale)
                << "r " << r << " theta " << theta << " du_" << i << "/dx_" << j;
          }
      }
}

TEST(SolutionBaseFlow, RecoveredGradientsMatchFiniteDifferences)
{
  const Cell c("test_output/grad_eta");
  for (const double r : {0.05, 0.078, 0.0905})
    {
      const Vec3   x = c.at(r, 0.0111, 0.3);
      const auto   s = c.flow->evaluate(x);
      const double h = 1e-7;
      const auto   eta_rec = [&](const Vec3 &y) {
        const auto cyl = coupling::to_cylindrical(y);
        return c.flow->cylindrical_fields(cyl.r, cyl.z);
      };
      // The recovered gradient is the projection of the recovered field's
      // own gradient: close to it inside a cell, not equal. The difference
      // is of the order of that gradient's jumps across the faces, which on
      // this coarse mesh (H/6 per cell) reach 20 % of |grad| (measured at
      // r = 0.05 for |gdot|).
      for (int j = 0; j < 3; ++j)
        {
          Vec3 xp = x, xm = x;
          xp[j] += h;
          xm[j] -= h;
          const auto p = eta_rec(xp), m = eta_rec(xm);
          EXPECT_LT(std::abs((p.eta_recovered - m.eta_recovered) / (2. * h) - s.grad_eta[j]),
                    0.3 * intruder::norm(s.grad_eta))
            << "r " << r << " d eta/dx_" << j;
          EXPECT_LT(std::abs((p.gdot_recovered - m.gdot_recovered) / (2. * h) - s.grad_gdot[j]),
                    0.3 * intruder::norm(s.grad_gdot))
            << "r " << r << " d gdot/dx_" << j;
        }
      // The recovered field follows the raw one (log-projection: within a
      // factor of two on this coarse mesh).
      const auto pf = c.flow->cylindrical_fields(r, 0.0111);
      EXPECT_LT(std::abs(std::log(pf.eta_recovered / pf.eta)), std::log(2.)) << r;
    }
  // Viscosity falls from the quasi-static inner region into the band: grad
  // eta points inward (-r) at the inner flank of the band near the surface.
  const auto inner = c.flow->cylindrical_fields(0.07, 0.018);
  EXPECT_LT(inner.grad_eta[0], 0.);
}

TEST(SolutionBaseFlow, RecoveredGradientsAreContinuousAcrossCellFaces)
{
  // The cell above has 6 uniform axial cells away from the split: z = H/2
  // is a face. The gradient of the recovered field jumps there; the
  // recovered gradient (which the lift is built on) must not.
  const Cell   c("test_output/grad_eta_faces");
  const double H = c.problem.height, zf = 0.5 * H, d = 1e-4 * H;
  double       largest_raw_jump = 0.;
  for (const double r : {0.03, 0.05, 0.078, 0.0905})
    {
      const auto below = c.flow->cylindrical_fields(r, zf - 1e-9 * H);
      const auto above = c.flow->cylindrical_fields(r, zf + 1e-9 * H);
      const double scale = std::hypot(below.grad_eta[0], below.grad_eta[1]);
      ASSERT_GT(scale, 0.) << r;
      for (int j = 0; j < 2; ++j)
        EXPECT_LT(std::abs(above.grad_eta[j] - below.grad_eta[j]), 1e-5 * scale)
          << "r " << r << " d eta/dx_" << j;
      // One-sided differences of the recovered value on either side.
      const auto lo = c.flow->cylindrical_fields(r, zf - d), hi = c.flow->cylindrical_fields(r, zf + d);
      const double slope_below = (below.eta_recovered - lo.eta_recovered) / d;
      const double slope_above = (hi.eta_recovered - above.eta_recovered) / d;
      largest_raw_jump = std::max(largest_raw_jump, std::abs(slope_above - slope_below) / scale);
    }
  // Proof that the face is one: the value's own slope breaks there.
  EXPECT_GT(largest_raw_jump, 1e-3);
}

TEST(SolutionBaseFlow, IntruderRunsEndWithAnEventAndWriteTheirFiles)
{
  const std::string dir = "test_output/intruders";
  std::filesystem::remove_all(dir);
  Cell c(dir);
  for (const char *mode : {"overdamped", "inertial"})
    {
      c.prm.enter_subsection("Intruders");
      c.prm.set("Integrator", std::string(mode));
      c.prm.set("End time", "300");
      c.prm.set("Release points", "0.06 0.012; 0.085 0.015; 0.1 0.005");
      // The paths and events are tested here; bands cost 20 paths each.
      c.prm.enter_subsection("Uncertainty");
      c.prm.set("Samples", "0");
      c.prm.leave_subsection();
      // Both integrators with the lift on: in this coarse cell the inertial
      // one used to stall (max_steps within 0.03 s of the release) while the
      // lift was built on the gradient of the recovered eta, which jumps
      // across cell faces. The recovered gradient is continuous.
      c.prm.enter_subsection("Dissertation");
      c.prm.set("c_Lx", "4.51");
      c.prm.set("c_Lz", "4.51");
      c.prm.leave_subsection();
      c.prm.leave_subsection();
      const auto st = coupling::parse_intruder_parameters(c.prm, c.annulus, c.problem.omega);
      const auto res = coupling::run_intruder_stage(*c.flow, st, dir, MPI_COMM_WORLD, true);
      EXPECT_EQ(res.trajectories.size() + res.refused.size(), 3u);
      EXPECT_GE(res.trajectories.size(), 2u);
      for (const auto &tr : res.trajectories)
        {
          ASSERT_GE(tr.samples.size(), 2u);
          for (const auto &s : tr.samples)
            ASSERT_TRUE(intruder::isfinite(s.x) && intruder::isfinite(s.v)) << mode;
          EXPECT_NE(tr.event.type, intruder::EventType::max_steps) << mode;
          EXPECT_NE(tr.event.type, intruder::EventType::step_size_underflow) << mode;
          if (tr.event.type == intruder::EventType::end_time)
            {
              EXPECT_NEAR(tr.samples.back().t, 300., 1e-9);
            }
          // Swirling with the flow: the angle changes, the radius stays in the cell.
          const double r = std::hypot(tr.samples.back().x.x, tr.samples.back().x.y);
          EXPECT_GT(r, c.annulus.inner_radius);
          EXPECT_LT(r, c.annulus.outer_radius);
        }
      for (const char *f : {"intruders.csv", "intruders_events.csv", "intruder_paths.vtp",
                            "intruder_paths.pvd"})
        EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
      std::ifstream in(dir + "/intruders.csv");
      std::string   header;
      std::getline(in, header);
      EXPECT_NE(header.find(",r,theta"), std::string::npos);
    }
}

TEST(SolutionBaseFlow, ReleasePointsAndScenesAreChecked)
{
  EXPECT_EQ(coupling::parse_release_points("0.07 0.015; 0.08 0.01;").size(), 2u);
  EXPECT_THROW(coupling::parse_release_points("0.07; 0.08 0.01"), std::invalid_argument);
  EXPECT_THROW(coupling::parse_release_points("0.07 0.01 3"), std::invalid_argument);
  // The Couette scene has no Intruders section.
  dealii::ParameterHandler prm;
  declare_scene(prm, "couette");
  EXPECT_THROW(read_scene(prm, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/couette.prm",
                          {"Intruders/Size ratio=2"}),
               InputError);
  // A release point outside the split-bottom cell stops the run.
  dealii::ParameterHandler sb;
  declare_scene(sb, "split_bottom");
  read_scene(sb, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom.prm",
             {"Intruders/Release points=0.2 0.01"});
  coupling::AnnulusGeometry g;
  g.inner_radius = 0.0147;
  g.outer_radius = 0.11;
  g.z_top        = 0.02;
  EXPECT_THROW(coupling::parse_intruder_parameters(sb, g, 0.01), std::invalid_argument);
  // An intruder outside the buoyancy fit's 1 <= S <= 3.2 (docs/physics.md 5)
  // stops the run here, before the flow solve, naming the range and the S;
  // the northwestern model (no B(S)) takes it.
  for (const char *S : {"0.5", "4"})
    {
      dealii::ParameterHandler p;
      declare_scene(p, "split_bottom");
      read_scene(p, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom.prm",
                 {std::string("Intruders/Size ratio=") + S});
      try
        {
          coupling::parse_intruder_parameters(p, g, 0.01);
          ADD_FAILURE() << "Size ratio " << S << " accepted";
        }
      catch (const std::invalid_argument &e)
        {
          const std::string what = e.what();
          EXPECT_NE(what.find("Intruders (Size ratio = " + std::string(S)), std::string::npos) << what;
          EXPECT_NE(what.find("S = " + std::string(S) + " lies outside [1, 3.2]"), std::string::npos)
            << what;
          EXPECT_NE(what.find("Intruders/Force model = northwestern"), std::string::npos) << what;
        }
      dealii::ParameterHandler n;
      declare_scene(n, "split_bottom");
      read_scene(n, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom.prm",
                 {std::string("Intruders/Size ratio=") + S, "Intruders/Force model=northwestern"});
      const auto st = coupling::parse_intruder_parameters(n, g, 0.01);
      // the published northwestern force, without granflow's stress reference
      EXPECT_FALSE(st.model.has(intruder::ForceTerm::nw_stress_reference));
    }
  dealii::ParameterHandler w;
  declare_scene(w, "split_bottom");
  read_scene(w, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom.prm",
             {"Intruders/Force model=northwestern", "Intruders/Northwestern/Stress reference=true"});
  EXPECT_TRUE(coupling::parse_intruder_parameters(w, g, 0.01)
                .model.has(intruder::ForceTerm::nw_stress_reference));
}

int main(int argc, char **argv)
{
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

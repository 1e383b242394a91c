// The nonlocal fluidity model in the coupled flow solver: the Couette cell
// against the independent 1D reference (nonlocal_couette_reference.cc),
// the creeping decay of g over xi, the Newton Jacobian against finite
// differences on a coarse split-bottom cell, and input errors.
#include "app/scene_input.h"
#include "continuum/couette_scene.h"
#include "continuum/flow_solver.h"
#include "continuum/split_bottom_scene.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

using namespace granflow;

namespace
{
  std::vector<std::map<std::string, double>> read_csv(const std::string &file)
  {
    std::ifstream in(file);
    std::string   line, key;
    std::getline(in, line);
    std::vector<std::string> keys;
    for (std::stringstream h(line); std::getline(h, key, ',');)
      keys.push_back(key);
    std::vector<std::map<std::string, double>> rows;
    while (std::getline(in, line))
      {
        std::map<std::string, double> row;
        std::stringstream             s(line);
        for (const auto &k : keys)
          {
            std::string v;
            std::getline(s, v, ',');
            try
              {
                row[k] = std::stod(v);
              }
            catch (...)
              {
                row[k] = NAN;
              }
          }
        rows.push_back(row);
      }
    return rows;
  }

  void run_couette_nonlocal(const std::string &dir, std::vector<std::string> extra = {})
  {
    // The uniform 16-cell mesh of the refinement study (the scene's
    // defaults are a 64-cell strip with Kelly cycles).
    std::vector<std::string> o = {"Rheology/Model=nonlocal", "Geometry/Radial cells=4",
                                  "Solver/Adaptive cycles=0", "Solver/Global refinements=2",
                                  "Regularisation/eps_hat=1e-6", "Output/Directory=" + dir,
                                  "Output/VTU=false", "Output/Verbose=false"};
    o.insert(o.end(), extra.begin(), extra.end());
    dealii::ParameterHandler prm;
    declare_scene(prm, "couette");
    read_scene(prm, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/couette.prm", o);
    run_couette(prm, MPI_COMM_WORLD);
  }
} // namespace

TEST(NonlocalSolver, CouetteMatchesTheOneDimensionalReference)
{
  // Table 6.2 grains, p = 100 Pa, Omega = 0.5 rad/s: the band at the inner
  // wall, creep beyond the local yield radius 0.0556 m, g over 6 decades.
  const std::string dir = "test_output/nonlocal_couette";
  run_couette_nonlocal(dir);
  const auto summary = read_csv(dir + "/summary.csv").at(0);
  // Refinement study (README): 1.7e-3 at 2 refinements, 2.3e-4 at 3
  // (order 2.9); 2x margin.
  EXPECT_LT(summary.at("l2_rel_u"), 3.4e-3);
  EXPECT_LT(summary.at("l2_rel_gdot"), 2e-2);
  // ... and far from its local limit mu = mu_s + b I (a rigid plug there).
  EXPECT_GT(summary.at("l2_rel_u_unregularised"), 0.3);

  const auto   profile = read_csv(dir + "/profile.csv");
  const double A = 0.48, d = 2.2e-3, mu_s = 0.3819;
  for (const auto &row : profile)
    if (row.at("g_ref") > 1e-4)
      EXPECT_NEAR(row.at("g") / row.at("g_ref"), 1., 0.06) << "r = " << row.at("r");
  // Creep: d ln g / dr = -1 / xi(mu(r)) (WKB) in the zone mu < mu_s, away
  // from the zero-flux outer wall; mu from the torque balance of the
  // reference (mu r^2 constant).
  const auto at = [&](double r) {
    std::size_t best = 0;
    for (std::size_t k = 0; k < profile.size(); ++k)
      if (std::abs(profile[k].at("r") - r) < std::abs(profile[best].at("r") - r))
        best = k;
    return profile[best];
  };
  const double mu_r2 = at(0.05).at("mu") * 0.05 * 0.05;
  for (const double r : {0.07, 0.075, 0.08})
    {
      const auto   a = at(r - 0.0025), b = at(r + 0.0025);
      const double slope = (std::log(b.at("g")) - std::log(a.at("g"))) / (b.at("r") - a.at("r"));
      const double mu    = mu_r2 / (r * r);
      ASSERT_LT(mu, mu_s);
      const double xi = A * d / std::sqrt(mu_s - mu);
      EXPECT_NEAR(-1. / slope / xi, 1., 0.1) << "r = " << r;
    }
}

TEST(NonlocalSolver, JacobianMatchesFiniteDifferencesOnASplitBottomCell)
{
  // Coarse cell, converged, then J v against central differences of the
  // residual for a random v: all couplings (u, p, g) including the
  // pressure dependence of g_loc and eta = p / g.
  dealii::ParameterHandler prm;
  declare_scene(prm, "split_bottom");
  read_scene(prm, std::string(GRANFLOW_SOURCE_DIR) + "/scenes/split_bottom_nonlocal.prm",
             {"Output/Directory=test_output/nonlocal_jacobian", "Output/VTU=false",
              "Output/Verbose=false", "Geometry/Radial cells=8", "Geometry/Axial cells=2",
              "Geometry/Split refinements=1", "Solver/Global refinements=0",
              "Solver/Adaptive cycles=0", "Regularisation/eps_hat=1e-3",
              "Solver/Newton/Tolerance=1e-6"});
  auto problem = make_split_bottom_problem(prm, MPI_COMM_WORLD);
  problem.solver->run();
  // The converged coarse cell: a band near the split at the top, the
  // fluidity positive everywhere and largest in the band, g in the VTU.
  std::vector<dealii::Point<2>> top;
  for (const double r : {0.02, 0.06, 0.08, 0.09, 0.105})
    top.emplace_back(r, 0.02 * (1. - 1e-9));
  const auto fields = problem.solver->evaluate(top);
  const auto omega  = [&](std::size_t k) { return fields[k].u[2] / (top[k][0] * 0.01); };
  EXPECT_LT(omega(0), 0.05);
  EXPECT_GT(omega(4), 0.95);
  for (const auto &f : fields)
    EXPECT_GT(f.g, 0.);
  EXPECT_GT(fields[2].g, 10. * fields[0].g);
  problem.solver->write_vtu("test_output/nonlocal_jacobian/vtu");
  std::ifstream vtu("test_output/nonlocal_jacobian/vtu/solution_0.0.vtu");
  const std::string text((std::istreambuf_iterator<char>(vtu)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("Name=\"g\""), std::string::npos);
  EXPECT_NE(text.find("Name=\"g_loc\""), std::string::npos);

  // A consistent Jacobian: the mismatch is the O(h^2) truncation error of
  // the central difference (large where |gdot| ~ eps or g ~ g_min, whose
  // curvature scales are tiny), so it falls ~100x per decade of h; a wrong
  // term would leave an h-independent floor. The fluidity rows stay
  // truncation-dominated down to h = 1e-8: in the rigidly turning zones
  // (D = 0) the stress ratio sqrt(2 D:D / g^2 + eps_hat^2) has the
  // curvature 1 / (g^2 eps_hat) (measured: 0.18, 1.8e-3, 1.8e-5 at h = 1e-6,
  // 1e-7, 1e-8); the momentum and continuity rows reach round-off by 1e-7.
  const auto e6 = problem.solver->jacobian_check(1e-6);
  const auto e7 = problem.solver->jacobian_check(1e-7);
  const auto e8 = problem.solver->jacobian_check(1e-8);
  for (unsigned int b = 0; b < 3; ++b)
    {
      if (e7[b] < 2e-6)
        {
          if (e6[b] > 1e-8)
            EXPECT_GT(e6[b] / e7[b], 30.) << "block " << b << ": " << e6[b] << ", " << e7[b];
          continue;
        }
      EXPECT_GT(e6[b] / e7[b], 30.) << "block " << b << ": " << e6[b] << ", " << e7[b];
      EXPECT_GT(e7[b] / e8[b], 30.) << "block " << b << ": " << e7[b] << ", " << e8[b];
      EXPECT_LT(e8[b], 1e-4) << "block " << b;
    }
}

TEST(NonlocalSolver, IterativeSolverMatchesTheDirectOne)
{
  // FGMRES with the fluidity block in the preconditioner converges to the
  // direct solver's discrete solution (both to the Newton tolerance).
  run_couette_nonlocal("test_output/nonlocal_direct", {"Solver/Linear solver/Type=direct"});
  run_couette_nonlocal("test_output/nonlocal_iterative", {"Solver/Linear solver/Type=iterative"});
  const auto direct    = read_csv("test_output/nonlocal_direct/summary.csv").at(0);
  const auto iterative = read_csv("test_output/nonlocal_iterative/summary.csv").at(0);
  EXPECT_NEAR(iterative.at("l2_rel_u"), direct.at("l2_rel_u"), 1e-7);
  EXPECT_NEAR(iterative.at("l2_rel_gdot"), direct.at("l2_rel_gdot"), 1e-5);
  // The outer iterations stay few (the bound: 150 per Newton step).
  EXPECT_LT(iterative.at("linear_total"), 150. * iterative.at("newton_total"));
}

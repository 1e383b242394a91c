// The flow solver on the Couette benchmark: closed forms, the semi-analytic
// mu(I) reference, convergence orders, Newton modes and failure, and
// parameter-file errors. Tolerances come from the refinement study in
// benchmarks/couette/README.md.
#include "app/scene_input.h"
#include "continuum/couette_scene.h"
#include "continuum/flow_solver.h"

#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <sstream>

using namespace granflow;

namespace
{
  const std::string scene_file = std::string(GRANFLOW_SOURCE_DIR) + "/scenes/couette.prm";

  /// Run the Couette scene as the overrides leave it; its summary.csv row.
  std::map<std::string, std::string> run_scene(std::vector<std::string> overrides,
                                               const std::string       &name)
  {
    const std::string dir = "test_output/" + name;
    overrides.push_back("Output/Directory=" + dir);
    overrides.push_back("Output/VTU=false");
    overrides.push_back("Output/Verbose=false");
    dealii::ParameterHandler prm;
    declare_scene(prm, "couette");
    read_scene(prm, scene_file, overrides);
    run_couette(prm, MPI_COMM_WORLD);
    std::ifstream in(dir + "/summary.csv");
    std::string   header, row, key, value;
    std::getline(in, header);
    std::getline(in, row);
    std::map<std::string, std::string> out;
    std::stringstream                  h(header), r(row);
    while (std::getline(h, key, ',') && std::getline(r, value, ','))
      out[key] = value;
    return out;
  }

  /// The same on the uniform meshes of the refinement studies (the scene's
  /// defaults are adaptive): 4 radial cells times 2^N, 8 around in the
  /// planar annulus. Given first, so that a test's own overrides win.
  std::map<std::string, std::string> run(std::vector<std::string> overrides,
                                         const std::string       &name)
  {
    overrides.insert(overrides.begin(), {"Geometry/Radial cells=4", "Geometry/Azimuthal cells=8",
                                         "Solver/Adaptive cycles=0"});
    return run_scene(overrides, name);
  }

  double num(const std::map<std::string, std::string> &m, const std::string &k)
  {
    return std::stod(m.at(k));
  }
} // namespace

TEST(CouetteSolver, NewtonianIsThirdOrderInBothFormulations)
{
  // Q2 velocity: L2 error O(h^3) against u = A r + B/r.
  for (const std::string f : {"axisymmetric", "planar"})
    {
      std::vector<double> e;
      for (int k : {1, 2})
        e.push_back(num(run({"Rheology/Model=newtonian", "Geometry/Formulation=" + f,
                             "Solver/Global refinements=" + std::to_string(k)},
                            "newtonian_" + f + std::to_string(k)),
                        "l2_rel_u"));
      const double order = std::log2(e[0] / e[1]);
      EXPECT_GT(order, 2.8) << f << ": errors " << e[0] << ", " << e[1];
      EXPECT_LT(e[1], 1e-4) << f;
    }
}

TEST(CouetteSolver, MuIMatchesTheSemiAnalyticReference)
{
  // eps_hat = 1e-3 on 32 radial cells: the study gives ~2e-4; 2x margin.
  const auto axi = run({"Regularisation/eps_hat=1e-3", "Solver/Global refinements=3"}, "mui_axi");
  EXPECT_LT(num(axi, "l2_rel_u"), 4e-4);
  EXPECT_LT(num(axi, "l2_rel_gdot"), 1e-2);
  // The regularised law converges to the unregularised one as eps -> 0.
  EXPECT_LT(num(axi, "l2_rel_u_unregularised"), 5e-3);
  // The plug beyond the yield radius is reported as ill-posed (I -> 0).
  EXPECT_GT(num(axi, "ill_posed_fraction"), 0.);
}

TEST(CouetteSolver, ShippedSceneMeetsItsAccuracy)
{
  // scenes/couette.prm as shipped (its declared mesh and adaptivity): the
  // relative L2 error of u_theta against the eps_hat reference is ~2e-7.
  const auto m = run_scene({}, "shipped");
  EXPECT_LT(num(m, "l2_rel_u"), 1e-6);
  EXPECT_LT(num(m, "max_rel_u"), 1e-6);
}

TEST(CouetteSolver, ExactNewtonNeedsAtMostEightIterationsPerStage)
{
  // eps_hat from 1 down to 1e-4 by sqrt(10).
  const auto r = run({"Regularisation/eps_hat=1e-4", "Regularisation/eps_hat factor=3.16227766",
                      "Solver/Global refinements=3"},
                     "per_stage");
  EXPECT_LE(num(r, "newton_max_per_stage"), 8.);
}

TEST(CouetteSolver, MuIObservedOrderOnACheapPair)
{
  std::vector<double> e;
  for (int k : {2, 3})
    e.push_back(num(run({"Regularisation/eps_hat=1e-2", "Solver/Global refinements=" +
                                                            std::to_string(k)},
                        "order" + std::to_string(k)),
                    "l2_rel_u"));
  // Smooth (regularised) solution, Q2: close to third order once resolved.
  EXPECT_GT(std::log2(e[0] / e[1]), 2.0) << e[0] << " " << e[1];
}

TEST(CouetteSolver, ExactJacobianNeedsFewerIterationsThanZeroed)
{
  // One stage at eps_hat = 0.1, where the zeroed (Picard-like) iteration
  // still converges in a few hundred iterations.
  const std::vector<std::string> common = {"Regularisation/eps_hat=1e-1",
                                           "Solver/Global refinements=2",
                                           "Solver/Newton/Max iterations=600"};
  auto exact = common, zeroed = common;
  exact.push_back("Solver/Newton/Jacobian=exact");
  zeroed.push_back("Solver/Newton/Jacobian=zeroed");
  const auto e = run(exact, "jac_exact"), z = run(zeroed, "jac_zeroed");
  EXPECT_LE(num(e, "newton_max_per_stage"), 12.);
  EXPECT_GT(num(z, "newton_total"), 5. * num(e, "newton_total"));
  // Both converge to the same discrete solution.
  EXPECT_NEAR(num(e, "l2_rel_u"), num(z, "l2_rel_u"), 1e-6);
}

TEST(CouetteSolver, NewtonFailureIsAClearError)
{
  try
    {
      run({"Regularisation/eps_hat=1e-4", "Solver/Newton/Max iterations=2",
           "Solver/Global refinements=1"},
          "failure");
      FAIL() << "Newton should not converge in 2 iterations";
    }
  catch (const NewtonFailure &e)
    {
      EXPECT_NE(std::string(e.what()).find("did not converge"), std::string::npos) << e.what();
    }
  // The history up to the failure is still written.
  EXPECT_TRUE(std::filesystem::exists("test_output/failure/newton_history.csv"));
}

namespace
{
  std::string input_error(const std::string &text, const std::vector<std::string> &overrides = {})
  {
    // One file per input: ctest may run these tests in parallel.
    std::string key = text;
    for (const auto &o : overrides)
      key += o;
    const std::string file = "test_output/bad_" + std::to_string(std::hash<std::string>{}(key)) + ".prm";
    std::filesystem::create_directories("test_output");
    std::ofstream(file) << text;
    try
      {
        dealii::ParameterHandler prm;
        declare_scene(prm, detect_scene(file, overrides));
        read_scene(prm, file, overrides);
      }
    catch (const InputError &e)
      {
        return e.what();
      }
    return "";
  }
} // namespace

TEST(SceneInput, MisspelledEntryNamesItsLine)
{
  const std::string msg =
    input_error("set Scene = couette\nsubsection Geometry\n  set Inner radus = 0.05\nend\n");
  EXPECT_NE(msg.find("Inner radus"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3"), std::string::npos) << msg; // the line number
}

TEST(SceneInput, SectionsOfStagesTheSceneDoesNotHaveAreErrors)
{
  const std::string msg =
    input_error("set Scene = couette\nsubsection Intruders\n  set Size ratio = 2\nend\n");
  EXPECT_NE(msg.find("Intruders"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2"), std::string::npos) << msg;
}

TEST(SceneInput, BadValuesAndOverridesAreErrors)
{
  EXPECT_NE(input_error("set Scene = couette\n", {"Material/Particle density=-1"}).find("-1"),
            std::string::npos);
  EXPECT_NE(input_error("set Scene = couette\n", {"Rheology/mu_I/mu_z=0.3"}).find("mu_z"),
            std::string::npos);
  EXPECT_NE(input_error("set Scene = chute_of_doom\n").find("unknown scene"), std::string::npos);
  EXPECT_NE(input_error("subsection Geometry\nend\n").find("Scene"), std::string::npos);
  EXPECT_EQ(input_error("set Scene = couette\n", {"Rheology/mu_I/mu_s=0.38"}), "");
}

TEST(SceneInput, JsonScenesReadLikePrmScenes)
{
  std::filesystem::create_directories("test_output");
  std::ofstream("test_output/scene.json")
    << R"({ "Scene": "couette", "Geometry": { "Inner radius": "0.04" } })";
  dealii::ParameterHandler prm;
  declare_scene(prm, detect_scene("test_output/scene.json", {}));
  read_scene(prm, "test_output/scene.json", {"Geometry/Outer radius=0.2"});
  prm.enter_subsection("Geometry");
  EXPECT_EQ(prm.get_double("Inner radius"), 0.04);
  EXPECT_EQ(prm.get_double("Outer radius"), 0.2);
  prm.leave_subsection();

  std::ofstream("test_output/bad.json")
    << R"({ "Scene": "couette", "Geometry": { "Inner radus": "0.04" } })";
  dealii::ParameterHandler bad;
  declare_scene(bad, "couette");
  try
    {
      read_scene(bad, "test_output/bad.json", {});
      FAIL() << "a misspelled JSON entry must be an error";
    }
  catch (const InputError &e)
    {
      EXPECT_NE(std::string(e.what()).find("Inner radus"), std::string::npos) << e.what();
    }
}

int main(int argc, char **argv)
{
  dealii::Utilities::MPI::MPI_InitFinalize mpi(argc, argv, 1);
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}

// The head-recon command-line tool, run as a separate process: exit codes and messages.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>

#include "head_recon/io.h"
#include "helpers/cli.h"
#include "helpers/meshes.h"

using namespace head_recon;

using test::CliResult;
using test::expect_bad_input;
using test::run_cli;
using test::slurp;

TEST(Cli, VersionAndHelpSucceed) {
  const CliResult v = run_cli("version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("head-recon 0."), std::string::npos) << v.out;
  EXPECT_NE(v.out.find("Embree"), std::string::npos) << v.out;
  const CliResult h = run_cli("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("register"), std::string::npos);
}

TEST(Cli, NoArgumentsAndUnknownCommandAreBadInput) {
  EXPECT_EQ(run_cli("").code, 2);
  expect_bad_input(run_cli("frobnicate"), "unknown command 'frobnicate'");
  expect_bad_input(run_cli("info a.obj --bogus"), "--bogus");
}

TEST(Cli, InfoReportsCountsAndBoundaryLoops) {
  const std::string path = test::temp_path(".obj");
  save_mesh(path, test::make_grid(4, 3, true));
  const CliResult r = run_cli("info " + path + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["n_vertices"], 20);
  EXPECT_EQ(j["n_faces"], 12);
  EXPECT_EQ(j["n_quads"], 12);
  EXPECT_EQ(j["boundary_loops"], 1);
  EXPECT_EQ(j["non_manifold_edges"], 0);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["file"], path);
}

TEST(Cli, InfoOnMissingOrBrokenFileNamesTheFile) {
  expect_bad_input(run_cli("info /nonexistent/scan.ply"), "/nonexistent/scan.ply");
  const std::string bad = test::write_text(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
  expect_bad_input(run_cli("info " + bad), bad);
  const std::string nan = test::write_text(".obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  expect_bad_input(run_cli("info " + nan), nan);
}

TEST(Cli, RegisterRecoversASimilarityTransform) {
  const Mesh target = test::make_ellipsoid(24, 16, 0.08, 0.11, 0.1);
  Mesh source = target;
  const Eigen::Matrix3d R = Eigen::Quaterniond(0.3, -0.5, 0.7, 0.2).normalized().toRotationMatrix();
  const double s = 1000.0;
  const Eigen::RowVector3d t(12.0, -40.0, 300.0);
  source.V = (s * (target.V * R.transpose())).rowwise() + t;
  const std::string src = test::temp_path(".ply"), dst = test::temp_path(".obj"), out = test::temp_path(".ply");
  save_mesh(src, source);
  save_mesh(dst, target);
  nlohmann::json pairs = {{"source", nlohmann::json::array()}, {"target", nlohmann::json::array()}};
  for (int i : {0, 17, 40, 99, 150, 200}) {
    pairs["source"].push_back({source.V(i, 0), source.V(i, 1), source.V(i, 2)});
    pairs["target"].push_back({target.V(i, 0), target.V(i, 1), target.V(i, 2)});
  }
  const std::string pairs_path = test::write_text(".json", pairs.dump());
  const std::string report = test::temp_path(".json");
  const CliResult r = run_cli("register --source " + src + " --target " + dst + " --pairs " + pairs_path +
                              " --out " + out + " --report " + report);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(report));
  EXPECT_NEAR(j["scale"].get<double>(), 1.0 / s, 1e-12);
  EXPECT_LT(j["rms_residual"].get<double>(), 1e-9);
  const Mesh registered = load_mesh(out);
  EXPECT_LT((registered.V - target.V).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Cli, RegisterRejectsBadPairs) {
  const std::string mesh = test::temp_path(".obj");
  save_mesh(mesh, test::make_tetrahedron());
  const std::string out = test::temp_path(".ply");
  const std::string not_json = test::write_text(".json", "{ this is not json");
  expect_bad_input(run_cli("register --source " + mesh + " --target " + mesh + " --pairs " + not_json +
                           " --out " + out),
                   not_json);
  const std::string collinear = test::write_text(
      ".json", R"({"source": [[0,0,0],[1,0,0],[2,0,0]], "target": [[0,0,0],[1,0,0],[2,0,0]]})");
  expect_bad_input(run_cli("register --source " + mesh + " --target " + mesh + " --pairs " + collinear +
                           " --out " + out),
                   collinear);
  expect_bad_input(run_cli("register --source " + mesh + " --target " + mesh + " --out " + out), "--pairs");
}

TEST(Cli, DistanceOfAMeshToItselfIsZero) {
  const std::string path = test::temp_path(".ply");
  save_mesh(path, test::make_icosphere(3));
  const CliResult r = run_cli("distance " + path + " " + path + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_LT(j["a_to_b"]["max"].get<double>(), 1e-12);
  EXPECT_LT(j["b_to_a"]["max"].get<double>(), 1e-12);
}

TEST(Cli, SubdivideWritesExactCounts) {
  const std::string in = test::temp_path(".off"), out = test::temp_path(".obj");
  save_mesh(in, test::make_icosphere(1));  // 42 vertices, 120 edges, 80 faces
  const CliResult r = run_cli("subdivide " + in + " " + out + " --levels 2 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = load_mesh(out);
  EXPECT_EQ(m.V.rows(), 642);
  EXPECT_EQ(m.F.rows(), 1280);
  expect_bad_input(run_cli("subdivide " + in + " " + out + " --levels many"), "--levels");
}

TEST(Cli, SubdivideUsesCatmullClarkForQuads) {
  const std::string in = test::temp_path(".obj"), out = test::temp_path(".obj");
  save_mesh(in, test::make_cube_quads());
  const CliResult r = run_cli("subdivide " + in + " " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  const Mesh m = load_mesh(out);
  EXPECT_EQ(m.V.rows(), 26);
  EXPECT_EQ(m.F.rows(), 24);
  EXPECT_EQ(m.F.cols(), 4);
}

// Gridded fields from the command line: `drift field sample` writes a series that
// `drift run` advects in (close to the analytic run), the shipped gyre scene runs, and bad
// grid input stops before anything is written, with exit code 2 and the problem named.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "cli.hpp"

namespace {

namespace fs = std::filesystem;
using drift::test::Result;

/// x and y by id from a particles CSV (id,x,y,...).
std::map<long long, std::pair<double, double>> positions(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::map<long long, std::pair<double, double>> p;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string id, x, y;
    std::getline(ss, id, ',');
    std::getline(ss, x, ',');
    std::getline(ss, y, ',');
    p[std::stoll(id)] = {std::stod(x), std::stod(y)};
  }
  return p;
}

class GridCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drift-grid-cli-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = path("s.toml");
    std::ofstream(scene_) << "[particles]\ncount = 300\n[field]\ntype = \"vortex\"\nperiod = 4.0\n"
                             "[time]\ndt = 0.01\nsteps = 200\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
  std::string scene_;
};

std::string mpirun(int np) {
  return std::string(MPIEXEC) + " -np " + std::to_string(np) + " " + DRIFT_BIN;
}

}  // namespace

TEST_F(GridCli, SampledSeriesRunsCloseToTheAnalyticField) {
  const Result s = drift::test::drift("field sample " + scene_ + " --nx 129 --ny 129 --frames 17 --every 0.125 --out " +
                                      path("v/vortex.pvd"));
  ASSERT_EQ(s.code, 0) << s.output;
  EXPECT_NE(s.output.find("wrote " + path("v/vortex.pvd") + ": field.type = \"vortex\" on 129 x 129 nodes, 17 frame(s)"),
            std::string::npos)
      << s.output;
  EXPECT_TRUE(fs::exists(path("v/vortex_0016.vti")));
  const Result a = drift::test::shell(mpirun(2) + " run " + scene_ + " --out " + path("a") +
                                      " --set output.final_csv=final.csv");
  ASSERT_EQ(a.code, 0) << a.output;
  const Result g = drift::test::shell(mpirun(3) + " run " + scene_ + " --out " + path("g") +
                                      " --set output.final_csv=final.csv --set field.type=grid --set field.file=v/vortex.pvd"
                                      " --set field.interpolation=cubic");
  ASSERT_EQ(g.code, 0) << g.output;
  EXPECT_NE(g.output.find("drift: field: grid [0, 1] x [0, 1] (129 x 129 nodes), 17 frames from t = 0.000000 to "
                          "2.000000, 1.0 MiB per rank held (with the frames read ahead)"),
            std::string::npos)
      << g.output;
  const auto pa = positions(path("a/final.csv")), pg = positions(path("g/final.csv"));
  ASSERT_EQ(pa.size(), 300u);
  ASSERT_EQ(pg.size(), 300u);
  double worst = 0;
  for (const auto& [id, p] : pa) worst = std::fmax(worst, std::hypot(p.first - pg.at(id).first, p.second - pg.at(id).second));
  EXPECT_LT(worst, 2e-3) << "frames every 1/8 and 129^2 nodes";
  EXPECT_GT(worst, 0.0);
  // The resolved scene names the file by its absolute path, so a restart from OUT finds it.
  std::ifstream cfg(path("g/config.toml"));
  std::stringstream text;
  text << cfg.rdbuf();
  EXPECT_NE(text.str().find("file = '" + path("v/vortex.pvd") + "'"), std::string::npos) << text.str();
}

TEST_F(GridCli, ShippedGyreSceneRuns) {
  const Result r = drift::test::shell(mpirun(2) + " run " + std::string(DRIFT_DATA) +
                                      "/scenes/gyre_grid.toml --out " + path("gyre") +
                                      " --set time.steps=20 --set viz.every=0 --set output.final_csv=final.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto p = positions(path("gyre/final.csv"));
  EXPECT_EQ(p.size(), 20000u);
  for (const auto& [id, q] : p) {
    ASSERT_GE(q.first, 0.0);
    ASSERT_LE(q.first, 2.0);
  }
}

TEST_F(GridCli, PlanLeavesOutTheDtTheEngineRefuses) {
  // Frames every 0.05: one step of 0.5/3 spans 4 intervals, more than the engine holds. The
  // walk and rk45's try at 8 x dt both meet it; the plan goes on without that dt.
  const Result r = drift::test::drift("plan " + std::string(DRIFT_DATA) +
                                      "/scenes/gyre_grid.toml --backend omp --pilot-particles 16 --set "
                                      "particles.count=200 --set time.dt=0.02 --set time.steps=25 --set "
                                      "accuracy.tolerance=1e-2");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("not tried: dt 0.1667: field: one launch of steps spans 4 frame intervals of the series, "
                          "at most 3 are held at once"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("recommended: "), std::string::npos) << r.output;
}

TEST_F(GridCli, BadGridInputWritesNothing) {
  const auto expect_bad = [&](const std::string& sets, const std::string& message) {
    const Result r = drift::test::shell(mpirun(2) + " run " + scene_ + " --out " + path("out") + " " + sets);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("drift: error: " + message), std::string::npos) << "expected: " << message << "\ngot: " << r.output;
    EXPECT_FALSE(fs::exists(path("out")));
  };
  expect_bad("--set field.type=grid", scene_ +
                                          ": field.type = \"grid\" needs field.file (a .vti or .pvd file), or the "
                                          "grid given in code (drift/grid.hpp)");
  expect_bad("--set field.type=grid --set field.file=none.pvd", "field.file '" + path("none.pvd") + "': no such file");
  ASSERT_EQ(drift::test::drift("field sample " + scene_ + " --nx 9 --ny 9 --frames 3 --every 0.5 --out " +
                               path("short.pvd"))
                .code,
            0);
  expect_bad("--set field.type=grid --set field.file=short.pvd",
             "field.file '" + path("short.pvd") +
                 "': the run's times 0 to 2 (time.t0 + time.steps x time.dt) are not all within the series' frames: "
                 "the first frame is at 0, the last at 1");
  expect_bad("--set field.type=grid --set field.file=short.pvd --set time.steps=50 --set domain.hi=[1.5,1]",
             "field.file '" + path("short.pvd") +
                 "': the grid [0, 1] x [0, 1] (9 x 9 nodes) does not cover the domain [0, 1.5] x [0, 1]");
}

TEST_F(GridCli, FieldSampleRefusesBadArguments) {
  const auto expect = [&](const std::string& args, const std::string& message) {
    const Result r = drift::test::drift("field sample " + scene_ + " " + args);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("drift: error: field sample: " + message), std::string::npos) << r.output;
  };
  expect("--nx 1 --ny 9 --out " + path("a.vti"), "--nx and --ny must be at least 2 (got 1 x 9)");
  expect("--nx 9 --ny 9 --frames 3 --out " + path("a.pvd"), "--frames 3 needs --every (the time between frames, > 0)");
  expect("--nx 9 --ny 9 --out " + path("a.csv"),
         "--out must name a .vti or .vtkhdf file (one frame) or a .pvd file (a series; got '" + path("a.csv") + "')");
  expect("--nx 9 --ny 9 --frames 2 --every 1 --out " + path("a.vti"),
         "2 frames need a .pvd file for --out (got '" + path("a.vti") + "')");
  EXPECT_FALSE(fs::exists(path("a.vti")));
}

#ifdef DRIFT_HAVE_HDF5
// The same field as .vti frames and as .vtkhdf frames (HDF5) gives the same run, bit for bit.
TEST_F(GridCli, VtkhdfFramesRunAsVtiFramesDo) {
  for (const char* format : {"vti", "vtkhdf"}) {
    const Result s = drift::test::drift("field sample " + scene_ + " --nx 33 --ny 33 --frames 3 --every 1 --format " +
                                        format + " --out " + path(std::string(format) + "/v.pvd"));
    ASSERT_EQ(s.code, 0) << s.output;
    const Result r = drift::test::shell(mpirun(2) + " run " + scene_ + " --out " + path(std::string("run-") + format) +
                                        " --set output.final_csv=final.csv --set field.type=grid --set field.file=" +
                                        format + "/v.pvd");
    ASSERT_EQ(r.code, 0) << r.output;
  }
  EXPECT_TRUE(fs::exists(path("vtkhdf/v_0002.vtkhdf")));
  const auto a = positions(path("run-vti/final.csv")), b = positions(path("run-vtkhdf/final.csv"));
  ASSERT_EQ(a.size(), 300u);
  EXPECT_EQ(a, b);
}
#endif

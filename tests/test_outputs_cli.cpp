// What `drift run` does with its output directory and file names (docs/OUTPUT.md "The
// output directory"), and the CLI's messages for mistyped input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli.hpp"

namespace {

namespace fs = std::filesystem;

using drift::test::drift;
using drift::test::Result;

class Outputs : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drift-outputs-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = (dir_ / "s.toml").string();
    std::ofstream(scene_) << "[particles]\ncount = 16\n[time]\nsteps = 4\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string out() const { return (dir_ / "out").string(); }
  Result run(const std::string& extra) const { return drift("run " + scene_ + " --out " + out() + " " + extra); }
  static std::size_t lines(const std::string& path) {
    std::ifstream in(path);
    std::size_t n = 0;
    for (std::string l; std::getline(in, l);) ++n;
    return n;
  }
  fs::path dir_;
  std::string scene_;
};

const std::string kCsvs = "--set output.initial_csv=initial.csv --set output.final_csv=sub/final.csv";
#ifdef DRIFT_HAVE_HDF5
const std::string kSnapshots = " --set output.h5_every=2";
#else
const std::string kSnapshots;
#endif

TEST_F(Outputs, ASecondRunIntoTheSameDirectoryIsRefusedAndWritesNothing) {
  ASSERT_EQ(run(kCsvs).code, 0);
  const auto before = fs::last_write_time(out() + "/summary.json");
  const Result r = run("--set particles.count=8");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift: error: output directory '" + out() +
                          "' holds an earlier run's outputs (config.toml, summary.json, balance.csv, "
                          "initial.csv, …): give --overwrite to replace them (drift removes only its own "
                          "files), --restart to continue that run, or another --out"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(fs::last_write_time(out() + "/summary.json"), before);
  EXPECT_EQ(lines(out() + "/sub/final.csv"), 17u);
}

TEST_F(Outputs, OverwriteRemovesOnlyDriftsOwnFiles) {
  ASSERT_EQ(run(kCsvs + kSnapshots).code, 0);
  std::ofstream(out() + "/notes.txt") << "mine\n";
  std::ofstream(out() + "/sub/keep.dat") << "mine\n";
  fs::create_directories(out() + "/frames");
  std::ofstream(out() + "/frames/frame_000002.png") << "an old frame";
  std::ofstream(out() + "/frames/cover.png") << "mine";
  const Result r = run("--overwrite --set particles.count=8 --set output.final_csv=final8.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  // The earlier run's files are gone (its CSVs by the names its config.toml gave) ...
  for (const char* gone : {"initial.csv", "sub/final.csv", "particles.h5part", "particles.xdmf2",
                           "frames/frame_000002.png"})
    EXPECT_FALSE(fs::exists(out() + "/" + gone)) << gone;
  // ... the new run's are there, and nothing else was touched.
  EXPECT_EQ(lines(out() + "/final8.csv"), 9u);
  for (const char* kept : {"notes.txt", "sub/keep.dat", "frames/cover.png"})
    EXPECT_TRUE(fs::exists(out() + "/" + kept)) << kept;
}

TEST_F(Outputs, ADirectoryWithoutDriftFilesIsUsedAsItIs) {
  fs::create_directories(out());
  std::ofstream(out() + "/notes.txt") << "mine\n";
  ASSERT_EQ(run("").code, 0);
  EXPECT_TRUE(fs::exists(out() + "/notes.txt"));
  EXPECT_TRUE(fs::exists(out() + "/summary.json"));
}

TEST_F(Outputs, OverwriteAndRestartExcludeEachOther) {
  const Result r = run("--overwrite --restart " + out());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--restart excludes --overwrite"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out()));
}

TEST_F(Outputs, AbsoluteCsvPathsAreUsedAsGiven) {
  const std::string abs = (dir_ / "elsewhere" / "final.csv").string();
  fs::create_directories(dir_ / "elsewhere");
  const Result r = run("--set output.final_csv=" + abs);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(lines(abs), 17u);
  EXPECT_FALSE(fs::exists(out() + "/" + abs));
}

}  // namespace

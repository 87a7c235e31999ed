// Checkpoints and restarts of the drift executable (a build with HDF5): a restart ends
// bit for bit where the uninterrupted run does, bad checkpoints are refused, a full disk
// or a write that fails on one rank keeps the last complete checkpoint, and the snapshots
// have their documented layout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;

using drift::test::Cli;
using drift::test::drift;
using drift::test::Result;
using drift::test::shell;
using drift::test::slurp;


class Restart : public Cli {
 protected:
  void SetUp() override {
    Cli::SetUp();
    write(scene_,
          "[particles]\ncount = 2000\nmean = [0.3, 0.7]\nsigma = 0.08\n[field]\ntype = \"vortex\"\n"
          "[time]\nsteps = 12\n[output]\nprogress_seconds = 0\n");
    run_ = (dir_ / "run").string();
  }
  /// A run of `steps` steps with a checkpoint every 2 into run_.
  void checkpointed(int steps) {
    const Result r = drift("run " + scene_ + " --out " + run_ + " --set time.steps=" + std::to_string(steps) +
                           " --set checkpoint.every=2 --set checkpoint.keep=3");
    ASSERT_EQ(r.code, 0) << r.output;
  }
  std::string ckpt(int step) const {
    char name[64];
    std::snprintf(name, sizeof name, "/checkpoints/checkpoint_%012d.h5", step);
    return run_ + name;
  }
  std::string run_;
};

TEST_F(Restart, ContinuesBitForBit) {
  const Result whole = drift("run " + scene_ + " --out " + out() + " --set output.final_csv=f.csv");
  ASSERT_EQ(whole.code, 0) << whole.output;
  checkpointed(6);
  const Result r = drift("run " + scene_ + " --out " + run_ + " --restart " + run_ +
                         "/checkpoints --set output.final_csv=f.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("restarting from " + ckpt(6) + ": step 6, 2000 particles"), std::string::npos)
      << r.output;
  EXPECT_EQ(slurp(out() + "/f.csv"), slurp(run_ + "/f.csv"));
  // balance.csv covers the whole run: steps 0..12.
  std::ifstream in(run_ + "/balance.csv");
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 1 + 13);
}

TEST_F(Restart, BadCheckpointsAreRefusedAndNothingIsWritten) {
  checkpointed(4);
  const std::string good = ckpt(4), trunc = (dir_ / "trunc.h5").string(), text = (dir_ / "text.h5").string(),
                    empty = (dir_ / "empty").string();
  {
    const std::string bytes = slurp(good);
    std::ofstream(trunc, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  write(text, "not an HDF5 file\n");
  fs::create_directories(empty);
  const auto before = fs::last_write_time(good);
  const struct {
    std::string restart, extra, message;
  } cases[] = {
      {trunc, "", "checkpoint '" + trunc + "' cannot be opened (truncated or damaged)"},
      {text, "", "checkpoint '" + text + "' is not an HDF5 file"},
      {empty, "", "no complete checkpoint in directory '" + empty + "' (looked for checkpoint_<step>.h5)"},
      {(dir_ / "none.h5").string(), "", "checkpoint '" + (dir_ / "none.h5").string() + "' does not exist"},
      {good, "--set time.dt=0.02",
       "checkpoint '" + good + "' was written for another scene (time.dt: 0.01 in the checkpoint, 0.02 now)"},
      {good, "--set particles.count=2001", "particles.count: 2000 in the checkpoint, 2001 now"},
      {good, "--set time.steps=3",
       "time.steps = 3 is below the checkpoint's step 4 (" + good +
           "): time.steps is the run's last step, so raise it to continue the run"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.restart + " " + c.extra);
    expect_bad("--restart " + c.restart + " " + c.extra, c.message);
    // Into the run's own directory: refused before anything there is touched.
    const Result r = drift("run " + scene_ + " --out " + run_ + " --restart " + c.restart + " " + c.extra);
    EXPECT_EQ(r.code, 2) << r.output;
  }
  EXPECT_EQ(fs::last_write_time(good), before);
  EXPECT_TRUE(fs::exists(ckpt(2)));
}

TEST_F(Restart, AFullDiskStopsTheRunAndKeepsTheLastCheckpoint) {
  checkpointed(4);
  // A file-size limit below the next checkpoint (SIGXFSZ ignored, so writes fail with EFBIG).
  const Result r =
      shell(std::string(MPIEXEC) + " --mca btl self,tcp -np 2 sh -c \"ulimit -f 64; trap '' XFSZ; exec " +
            DRIFT_BIN + " run " + scene_ + " --out " + run_ + " --restart " + run_ +
            "/checkpoints --set checkpoint.every=2\"");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("drift: error: cannot write checkpoint '" + ckpt(6) + "': File too large"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("the last complete checkpoint is kept"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(ckpt(6) + ".tmp"));
  EXPECT_FALSE(fs::exists(ckpt(6)));
  // The last one is intact: the run continues from it.
  const Result again = drift("run " + scene_ + " --out " + run_ + " --restart " + run_ + "/checkpoints");
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("restarting from " + ckpt(4)), std::string::npos) << again.output;
}

// An HDF5 write that fails on one rank only, halfway through a checkpoint (the fault hook
// DRIFT_FAULT_HDF5_WRITE: the 5th writing step of rank 1): every rank stops at once (no
// hang), with exit code 3 and the reason; the last complete checkpoint is kept and resumes.
TEST_F(Restart, AWriteThatFailsOnOneRankStopsEveryRank) {
  checkpointed(4);
  const Result r = shell("timeout 60 " + std::string(MPIEXEC) + " -x DRIFT_FAULT_HDF5_WRITE=5@1 -np 2 " + DRIFT_BIN +
                         " run " + scene_ + " --out " + run_ + " --restart " + run_ +
                         "/checkpoints --set checkpoint.every=2");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("drift: error: cannot write attribute 'step' to '" + ckpt(6) +
                          ".tmp': No space left on device; the last complete checkpoint is kept"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(ckpt(6) + ".tmp"));
  EXPECT_FALSE(fs::exists(ckpt(6)));
  const Result again = drift("run " + scene_ + " --out " + run_ + " --restart " + run_ + "/checkpoints");
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("restarting from " + ckpt(4)), std::string::npos) << again.output;
}

TEST_F(Restart, ACheckpointDirectoryThatCannotBeMadeIsBadInput) {
  write((dir_ / "file").string(), "x");
  expect_bad("--set checkpoint.every=2 --set checkpoint.dir=" + (dir_ / "file" / "sub").string(),
             "output directory '" + (dir_ / "file" / "sub").string() + "' cannot be created");
}

TEST_F(Restart, SnapshotsHaveTheDocumentedLayout) {
  const Result r = drift("run " + scene_ + " --out " + run_ + " --set output.h5_every=5");
  ASSERT_EQ(r.code, 0) << r.output;
  if (shell("command -v h5dump").code != 0) GTEST_SKIP() << "h5dump (hdf5-tools) not installed";
  const Result d = shell("h5dump -H -A " + run_ + "/particles.h5part");
  ASSERT_EQ(d.code, 0) << d.output;
  // Steps 0, 5, 10 and the final step 12.
  for (const char* g : {"GROUP \"Step#0\"", "GROUP \"Step#1\"", "GROUP \"Step#2\"", "GROUP \"Step#3\""})
    EXPECT_NE(d.output.find(g), std::string::npos) << g << "\n" << d.output;
  EXPECT_EQ(d.output.find("GROUP \"Step#4\""), std::string::npos);
  for (const char* item : {"DATASET \"x\"", "DATASET \"y\"", "DATASET \"id\"", "DATASET \"z\"", "ATTRIBUTE \"TimeValue\"",
                           "ATTRIBUTE \"Step\"", "H5T_IEEE_F64LE", "H5T_STD_U64LE", "( 2000 )"})
    EXPECT_NE(d.output.find(item), std::string::npos) << item << "\n" << d.output;
  const Result t = shell("h5dump -a /Step#2/TimeValue " + run_ + "/particles.h5part");
  EXPECT_NE(t.output.find("(0): 0.1"), std::string::npos) << t.output;
  // z: zeros (ParaView's H5Part reader takes its third coordinate from it).
  const Result z = shell("h5dump -d /Step#3/z " + run_ + "/particles.h5part");
  ASSERT_NE(z.output.find("DATA {"), std::string::npos) << z.output;
  const std::string values =
      std::regex_replace(z.output.substr(z.output.find("DATA {")), std::regex("\\([0-9]+\\):"), "");
  EXPECT_EQ(values.find_first_of("123456789."), std::string::npos) << values.substr(0, 400);
  EXPECT_EQ(std::count(values.begin(), values.end(), '0'), 2000) << values.substr(0, 400);
  const std::string xmf = slurp(run_ + "/particles.xdmf2");
  EXPECT_NE(xmf.find("particles.h5part:/Step#3/x"), std::string::npos) << xmf;
  EXPECT_NE(xmf.find("<Time Value=\"0.12\"/>"), std::string::npos) << xmf;
}

}  // namespace

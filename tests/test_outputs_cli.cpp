// What `drift run` does with its output directory and file names (docs/OUTPUT.md "The
// output directory"), and the CLI's messages for mistyped input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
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

TEST_F(Outputs, ProgressLinesComeEveryPeriodUnderMpirun) {
  // Two ranks, stderr a pipe (a log): a line at least every 1.5 periods, however long
  // 128 steps take (here about 2 s of 100,000 particles).
  const Result r = drift::test::shell(
      std::string(MPIEXEC) + " --oversubscribe -np 2 " + DRIFT_BIN + " run " + scene_ + " --out " + out() +
      " --set particles.count=100000 --set time.steps=400 --set field.type=vortex --set output.progress_seconds=0.2");
  ASSERT_EQ(r.code, 0) << r.output;
  std::size_t lines = 0;
  for (std::size_t at = 0; (at = r.output.find("\nstep ", at)) != std::string::npos; ++at) ++lines;
  const std::size_t done = r.output.find(" steps in ");
  ASSERT_NE(done, std::string::npos) << r.output;
  const double wall = std::stod(r.output.substr(done + 10));
  EXPECT_GE(double(lines), std::floor(wall / (1.5 * 0.2)) - 1) << "wall " << wall << " s\n" << r.output;
  EXPECT_GE(lines, 2u) << r.output;
}

#ifdef DRIFT_HAVE_VIZ
TEST_F(Outputs, MoviesInEveryFormatFfmpegWritesAndNeverAPartialFile) {
  ASSERT_EQ(run("--set viz.every=1 --set viz.width=96 --set viz.height=64").code, 0);
  const std::pair<const char*, const char*> formats[] = {
      {"m.mp4", "h264"}, {"m.MOV", "h264"}, {"m.mkv", "h264"}, {"m.webm", "vp9"}, {"m.gif", "gif"}};
  for (const auto& [name, codec] : formats) {
    const std::string file = (dir_ / name).string();
    const Result r = drift("movie " + out() + " --fps 4 --output " + file);
    ASSERT_EQ(r.code, 0) << name << ": " << r.output;
    EXPECT_NE(r.output.find("drift: wrote " + file + " (5 frames at 4 fps)"), std::string::npos) << r.output;
    const Result probe = drift::test::shell("ffprobe -v error -select_streams v:0 -show_entries stream=codec_name "
                                            "-of default=nw=1:nk=1 " + file);
    EXPECT_EQ(probe.output, std::string(codec) + "\n") << name;
    EXPECT_FALSE(fs::exists(file + ".tmp")) << name;
  }
  // A format it does not write: refused before ffmpeg runs.
  Result r = drift("movie " + out() + " --output " + (dir_ / "m.avi").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift: error: --output '" + (dir_ / "m.avi").string() +
                          "': drift movie writes .mp4, .mov, .mkv (H.264), .webm (VP9) or .gif"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "m.avi"));
  // An ffmpeg that fails halfway through its file: nothing is left.
  const fs::path bin = dir_ / "bin";
  fs::create_directories(bin);
  std::ofstream(bin / "ffmpeg") << "#!/bin/sh\nfor a; do last=$a; done\necho partial > \"$last\"\nexit 1\n";
  fs::permissions(bin / "ffmpeg", fs::perms::owner_all);
  const std::string broken = (dir_ / "broken.mp4").string();
  r = drift::test::shell("env PATH=" + bin.string() + ":/usr/bin:/bin " + DRIFT_BIN + " movie " + out() +
                         " --output " + broken);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_FALSE(fs::exists(broken));
  EXPECT_FALSE(fs::exists(broken + ".tmp"));
}
#endif

#ifdef DRIFT_HAVE_VIZ
TEST_F(Outputs, ChartsReadQuotedFieldsAndCrlfAsCsv) {
  const std::string csv = (dir_ / "q.csv").string(), png = (dir_ / "q.png").string();
  std::ofstream(csv, std::ios::binary) << "n,\"method\",v\r\n1,\"rk4, fused\",2\r\n2,\"rk4, fused\",4\r\n"
                                          "1,euler,3\r\n2,euler,inf\r\n3,\"say \"\"hi\"\"\",5\r\n";
  const Result r = drift("chart csv " + csv + " --x n --y v --group method --rename 'euler=forward Euler' --png " + png);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: wrote " + png + ": 3 lines (rk4, fused; forward Euler; say \"hi\"), 4 points, 1 values "
                          "left out (not finite)"),
            std::string::npos)
      << r.output;
  // A row of another width, and a broken quote, are errors that name the file.
  std::ofstream(csv, std::ios::binary) << "n,v\n1,2\n2,3,4\n";
  Result bad = drift("chart csv " + csv + " --x n --y v --png " + png);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("'" + csv + "': row 2 has 3 fields, the header 2"), std::string::npos) << bad.output;
  std::ofstream(csv, std::ios::binary) << "n,v\n1,\"2\n";
  bad = drift("chart csv " + csv + " --x n --y v --png " + png);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("'" + csv + "' is not valid CSV: "), std::string::npos) << bad.output;
}

TEST_F(Outputs, TheBalanceChartSaysWhatItLeavesOut) {
  // Step 0 far above the rest, two steps with an empty rank, a balance every step.
  const std::string csv = (dir_ / "balance.csv").string(), png = (dir_ / "b.png").string();
  std::ofstream f(csv);
  f << "step,t,max_over_min,max_over_mean,balanced,step_seconds,balance_seconds\n0,0,900,3.5,1,0,0\n";
  for (int s = 1; s <= 60; ++s)
    f << s << "," << s * 0.01 << "," << (s == 7 || s == 8 ? "inf" : "1.2") << ",1.1,1,0.001,0.0001\n";
  f.close();
  const Result r = drift("chart balance " + csv + " --png " + png);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: wrote " + png + " (step 0 (before any balance) off the scale: max/mean 3.5, "
                          "max/min 900; max/min infinite at 2 step(s), where a rank holds no particles: not drawn; "
                          "61 balances, too many to mark)"),
            std::string::npos)
      << r.output;
  EXPECT_GT(fs::file_size(png), 1000u);
}

TEST_F(Outputs, TheAccuracyChartMarksThePlansPicks) {
  const std::string csv = (dir_ / "acc.csv").string(), png = (dir_ / "acc.png").string();
  std::ofstream(csv) << "scene,integrator,precision,backend,steps,dt,particles,seconds,seconds_per_particle_step,"
                        "max_error,periods,ranks\n"
                        "vortex,rk4,float64,omp,100,0.08,2000,0.01,5e-08,0.00031,1,1\n"
                        "vortex,rk4,float64,omp,200,0.04,2000,0.02,5e-08,9.9e-06,1,1\n"
                        "vortex,heun,float32,omp,200,0.04,2000,0.01,2.5e-08,0.0062,1,1\n"
                        "rotation,rk4,float64,omp,200,0.0035,2000,0.01,5e-08,1e-12,1,1\n";
  // A pick the CSV ran (measured), one it did not (the plan's prediction), and no pick.
  const auto plan = [&](const std::string& name, double tol, const std::string& rec) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << "{\"tolerance\": " << tol << ", \"particles\": 1000, \"recommended\": " << rec << "}\n";
    return path;
  };
  const std::string measured = plan("a.json", 1e-4,
                                    "{\"integrator\": \"rk4\", \"precision\": \"float64\", \"dt\": 0.04, "
                                    "\"steps\": 200, \"predicted_error\": 2e-05, \"predicted_seconds\": 0.01}");
  const std::string predicted = plan("b.json", 1e-6,
                                     "{\"integrator\": \"dp5\", \"precision\": \"float64\", \"dt\": 0.16, "
                                     "\"steps\": 50, \"predicted_error\": 4e-07, \"predicted_seconds\": 0.005}");
  const std::string none = plan("c.json", 1e-13, "null");
  const Result r =
      drift("chart accuracy " + csv + " --scene vortex --plans " + measured + "," + predicted + "," + none + " --png " + png);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: wrote " + png + " (tolerance 0.0001: rk4 float64, 200 steps, error 9.9e-06 measured; "
                          "tolerance 1e-06: dp5 float64, 50 steps, error 4e-07 predicted; tolerance 1e-13: no pick (" +
                          none + "))"),
            std::string::npos)
      << r.output;
  EXPECT_GT(fs::file_size(png), 1000u);
  // A file that is not a plan's is named.
  const std::string bad = plan("d.json", 1e-4, "{\"integrator\": \"rk4\"}");
  const Result b = drift("chart accuracy " + csv + " --scene vortex --plans " + bad + " --png " + png);
  EXPECT_EQ(b.code, 2) << b.output;
  EXPECT_NE(b.output.find("drift: error: '" + bad + "' is not drift plan --json output: no 'precision'"),
            std::string::npos)
      << b.output;
}
#endif

#if defined(DRIFT_HAVE_HDF5)
TEST_F(Outputs, ARunWithParaviewOutputsWritesItsParaviewScript) {
  // No particle outputs: drift paraview says what to turn on.
  ASSERT_EQ(run("").code, 0);
  Result r = drift("paraview " + out());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift: error: '" + out() +
                          "' holds no particle outputs for ParaView (run with output.pvtu_every or output.h5_every)"),
            std::string::npos)
      << r.output;
  r = drift("paraview " + (dir_ / "nothing").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds no drift run (no config.toml)"), std::string::npos) << r.output;
  // With snapshots, the run writes the script and the field's samples at its output times.
  r = run("--overwrite --set output.h5_every=2 --set field.type=vortex");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift:   ParaView: paraview --script=" + out() + "/open_in_paraview.py"),
            std::string::npos)
      << r.output;
  std::ifstream in(out() + "/open_in_paraview.py");
  const std::string py((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(py.find("PARTICLES = 'particles.h5part'"), std::string::npos) << py.substr(0, 800);
  EXPECT_NE(py.find("FIELD = 'field/field.pvd'"), std::string::npos) << py.substr(0, 800);
  std::ifstream pvd(out() + "/field/field.pvd");
  const std::string series((std::istreambuf_iterator<char>(pvd)), std::istreambuf_iterator<char>());
  for (const char* f : {"field_0000.vti", "field_0001.vti", "field_0002.vti"})
    EXPECT_NE(series.find(f), std::string::npos) << f << "\n" << series;
  EXPECT_EQ(series.find("field_0003.vti"), std::string::npos) << series;
}
#endif

#if defined(DRIFT_HAVE_HDF5) && defined(DRIFT_HAVE_VIZ)
TEST_F(Outputs, ARestartKeepsTheParaviewSeriesBeforeItsStep) {
  // 6 steps with a checkpoint at the end, then on to 12 from it: one series 0, 3, ... 12.
  ASSERT_EQ(run("--set time.steps=6 --set checkpoint.every=6 --set output.pvtu_every=3").code, 0);
  const Result r = run("--set time.steps=12 --set checkpoint.every=6 --set output.pvtu_every=3 --restart " + out() +
                       "/checkpoints");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(out() + "/particles.pvd");
  std::string pvd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()), steps;
  for (std::size_t at = 0; (at = pvd.find("particles_0000", at)) != std::string::npos; at += 14)
    steps += pvd.substr(at + 14, 2) + " ";
  EXPECT_EQ(steps, "00 03 06 09 12 ") << pvd;
  EXPECT_EQ(std::count(pvd.begin(), pvd.end(), '\n'), 3 + 2 * 5 + 2) << pvd;  // header, 5 outputs, footer
}
#endif

TEST(Messages, AnUnknownCommandNamesTheCommands) {
  Result r = drift("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output,
            "drift: error: unknown command 'frobnicate' (the commands of drift: run, info, plan, bench, field, "
            "movie, paraview, chart)\nRun 'drift --help' for usage.\n");
  r = drift("bench frob");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("drift: error: unknown command 'frob' (the commands of drift bench: histogram, "
                          "accuracy, step, frame, comm)"),
            std::string::npos)
      << r.output;
  r = drift("bench");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("drift: error: drift bench needs a command: histogram, accuracy, step, frame, comm"),
            std::string::npos)
      << r.output;
}

TEST_F(Outputs, AnUnknownTableNamesTheTables) {
  const Result r = run("--set tme.dt=1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("drift: error: --set 'tme.dt=1': unknown key 'tme.dt' (there is no table [tme]; the "
                          "tables are "),
            std::string::npos)
      << r.output;
  for (const char* t : {"particles", "domain", "field", "time", "output", "viz", "balance"})
    EXPECT_NE(r.output.find(std::string(t) + ","), std::string::npos) << t << "\n" << r.output;
  EXPECT_NE(r.output.find("and the top-level keys integrator"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out()));
}

TEST(Messages, CountsTakeAWholeFloat) {
  Result r = drift("bench histogram --particles 1e3 --cells 10 --reps 1 --backend omp");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("1000 particles"), std::string::npos) << r.output;
  r = drift("bench histogram --particles 1.5 --reps 1 --backend omp");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("'1.5' is not a whole number"), std::string::npos) << r.output;
}

TEST(Messages, HelpShowsTheDefaults) {
  const Result r = drift("bench histogram --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("--reps INT:INT in [1 - 100000]=10"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--backend TEXT:{auto,cuda,omp}=auto"), std::string::npos) << r.output;
}

}  // namespace

// The drift executable on good and bad input: a run writes what it says, and each bad
// input gives one clear message naming the key or file, exit code 2, and no output
// written. Runs the real binary (no MPI in this process). The benchmarks' and the planner's
// commands are in test_bench_cli.cpp, checkpoints and restarts in test_restart_cli.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>

#include "cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;

using drift::test::Cli;
using drift::test::drift;
using drift::test::Result;
using drift::test::shell;
using drift::test::slurp;

TEST_F(Cli, OutOfMemoryNamesTheRank) {
  // Under a 3 GB address-space limit, 9e7 particles in cell order do not fit: the message
  // names the rank and what a particle takes, not a bare std::bad_alloc.
  const Result r = shell("ulimit -v 3000000; " + std::string(DRIFT_BIN) + " run " + scene_ + " --out " + out() +
                         " --backend omp --set particles.count=9e7 --set memory.order=cells");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("drift: error: rank 0: "), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("drift: error: std::bad_alloc"), std::string::npos) << r.output;
  EXPECT_TRUE(r.output.find("out of memory (std::bad_alloc): the host's memory or `ulimit -v`") != std::string::npos ||
              r.output.find("cannot hold 90000000 particle slots") != std::string::npos)
      << r.output;
}

TEST_F(Cli, NonFinitePositionsStopTheRunWithExitCode3) {
  const Result r = drift("run " + scene_ + " --out " + out() +
                         " --set field.type=uniform --set field.u=1e300 --set time.dt=1e10 "
                         "--set domain.boundary=periodic --set output.final_csv=final.csv");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("drift: error: rank 0: steps 1 to 2: particle "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("has a non-finite position (x = "), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out() + "/final.csv"));
}


TEST_F(Cli, CompensationAutoSaysWhatItChoseAndWhy) {
  write(scene_,
        "precision = \"float32\"\n[particles]\ncount = 16\n[domain]\nboundary = \"periodic\"\n[field]\n"
        "type = \"rotation\"\nperiod = 1.0\n[time]\ndt = 1e-6\nsteps = 2\n");
  Result r = drift("run " + scene_ + " --out " + out());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: compensation: kahan (auto: a step moves up to 1e-06 (the field's top speed 1 "
                          "times dt), 8.39 float32 spacings at 1, and keeps 3.1 bits of it: fewer than 12)\n"),
            std::string::npos)
      << r.output;
  EXPECT_NE(slurp(out() + "/summary.json").find("\"used\": \"kahan\""), std::string::npos);
  r = drift("run " + scene_ + " --out " + out() + " --overwrite --set compensation=off");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: warning: compensation = \"off\": a step moves up to 1e-06 (the field's top "
                          "speed 1 times dt), 8.39 float32 spacings at 1, and keeps 3.1 bits of it: fewer than 12, "
                          "so every position update rounds away a sizeable part of its step and the particles lag "
                          "or stop; compensation = \"auto\" or \"kahan\" keeps it\n"),
            std::string::npos)
      << r.output;
  EXPECT_NE(slurp(out() + "/summary.json").find("\"used\": \"off\""), std::string::npos);
  r = drift("run " + scene_ + " --out " + out() + " --overwrite --set time.dt=0.001");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: compensation: off (auto: a step moves up to 0.001 (the field's top speed 1 "
                          "times dt), 8.39e+03 float32 spacings at 1, and keeps 13.0 bits of it: at least 12)\n"),
            std::string::npos)
      << r.output;
  r = drift("run " + scene_ + " --out " + out() + " --overwrite --set precision=float64");  // nothing to say
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("compensation"), std::string::npos) << r.output;
}

TEST_F(Cli, GoodRunWritesConfigAndSummary) {
  const Result r = drift("run " + scene_ + " --out " + out() + " --set output.final_csv=final.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out() + "/config.toml"));
  EXPECT_TRUE(fs::exists(out() + "/summary.json"));
  std::ifstream f(out() + "/final.csv");
  std::string header, first;
  std::getline(f, header);
  std::getline(f, first);
  EXPECT_EQ(header, "id,x,y");
  EXPECT_EQ(first.rfind("0,", 0), 0u) << first;
}

TEST_F(Cli, ResolvedConfigReproducesTheRun) {
  ASSERT_EQ(drift("run " + scene_ + " --out " + out() + " --set output.final_csv=a.csv").code, 0);
  const Result r = drift("run " + out() + "/config.toml --out " + out() + "2");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream a(out() + "/a.csv"), b(out() + "2/a.csv");
  std::string sa((std::istreambuf_iterator<char>(a)), {}), sb((std::istreambuf_iterator<char>(b)), {});
  EXPECT_FALSE(sa.empty());
  EXPECT_EQ(sa, sb);
  fs::remove_all(out() + "2");
}

TEST_F(Cli, UnknownKey) {
  write(scene_, "[time]\ndtt = 0.1\n");
  expect_bad("", "unknown key 'time.dtt'");
}
TEST_F(Cli, UnknownKeyFromSet) {
  expect_bad("--set time.dtt=1", "--set 'time.dtt=1': unknown key 'time.dtt'");
}
TEST_F(Cli, SetWithoutEquals) {
  expect_bad("--set time.dt", "--set 'time.dt': expected key=value");
}
TEST_F(Cli, WrongType) {
  expect_bad("--set particles.count=\\\"many\\\"",
             "key 'particles.count' must be an integer >= 1 (got \"many\")");
}
TEST_F(Cli, CountZero) {
  expect_bad("--set particles.count=0", "key 'particles.count' must be an integer >= 1 (got 0)");
}
TEST_F(Cli, CountNegative) {
  expect_bad("--set particles.count=-5", "key 'particles.count' must be an integer >= 1 (got -5)");
  expect_bad("--set particles.count=2e12",
             "key 'particles.count' must be an integer >= 1 and at most 1099511627776 (got 2e+12)");
  expect_bad("--set particles.count=1.5", "key 'particles.count' must be an integer >= 1 (got 1.5)");
}
TEST_F(Cli, DtZero) {
  expect_bad("--set time.dt=0", "key 'time.dt' must be a finite number > 0 (got 0)");
}
TEST_F(Cli, DtNegative) {
  expect_bad("--set time.dt=-0.1", "key 'time.dt' must be a finite number > 0 (got -0.1)");
}
TEST_F(Cli, DtNotFinite) {
  expect_bad("--set time.dt=inf", "key 'time.dt' must be a finite number > 0 (got inf)");
}
TEST_F(Cli, DtNaN) {
  expect_bad("--set time.dt=nan", "key 'time.dt' must be a finite number > 0 (got nan)");
}
TEST_F(Cli, StepsNegative) {
  expect_bad("--set time.steps=-1", "key 'time.steps' must be an integer >= 0 (got -1)");
}
TEST_F(Cli, SigmaZero) {
  expect_bad("--set particles.sigma=0", "key 'particles.sigma' must be a finite number > 0 (got 0)");
}
TEST_F(Cli, UnknownField) {
  expect_bad("--set field.type=swirl",
             "key 'field.type' must be one of \"uniform\", \"vortex\", \"rotation\", \"grid\", \"user\" (got \"swirl\")");
}
TEST_F(Cli, UserFieldNeedsCode) {
  expect_bad("--set field.type=user",
             "field.type = \"user\" is a field given in code: pass it to drift::make_engine(scene, field, comm) "
             "(drift/user_field.hpp)");
}
TEST_F(Cli, UnknownIntegrator) {
  expect_bad("--set integrator=rk5",
             "key 'integrator' must be one of \"euler\", \"heun\", \"rk4\", \"dp5\", \"rk45\" (got \"rk5\")");
}
TEST_F(Cli, UnknownPrecision) {
  expect_bad("--set precision=float16",
             "key 'precision' must be one of \"float64\", \"float32\" (got \"float16\")");
}
TEST_F(Cli, UnknownMemoryOrder) {
  expect_bad("--set memory.order=random",
             "key 'memory.order' must be one of \"slots\", \"cells\", \"auto\" (got \"random\")");
}
TEST_F(Cli, BadAdaptiveKeys) {
  expect_bad("--set integrator=rk45 --set adaptive.tolerance=0",
             "key 'adaptive.tolerance' must be a finite number > 0 (got 0)");
  expect_bad("--set adaptive.max_substeps=0",
             "key 'adaptive.max_substeps' must be an integer from 1 to 1000000 (got 0)");
  expect_bad(
      "--set balance.histogram=magic",
      "key 'balance.histogram' must be one of \"privatized\", \"atomic\", \"reduction\" (got \"magic\")");
}

TEST_F(Cli, BadBalanceKeys) {
  expect_bad(
      "--set balance.mode=sometimes",
      "key 'balance.mode' must be one of \"off\", \"every\", \"threshold\", \"auto\" (got \"sometimes\")");
  expect_bad("--set balance.cells=1", "key 'balance.cells' must be an integer from 2 to 65536 (got 1)");
  expect_bad("--set balance.min_width=1.5",
             "key 'balance.min_width' must be a finite number in (0, 1) (got 1.5)");
  expect_bad("--set balance.threshold=0", "key 'balance.threshold' must be a finite number > 0 (got 0)");
  expect_bad("--set balance.weight=work",
             "key 'balance.weight' must be one of \"count\", \"time\" (got \"work\")");
  expect_bad("--set balance.weight=time --set balance.mode=threshold",
             "key 'balance.weight' = \"time\" needs balance.mode = \"every\" or \"off\" (the threshold "
             "trigger judges particle counts, which a work balance leaves unequal)");
}
TEST_F(Cli, BadDomain) {
  expect_bad("--set domain.hi=[0.0,1.0]",
             "keys 'domain.lo' and 'domain.hi' must satisfy lo < hi on both axes");
}
TEST_F(Cli, DecompositionDoesNotMatchRanks) {
  expect_bad("--set decomposition.px=2", "scene key 'decomposition.px' = 2 does not divide the 1 MPI ranks");
  expect_bad("--set decomposition.px=2 --set decomposition.py=2",
             "scene key 'decomposition.px' x 'decomposition.py' = 2 x 2 = 4 does not match the 1 MPI ranks");
  // 53300 x 80581 wraps to 4 in 32 bits.
  expect_bad("--set decomposition.px=53300 --set decomposition.py=80581",
             "scene key 'decomposition.px' x 'decomposition.py' = 53300 x 80581 = 4294967300 does not match the 1 "
             "MPI ranks");
}
TEST_F(Cli, BadDecompositionCuts) {
  expect_bad("--set decomposition.x_cuts=[0.5,0.2]",
             "key 'decomposition.x_cuts' must be an array of increasing finite numbers (got [0.5, 0.2])");
  expect_bad("--set decomposition.y_cuts=0.5",
             "key 'decomposition.y_cuts' must be an array of increasing finite numbers (got 0.5)");
  expect_bad("--set decomposition.x_cuts=[1.5]",
             "key 'decomposition.x_cuts' must lie strictly inside the domain on x (got 1.5)");
  expect_bad("--set decomposition.y_cuts=[0.0]",
             "key 'decomposition.y_cuts' must lie strictly inside the domain on y (got 0)");
  expect_bad("--set decomposition.px=3 --set decomposition.x_cuts=[0.5]",
             "key 'decomposition.px' = 3 does not match the 2 columns of 'decomposition.x_cuts'");
  expect_bad("--set decomposition.x_cuts=[0.5]",
             "scene key 'decomposition.x_cuts' (2 columns) does not divide the 1 MPI ranks");
  expect_bad("--set decomposition.x_cuts=[0.5] --set decomposition.y_cuts=[0.5]",
             "scene keys 'decomposition.x_cuts' (2 columns) and 'decomposition.y_cuts' (2 rows) make 4 cells, "
             "which do not match the 1 MPI ranks");
}
TEST_F(Cli, NodeCopiesNeedDeviceBuffers) {
  expect_bad("--backend omp --set migration.node_copy=on",
             "migration.node_copy = \"on\" needs the CUDA backend (device buffers to copy)");
  expect_bad("--set migration.node_copy=ipc",
             "key 'migration.node_copy' must be one of \"auto\", \"on\", \"off\" (got \"ipc\")");
}
// DRIFT_TRACE: the phases and the exchange's steps, by rank; nothing without it.
TEST_F(Cli, TraceNamesThePhasesAndTheExchangeStepsOfEveryRank) {
  write(scene_,
        "[particles]\ncount = 2000\ndistribution = \"uniform\"\n[domain]\nboundary = \"periodic\"\n"
        "[field]\ntype = \"uniform\"\nu = 1.0\nv = 1.0\n[time]\ndt = 0.01\nsteps = 3\n");
  const std::string run = std::string(MPIEXEC) + " --oversubscribe -np 2 " + DRIFT_BIN + " run " + scene_ +
                          " --backend omp --out " + out();
  const Result traced = shell("DRIFT_TRACE=0 " + run);
  ASSERT_EQ(traced.code, 0) << traced.output;
  for (const char* line : {"drift trace: rank 0: phase integrate: ", "drift trace: rank 1: phase integrate: ",
                           "drift trace: rank 1: phase mpi: ", "drift trace: rank 0: pack: ",
                           "drift trace: rank 1: mpi: counts (alltoall): "})
    EXPECT_NE(traced.output.find(line), std::string::npos) << "no '" << line << "' in:\n" << traced.output;
  const Result quiet = shell("env -u DRIFT_TRACE " + run + "2");
  ASSERT_EQ(quiet.code, 0) << quiet.output;
  EXPECT_EQ(quiet.output.find("drift trace"), std::string::npos) << quiet.output;
}
TEST_F(Cli, MalformedToml) {
  write(scene_, "[time\ndt = 1\n");
  expect_bad("", scene_ + ":1:");
  expect_bad("", "malformed TOML");
}
TEST_F(Cli, UnreadableScene) {
  const Result r = drift("run " + (dir_ / "missing.toml").string() + " --out " + out());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("cannot read scene file '" + (dir_ / "missing.toml").string() +
                          "': No such file or directory"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out()));
}
TEST_F(Cli, OutputFilesAreCheckedBeforeTheRun) {
  const std::string o = out();
  expect_bad("--set output.final_csv=../escaped.csv",
             "output.final_csv = '../escaped.csv': a relative name must stay inside the output folder '" + o +
                 "' (give an absolute path to write elsewhere)");
  expect_bad("--set output.final_csv=config.toml",
             "output.final_csv = 'config.toml': 'config.toml' is one of the run's own outputs; choose another name");
  expect_bad("--set output.initial_csv=summary.json",
             "output.initial_csv = 'summary.json': 'summary.json' is one of the run's own outputs");
  expect_bad("--set output.final_csv=checkpoints/f.csv", "'checkpoints' is one of the run's own outputs");
  expect_bad("--set output.final_csv=/nonexistent-drift-dir/f.csv",
             "output.final_csv = '/nonexistent-drift-dir/f.csv': folder '/nonexistent-drift-dir' does not exist");
  expect_bad("--set output.final_csv=" + dir_.string(),
             "output.final_csv = '" + dir_.string() + "': '" + dir_.string() + "' is a folder");
  expect_bad("--set output.initial_csv=a.csv --set output.final_csv=./a.csv",
             "output.initial_csv and output.final_csv name the same file '" + o + "/a.csv'");
  // An absolute path is used as given, a relative one with folders lands under --out.
  const std::string abs = (dir_ / "abs.csv").string();
  const Result r = drift("run " + scene_ + " --out " + o + " --set output.final_csv=" + abs +
                         " --set output.initial_csv=sub/i.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(abs));
  EXPECT_TRUE(fs::exists(o + "/sub/i.csv"));
}
// A final.csv past `ulimit -f`: exit code 3 naming the file, no partial file (no SIGXFSZ).
TEST_F(Cli, AFileSizeLimitIsAnErrorNotASignal) {
  // The limit on drift alone (MPI's own launcher and shared-memory files stay outside it);
  // no `trap '' XFSZ`: drift ignores the signal itself.
  const Result r = shell(std::string(MPIEXEC) + " --mca btl self,tcp -np 1 sh -c \"ulimit -f 64; exec " + DRIFT_BIN +
                         " run " + scene_ + " --out " + out() +
                         " --set particles.count=20000 --set output.final_csv=f.csv\"");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("drift: error: cannot write '" + out() + "/f.csv': File too large"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out() + "/f.csv"));
  EXPECT_FALSE(fs::exists(out() + "/f.csv.tmp"));
}
TEST_F(Cli, GpuAwareMpiNeedsTheCudaBackend) {
  expect_bad("--backend omp --set migration.gpu_aware=on",
             "migration.gpu_aware = \"on\" needs the CUDA backend (device buffers to hand to MPI)");
}
TEST_F(Cli, IntegralFloatIsACount) {
  const Result r = drift("run " + scene_ + " --out " + out() + " --set particles.count=1e3");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find(": 1000 particles, 2 steps"), std::string::npos) << r.output;
}
TEST_F(Cli, BoxTooWideAndMeanOutsideAreNamed) {
  expect_bad("--set domain.lo=[-1e308,0.0] --set domain.hi=[1e308,1.0]",
             "keys 'domain.lo' and 'domain.hi' must span a box of finite width and height (got inf x 1.0)");
  expect_bad("--set particles.mean=[1.5,0.5]",
             "key 'particles.mean' must lie inside the domain for a gaussian distribution (got [1.5, 0.5])");
}
TEST_F(Cli, EmptySceneIsRefused) {
  for (const char* text : {"", "# only a comment\n\n  \t\n"}) {
    write(scene_, text);
    const Result r = drift("run " + scene_ + " --out " + out());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("drift: error: scene file '" + scene_ +
                            "' holds no keys (`drift info --keys` lists them; a scene of defaults needs one key, "
                            "e.g. particles.count = 4096)"),
              std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(out()));
  }
}
// An endless scene on two ranks: refused by size on rank 0, the other rank told, no hang
// (`timeout` fails the test with 124 if it would).
TEST_F(Cli, EndlessSceneIsRefusedOnEveryRank) {
  const Result r = shell("timeout 60 " + std::string(MPIEXEC) + " --oversubscribe -np 2 " + DRIFT_BIN +
                         " run /dev/zero --out " + out());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift: error: scene file '/dev/zero' is larger than 16 MiB: a scene is a short TOML file"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out()));
}
TEST_F(Cli, SceneIsADirectory) {
  const Result r = drift("run " + dir_.string() + " --out " + out());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("cannot read scene file '" + dir_.string() + "'"), std::string::npos) << r.output;
}
TEST_F(Cli, UnwritableOutputDirectory) {
  write((dir_ / "afile").string(), "x");
  const Result r = drift("run " + scene_ + " --out " + (dir_ / "afile" / "sub").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("output directory '" + (dir_ / "afile" / "sub").string() + "' cannot be created"),
            std::string::npos)
      << r.output;
}
TEST_F(Cli, ReadOnlyOutputDirectory) {
  if (::geteuid() == 0) {
    // root writes through permission bits; /proc is a directory nobody can create files in.
    const Result r = drift("run " + scene_ + " --out /proc/drift-test");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.output.find("output directory '/proc/drift-test' cannot be created"), std::string::npos)
        << r.output;
    return;
  }
  fs::create_directories(out());
  fs::permissions(out(), fs::perms::owner_read | fs::perms::owner_exec);
  const Result r = drift("run " + scene_ + " --out " + out());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("output directory '" + out() + "' is not writable"), std::string::npos) << r.output;
  fs::permissions(out(), fs::perms::owner_all);
}
TEST_F(Cli, BadBackendName) {
  const Result r = drift("run " + scene_ + " --out " + out() + " --backend opencl");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--backend: opencl not in {auto,cuda,omp}"), std::string::npos) << r.output;
}
TEST_F(Cli, CudaWithoutGpuIsAClearError) {
  const Result info = drift("info");
  if (info.output.find("CUDA devices visible: 0") == std::string::npos) {
    GTEST_SKIP() << "a CUDA device is visible here; this test is for machines without one";
  }
  const Result r = drift("run " + scene_ + " --out " + out() + " --backend cuda");
  EXPECT_EQ(r.code, 2) << r.output;
  const bool no_device =
      r.output.find("backend 'cuda' requested, but no CUDA device is visible") != std::string::npos;
  const bool not_built =
      r.output.find("backend 'cuda' requested, but this build of drift has no CUDA backend") !=
      std::string::npos;
  EXPECT_TRUE(no_device || not_built) << r.output;
}
TEST_F(Cli, MissingSubcommand) {
  const Result r = drift("");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("drift: error: drift needs a command: run, info, plan, bench, field, movie, paraview, chart"),
            std::string::npos)
      << r.output;
}
TEST_F(Cli, InfoNamesBackendsAndMpi) {
  const Result r = drift("info");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("backends built: omp"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("MPI library: "), std::string::npos) << r.output;
}
#ifndef DRIFT_HAVE_VIZ
TEST_F(Cli, RequiredFramesWithoutAViewerAreBadInput) {
  expect_bad("--set viz.every=1 --set viz.required=true",
             "this build of drift has no viewer (configure where VTK 9 is found: libvtk9-dev) (viz.required "
             "= true)");
  expect_bad("--set output.pvtu_every=1 --set viz.required=true",
             "output.pvtu_every needs VTK, but this build of drift has no viewer");
  const Result r = drift("run " + scene_ + " --out " + out() + " --set output.pvtu_every=1");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drift: warning: output.pvtu_every needs VTK, but this build of drift has no viewer"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out() + "/pvtu"));
}
#endif
#ifndef DRIFT_HAVE_HDF5
TEST_F(Cli, CheckpointsWithoutHdf5AreAClearError) {
  expect_bad("--set checkpoint.every=2", "checkpoint.every needs HDF5, but this build of drift has none");
}
#endif

#ifdef DRIFT_HAVE_VIZ
/// A PATH directory with every program of /usr/bin but `missing` (MPI still finds its helpers).
std::string path_without(const fs::path& dir, const std::string& missing) {
  const fs::path bin = dir / ("bin-without-" + missing);
  fs::create_directories(bin);
  for (const auto& e : fs::directory_iterator("/usr/bin"))
    if (e.path().filename() != missing) fs::create_symlink(e.path(), bin / e.path().filename());
  return bin.string();
}

/// The width and height in a PNG's header.
std::pair<int, int> png_size(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[24] = {};
  in.read(reinterpret_cast<char*>(h), 24);
  const auto be = [&](int at) {
    return int(h[at]) << 24 | int(h[at + 1]) << 16 | int(h[at + 2]) << 8 | h[at + 3];
  };
  return {be(16), be(20)};
}

TEST_F(Cli, MovieOfFramesWithAnOddSize) {
  const Result r = drift("run " + scene_ + " --out " + out() +
                         " --set viz.every=1 --set viz.width=257 --set viz.height=199");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(png_size(out() + "/frames/frame_000000.png"), std::make_pair(257, 199));
  const Result m = drift("movie " + out() + " --fps 4");
  ASSERT_EQ(m.code, 0) << m.output;
  EXPECT_NE(m.output.find("wrote " + out() + "/movie.mp4 (3 frames at 4 fps)"), std::string::npos)
      << m.output;
  EXPECT_GT(fs::file_size(out() + "/movie.mp4"), 1000u);
}

TEST_F(Cli, MovieSaysWhatIsMissing) {
  const Result none = drift("movie " + out());
  EXPECT_EQ(none.code, 2);
  EXPECT_NE(none.output.find("drift: error: no frames in '" + out() +
                             "/frames' (run the scene with viz.every > 0)"),
            std::string::npos)
      << none.output;
  ASSERT_EQ(drift("run " + scene_ + " --out " + out() +
                  " --set viz.every=2 --set viz.width=128 --set viz.height=128")
                .code,
            0);
  const Result r = shell("env PATH=" + path_without(dir_, "ffmpeg") + " " + DRIFT_BIN + " movie " + out());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift: error: drift movie needs ffmpeg on PATH (Debian: apt-get install ffmpeg)"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, BalanceChartIsAPng) {
  ASSERT_EQ(drift("run " + scene_ + " --out " + out() + " --set balance.mode=\"every\"").code, 0);
  const Result r = drift("chart balance " + out());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(png_size(out() + "/balance.png"), std::make_pair(1024, 640));
  EXPECT_GT(fs::file_size(out() + "/balance.png"), 5000u);
  const Result bad = drift("chart balance " + (dir_ / "nothing.csv").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("cannot read '" + (dir_ / "nothing.csv").string() + "'"), std::string::npos)
      << bad.output;
}

TEST_F(Cli, CsvChartDrawsAnyCsvAndNamesBadColumns) {
  const std::string csv = (dir_ / "t.csv").string();
  std::ofstream(csv) << "phase,paper,drift\nadvance,0.46,0.13\npack,0.58,0.28\nmpi,0.26,0.40\n";
  const std::string png = (dir_ / "t.png").string();
  const Result r = drift("chart csv " + csv + " --x phase --y paper,drift --log-y --png " + png);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(png_size(png), std::make_pair(1024, 640));
  const std::string lines = (dir_ / "l.csv").string();
  std::ofstream(lines) << "n,mode,v\n1,a,2\n2,a,4\n1,b,3\n2,b,5\n1,c,9\n";
  EXPECT_EQ(drift("chart csv " + lines + " --x n --y v --group mode --where \"mode=a|b\" --png " + png).code,
            0);
  const Result missing = drift("chart csv " + csv + " --x phase --y cost --png " + png);
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.output.find("'" + csv + "' has no column 'cost'"), std::string::npos) << missing.output;
  const Result where = drift("chart csv " + lines + " --x n --y v --where mode --png " + png);
  EXPECT_EQ(where.code, 2);
  EXPECT_NE(where.output.find("--where wants COLUMN=VALUE, not 'mode'"), std::string::npos) << where.output;
  const Result none = drift("chart csv " + lines + " --x n --y v --where mode=z --png " + png);
  EXPECT_EQ(none.code, 2);
  EXPECT_NE(none.output.find("has no rows to draw"), std::string::npos) << none.output;
}

TEST_F(Cli, FramesAreWrittenEveryVizEverySteps) {
  const Result r = drift("run " + scene_ + " --out " + out() +
                         " --set viz.every=1 --set viz.width=256 --set viz.height=200");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"frame_000000.png", "frame_000001.png", "frame_000002.png"})
    EXPECT_TRUE(fs::exists(out() + "/frames/" + f)) << f << "\n" << r.output;
}

TEST_F(Cli, NoDisplayAndNoXvfbIsOneClearErrorWhenFramesAreRequired) {
  const std::string path = path_without(dir_, "Xvfb");
  const std::string env = "env -u DISPLAY PATH=" + path + " ";
  const std::string message =
      "cannot render frames: DISPLAY is unset and Xvfb is not on PATH (install xvfb, or set DISPLAY; this "
      "VTK "
      "renders through X only)";
  const std::string cmd = env + DRIFT_BIN + " run " + scene_ + " --out " + out() + " --set viz.every=1";
  const Result required = shell(cmd + " --set viz.required=true");
  EXPECT_EQ(required.code, 2) << required.output;
  EXPECT_FALSE(fs::exists(out())) << "output written before the viewer was refused";
  EXPECT_NE(required.output.find("drift: error: " + message + " (viz.required = true)"), std::string::npos)
      << required.output;
  const Result optional = shell(cmd);
  EXPECT_EQ(optional.code, 0) << optional.output;
  EXPECT_NE(optional.output.find("drift: warning: " + message + "; frames are off (viz.required = false)"),
            std::string::npos)
      << optional.output;
  EXPECT_TRUE(fs::exists(out() + "/summary.json"));
  EXPECT_FALSE(fs::exists(out() + "/frames/frame_000000.png"));
}
#endif

#ifdef DRIFT_HAVE_VIZ
// A drift killed with SIGKILL while its own Xvfb runs leaves no Xvfb behind.
TEST_F(Cli, XvfbDiesWithAKilledDrift) {
  if (shell("command -v Xvfb").code != 0) GTEST_SKIP() << "no Xvfb on PATH";
  write(scene_, "[particles]\ncount = 1000\n[time]\nsteps = 100000000\n[viz]\nevery = 100000\nwidth = 64\nheight = 64\n");
  const std::string script =
      "env -u DISPLAY " + std::string(DRIFT_BIN) + " run " + scene_ + " --out " + out() + " >/dev/null 2>&1 & d=$!; " +
      "for i in $(seq 100); do x=$(pgrep -P $d Xvfb) && break; sleep 0.1; done; " +
      "test -n \"$x\" || { echo no-xvfb; kill -9 $d; exit 3; }; sleep 0.5; kill -9 $d; wait $d; " +
      "for i in $(seq 50); do kill -0 $x 2>/dev/null || { echo gone; exit 0; }; sleep 0.1; done; " +
      "echo left; kill -9 $x; exit 1";
  const Result r = shell("bash -c '" + script + "'");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("gone"), std::string::npos) << r.output;
}
#endif

}  // namespace

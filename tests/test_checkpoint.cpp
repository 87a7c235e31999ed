// Checkpoints under mpiexec: N steps, a checkpoint written by the first two ranks,
// a restart on all ranks and N more steps give bitwise the state of 2N uninterrupted
// steps (2 -> 2 at np 2, 2 -> 3 at np 3); damaged, foreign and incomplete
// checkpoints are refused with their message and exit code 2.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "drift/checkpoint.hpp"
#include "drift/error.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

namespace fs = std::filesystem;

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

/// A fresh directory, the same path on every rank; removed at the end.
class Checkpoints : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string d;
    if (world_rank() == 0) {
      d = (fs::temp_directory_path() / ("drift-ckpt-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name()))
              .string();
      fs::remove_all(d);
      fs::create_directories(d);
    }
    int n = int(d.size());
    MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
    d.resize(std::size_t(n));
    MPI_Bcast(d.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
    dir_ = d;
  }
  void TearDown() override {
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() == 0) fs::remove_all(dir_);
  }

  /// The first min(2, P) ranks of the world (MPI_COMM_NULL on the others).
  static MPI_Comm writers() {
    MPI_Comm c;
    MPI_Comm_split(MPI_COMM_WORLD, world_rank() < 2 ? 0 : MPI_UNDEFINED, world_rank(), &c);
    return c;
  }

  /// Runs `steps` steps on the writers and checkpoints; returns the file's path (all ranks).
  std::string checkpoint_after(const Scene& s, std::int64_t steps, int keep = 2) {
    std::string path;
    MPI_Comm w = writers();
    if (w != MPI_COMM_NULL) {
      auto e = make_engine(s, BackendKind::omp, w);
      e->advance(steps);
      path = write_checkpoint(*e, dir_, keep);
      e.reset();
      MPI_Comm_free(&w);
    }
    int n = int(path.size());
    MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
    path.resize(std::size_t(n));
    MPI_Bcast(path.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
    return path;
  }

  /// The message and exit code of read_checkpoint on every rank ("" / 0 when it succeeds).
  static std::pair<std::string, int> refusal(const std::string& path, const Scene& s) {
    try {
      read_checkpoint(path, s, MPI_COMM_WORLD);
    } catch (const Error& e) {
      return {e.what(), e.exit_code()};
    }
    return {"", 0};
  }

  /// Rank 0 changes the file through the serial HDF5 API; the others wait.
  template <class F>
  static void tamper(const std::string& path, F&& f) {
    if (world_rank() == 0) {
      const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      ASSERT_GE(file, 0);
      f(file);
      H5Fclose(file);
    }
    MPI_Barrier(MPI_COMM_WORLD);
  }

  /// Rewrites a root attribute of the file in place (its type kept).
  static void set_int_attr(const std::string& path, const char* name, std::int64_t v) {
    tamper(path, [&](hid_t file) {
      const hid_t a = H5Aopen(file, name, H5P_DEFAULT);
      const hid_t t = H5Aget_type(a);
      if (H5Tget_sign(t) == H5T_SGN_NONE) {
        const std::uint64_t u = std::uint64_t(v);
        H5Awrite(a, H5T_NATIVE_UINT64, &u);
      } else {
        H5Awrite(a, H5T_NATIVE_INT64, &v);
      }
      H5Tclose(t);
      H5Aclose(a);
    });
  }

  std::string dir_;
};

const char* kVortex = R"(
[particles]
count = 3000
distribution = "gaussian"
mean = [0.3, 0.7]
sigma = 0.08
[field]
type = "vortex"
period = 8.0
[time]
dt = 0.01
[balance]
mode = "every"
every = 5
)";

void expect_bitwise(const ParticleData& a, const ParticleData& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(std::memcmp(a.x.data(), b.x.data(), a.size() * sizeof(double)), 0) << "x differs";
  EXPECT_EQ(std::memcmp(a.y.data(), b.y.data(), a.size() * sizeof(double)), 0) << "y differs";
  expect_bitwise_equal(a, b);  // and the attributes
}

/// 2N steps straight, against N steps + checkpoint (2 ranks) + restart (all ranks) + N steps.
void check_restart(const Scene& s, std::int64_t N, const std::string& ckpt) {
  Scene full = s;
  full.steps = 2 * N;
  const ParticleData straight = run_and_gather(full, MPI_COMM_WORLD);
  const Restart r = read_checkpoint(ckpt, full, MPI_COMM_WORLD);
  EXPECT_EQ(r.state.step, N);
  EXPECT_EQ(r.saved_ranks, std::min(2, world_size()));
  auto e = make_engine(full, BackendKind::omp, MPI_COMM_WORLD, &r.state);
  EXPECT_EQ(e->step(), N);
  EXPECT_EQ(e->global_count(), r.state.load.back().alive);
  if (s.releases.empty() && !s.removes()) {
    EXPECT_EQ(e->global_count(), std::int64_t(s.initial.count));
  }
  e->advance(N);
  ParticleData resumed = e->gather_particles(0);
  if (world_rank() == 0) expect_bitwise(straight, resumed);
}

TEST_F(Checkpoints, RestartIsBitwiseTheUninterruptedRun) {
  const Scene s = scene(kVortex);
  const std::string path = checkpoint_after(s, 20);
  EXPECT_TRUE(fs::exists(path));
  check_restart(s, 20, path);
}

TEST_F(Checkpoints, RestartIsBitwiseForCompensatedFloat32AndAdaptiveSteps) {
  for (const char* extra : {"precision=\"float32\"", "integrator=\"rk45\""}) {
    SCOPED_TRACE(extra);
    const Scene s = scene(kVortex, {std::string(extra), "compensation=\"kahan\""});
    const std::string path = checkpoint_after(s, 15);
    check_restart(s, 15, path);
  }
}

TEST_F(Checkpoints, RestartWithReleasesRemovalsAndAttributesIsBitwise) {
  // Particles released at a point and in a box drift out of an open box or grow too old;
  // the restart carries their release steps and release points (2 ranks -> all ranks).
  const Scene s = scene(std::string(kVortex) + R"(
[[release]]
at = [0.5, 0.8]
count = 40
every = 4
[[release]]
lo = [0.1, 0.1]
hi = [0.3, 0.3]
count = 25
every = 7
)",
                        {"field.type=\"uniform\"", "field.u=0.6", "field.v=-0.2", "domain.boundary=\"open\"",
                         "particles.max_age=0.25", "particles.attributes=[\"age\", \"x0\", \"y0\", \"speed\"]",
                         "memory.defrag=\"interval\""});
  const std::string path = checkpoint_after(s, 30);
  check_restart(s, 30, path);
}

TEST_F(Checkpoints, ARestartWithOtherAttributesIsRefusedNamingThem) {
  const Scene s = scene(kVortex, {"particles.attributes=[\"age\"]"});
  const std::string path = checkpoint_after(s, 5);
  const auto [msg, code] = refusal(path, scene(kVortex, {"particles.attributes=[\"x0\"]"}));
  EXPECT_EQ(code, 2);
  EXPECT_NE(msg.find("particles.attributes: [\"age\"] in the checkpoint, [\"x0\"] now"), std::string::npos) << msg;
}

TEST_F(Checkpoints, ARestartWithOtherUserAttributesIsRefusedNamingThem) {
  const std::string c = std::string(kVortex) + "\n[[attribute]]\nname = \"C\"\ninitial = 1.0\n";
  const std::string path = checkpoint_after(scene(c, {"particles.attributes=[\"distance\"]"}), 5);
  const auto [msg, code] =
      refusal(path, scene(std::string(kVortex) + "\n[[attribute]]\nname = \"C\"\ntype = \"float32\"\ninitial = 1.0\n",
                          {"particles.attributes=[\"distance\"]"}));
  EXPECT_EQ(code, 2);
  EXPECT_NE(msg.find("attribute: [{ initial = 1, name = \"C\", type = \"float64\" }] in the checkpoint, [{ initial = 1, "
                     "name = \"C\", type = \"float32\" }] now"),
            std::string::npos)
      << msg;
}

TEST_F(Checkpoints, RanksWithoutParticlesWriteAndRead) {
  // A tight blob in a corner and no balancing: most ranks hold nothing.
  const Scene s =
      scene(kVortex, {"particles.sigma=0.002", "particles.mean=[0.05,0.05]", "balance.mode=\"off\""});
  const std::string path = checkpoint_after(s, 10);
  check_restart(s, 10, path);
}

TEST_F(Checkpoints, KeepsTheNewestAndRemovesTheRest) {
  const Scene s = scene(kVortex);
  MPI_Comm w = writers();
  if (w != MPI_COMM_NULL) {
    auto e = make_engine(s, BackendKind::omp, w);
    for (int k = 0; k < 4; ++k) {
      e->advance(3);
      write_checkpoint(*e, dir_, 2);
    }
    e.reset();
    MPI_Comm_free(&w);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const std::vector<std::string> left = list_checkpoints(dir_);
  ASSERT_EQ(left.size(), 2u);
  EXPECT_EQ(fs::path(left[0]).filename(), "checkpoint_000000000012.h5");
  EXPECT_EQ(fs::path(left[1]).filename(), "checkpoint_000000000009.h5");
  // The directory form picks the newest.
  EXPECT_EQ(read_checkpoint(dir_, s, MPI_COMM_WORLD).state.step, 12);
}

TEST_F(Checkpoints, DamagedDataIsACheckSumMismatch) {
  const Scene s = scene(kVortex);
  const std::string path = checkpoint_after(s, 5);
  tamper(path, [](hid_t file) {
    // One coordinate changed in place; the stored checksum stays.
    const hid_t ds = H5Dopen2(file, "particles/x", H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    const hsize_t at = 1234, one = 1;
    H5Sselect_hyperslab(space, H5S_SELECT_SET, &at, nullptr, &one, nullptr);
    const hid_t mem = H5Screate_simple(1, &one, nullptr);
    const double v = 0.5;
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &v);
    H5Sclose(mem);
    H5Sclose(space);
    H5Dclose(ds);
  });
  const auto [msg, code] = refusal(path, s);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(msg, "checkpoint '" + path + "': checksum mismatch in /particles/x (the file is damaged)");
}

TEST_F(Checkpoints, AnotherFormatVersionIsRefused) {
  const Scene s = scene(kVortex);
  const std::string path = checkpoint_after(s, 5);
  tamper(path, [](hid_t file) {
    const hid_t a = H5Aopen(file, "format_version", H5P_DEFAULT);
    const std::int64_t v = 99;
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  });
  const auto [msg, code] = refusal(path, s);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(msg, "checkpoint '" + path + "' has format version 99; this drift reads versions 1 to 3");
}

TEST_F(Checkpoints, AnEditedHeaderIsAChecksumMismatch) {
  const Scene s = scene(kVortex);
  for (const std::int64_t step : {std::int64_t(20), std::int64_t(-5)}) {
    const std::string path = checkpoint_after(s, 5);
    set_int_attr(path, "step", step);
    const auto [msg, code] = refusal(path, s);
    EXPECT_EQ(code, 2);
    EXPECT_EQ(msg, "checkpoint '" + path +
                       "': checksum mismatch in the header (step, count, scene, grid or load history; the file is "
                       "damaged)");
  }
}

TEST_F(Checkpoints, AnImpossibleCountIsRefusedBeforeItIsAllocated) {
  const Scene s = scene(kVortex);
  const std::string path = checkpoint_after(s, 5);
  set_int_attr(path, "count", std::int64_t(1) << 62);
  const auto [msg, code] = refusal(path, s);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(msg, "checkpoint '" + path + "' holds 4611686018427387904 particles; the scene has 3000");
}

TEST_F(Checkpoints, ADirectoryRestartSkipsDamagedCheckpointsForTheNewestThatVerifies) {
  const Scene s = scene(kVortex);
  MPI_Comm w = writers();
  std::vector<std::string> paths(3);
  if (w != MPI_COMM_NULL) {
    auto e = make_engine(s, BackendKind::omp, w);
    for (auto& p : paths) {
      e->advance(3);
      p = write_checkpoint(*e, dir_, 5);
    }
    e.reset();
    MPI_Comm_free(&w);
  }
  for (auto& p : paths) {
    int n = int(p.size());
    MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
    p.resize(std::size_t(n));
    MPI_Bcast(p.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
  }
  // The newest (step 9) has another format version, the one before (step 6) an edited step.
  set_int_attr(paths[2], "format_version", 99);
  set_int_attr(paths[1], "step", 7);
  EXPECT_EQ(read_checkpoint(dir_, s, MPI_COMM_WORLD).state.step, 3);
  // None that verifies: every reason named.
  set_int_attr(paths[0], "step", 1);
  std::string msg;
  try {
    read_checkpoint(dir_, s, MPI_COMM_WORLD);
  } catch (const Error& e) {
    msg = e.what();
  }
  EXPECT_EQ(msg, "no checkpoint in directory '" + dir_ + "' verifies (checkpoint '" + paths[2] +
                     "' has format version 99; this drift reads versions 1 to 3; checkpoint '" + paths[1] +
                     "': checksum mismatch in the header (step, count, scene, grid or load history; the file is "
                     "damaged); checkpoint '" + paths[0] +
                     "': checksum mismatch in the header (step, count, scene, grid or load history; the file is "
                     "damaged))");
}

TEST_F(Checkpoints, AnIncompleteCheckpointIsRefusedAndSkippedInADirectory) {
  const Scene s = scene(kVortex);
  MPI_Comm w = writers();
  std::string newest;
  if (w != MPI_COMM_NULL) {
    auto e = make_engine(s, BackendKind::omp, w);
    e->advance(4);
    write_checkpoint(*e, dir_, 5);
    e->advance(4);
    newest = write_checkpoint(*e, dir_, 5);
    e.reset();
    MPI_Comm_free(&w);
  }
  int n = int(newest.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
  newest.resize(std::size_t(n));
  MPI_Bcast(newest.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
  tamper(newest, [](hid_t file) { H5Adelete(file, "complete"); });
  const auto [msg, code] = refusal(newest, s);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(msg, "checkpoint '" + newest + "' is incomplete (its write did not finish)");
  EXPECT_EQ(read_checkpoint(dir_, s, MPI_COMM_WORLD).state.step, 4);
}

TEST_F(Checkpoints, ASceneWithOtherTrajectoriesIsRefused) {
  const Scene s = scene(kVortex);
  const std::string path = checkpoint_after(s, 5);
  const auto [msg, code] = refusal(path, scene(kVortex, {"time.dt=0.02", "integrator=\"heun\""}));
  EXPECT_EQ(code, 2);
  EXPECT_EQ(msg, "checkpoint '" + path +
                     "' was written for another scene (integrator: \"rk4\" in the checkpoint, \"heun\" now; "
                     "time.dt: 0.01 in the checkpoint, 0.02 now)");
  // Keys that leave the trajectories alone may change.
  EXPECT_EQ(
      refusal(path, scene(kVortex, {"time.steps=99", "balance.mode=\"off\"", "decomposition.px=1"})).second,
      0);
}

}  // namespace
}  // namespace drift::test

// The library's public door: fields given in code (drift/user_field.hpp), particles given
// in code, scenes built in code, the device view and the field sampled by the engine.
// Compiled as CUDA where drift has the CUDA backend (as a user's file would be), so on the
// GPU machine the same tests compare the CUDA engines; on a machine without a GPU they run
// the OpenMP ones.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

#include "drift/checkpoint.hpp"
#include "drift/user_field.hpp"
#include "helpers.hpp"
#include "user_fields.hpp"

#if DRIFT_USER_FIELD_CUDA
#include <cuda_runtime.h>
#endif

namespace drift::test {
namespace {

using MyVortex = app::UserVortex;  // the vortex written out as a user would (apps/drift/user_fields.hpp)

/// A uniform flow without a slice of its own (frozen generically), and with u and v that
/// a coupling loop changes between steps.
struct MyUniform {
  double u = 0.3, v = -0.2;
  template <class Real>
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real) const {
    return {Real(u), Real(v)};
  }
};

/// A uniform flow whose velocity is data in the backend's memory (device memory on CUDA,
/// host memory on OpenMP): a field that holds data, filled anew between steps.
struct DataUniform {
  const double* uv;  ///< u, v
  template <class Real>
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real) const {
    return {Real(uv[0]), Real(uv[1])};
  }
};

/// Two doubles in the memory of the engine's backend, written from the host.
class BackendPair {
 public:
  explicit BackendPair(bool device) : device_(device) {
#if DRIFT_USER_FIELD_CUDA
    if (device_) cudaMalloc(&ptr_, 2 * sizeof(double));
#endif
    if (!device_) ptr_ = host_;
  }
  ~BackendPair() {
#if DRIFT_USER_FIELD_CUDA
    if (device_) cudaFree(ptr_);
#endif
  }
  void set(double u, double v) {
    const double h[2] = {u, v};
#if DRIFT_USER_FIELD_CUDA
    if (device_) {
      cudaMemcpy(ptr_, h, sizeof h, cudaMemcpyHostToDevice);
      return;
    }
#endif
    host_[0] = h[0];
    host_[1] = h[1];
  }
  const double* get() const { return ptr_; }

 private:
  bool device_;
  double host_[2] = {0, 0};
  double* ptr_ = nullptr;
};

const char* kVortex = R"(
particles.count = 3000
particles.distribution = "uniform"
time.dt = 0.025
time.steps = 40
balance.mode = "every"
balance.every = 10
)";

ParticleData gather(Engine& e) {
  return gather_everywhere(e, MPI_COMM_WORLD);
}

bool same_bits(const ParticleData& a, const ParticleData& b) {
  return a.id == b.id && a.x == b.x && a.y == b.y;
}

TEST(UserField, VortexGivesTheBuiltInVortexBits) {
  for (const char* precision : {"float64", "float32"}) {
    const Scene s = scene(kVortex, {std::string("precision=") + precision});
    auto builtin = make_engine(s, MPI_COMM_WORLD);
    builtin->advance(s.steps);
    auto mine = make_engine(s, MyVortex{}, MPI_COMM_WORLD);
    mine->advance(s.steps);
    EXPECT_EQ(mine->backend_name(), builtin->backend_name());
    EXPECT_EQ(mine->scene().field_type, "user");
    const ParticleData a = gather(*builtin), b = gather(*mine);
    ASSERT_EQ(a.size(), 3000u);
    EXPECT_TRUE(same_bits(a, b)) << precision << ": " << max_distance(a, b);
    // The balance ran in both, with the same grid.
    EXPECT_EQ(mine->grid(), builtin->grid());
  }
}

TEST(UserField, RotationGivesTheBuiltInRotationBits) {
  const Scene s = scene(kVortex, {"field.type=rotation", "domain.boundary=periodic"});
  auto builtin = make_engine(s, MPI_COMM_WORLD);
  builtin->advance(s.steps);
  auto mine = make_engine(s, app::UserRotation{}, MPI_COMM_WORLD);
  mine->advance(s.steps);
  EXPECT_TRUE(same_bits(gather(*builtin), gather(*mine)));
}

TEST(UserField, UniformWithoutSliceGivesTheBuiltInUniformBits) {
  const Scene s = scene(kVortex, {"field.type=uniform", "field.u=0.3", "field.v=-0.2", "domain.boundary=periodic"});
  auto builtin = make_engine(s, MPI_COMM_WORLD);
  builtin->advance(s.steps);
  auto mine = make_engine(s, MyUniform{}, MPI_COMM_WORLD);
  mine->advance(s.steps);
  EXPECT_TRUE(same_bits(gather(*builtin), gather(*mine)));
}

TEST(UserField, SetFieldBetweenStepsIsWhatTheNextStepsUse) {
  // Euler in a uniform flow: x_{k+1} = x_k + dt u_k, computed here in the same order.
  const Scene s = scene(R"(
particles.count = 500
particles.distribution = "uniform"
particles.region_lo = [0.4, 0.4]
particles.region_hi = [0.6, 0.6]
integrator = "euler"
time.dt = 0.01
time.steps = 20
)");
  auto e = make_engine(s, MyUniform{0, 0}, MPI_COMM_WORLD);
  const ParticleData start = gather(*e);
  std::vector<double> x = start.x, y = start.y;
  for (int k = 0; k < 20; ++k) {
    const MyUniform f{0.5 * std::sin(0.3 * k), 0.25 * std::cos(0.7 * k)};
    e->set_field(f);
    EXPECT_EQ(e->field().u, f.u);
    e->advance(1);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = x[i] + s.dt * f.u;
      y[i] = y[i] + s.dt * f.v;
    }
  }
  const ParticleData end = gather(*e);
  EXPECT_EQ(end.x, x);
  EXPECT_EQ(end.y, y);
}

TEST(UserField, AFieldHoldingBackendDataFollowsItsData) {
  // The same run as SetFieldBetweenSteps, with the velocity filled into backend memory
  // behind the same pointer instead of a new field each step.
  const Scene s = scene(R"(
particles.count = 500
particles.distribution = "uniform"
particles.region_lo = [0.4, 0.4]
particles.region_hi = [0.6, 0.6]
integrator = "euler"
time.dt = 0.01
)");
  auto by_value = make_engine(s, MyUniform{0, 0}, MPI_COMM_WORLD);
  BackendPair data(by_value->device_view().on_device);
  data.set(0, 0);
  auto by_data = make_engine(s, DataUniform{data.get()}, MPI_COMM_WORLD);
  ASSERT_EQ(by_data->backend_name(), by_value->backend_name());
  for (int k = 0; k < 10; ++k) {
    const double u = 0.5 * std::sin(0.3 * k), v = 0.25 * std::cos(0.7 * k);
    by_value->set_field(MyUniform{u, v});
    data.set(u, v);
    by_value->advance(1);
    by_data->advance(1);
  }
  std::vector<double> su, sv;
  by_data->sample_velocity({0.5}, {0.5}, 0.0, &su, &sv);
  EXPECT_EQ(su[0], 0.5 * std::sin(0.3 * 9));
  EXPECT_TRUE(same_bits(gather(*by_value), gather(*by_data)));
}

TEST(UserField, ContinuesFromItsCheckpointBitwise) {
  if (!hdf5_built()) GTEST_SKIP() << "no HDF5 in this build";
  const Scene s = scene(kVortex);
  auto whole = make_engine(s, MyVortex{}, MPI_COMM_WORLD);
  whole->advance(s.steps);
  const ParticleData expect = gather(*whole);

  const std::string dir = "user_field_checkpoints";
  auto first = make_engine(s, MyVortex{}, MPI_COMM_WORLD);
  first->advance(15);
  const std::string path = write_checkpoint(*first, dir, 1);
  first.reset();
  Scene saved = s;  // a user field's checkpoint says field.type = "user"
  saved.field_type = kUserFieldType;
  Restart r = read_checkpoint(path, saved, MPI_COMM_WORLD);
  EngineSetup setup;
  setup.restart = &r.state;
  auto second = make_engine(s, MyVortex{}, MPI_COMM_WORLD, setup);
  EXPECT_EQ(second->step(), 15);
  second->advance(s.steps - 15);
  EXPECT_TRUE(same_bits(expect, gather(*second)));
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0) std::filesystem::remove_all(dir);
}

TEST(UserField, DeviceViewShowsThisRanksParticles) {
  const Scene s = scene(kVortex);
  auto e = make_engine(s, MyVortex{}, MPI_COMM_WORLD);
  e->advance(7);
  const DeviceView d = e->device_view();
  ASSERT_NE(d.x64, nullptr);
  EXPECT_EQ(d.x32, nullptr);
  EXPECT_EQ(d.cx64, nullptr);
  std::vector<std::uint64_t> id(d.slots);
  std::vector<int> owner(d.slots);
  std::vector<double> x(d.slots);
  if (d.on_device) {
#if DRIFT_USER_FIELD_CUDA
    cudaMemcpy(id.data(), d.id, d.slots * sizeof(std::uint64_t), cudaMemcpyDeviceToHost);
    cudaMemcpy(owner.data(), d.owner, d.slots * sizeof(int), cudaMemcpyDeviceToHost);
    cudaMemcpy(x.data(), d.x64, d.slots * sizeof(double), cudaMemcpyDeviceToHost);
#else
    FAIL() << "device memory from a file not compiled as CUDA";
#endif
  } else {
    std::copy(d.id, d.id + d.slots, id.begin());
    std::copy(d.owner, d.owner + d.slots, owner.begin());
    std::copy(d.x64, d.x64 + d.slots, x.begin());
  }
  const ParticleData mine = e->local_particles();  // live slots in storage order
  std::vector<std::uint64_t> live_id;
  std::vector<double> live_x;
  for (std::size_t i = 0; i < d.slots; ++i)
    if (owner[i] != kHoleOwner) {
      EXPECT_EQ(owner[i], e->rank());
      live_id.push_back(id[i]);
      live_x.push_back(x[i]);
    }
  EXPECT_EQ(live_id, mine.id);
  EXPECT_EQ(live_x, mine.x);
}

TEST(UserField, SampleVelocityIsTheFieldOnTheBackend) {
  const Scene s = scene(kVortex);
  auto builtin = make_engine(s, MPI_COMM_WORLD);
  auto mine = make_engine(s, MyVortex{}, MPI_COMM_WORLD);
  const std::vector<double> x = {0.1, 0.25, 0.5, 0.9}, y = {0.3, 0.5, 0.75, 0.05};
  std::vector<double> u1, v1, u2, v2;
  builtin->sample_velocity(x, y, 0.7, &u1, &v1);
  mine->sample_velocity(x, y, 0.7, &u2, &v2);
  const VortexField<double> vortex(FieldParams{});
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec2<double> w = vortex.velocity(x[i], y[i], 0.7);
    EXPECT_NEAR(u1[i], w.x, 1e-15);
    EXPECT_NEAR(v1[i], w.y, 1e-15);
    EXPECT_EQ(u1[i], u2[i]);
    EXPECT_EQ(v1[i], v2[i]);
  }
}

TEST(UserField, CudaFromAFileWithoutNvccIsRefusedWithItsMessage) {
#if DRIFT_USER_FIELD_CUDA
  GTEST_SKIP() << "this file is compiled with nvcc";
#else
  EngineSetup setup;
  setup.backend = BackendKind::cuda;
  try {
    make_engine(scene(kVortex), MyVortex{}, MPI_COMM_WORLD, setup);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_EQ(std::string(e.what()),
              cuda_backend_built()
                  ? "backend 'cuda' requested, but the file that calls drift::make_engine with this field was "
                    "not compiled with nvcc (compile it as CUDA: a .cu file, or LANGUAGE CUDA in CMake)"
                  : "backend 'cuda' requested, but this build of drift has no CUDA backend");
  }
#endif
}

/// The message make_engine throws for these initial particles (on every rank), or "".
std::string refusal(const Scene& s, const InitialParticles& p) {
  EngineSetup setup;
  setup.particles = &p;
  std::string msg;
  try {
    make_engine(s, MPI_COMM_WORLD, setup);
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    msg = e.what();
  }
  // Every rank has the same message.
  int n = int(msg.size()), most = 0, least = 0;
  MPI_Allreduce(&n, &most, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(&n, &least, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  EXPECT_EQ(most, least);
  return msg;
}

int rank_of_world() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int size_of_world() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

/// Ten particles on rank 0 (ids 100..109 on a diagonal), none elsewhere.
InitialParticles ten_on_rank0() {
  InitialParticles p;
  if (rank_of_world() != 0) return p;
  for (int i = 0; i < 10; ++i) {
    p.id.push_back(100 + std::uint64_t(i));
    p.x.push_back(0.05 + 0.09 * i);
    p.y.push_back(0.05 + 0.09 * i);
  }
  return p;
}

TEST(InitialParticles, GivenParticlesStartWhereGiven) {
  const Scene s = scene("particles.count = 10\n");
  const InitialParticles p = ten_on_rank0();
  EngineSetup setup;
  setup.particles = &p;
  auto e = make_engine(s, MPI_COMM_WORLD, setup);
  EXPECT_EQ(e->global_count(), 10);
  const ParticleData g = gather(*e);
  ASSERT_EQ(g.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(g.id[std::size_t(i)], 100u + std::uint64_t(i));
    EXPECT_EQ(g.x[std::size_t(i)], 0.05 + 0.09 * i);
  }
  // Each on its owner.
  for (std::size_t i = 0; i < e->local_particles().size(); ++i) {
    const ParticleData mine = e->local_particles();
    EXPECT_EQ(e->grid().owner(mine.x[i], mine.y[i]), e->rank());
  }
}

TEST(InitialParticles, GivenOnEveryRankRunLikeGenerated) {
  // The generated particles of a scene, given back as each rank's share of ids: the same run.
  const Scene s = scene(kVortex);
  auto generated = make_engine(s, MPI_COMM_WORLD);
  const ParticleData start = gather(*generated);
  generated->advance(s.steps);
  InitialParticles p;
  const int r = rank_of_world(), n = size_of_world();
  for (std::size_t i = std::size_t(r); i < start.size(); i += std::size_t(n)) {
    p.id.push_back(start.id[i]);
    p.x.push_back(start.x[i]);
    p.y.push_back(start.y[i]);
  }
  EngineSetup setup;
  setup.particles = &p;
  auto given = make_engine(s, MyVortex{}, MPI_COMM_WORLD, setup);
  given->advance(s.steps);
  EXPECT_TRUE(same_bits(gather(*generated), gather(*given)));
}

TEST(InitialParticles, OutsideTheDomainIsRefusedNamingTheParticle) {
  InitialParticles p = ten_on_rank0();
  if (rank_of_world() == 0) p.x[3] = 1.7;
  EXPECT_EQ(refusal(scene("particles.count = 10\n"), p),
            "initial particles: particle 3 on rank 0 (id 103) is at (1.7, 0.32000000000000001), outside the "
            "domain [0, 1] x [0, 1]");
  EXPECT_EQ(refusal(scene("particles.count = 10\ndomain.boundary = \"periodic\"\n"), p),
            "initial particles: particle 3 on rank 0 (id 103) is at (1.7, 0.32000000000000001), outside the "
            "domain [0, 1) x [0, 1)");
}

TEST(InitialParticles, NonFiniteIsRefusedNamingTheParticle) {
  InitialParticles p = ten_on_rank0();
  if (rank_of_world() == 0) {
    p.x[5] = 0.5;
    p.y[5] = std::numeric_limits<double>::quiet_NaN();
  }
  EXPECT_EQ(refusal(scene("particles.count = 10\n"), p),
            "initial particles: particle 5 on rank 0 (id 105) has a non-finite position (0.5, nan)");
}

TEST(InitialParticles, DuplicateIdsAreRefusedAcrossRanks) {
  // Rank 0 gives ids 100..109; the last rank gives id 104 once more (rank 0 itself on 1 rank).
  InitialParticles p = ten_on_rank0();
  const int last = size_of_world() - 1;
  if (rank_of_world() == last) {
    p.id.push_back(104);
    p.x.push_back(0.5);
    p.y.push_back(0.5);
  }
  const std::string where = "particle " + std::to_string(last == 0 ? 10 : 0) + " on rank " + std::to_string(last);
  EXPECT_EQ(refusal(scene("particles.count = 11\n"), p),
            "initial particles: id 104 is given twice (particle 4 on rank 0 and " + where + ")");
}

TEST(InitialParticles, ACountThatDisagreesWithTheSceneIsRefused) {
  EXPECT_EQ(refusal(scene("particles.count = 1000\n"), ten_on_rank0()),
            "initial particles: 10 given, but particles.count = 1000 (the count must be the number of particles "
            "given)");
}

TEST(InitialParticles, ARestartStateIsCheckedToo) {
  // A saved state with a particle outside the domain, or more particles than the scene.
  const Scene s = scene("particles.count = 10\n");
  auto e = make_engine(s, MPI_COMM_WORLD);
  for (int bad = 0; bad < 2; ++bad) {
    EngineState state = e->state();
    if (rank_of_world() == 0) {
      state.particles.id.push_back(999);
      state.particles.x.push_back(bad ? 0.5 : 1.5);
      state.particles.y.push_back(0.5);
    }
    EngineSetup setup;
    setup.restart = &state;
    std::string msg;
    try {
      make_engine(s, MPI_COMM_WORLD, setup);
    } catch (const Error& err) {
      msg = err.what();
    }
    if (bad) {
      EXPECT_EQ(msg,
                "restart: 11 in the saved state, but particles.count = 10 (a run keeps its particles: the saved "
                "state is not this scene's)");
    } else {
      EXPECT_EQ(msg.rfind("restart: particle ", 0), 0u) << msg;
      EXPECT_NE(msg.find(" on rank 0 (id 999) is at (1.5, 0.5), outside the domain [0, 1] x [0, 1]"),
                std::string::npos)
          << msg;
    }
  }
}

TEST(InitialParticles, ArraysOfDifferentLengthsAreRefused) {
  InitialParticles p = ten_on_rank0();
  if (rank_of_world() == 0) p.y.pop_back();
  EXPECT_EQ(refusal(scene("particles.count = 10\n"), p),
            "initial particles: rank 0 gives 10 ids, 10 x and 9 y (each particle needs one of each)");
}

TEST(SceneInCode, BuilderGivesTheSceneOfTheSameToml) {
  const Scene a = SceneBuilder("gyre")
                      .set("domain.hi", std::vector<double>{2.0, 1.0})
                      .set("particles.count", 1234)
                      .set("integrator", "heun")
                      .set("time.dt", 0.1)
                      .set("domain.boundary", "periodic")
                      .set("time.dt", 0.05)  // the last value counts
                      .build();
  const Scene b = parse_scene(
      "domain.hi = [2.0, 1.0]\nparticles.count = 1234\nintegrator = \"heun\"\ntime.dt = 0.05\n"
      "domain.boundary = \"periodic\"\n",
      "gyre");
  EXPECT_EQ(to_toml(a), to_toml(b));
  EXPECT_EQ(a.name, "gyre");
  EXPECT_EQ(a.dt, 0.05);
}

TEST(SceneInCode, BuilderRefusesAsTomlDoes) {
  const auto message = [](const SceneBuilder& b) {
    try {
      b.build();
    } catch (const Error& e) {
      EXPECT_EQ(e.exit_code(), 2);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string toml_msg = [] {
    try {
      parse_scene("time.dt = -1.0\n", "gyre");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  }();
  EXPECT_EQ(message(SceneBuilder("gyre").set("time.dt", -1.0)), toml_msg);
  EXPECT_NE(toml_msg, "no error");
  EXPECT_EQ(message(SceneBuilder("gyre").set("time.dtt", 1.0)).rfind("gyre: unknown key 'time.dtt' (known keys: ", 0),
            0u);
}

TEST(SceneInCode, AStructChangedInCodeIsValidatedByMakeEngine) {
  Scene s = scene(kVortex);
  s.dt = -1;
  std::string msg;
  try {
    make_engine(s, MyVortex{}, MPI_COMM_WORLD);
  } catch (const Error& e) {
    msg = e.what();
  }
  EXPECT_NE(msg.find("time.dt"), std::string::npos) << msg;
}

TEST(SceneInCode, UserFieldTypeNeedsAFieldInCode) {
  try {
    make_engine(scene("field.type = \"user\"\n"), MPI_COMM_WORLD);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "field.type = \"user\" is a field given in code: pass it to drift::make_engine(scene, field, comm) "
              "(drift/user_field.hpp)");
  }
}

}  // namespace
}  // namespace drift::test

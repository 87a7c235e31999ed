// User attributes ([[attribute]] tables) and the update functor of drift/attribute_row.hpp,
// through the public door of drift/user_field.hpp. Compiled as CUDA where drift has the
// CUDA backend (as a user's file would be), so on the GPU machine the engines are CUDA's;
// elsewhere OpenMP's. Under mpiexec: the results are bitwise those of one rank.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>

#include "drift/checkpoint.hpp"
#include "drift/user_field.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

/// A uniform flow.
struct Flow {
  double u = 0.3, v = -0.2;
  template <class Real>
  DRIFT_INLINE Vec2<Real> velocity(Real, Real, Real) const {
    return {Real(u), Real(v)};
  }
};

/// The attributes of kScene, in their tables' order: a concentration that decays as
/// dC/dt = -k C (one RK4 step of it per step), a count of the steps, and where and when
/// the particle was after its last step.
struct Decay {
  double k = 3.0;
  template <class Real>
  DRIFT_INLINE void update(AttributeRow a, Vec2<Real> p, double t, double dt) const {
    const double h = -k * dt;
    a.set(0, a.get<double>(0) * (1 + h * (1 + h / 2 * (1 + h / 3 * (1 + h / 4)))));
    a.set(1, a.get<std::int32_t>(1) + 1);
    a.set(2, double(p.x));
    a.set(3, float(t));
  }
};

const char* kScene = R"(
particles.count = 3000
particles.distribution = "uniform"
particles.attributes = ["age", "distance"]
domain.boundary = "periodic"
time.dt = 0.01
time.steps = 100
balance.mode = "every"
balance.every = 7
memory.sort_interval = 11

[[attribute]]
name = "C"
initial = 1.0

[[attribute]]
name = "steps"
type = "int32"
initial = 0

[[attribute]]
name = "last_x"

[[attribute]]
name = "last_t"
type = "float32"
initial = -1
)";

const std::vector<double>& column(const ParticleData& p, const std::string& name) {
  const auto it = std::find(p.attribute_names.begin(), p.attribute_names.end(), name);
  if (it == p.attribute_names.end()) throw Error("no attribute " + name);
  return p.attributes[std::size_t(it - p.attribute_names.begin())];
}

ParticleData run(const Scene& s, MPI_Comm comm, const Decay& d = {}) {
  auto e = make_engine(s, Flow{}, d, comm);
  e->advance(s.steps);
  return gather_everywhere(*e, comm);
}

TEST(UserAttributes, TheUpdateRunsAfterEveryStepWithThePositionAndTime) {
  const Scene s = scene(kScene);
  const ParticleData p = run(s, MPI_COMM_WORLD);
  ASSERT_EQ(p.attribute_names, (std::vector<std::string>{"age", "distance", "C", "steps", "last_x", "last_t"}));
  ASSERT_EQ(p.size(), 3000u);
  const double t = s.t0 + double(s.steps) * s.dt;
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(column(p, "steps")[i], double(s.steps));
    EXPECT_EQ(column(p, "last_x")[i], p.x[i]) << "the position after the step, wrapped";
    EXPECT_EQ(column(p, "last_t")[i], double(float(t)));
    EXPECT_NEAR(column(p, "distance")[i], std::hypot(0.3, 0.2) * t, 1e-12);
  }
}

TEST(UserAttributes, TheDecayConvergesToExpMinusKtAtFourthOrder) {
  // One RK4 step of dC/dt = -k C a step: C = (1 + h + h^2/2 + h^3/6 + h^4/24)^n, h = -k dt,
  // whose error against exp(-k t) is about k t h^4 / 120 of it.
  double err[2] = {0, 0};
  const double dts[2] = {0.02, 0.01};
  for (int j = 0; j < 2; ++j) {
    const Scene s = scene(kScene, {"time.dt=" + std::to_string(dts[j]),
                                   "time.steps=" + std::to_string(int(std::lround(1.0 / dts[j])))});
    const ParticleData p = run(s, MPI_COMM_WORLD);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double exact = std::exp(-3.0 * column(p, "age")[i]);
      err[j] = std::max(err[j], std::fabs(column(p, "C")[i] - exact) / exact);
    }
  }
  EXPECT_LT(err[1], 3e-8);
  const double order = std::log2(err[0] / err[1]);
  EXPECT_NEAR(order, 4.0, 0.1) << err[0] << " " << err[1];
}

TEST(UserAttributes, TheRunIsBitwiseTheOneRankRun) {
  // Fused steps, an exchange completed behind the advance (arrivals advanced from their
  // records) and float32 with Kahan summation: each path of the step runs the update.
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{}, {"migration.exchange_every=4"}, {"migration.overlap=\"on\""},
        {"precision=\"float32\"", "compensation=\"kahan\"", "memory.order=\"cells\""}}) {
    const Scene s = scene(kScene, extra);
    SCOPED_TRACE(extra.empty() ? "plain" : extra[0]);
    expect_bitwise_equal(run(s, MPI_COMM_WORLD), run(s, MPI_COMM_SELF));
  }
}

TEST(UserAttributes, ContinueBitwiseFromACheckpointOnAnotherRankCount) {
  if (!hdf5_built()) GTEST_SKIP() << "no HDF5 in this build";
  const Scene s = scene(kScene);
  const ParticleData expect = run(s, MPI_COMM_SELF);
  const std::string dir = "user_attribute_checkpoints";
  auto first = make_engine(s, Flow{}, Decay{}, MPI_COMM_WORLD);
  first->advance(45);
  const std::string path = write_checkpoint(*first, dir, 1);
  first.reset();
  Scene saved = s;
  saved.field_type = kUserFieldType;
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0) {  // onto one rank
    Restart r = read_checkpoint(path, saved, MPI_COMM_SELF);
    EngineSetup setup;
    setup.restart = &r.state;
    auto second = make_engine(s, Flow{}, Decay{}, MPI_COMM_SELF, setup);
    second->advance(s.steps - 45);
    expect_bitwise_equal(gather_everywhere(*second, MPI_COMM_SELF), expect);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0) std::filesystem::remove_all(dir);
}

TEST(UserAttributes, WithoutAnUpdateTheyKeepTheirInitialValues) {
  const Scene s = scene(kScene);
  auto e = make_engine(s, Flow{}, MPI_COMM_WORLD);
  e->advance(10);
  const ParticleData p = gather_everywhere(*e, MPI_COMM_WORLD);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(column(p, "C")[i], 1.0);
    EXPECT_EQ(column(p, "steps")[i], 0.0);
    EXPECT_EQ(column(p, "last_t")[i], -1.0);
  }
}

TEST(UserAttributes, AnUpdateWithoutAttributesIsRefused) {
  const Scene s = scene("particles.count = 10");
  try {
    make_engine(s, Flow{}, Decay{}, MPI_COMM_WORLD);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_EQ(std::string(e.what()),
              "an attribute update was given, but the scene declares no [[attribute]] for it to update");
  }
}

}  // namespace
}  // namespace drift::test

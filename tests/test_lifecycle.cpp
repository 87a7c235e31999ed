// Particles that come and go, under mpiexec: [[release]] tables add particles, an open
// boundary and particles.max_age remove them, and attributes ride along. At every step
// the run's count is particles.count + released - removed, the ids are unique, and the
// particles with their attributes are bitwise those of one rank, whatever the rank count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "drift/attributes.hpp"
#include "drift/error.hpp"
#include "drift/initial.hpp"
#include "drift/release.hpp"
#include "helpers.hpp"

namespace drift::test {
namespace {

/// A flow that carries particles out of the right and bottom sides, a point source, a
/// box source that starts late and stops early, every built-in attribute and two user
/// attributes that keep their initial values.
const char* kComeAndGo = R"(
particles.count = 2000
particles.distribution = "uniform"
particles.seed = 7
particles.attributes = ["age", "x0", "y0", "distance", "u", "v", "speed"]
particles.max_age = 0.9
domain.boundary = "open"
field.type = "uniform"
field.u = 0.7
field.v = -0.3
time.dt = 0.01
time.steps = 150
balance.mode = "every"
balance.every = 9
memory.defrag = "interval"
memory.sort_interval = 13

[[release]]
at = [0.1, 0.9]
count = 30
every = 5

[[release]]
lo = [0.0, 0.4]
hi = [0.2, 0.6]
count = 17
every = 3
start = 0.2
stop = 1.0

[[release]]
from = [0.05, 0.1]
to = [0.05, 0.9]
count = 8
every = 11

[[attribute]]
name = "mass"
type = "float32"
initial = 2.5

[[attribute]]
name = "tag"
type = "int64"
initial = -7
)";

std::int64_t attribute(const ParticleData& p, const std::string& name) {
  const auto it = std::find(p.attribute_names.begin(), p.attribute_names.end(), name);
  return it == p.attribute_names.end() ? -1 : std::int64_t(it - p.attribute_names.begin());
}

TEST(Lifecycle, TheScheduleAndTheIdsFollowTheDocumentedRule) {
  const Scene s = scene(kComeAndGo);
  ASSERT_EQ(s.releases.size(), 3u);
  const ReleaseSpec& box = s.releases[1];
  EXPECT_EQ(box.first_step, 20);  // start = 0.2 at dt = 0.01
  EXPECT_EQ(box.last_step, 100);  // stop = 1.0
  EXPECT_TRUE(releases_at(box, 20));
  EXPECT_TRUE(releases_at(box, 98));
  EXPECT_FALSE(releases_at(box, 101));
  EXPECT_EQ(releases_through(box, 150), 27);  // steps 20, 23, ..., 98
  EXPECT_EQ(next_release_step(s, 0), 5);
  EXPECT_EQ(next_release_step(s, 20), 22);  // the segment (every 11) at 22, before the box's 23
  // At step 0 the point (30) and the segment (8) release, ids 2000.. in table order.
  EXPECT_EQ(first_release_id(s, 0, 0), 2000u);
  EXPECT_EQ(first_release_id(s, 2, 0), 2030u);
  EXPECT_EQ(first_release_id(s, 0, 5), 2038u);
  EXPECT_EQ(released_through(s, 150), std::uint64_t(30 * 31 + 17 * 27 + 8 * 14));
}

TEST(Lifecycle, ReleasedMinusRemovedIsAliveAtEveryStepAndIdsAreUnique) {
  const Scene s = scene(kComeAndGo);
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  std::int64_t removed_before = 0;
  for (std::int64_t k = 0; k < s.steps; ++k) {
    e->advance(1);
    const LoadRecord& l = e->load_history().back();
    ASSERT_EQ(l.step, e->step());
    EXPECT_EQ(l.released, std::int64_t(released_through(s, e->step())));
    EXPECT_EQ(l.alive, std::int64_t(s.initial.count) + l.released - l.removed) << "step " << l.step;
    EXPECT_EQ(e->global_count(), l.alive) << "step " << l.step;
    EXPECT_GE(l.removed, removed_before);
    removed_before = l.removed;
  }
  EXPECT_GT(removed_before, 2000) << "the flow carries most particles out in 1.5 time units";
  const ParticleData p = gather_everywhere(*e, MPI_COMM_WORLD);
  for (std::size_t i = 1; i < p.size(); ++i) ASSERT_LT(p.id[i - 1], p.id[i]) << "ids unique";
  // Every survivor is inside the box and no older than max_age.
  const std::int64_t age = attribute(p, "age");
  ASSERT_GE(age, 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_TRUE(p.x[i] >= 0 && p.x[i] <= 1 && p.y[i] >= 0 && p.y[i] <= 1) << p.id[i];
    EXPECT_LE(p.attributes[std::size_t(age)][i], 0.9 + 1e-12) << p.id[i];
  }
}

TEST(Lifecycle, AttributesHaveTheirExactValues) {
  const Scene s = scene(kComeAndGo);
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  e->advance(s.steps);
  const ParticleData p = gather_everywhere(*e, MPI_COMM_WORLD);
  ASSERT_EQ(p.attribute_names,
            (std::vector<std::string>{"age", "x0", "y0", "distance", "u", "v", "speed", "mass", "tag"}));
  const auto& age = p.attributes[0];
  const auto& x0 = p.attributes[1];
  const auto& y0 = p.attributes[2];
  const auto& distance = p.attributes[3];
  const auto& u = p.attributes[4];
  const auto& v = p.attributes[5];
  const auto& speed = p.attributes[6];
  ASSERT_GT(p.size(), 100u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::uint64_t id = p.id[i];
    ASSERT_GE(id, s.initial.count) << "every initial particle is older than max_age by now";
    // The release step from the id (drift/release.hpp's rule), then its age and place.
    std::int64_t step = -1;
    std::size_t table = 0;
    for (std::int64_t t = 0; t <= s.steps && step < 0; ++t)
      for (std::size_t r = 0; r < s.releases.size(); ++r)
        if (releases_at(s.releases[r], t) && id >= first_release_id(s, r, t) &&
            id < first_release_id(s, r, t) + std::uint64_t(s.releases[r].count)) {
          step = t;
          table = r;
        }
    ASSERT_GE(step, 0) << id;
    EXPECT_EQ(age[i], double(s.steps - step) * s.dt) << id;
    const std::int64_t k = std::int64_t(id - first_release_id(s, table, step));
    const Vec2<double> start = release_position(s.releases[table], s.initial.seed, k, id);
    EXPECT_EQ(x0[i], start.x) << id;
    EXPECT_EQ(y0[i], start.y) << id;
    // A uniform field: every particle moved by the same velocity times its age.
    EXPECT_NEAR(p.x[i], start.x + 0.7 * age[i], 1e-12) << id;
    EXPECT_NEAR(p.y[i], start.y - 0.3 * age[i], 1e-12) << id;
    EXPECT_EQ(u[i], 0.7);
    EXPECT_EQ(v[i], -0.3);
    EXPECT_DOUBLE_EQ(speed[i], std::hypot(0.7, 0.3));
    EXPECT_NEAR(distance[i], std::hypot(0.7, 0.3) * age[i], 1e-12) << id;
    EXPECT_EQ(p.attributes[7][i], 2.5);
    EXPECT_EQ(p.attributes[8][i], -7.0);
  }
}

TEST(Lifecycle, SpeedIsTheAnalyticVortexSpeedAtTheParticles) {
  const Scene s = scene(R"(
particles.count = 500
particles.attributes = ["speed", "u", "v", "x0", "y0"]
field.type = "vortex"
field.period = 8.0
time.dt = 0.01
time.steps = 37
)");
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  const ParticleData start = gather_everywhere(*e, MPI_COMM_WORLD);
  e->advance(s.steps);
  const ParticleData p = gather_everywhere(*e, MPI_COMM_WORLD);
  const double t = s.t0 + double(s.steps) * s.dt, pi = std::acos(-1.0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    // The paper's vortex: u = -2 sin^2(pi x) sin(pi y) cos(pi y) cos(pi t / T), v = -u(y, x).
    const double x = p.x[i], y = p.y[i], c = std::cos(pi * t / s.field.period);
    const double u = -2 * std::sin(pi * x) * std::sin(pi * x) * std::sin(pi * y) * std::cos(pi * y) * c;
    const double v = 2 * std::sin(pi * y) * std::sin(pi * y) * std::sin(pi * x) * std::cos(pi * x) * c;
    EXPECT_NEAR(p.attributes[1][i], u, 1e-14);
    EXPECT_NEAR(p.attributes[2][i], v, 1e-14);
    EXPECT_NEAR(p.attributes[0][i], std::hypot(u, v), 1e-14);
    // The release place of an initial particle is where it started.
    EXPECT_EQ(p.attributes[3][i], start.x[i]);
    EXPECT_EQ(p.attributes[4][i], start.y[i]);
  }
}

TEST(Lifecycle, TheRunIsBitwiseTheOneRankRun) {
  // Release, removal, balancing, re-sorts and attributes together; a vortex that a box
  // source feeds and that an open boundary drains through its rotating corners.
  for (const char* defrag : {"\"interval\"", "\"compact\""}) {
    SCOPED_TRACE(defrag);
    const Scene s = scene(kComeAndGo, {std::string("memory.defrag=") + defrag, "memory.order=\"cells\""});
    const ParticleData many = run_and_gather(s, MPI_COMM_WORLD);
    const ParticleData one = run_and_gather(s, MPI_COMM_SELF);
    expect_bitwise_equal(many, one);
    const Scene k = scene(kComeAndGo, {std::string("memory.defrag=") + defrag, "migration.exchange_every=4",
                                       "compensation=\"kahan\"", "precision=\"float32\""});
    expect_bitwise_equal(run_and_gather(k, MPI_COMM_WORLD), run_and_gather(k, MPI_COMM_SELF));
  }
}

TEST(Lifecycle, DistanceIsTheSumOfTheStepsLengths) {
  // The rotation field turns a uniform velocity of speed a at angular rate w = pi / T. RK4
  // integrates a velocity uniform in space by Simpson's rule: each step's displacement is
  // dt/6 (u(t) + 4 u(t + dt/2) + u(t + dt)), whose length is the same at every step. Each
  // path of the step (the host's blocks, fused steps, arrivals advanced from their records,
  // Kahan summation) adds those lengths.
  const char* rotation = R"(
particles.count = 1000
particles.distribution = "uniform"
particles.attributes = ["distance"]
domain.boundary = "periodic"
field.type = "rotation"
field.amplitude = 0.8
field.period = 2.0
time.dt = 0.01
time.steps = 120
balance.mode = "every"
balance.every = 25
)";
  const double pi = std::acos(-1.0), w = pi / 2.0, dt = 0.01;
  const auto u = [&](double t) { return Vec2<double>{-0.8 * std::cos(w * t), 0.8 * std::sin(w * t)}; };
  const Vec2<double> a = u(0), b = u(dt / 2), c = u(dt);
  const double expect = 120 * dt / 6 * std::hypot(a.x + 4 * b.x + c.x, a.y + 4 * b.y + c.y);
  // ... which is the exact chord's, 2 a sin(w dt / 2) / w, to within Simpson's error,
  // (w dt)^4 / 2880 of it. (The path itself, a t, is longer by (w dt)^2 / 24 of it.)
  const double chords = 120 * 0.8 * 2 * std::sin(w * dt / 2) / w;
  EXPECT_NEAR(expect, chords, chords * std::pow(w * dt, 4) / 2000);
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{}, {"migration.exchange_every=4"}, {"migration.overlap=\"on\""},
        {"compensation=\"kahan\""}, {"precision=\"float32\""}}) {
    SCOPED_TRACE(extra.empty() ? "plain" : extra[0]);
    const Scene s = scene(rotation, extra);
    const ParticleData p = run_and_gather(s, MPI_COMM_WORLD);
    const double tol = s.precision == Precision::float32 ? 1e-5 : 1e-12;
    ASSERT_EQ(p.size(), 1000u);
    for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(p.attributes[0][i], expect, tol * expect) << p.id[i];
    expect_bitwise_equal(p, run_and_gather(s, MPI_COMM_SELF));
  }
}

TEST(Lifecycle, ARunMayStartEmptyAndFillFromASource) {
  const Scene s = scene(R"(
particles.count = 0
particles.attributes = ["age"]
time.dt = 0.01
time.steps = 40
balance.mode = "threshold"
[[release]]
at = [0.25, 0.75]
count = 100
every = 10
start = 0.05
)");
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_EQ(e->global_count(), 0);
  e->advance(s.steps);
  EXPECT_EQ(e->global_count(), 400);  // steps 5, 15, 25, 35: every 10 from the start
  const ParticleData p = gather_everywhere(*e, MPI_COMM_WORLD);
  ASSERT_EQ(p.size(), 400u);
  EXPECT_EQ(p.id.front(), 0u);
  EXPECT_EQ(p.attributes[0].front(), 35 * 0.01);  // released at step 5, now step 40
  EXPECT_EQ(p.attributes[0].back(), 5 * 0.01);
}

TEST(Lifecycle, TheCarriedColumnsAreOnlyThoseTheAttributesNeed) {
  EXPECT_TRUE(carried_layout(scene("particles.count = 10")).names.empty());
  EXPECT_TRUE(carried_layout(scene("particles.attributes = [\"u\", \"v\", \"speed\"]")).names.empty());
  const CarriedLayout l = carried_layout(scene("particles.attributes = [\"y0\", \"age\"]"));
  EXPECT_EQ(l.names, (std::vector<std::string>{"release_step", "y0"}));
  EXPECT_EQ(carried_layout(scene("particles.max_age = 2.0")).names, (std::vector<std::string>{"release_step"}));
  const CarriedLayout u = carried_layout(scene(
      "particles.attributes = [\"distance\", \"x0\"]\n[[attribute]]\nname = \"C\"\ntype = \"float32\""));
  EXPECT_EQ(u.names, (std::vector<std::string>{"x0", "distance", "C:float32"}));
  EXPECT_EQ(u.distance, 1);
  EXPECT_EQ(u.user, 2);
  EXPECT_EQ(u.user_count, 1);
}

TEST(Lifecycle, OverlapCannotBeForcedWhileParticlesComeAndGo) {
  const Scene s = scene(kComeAndGo, {"migration.overlap=\"on\"", "balance.mode=\"off\""});
  try {
    make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_EQ(std::string(e.what()),
              "migration.overlap = \"on\" cannot be used with [[release]] tables, domain.boundary = \"open\" or "
              "particles.max_age (particles join and leave between the steps)");
  }
}

}  // namespace
}  // namespace drift::test

// Convergence orders measured, not assumed: each integrator against the exact
// rotation-field path and against a fine-step vortex reference.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "helpers.hpp"

namespace drift::test {
namespace {

const char* kRotation = R"(
[particles]
count = 64
distribution = "lattice"
[domain]
boundary = "periodic"
[field]
type = "rotation"
period = 1.0
)";

// A blob well inside the box, so the closed walls never touch it.
const char* kVortex = R"(
[particles]
count = 64
distribution = "lattice"
region_lo = [0.3, 0.55]
region_hi = [0.6, 0.85]
[domain]
boundary = "closed"
[field]
type = "vortex"
period = 8.0
)";

/// The rotation field's exact path (period T, amplitude 1) from p0 at time t_end:
///   x = x0 - (T/pi) sin(pi t/T),  y = y0 + (T/pi)(1 - cos(pi t/T)).
ParticleData rotation_exact(const ParticleData& p0, double T, double t_end) {
  ParticleData exact = p0;
  for (std::size_t i = 0; i < exact.size(); ++i) {
    exact.x[i] = p0.x[i] - (T / M_PI) * std::sin(M_PI * t_end / T);
    exact.y[i] = p0.y[i] + (T / M_PI) * (1 - std::cos(M_PI * t_end / T));
  }
  return exact;
}

ParticleData run(const char* toml, const std::string& integ, double t_end, int steps) {
  Scene s = scene(toml, {"integrator=\"" + integ + "\"", "time.steps=" + std::to_string(steps),
                         "time.dt=" + std::to_string(t_end / steps)});
  s.dt = t_end / steps;  // exact, not the decimal text above
  return run_and_gather(s, MPI_COMM_WORLD);
}

struct Case {
  const char* integrator;
  double order;
};
const Case kCases[] = {{"euler", 1}, {"heun", 2}, {"rk4", 4}, {"dp5", 5}};

/// Error against `reference` at t_end for each step count, printed, and its slope in log-log.
double measured_order(const char* label, const char* toml, const char* integrator, double t_end,
                      const std::vector<int>& steps, const ParticleData& reference, double period = 0) {
  std::vector<double> dts, errs;
  for (int n : steps) {
    dts.push_back(t_end / n);
    errs.push_back(max_distance(run(toml, integrator, t_end, n), reference, period));
  }
  const double k = slope(dts, errs);
  std::printf("%s %-5s: error at dt=%.4g: %.3e ... dt=%.4g: %.3e, measured order %.3f\n", label, integrator,
              dts.front(), errs.front(), dts.back(), errs.back(), k);
  return k;
}

/// Euler needs smaller steps than the higher-order methods to be in its asymptotic range.
std::vector<int> steps_for(double order) {
  return order == 1 ? std::vector<int>{800, 1600, 3200, 6400} : std::vector<int>{100, 200, 400, 800};
}

TEST(Convergence, RotationFieldAgainstExactSolution) {
  const double T = 1.0, t_end = 0.7;  // t_end away from the symmetric points of the field
  Scene s0 = scene(kRotation, {"time.steps=0"});
  const ParticleData p0 = run_and_gather(s0, MPI_COMM_WORLD);
  const ParticleData exact = rotation_exact(p0, T, t_end);
  for (const Case& c : kCases) {
    const double k = measured_order("rotation", kRotation, c.integrator, t_end, {8, 16, 32, 64}, exact, 1.0);
    EXPECT_NEAR(k, c.order, 0.3) << c.integrator;
  }
}

TEST(Convergence, VortexAtHalfPeriodAgainstFineReference) {
  const double t_end = 4.0;  // T/2: maximum deformation, no help from the reversal
  const ParticleData ref = run(kVortex, "dp5", t_end, 12800);
  for (const Case& c : kCases) {
    const double k = measured_order("vortex t=T/2", kVortex, c.integrator, t_end, steps_for(c.order), ref);
    EXPECT_NEAR(k, c.order, 0.3) << c.integrator;
  }
}

// At t = T the field has reversed exactly, so the particles return to their start.
// The velocity is u(x) cos(pi t/T): the flow is time-reversible about T/2, and the
// leading error term of a method whose error expansion is symmetric under that
// reversal cancels over the full period. Measured here (64 particles):
//   euler  order 1.0 (dt = T/800 ... T/6400): not symmetric, no gain
//   heun   order 3.0 (dt = T/100 ... T/800):  one order above nominal
//   rk4    order 5.0 (dt = T/100 ... T/800):  one order above nominal
// The assertions pin these measured orders with a 0.3 margin, so losing the gain
// (a wrong stage time or weight) fails as well as losing the nominal order.
TEST(Convergence, VortexReturnToStartAtFullPeriod) {
  const double T = 8.0;
  Scene s0 = scene(kVortex, {"time.steps=0"});
  const ParticleData start = run_and_gather(s0, MPI_COMM_WORLD);
  const Case measured[] = {{"euler", 1}, {"heun", 3}, {"rk4", 5}};
  for (const Case& c : measured) {
    const double k = measured_order("vortex return t=T", kVortex, c.integrator, T, steps_for(c.order), start);
    EXPECT_NEAR(k, c.order, 0.3) << c.integrator;
  }
}

// Adaptive Dormand-Prince 5(4) with large global steps (dt = 0.2, 20 steps to T/2):
// each particle refines its own sub-steps, so the error follows the tolerance, not dt.
// The tolerance bounds each sub-step's local error estimate; the global error at T/2 is
// their sum over the sub-steps: measured 30x to 48x the tolerance from 1e-4 to 1e-12, so
// a tolerance 100x tighter gives an error 76x to 151x smaller (the test asks for 30x),
// against 4.7e-3 for the fixed-step method at the same dt (bench/rk45_tolerance.cpp).
TEST(Accuracy, Rk45ErrorFollowsItsToleranceOnTheVortex) {
  const double t_end = 4.0;
  const ParticleData ref = run(kVortex, "dp5", t_end, 12800);
  const ParticleData fixed = run(kVortex, "dp5", t_end, 20);
  const double err_fixed = max_distance(fixed, ref);
  std::vector<double> errs;
  const std::vector<double> tols = {1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11};
  for (double tol : tols) {
    char t[32];
    std::snprintf(t, sizeof t, "adaptive.tolerance=%g", tol);
    Scene s = scene(kVortex, {"integrator=rk45", "time.steps=20", t});
    s.dt = t_end / 20;
    s.integrator_params.tolerance = tol;
    const double err = max_distance(run_and_gather(s, MPI_COMM_WORLD), ref);
    std::printf("rk45 tol %.0e, dt %.2f: max error at T/2 %.3e = %.1f x tol (dp5 with fixed dt: %.3e)\n", tol,
                s.dt, err, err / tol, err_fixed);
    EXPECT_LT(err, 100 * tol) << "tolerance " << tol;
    EXPECT_GT(err, 10 * tol) << "tolerance " << tol;  // the factor is calibrated: docs/ACCURACY.md
    errs.push_back(err);
  }
  for (std::size_t k = 0; k + 2 < errs.size(); ++k)
    EXPECT_GT(errs[k] / errs[k + 2], 30) << "tolerance " << tols[k] << " tightened 100x";
}

// The rotation field is uniform in space, so DP5's error is the time quadrature's alone and
// its estimate overstates it: rk45's global error at t = 0.8 is 0.14x to 0.18x the
// tolerance from 1e-7 to 1e-12 (dt = 0.2; above 1e-7 the global step alone is accurate
// to 9.9e-8), and a tolerance 100x tighter gives 87x to 100x less error.
TEST(Accuracy, Rk45ErrorFollowsItsToleranceOnTheRotation) {
  const double T = 1.0, t_end = 0.8;
  Scene s0 = scene(kRotation, {"time.steps=0"});
  const ParticleData p0 = run_and_gather(s0, MPI_COMM_WORLD);
  const ParticleData exact = rotation_exact(p0, T, t_end);
  std::vector<double> errs;
  const std::vector<double> tols = {1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12};
  for (double tol : tols) {
    Scene s = scene(kRotation, {"integrator=rk45", "time.steps=4"});
    s.dt = t_end / 4;
    s.integrator_params.tolerance = tol;
    const double err = max_distance(run_and_gather(s, MPI_COMM_WORLD), exact, 1.0);
    std::printf("rk45 rotation tol %.0e, dt 0.2: error at t = 0.8 %.3e = %.3f x tol\n", tol, err, err / tol);
    EXPECT_LT(err, tol) << "tolerance " << tol;
    EXPECT_GT(err, 0.05 * tol) << "tolerance " << tol;
    errs.push_back(err);
  }
  for (std::size_t k = 0; k + 2 < errs.size(); ++k)
    EXPECT_GT(errs[k] / errs[k + 2], 30) << "tolerance " << tols[k] << " tightened 100x";
}

// Error growth over ten vortex periods (RK4, dt = T/800): after every period the
// particles should be back at their start; the return error grows with the number
// of periods. Printed for docs/ACCURACY.md; the bounds pin the measured growth.
TEST(Accuracy, VortexErrorGrowthOverTenPeriods) {
  const double T = 8.0;
  Scene s0 = scene(kVortex, {"time.steps=0"});
  const ParticleData start = run_and_gather(s0, MPI_COMM_WORLD);
  std::vector<double> errs;
  for (int periods : {1, 2, 5, 10}) {
    const ParticleData p = run(kVortex, "rk4", T * periods, 800 * periods);
    errs.push_back(max_distance(p, start));
    std::printf("rk4 vortex dt=T/800: return error after %2d period(s): %.3e\n", periods, errs.back());
  }
  const double growth = errs.back() / errs.front();
  std::printf("growth over 10 periods: %.2fx\n", growth);
  EXPECT_GT(growth, 5.0);   // it does grow ...
  EXPECT_LT(growth, 20.0);  // ... about linearly (an unstable method would grow geometrically)
}

// Stability where methods fail. Near its centre (0.5, 0.5) the vortex is a linear
// centre, u = 2 pi (y - 0.5), v = -2 pi (x - 0.5) (steady here: T = 1e6), with
// eigenvalues +-i w, w = 2 pi. An explicit method multiplies the distance from the
// centre by |R(i w dt)| per step: Euler by sqrt(1 + (w dt)^2) > 1 for every dt, RK4
// by less than 1 up to w dt = 2.83 (dt = 0.45) and by about 2 at w dt = pi (dt = 0.5).
// The test starts 16 particles within 1e-3 of the centre and checks both sides.
// Measured: RK4 dt 0.40 shrinks the radius to 1.7e-9 in 20 steps, dt 0.50 grows it to
// 6.3e-2; with dt = 0.05 Euler reaches 0.41 in 200 steps where RK4 stays at 1.06e-3.
double radius_after(const std::string& integ, double dt, int steps) {
  const char* centre = R"(
[particles]
count = 16
distribution = "lattice"
region_lo = [0.499, 0.499]
region_hi = [0.501, 0.501]
[field]
type = "vortex"
period = 1e6
)";
  Scene s = scene(centre, {"integrator=" + integ, "time.steps=" + std::to_string(steps)});
  s.dt = dt;
  const ParticleData p = run_and_gather(s, MPI_COMM_WORLD);
  double r = 0;
  for (std::size_t i = 0; i < p.size(); ++i) r = std::fmax(r, std::hypot(p.x[i] - 0.5, p.y[i] - 0.5));
  return r;
}

TEST(Stability, ExplicitMethodsOnTheVortexCentre) {
  const double r0 = radius_after("rk4", 0.01, 0);
  const double rk4_stable = radius_after("rk4", 0.40, 20), rk4_unstable = radius_after("rk4", 0.50, 20);
  const double euler = radius_after("euler", 0.05, 200), rk4_same_dt = radius_after("rk4", 0.05, 200);
  std::printf(
      "centre radius %.2e; rk4 dt 0.40: %.2e, dt 0.50: %.2e (20 steps); dt 0.05, 200 steps: euler %.2e, "
      "rk4 %.2e\n",
      r0, rk4_stable, rk4_unstable, euler, rk4_same_dt);
  EXPECT_LT(rk4_stable, r0);  // |R| = 0.51: inside the stability region, damped
  // |R| = 2.0 past the limit: the radius grows until the slower flow further out brings
  // w dt back inside the stability region (measured 60x in 20 steps, from 1e-3 to 6e-2).
  EXPECT_GT(rk4_unstable, 30 * r0);
  EXPECT_GT(euler, 100 * r0);         // |R| = 1.048 per step: Euler spirals out at any dt
  EXPECT_LT(rk4_same_dt, 1.01 * r0);  // while RK4 at the same dt keeps the radius
}

// The float32 stall (paper §6.2's dt = 1e-6): a displacement of 1e-6 per step is only
// about 8 float spacings near 1, so every position update rounds away a sizeable part of
// it. Kahan-compensated updates (compensation = "kahan") keep the lost part. Measured
// (200 particles, 100,000 steps): 1.1e-3 plain, 2.9e-8 compensated, 2.3e-14 in float64.
TEST(Accuracy, Float32StallIsFixedByCompensatedUpdates) {
  const double T = 1.0, t_end = 0.02;  // 20,000 steps of 1e-6
  const std::vector<std::string> base = {"precision=float32", "time.dt=1e-6", "time.steps=20000",
                                         "particles.count=64", "compensation=off"};
  Scene s0 = scene(kRotation, {"precision=float32", "time.steps=0"});
  const ParticleData p0 = run_and_gather(s0, MPI_COMM_WORLD);
  const ParticleData exact = rotation_exact(p0, T, t_end);
  std::vector<std::string> kahan = base;
  kahan.push_back("compensation=kahan");
  const double plain = max_distance(run_and_gather(scene(kRotation, base), MPI_COMM_WORLD), exact, 1.0);
  const double fixed = max_distance(run_and_gather(scene(kRotation, kahan), MPI_COMM_WORLD), exact, 1.0);
  std::printf("float32, dt = 1e-6, 20,000 steps: error %.3e plain, %.3e compensated\n", plain, fixed);
  EXPECT_GT(plain, 1e-5);  // the stall is there ...
  EXPECT_LT(fixed, 1e-6);  // ... and the compensation removes it
  EXPECT_LT(fixed * 100, plain);
}

// compensation = "auto" (the default) judges the scene: with dt = 1e-6 a step keeps 3.1
// bits of float32 near 1, so the rule turns compensation on and the stall is gone; with the
// vortex's dt = 0.01 a step keeps 16.6 bits and the run stays plain (what "off" gives, bit
// for bit); float64 stays plain at dt = 1e-6 (33.3 bits kept, 26 needed).
TEST(Accuracy, AutoCompensationTurnsOnWhereFloat32Stalls) {
  const double T = 1.0, t_end = 0.02;
  Scene s = scene(kRotation, {"precision=float32", "time.dt=1e-6", "time.steps=20000", "particles.count=64"});
  ASSERT_EQ(s.compensation, Compensation::auto_);
  auto e = make_engine(s, BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_TRUE(e->compensates());
  const CompensationJudgement& j = e->compensation_judgement();
  EXPECT_TRUE(j.stalls);
  EXPECT_DOUBLE_EQ(j.step, 1e-6);
  EXPECT_DOUBLE_EQ(j.spacing, 0x1p-23);
  EXPECT_NEAR(j.bits, std::log2(1e-6 / 0x1p-23), 1e-12);
  EXPECT_EQ(j.needed, 12);
  const ParticleData p0 = e->gather_particles(0);
  e->advance(20000);
  const ParticleData p1 = e->gather_particles(0);
  if (e->rank() == 0) {
    const ParticleData exact = rotation_exact(p0, T, t_end);
    const double err = max_distance(p1, exact, 1.0);
    std::printf("float32, dt = 1e-6, compensation = auto: error %.3e\n", err);
    EXPECT_LT(err, 1e-6);  // plain float32 is off by more than 1e-5 here (the test above)
  }

  Scene v = scene(kVortex, {"precision=float32", "time.dt=0.01", "time.steps=100"});
  auto ev = make_engine(v, BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_FALSE(ev->compensates());
  EXPECT_FALSE(ev->compensation_judgement().stalls);
  EXPECT_GT(ev->compensation_judgement().bits, 12);
  ev->advance(100);
  Scene off = scene(kVortex, {"precision=float32", "time.dt=0.01", "time.steps=100", "compensation=off"});
  expect_bitwise_equal(ev->gather_particles(0), run_and_gather(off, MPI_COMM_WORLD));

  Scene d = scene(kRotation, {"time.dt=1e-6", "time.steps=10"});
  auto ed = make_engine(d, BackendKind::omp, MPI_COMM_WORLD);
  EXPECT_FALSE(ed->compensates());
  EXPECT_EQ(ed->compensation_judgement().needed, 26);
  EXPECT_NEAR(ed->compensation_judgement().bits, std::log2(1e-6 / 0x1p-52), 1e-9);
}

// A compensated particle whose path turns around just at the periodic edge x = 0: its
// steps there are below half the float spacing of the image near x = 1, so a wrap
// rounds the image to x = 0 itself, again and again, until the velocity turns. Unless
// the wrap's remainder joins the compensation, the particle sticks at x = 0 for that
// while. Measured: 2.5e-5 off after t = 0.7 at dt = 2e-6 without that, 4.5e-9 with it
// (found as 1.3e-4 at dt = 1e-6 in a 1e5-particle run).
TEST(Accuracy, CompensatedParticlesDoNotStickAtAPeriodicEdge) {
  const double T = 1.0, t_end = 0.7, x_turn = T / M_PI;  // x(t) = x0 - (T/pi) sin(pi t/T)
  char region[160];
  std::snprintf(region, sizeof region, "particles.region_lo=[%.17g, 0.4]", x_turn - 5e-5);
  char region_hi[160];
  std::snprintf(region_hi, sizeof region_hi, "particles.region_hi=[%.17g, 0.6]", x_turn);
  const std::vector<std::string> sets = {"precision=float32",
                                         "compensation=kahan",
                                         "time.dt=2e-6",
                                         "time.steps=350000",
                                         "particles.count=16",
                                         region,
                                         region_hi};
  Scene s0 = scene(kRotation, {"precision=float32", "time.steps=0", "particles.count=16", region, region_hi});
  const ParticleData p0 = run_and_gather(s0, MPI_COMM_WORLD);
  const ParticleData exact = rotation_exact(p0, T, t_end);
  const double err = max_distance(run_and_gather(scene(kRotation, sets), MPI_COMM_WORLD), exact, 1.0);
  std::printf("compensated float32 turning at the periodic edge: error %.3e\n", err);
  EXPECT_LT(err, 1e-6);
}

// Compensation through periodic wraps: float32 + kahan on the rotation field (dt = 1e-6,
// 100,000 steps, 2,000 uniform particles); the particles that crossed x = 0 or y = 1 end
// as close to the exact path as those that never wrapped (within 2x). With a wrap that
// rounded its image away, the wrapped ones ended about 20x further off (3.1e-8 against
// 1.4e-9).
TEST(Accuracy, CompensationSurvivesPeriodicWraps) {
  const double T = 1.0, t_end = 0.1;
  const std::vector<std::string> sets = {"precision=float32",          "compensation=kahan",
                                         "time.dt=1e-6",               "time.steps=100000",
                                         "particles.count=2000",       "particles.distribution=\"uniform\""};
  Scene s0 = scene(kRotation, {"precision=float32", "time.steps=0", "particles.count=2000",
                               "particles.distribution=\"uniform\""});
  const ParticleData p0 = run_and_gather(s0, MPI_COMM_WORLD);
  const ParticleData end = run_and_gather(scene(kRotation, sets), MPI_COMM_WORLD);
  const double sx = (T / M_PI) * std::sin(M_PI * t_end / T), sy = (T / M_PI) * (1 - std::cos(M_PI * t_end / T));
  double wrapped = 0, kept = 0;
  int n_wrapped = 0;
  for (std::size_t i = 0; i < p0.size(); ++i) {
    ASSERT_EQ(p0.id[i], end.id[i]);
    double dx = end.x[i] - (p0.x[i] - sx), dy = end.y[i] - (p0.y[i] + sy);
    dx -= std::round(dx), dy -= std::round(dy);
    const double e = std::hypot(dx, dy);
    // x falls steadily and y rises steadily over [0, T/2]: each crosses its edge at most once.
    const bool wraps = p0.x[i] < sx || p0.y[i] + sy >= 1;
    n_wrapped += wraps;
    (wraps ? wrapped : kept) = std::max(wraps ? wrapped : kept, e);
  }
  std::printf("compensated float32, 100,000 steps: %d of %zu particles wrapped; largest error %.3e wrapped, "
              "%.3e not\n",
              n_wrapped, p0.size(), wrapped, kept);
  EXPECT_GT(n_wrapped, 100);
  EXPECT_LT(kept, 1e-8);
  EXPECT_LE(wrapped, 2 * kept);
}

// The paper's vortex benchmark setting: RK4, dt = 0.01, 800 steps = one period.
// Measured maximum return error for this 4,096-particle blob: 9.7e-9 (float64, OpenMP).
TEST(Accuracy, Rk4VortexReturnsWithinTolerance) {
  const char* blob = R"(
integrator = "rk4"
[particles]
count = 4096
seed = 2013
distribution = "gaussian"
mean = [0.5, 0.75]
sigma = 0.08
[field]
type = "vortex"
[time]
dt = 0.01
steps = 800
)";
  Scene s = scene(blob);
  Scene s0 = scene(blob, {"time.steps=0"});
  const double err = max_distance(run_and_gather(s, MPI_COMM_WORLD), run_and_gather(s0, MPI_COMM_WORLD));
  std::printf("rk4 vortex dt=0.01, 800 steps: max return error %.3e\n", err);
  EXPECT_LT(err, 1e-7);
}

}  // namespace
}  // namespace drift::test

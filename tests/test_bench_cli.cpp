// The benchmarks' and the planner's commands of the drift executable: `drift bench
// histogram`, `drift bench accuracy` and `drift plan`, their outputs and their refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "cli_fixture.hpp"

namespace {

using drift::test::Cli;
using drift::test::csv_rows;
using drift::test::drift;
using drift::test::Result;
using drift::test::shell;

TEST_F(Cli, HistogramBenchmarkPrintsEveryMethod) {
  const std::string json = (dir_ / "h.json").string();
  const Result r =
      drift("bench histogram --particles 2000 --cells 10,64 --reps 1 --backend omp --json " + json);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* m : {"privatized", "atomic", "reduction"}) EXPECT_NE(r.output.find(m), std::string::npos);
  EXPECT_EQ(r.output.find("MISMATCH"), std::string::npos) << r.output;
  std::ifstream in(json);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"counts_agree\": true"), std::string::npos) << text;
  EXPECT_EQ(text.find("\"counts_agree\": false"), std::string::npos) << text;
}

TEST_F(Cli, AccuracyBenchmarkWritesConvergingRows) {
  const std::string csv = (dir_ / "acc.csv").string();
  const Result r = drift(
      "bench accuracy --scenes rotation --integrators rk4 --precision float64 --steps 10,20 --particles 50 "
      "--backend omp --csv " +
      csv);
  ASSERT_EQ(r.code, 0) << r.output;
  std::string header;
  const auto rows = csv_rows(csv, &header);
  EXPECT_EQ(
      header,
      "scene,integrator,precision,backend,steps,dt,particles,seconds,seconds_per_particle_step,max_error,"
      "periods,ranks");
  ASSERT_EQ(rows.size(), 2u);
  const double ea = std::stod(rows[0][9]), eb = std::stod(rows[1][9]);
  EXPECT_GT(ea / eb, 12.0) << ea << " " << eb;  // RK4: halving dt divides the error by about 16
}

// --periods k runs k times the span with the same dt; the vortex returns at every period,
// and its RK4 error grows slowly (docs/ACCURACY.md: about linearly).
TEST_F(Cli, AccuracyBenchmarkRunsSeveralPeriods) {
  const std::string csv = (dir_ / "periods.csv").string();
  const Result r = drift(
      "bench accuracy --scenes vortex --integrators rk4 --precision float64 --steps 400 --periods 1,3 "
      "--particles 20 --backend omp --csv " +
      csv);
  ASSERT_EQ(r.code, 0) << r.output;
  std::string header;
  const auto rows = csv_rows(csv, &header);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][4], "400");
  EXPECT_EQ(rows[1][4], "1200");
  EXPECT_EQ(rows[0][5], rows[1][5]);  // the same dt
  EXPECT_EQ(rows[1][10], "3");
  const double e1 = std::stod(rows[0][9]), e3 = std::stod(rows[1][9]);
  EXPECT_LT(e1, 1e-6);
  EXPECT_GT(e3, e1);
  EXPECT_LT(e3, 10 * e1);
}

// Particles that cross several subdomains (and the periodic box) a step, on 4 ranks:
// none is lost and each lands where the exact solution says, to rounding, as on 1 rank.
TEST_F(Cli, AccuracyBenchmarkJumpsAcrossSubdomainsOnFourRanks) {
  std::string errors[2];
  for (int np : {1, 4}) {
    const std::string csv = (dir_ / ("jumps" + std::to_string(np) + ".csv")).string();
    const Result r =
        shell(std::string(MPIEXEC) + " --oversubscribe -np " + std::to_string(np) + " " + DRIFT_BIN +
              " bench accuracy --scenes jumps --integrators rk4 --precision float64 --steps 2,4 "
              "--particles 300 --backend omp --csv " +
              csv);
    ASSERT_EQ(r.code, 0) << r.output;
    std::string header;
    const auto rows = csv_rows(csv, &header);
    ASSERT_EQ(rows.size(), 2u);
    for (const auto& row : rows) {
      EXPECT_EQ(row[11], std::to_string(np));
      EXPECT_LT(std::stod(row[9]), 1e-13) << "dt " << row[5] << " on " << np << " ranks";
    }
    errors[np == 1 ? 0 : 1] = rows[0][9] + " " + rows[1][9];
  }
  EXPECT_EQ(errors[0], errors[1]);
}

TEST_F(Cli, AccuracyBenchmarkNamesABadIntegrator) {
  const Result r = drift("bench accuracy --scenes uniform --integrators rk5 --backend omp");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("key 'integrator' must be one of"), std::string::npos) << r.output;
}

/// The largest distance between the positions of two `id,x,y` files with the same ids.
double max_csv_distance(const std::string& a, const std::string& b) {
  std::ifstream fa(a), fb(b);
  std::string la, lb;
  std::getline(fa, la);
  std::getline(fb, lb);
  double worst = -1;
  while (std::getline(fa, la) && std::getline(fb, lb)) {
    double ia, xa, ya, ib, xb, yb;
    std::sscanf(la.c_str(), "%lf,%lf,%lf", &ia, &xa, &ya);
    std::sscanf(lb.c_str(), "%lf,%lf,%lf", &ib, &xb, &yb);
    if (ia != ib) return 1e300;
    worst = std::fmax(worst, std::hypot(xa - xb, ya - yb));
  }
  return worst;
}

TEST_F(Cli, PlanRecommendsARunThatMeetsTheTolerance) {
  // The vortex returns to its start at t = T, so the run's error is the distance to the start.
  write(scene_,
        "[particles]\ncount = 512\nmean = [0.5, 0.75]\nsigma = 0.08\n[field]\ntype = \"vortex\"\n"
        "period = 8.0\n[time]\ndt = 0.01\nsteps = 800\n[accuracy]\ntolerance = 1e-6\n");
  const std::string planned = (dir_ / "planned.toml").string();
  const Result p = drift("plan " + scene_ + " --backend omp --pilot-particles 64 --write " + planned);
  ASSERT_EQ(p.code, 0) << p.output;
  EXPECT_NE(p.output.find("<- recommended"), std::string::npos) << p.output;
  // From the span in one step down, with a verdict for every candidate that lost.
  EXPECT_NE(p.output.find("searched dt from 8 to "), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("outside the error model: the pilots left the flow"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("outside the error model: the error fell "), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("error above half the tolerance"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("x the recommended cost"), std::string::npos) << p.output;
  const Result r = drift("run " + planned + " --backend omp --out " + out() +
                         " --set output.initial_csv=i.csv --set output.final_csv=f.csv");
  ASSERT_EQ(r.code, 0) << r.output;
  const double err = max_csv_distance(out() + "/i.csv", out() + "/f.csv");
  EXPECT_GE(err, 0.0);
  EXPECT_LE(err, 1e-6) << p.output;
}

TEST_F(Cli, PlanNeedsATolerance) {
  const Result r = drift("plan " + scene_ + " --backend omp");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift plan needs accuracy.tolerance > 0 (in the scene or --set)"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, PlanRefusesBadRangesAndTolerances) {
  const std::string plan = "plan " + scene_ + " --backend omp --set accuracy.tolerance=1e-6 ";
  Result r = drift(plan + "--dt-min 0.1 --dt-max 0.01");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift plan: the dt range is empty: --dt-min 0.1 is above --dt-max 0.01"),
            std::string::npos)
      << r.output;
  r = drift(plan + "--dt-min 0.006 --dt-max 0.009");  // between the levels 0.01 and 0.005
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("drift plan: no dt of the search lies within --dt-min 0.006 and --dt-max 0.009 "
                          "(the span is 0.02)"),
            std::string::npos)
      << r.output;
  r = drift(plan + "--dt-min 0");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--dt-min"), std::string::npos) << r.output;
  r = drift(plan + "--pilot-particles 0");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--pilot-particles"), std::string::npos) << r.output;
  for (const char* bad : {"inf", "nan", "-1e-6"}) {
    r = drift("plan " + scene_ + " --backend omp --set accuracy.tolerance=" + bad);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("key 'accuracy.tolerance' must be a finite number >= 0"), std::string::npos)
        << r.output;
  }
}

TEST_F(Cli, PlanSaysWhenNoCandidateMeetsTheTolerance) {
  const Result r =
      drift("plan " + scene_ + " --backend omp --pilot-particles 8 --set accuracy.tolerance=1e-30");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("no candidate meets accuracy.tolerance = 1e-30; the most accurate is"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, HistogramBenchmarkRejectsZeroCells) {
  const Result r = drift("bench histogram --cells 0 --backend omp");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--cells"), std::string::npos) << r.output;
}

}  // namespace

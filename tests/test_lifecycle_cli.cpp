// Particles that come and go from the command line: a source and an open boundary write
// their counts and attributes into final.csv, balance.csv and summary.json; bad
// particles.attributes, [[release]] tables and particles.max_age stop the run with exit
// code 2, a message naming the key, and nothing written. Runs the real binary.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli.hpp"

namespace {

namespace fs = std::filesystem;

using drift::test::drift;
using drift::test::Result;

const char* kSource = R"(particles.count = 200
particles.distribution = "uniform"
particles.attributes = ["age", "x0", "speed"]
domain.boundary = "open"
field.type = "uniform"
field.u = 0.5
field.v = 0.0
time.dt = 0.01
time.steps = 120
output.final_csv = "final.csv"

[[release]]
at = [0.1, 0.5]
count = 10
every = 10
)";

class LifecycleCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drift-life-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = (dir_ / "s.toml").string();
    write(kSource);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& text) const { std::ofstream(scene_) << text; }
  std::string out() const { return (dir_ / "out").string(); }
  void expect_bad(const std::string& extra, const std::string& message) const {
    drift::test::expect_refused("run " + scene_ + " --out " + out() + " " + extra, out(), message);
  }
  /// The scene with one more [[release]] table.
  void expect_bad_release(const std::string& table, const std::string& message) const {
    write(std::string(kSource) + "\n[[release]]\n" + table + "\n");
    expect_bad("", message);
  }
  fs::path dir_;
  std::string scene_;
};

TEST_F(LifecycleCli, TheCountsAndAttributesReachTheOutputs) {
  const Result r = drift("run " + scene_ + " --out " + out());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream csv(out() + "/final.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "id,x,y,age,x0,speed");
  std::size_t rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  std::ifstream js(out() + "/summary.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  const auto& c = j["particle_counts"];
  EXPECT_EQ(c["initial"], 200);
  EXPECT_EQ(c["released"], 130);  // steps 0, 10, ..., 120
  EXPECT_EQ(c["alive"].get<long long>(), 200 + 130 - c["removed"].get<long long>());
  EXPECT_GT(c["removed"].get<long long>(), 0);
  EXPECT_EQ(rows, c["alive"].get<std::size_t>());
  std::ifstream bal(out() + "/balance.csv");
  std::getline(bal, header);
  EXPECT_EQ(header, "step,t,max_over_min,max_over_mean,balanced,step_seconds,balance_seconds,alive,released,removed");
}

TEST_F(LifecycleCli, BadAttributesAreRefusedNamingTheKey) {
  const std::string known = "key 'particles.attributes' must be an array of distinct names from \"age\", \"x0\", "
                            "\"y0\", \"distance\", \"u\", \"v\", \"speed\"";
  expect_bad("--set 'particles.attributes=[\"age\", \"temperature\"]'", known + "; \"temperature\" is not one");
  expect_bad("--set 'particles.attributes=[\"age\", \"age\"]'", known + "; \"age\" is named twice");
  expect_bad("--set 'particles.attributes=[1]'", known + " (got [1])");
  expect_bad("--set particles.max_age=0", "key 'particles.max_age' must be a finite number > 0 (got 0)");
  expect_bad("--set particles.max_age=-1", "key 'particles.max_age' must be a finite number > 0 (got -1)");
}

TEST_F(LifecycleCli, BadReleasesAreRefusedNamingTheTable) {
  expect_bad_release("at = [1.5, 0.5]\ncount = 5\nevery = 2",
                     "key 'release[2].at' must lie inside the domain [0, 1] x [0, 1] (got [1.5, 0.5])");
  expect_bad_release("lo = [0.1, 0.1]\nhi = [0.5, 1.2]\ncount = 5\nevery = 2",
                     "key 'release[2].hi' must lie inside the domain [0, 1] x [0, 1] (got [0.5, 1.2])");
  expect_bad_release("at = [0.5, 0.5]\ncount = 5\nevery = 2\nstart = 3.0",
                     "key 'release[2].start' must lie in the run's time [0, 1.2] (got 3)");
  expect_bad_release("at = [0.5, 0.5]\ncount = 5\nevery = 2\nstart = 0.5\nstop = 0.2",
                     "key 'release[2].stop' must be at or after its start 0.5 (got 0.2)");
  expect_bad_release("at = [0.5, 0.5]\ncount = -5\nevery = 2", "key 'release[2].count' must be an integer >= 1 (got -5)");
  expect_bad_release("at = [0.5, 0.5]\ncount = 5\nevery = 0", "key 'release[2].every' must be an integer >= 1 (got 0)");
  expect_bad_release("at = [0.5, 0.5]\nevery = 2",
                     "key 'release[2].count' must be an integer >= 1 (particles per release) (got nothing)");
  expect_bad_release("count = 5\nevery = 2",
                     "key 'release[2]' must be one place: at = [x, y], from and to (a segment) or lo and hi (a box) "
                     "(got none)");
  expect_bad_release("at = [0.5, 0.5]\ncount = 5\nevery = 2\nrate = 3",
                     "key 'release[2].rate' must be one of the keys at, from, to, lo, hi, count, every, start, stop "
                     "(got an unknown key)");
  expect_bad_release("from = [0.5, 0.5]\ncount = 5\nevery = 2",
                     "key 'release[2].to' must be given with 'release[2].from' (a segment) (got nothing)");
}

TEST_F(LifecycleCli, UserAttributesReachFinalCsvWithTheirInitialValues) {
  write(std::string(kSource) +
        "\n[[attribute]]\nname = \"mass\"\ninitial = 0.25\n[[attribute]]\nname = \"tag\"\ntype = \"int32\"\n"
        "initial = 3\n");
  const Result r = drift("run " + scene_ + " --out " + out() + " --set 'particles.attributes=[\"distance\"]'");
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream f(out() + "/final.csv");
  std::string header, row;
  std::getline(f, header);
  EXPECT_EQ(header, "id,x,y,distance,mass,tag");
  int rows = 0;
  while (std::getline(f, row)) {
    std::stringstream ss(row);
    std::string cell[6];
    for (auto& c : cell) std::getline(ss, c, ',');
    EXPECT_EQ(cell[4], "0.25") << row;
    EXPECT_EQ(cell[5], "3") << row;
    ++rows;
  }
  EXPECT_GT(rows, 10);
}

TEST_F(LifecycleCli, BadUserAttributesAreRefusedNamingTheTable) {
  const auto bad = [&](const std::string& table, const std::string& message) {
    write(std::string(kSource) + "\n[[attribute]]\nname = \"C\"\n[[attribute]]\n" + table + "\n");
    expect_bad("", message);
  };
  bad("name = \"m\"\ntype = \"float16\"",
      "key 'attribute[2].type' must be one of \"float64\", \"float32\", \"int64\", \"int32\" (got \"float16\")");
  bad("name = \"C\"", "key 'attribute[2].name' must differ from the other attributes' names (got \"C\", also "
                      "attribute[1].name)");
  bad("name = \"age\"", "key 'attribute[2].name' must differ from id, x, y and the built-in attributes \"age\", "
                        "\"x0\", \"y0\", \"distance\", \"u\", \"v\", \"speed\" (got \"age\")");
  bad("name = \"x\"", "key 'attribute[2].name' must differ from id, x, y");
  bad("name = \"2nd\"",
      "key 'attribute[2].name' must be a name of letters, digits and '_' that starts with a letter (got \"2nd\")");
  bad("type = \"int32\"", "key 'attribute[2].name' must be given (the attribute's name in the outputs) (got nothing)");
  bad("name = \"n\"\ntype = \"int32\"\ninitial = 1.5",
      "key 'attribute[2].initial' must be an integer of magnitude at most 2147483647 (an int32 attribute) (got 1.5)");
  bad("name = \"n\"\ntype = \"float32\"\ninitial = 1e300",
      "key 'attribute[2].initial' must be a finite number a float32 holds (got 1e+300)");
  bad("name = \"n\"\nunit = \"kg\"",
      "key 'attribute[2].unit' must be one of the keys name, type, initial (got an unknown key)");
  std::string many = kSource;
  for (int k = 0; k < 17; ++k) many += "\n[[attribute]]\nname = \"a" + std::to_string(k) + "\"\n";
  write(many);
  expect_bad("", "key 'attribute' must leave at most 16 carried columns (got 19: release_step, x0, a0:float64, a1:float64");
}

TEST_F(LifecycleCli, AnEmptyStartNeedsASource) {
  write("particles.count = 0\n");
  expect_bad("", "key 'particles.count' must be an integer >= 1 (got 0): a run starts empty only with a "
                 "[[release]] table");
}

}  // namespace

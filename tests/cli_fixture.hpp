// The fixture of the tests that run the drift executable on a scene of their own
// (test_cli.cpp, test_bench_cli.cpp, test_restart_cli.cpp): a fresh folder a test, a small
// scene in it, and the expectation of a refusal (exit code 2, the message, no output).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"

namespace drift::test {

namespace fs = std::filesystem;

/// The CSV's rows (after the header) as cells.
inline std::vector<std::vector<std::string>> csv_rows(const std::string& path, std::string* header) {
  std::ifstream in(path);
  std::getline(in, *header);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("drift-cli-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = (dir_ / "s.toml").string();
    write(scene_, "[particles]\ncount = 16\n[time]\nsteps = 2\n");
  }
  void TearDown() override { fs::remove_all(dir_); }
  static void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }
  std::string out() const { return (dir_ / "out").string(); }
  /// Runs `drift run` on the scene and expects exit code 2, `message`, and no output directory.
  void expect_bad(const std::string& extra, const std::string& message) {
    drift::test::expect_refused("run " + scene_ + " --out " + out() + " " + extra, out(), message);
  }
  fs::path dir_;
  std::string scene_;
};

/// A file's bytes.
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace drift::test

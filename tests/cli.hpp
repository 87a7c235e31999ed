// Running the drift executable from a test: its exit code and output.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace drift::test {

struct Result {
  int code;
  std::string output;
};

/// Runs a shell command line; its exit code and output (stdout and stderr).
inline Result shell(const std::string& cmd) {
  std::FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Runs `drift ARGS` (the binary CMake names in DRIFT_BIN).
inline Result drift(const std::string& args) {
  return shell(std::string(DRIFT_BIN) + " " + args);
}

/// Runs `drift ARGS` and expects exit code 2, `message` in its output and nothing at `out`.
inline void expect_refused(const std::string& args, const std::string& out, const std::string& message) {
  const Result r = drift(args);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(message), std::string::npos) << "expected: " << message << "\ngot: " << r.output;
  EXPECT_FALSE(std::filesystem::exists(out)) << "partial output written for: " << args;
}

}  // namespace drift::test

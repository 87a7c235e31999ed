// Progress reporting on rank 0: one updating line on a terminal, plain
// periodic lines otherwise (logs, batch systems).
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>

namespace drift::app {

class Progress {
 public:
  /// `period` seconds between updates (0 = never), on a terminal and in a log alike.
  /// `first_step`: where the run starts (a restart), for the rate and the ETA.
  Progress(std::int64_t total_steps, double particles, double period, std::FILE* out,
           std::int64_t first_step = 0);
  /// Called after every step; prints when the period has passed. `particle_steps`: the work
  /// done since the start, where the particle count changes (< 0: the count given times the steps).
  void update(std::int64_t step, double t, double particle_steps = -1);
  /// Ends the updating line, if one was started.
  void finish();

 private:
  void print(std::int64_t step, double t, double elapsed, double particle_steps);

  std::int64_t total_, first_;
  double particles_, period_;
  std::FILE* out_;
  bool tty_, printed_ = false;
  std::chrono::steady_clock::time_point start_;
  double next_;
};

}  // namespace drift::app

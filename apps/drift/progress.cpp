#include "progress.hpp"

#include <unistd.h>

#include <cmath>

namespace drift::app {

Progress::Progress(std::int64_t total, double particles, double period, std::FILE* out,
                   std::int64_t first_step)
    : total_(total),
      first_(first_step),
      particles_(particles),
      period_(period),
      out_(out),
      tty_(::isatty(::fileno(out)) == 1),
      start_(std::chrono::steady_clock::now()),
      next_(period) {}

void Progress::update(std::int64_t step, double t, double particle_steps) {
  if (period_ <= 0) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (elapsed < next_) return;
  next_ = elapsed + period_;
  print(step, t, elapsed, particle_steps);
}

void Progress::print(std::int64_t step, double t, double elapsed, double particle_steps) {
  const double done = double(step - first_);
  const double work = particle_steps >= 0 ? particle_steps : particles_ * done;
  const double rate = elapsed > 0 ? work / elapsed : 0;
  const double eta = done > 0 ? elapsed * double(total_ - step) / done : 0;
  const long e = std::lround(eta);
  std::fprintf(out_, "%sstep %lld/%lld  t = %.6g  %.3g particle-steps/s  ETA %ld:%02ld:%02ld%s",
               tty_ ? "\r" : "", static_cast<long long>(step), static_cast<long long>(total_), t, rate,
               e / 3600, (e / 60) % 60, e % 60, tty_ ? "   " : "\n");
  std::fflush(out_);
  printed_ = true;
}

void Progress::finish() {
  if (tty_ && printed_) std::fputc('\n', out_);
}

}  // namespace drift::app

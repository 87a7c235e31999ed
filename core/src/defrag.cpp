#include "drift/defrag.hpp"

#include <algorithm>
#include <cmath>

namespace drift {

ResortFit fit_resort_model(const std::vector<double>& acc) {
  // acc[m] is the time of steps 0..m since the re-sort: Tsum(m) = A (1 + m) + B (m + m^2)
  // (eq. 14 is this sum of T_i = A + 2 B i). Normal equations of the 2x2 system.
  ResortFit r;
  const std::size_t n = acc.size();
  if (n < 3) return r;
  double s11 = 0, s12 = 0, s22 = 0, b1 = 0, b2 = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double m = double(k);
    const double f1 = 1 + m, f2 = m + m * m;
    s11 += f1 * f1;
    s12 += f1 * f2;
    s22 += f2 * f2;
    b1 += f1 * acc[k];
    b2 += f2 * acc[k];
  }
  const double det = s11 * s22 - s12 * s12;
  if (!(std::fabs(det) > 1e-300)) return r;
  r.A = (b1 * s22 - b2 * s12) / det;
  r.B = (s11 * b2 - s12 * b1) / det;
  r.ok = std::isfinite(r.A) && std::isfinite(r.B);
  return r;
}

double optimal_interval(double A, double B, double tsort, double lo, double hi) {
  if (!(B > 0)) return hi;
  const double s = std::sqrt(std::max(A + tsort, 0.0) / B);
  return std::clamp(s, lo, hi);
}

ResortScheduler::ResortScheduler(DefragMode mode, int interval, int min_interval, int max_interval)
    : mode_(mode),
      interval_(std::max(interval, 1)),
      min_interval_(min_interval),
      max_interval_(max_interval) {}

void ResortScheduler::record_step(double seconds) {
  const double prev = accumulated_.empty() ? 0.0 : accumulated_.back();
  accumulated_.push_back(prev + seconds);
}

bool ResortScheduler::due() const {
  if (mode_ == DefragMode::compact) return false;
  return int(accumulated_.size()) >= interval_;
}

void ResortScheduler::record_sort(double seconds) {
  ++sorts_;
  tsort_ = seconds;
  if (mode_ == DefragMode::auto_) {
    fit_ = fit_resort_model(accumulated_);
    if (fit_.ok) {
      s_opt_ = optimal_interval(fit_.A, fit_.B, tsort_, min_interval_, max_interval_);
      interval_ = int(std::lround(s_opt_));
    }
  }
  accumulated_.clear();
}

}  // namespace drift

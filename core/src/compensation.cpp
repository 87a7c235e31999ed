#include "drift/compensation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "drift/scene.hpp"

namespace drift {
namespace {

/// The distance from |x| to the next larger number of type T (its spacing there).
template <class T>
double spacing_at(double x) {
  const T a = T(std::fabs(x));
  return double(std::nextafter(a, std::numeric_limits<T>::infinity())) - double(a);
}

}  // namespace

CompensationJudgement judge_compensation(const Scene& s, double speed) {
  CompensationJudgement j;
  const bool f32 = s.precision == Precision::float32;
  const double largest = std::max({std::fabs(s.lo_x), std::fabs(s.hi_x), std::fabs(s.lo_y), std::fabs(s.hi_y)});
  j.spacing = f32 ? spacing_at<float>(largest) : spacing_at<double>(largest);
  j.needed = (f32 ? std::numeric_limits<float>::digits : std::numeric_limits<double>::digits) / 2;
  j.step = std::fabs(speed) * std::fabs(s.dt);
  j.bits = j.step > 0 ? std::log2(j.step / j.spacing) : 0.0;
  j.stalls = j.step > 0 && j.bits < j.needed;  // a still field: no step to judge
  char line[320];
  if (j.step > 0)
    std::snprintf(line, sizeof line,
                  "a step moves up to %.3g (the field's top speed %.3g times dt), %.3g %s spacings at "
                  "%.3g, and keeps %.1f bits of it: %s %d",
                  j.step, speed, j.spacing > 0 ? j.step / j.spacing : 0.0, f32 ? "float32" : "float64", largest,
                  j.bits, j.stalls ? "fewer than" : "at least", j.needed);
  else
    std::snprintf(line, sizeof line, "the field is still at the start (top speed %.3g): no step to judge", speed);
  j.reason = line;
  return j;
}

}  // namespace drift

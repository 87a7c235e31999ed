// The kernels of particles that come and go, written once for both backends:
// StartColumns (the carried columns of particles as they are released) and RemoveKernel
// (particles that left an open box or grew too old become holes). Simulation
// (simulation.hpp) launches them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "drift/domain.hpp"
#include "drift/macros.hpp"
#include "drift/detail/particles.hpp"

namespace drift {

/// The carried columns of slot i for a particle released at `step` at its position now:
/// the release step, x0 and y0 as float64 bits, a distance of 0 (each one where the layout
/// carries it), and the user attributes' initial words.
template <class Real>
struct StartColumns {
  const Real *x, *y;
  CarriedColumns c;
  int release_step, x0, y0, distance;  ///< columns, -1 when not carried
  int user, user_count;                ///< the first user attribute's column, and how many
  std::uint64_t initial[kMaxCarried];  ///< each user attribute's initial word
  std::int64_t step;
  DRIFT_INLINE static std::uint64_t bits(double v) {
    std::uint64_t w;
    std::memcpy(&w, &v, sizeof w);
    return w;
  }
  DRIFT_INLINE void operator()(std::size_t i) const {
    if (release_step >= 0) c.col[release_step][i] = std::uint64_t(step);
    if (x0 >= 0) c.col[x0][i] = bits(double(x[i]));
    if (y0 >= 0) c.col[y0][i] = bits(double(y[i]));
    if (distance >= 0) c.col[distance][i] = 0;  // the bits of 0.0
    for (int a = 0; a < user_count; ++a) c.col[user + a][i] = initial[a];
  }
};

/// Marks slot i a hole when its particle is outside the box of an open boundary or older
/// than max_age (max_age > 0, with the release step carried); returns 0 for a particle it
/// removed and -1 otherwise (Backend::transform_select counts them).
template <class Real>
struct RemoveKernel {
  const Real *x, *y, *cx, *cy;  ///< cx, cy null without compensation
  int* dest;
  const std::uint64_t* release_step;  ///< null when not carried
  Domain<Real> domain;
  bool open;
  std::int64_t step;
  double dt, max_age;
  DRIFT_INLINE int operator()(std::size_t i) const {
    if (dest[i] == kHole) return -1;
    const Vec2<Real> p{cx ? x[i] + cx[i] : x[i], cy ? y[i] + cy[i] : y[i]};
    const bool outside = open && !domain.contains(p);
    // An age a hair above max_age from the rounding of steps x dt is max_age itself.
    const bool old = release_step && max_age > 0 &&
                     double(step - std::int64_t(release_step[i])) * dt > max_age * (1 + 1e-12);
    if (!(outside || old)) return -1;
    dest[i] = kHole;
    return 0;
  }
};

}  // namespace drift

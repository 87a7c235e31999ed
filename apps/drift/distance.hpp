// The largest distance between two particle sets sorted by id, in the scene's box
// (across the walls of a periodic one).
#pragma once

#include <algorithm>
#include <cmath>

#include "drift/engine.hpp"
#include "drift/scene.hpp"

namespace drift::app {

inline double max_distance(const ParticleData& a, const ParticleData& b, const Scene& s) {
  const bool periodic = s.boundary == Boundary::periodic;
  const double wx = s.hi_x - s.lo_x, wy = s.hi_y - s.lo_y;
  double worst = 0;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) {
    double dx = a.x[i] - b.x[i], dy = a.y[i] - b.y[i];
    if (periodic) {
      dx -= wx * std::round(dx / wx);
      dy -= wy * std::round(dy / wy);
    }
    worst = std::max(worst, std::hypot(dx, dy));
  }
  return worst;
}

}  // namespace drift::app

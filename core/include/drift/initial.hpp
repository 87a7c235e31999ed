// Initial particle distributions. A particle's start is a pure function of
// (spec, id): it does not depend on the rank that creates it, the number of
// ranks or threads, or the order of evaluation.
#pragma once

#include <cmath>
#include <cstdint>

#include "drift/macros.hpp"

namespace drift {

enum class Distribution { uniform, gaussian, lattice };

/// What a scene says about the initial state, in float64.
struct InitialSpec {
  Distribution kind = Distribution::gaussian;
  std::uint64_t seed = 1;
  std::uint64_t count = 4096;                      ///< the paper's vortex run (2^12)
  double mean_x = 0.5, mean_y = 0.5, sigma = 0.1;  ///< gaussian
  double region_lo_x = 0, region_lo_y = 0;         ///< uniform / lattice: the filled rectangle
  double region_hi_x = 1, region_hi_y = 1;
  double box_lo_x = 0, box_lo_y = 0, box_hi_x = 1, box_hi_y = 1;  ///< the domain
};

/// SplitMix64 finaliser: a bijective 64-bit mixer with good avalanche.
DRIFT_INLINE std::uint64_t mix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// The k-th uniform double in [0, 1) of particle `id` under `seed` (53 random bits).
DRIFT_INLINE double uniform01(std::uint64_t seed, std::uint64_t id, std::uint64_t k) {
  const std::uint64_t h = mix64(mix64(mix64(seed) ^ id) ^ (k * 0xD1B54A32D192ED03ull));
  return double(h >> 11) * 0x1.0p-53;
}

/// Start position of particle `id`.
///  uniform:  independent uniform x, y in the region.
///  gaussian: N(mean, sigma^2 I) by Box-Muller, truncated to the domain by redrawing
///            (attempt k uses the counters 2k, 2k+1); after 64 rejected attempts (only
///            when almost all the mass lies outside) the last draw is clamped to the box.
///  lattice:  the cell centres of an nx x ny grid over the region, nx = ceil(sqrt(N w/h)),
///            filled row by row in id order.
DRIFT_INLINE Vec2<double> initial_position(const InitialSpec& s, std::uint64_t id) {
  const double rw = s.region_hi_x - s.region_lo_x, rh = s.region_hi_y - s.region_lo_y;
  switch (s.kind) {
    case Distribution::uniform:
      return {s.region_lo_x + rw * uniform01(s.seed, id, 0), s.region_lo_y + rh * uniform01(s.seed, id, 1)};
    case Distribution::lattice: {
      const double n = double(s.count);
      std::uint64_t nx = std::uint64_t(std::ceil(std::sqrt(n * rw / rh)));
      if (nx < 1) nx = 1;
      const std::uint64_t ny = (s.count + nx - 1) / nx;
      const std::uint64_t i = id % nx, j = id / nx;
      return {s.region_lo_x + rw * (double(i) + 0.5) / double(nx),
              s.region_lo_y + rh * (double(j) + 0.5) / double(ny)};
    }
    case Distribution::gaussian:
    default: {
      Vec2<double> p{s.mean_x, s.mean_y};
      for (std::uint64_t k = 0; k < 64; ++k) {
        const double u1 = 1.0 - uniform01(s.seed, id, 2 * k);  // (0, 1]: log is finite
        const double u2 = uniform01(s.seed, id, 2 * k + 1);
        const double r = s.sigma * std::sqrt(-2.0 * std::log(u1));
        const double a = 2.0 * pi<double>() * u2;
        p = {s.mean_x + r * std::cos(a), s.mean_y + r * std::sin(a)};
        if (p.x >= s.box_lo_x && p.x < s.box_hi_x && p.y >= s.box_lo_y && p.y < s.box_hi_y) return p;
      }
      p.x = std::fmin(std::fmax(p.x, s.box_lo_x), std::nextafter(s.box_hi_x, s.box_lo_x));
      p.y = std::fmin(std::fmax(p.y, s.box_lo_y), std::nextafter(s.box_hi_y, s.box_lo_y));
      return p;
    }
  }
}

}  // namespace drift

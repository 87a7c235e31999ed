// Portability macros shared by host-only and device-compiled translation units.
#pragma once

#if defined(__CUDACC__)
#define DRIFT_HD __host__ __device__
#define DRIFT_INLINE __host__ __device__ __forceinline__
#else
#define DRIFT_HD
#define DRIFT_INLINE inline
#endif

#include <cmath>

namespace drift {

/// pi in the working precision.
template <class Real>
DRIFT_INLINE constexpr Real pi() {
  return Real(3.141592653589793238462643383279502884);
}

/// sin(pi*x) and cos(pi*x); on the device the fused CUDA intrinsic, on the host glibc's
/// sincos (one argument reduction for both: 2.3x faster than sin and cos apart).
DRIFT_INLINE void sincospi(double x, double* s, double* c) {
#if defined(__CUDA_ARCH__)
  ::sincospi(x, s, c);
#else
  __builtin_sincos(pi<double>() * x, s, c);
#endif
}

DRIFT_INLINE void sincospi(float x, float* s, float* c) {
#if defined(__CUDA_ARCH__)
  ::sincospif(x, s, c);
#else
  __builtin_sincosf(pi<float>() * x, s, c);
#endif
}

/// sin(pi*x) and cos(pi*x) with the GPU's fast float32 intrinsic (__sincosf: a few
/// ulp near 0, absolute error about 1e-6 over [-1, 1]; docs/ACCURACY.md); exact
/// elsewhere: float64 and the host have no faster path.
DRIFT_INLINE void fast_sincospi(float x, float* s, float* c) {
#if defined(__CUDA_ARCH__)
  __sincosf(pi<float>() * x, s, c);
#else
  sincospi(x, s, c);
#endif
}
DRIFT_INLINE void fast_sincospi(double x, double* s, double* c) {
  sincospi(x, s, c);
}

/// sin(pi (x + d)) and cos(pi (x + d)) from s = sin(pi x) and c = cos(pi x), for |d| <= 1/64
/// (the caller guarantees it): the angle-addition formulas with sin(pi d) to d^7 and cos(pi d)
/// to d^8 of their Taylor series (truncation below 5e-18, under a tenth of an ulp of float64
/// near 1). 13 multiply-adds, against about 22 for a sincospi and its argument reduction.
template <class Real>
DRIFT_INLINE void sincospi_shifted(Real s, Real c, Real d, Real* sd, Real* cd) {
  constexpr double p = pi<double>(), p2 = p * p, p3 = p2 * p, p4 = p2 * p2;
  const Real d2 = d * d;
  const Real sin_d =
      d * (Real(p) + d2 * (Real(-p3 / 6) + d2 * (Real(p3 * p2 / 120) + d2 * Real(-p4 * p3 / 5040))));
  const Real cos_d1 =  // cos(pi d) - 1: the sums below add a small correction to s and c
      d2 * (Real(-p2 / 2) + d2 * (Real(p4 / 24) + d2 * (Real(-p4 * p2 / 720) + d2 * Real(p4 * p4 / 40320))));
  *sd = s + (s * cos_d1 + c * sin_d);
  *cd = c + (c * cos_d1 - s * sin_d);
}

/// A 2D vector in the working precision.
template <class Real>
struct Vec2 {
  Real x, y;
};

}  // namespace drift

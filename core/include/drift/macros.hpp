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

/// A 2D vector in the working precision.
template <class Real>
struct Vec2 {
  Real x, y;
};

}  // namespace drift

// Portability macros shared by host-only and device-compiled translation units.
#pragma once

#if defined(__CUDACC__)
#define DRIFT_HD __host__ __device__
#define DRIFT_INLINE __host__ __device__ __forceinline__
#elif defined(__GNUC__)
// Forced on the host too: the OpenMP backend's loops over particles vectorise only with
// the whole step inlined into them, which the compiler's size limits would refuse.
#define DRIFT_HD
#define DRIFT_INLINE inline __attribute__((always_inline))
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

/// a * b + c, rounded once where the hardware fuses it (the device; a host compiled for a
/// CPU with FMA, e.g. DRIFT_HOST_ARCH=native on x86-64-v3 and later), else rounded twice.
/// Explicit, so a result is the same in a vector lane and in scalar code of one build.
template <class Real>
DRIFT_INLINE Real fmadd(Real a, Real b, Real c) {
#if defined(__CUDA_ARCH__)
  return fma(a, b, c);
#elif defined(__FMA__) || defined(__ARM_FEATURE_FMA)
  return std::fma(a, b, c);
#else
  return a * b + c;
#endif
}

namespace detail {
/// c0 + x (c1 + x (c2 + ...)) by Horner's rule with fmadd.
template <class Real>
DRIFT_INLINE Real horner(Real, Real c) {
  return c;
}
template <class Real, class... C>
DRIFT_INLINE Real horner(Real x, Real c0, Real c1, C... rest) {
  return fmadd(horner(x, c1, Real(rest)...), x, c0);
}

/// sin(pi x) and cos(pi x) on the host without a library call or a branch, so that a loop
/// over particles vectorises: 2x rounded to the nearest integer k (adding and subtracting
/// `round`, 1.5 times 2 to the mantissa's length), the exact remainder r = x - k/2 in
/// [-1/4, 1/4], sin(pi r) = r S(r^2) and cos(pi r) = 1 + r^2 C(r^2) from the caller, and
/// the quadrant k mod 4. Exact at the multiples of 1/2 (sin(pi) is 0, not 1.2e-16).
template <class Real, class SinSeries, class CosSeries>
DRIFT_INLINE void sincospi_reduced(Real x, Real round, SinSeries sin_series, CosSeries cos_series, Real* s,
                                   Real* c) {
  const Real k = (2 * x + round) - round;
  const Real r = x - Real(0.5) * k;
  const Real q = k - 4 * ((Real(0.25) * k + round) - round);  // k mod 4, as -2 .. 2
  const Real m = q < 0 ? q + 4 : q;
  const Real r2 = r * r;
  const Real sr = r * sin_series(r2), cr = fmadd(cos_series(r2), r2, Real(1));
  const bool odd = m == 1 || m == 3;
  const Real so = odd ? cr : sr, co = odd ? sr : cr;
  *s = m >= 2 ? -so : so;
  *c = m == 1 || m == 2 ? -co : co;
}

/// The float64 series: Taylor's to r^17 and r^16 (truncation below 1e-17); |x| < 2^50,
/// within 2 ulp.
struct SinSeries64 {
  DRIFT_INLINE double operator()(double r2) const {
    return horner(r2, 3.141592653589793, -5.16771278004997, 2.5501640398773455, -0.5992645293207921,
                  0.08214588661112823, -0.0073704309457143504, 0.00046630280576761255,
                  -2.1915353447830217e-05, 7.952054001475513e-07);
  }
};
struct CosSeries64 {  // (cos(pi r) - 1) / r^2
  DRIFT_INLINE double operator()(double r2) const {
    return horner(r2, -4.934802200544679, 4.0587121264167685, -1.3352627688545895, 0.2353306303588932,
                  -0.02580689139001406, 0.0019295743094039231, -0.0001046381049248457, 4.303069587032947e-06);
  }
};
/// The float32 series: to r^9 and r^10 (truncation below 2e-9); |x| < 2^21, within 2 ulp of
/// float, and twice the lanes of float64 in a vector.
struct SinSeries32 {
  DRIFT_INLINE float operator()(float r2) const {
    return horner(r2, 3.1415927410125732f, -5.167712688446045f, 2.550163984298706f, -0.5992645025253296f,
                  0.08214588463306427f);
  }
};
struct CosSeries32 {
  DRIFT_INLINE float operator()(float r2) const {
    return horner(r2, -4.934802055358887f, 4.058712005615234f, -1.3352627754211426f, 0.23533062636852264f,
                  -0.025806890800595284f);
  }
};

DRIFT_INLINE void host_sincospi(double x, double* s, double* c) {
  sincospi_reduced(x, 6755399441055744.0, SinSeries64{}, CosSeries64{}, s, c);
}
DRIFT_INLINE void host_sincospi(float x, float* s, float* c) {
  sincospi_reduced(x, 12582912.0f, SinSeries32{}, CosSeries32{}, s, c);
}
}  // namespace detail

/// sin(pi*x) and cos(pi*x); on the device the fused CUDA intrinsic, on the host
/// detail::host_sincospi.
DRIFT_INLINE void sincospi(double x, double* s, double* c) {
#if defined(__CUDA_ARCH__)
  ::sincospi(x, s, c);
#else
  detail::host_sincospi(x, s, c);
#endif
}

DRIFT_INLINE void sincospi(float x, float* s, float* c) {
#if defined(__CUDA_ARCH__)
  ::sincospif(x, s, c);
#else
  detail::host_sincospi(x, s, c);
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
      d * fmadd(d2, fmadd(d2, fmadd(d2, Real(-p4 * p3 / 5040), Real(p3 * p2 / 120)), Real(-p3 / 6)), Real(p));
  const Real cos_d1 =  // cos(pi d) - 1: the sums below add a small correction to s and c
      d2 * fmadd(d2, fmadd(d2, fmadd(d2, Real(p4 * p4 / 40320), Real(-p4 * p2 / 720)), Real(p4 / 24)),
                 Real(-p2 / 2));
  *sd = s + fmadd(s, cos_d1, c * sin_d);
  *cd = c + fmadd(c, cos_d1, -(s * sin_d));
}

/// A 2D vector in the working precision.
template <class Real>
struct Vec2 {
  Real x, y;
};

}  // namespace drift

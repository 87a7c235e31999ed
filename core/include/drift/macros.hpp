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
#include <cstdint>
#include <cstring>
#include <type_traits>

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

/// a * b rounded on its own, never fused into a later addition. The device compiler fuses a
/// product and an addition as it sees fit in each kernel that inlines them, so the same
/// particle could round differently on two paths of the advance (a rank's own particles and
/// its arrivals); a product that feeds an addition in generic code is written with this.
template <class Real>
DRIFT_INLINE Real mul_rn(Real a, Real b) {
#if defined(__CUDA_ARCH__)
  if constexpr (std::is_same<Real, double>::value)
    return __dmul_rn(a, b);
  else
    return __fmul_rn(a, b);
#else
  return a * b;
#endif
}

/// *p for data a kernel reads once (a particle's position in the advance): on the device
/// with the evict-first hint (`ld.global.cs`), so that the stream of particles leaves in
/// the caches what every thread reads again (a grid's frames).
template <class T>
DRIFT_INLINE T load_once(const T* p) {
#if defined(__CUDA_ARCH__)
  return __ldcs(p);
#else
  return *p;
#endif
}
/// *p = v for data a kernel writes once, with the same hint (`st.global.cs`).
template <class T>
DRIFT_INLINE void store_once(T* p, T v) {
#if defined(__CUDA_ARCH__)
  __stcs(p, v);
#else
  *p = v;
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

/// sin(pi r) = r S(r^2) and cos(pi r) = 1 + r^2 C(r^2) for |r| <= 1/4, both backends: the
/// polynomials S and C fitted to sin(pi r) / r and (cos(pi r) - 1) / r^2 at Chebyshev nodes
/// in r^2 over [0, 1/16] (mpmath.chebyfit), 7 and 7 terms in float64 (relative error below
/// 4e-18), 5 and 5 in float32 (below 5e-12: float's own rounding decides).
struct SinSeries64 {
  DRIFT_INLINE double operator()(double r2) const {
    return horner(r2, 3.141592653589793, -5.167712780049954, 2.5501640398733763, -0.5992645289396449,
                  0.08214586918000175, -0.007370021586907771, 0.000461531855383581);
  }
};
struct CosSeries64 {
  DRIFT_INLINE double operator()(double r2) const {
    return horner(r2, -4.934802200544679, 4.058712126416765, -1.3352627688538095, 0.23533063028399223,
                  -0.025806887964701878, 0.001929493874894941, -0.00010370082971594627);
  }
};
struct SinSeries32 {
  DRIFT_INLINE float operator()(float r2) const {
    return horner(r2, 3.1415927f, -5.1677127f, 2.5501626f, -0.5992021f, 0.081001624f);
  }
};
struct CosSeries32 {
  DRIFT_INLINE float operator()(float r2) const {
    return horner(r2, -4.9348021f, 4.058712f, -1.3352624f, 0.23531426f, -0.02550705f);
  }
};

/// What the reductions below take for each precision: the series, the integer k is read as,
/// and 1.5 times 2 to the mantissa's length (adding and subtracting it rounds to an integer).
template <class Real>
struct Trig;
template <>
struct Trig<double> {
  using Sin = SinSeries64;
  using Cos = CosSeries64;
  using Int = long long;
  using Bits = std::uint64_t;
  DRIFT_INLINE static constexpr double round() { return 6755399441055744.0; }
};
template <>
struct Trig<float> {
  using Sin = SinSeries32;
  using Cos = CosSeries32;
  using Int = int;
  using Bits = std::uint32_t;
  DRIFT_INLINE static constexpr float round() { return 12582912.0f; }
};

/// The host's reduction without a library call or a branch, so that a loop over particles
/// vectorises: 2x rounded to the nearest integer k (adding and subtracting `round`), the
/// exact remainder r = x - k/2 in [-1/4, 1/4], sr = sin(pi r) = r S(r^2) and
/// cr = cos(pi r) = 1 + r^2 C(r^2). Returns k + round, whose last mantissa bits hold k. 2x,
/// k / 2, k / 4, their multiples and the differences are exact: an fmadd gives the same bits
/// as a multiply and an add, in one operation.
template <class Real>
DRIFT_INLINE Real host_reduced(Real x, Real* k, Real* sr, Real* cr) {
  const Real round = Trig<Real>::round();
  const Real kr = fmadd(x, Real(2), round);
  *k = kr - round;
  const Real r = fmadd(*k, Real(-0.5), x);
  const Real r2 = r * r;
  *sr = r * typename Trig<Real>::Sin{}(r2);
  *cr = fmadd(typename Trig<Real>::Cos{}(r2), r2, Real(1));
  return kr;
}

/// sin(pi x) and cos(pi x) on the host: the reduction and the quadrant k mod 4. Exact at the
/// multiples of 1/2 (sin(pi) is 0, not 1.2e-16).
template <class Real>
DRIFT_INLINE void host_sincospi(Real x, Real* s, Real* c) {
  const Real round = Trig<Real>::round();
  Real k, sr, cr;
  host_reduced(x, &k, &sr, &cr);
  const Real q = fmadd(fmadd(k, Real(0.25), round) - round, Real(-4), k);  // k mod 4, as -2 .. 2
  const Real m = q < 0 ? q + 4 : q;
  const bool odd = m == 1 || m == 3;
  const Real so = odd ? cr : sr, co = odd ? sr : cr;
  *s = m >= 2 ? -so : so;
  *c = m == 1 || m == 2 ? -co : co;
}

/// The same up to a common sign (sincospi_up_to_sign): only the parity of k is needed, the
/// last bit of k + round, not the quadrant, which saves a third of the operations around the
/// series.
template <class Real>
DRIFT_INLINE void host_sincospi_up_to_sign(Real x, Real* s, Real* c) {
  Real k, sr, cr;
  const Real kr = host_reduced(x, &k, &sr, &cr);
  typename Trig<Real>::Bits bits;
  std::memcpy(&bits, &kr, sizeof bits);
  const bool odd = (bits & 1) != 0;
  *s = odd ? cr : sr;
  *c = odd ? -sr : cr;
}
}  // namespace detail

#if defined(__CUDA_ARCH__)
namespace detail {
/// The device's reduction: k = rint(2x), the exact remainder r = x - k/2 in [-1/4, 1/4] and
/// the host's series at r. Returns k as an integer (its low bits are k mod 4). |x| < 2^52
/// (float: 2^22).
template <class Real>
__device__ __forceinline__ unsigned device_reduced(Real x, Real* sr, Real* cr) {
  const Real k = rint(x + x);
  const Real r = fma(k, Real(-0.5), x);
  const Real u = r * r;
  *sr = r * typename Trig<Real>::Sin{}(u);
  *cr = fma(typename Trig<Real>::Cos{}(u), u, Real(1));
  return unsigned(static_cast<typename Trig<Real>::Int>(k));
}
/// v with its sign bit flipped where `mask` (0 or 1 << 31) has it: an xor of the high word.
__device__ __forceinline__ double flip_sign(double v, unsigned mask) {
  return __hiloint2double(__double2hiint(v) ^ int(mask), __double2loint(v));
}
__device__ __forceinline__ float flip_sign(float v, unsigned mask) {
  return __uint_as_float(__float_as_uint(v) ^ mask);
}
/// sin(pi x) and cos(pi x) on the device: the reduction, and the quadrant from the integer
/// k as a swap and two sign flips. About two thirds of the instructions of the CUDA library's
/// sincospi, which also tests for infinities and integers; exact at the multiples of 1/2 all
/// the same (r is 0 there).
template <class Real>
__device__ __forceinline__ void device_sincospi(Real x, Real* s, Real* c) {
  Real sr, cr;
  const unsigned q = device_reduced(x, &sr, &cr);
  const bool odd = q & 1;
  *s = flip_sign(odd ? cr : sr, (q & 2) << 30);
  *c = flip_sign(odd ? sr : cr, ((q + 1) & 2) << 30);
}
/// The same up to a common sign (sincospi_up_to_sign): the parity of k decides, the
/// quadrant's sign flips go.
template <class Real>
__device__ __forceinline__ void device_sincospi_up_to_sign(Real x, Real* s, Real* c) {
  Real sr, cr;
  const bool odd = device_reduced(x, &sr, &cr) & 1;
  *s = odd ? cr : sr;
  *c = odd ? -sr : cr;
}
}  // namespace detail
#endif

/// sin(pi*x) and cos(pi*x): detail::device_sincospi on the device, detail::host_sincospi
/// (branch-free, so that loops over particles vectorise) on the host. Real is double or float.
template <class Real>
DRIFT_INLINE void sincospi(Real x, Real* s, Real* c) {
#if defined(__CUDA_ARCH__)
  detail::device_sincospi(x, s, c);
#else
  detail::host_sincospi(x, s, c);
#endif
}

/// sin(pi*x) and cos(pi*x) up to a common sign: (s, c) = sigma (sin(pi x), cos(pi x)) with
/// sigma = 1 or -1 the same for both (it is (-1)^floor(x + 1/4)). Enough for what depends on
/// x only through s^2, c^2 and s c, or through the angle-addition formulas (linear in s and
/// c, so the sign carries through) followed by those: the vortex field. A third fewer
/// operations than sincospi around the same series, with the same bits up to that sign.
template <class Real>
DRIFT_INLINE void sincospi_up_to_sign(Real x, Real* s, Real* c) {
#if defined(__CUDA_ARCH__)
  detail::device_sincospi_up_to_sign(x, s, c);
#else
  detail::host_sincospi_up_to_sign(x, s, c);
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

/// How far from its anchor a shifted sin(pi x), cos(pi x) may be taken (sincospi_shifted):
/// |d| <= 1/64 (`wide`) or |d| <= 1/1000 (`close`). The closer, the shorter the series.
enum class Reach { wide, close };

/// The largest |d| a reach allows.
constexpr double reach_limit(Reach r) { return r == Reach::wide ? 1.0 / 64 : 1.0 / 1000; }

/// sin(pi (x + d)) and cos(pi (x + d)) from s = sin(pi x) and c = cos(pi x), for |d| within
/// the reach R (the caller guarantees it): the angle-addition formulas with the Taylor
/// series of sin(pi d) and cos(pi d) cut where the next term is below 5e-18, under a tenth
/// of an ulp of float64 near 1. `wide`: to d^7 and d^8, 12 operations after d^2; `close`:
/// to d^5 and d^4, 9; a sincospi with its argument reduction takes about 22. Rounding
/// cos(pi d), just below 1, to the working precision adds at most a quarter of an ulp of 1
/// (tested: NearSlices.ShiftedTrigonometryIsExactWithinItsReach).
template <Reach R = Reach::wide, class Real>
DRIFT_INLINE void sincospi_shifted(Real s, Real c, Real d, Real* sd, Real* cd) {
  constexpr double p = pi<double>(), p2 = p * p, p3 = p2 * p, p4 = p2 * p2;
  const Real d2 = d * d;
  Real sin_d, cos_d;
  if constexpr (R == Reach::wide) {
    sin_d = d * fmadd(d2, fmadd(d2, fmadd(d2, Real(-p4 * p3 / 5040), Real(p3 * p2 / 120)), Real(-p3 / 6)),
                      Real(p));
    cos_d = fmadd(d2, fmadd(d2, fmadd(d2, fmadd(d2, Real(p4 * p4 / 40320), Real(-p4 * p2 / 720)), Real(p4 / 24)),
                            Real(-p2 / 2)),
                  Real(1));
  } else {  // |pi d| <= 0.0032: (pi d)^7 / 7! < 1e-21 and (pi d)^6 / 6! < 1.4e-18
    sin_d = d * fmadd(d2, fmadd(d2, Real(p3 * p2 / 120), Real(-p3 / 6)), Real(p));
    cos_d = fmadd(d2, fmadd(d2, Real(p4 / 24), Real(-p2 / 2)), Real(1));
  }
  *sd = fmadd(s, cos_d, c * sin_d);
  *cd = fmadd(c, cos_d, -(s * sin_d));
}

/// A 2D vector in the working precision.
template <class Real>
struct Vec2 {
  Real x, y;
};

}  // namespace drift

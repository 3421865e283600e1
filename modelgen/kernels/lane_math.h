/* Sine and cosine of SR_LANES doubles at once, in arithmetic the compiler vectorises (libm's sin and
   cos are scalar calls, which kept the torque permutation's propagations at one lane each).

   Method: x = k·π/2 + r with k the nearest integer to x·2/π and r = x − k·π/2 by Cody–Waite
   (π/2 in three parts, the first two of at most 33 significant bits, so k·P1 and k·P2 are exact
   for |k| < 2^20); then polynomials in t = r² on |r| ≤ π/4, sin r = r + r³·S(t) and
   cos r = 1 − t/2 + t²·C(t), S and C of degree 5, fitted by least squares to the relative error
   on 120 Chebyshev nodes at 60 digits (mpmath).  Their approximation error is below 1.2e-17
   relative; the rounding of the evaluation dominates (tests/modelgen/test_lane_math.py measures
   the error against mpmath).  The quadrant of k picks ±sin r or ±cos r.

   Beyond |x| = SR_TRIG_LIMIT (and for inf and NaN) the answer is not this one: SR_LANE_FAR tells
   the caller, which recomputes with libm, so such an input gets libm's answer.
   The search's angles are joint angles and their sums, far inside the limit.

   Only IEEE operations in a fixed order (no contraction: the units are ISO C), so a vectorised and
   a scalar build compute the same doubles.  Defining SR_LANE_LIBM makes the lanes call libm
   instead (the tests compare the lane code with CasADi's that way, bit for bit). */
#ifndef SR_LANE_MATH_H
#define SR_LANE_MATH_H
#include <math.h>
#include <string.h>

#ifndef SR_LANES
#error "SR_LANES (the lane count) must be defined before lane_math.h"
#endif

/* Inlined wherever called, however large the caller: a call left out of line keeps the lane
   loop around it scalar (GCC's inliner gives up inside a 10-joint right-hand side). */
#if defined(__GNUC__)
#define SR_INLINE static inline __attribute__((always_inline))
#else
#define SR_INLINE static inline
#endif

#define SR_TRIG_LIMIT 1e5
#define SR_TWO_OVER_PI 0x1.45f306dc9c883p-1
#define SR_PIO2_1 0x1.921fb54400000p+0       /* π/2 = P1 + P2 + P3 to 1e-37 */
#define SR_PIO2_2 0x1.0b4611a600000p-34
#define SR_PIO2_3 0x1.3198a2e037073p-69
#define SR_ROUND 0x1.8p52                    /* adding and subtracting it rounds to an integer */

/* The selections below are on the doubles' bits, in 64-bit integers: a conditional on doubles is
   not if-converted under the default -ftrapping-math, and a conversion to int does not vectorise
   on AVX2, so either would keep the loop scalar. */
typedef unsigned long long sr_bits_t;
SR_INLINE sr_bits_t sr_bits(double v) { sr_bits_t u; memcpy(&u, &v, sizeof v); return u; }
SR_INLINE double sr_double(sr_bits_t u) { double v; memcpy(&v, &u, sizeof v); return v; }

/* x = k·π/2 + (r + tail): r and its tail (a double-double, the second term below the first's
   last bit) and k's last two bits, for |x| <= SR_TRIG_LIMIT (other x are reduced as 0, and the
   caller recomputes them with libm).  a and b are exact; r = a − b rounds and (a − r) − b is that
   rounding's error, exact since |b| is far below |a|.  k + 1.5·2^52 holds k in its low mantissa
   bits, so its last two bits are k's quadrant. */
SR_INLINE double sr_reduce(double x, double* tail, sr_bits_t* quadrant) {
  sr_bits_t inside = (sr_bits(x) & 0x7fffffffffffffffULL) <= sr_bits(SR_TRIG_LIMIT);   /* NaN: no */
  double xs = sr_double(sr_bits(x) & (0 - inside));
  double shifted = xs * SR_TWO_OVER_PI + SR_ROUND, k = shifted - SR_ROUND;
  double a = xs - k * SR_PIO2_1, b = k * SR_PIO2_2, r = a - b;
  double lo = ((a - r) - b) - k * SR_PIO2_3, hi = r + lo;
  *quadrant = sr_bits(shifted) & 3;
  *tail = (r - hi) + lo;
  return hi;
}

/* first if the mask's bit is set, else second; then negated if flip is set */
SR_INLINE double sr_pick(sr_bits_t choose_first, double first, double second, sr_bits_t flip) {
  sr_bits_t m = 0 - choose_first;
  return sr_double(((sr_bits(first) & m) | (sr_bits(second) & ~m)) ^ (flip << 63));
}

/* sin(r + y) and cos(r + y) for |r| <= π/4 and a tail |y| below r's last bit:
   sin(r + y) = sin r + y·cos r and cos(r + y) = cos r − y·sin r to far below an ulp, with
   cos r ≈ 1 − t/2 and sin r ≈ r in the tail's terms. */
SR_INLINE double sr_sin_poly(double r, double y) {
  double t = r * r;
  double s = -0x1.ae5e600ab6394p-26 + t * 0x1.5d916515e68e6p-33;
  s = 0x1.71de356eb90fep-19 + t * s;
  s = -0x1.a01a019c0573dp-13 + t * s;
  s = 0x1.111111110f803p-7 + t * s;
  s = -0x1.5555555555548p-3 + t * s;
  return r + ((r * t) * s + y * (1.0 - 0.5 * t));
}

SR_INLINE double sr_cos_poly(double r, double y) {
  double t = r * r, half = 0.5 * t, w = 1.0 - half;
  double c = 0x1.1ee9e3a0c635cp-29 + t * -0x1.8faaa6c362c37p-37;
  c = -0x1.27e4f7fc96317p-22 + t * c;
  c = 0x1.a01a019c9d2afp-16 + t * c;
  c = -0x1.6c16c16c1508ep-10 + t * c;
  c = 0x1.555555555554bp-5 + t * c;
  /* 1 − t/2 rounds; ((1 − w) − t/2) is that rounding's error, added back with the rest. */
  return w + (((1.0 - w) - half) + ((t * t) * c - r * y));
}

SR_INLINE double sr_sin_core(double x) {
  sr_bits_t q, zero = (sr_bits(x) & 0x7fffffffffffffffULL) == 0;   /* sin(−0) is −0, as libm's */
  double y, r = sr_reduce(x, &y, &q);
  return sr_pick(zero, x, sr_pick(q & 1, sr_cos_poly(r, y), sr_sin_poly(r, y), q >> 1), 0);
}

SR_INLINE double sr_cos_core(double x) {
  sr_bits_t q;
  double y, r = sr_reduce(x, &y, &q);
  return sr_pick(q & 1, sr_sin_poly(r, y), sr_cos_poly(r, y), ((q + 1) >> 1) & 1);
}

/* What modelgen/lanes.py's lane functions call: the sine and cosine above, and whether an argument
   is beyond their range (1) so that the caller recomputes with libm; or, with SR_LANE_LIBM, libm
   itself and never beyond. */
SR_INLINE sr_bits_t sr_far(double x) {
  return (sr_bits(x) & 0x7fffffffffffffffULL) > sr_bits(SR_TRIG_LIMIT);
}

#ifdef SR_LANE_LIBM
#define SR_LANE_SIN(x) sin(x)
#define SR_LANE_COS(x) cos(x)
#define SR_LANE_FAR(x) ((sr_bits_t)0)
#else
#define SR_LANE_SIN(x) sr_sin_core(x)
#define SR_LANE_COS(x) sr_cos_core(x)
#define SR_LANE_FAR(x) sr_far(x)
#endif

#endif

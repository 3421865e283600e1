/* Propagations in SIMD lanes, SR_LANES at a time: the RK4 of the generated propagate, operation for
   operation, over the lane versions of its right-hand side and satellite rate (<robot>_rhs_lanes,
   <robot>_rate_lanes, emitted by modelgen/lanes.py).  Two uses:
   - propagate_lanes: one node under many torques (the torque permutation's 3^n per extension);
   - extend_pvm_lanes: PVM extensions of many nodes toward their seeds (the search's extension
     mode 2, pvm_arithmetic = "lanes": the two trees' random-seed extensions of an iteration in
     one call), each lane's torque by the generated pvm_torque, the very function the generated
     extend_pvm calls.
   Compiled with libm's sin and cos in the lanes (SR_LANE_LIBM) they give the generated propagate's
   and extend_pvm's doubles bit for bit; with lane_math.h's they differ from them by what the two
   sines differ by (below an ulp each).  A group whose right-hand side meets an angle beyond
   lane_math.h's range (a state gone far off, or not finite) is computed again by the generated
   function, lane by lane, so it gets libm's answer.  A model without the lane unit (more joints
   than modelgen.settings.LANE_MAX_JOINTS) calls the generated functions one at a time.
   On a CPU with AVX-512 the lane unit is compiled a second time, SR_WIDE_LANES wide
   (<robot>_rhs_lanes_wide, <robot>_rate_lanes_wide; modelgen/compile.py), and propagate_lanes
   runs its groups in it where more than SR_LANES propagations are left, once the wide unit has
   been found to compute the narrow one's doubles (ln_wide_agrees); every propagation still gets
   the doubles of the SR_LANES groups (see propagate_lanes). */
#include <string.h>

#include "model_config.h"
#include "kernels.h"

#define LN_D (2 + 2 * SR_NJ)          /* a node (Θ, q, dΘ, dq) */

#if SR_HAS_LANES
#define LN_Z (1 + 2 * SR_NJ)          /* the reduced state (Θ, q, dq) */
#ifdef SR_WIDE_LANES                  /* the lane unit compiled a second time, that wide (AVX-512) */
#define LN_MAX_W SR_WIDE_LANES
int SR_FN(rhs_lanes_wide)(const double* restrict in_z, const double* restrict in_u, double* restrict out_dz);
int SR_FN(rate_lanes_wide)(const double* restrict in_z, double* restrict out_dsat_angle);
#else
#define LN_MAX_W SR_LANES
#endif

/* A lane unit's right-hand side and satellite rate, and the lanes they evaluate at once: the
   arrays are laid out [row][lane], lane l of row k at k * width + l. */
typedef struct {
  int width;
  int (*rhs)(const double* restrict, const double* restrict, double* restrict);
  int (*rate)(const double* restrict, double* restrict);
} ln_unit;

/* out = base + scale * step, row by row, scale per lane: the RK4's intermediate states, and its
   sum of stages (acc + 2. * k as the generated RK4 adds them; acc + 1. * k is acc + k, the product
   exact). */
static void ln_axpy(int w, double* out, const double* base, const double* scale, const double* step) {
  int k, l;
  for (k = 0; k < LN_Z; ++k) {
#pragma omp simd
    for (l = 0; l < w; ++l) out[k * w + l] = base[k * w + l] + scale[l] * step[k * w + l];
  }
}

/* unit.width propagations, lane l from node x0[l] under torque u[k * width + l] for dt[l]; row s of
   lane l's states is states[(l * SR_SUBSTEPS + s) * LN_D].  Returns 1 if an angle was beyond
   lane_math.h's range (the lane functions' 1).  The same operations whatever the width: a lane's
   doubles do not depend on it. */
static int ln_propagate(ln_unit unit, const double* const* x0, const double* u, const double* dt, double* states) {
  double z[LN_Z * LN_MAX_W], k1[LN_Z * LN_MAX_W], k2[LN_Z * LN_MAX_W], kn[LN_Z * LN_MAX_W];
  double zt[LN_Z * LN_MAX_W], acc[LN_Z * LN_MAX_W], rate[LN_MAX_W];
  double h[LN_MAX_W], h6[LN_MAX_W], h2[LN_MAX_W], two[LN_MAX_W], one[LN_MAX_W];
  const int w = unit.width;
  int s, k, l;
  for (l = 0; l < w; ++l) {
    h[l] = dt[l] / 4.;                               /* as the generated RK4 divides them */
    h6[l] = h[l] / 6.;
    h2[l] = h[l] / 2.;
    two[l] = 2.;
    one[l] = 1.;
    for (k = 0; k < LN_Z; ++k) z[k * w + l] = x0[l][k <= SR_NJ ? k : k + 1];   /* the node without its dΘ */
  }
  if (unit.rhs(z, u, k1)) return 1;
  for (s = 0; s < SR_SUBSTEPS; ++s) {
    memcpy(acc, k1, sizeof(double) * LN_Z * w);
    ln_axpy(w, zt, z, h2, k1);
    if (unit.rhs(zt, u, k2)) return 1;
    ln_axpy(w, acc, acc, two, k2);
    ln_axpy(w, zt, z, h2, k2);
    if (unit.rhs(zt, u, kn)) return 1;
    ln_axpy(w, acc, acc, two, kn);
    ln_axpy(w, zt, z, h, kn);
    if (unit.rhs(zt, u, kn)) return 1;
    ln_axpy(w, acc, acc, one, kn);
    ln_axpy(w, z, z, h6, acc);
    /* A row's satellite rate is the next substep's k1[0]; the last row evaluates the rate. */
    if (s < SR_SUBSTEPS - 1) {
      if (unit.rhs(z, u, k1)) return 1;
      for (l = 0; l < w; ++l) rate[l] = k1[l];
    } else if (unit.rate(z, rate)) {
      return 1;
    }
    for (l = 0; l < w; ++l) {
      double* row = states + ((long long)l * SR_SUBSTEPS + s) * LN_D;
      for (k = 0; k <= SR_NJ; ++k) row[k] = z[k * w + l];
      row[SR_NJ + 1] = rate[l];
      for (k = SR_NJ + 1; k < LN_Z; ++k) row[k + 1] = z[k * w + l];
    }
  }
  return 0;
}

static const ln_unit LN_NARROW = {SR_LANES, SR_FN(rhs_lanes), SR_FN(rate_lanes)};

#endif

/* A generated function's column-major S x D states written as rows (state after state). */
static void ln_rows(const double* colmajor, double* rows) {
  int s, k;
  for (s = 0; s < SR_SUBSTEPS; ++s)
    for (k = 0; k < LN_D; ++k) rows[s * LN_D + k] = colmajor[k * SR_SUBSTEPS + s];
}

/* One propagation by the generated propagate (libm's sines), its states as rows. */
static int ln_propagate_one(const double* x0, const double* u, double dt, double* rows) {
  casadi_real w[SR_SZ(propagate, W)], out[SR_SUBSTEPS * LN_D];
  casadi_int iw[SR_SZ(propagate, IW)];
  const casadi_real* arg[SR_SZ(propagate, ARG)];
  casadi_real* res[SR_SZ(propagate, RES)];
  int i;
  for (i = 0; i < SR_SZ(propagate, ARG); ++i) arg[i] = 0;
  for (i = 0; i < SR_SZ(propagate, RES); ++i) res[i] = 0;
  arg[0] = x0; arg[1] = u; arg[2] = &dt; res[0] = out;
  if (SR_FN(propagate)(arg, res, iw, w, 0)) return 1;
  ln_rows(out, rows);
  return 0;
}

/* One PVM extension by the generated extend_pvm (libm's sines): its states as rows, and its torque. */
static int ln_extend_one(const double* x0, const double* seed, const double* gains, double* rows, double* u) {
  casadi_real w[SR_SZ(extend_pvm, W)], out[SR_SUBSTEPS * LN_D];
  casadi_int iw[SR_SZ(extend_pvm, IW)];
  const casadi_real* arg[SR_SZ(extend_pvm, ARG)];
  casadi_real* res[SR_SZ(extend_pvm, RES)];
  int i;
  for (i = 0; i < SR_SZ(extend_pvm, ARG); ++i) arg[i] = 0;
  for (i = 0; i < SR_SZ(extend_pvm, RES); ++i) res[i] = 0;
  arg[0] = x0; arg[1] = seed; arg[2] = gains; res[0] = out; res[1] = u;
  if (SR_FN(extend_pvm)(arg, res, iw, w, 0)) return 1;
  ln_rows(out, rows);
  return 0;
}

#if SR_HAS_LANES
/* The torque of one PVM extension: the generated pvm_torque, which the generated extend_pvm calls. */
static int ln_pvm_torque(const double* x0, const double* seed, const double* gains, double* u) {
  casadi_real w[SR_SZ(pvm_torque, W)];
  casadi_int iw[SR_SZ(pvm_torque, IW)];
  const casadi_real* arg[SR_SZ(pvm_torque, ARG)];
  casadi_real* res[SR_SZ(pvm_torque, RES)];
  int i;
  for (i = 0; i < SR_SZ(pvm_torque, ARG); ++i) arg[i] = 0;
  for (i = 0; i < SR_SZ(pvm_torque, RES); ++i) res[i] = 0;
  arg[0] = x0; arg[1] = seed; arg[2] = gains; res[0] = u;
  return SR_FN(pvm_torque)(arg, res, iw, w, 0) != 0;
}

/* Propagations [c, c + used) of x0 under u for dt in one group of unit.width lanes (lanes past
   `used` repeat its last torque).  Returns 1 if an angle was beyond lane_math.h's range, and then
   writes nothing. */
static int ln_group(ln_unit unit, const double* x0, const double* u, long long c, int used, double dt,
                    double* states) {
  double lanes_u[SR_NJ * LN_MAX_W], dts[LN_MAX_W], out[LN_MAX_W * SR_SUBSTEPS * LN_D];
  const double* starts[LN_MAX_W];
  int k, l;
  for (l = 0; l < unit.width; ++l) {
    starts[l] = x0;
    dts[l] = dt;
    for (k = 0; k < SR_NJ; ++k) lanes_u[k * unit.width + l] = u[(c + (l < used ? l : used - 1)) * SR_NJ + k];
  }
  if (ln_propagate(unit, starts, lanes_u, dts, out)) return 1;
  memcpy(states + c * SR_SUBSTEPS * LN_D, out, sizeof(double) * used * SR_SUBSTEPS * LN_D);
  return 0;
}

/* Propagations [c0, c0 + n) in groups of SR_LANES from c0; a group that meets an angle beyond
   lane_math.h's range is propagated by the generated propagate, torque by torque. */
static int ln_narrow(const double* x0, const double* u, long long c0, long long n, double dt, double* states) {
  long long c;
  int l;
  for (c = c0; c < c0 + n; c += SR_LANES) {
    int used = c0 + n - c < SR_LANES ? (int)(c0 + n - c) : SR_LANES;
    if (ln_group(LN_NARROW, x0, u, c, used, dt, states))
      for (l = 0; l < used; ++l)
        if (ln_propagate_one(x0, u + (c + l) * SR_NJ, dt, states + (c + l) * SR_SUBSTEPS * LN_D)) return 1;
  }
  return 0;
}

#ifdef SR_WIDE_LANES
static const ln_unit LN_WIDE = {SR_WIDE_LANES, SR_FN(rhs_lanes_wide), SR_FN(rate_lanes_wide)};

/* Whether the wide unit computes the narrow unit's doubles here: a few pseudo-random states
   (angles within 1 rad, rates within 0.1 rad/s) under small torques for 0.1 s, propagated both
   ways, and one with an angle beyond lane_math.h's range, which it must report.  They must agree
   (the same ISO C operations, no contraction); should a compiler fuse a multiply-add in the wide
   unit after all (AVX-512 has fused instructions that -mno-fma does not forbid), the wide groups
   are not used.  A sample, not a proof: a difference that only some inputs show could pass. */
static int ln_wide_agrees(void) {
  double x0[LN_D], u[SR_WIDE_LANES * SR_NJ], wide[SR_WIDE_LANES * SR_SUBSTEPS * LN_D];
  double narrow[SR_WIDE_LANES * SR_SUBSTEPS * LN_D];
  unsigned long long r = 0x9e3779b97f4a7c15ULL;
  int trial, k;
  for (trial = 0; trial < 4; ++trial) {
    for (k = 0; k < LN_D + SR_WIDE_LANES * SR_NJ; ++k) {
      double v;
      r = r * 6364136223846793005ULL + 1442695040888963407ULL;
      v = (double)(r >> 11) * 0x1.0p-52 - 1.0;              /* in [-1, 1) */
      if (k < LN_D) x0[k] = k <= SR_NJ ? v : 0.1 * v; else u[k - LN_D] = 0.1 * v;
    }
    /* An angle beyond lane_math.h's range (these states reach none) would leave it undecided:
       then the wide groups are not used either. */
    if (ln_group(LN_WIDE, x0, u, 0, SR_WIDE_LANES, 0.1, wide)) return 0;
    if (ln_narrow(x0, u, 0, SR_WIDE_LANES, 0.1, narrow) || memcmp(wide, narrow, sizeof wide) != 0) return 0;
  }
#ifndef SR_LANE_LIBM
  /* And the wide unit must say when an angle is beyond the range, for its groups to be redone
     (libm's sines, SR_LANE_LIBM, have no range). */
  x0[SR_NJ] = 3e5;
  return ln_group(LN_WIDE, x0, u, 0, SR_WIDE_LANES, 0.1, wide) == 1;
#else
  return 1;
#endif
}

/* 0: not checked yet; 1: the wide groups are used; -1: not.  Threads calling at once (ctypes
   releases the GIL) may both run the check, which gives them the same answer; the accesses are
   atomic so that is not a data race. */
static int ln_wide_state;

static int ln_wide_on(void) {
#if defined(__GNUC__)
  int state = __atomic_load_n(&ln_wide_state, __ATOMIC_RELAXED);
  if (state == 0) {
    state = ln_wide_agrees() ? 1 : -1;
    __atomic_store_n(&ln_wide_state, state, __ATOMIC_RELAXED);
  }
#else
  int state = ln_wide_state;
  if (state == 0) ln_wide_state = state = ln_wide_agrees() ? 1 : -1;
#endif
  return state > 0;
}
#endif

SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states) {
#ifdef SR_WIDE_LANES
  /* Groups of SR_WIDE_LANES while more than SR_LANES propagations are left (a wide group costs
     about 1.2 narrow ones: 27 torques take 3 wide groups and a narrow one instead of 7 narrow).
     They start at multiples of SR_LANES, and a wide group that meets an angle beyond the range is
     done again by ln_narrow: every propagation gets the doubles it gets without the wide unit. */
  long long c = 0;
  const int wide = ln_wide_on();     /* once per call: the check's answer does not change */
  while (wide && n - c > SR_LANES) {
    int used = n - c < SR_WIDE_LANES ? (int)(n - c) : SR_WIDE_LANES;
    if (ln_group(LN_WIDE, x0, u, c, used, dt, states) && ln_narrow(x0, u, c, used, dt, states)) return 1;
    c += used;
  }
  return ln_narrow(x0, u, c, n - c, dt, states);
#else
  return ln_narrow(x0, u, 0, n, dt, states);
#endif
}

SR_EXPORT int SR_FN(extend_pvm_lanes)(long long n, const double* x0, const double* seed, const double* gains,
                                      double* states, double* torques) {
  double lanes_u[SR_NJ * SR_LANES], dts[SR_LANES], out[SR_LANES * SR_SUBSTEPS * LN_D];
  const double* starts[SR_LANES];
  long long c;
  int k, l;
  for (c = 0; c < n; c += SR_LANES) {
    int used = n - c < SR_LANES ? (int)(n - c) : SR_LANES;
    for (l = 0; l < used; ++l) {
      long long e = c + l;
      if (ln_pvm_torque(x0 + e * LN_D, seed + e * (SR_NJ + 1), gains + e * 6, torques + e * SR_NJ)) return 1;
    }
    for (l = 0; l < SR_LANES; ++l) {                 /* a short last group repeats its last extension */
      long long e = c + (l < used ? l : used - 1);
      starts[l] = x0 + e * LN_D;
      dts[l] = gains[e * 6 + 3] * gains[e * 6 + 2];   /* direction x dt, as extend_pvm multiplies them */
      for (k = 0; k < SR_NJ; ++k) lanes_u[k * SR_LANES + l] = torques[e * SR_NJ + k];
    }
    if (ln_propagate(LN_NARROW, starts, lanes_u, dts, out)) {
      for (l = 0; l < used; ++l) {
        long long e = c + l;
        if (ln_extend_one(x0 + e * LN_D, seed + e * (SR_NJ + 1), gains + e * 6,
                          out + (long long)l * SR_SUBSTEPS * LN_D, torques + e * SR_NJ)) return 1;
      }
    }
    memcpy(states + c * SR_SUBSTEPS * LN_D, out, sizeof(double) * used * SR_SUBSTEPS * LN_D);
  }
  return 0;
}
#else
/* A model without the lane unit (more than LANE_MAX_JOINTS joints): one at a time. */
SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states) {
  long long c;
  for (c = 0; c < n; ++c)
    if (ln_propagate_one(x0, u + c * SR_NJ, dt, states + c * SR_SUBSTEPS * LN_D)) return 1;
  return 0;
}

SR_EXPORT int SR_FN(extend_pvm_lanes)(long long n, const double* x0, const double* seed, const double* gains,
                                      double* states, double* torques) {
  long long e;
  for (e = 0; e < n; ++e)
    if (ln_extend_one(x0 + e * LN_D, seed + e * (SR_NJ + 1), gains + e * 6, states + e * SR_SUBSTEPS * LN_D,
                      torques + e * SR_NJ)) return 1;
  return 0;
}
#endif

/* 1 if propagate_lanes runs wide groups (the model has the wide unit, which modelgen/compile.py
   builds only beside a lane unit, and it agreed with the narrow one in ln_wide_agrees), else 0. */
SR_EXPORT int SR_FN(lanes_wide_active)(void) {
#ifdef SR_WIDE_LANES
  return ln_wide_on();
#else
  return 0;
#endif
}

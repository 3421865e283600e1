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
   than modelgen.settings.LANE_MAX_JOINTS) calls the generated functions one at a time. */
#include <string.h>

#include "model_config.h"
#include "kernels.h"

#define LN_D (2 + 2 * SR_NJ)          /* a node (Θ, q, dΘ, dq) */

#if SR_HAS_LANES
#define LN_Z (1 + 2 * SR_NJ)          /* the reduced state (Θ, q, dq) */

/* out = base + scale * step, row by row, scale per lane: the RK4's intermediate states, and its
   sum of stages (acc + 2. * k as the generated RK4 adds them; acc + 1. * k is acc + k, the product
   exact). */
static void ln_axpy(double (*out)[SR_LANES], double (*base)[SR_LANES], const double* scale,
                    double (*step)[SR_LANES]) {
  int k, l;
  for (k = 0; k < LN_Z; ++k) {
#pragma omp simd
    for (l = 0; l < SR_LANES; ++l) out[k][l] = base[k][l] + scale[l] * step[k][l];
  }
}

/* SR_LANES propagations, lane l from node x0[l] under torque u[.][l] for dt[l]; row s of lane l's
   states is states[(l * SR_SUBSTEPS + s) * LN_D].  Returns 1 if an angle was beyond lane_math.h's
   range (the lane functions' 1). */
static int ln_propagate(const double* const* x0, double (*u)[SR_LANES], const double* dt, double* states) {
  double z[LN_Z][SR_LANES], k1[LN_Z][SR_LANES], k2[LN_Z][SR_LANES], kn[LN_Z][SR_LANES];
  double zt[LN_Z][SR_LANES], acc[LN_Z][SR_LANES], rate[SR_LANES];
  double h[SR_LANES], h6[SR_LANES], h2[SR_LANES], two[SR_LANES], one[SR_LANES];
  int s, k, l;
  for (l = 0; l < SR_LANES; ++l) {
    h[l] = dt[l] / 4.;                               /* as the generated RK4 divides them */
    h6[l] = h[l] / 6.;
    h2[l] = h[l] / 2.;
    two[l] = 2.;
    one[l] = 1.;
    for (k = 0; k < LN_Z; ++k) z[k][l] = x0[l][k <= SR_NJ ? k : k + 1];   /* the node without its dΘ */
  }
  if (SR_FN(rhs_lanes)(&z[0][0], &u[0][0], &k1[0][0])) return 1;
  for (s = 0; s < SR_SUBSTEPS; ++s) {
    memcpy(acc, k1, sizeof acc);
    ln_axpy(zt, z, h2, k1);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &k2[0][0])) return 1;
    ln_axpy(acc, acc, two, k2);
    ln_axpy(zt, z, h2, k2);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &kn[0][0])) return 1;
    ln_axpy(acc, acc, two, kn);
    ln_axpy(zt, z, h, kn);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &kn[0][0])) return 1;
    ln_axpy(acc, acc, one, kn);
    ln_axpy(z, z, h6, acc);
    /* A row's satellite rate is the next substep's k1[0]; the last row evaluates the rate. */
    if (s < SR_SUBSTEPS - 1) {
      if (SR_FN(rhs_lanes)(&z[0][0], &u[0][0], &k1[0][0])) return 1;
      for (l = 0; l < SR_LANES; ++l) rate[l] = k1[0][l];
    } else if (SR_FN(rate_lanes)(&z[0][0], rate)) {
      return 1;
    }
    for (l = 0; l < SR_LANES; ++l) {
      double* row = states + ((long long)l * SR_SUBSTEPS + s) * LN_D;
      for (k = 0; k <= SR_NJ; ++k) row[k] = z[k][l];
      row[SR_NJ + 1] = rate[l];
      for (k = SR_NJ + 1; k < LN_Z; ++k) row[k + 1] = z[k][l];
    }
  }
  return 0;
}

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

SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states) {
  double lanes_u[SR_NJ][SR_LANES], dts[SR_LANES], out[SR_LANES * SR_SUBSTEPS * LN_D];
  const double* starts[SR_LANES];
  long long c;
  int k, l;
  for (l = 0; l < SR_LANES; ++l) { starts[l] = x0; dts[l] = dt; }
  for (c = 0; c < n; c += SR_LANES) {
    int used = n - c < SR_LANES ? (int)(n - c) : SR_LANES;
    for (l = 0; l < SR_LANES; ++l)                   /* a short last group repeats its last torque */
      for (k = 0; k < SR_NJ; ++k) lanes_u[k][l] = u[(c + (l < used ? l : used - 1)) * SR_NJ + k];
    if (ln_propagate(starts, lanes_u, dts, out)) {
      for (l = 0; l < used; ++l)
        if (ln_propagate_one(x0, u + (c + l) * SR_NJ, dt, out + (long long)l * SR_SUBSTEPS * LN_D)) return 1;
    }
    memcpy(states + c * SR_SUBSTEPS * LN_D, out, sizeof(double) * used * SR_SUBSTEPS * LN_D);
  }
  return 0;
}

SR_EXPORT int SR_FN(extend_pvm_lanes)(long long n, const double* x0, const double* seed, const double* gains,
                                      double* states, double* torques) {
  double lanes_u[SR_NJ][SR_LANES], dts[SR_LANES], out[SR_LANES * SR_SUBSTEPS * LN_D];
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
      for (k = 0; k < SR_NJ; ++k) lanes_u[k][l] = torques[e * SR_NJ + k];
    }
    if (ln_propagate(starts, lanes_u, dts, out)) {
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

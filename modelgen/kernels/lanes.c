/* Propagations from one node under many torques, SR_LANES at a time (the torque permutation's
   3^n per extension): the RK4 of the generated propagate, operation for operation, over the lane
   versions of its right-hand side and satellite rate (<robot>_rhs_lanes, <robot>_rate_lanes,
   emitted by modelgen/lanes.py).  Compiled with libm's sin and cos in the lanes (SR_LANE_LIBM)
   it gives the generated propagate's doubles bit for bit; with lane_math.h's they differ from
   them by what the two sines differ by (below an ulp each).  A group whose right-hand side meets
   an angle beyond lane_math.h's range (a state gone far off, or not finite) is propagated again
   by the generated propagate, lane by lane, so it gets libm's answer.  A model without the lane
   unit (more joints than modelgen.settings.LANE_MAX_JOINTS) propagates torque by torque. */
#include <string.h>

#include "model_config.h"
#include "kernels.h"

#define LN_D (2 + 2 * SR_NJ)          /* a node (Θ, q, dΘ, dq) */

#if SR_HAS_LANES
#define LN_Z (1 + 2 * SR_NJ)          /* the reduced state (Θ, q, dq) */

/* out = base + scale * step, row by row: the RK4's intermediate states, and its sum of stages
   (acc + 2. * k as the generated RK4 adds them; acc + 1. * k is acc + k, the product exact). */
static void ln_axpy(double (*out)[SR_LANES], double (*base)[SR_LANES], double scale,
                    double (*step)[SR_LANES]) {
  int k, l;
  for (k = 0; k < LN_Z; ++k) {
#pragma omp simd
    for (l = 0; l < SR_LANES; ++l) out[k][l] = base[k][l] + scale * step[k][l];
  }
}

/* SR_LANES propagations of one node; row s of lane l's states is states[(l * SR_SUBSTEPS + s) * LN_D].
   Returns 1 if an angle was beyond lane_math.h's range (the lane functions' 1). */
static int ln_propagate(const double* x0, double (*u)[SR_LANES], double dt, double* states) {
  double z[LN_Z][SR_LANES], k1[LN_Z][SR_LANES], k2[LN_Z][SR_LANES], kn[LN_Z][SR_LANES];
  double zt[LN_Z][SR_LANES], acc[LN_Z][SR_LANES], rate[SR_LANES];
  double h = dt / 4., h6 = h / 6., h2 = h / 2.;    /* as the generated RK4 divides them */
  int s, k, l;
  for (k = 0; k < LN_Z; ++k) {
    double v = x0[k <= SR_NJ ? k : k + 1];           /* the node without its dΘ */
    for (l = 0; l < SR_LANES; ++l) z[k][l] = v;
  }
  if (SR_FN(rhs_lanes)(&z[0][0], &u[0][0], &k1[0][0])) return 1;
  for (s = 0; s < SR_SUBSTEPS; ++s) {
    memcpy(acc, k1, sizeof acc);
    ln_axpy(zt, z, h2, k1);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &k2[0][0])) return 1;
    ln_axpy(acc, acc, 2., k2);
    ln_axpy(zt, z, h2, k2);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &kn[0][0])) return 1;
    ln_axpy(acc, acc, 2., kn);
    ln_axpy(zt, z, h, kn);
    if (SR_FN(rhs_lanes)(&zt[0][0], &u[0][0], &kn[0][0])) return 1;
    ln_axpy(acc, acc, 1., kn);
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

/* One propagation by the generated propagate (libm's sines), its column-major S x D written as rows. */
static int ln_propagate_one(const double* x0, const double* u, double dt, double* rows) {
  casadi_real w[SR_SZ(propagate, W)], out[SR_SUBSTEPS * LN_D];
  casadi_int iw[SR_SZ(propagate, IW)];
  const casadi_real* arg[SR_SZ(propagate, ARG)];
  casadi_real* res[SR_SZ(propagate, RES)];
  int i, s, k;
  for (i = 0; i < SR_SZ(propagate, ARG); ++i) arg[i] = 0;
  for (i = 0; i < SR_SZ(propagate, RES); ++i) res[i] = 0;
  arg[0] = x0; arg[1] = u; arg[2] = &dt; res[0] = out;
  if (SR_FN(propagate)(arg, res, iw, w, 0)) return 1;
  for (s = 0; s < SR_SUBSTEPS; ++s)
    for (k = 0; k < LN_D; ++k) rows[s * LN_D + k] = out[k * SR_SUBSTEPS + s];
  return 0;
}

#if SR_HAS_LANES
SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states) {
  double lanes_u[SR_NJ][SR_LANES], out[SR_LANES * SR_SUBSTEPS * LN_D];
  long long c;
  int k, l;
  for (c = 0; c < n; c += SR_LANES) {
    int used = n - c < SR_LANES ? (int)(n - c) : SR_LANES;
    for (l = 0; l < SR_LANES; ++l)                   /* a short last group repeats its last torque */
      for (k = 0; k < SR_NJ; ++k) lanes_u[k][l] = u[(c + (l < used ? l : used - 1)) * SR_NJ + k];
    if (ln_propagate(x0, lanes_u, dt, out)) {
      for (l = 0; l < used; ++l)
        if (ln_propagate_one(x0, u + (c + l) * SR_NJ, dt, out + (long long)l * SR_SUBSTEPS * LN_D)) return 1;
    }
    memcpy(states + c * SR_SUBSTEPS * LN_D, out, sizeof(double) * used * SR_SUBSTEPS * LN_D);
  }
  return 0;
}
#else
/* A model without the lane unit (more than LANE_MAX_JOINTS joints): torque by torque. */
SR_EXPORT int SR_FN(propagate_lanes)(const double* x0, const double* u, long long n, double dt,
                                     double* states) {
  long long c;
  for (c = 0; c < n; ++c)
    if (ln_propagate_one(x0, u + c * SR_NJ, dt, states + c * SR_SUBSTEPS * LN_D)) return 1;
  return 0;
}
#endif

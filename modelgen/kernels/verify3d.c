/* Verification of a spatial robot's trajectory on the full (6+n) equations (docs/design.md 11.5),
   in one call: planner/spatial/verify.py's right-hand side, integrated by dop853.h (SciPy's
   DOP853), which replaces SciPy's integration of the same right-hand side
   (planner/spatial/verify.py keeps it as the oracle it is tested against).

   The state is y = (Q, dQ), Q = (r₀ (3), ε (4), q (n)), dQ = (v₀ (3), ω₀ (3), q̇ (n)), base
   velocities in satellite axes:
       ṙ₀ = R(ε) v₀,  ε̇ = ½ ε ⊗ (0, ω₀),  q̇ = dq,  (v̇₀, ω̇₀, q̈) = full_forward_dynamics(Q, dQ, u, 0),
   u the reduced model's inverse dynamics along the planned joint motion.  The quaternion products
   are planner/spatial/quaternion.py's (quat_rotate, quat_rate), operation for operation.

   Hand-written, compiled beside each spatial robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "kernels.h"

#define NJ SR_NJ
#define NQ (7 + NJ)                 /* full coordinates */
#define NY (NQ + 6 + NJ)            /* state */
#define NM (3 * NJ)                 /* q, dq, ddq of the reference motion */

#include "dop853.h"

#define V3_W SR_MAX(SR_SZ(inverse_dynamics, W), SR_SZ(full_forward_dynamics, W))
#define V3_IW SR_MAX(SR_SZ(inverse_dynamics, IW), SR_SZ(full_forward_dynamics, IW))
#define V3_ARG SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, ARG), SR_SZ(full_forward_dynamics, ARG)), 4)
#define V3_RES SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, RES), SR_SZ(full_forward_dynamics, RES)), 1)

/* quat_mul: a ⊗ b, each component summed left to right as NumPy does. */
static void v3_mul(const double* a, const double* b, double* out) {
  double w1 = a[0], x1 = a[1], y1 = a[2], z1 = a[3], w2 = b[0], x2 = b[1], y2 = b[2], z2 = b[3];
  out[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2;
  out[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2;
  out[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2;
  out[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2;
}

static void vf_rhs(vf_motion* m, double t, const double* y, double* f) {
  double motion[NM], u[NJ], zero[3] = {0.0, 0.0, 0.0}, p[4], ep[4], conj[4], rot[4], w[4];
  casadi_real work[V3_W > 0 ? V3_W : 1];
  casadi_int iw[V3_IW > 0 ? V3_IW : 1];
  const casadi_real* arg[V3_ARG];
  casadi_real* res[V3_RES];
  const double *e = y + 3, *dQ = y + NQ;
  int i;
  vf_motion_at(m, t, motion);
  for (i = 0; i < V3_ARG; ++i) arg[i] = 0;
  for (i = 0; i < V3_RES; ++i) res[i] = 0;
  arg[0] = motion; arg[1] = motion + NJ; arg[2] = motion + 2 * NJ; res[0] = u;
  if (SR_FN(inverse_dynamics)(arg, res, iw, work, 0)) m->failed = 1;
  arg[0] = y; arg[1] = dQ; arg[2] = u; arg[3] = zero; res[0] = f + NQ;
  if (SR_FN(full_forward_dynamics)(arg, res, iw, work, 0)) m->failed = 1;
  /* quat_rotate(ε, v₀) = (ε ⊗ (0, v₀) ⊗ ε*)[1:] */
  p[0] = 0.0; p[1] = dQ[0]; p[2] = dQ[1]; p[3] = dQ[2];
  conj[0] = e[0]; conj[1] = -e[1]; conj[2] = -e[2]; conj[3] = -e[3];
  v3_mul(e, p, ep);
  v3_mul(ep, conj, rot);
  for (i = 0; i < 3; ++i) f[i] = rot[1 + i];
  /* quat_rate(ε, ω₀) = ½ ε ⊗ (0, ω₀) */
  p[1] = dQ[3]; p[2] = dQ[4]; p[3] = dQ[5];
  v3_mul(e, p, w);
  for (i = 0; i < 4; ++i) f[3 + i] = 0.5 * w[i];
  for (i = 0; i < NJ; ++i) f[7 + i] = dQ[6 + i];
  m->nfev++;
}

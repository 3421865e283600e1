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

#include "quaternion.h"

static void vf_rhs(vf_motion* m, double t, const double* y, double* f) {
  double p[4], ep[4], conj[4], rot[4], w[4];
  const double *e = y + 3, *dQ = y + NQ;
  int i;
  vf_dynamics(m, t, y, f);
  /* quat_rotate(ε, v₀) = (ε ⊗ (0, v₀) ⊗ ε*)[1:] */
  p[0] = 0.0; p[1] = dQ[0]; p[2] = dQ[1]; p[3] = dQ[2];
  conj[0] = e[0]; conj[1] = -e[1]; conj[2] = -e[2]; conj[3] = -e[3];
  q_mul(e, p, ep);
  q_mul(ep, conj, rot);
  for (i = 0; i < 3; ++i) f[i] = rot[1 + i];
  /* quat_rate(ε, ω₀) = ½ ε ⊗ (0, ω₀) */
  p[1] = dQ[3]; p[2] = dQ[4]; p[3] = dQ[5];
  q_mul(e, p, w);
  for (i = 0; i < 4; ++i) f[3 + i] = 0.5 * w[i];
  for (i = 0; i < NJ; ++i) f[7 + i] = dQ[6 + i];
}

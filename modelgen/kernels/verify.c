/* Verification on the full (3+n) equations (docs/design.md, "Verification and status"), in one call.

   The state is y = (Q, dQ), Q = (x_s, y_s, Θ, θ).  The joint torque is the reduced model's
   inverse dynamics along the planned joint motion; the full equations are the generated
   full_forward_dynamics with no field acceleration.  The integrator is dop853.h's, SciPy's
   DOP853; it replaces that SciPy integration, which planner/path/verify_reference.py keeps as
   the oracle it is tested against.

   Hand-written, compiled beside each planar robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "kernels.h"

#define NJ SR_NJ
#define NQ (3 + NJ)                 /* full coordinates */
#define NY (2 * NQ)                 /* state */
#define NM (3 * NJ)                 /* q, dq, ddq of the reference motion */

#include "dop853.h"

/* Work arrays large enough for both generated functions the right-hand side calls. */
#define VF_W SR_MAX(SR_SZ(inverse_dynamics, W), SR_SZ(full_forward_dynamics, W))
#define VF_IW SR_MAX(SR_SZ(inverse_dynamics, IW), SR_SZ(full_forward_dynamics, IW))
#define VF_ARG SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, ARG), SR_SZ(full_forward_dynamics, ARG)), 4)
#define VF_RES SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, RES), SR_SZ(full_forward_dynamics, RES)), 1)

/* dy/dt = (dQ, ddQ) with ddQ = full_forward_dynamics(Q, dQ, u(t), 0), u = inverse_dynamics(q, dq, ddq)(t). */
static void vf_rhs(vf_motion* m, double t, const double* y, double* f) {
  double motion[NM], u[NJ], zero[2] = {0.0, 0.0};
  casadi_real w[VF_W > 0 ? VF_W : 1];
  casadi_int iw[VF_IW > 0 ? VF_IW : 1];
  const casadi_real* arg[VF_ARG];
  casadi_real* res[VF_RES];
  int i;
  vf_motion_at(m, t, motion);
  for (i = 0; i < VF_ARG; ++i) arg[i] = 0;
  for (i = 0; i < VF_RES; ++i) res[i] = 0;
  arg[0] = motion; arg[1] = motion + NJ; arg[2] = motion + 2 * NJ; res[0] = u;
  if (SR_FN(inverse_dynamics)(arg, res, iw, w, 0)) m->failed = 1;
  arg[0] = y; arg[1] = y + NQ; arg[2] = u; arg[3] = zero; res[0] = f + NQ;
  if (SR_FN(full_forward_dynamics)(arg, res, iw, w, 0)) m->failed = 1;
  for (i = 0; i < NQ; ++i) f[i] = y[NQ + i];
  m->nfev++;
}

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

/* dy/dt = (dQ, ddQ). */
static void vf_rhs(vf_motion* m, double t, const double* y, double* f) {
  int i;
  vf_dynamics(m, t, y, f);
  for (i = 0; i < NQ; ++i) f[i] = y[NQ + i];
}

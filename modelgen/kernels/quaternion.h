/* planner/spatial/quaternion.py's quat_mul in C, for the spatial kernels that mirror a NumPy
   statement (path3d.c, verify3d.c): the Hamilton product a ⊗ b of (w, x, y, z) quaternions, each
   component summed left to right as NumPy evaluates the statement. */
#ifndef SR_QUATERNION_H
#define SR_QUATERNION_H

static void q_mul(const double* a, const double* b, double* out) {
  double w1 = a[0], x1 = a[1], y1 = a[2], z1 = a[3], w2 = b[0], x2 = b[1], y2 = b[2], z2 = b[3];
  out[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2;
  out[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2;
  out[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2;
  out[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2;
}

#endif

/* The refinement's max-margin separating lines (docs/design.md, section 3.9): for each row t, the
   line between the convex hulls of `m` moving points and `c` fixed corners, as
   planner/refine/separation.py's `separations` computes it, operation for operation, so the
   doubles are the same (tests/planner/refine/test_separation.py compares them bit for bit).

   The hulls' distance is that of a vertex of one to a segment between two points of the other
   (every pair of points, which includes the hull's edges); the separating-axis test runs over
   both normals of every such segment.  Where the hulls are apart the line's normal points from
   the closest moving point to the closest fixed one; where they overlap it is the axis of least
   penetration.  No fused multiply-adds (ISO C), the sums in NumPy's order (signed zeros
   included), first minimum and first maximum on ties.  The line's angle is left to the caller
   (NumPy's arctan2, which may not be the C library's atan2 on every CPU): the kernel returns its
   unit normal.

   Hand-written, compiled beside each planar robot's generated code; it uses none of the robot's
   functions. */
#include <math.h>

#include "model_config.h"
#include "kernels.h"

#define SR_SEP_MAX_POINTS 16        /* moving points or fixed corners per row */

/* a·b as NumPy's einsum sums it: from +0, so two products of -0 give +0, as there. */
static double sr_dot(double ax, double ay, double bx, double by) { return (0.0 + ax * bx) + ay * by; }

/* Closest point (cx, cy) on segment a -> b to p and its distance (separation.py's _point_segment). */
static double sr_point_segment(const double* p, const double* a, const double* b, double* cx, double* cy) {
  double abx = b[0] - a[0], aby = b[1] - a[1];
  double apx = p[0] - a[0], apy = p[1] - a[1];
  double den = sr_dot(abx, aby, abx, aby);
  double t = sr_dot(apx, apy, abx, aby) / (den > 0 ? den : 1.0);
  t = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
  *cx = a[0] + t * abx;
  *cy = a[1] + t * aby;
  double dx = p[0] - *cx, dy = p[1] - *cy;
  return sqrt(dx * dx + dy * dy);
}

/* The closest (point of `pts`, segment of `seg`) pair: its distance, the index (point × segments +
   segment) in NumPy's flattened order, and the closest point on the segment. */
static double sr_closest(const double* pts, long long np_, const double* seg, long long ns, long long* best,
                         double* bx, double* by) {
  double d_best = INFINITY;
  long long idx = 0;
  for (long long k = 0; k < np_; ++k)
    for (long long i = 0; i < ns; ++i)
      for (long long j = i + 1; j < ns; ++j, ++idx) {
        double cx, cy, d = sr_point_segment(pts + 2 * k, seg + 2 * i, seg + 2 * j, &cx, &cy);
        if (d < d_best || idx == 0) { d_best = d; *best = idx; *bx = cx; *by = cy; }
      }
  return d_best;
}

/* Both normals of every segment between two points of `pts` (left ones first when `side` is 0,
   right ones when 1), unit length, (1, 0) for a zero segment; appended to `out` from `at`. */
static long long sr_normals(const double* pts, long long n, int side, double* out, long long at) {
  for (long long i = 0; i < n; ++i)
    for (long long j = i + 1; j < n; ++j, ++at) {
      double ex = pts[2 * j] - pts[2 * i], ey = pts[2 * j + 1] - pts[2 * i + 1];
      double nx = side ? ey : -ey, ny = side ? -ex : ex;
      double len = sqrt(nx * nx + ny * ny);
      out[2 * at] = len > 0 ? nx / len : 1.0;
      out[2 * at + 1] = len > 0 ? ny / len : 0.0;
    }
  return at;
}

static double sr_max_along(const double* pts, long long n, double nx, double ny) {
  double hi = -INFINITY;
  for (long long k = 0; k < n; ++k) {
    double v = sr_dot(pts[2 * k], pts[2 * k + 1], nx, ny);
    if (v > hi) hi = v;
  }
  return hi;
}

static double sr_min_along(const double* pts, long long n, double nx, double ny) {
  double lo = INFINITY;
  for (long long k = 0; k < n; ++k) {
    double v = sr_dot(pts[2 * k], pts[2 * k + 1], nx, ny);
    if (v < lo) lo = v;
  }
  return lo;
}

/* rows × (m points, c corners), row-major (x, y) pairs: moving (rows, m, 2), fixed (rows, c, 2).
   Writes the line's unit normal (nx, ny), offset b and the hulls' gap per row.  Returns 0, or -1
   for sizes it does not take (m or c below 2 or above SR_SEP_MAX_POINTS). */
SR_EXPORT int SR_FN(separations)(long long rows, long long m, long long c, const double* moving,
                                 const double* fixed, double* normal_x, double* normal_y, double* b, double* gap) {
  if (m < 2 || c < 2 || m > SR_SEP_MAX_POINTS || c > SR_SEP_MAX_POINTS) return -1;
  long long e = m * (m - 1) / 2, f = c * (c - 1) / 2, nn = 2 * (e + f);
  double normals[2 * 2 * (SR_SEP_MAX_POINTS * (SR_SEP_MAX_POINTS - 1))];
  for (long long t = 0; t < rows; ++t) {
    const double* mv = moving + 2 * m * t;
    const double* fx = fixed + 2 * c * t;
    /* Closest vertex-segment pairs both ways: fixed corners to moving segments, and back. */
    long long ia = 0, im = 0;
    double pax, pay, rmx, rmy;
    double d_fa = sr_closest(fx, c, mv, m, &ia, &pax, &pay);
    double d_mf = sr_closest(mv, m, fx, c, &im, &rmx, &rmy);
    int use_a = d_fa <= d_mf;
    /* Witnesses: p on the moving hull, r on the fixed one. */
    double px = use_a ? pax : mv[2 * (im / f)], py = use_a ? pay : mv[2 * (im / f) + 1];
    double rx = use_a ? fx[2 * (ia / e)] : rmx, ry = use_a ? fx[2 * (ia / e) + 1] : rmy;
    double dist = d_fa < d_mf ? d_fa : d_mf;
    /* Separating-axis test over both normals of every segment, the moving set's first. */
    long long at = sr_normals(mv, m, 0, normals, 0);
    at = sr_normals(fx, c, 0, normals, at);
    at = sr_normals(mv, m, 1, normals, at);
    sr_normals(fx, c, 1, normals, at);
    long long best = 0;
    double best_gap = -INFINITY;
    for (long long d = 0; d < nn; ++d) {
      double nx = normals[2 * d], ny = normals[2 * d + 1];
      double g = sr_min_along(fx, c, nx, ny) - sr_max_along(mv, m, nx, ny);
      if (g > best_gap || d == 0) { best_gap = g; best = d; }
    }
    int disjoint = best_gap > 0;
    double wx = rx - px, wy = ry - py;
    double wn = sqrt(wx * wx + wy * wy);
    int ok = disjoint && wn > 0;
    double nx = ok ? wx / wn : normals[2 * best];     /* ok: wn > 0 */
    double ny = ok ? wy / wn : normals[2 * best + 1];
    gap[t] = ok ? dist : best_gap;
    b[t] = 0.5 * (sr_max_along(mv, m, nx, ny) + sr_min_along(fx, c, nx, ny));
    normal_x[t] = nx;
    normal_y[t] = ny;
  }
  return 0;
}

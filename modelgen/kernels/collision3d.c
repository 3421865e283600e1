/* Validity of spatial configurations: joint limits and collisions of link capsules with obstacle
   boxes and spheres, with the satellite's boxes (links 2..n), with each other (the checked pairs),
   and of the satellite's boxes with the obstacles.  The same tests and the same exact distances as
   planner/validity/spatial.py and planner/validity/geometry3d.py, the reference it is tested
   against: a capsule is a segment with a radius, so capsule-box is the exact segment-box distance
   (a convex piecewise quadratic along the segment, minimised piece by piece), capsule-capsule the
   segment-segment distance, capsule-sphere the point-segment distance.  A capsule-box or
   capsule-capsule pair clearly apart is decided by a cheap lower bound of its distance first
   (capsule_box_apart, capsules_apart): the verdicts are the exact tests', in half the time.

   Hand-written, compiled beside each spatial robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>

#include "model_config.h"
#include "kernels.h"

#define NJ SR_NJ
#define NP (NJ + 1)            /* rows of joint_positions: the joint origins, then the tip */

static double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static double clamp01(double t) { return t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t); }

/* Distance from p to segment a->b. */
static double point_segment(const double* p, const double* a, const double* b) {
  double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  double den = dot3(ab, ab), t = den > 0.0 ? clamp01(dot3(ap, ab) / den) : 0.0, d[3];
  int k;
  for (k = 0; k < 3; ++k) d[k] = ap[k] - t * ab[k];
  return sqrt(dot3(d, d));
}

/* Distance between segments p0->p1 and q0->q1: the interior stationary point if inside the unit
   square, else the least of the four endpoint-to-segment distances. */
static double segment_segment(const double* p0, const double* p1, const double* q0, const double* q1) {
  double d1[3], d2[3], r[3], a, e, b, c, f, den, best, s, t, g[3], v;
  int k;
  for (k = 0; k < 3; ++k) { d1[k] = p1[k] - p0[k]; d2[k] = q1[k] - q0[k]; r[k] = p0[k] - q0[k]; }
  a = dot3(d1, d1); e = dot3(d2, d2); b = dot3(d1, d2); c = dot3(d1, r); f = dot3(d2, r);
  den = a * e - b * b;
  best = fmin(fmin(point_segment(p0, q0, q1), point_segment(p1, q0, q1)),
              fmin(point_segment(q0, p0, p1), point_segment(q1, p0, p1)));
  if (den > 1e-14 * fmax(a * e, 1e-300)) {
    s = (b * f - c * e) / den;
    t = (a * f - b * c) / den;
    if (s >= 0.0 && s <= 1.0 && t >= 0.0 && t <= 1.0) {
      for (k = 0; k < 3; ++k) g[k] = r[k] + s * d1[k] - t * d2[k];
      v = sqrt(dot3(g, g));
      if (v < best) best = v;
    }
  }
  return best;
}

/* A box: centre c, rotation R (row-major, its columns the box's axes), half extents h. */
typedef struct { double c[3], R[9], h[3]; } box3;

static void to_box(const box3* bx, const double* p, double* out) {
  double d[3] = {p[0] - bx->c[0], p[1] - bx->c[1], p[2] - bx->c[2]};
  int j;
  for (j = 0; j < 3; ++j) out[j] = bx->R[j] * d[0] + bx->R[3 + j] * d[1] + bx->R[6 + j] * d[2];
}

/* Exact distance between segment a->b, its ends in the box's axes (to_box), and the box. */
static double segment_box(const double* a, const double* b, const box3* bx) {
  double d[3], br[8], best = INFINITY;
  int k, m = 0, i, j;
  for (k = 0; k < 3; ++k) d[k] = b[k] - a[k];
  br[m++] = 0.0;
  for (k = 0; k < 3; ++k) {
    if (d[k] != 0.0) {
      double t1 = (bx->h[k] - a[k]) / d[k], t2 = (-bx->h[k] - a[k]) / d[k];
      if (t1 > 0.0 && t1 < 1.0) br[m++] = t1;
      if (t2 > 0.0 && t2 < 1.0) br[m++] = t2;
    }
  }
  br[m++] = 1.0;
  for (i = 1; i < m; ++i)                                   /* insertion sort of <= 8 values */
    for (j = i; j > 0 && br[j - 1] > br[j]; --j) { double tmp = br[j]; br[j] = br[j - 1]; br[j - 1] = tmp; }
  for (i = 0; i + 1 < m; ++i) {
    double lo = br[i], hi = br[i + 1], mid = 0.5 * (lo + hi), qa = 0.0, qb = 0.0, oo[3], dd[3], t, v = 0.0;
    for (k = 0; k < 3; ++k) {
      double pm = a[k] + mid * d[k];
      if (fabs(pm) > bx->h[k]) {
        oo[k] = a[k] - (pm > 0 ? 1.0 : -1.0) * bx->h[k];
        dd[k] = d[k];
      } else {
        oo[k] = 0.0;
        dd[k] = 0.0;
      }
      qa += dd[k] * dd[k];
      qb += dd[k] * oo[k];
    }
    t = qa > 0.0 ? -qb / qa : lo;
    t = t < lo ? lo : (t > hi ? hi : t);
    for (k = 0; k < 3; ++k) { double x = oo[k] + t * dd[k]; v += x * x; }
    if (v < best) best = v;
  }
  return sqrt(fmax(best, 0.0));
}

/* Pre-tests that decide without the exact distance when a pair is clearly apart: a lower bound of
   the distance above the limit by more than SR_APART (far beyond the rounding of either, about
   1e-15 m for the few metres of a robot's coordinates; it grows with them, past 1e-9 m only
   beyond 1e6 m) means the exact distance is above it too, so the verdict is the exact test's. */
#define SR_APART 1e-9

/* Is the capsule p0->p1 of radius r farther than `margin` from the box?  The segment's bounding box
   in the box's axes gives the lower bound; otherwise the exact test, written as it always was, on
   the same ends in the box's axes. */
static int capsule_box_apart(const double* p0, const double* p1, double r, const box3* bx, double margin) {
  double a[3], b[3], gap2 = 0.0;
  int k;
  to_box(bx, p0, a);
  to_box(bx, p1, b);
  for (k = 0; k < 3; ++k) {
    double lo = fmin(a[k], b[k]) - bx->h[k], hi = -bx->h[k] - fmax(a[k], b[k]), g = fmax(fmax(lo, hi), 0.0);
    gap2 += g * g;
  }
  /* fmin and fmax pass over a NaN: a segment with a coordinate not finite (a huge attitude
     quaternion's, for one) gets the exact test. */
  if (isfinite(a[0] + a[1] + a[2] + b[0] + b[1] + b[2]) && sqrt(gap2) - r > margin + SR_APART) return 1;
  return segment_box(a, b, bx) - r > margin;
}

/* Are the capsules p0->p1 (radius rp) and q0->q1 (radius rq) apart?  Their midpoints' distance less
   the half lengths gives the lower bound; otherwise the exact test, written as it always was. */
static int capsules_apart(const double* p0, const double* p1, double rp, const double* q0, const double* q1,
                          double rq) {
  double m[3], dp[3], dq[3], bound;
  int k;
  for (k = 0; k < 3; ++k) {
    m[k] = 0.5 * ((p0[k] - q0[k]) + (p1[k] - q1[k]));     /* differences first: rounding of the separation */
    dp[k] = p1[k] - p0[k];
    dq[k] = q1[k] - q0[k];
  }
  bound = sqrt(dot3(m, m)) - 0.5 * sqrt(dot3(dp, dp)) - 0.5 * sqrt(dot3(dq, dq)) - rp - rq;
  if (isfinite(bound) && bound > SR_APART) return 1;      /* an overflow (inf) decides nothing */
  return segment_segment(p0, p1, q0, q1) - rp - rq > 0.0;
}

static double point_box(const double* p, const box3* bx) {
  double x[3], v = 0.0;
  int k;
  to_box(bx, p, x);
  for (k = 0; k < 3; ++k) { double e = fmax(fabs(x[k]) - bx->h[k], 0.0); v += e * e; }
  return sqrt(v);
}

/* What the separating-axis tests of two boxes (the second grown by `grow`) read: the second's
   centre in the first's axes (t), the rotation between their axes (rel), its magnitudes padded by
   1e-12 (a), and the half extents (h1, h2). */
typedef struct { double rel[9], t[3], a[9], h1[3], h2[3]; } box_pair;

static void box_pair_setup(const box3* b1, const box3* b2, double grow, box_pair* bp) {
  double d[3];
  int i, j, k;
  for (k = 0; k < 3; ++k) { d[k] = b2->c[k] - b1->c[k]; bp->h1[k] = b1->h[k]; bp->h2[k] = b2->h[k] + grow; }
  for (i = 0; i < 3; ++i) {
    bp->t[i] = b1->R[i] * d[0] + b1->R[3 + i] * d[1] + b1->R[6 + i] * d[2];
    for (j = 0; j < 3; ++j) {
      bp->rel[3 * i + j] = b1->R[i] * b2->R[j] + b1->R[3 + i] * b2->R[3 + j] + b1->R[6 + i] * b2->R[6 + j];
      bp->a[3 * i + j] = fabs(bp->rel[3 * i + j]) + 1e-12;
    }
  }
}

/* The test on the first box's axis i, and on the second's axis j: the boxes' centres apart along it
   and their half widths along it (their sum, *width); the axis separates them if the first exceeds
   it. */
static double box_first_axis(const box_pair* bp, int i, double* width) {
  const double *a = bp->a, *h2 = bp->h2;
  *width = bp->h1[i] + a[3 * i] * h2[0] + a[3 * i + 1] * h2[1] + a[3 * i + 2] * h2[2];
  return fabs(bp->t[i]);
}

static double box_second_axis(const box_pair* bp, int j, double* width) {
  const double *t = bp->t, *rel = bp->rel, *a = bp->a, *h1 = bp->h1;
  double tj = t[0] * rel[j] + t[1] * rel[3 + j] + t[2] * rel[6 + j];
  *width = h1[0] * a[j] + h1[1] * a[3 + j] + h1[2] * a[6 + j] + bp->h2[j];
  return fabs(tj);
}

/* Do two boxes overlap (the second grown by `grow`)?  Separating axes: the 6 face normals and
   the 9 edge cross products. */
static int box_box(const box3* b1, const box3* b2, double grow) {
  box_pair bp;
  const double *rel = bp.rel, *t = bp.t, *a = bp.a, *h1 = bp.h1, *h2 = bp.h2;
  int i, j;
  box_pair_setup(b1, b2, grow, &bp);
  for (i = 0; i < 3; ++i) {
    double width, apart = box_first_axis(&bp, i, &width);
    if (apart > width) return 0;
  }
  for (j = 0; j < 3; ++j) {
    double width, apart = box_second_axis(&bp, j, &width);
    if (apart > width) return 0;
  }
  for (i = 0; i < 3; ++i) {
    int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (j = 0; j < 3; ++j) {
      int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      double lhs = fabs(t[i2] * rel[3 * i1 + j] - t[i1] * rel[3 * i2 + j]);
      double rhs = h1[i1] * a[3 * i2 + j] + h1[i2] * a[3 * i1 + j] + h2[j1] * a[3 * i + j2] + h2[j2] * a[3 * i + j1];
      if (lhs > rhs) return 0;
    }
  }
  return 1;
}

static void quat_matrix(const double* e, double* R) {
  double w = e[0], x = e[1], y = e[2], z = e[3];
  R[0] = 1 - 2 * (y * y + z * z); R[1] = 2 * (x * y - w * z); R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z); R[4] = 1 - 2 * (x * x + z * z); R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y); R[7] = 2 * (y * z + w * x); R[8] = 1 - 2 * (x * x + y * y);
}

/* A satellite box (satellite axes) placed by the satellite's attitude R and CoM position s. */
static void place(const double* src, const double* R, const double* s, box3* out) {
  int i, j, k;
  for (i = 0; i < 3; ++i) {
    out->c[i] = s[i] + R[3 * i] * src[0] + R[3 * i + 1] * src[1] + R[3 * i + 2] * src[2];
    out->h[i] = src[12 + i];
    for (j = 0; j < 3; ++j) {
      double v = 0.0;
      for (k = 0; k < 3; ++k) v += R[3 * i + k] * src[3 + 3 * k + j];
      out->R[3 * i + j] = v;
    }
  }
}

static void load_box(const double* src, box3* out) {
  int k;
  for (k = 0; k < 3; ++k) { out->c[k] = src[k]; out->h[k] = src[12 + k]; }
  for (k = 0; k < 9; ++k) out->R[k] = src[3 + k];
}

/* The joint points p (NP rows), the satellite's CoM and its rotation R of configuration x = (ε, q)
   for the system CoM com.  0, or 1 if a generated function failed. */
static int spatial_geometry(const double* x, const double* com, double p[NP][3], double* sat, double* R) {
  casadi_real pts[3 * NP], w[SR_MAX(SR_SZ(joint_positions, W), SR_SZ(sat_position, W))];
  casadi_int iw[SR_MAX(SR_SZ(joint_positions, IW), SR_SZ(sat_position, IW))];
  const casadi_real* arg[SR_MAX(SR_MAX(SR_SZ(joint_positions, ARG), SR_SZ(sat_position, ARG)), 3)];
  casadi_real* res[SR_MAX(SR_SZ(joint_positions, RES), SR_SZ(sat_position, RES))];
  casadi_int k;
  for (k = 0; k < (casadi_int)(sizeof(arg) / sizeof(arg[0])); ++k) arg[k] = 0;
  for (k = 0; k < (casadi_int)(sizeof(res) / sizeof(res[0])); ++k) res[k] = 0;
  arg[0] = x; arg[1] = x + 4; arg[2] = com;
  res[0] = pts;
  if (SR_FN(joint_positions)(arg, res, iw, w, 0)) return 1;
  res[0] = sat;
  if (SR_FN(sat_position)(arg, res, iw, w, 0)) return 1;
  for (k = 0; k < NP; ++k) { p[k][0] = pts[k]; p[k][1] = pts[k + NP]; p[k][2] = pts[k + 2 * NP]; }
  quat_matrix(x, R);
  return 0;
}

/* For each of n configurations cfg[i] = (ε (4), q (NJ)): out[i] = 1 if valid, else 0.
   Boxes are rows of 15 numbers: centre (3), rotation (9, row-major), half extents (3); obstacle
   boxes in inertial axes, satellite boxes in satellite axes about its CoM.  Spheres: centre,
   radius.  pairs: the checked self-collision pairs (link indices from 0). */
SR_EXPORT int SR_FN(valid_spatial)(casadi_int n, const double* cfg, const double* com, const double* limits,
                                   const double* radius, const double* boxes, casadi_int n_box,
                                   const double* spheres, casadi_int n_sph, const double* sat_boxes,
                                   casadi_int n_sat, const long long* pairs, casadi_int n_pairs, double margin,
                                   double* out) {
  double p[NP][3], sat[3], R[9];
  box3 bx, sb;
  casadi_int i, k, m, j;
  for (i = 0; i < n; ++i) {
    const double* x = cfg + i * (4 + NJ);
    int ok = 1;
    for (k = 0; k < NJ && ok; ++k) ok = x[4 + k] >= limits[2 * k] && x[4 + k] <= limits[2 * k + 1];
    if (ok) {
      if (spatial_geometry(x, com, p, sat, R)) return 1;
      for (m = 0; m < n_box && ok; ++m) {
        load_box(boxes + 15 * m, &bx);
        for (k = 0; k < NJ && ok; ++k) ok = capsule_box_apart(p[k], p[k + 1], radius[k], &bx, margin);
      }
      for (m = 0; m < n_sph && ok; ++m)
        for (k = 0; k < NJ && ok; ++k)
          ok = point_segment(spheres + 4 * m, p[k], p[k + 1]) - spheres[4 * m + 3] - radius[k] > margin;
      for (j = 0; j < n_sat && ok; ++j) {
        place(sat_boxes + 15 * j, R, sat, &sb);
        for (k = 1; k < NJ && ok; ++k) ok = capsule_box_apart(p[k], p[k + 1], radius[k], &sb, margin);
        for (m = 0; m < n_box && ok; ++m) {
          load_box(boxes + 15 * m, &bx);
          sb.h[0] += margin; sb.h[1] += margin; sb.h[2] += margin;
          ok = !box_box(&sb, &bx, 0.0);
          sb.h[0] -= margin; sb.h[1] -= margin; sb.h[2] -= margin;
        }
        for (m = 0; m < n_sph && ok; ++m) ok = point_box(spheres + 4 * m, &sb) > spheres[4 * m + 3] + margin;
      }
      for (m = 0; m < n_pairs && ok; ++m) {
        long long a = pairs[2 * m], b = pairs[2 * m + 1];
        ok = capsules_apart(p[a], p[a + 1], radius[a], p[b], p[b + 1], radius[b]);
      }
    }
    out[i] = ok ? 1.0 : 0.0;
  }
  return 0;
}

/* For each of n configurations cfg[i] = (ε (4), q (NJ)): out[i] = the least clearance of the link
   capsules to the obstacle boxes and spheres and of links 2..n to the satellite's boxes (radii
   subtracted, negative where they overlap; +inf if there is nothing to be clear of): the kinds of
   SpatialChecker.distances but the links' own pairs, as SpatialContext.min_clearance takes them,
   with the exact distances of the checks above. */
SR_EXPORT int SR_FN(clearance_spatial)(casadi_int n, const double* cfg, const double* com, const double* radius,
                                       const double* boxes, casadi_int n_box, const double* spheres,
                                       casadi_int n_sph, const double* sat_boxes, casadi_int n_sat, double* out) {
  double p[NP][3], sat[3], R[9], a[3], b[3], least;
  box3 bx;
  casadi_int i, k, m;
#define SR_LOWER(v) do { double v_ = (v); least = v_ < least || v_ != v_ ? v_ : least; } while (0)   /* NaN stays */
  for (i = 0; i < n; ++i) {
    if (spatial_geometry(cfg + i * (4 + NJ), com, p, sat, R)) return 1;
    least = INFINITY;
    for (m = 0; m < n_box; ++m) {
      load_box(boxes + 15 * m, &bx);
      for (k = 0; k < NJ; ++k) {
        to_box(&bx, p[k], a);
        to_box(&bx, p[k + 1], b);
        SR_LOWER(segment_box(a, b, &bx) - radius[k]);
      }
    }
    for (m = 0; m < n_sph; ++m)
      for (k = 0; k < NJ; ++k)
        SR_LOWER(point_segment(spheres + 4 * m, p[k], p[k + 1]) - spheres[4 * m + 3] - radius[k]);
    for (m = 0; m < n_sat; ++m) {
      place(sat_boxes + 15 * m, R, sat, &bx);
      for (k = 1; k < NJ; ++k) {
        to_box(&bx, p[k], a);
        to_box(&bx, p[k + 1], b);
        SR_LOWER(segment_box(a, b, &bx) - radius[k]);
      }
    }
    out[i] = least;
  }
#undef SR_LOWER
  return 0;
}

/* ---- How far a valid configuration may turn about the system CoM and stay valid ----
   The shortcut turns the rest of a path: (ε, q) becomes (T ⊗ ε, q), every point of the robot
   com + R(ε) h(q) rotated about the CoM by T.  The joints and the distances of the robot's parts
   to each other stay (links to the satellite's boxes, the checked pairs); each distance to an
   obstacle falls by at most T's angle times the distance from the CoM of the farthest point of
   the part that moves (a turn's chord is shorter than its arc).  So do the separating-axis tests
   of a satellite box and an obstacle box on their face normals: on the obstacle's, which stay
   put, the satellite box's centre moves by at most the angle times its distance from the CoM, its
   half width by at most the angle times its half diagonal; on the satellite box's, which turn with
   it, the obstacle's centre and half width do as much, seen from the satellite. */

static double norm3(const double* a, const double* b) {
  double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  return sqrt(dot3(d, d));
}

/* *least lowered to the turn v (*bad set if v is NaN). */
static void lower_turn(double v, double* least, int* bad) {
  if (v != v) *bad = 1;
  else if (v < *least) *least = v;
}

/* The turn a clearance `gap` (beyond a test's limit) allows a part reaching `reach` from the CoM. */
static double turn_for(double gap, double reach) {
  return (gap - SR_APART) / reach;
}

/* For each of n valid configurations cfg[i] = (ε (4), q (NJ)), the arguments of valid_spatial:
   out[i] = an angle (rad) by which it may turn about the CoM and stay valid, with every distance
   it moves still SR_APART beyond its test's limit (the verdicts then cannot differ, whatever the
   rounding); +inf if nothing it moves is tested; -1 if none is certain: a distance that stays is
   within SR_APART of its limit, no face normal of a satellite box or an obstacle box separates
   the two by more than SR_APART (edge axes are not tried), or a distance is NaN.  Joint limits
   are not looked at (a turn leaves the joints): for a configuration outside them the angle says
   nothing. */
SR_EXPORT int SR_FN(turn_allowance_spatial)(casadi_int n, const double* cfg, const double* com, const double* radius,
                                            const double* boxes, casadi_int n_box, const double* spheres,
                                            casadi_int n_sph, const double* sat_boxes, casadi_int n_sat,
                                            const long long* pairs, casadi_int n_pairs, double margin, double* out) {
  double p[NP][3], sat[3], R[9], a[3], b[3], reach[NJ];
  box3 bx, sb;
  box_pair bp;
  casadi_int i, k, m, j;
  for (i = 0; i < n; ++i) {
    double least = INFINITY;
    int bad = 0;
    if (spatial_geometry(cfg + i * (4 + NJ), com, p, sat, R)) return 1;
    for (k = 0; k < NJ; ++k) reach[k] = fmax(norm3(p[k], com), norm3(p[k + 1], com));
    for (m = 0; m < n_box; ++m) {
      load_box(boxes + 15 * m, &bx);
      for (k = 0; k < NJ; ++k) {
        to_box(&bx, p[k], a);
        to_box(&bx, p[k + 1], b);
        lower_turn(turn_for(segment_box(a, b, &bx) - radius[k] - margin, reach[k]), &least, &bad);
      }
    }
    for (m = 0; m < n_sph; ++m)
      for (k = 0; k < NJ; ++k)
        lower_turn(turn_for(point_segment(spheres + 4 * m, p[k], p[k + 1]) - spheres[4 * m + 3] - radius[k] - margin,
                            reach[k]), &least, &bad);
    for (j = 0; j < n_sat; ++j) {
      double centre;
      place(sat_boxes + 15 * j, R, sat, &sb);
      centre = norm3(sb.c, com);
      for (k = 1; k < NJ; ++k) {
        to_box(&sb, p[k], a);
        to_box(&sb, p[k + 1], b);
        if (!(segment_box(a, b, &sb) - radius[k] - margin > SR_APART)) bad = 1;
      }
      for (m = 0; m < n_sph; ++m)
        lower_turn(turn_for(point_box(spheres + 4 * m, &sb) - spheres[4 * m + 3] - margin,
                            centre + sqrt(dot3(sb.h, sb.h))), &least, &bad);
      sb.h[0] += margin; sb.h[1] += margin; sb.h[2] += margin;     /* as the check grows it */
      for (m = 0; m < n_box; ++m) {
        double best = -INFINITY, width, apart, own, obstacle;
        int axis;
        load_box(boxes + 15 * m, &bx);
        box_pair_setup(&sb, &bx, 0.0, &bp);
        own = centre + sqrt(dot3(sb.h, sb.h));                 /* the satellite box, on the obstacle's axes */
        obstacle = norm3(bx.c, com) + sqrt(dot3(bx.h, bx.h));  /* the obstacle, on the satellite box's */
        for (axis = 0; axis < 3; ++axis) {                     /* the best axis decides: NaNs never do */
          double v;
          apart = box_second_axis(&bp, axis, &width);
          if ((v = turn_for(apart - width, own)) > best) best = v;
          apart = box_first_axis(&bp, axis, &width);
          if ((v = turn_for(apart - width, obstacle)) > best) best = v;
        }
        lower_turn(best, &least, &bad);
      }
    }
    for (m = 0; m < n_pairs; ++m) {
      long long pa = pairs[2 * m], pb = pairs[2 * m + 1];
      if (!(segment_segment(p[pa], p[pa + 1], p[pb], p[pb + 1]) - radius[pa] - radius[pb] > SR_APART)) bad = 1;
    }
    out[i] = bad || !(least > 0.0) ? -1.0 : least;
  }
  return 0;
}

/* Validity of planar configurations: joint limits and collisions (docs/design.md, "Validity").
   Links are segments between the rows of the model's joint_positions (satellite CoM, joints, tip);
   obstacles and the satellite are oriented rectangles.  Separating-axis tests throughout, with
   touching counted as a collision; the same conventions as planner/validity/reference.py, the
   reference implementation it is tested against.

   Hand-written, compiled beside each planar robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>

#include "model_config.h"
#include "kernels.h"

#define NJ SR_NJ          /* joints */
#define NP (NJ + 2)       /* rows of joint_positions */
#define TOUCH 1e-12

/* Does segment a->b meet the rectangle (centre c, axes cos/sin, half extents hx, hy), features
   within `tol` counting as meeting? */
static int seg_box_within(const double* a, const double* b, const double* c, double co, double si,
                          double hx, double hy, double tol) {
  double ax = co * (a[0] - c[0]) + si * (a[1] - c[1]), ay = -si * (a[0] - c[0]) + co * (a[1] - c[1]);
  double bx = co * (b[0] - c[0]) + si * (b[1] - c[1]), by = -si * (b[0] - c[0]) + co * (b[1] - c[1]);
  double dx = bx - ax, dy = by - ay;
  if (fmax(ax, bx) < -hx - tol || fmin(ax, bx) > hx + tol) return 0;
  if (fmax(ay, by) < -hy - tol || fmin(ay, by) > hy + tol) return 0;
  return fabs(dx * ay - dy * ax) <= hx * fabs(dy) + hy * fabs(dx) + tol * hypot(dx, dy);
}

static int seg_box(const double* a, const double* b, const double* c, double co, double si,
                   double hx, double hy) {
  return seg_box_within(a, b, c, co, si, hx, hy, TOUCH);
}

/* Do two rectangles overlap (within `tol`)?  Separating axes: both rectangles' axes. */
static int box_box_within(const double* c1, double co1, double si1, double hx1, double hy1,
                          const double* c2, double co2, double si2, double hx2, double hy2, double tol) {
  double dx = c2[0] - c1[0], dy = c2[1] - c1[1];
  double ax[4][2] = {{co1, si1}, {-si1, co1}, {co2, si2}, {-si2, co2}};
  int k;
  for (k = 0; k < 4; ++k) {
    double ux = ax[k][0], uy = ax[k][1];
    double r1 = hx1 * fabs(ux * co1 + uy * si1) + hy1 * fabs(-ux * si1 + uy * co1);
    double r2 = hx2 * fabs(ux * co2 + uy * si2) + hy2 * fabs(-ux * si2 + uy * co2);
    if (fabs(ux * dx + uy * dy) > r1 + r2 + tol) return 0;
  }
  return 1;
}

static int box_box(const double* c1, double co1, double si1, double hx1, double hy1,
                   const double* c2, double co2, double si2, double hx2, double hy2) {
  return box_box_within(c1, co1, si1, hx1, hy1, c2, co2, si2, hx2, hy2, TOUCH);
}

static double orient(const double* p, const double* q, const double* r) {
  return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
}

static int on_segment(const double* p, const double* q, const double* r) {  /* r collinear with p-q */
  return fmin(p[0], q[0]) - TOUCH <= r[0] && r[0] <= fmax(p[0], q[0]) + TOUCH &&
         fmin(p[1], q[1]) - TOUCH <= r[1] && r[1] <= fmax(p[1], q[1]) + TOUCH;
}

static int seg_seg(const double* a, const double* b, const double* c, const double* d) {
  double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
  if (((o1 > TOUCH && o2 < -TOUCH) || (o1 < -TOUCH && o2 > TOUCH)) &&
      ((o3 > TOUCH && o4 < -TOUCH) || (o3 < -TOUCH && o4 > TOUCH))) return 1;
  if (fabs(o1) <= TOUCH && on_segment(a, b, c)) return 1;
  if (fabs(o2) <= TOUCH && on_segment(a, b, d)) return 1;
  if (fabs(o3) <= TOUCH && on_segment(c, d, a)) return 1;
  if (fabs(o4) <= TOUCH && on_segment(c, d, b)) return 1;
  return 0;
}

/* Euclidean distances, for shapes already known to be disjoint (the closest pair of two disjoint
   convex polygons in the plane has a vertex of one of them): point to segment, point to
   rectangle, segment to segment, segment to rectangle, rectangle to rectangle. */
static double dist_point_seg(const double* p, const double* a, const double* b) {
  double abx = b[0] - a[0], aby = b[1] - a[1], den = abx * abx + aby * aby, t = 0.0;
  if (den > 0) t = fmin(1.0, fmax(0.0, ((p[0] - a[0]) * abx + (p[1] - a[1]) * aby) / den));
  return hypot(p[0] - (a[0] + t * abx), p[1] - (a[1] + t * aby));
}

static double dist_point_box(const double* p, const double* c, double co, double si, double hx, double hy) {
  double x = co * (p[0] - c[0]) + si * (p[1] - c[1]), y = -si * (p[0] - c[0]) + co * (p[1] - c[1]);
  return hypot(fmax(fabs(x) - hx, 0.0), fmax(fabs(y) - hy, 0.0));
}

static void box_corner(double* out, const double* c, double co, double si, double hx, double hy, int k) {
  double x = (k == 0 || k == 3) ? hx : -hx, y = k < 2 ? hy : -hy;
  out[0] = c[0] + co * x - si * y;
  out[1] = c[1] + si * x + co * y;
}

static double dist_seg_seg(const double* a, const double* b, const double* c, const double* d) {
  return fmin(fmin(dist_point_seg(a, c, d), dist_point_seg(b, c, d)),
              fmin(dist_point_seg(c, a, b), dist_point_seg(d, a, b)));
}

static double dist_seg_box(const double* a, const double* b, const double* c, double co, double si,
                           double hx, double hy) {
  double d = fmin(dist_point_box(a, c, co, si, hx, hy), dist_point_box(b, c, co, si, hx, hy)), v[2];
  int k;
  for (k = 0; k < 4; ++k) { box_corner(v, c, co, si, hx, hy, k); d = fmin(d, dist_point_seg(v, a, b)); }
  return d;
}

static double dist_box_box(const double* c1, double co1, double si1, double hx1, double hy1,
                           const double* c2, double co2, double si2, double hx2, double hy2) {
  double d = INFINITY, v[2];
  int k;
  for (k = 0; k < 4; ++k) {
    box_corner(v, c1, co1, si1, hx1, hy1, k); d = fmin(d, dist_point_box(v, c2, co2, si2, hx2, hy2));
    box_corner(v, c2, co2, si2, hx2, hy2, k); d = fmin(d, dist_point_box(v, c1, co1, si1, hx1, hy1));
  }
  return d;
}

/* Is configuration x = (sat_angle, q_1..q_NJ) valid?  *ok = 1 or 0; where its joints are within
   the limits, p receives its points (rows of joint_positions: satellite CoM, joints, tip) and
   co, si the cosine and sine of its satellite angle.  Returns 1 if joint_positions failed. */
static int config_valid(const double* x, const double* com, const double* limits, const double* obstacles,
                        casadi_int n_obst, const double* sat_half, double p[NP][2], double* co, double* si,
                        int* ok) {
  casadi_real pts[2 * NP], w[SR_SZ(joint_positions, W)];
  casadi_int iw[SR_SZ(joint_positions, IW)];
  const casadi_real* arg[SR_MAX(SR_SZ(joint_positions, ARG), 3)];
  casadi_real* res[SR_SZ(joint_positions, RES)];
  casadi_int i, j, m;
  *ok = 1;
  for (i = 0; i < NJ && *ok; ++i) *ok = x[1 + i] >= limits[2 * i] && x[1 + i] <= limits[2 * i + 1];
  if (!*ok) return 0;
  for (i = 0; i < SR_MAX(SR_SZ(joint_positions, ARG), 3); ++i) arg[i] = 0;
  for (i = 0; i < SR_SZ(joint_positions, RES); ++i) res[i] = 0;
  *co = cos(x[0]); *si = sin(x[0]);
  arg[0] = x; arg[1] = x + 1; arg[2] = com; res[0] = pts;
  if (SR_FN(joint_positions)(arg, res, iw, w, 0)) return 1;
  for (i = 0; i < NP; ++i) { p[i][0] = pts[i]; p[i][1] = pts[i + NP]; }
  for (m = 0; m < n_obst && *ok; ++m) {
    const double* o = obstacles + 6 * m;
    for (i = 1; i <= NJ && *ok; ++i) *ok = !seg_box(p[i], p[i + 1], o, o[2], o[3], o[4], o[5]);
    if (*ok) *ok = !box_box(p[0], *co, *si, sat_half[0], sat_half[1], o, o[2], o[3], o[4], o[5]);
  }
  for (i = 2; i <= NJ && *ok; ++i) *ok = !seg_box(p[i], p[i + 1], p[0], *co, *si, sat_half[0], sat_half[1]);
  for (i = 1; i <= NJ && *ok; ++i)
    for (j = i + 2; j <= NJ && *ok; ++j) *ok = !seg_seg(p[i], p[i + 1], p[j], p[j + 1]);
  return 0;
}

/* For each of n configurations cfg[k] = (sat_angle, q_1..q_NJ): out[k] = 1 if valid, else 0.
   limits: (lo_1, hi_1, ..., lo_NJ, hi_NJ); obstacles: n_obst rows (cx, cy, cos, sin, hx, hy),
   already inflated; sat_half: the satellite box's half extents. */
SR_EXPORT int SR_FN(valid_configurations)(
    casadi_int n, const double* cfg, const double* com, const double* limits,
    const double* obstacles, casadi_int n_obst, const double* sat_half, double* out) {
  double p[NP][2], co, si;
  casadi_int k;
  int ok;
  for (k = 0; k < n; ++k) {
    if (config_valid(cfg + k * (NJ + 1), com, limits, obstacles, n_obst, sat_half, p, &co, &si, &ok)) return 1;
    out[k] = ok ? 1.0 : 0.0;
  }
  return 0;
}

/* One configuration's validity and clearances, for certifying it after a rotation of the whole
   system about its CoM (a change of Θ alone, with the CoM fixed, is exactly that): out[0] = 1 if
   valid, else 0; and, if valid, out[1] the least distance of the links and the satellite box to
   the inflated obstacles, out[2] the least distance between the bodies that are checked against
   each other (non-adjacent links, links 2..NJ and the satellite box: a rotation keeps it),
   out[3] the largest distance from the CoM of a joint, the tip or a satellite corner (no point of
   the bodies is farther: a rotation by d moves each by at most out[3] |d|).  Infinite distances
   where there is no such pair.  The points are those the check computed (config_valid). */
SR_EXPORT int SR_FN(configuration_clearance)(const double* cfg, const double* com, const double* limits,
                                             const double* obstacles, casadi_int n_obst, const double* sat_half,
                                             double* out) {
  double p[NP][2], co, si, obst = INFINITY, self = INFINITY, radius = 0.0, v[2];
  casadi_int i, j, m;
  int ok;
  if (config_valid(cfg, com, limits, obstacles, n_obst, sat_half, p, &co, &si, &ok)) return 1;
  out[0] = ok ? 1.0 : 0.0;
  out[1] = out[2] = out[3] = NAN;
  if (!ok) return 0;
  for (m = 0; m < n_obst; ++m) {
    const double* o = obstacles + 6 * m;
    for (i = 1; i <= NJ; ++i) obst = fmin(obst, dist_seg_box(p[i], p[i + 1], o, o[2], o[3], o[4], o[5]));
    obst = fmin(obst, dist_box_box(p[0], co, si, sat_half[0], sat_half[1], o, o[2], o[3], o[4], o[5]));
  }
  for (i = 2; i <= NJ; ++i) self = fmin(self, dist_seg_box(p[i], p[i + 1], p[0], co, si, sat_half[0], sat_half[1]));
  for (i = 1; i <= NJ; ++i)
    for (j = i + 2; j <= NJ; ++j) self = fmin(self, dist_seg_seg(p[i], p[i + 1], p[j], p[j + 1]));
  for (i = 1; i < NP; ++i) radius = fmax(radius, hypot(p[i][0] - com[0], p[i][1] - com[1]));
  for (i = 0; i < 4; ++i) {
    box_corner(v, p[0], co, si, sat_half[0], sat_half[1], (int)i);
    radius = fmax(radius, hypot(v[0] - com[0], v[1] - com[1]));
  }
  out[1] = obst; out[2] = self; out[3] = radius;
  return 0;
}

/* The report's clearance: for each of n configurations given by their points (points[k], NP rows
   (x, y) of joint_positions) and satellite angle, out[k] = the least Euclidean distance of the
   links and the satellite box to the obstacles (n_obst rows as above; the report passes the real,
   uninflated ones), 0 where a body meets one, +inf without obstacles, otherwise NaN for a
   configuration with a NaN.  The figures of planner/validity/reference.py's clearance, which it is tested
   against: meeting is tested without the checks' touching band (a body 1e-13 m away is that far,
   not touching). */
SR_EXPORT void SR_FN(points_clearance)(casadi_int n, const double* sat_angle, const double* points,
                                       const double* obstacles, casadi_int n_obst, const double* sat_half,
                                       double* out) {
  casadi_int k, i, m;
  for (k = 0; k < n; ++k) {
    const double* p = points + k * 2 * NP;
    double co = cos(sat_angle[k]), si = sin(sat_angle[k]), d = INFINITY;
    int nan = isnan(sat_angle[k]);
    for (i = 0; i < 2 * NP; ++i) nan |= isnan(p[i]);
    if (nan && n_obst > 0) { out[k] = NAN; continue; }    /* without obstacles +inf, as the reference */
    for (m = 0; m < n_obst && d > 0.0; ++m) {
      const double* o = obstacles + 6 * m;
      for (i = 1; i <= NJ && d > 0.0; ++i)
        d = seg_box_within(p + 2 * i, p + 2 * (i + 1), o, o[2], o[3], o[4], o[5], 0.0)
                ? 0.0 : fmin(d, dist_seg_box(p + 2 * i, p + 2 * (i + 1), o, o[2], o[3], o[4], o[5]));
      if (d > 0.0)
        d = box_box_within(p, co, si, sat_half[0], sat_half[1], o, o[2], o[3], o[4], o[5], 0.0)
                ? 0.0 : fmin(d, dist_box_box(p, co, si, sat_half[0], sat_half[1], o, o[2], o[3], o[4], o[5]));
    }
    out[k] = d;
  }
}

/* Post-processing trial loops in one call each (docs/design.md, "Smoothing"): the shortcutting
   of a joint path with its acceptance test, and the segment checks of the corner rounding.

   The Python statements of the same loops are planner/path/smooth.py (shortcut, round_corners)
   with the acceptance tests of planner/path/postprocess.py; these make the same decisions on the
   same numbers.  Where NumPy sums (a norm, the window's length) the sums below are NumPy's
   pairwise sums in its order, so the moved points are the same to the last bit; the satellite
   angle is summed along the path as NumPy's cumsum does, and the whole-path checks subdivide
   each checked stretch at its own largest step, as planner/validity/motion.py's valid_path and
   the search kernel's edges do.  (The one function that may differ in the last bit is the tip
   angle error's wrap, atan2 here against NumPy's arctan2: a decision would depend on that only
   at an exact tie with its limit.)

   Hand-written, compiled beside each planar robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "kernels.h"
#include "numpy_sum.h"

#define NJ SR_NJ
#define NC (NJ + 1)                 /* configuration (Θ, θ) */
#include "shortcut_window.h"
#define PP_MAXSUB 32                /* most interpolations between consecutive configurations */
/* m: the clearance a certificate must keep after the rotation it allows; far above the checks'
   touching tolerance (1e-12 m) and the rounding of the rotated positions (about 1e-15 m). */
#define PP_CERT_MARGIN 1e-6

#define PP_W SR_MAX(SR_SZ(sat_angle_increment, W), SR_SZ(tip_pose, W))
#define PP_IW SR_MAX(SR_SZ(sat_angle_increment, IW), SR_SZ(tip_pose, IW))
#define PP_ARG SR_MAX(SR_MAX(SR_SZ(sat_angle_increment, ARG), SR_SZ(tip_pose, ARG)), 3)
#define PP_RES SR_MAX(SR_MAX(SR_SZ(sat_angle_increment, RES), SR_SZ(tip_pose, RES)), 1)

typedef struct {                    /* mirrored by planner/path/postprocess_kernel.py (size checked) */
  double com[2];
  const double* limits;             /* 2 NJ */
  const double* obstacles;          /* n_obst x 6, inflated */
  long long n_obst;
  double sat_half[2];
  double resolution;                /* largest coordinate step between checked configurations */
} pp_checker;

typedef struct {                    /* mirrored by planner/path/postprocess_kernel.py (size checked) */
  double goal[3];                   /* tip x, y, angle */
  double position_limit, angle_limit;
  long long keep_range;             /* the final Θ must stay in [range_lo, range_hi] */
  double range_lo, range_hi;
  long long window, sweeps, stride;
} pp_shortcut;

typedef struct {                    /* what the last check of a stretch certifies (valid_turned) */
  double joints[2 * NJ];            /* the joints of the segment's two points (of a point: the first NJ) */
  double sat, step;                 /* Θ at its start and its Θ step */
  double clear;                     /* least obstacle clearance of its configurations; -1: certifies nothing */
  double radius;                    /* largest distance of one of their body points from the CoM */
  long long m;                      /* its interpolations (0: a point) */
} pp_certificate;

/* sizeof of the structs the binding mirrors (and of the certificate, which it allocates). */
SR_EXPORT void SR_FN(postprocess_struct_sizes)(long long* sizes) {
  sizes[0] = (long long)sizeof(pp_checker);
  sizes[1] = (long long)sizeof(pp_shortcut);
  sizes[2] = (long long)sizeof(pp_certificate);
}

static int pp_valid(const pp_checker* P, const double* cfg) {
  double ok;
  if (SR_FN(valid_configurations)(1, cfg, P->com, P->limits, P->obstacles, P->n_obst, P->sat_half, &ok)) return -1;
  return ok > 0.5;
}

static void pp_config(double* cfg, double sat, const double* q) {
  int c;
  cfg[0] = sat;
  for (c = 0; c < NJ; ++c) cfg[1 + c] = q[c];
}

/* The j-th of m interpolations from (sat, q) by d = (Θ step, joint steps): (sat, q) + j / m d, as
   EdgeValidator computes them. */
static void pp_interpolate(double* cfg, double sat, const double* q, const double* d, int j, int m) {
  double f = (double)j / m;
  int c;
  cfg[0] = sat + f * d[0];
  for (c = 0; c < NJ; ++c) cfg[1 + c] = q[c] + f * d[1 + c];
}

/* The subdivision of consecutive configurations rows[a..b) (sat, q in separate arrays): the
   largest coordinate step over resolution, rounded up, within [1, PP_MAXSUB]; -1 if a step is
   NaN (EdgeValidator's NumPy max is NaN then, and it does not convert it to an integer). */
static int pp_subdivisions(const pp_checker* P, const double* sat, const double* q, long long a, long long b) {
  double largest = 0.0, m;
  long long k;
  int c;
  for (k = a; k + 1 < b; ++k) {
    double v = fabs(sat[k + 1] - sat[k]);
    largest = v > largest || v != v ? v : largest;       /* NumPy's max: NaN wins */
    for (c = 0; c < NJ; ++c) {
      v = fabs(q[(k + 1) * NJ + c] - q[k * NJ + c]);
      largest = v > largest || v != v ? v : largest;
    }
  }
  m = ceil(largest / P->resolution);
  if (m != m) return -1;
  return m < 1 ? 1 : (m > PP_MAXSUB ? PP_MAXSUB : (int)m);
}

/* The turned rest of the path in the shortcut.  An accepted move turns every later point by the
   same satellite angle d; with the CoM fixed, a change of Θ alone rotates the whole system about
   the CoM, which keeps the joint limits and the distances between the robot's own bodies and
   moves every body point by at most radius |d|.  So a stretch (a point, or a segment's m
   interpolations) whose joints are those of a stretch checked before, and whose Θ at the start
   and Θ step differ from that one's by s and t, is valid if that one was, with its bodies
   farther apart than the margin everywhere and clear of the obstacles by more than
   radius (|s| + |t|) + margin (each interpolation turned by at most |s| + |t|): the check would
   say so too.  Else its configurations are checked (the point (sat, qa) if m = 0, else
   (sat, qa) + j / m (step, qb - qa), j = 1..m, as pp_valid_path computes them) with their
   clearances, and C certifies them for the next time.  1 valid, 0 not, -1 a generated function
   failed. */
SR_EXPORT int SR_FN(valid_turned)(const pp_checker* P, pp_certificate* C, double sat, double step,
                                  const double* qa, const double* qb, long long m) {
  double cfg[NC], d[NC], out[4], clear = INFINITY, radius = 0.0;
  int c, j, same = C->clear > 0 && C->m == m && isfinite(sat) && isfinite(step);
  for (c = 0; c < NJ && same; ++c) same = qa[c] == C->joints[c] && (m == 0 || qb[c] == C->joints[NJ + c]);
  if (same && C->clear - C->radius * (fabs(sat - C->sat) + fabs(step - C->step)) > PP_CERT_MARGIN) return 1;
  C->clear = -1.0;
  d[0] = step;
  for (c = 0; c < NJ; ++c) d[1 + c] = qb[c] - qa[c];
  for (j = m ? 1 : 0; j <= m; ++j) {
    if (m) pp_interpolate(cfg, sat, qa, d, j, (int)m);
    else pp_config(cfg, sat, qa);
    if (SR_FN(configuration_clearance)(cfg, P->com, P->limits, P->obstacles, P->n_obst, P->sat_half, out))
      return -1;
    if (out[0] < 0.5) return 0;
    clear = out[2] > PP_CERT_MARGIN && clear > 0 ? fmin(clear, out[1]) : -1.0;
    radius = fmax(radius, out[3]);
  }
  for (c = 0; c < NJ; ++c) { C->joints[c] = qa[c]; C->joints[NJ + c] = qb[c]; }
  C->sat = sat; C->step = step; C->m = m; C->radius = radius; C->clear = clear;
  return 1;
}

/* A whole path rows[a..b): its first configuration, then every segment's m interpolations
   (j / m, j = 1..m) at the stretch's own subdivision m (EdgeValidator.valid_path).  With cert
   (2 K: per point, then per segment), each through valid_turned: the same answer.
   1 valid, 0 not, -1 a generated function failed, -2 a step is NaN. */
static int pp_valid_path(const pp_checker* P, const double* sat, const double* q, long long a, long long b,
                         pp_certificate* cert, long long K) {
  double cfg[NC], d[NC];
  long long k;
  int m, j, c, ok;
  pp_config(cfg, sat[a], q + a * NJ);
  ok = cert ? SR_FN(valid_turned)(P, cert + a, sat[a], 0.0, q + a * NJ, q + a * NJ, 0) : pp_valid(P, cfg);
  if (ok != 1) return ok;
  if (b - a < 2) return 1;
  if ((m = pp_subdivisions(P, sat, q, a, b)) < 0) return -2;
  for (k = a; k + 1 < b; ++k) {
    d[0] = sat[k + 1] - sat[k];
    if (cert) {
      if ((ok = SR_FN(valid_turned)(P, cert + K + k, sat[k], d[0], q + k * NJ, q + (k + 1) * NJ, m)) != 1) return ok;
      continue;
    }
    for (c = 0; c < NJ; ++c) d[1 + c] = q[(k + 1) * NJ + c] - q[k * NJ + c];
    for (j = 1; j <= m; ++j) {
      pp_interpolate(cfg, sat[k], q + k * NJ, d, j, m);
      if ((ok = pp_valid(P, cfg)) != 1) return ok;
    }
  }
  return 1;
}

/* Final tip errors at (sat, q) against the goal: position, |wrapped angle|. */
static int pp_tip_errors(const pp_checker* P, const pp_shortcut* S, double sat, const double* q, double* pos,
                         double* ang) {
  casadi_real w[PP_W > 0 ? PP_W : 1], tip[3];
  casadi_int iw[PP_IW > 0 ? PP_IW : 1];
  const casadi_real* arg[PP_ARG];
  casadi_real* res[PP_RES];
  double d;
  int i;
  for (i = 0; i < PP_ARG; ++i) arg[i] = 0;
  for (i = 0; i < PP_RES; ++i) res[i] = 0;
  arg[0] = &sat; arg[1] = q; arg[2] = P->com; res[0] = tip;
  if (SR_FN(tip_pose)(arg, res, iw, w, 0)) return 1;
  *pos = hypot(tip[0] - S->goal[0], tip[1] - S->goal[1]);
  d = tip[2] - S->goal[2];
  *ang = fabs(atan2(sin(d), cos(d)));
  return 0;
}

static int pp_increments(const double* q, long long a, long long count, double* inc) {
  casadi_real w[PP_W > 0 ? PP_W : 1];
  casadi_int iw[PP_IW > 0 ? PP_IW : 1];
  const casadi_real* arg[PP_ARG];
  casadi_real* res[PP_RES];
  long long k;
  int i;
  for (i = 0; i < PP_ARG; ++i) arg[i] = 0;
  for (i = 0; i < PP_RES; ++i) res[i] = 0;
  for (k = 0; k < count; ++k) {
    arg[0] = q + (a + k) * NJ; arg[1] = q + (a + k + 1) * NJ; res[0] = inc + k;
    if (SR_FN(sat_angle_increment)(arg, res, iw, w, 0)) return 1;
  }
  return 0;
}

/* Shortcutting (planner/path/smooth.py's shortcut with postprocess.py's acceptance test), all
   sweeps in one call.  q (K x NJ) and sat (K, Θ integrated along q) are updated in place; cand
   (K x NJ) and sat_new (K) are scratch; inc_cache holds one window's increments per window start
   ((K / stride + 1) x window) and stamps (K + K / stride + 1 entries) the trial at which each
   point last moved and each cached window was computed; cert (2 K) the certificates of the
   turned rest's points and segments (valid_turned).  counts: accepted moves, trials, windows
   whose increments were reused.  Returns 0, 1 if a generated function failed, 2 if a step of the
   path is NaN (the Python statement raises then). */
SR_EXPORT int SR_FN(shortcut)(const pp_checker* P, const pp_shortcut* S, long long K, double* q, double* sat,
                              double* cand, double* sat_new, double* inc_cache, long long* stamps,
                              pp_certificate* cert, long long* counts) {
  long long z = S->window, stride = S->stride > 1 ? S->stride : 1, sweep, i, k, trial = 0;
  long long* moved_at = stamps;             /* K: trial of each point's last move (0: never) */
  long long* cached_at = stamps + K;        /* per window start: trial of its cached increments */
  counts[0] = counts[1] = counts[2] = 0;
  if (z < 2 || K <= z) return 0;
  for (k = 0; k < K; ++k) moved_at[k] = 0;
  for (k = 0; k <= K / stride; ++k) cached_at[k] = -1;
  for (k = 0; k < 2 * K; ++k) cert[k].clear = -1.0;              /* nothing certified yet */
  memcpy(cand, q, (size_t)(K * NJ) * sizeof(double));
  for (sweep = 0; sweep < S->sweeps; ++sweep) {
    long long changed = 0;
    for (i = 0; i + z < K; i += stride) {
      long long j = i + z, slot = i / stride, last_move = 0;
      double acc, delta, last, pos, ang, *inc = inc_cache + slot * z;
      int ok;
      /* The window's chord (sat_new[i..j) serves as scratch for the lengths). */
      if (!sw_chord(q, cand, i, z, sat_new + i)) continue;
      ++trial;
      counts[1]++;
      /* Satellite angles of the candidate: the window's increments (reused if none of its points
         moved since they were computed: the same function of the same numbers), the rest turned. */
      for (k = i; k <= j; ++k) if (moved_at[k] > last_move) last_move = moved_at[k];
      if (cached_at[slot] >= 0 && cached_at[slot] > last_move) {
        counts[2]++;
      } else {
        if (pp_increments(cand, i, z, inc)) return 1;
        cached_at[slot] = trial;
      }
      acc = 0.0;
      for (k = 0; k < z; ++k) { acc += inc[k]; sat_new[i + 1 + k] = sat[i] + acc; }
      delta = sat_new[j] - sat[j];
      last = j == K - 1 ? sat_new[j] : sat[K - 1] + delta;      /* the final Θ */
      if (pp_tip_errors(P, S, last, cand + (K - 1) * NJ, &pos, &ang)) return 1;
      ok = !(pos > S->position_limit || ang > S->angle_limit);
      if (ok && S->keep_range) ok = S->range_lo <= last && last <= S->range_hi;
      if (ok) {
        /* The moved window first (where most moves fail), then the turned rest of the path. */
        for (k = 0; k <= i; ++k) sat_new[k] = sat[k];
        for (k = j + 1; k < K; ++k) sat_new[k] = sat[k] + delta;
        ok = pp_valid_path(P, sat_new, cand, i, j + 1, 0, K);
        if (ok == 1 && K - j > 1) ok = pp_valid_path(P, sat_new, cand, j, K, cert, K);
        if (ok < 0) return ok == -2 ? 2 : 1;
      }
      sw_settle(q, cand, i, z, ok);
      if (ok) {
        memcpy(sat + i + 1, sat_new + i + 1, (size_t)(K - i - 1) * sizeof(double));
        for (k = i + 1; k < j; ++k) moved_at[k] = trial;
        ++changed;
      }
    }
    counts[0] += changed;
    if (!changed) break;
  }
  return 0;
}

/* Θ along the piecewise-linear path q (K x NJ) from sat0, as planner.kinematics.satellite_angles
   sums it (NumPy's cumsum, then sat0 added).  seen (K x 2 NJ) holds the joints of each segment's
   last increment in inc: a segment whose joints equal those (==) keeps it (the same function of
   the same numbers); NaN joints (never equal) mark none. */
static int pp_satellite_angles(double sat0, long long K, const double* q, double* inc, double* seen,
                               double* sat) {
  double acc = 0.0;
  long long k;
  int c, same;
  for (k = 0; k + 1 < K; ++k) {
    double* joints = seen + k * 2 * NJ;
    for (c = 0, same = 1; c < 2 * NJ && same; ++c) same = q[k * NJ + c] == joints[c];
    if (same) continue;
    if (pp_increments(q, k, 1, inc + k)) return 1;
    memcpy(joints, q + k * NJ, 2 * NJ * sizeof(double));
  }
  sat[0] = sat0 + 0.0;
  for (k = 1; k < K; ++k) { acc += inc[k - 1]; sat[k] = sat0 + acc; }
  return 0;
}

/* Every segment of the path (Θ integrated from sat0) at one subdivision m for all of them (the
   largest coordinate step of the whole path): ok[k] = 1 if segment k's m interpolations j / m,
   j = 1..m, are valid (its first point is not checked), as EdgeValidator checks a batch of edges.
   Returns the number of failing segments, -1 if a generated function failed, -2 if a step is NaN. */
static long long pp_segments(const pp_checker* P, double sat0, long long K, const double* q, double* inc,
                             double* seen, double* sat, unsigned char* ok) {
  double cfg[NC], d[NC];
  long long k, bad = 0;
  int m, j, c, v;
  if (pp_satellite_angles(sat0, K, q, inc, seen, sat)) return -1;
  if ((m = pp_subdivisions(P, sat, q, 0, K)) < 0) return -2;
  for (k = 0; k + 1 < K; ++k) {
    d[0] = sat[k + 1] - sat[k];
    for (c = 0; c < NJ; ++c) d[1 + c] = q[(k + 1) * NJ + c] - q[k * NJ + c];
    ok[k] = 1;
    for (j = 1; j <= m && ok[k]; ++j) {
      pp_interpolate(cfg, sat[k], q + k * NJ, d, j, m);
      if ((v = pp_valid(P, cfg)) < 0) return -1;
      ok[k] = (unsigned char)v;
    }
    bad += !ok[k];
  }
  return bad;
}

/* The sweeps of the corner rounding (planner/path/smooth.py's corner_sweeps with postprocess.py's
   segment check at the checker P): red-black Laplacian steps across the path, moved points next
   to failing segments put back (up to 8 times), a half-sweep kept only if every segment passes.
   A sweep that keeps neither half leaves q as it found it, and the next would repeat it to the
   last bit (every step is a function of q): the sweeps end there.  q (K x NJ) is updated in
   place; trial (K x NJ), inc (K), seen (K x 2 NJ, pp_satellite_angles), sat (K) and ok (K) are
   scratch.  Returns 0, 1 if a generated function failed, 2 if a step of the path is NaN. */
SR_EXPORT int SR_FN(corner_sweeps)(const pp_checker* P, double sat0, long long K, double* q, long long sweeps,
                                   double rate, double* trial, double* inc, double* seen, double* sat,
                                   unsigned char* ok) {
  long long sweep, p, bad, k;
  int first, attempt, c, kept = 1;
  size_t bytes = (size_t)(K * NJ) * sizeof(double);
  if (sweeps <= 0 || K <= 2) return 0;
  for (k = 0; k < K * 2 * NJ; ++k) seen[k] = NAN;
  for (sweep = 0; sweep < sweeps && kept; ++sweep)
    for (first = 1, kept = 0; first <= 2; ++first) {
      memcpy(trial, q, bytes);
      for (p = first; p < K - 1; p += 2) {
        const double *a = q + (p - 1) * NJ, *b = q + p * NJ, *e = q + (p + 1) * NJ;
        double step[NJ], tangent[NJ], prod[NJ], sq[NJ], along;
        for (c = 0; c < NJ; ++c) {
          step[c] = rate * (a[c] - 2 * b[c] + e[c]);
          tangent[c] = e[c] - a[c];
          prod[c] = step[c] * tangent[c];
          sq[c] = tangent[c] * tangent[c];
        }
        along = pp_sum(prod, NJ, 1) / fmax(pp_sum(sq, NJ, 1), 1e-300);
        for (c = 0; c < NJ; ++c) trial[p * NJ + c] = b[c] + step[c] - along * tangent[c];
      }
      for (attempt = 0; attempt < 8; ++attempt) {
        long long back = 0;
        if ((bad = pp_segments(P, sat0, K, trial, inc, seen, sat, ok)) < 0) return bad == -2 ? 2 : 1;
        if (!bad) break;
        /* Segment k joins points k and k+1: put back the moved ones among them. */
        for (p = first; p < K - 1; p += 2)
          if (!ok[p - 1] || !ok[p]) { memcpy(trial + p * NJ, q + p * NJ, NJ * sizeof(double)); ++back; }
        if (!back) break;
      }
      if (attempt == 8 && (bad = pp_segments(P, sat0, K, trial, inc, seen, sat, ok)) < 0) return bad == -2 ? 2 : 1;
      if (!bad) { memcpy(q, trial, bytes); kept = 1; }
    }
  return 0;
}

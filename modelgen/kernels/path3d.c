/* Spatial path operations in compiled calls: the dense check of a path (the search's edges,
   docs/design.md 11.3) and the shortcutting of a joint path, all sweeps in one call (11.4).  Their Python
   statements are SpatialContext.valid_path and planner/path/smooth.py's shortcut with the
   acceptance test of planner/spatial/smooth.py (shortcut_reference), the references they are
   tested against; these make the same decisions on the same numbers:
   - quaternion products, normalisations and the attitude prefix scan are
     planner/spatial/quaternion.py's, operation for operation, and every sum (a norm, a window's
     length, a dot product) is NumPy's pairwise sum in its order (numpy_sum.h), so the moved
     points and the attitudes are the same to the last bit;
   - a path is checked as SpatialContext.valid_path checks it: its first configuration, then
     m interpolations j / m (j = 1..m) of each segment, m the path's largest joint step or
     attitude angle over the resolution, rounded up, within [1, 64]; the rest of the path a move
     turns skips the segments checked before that have turned by less than they allow, which
     cannot change a verdict (s3_valid_turned);
   - the angles (geodesic, 2 atan2(|v|, |w|)) are computed with libm's atan2, NumPy's arctan2 may
     use its own vector routines: a decision could depend on that only at an exact tie of an
     angle with its limit or of a step count with an integer; so could one on the tip's position
     error, a norm NumPy takes by BLAS's dot product (fused multiply-adds on some CPUs).

   Hand-written, compiled beside each spatial robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ). */
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "kernels.h"
#include "numpy_sum.h"

#define NJ SR_NJ
#define NC (4 + NJ)                 /* configuration (ε, q) */
#include "shortcut_window.h"
#include "quaternion.h"
#define S3_MAXSUB 64                /* most interpolations of a segment (SpatialContext._steps) */

#define S3_W SR_MAX(SR_SZ(attitude_increment, W), SR_SZ(tip_pose, W))
#define S3_IW SR_MAX(SR_SZ(attitude_increment, IW), SR_SZ(tip_pose, IW))
#define S3_ARG SR_MAX(SR_MAX(SR_SZ(attitude_increment, ARG), SR_SZ(tip_pose, ARG)), 3)
#define S3_RES SR_MAX(SR_MAX(SR_SZ(attitude_increment, RES), SR_SZ(tip_pose, RES)), 1)

typedef struct {                    /* mirrored by planner/spatial/path_kernel.py (size checked) */
  const double* com;                /* 3: the system CoM */
  const double* limits;             /* the arguments of valid_spatial (collision3d.c) */
  const double* radius;
  const double* boxes;
  long long n_box;
  const double* spheres;
  long long n_sph;
  const double* sat_boxes;
  long long n_sat;
  const long long* pairs;
  long long n_pairs;
  double margin;
  double resolution;                /* rad: the largest joint step or attitude angle between checks */
} s3_checker;

typedef struct {                    /* mirrored by planner/spatial/path_kernel.py (size checked) */
  double goal_position[3], goal_quat[4], e0[4];
  double position_limit, angle_limit, tilt_limit;
  long long window, sweeps, stride;
} s3_shortcut;

/* The turned rest's segments checked before (s3_valid_turned). */
typedef struct {                    /* mirrored by planner/spatial/path_kernel.py (size checked) */
  long long* m;                     /* K: the subdivision segment k was checked at, 0 if none is kept */
  double* allowance;                /* K: the least turn its configurations allow (rad) */
  double* joints;                   /* K x 2 x NJ: its ends' joints then */
  double* attitudes;                /* K x (S3_MAXSUB + 1) x 4: its configurations' attitudes then */
  long long skipped, kept;          /* segments not checked again; segments checked and kept */
} s3_turns;

/* The structs' sizes, then the attitudes s3_turns keeps per segment. */
SR_EXPORT void SR_FN(path3d_struct_sizes)(long long* sizes) {
  sizes[0] = (long long)sizeof(s3_checker);
  sizes[1] = (long long)sizeof(s3_shortcut);
  sizes[2] = (long long)sizeof(s3_turns);
  sizes[3] = S3_MAXSUB + 1;
}

/* v / np.linalg.norm(v) of a quaternion, in place. */
static void s3_normalise(double* v) {
  double sq[4], n;
  int k;
  for (k = 0; k < 4; ++k) sq[k] = v[k] * v[k];
  n = sqrt(pp_sum(sq, 4, 1));
  for (k = 0; k < 4; ++k) v[k] = v[k] / n;
}

/* quat_angle: the geodesic angle between attitudes a and b. */
static double s3_angle(const double* a, const double* b) {
  double conj[4] = {a[0], -a[1], -a[2], -a[3]}, rel[4], sq[3];
  int k;
  q_mul(conj, b, rel);
  for (k = 0; k < 3; ++k) sq[k] = rel[1 + k] * rel[1 + k];
  return 2.0 * atan2(sqrt(pp_sum(sq, 3, 1)), fabs(rel[0]));
}

static int s3_valid(const s3_checker* C, const double* cfg) {
  double ok;
  if (SR_FN(valid_spatial)(1, cfg, C->com, C->limits, C->radius, C->boxes, C->n_box, C->spheres, C->n_sph,
                           C->sat_boxes, C->n_sat, C->pairs, C->n_pairs, C->margin, &ok)) return -1;
  return ok > 0.5;
}

/* The subdivision m of the stretch of rows a..b-1 (row k's attitude at e + k es, its joints at
   q + k qs): its largest joint step or attitude angle over the resolution, rounded up, within
   [1, S3_MAXSUB]; 0 for fewer than two rows.  0, or -2 if a step is NaN: SpatialContext.dense
   computes the subdivision before anything is checked, and NumPy does not convert a NaN one to
   an integer. */
static int s3_subdivision(const s3_checker* C, const double* e, long long es, const double* q, long long qs,
                          long long a, long long b, int* m) {
  double largest = 0.0, m_real;
  long long k;
  int c;
  *m = 0;
  for (k = a; k + 1 < b; ++k) {
    double step = s3_angle(e + k * es, e + (k + 1) * es), joint = 0.0;
    for (c = 0; c < NJ; ++c) {
      double v = fabs(q[(k + 1) * qs + c] - q[k * qs + c]);
      joint = v > joint || v != v ? v : joint;               /* NumPy's max: NaN wins */
    }
    step = joint > step || joint != joint ? joint : step;    /* np.maximum */
    largest = step > largest || step != step ? step : largest;
  }
  if (b - a >= 2) {
    m_real = ceil(largest / C->resolution);
    if (m_real != m_real) return -2;
    *m = m_real < 1 ? 1 : (m_real > S3_MAXSUB ? S3_MAXSUB : (int)m_real);
  }
  return 0;
}

/* A segment's configurations as the dense check makes them: row 0 its start (ea, qa) as it is,
   rows j = 1..m its interpolations at j / m (slerp_steps for the attitude: normalised linear
   interpolation, e1's sign flipped onto ea's hemisphere). */
static void s3_segment_configs(const double* ea, const double* e1, const double* qa, const double* qb, int m,
                               double* cfgs) {
  double eb[4], prod[4];
  int c, j;
  memcpy(cfgs, ea, 4 * sizeof(double));
  memcpy(cfgs + 4, qa, NJ * sizeof(double));
  for (c = 0; c < 4; ++c) prod[c] = ea[c] * e1[c];
  for (c = 0; c < 4; ++c) eb[c] = pp_sum(prod, 4, 1) < 0 ? -e1[c] : e1[c];
  for (j = 1; j <= m; ++j) {
    double t = (double)j / m, *cfg = cfgs + j * NC;
    for (c = 0; c < 4; ++c) cfg[c] = ea[c] + t * (eb[c] - ea[c]);
    s3_normalise(cfg);
    for (c = 0; c < NJ; ++c) cfg[4 + c] = qa[c] + t * (qb[c] - qa[c]);
  }
}

/* The stretch of rows a..b-1 of the path, as SpatialContext.valid_path (row k's attitude at
   e + k es, its joints at q + k qs: separate arrays, or the two parts of configuration rows):
   its first configuration (unless first is 0), then each segment's interpolations at the
   stretch's subdivision.  1 valid, 0 not, -1 a generated function failed, -2 a step is NaN. */
static int s3_valid_path(const s3_checker* C, const double* e, long long es, const double* q, long long qs,
                         long long a, long long b, int first) {
  double cfgs[(S3_MAXSUB + 1) * NC];
  long long k;
  int m, j, ok;
  if ((ok = s3_subdivision(C, e, es, q, qs, a, b, &m))) return ok;
  if (first) {
    memcpy(cfgs, e + a * es, 4 * sizeof(double));
    memcpy(cfgs + 4, q + a * qs, NJ * sizeof(double));
    if ((ok = s3_valid(C, cfgs)) != 1) return ok;
  }
  for (k = a; k + 1 < b; ++k) {
    s3_segment_configs(e + k * es, e + (k + 1) * es, q + k * qs, q + (k + 1) * qs, m, cfgs);
    for (j = 1; j <= m; ++j)
      if ((ok = s3_valid(C, cfgs + j * NC)) != 1) return ok;
  }
  return 1;
}

/* ---- The turned rest: segments checked once (the planar shortcut's certificates, postprocess.c's
   valid_turned, in 3-D) ----
   A move turns the rest of the path about the system CoM (collision3d.c, turn_allowance_spatial).
   A segment of the rest found valid at subdivision m keeps its ends' joints, its configurations'
   attitudes and the least turn they allow.  Checked again at the same m with the same joints (bit
   for bit: a move elsewhere leaves them), each configuration is the one kept, turned about the CoM
   by the rotation between its attitude now and then; if no such angle exceeds the allowance,
   every test keeps its verdict and the segment is skipped.
   The configurations checked are the others, in the same order, so the first invalid one, and
   the answer, are those of s3_valid_path (a segment checked again also has its start checked as
   it is before it is kept, which decides nothing; a generated function failing inside a skipped
   segment, which they do not, would go unnoticed). */

/* The angle of the rotation between unit quaternions s and c (4 asin(|s - c| / 2), c on s's
   hemisphere: exact at any angle, and accurate for small ones), rounded up. */
static double s3_turn_angle(const double* s, const double* c) {
  double dot = 0.0, d2 = 0.0, sign;
  int k;
  for (k = 0; k < 4; ++k) dot += s[k] * c[k];
  sign = dot < 0.0 ? -1.0 : 1.0;
  for (k = 0; k < 4; ++k) { double d = s[k] - sign * c[k]; d2 += d * d; }
  return 4.0 * asin(fmin(1.0, 0.5 * sqrt(d2))) + 1e-12;
}

/* Is segment k, at subdivision m with configurations cfgs between joints qa and qb, one kept whose
   configurations have all turned by less than they allow? */
static int s3_turn_within(const s3_turns* T, long long k, int m, const double* qa, const double* qb,
                          const double* cfgs) {
  const double *kept = T->attitudes + k * (S3_MAXSUB + 1) * 4, *joints = T->joints + k * 2 * NJ;
  int j;
  if (T->m[k] != m || memcmp(joints, qa, NJ * sizeof(double)) || memcmp(joints + NJ, qb, NJ * sizeof(double)))
    return 0;
  for (j = 0; j <= m; ++j)
    if (!(s3_turn_angle(cfgs + j * NC, kept + j * 4) <= T->allowance[k])) return 0;
  return 1;
}

/* Keep segment k's configurations cfgs (all valid) at subdivision m between joints qa and qb, with
   what they allow; none is kept if a generated function failed or they allow no turn. */
static void s3_keep(const s3_checker* C, s3_turns* T, long long k, int m, const double* qa, const double* qb,
                    const double* cfgs) {
  double allow[S3_MAXSUB + 1], least = INFINITY;
  int j;
  T->m[k] = 0;
  if (SR_FN(turn_allowance_spatial)(m + 1, cfgs, C->com, C->radius, C->boxes, C->n_box, C->spheres, C->n_sph,
                                    C->sat_boxes, C->n_sat, C->pairs, C->n_pairs, C->margin, allow)) return;
  for (j = 0; j <= m; ++j) least = allow[j] < least ? allow[j] : least;
  if (!(least > 0.0)) return;
  for (j = 0; j <= m; ++j) memcpy(T->attitudes + (k * (S3_MAXSUB + 1) + j) * 4, cfgs + j * NC, 4 * sizeof(double));
  memcpy(T->joints + k * 2 * NJ, qa, NJ * sizeof(double));
  memcpy(T->joints + k * 2 * NJ + NJ, qb, NJ * sizeof(double));
  T->allowance[k] = least;
  T->m[k] = m;
  T->kept++;
}

/* s3_valid_path(C, e, 4, q, NJ, a, b, 1) of a turned rest (b - a >= 2), its segments checked
   before skipped while they have turned by less than they allow, the others kept. */
static int s3_valid_turned(const s3_checker* C, s3_turns* T, const double* e, const double* q, long long a,
                           long long b) {
  double cfgs[(S3_MAXSUB + 1) * NC];
  long long k;
  int m, j, ok;
  if ((ok = s3_subdivision(C, e, 4, q, NJ, a, b, &m))) return ok;
  for (k = a; k + 1 < b; ++k) {
    const double *qa = q + k * NJ, *qb = q + (k + 1) * NJ;
    s3_segment_configs(e + k * 4, e + (k + 1) * 4, qa, qb, m, cfgs);
    if (s3_turn_within(T, k, m, qa, qb, cfgs)) {
      T->skipped++;
      continue;
    }
    for (j = k == a ? 0 : 1; j <= m; ++j)      /* the rest's first configuration, then the segments' */
      if ((ok = s3_valid(C, cfgs + j * NC)) != 1) return ok;
    /* A segment's start past the first was checked as the previous one's end, interpolated:
       kept only once checked as it is. */
    if (k == a || s3_valid(C, cfgs) == 1) s3_keep(C, T, k, m, qa, qb, cfgs);
  }
  return 1;
}

/* The path of K configurations (ε, q) (rows of 4 + NJ) as SpatialContext.valid_path checks it, or
   without its first configuration if skip_first (the search's edge check: SpatialContext.dense's
   rows after the first, a tree's node).  1 valid, 0 not, -1 a generated function failed, -2 a
   step is NaN. */
SR_EXPORT int SR_FN(valid_path_spatial)(const s3_checker* C, long long K, const double* configs, long long skip_first) {
  if (K < 1) return 1;
  return s3_valid_path(C, configs, NC, configs + 4, NC, 0, K, !skip_first);
}

/* The tip's errors at (ε, q) against the goal, as SpatialContext.tip_errors: position, angle, and
   the satellite's tilt from the start attitude. */
static int s3_tip_errors(const s3_checker* C, const s3_shortcut* S, const double* e, const double* q,
                         double* pos, double* ang, double* tilt) {
  casadi_real w[S3_W], tip[7];
  casadi_int iw[S3_IW];
  const casadi_real* arg[S3_ARG];
  casadi_real* res[S3_RES];
  double sq[3];
  int k;
  for (k = 0; k < S3_ARG; ++k) arg[k] = 0;
  for (k = 0; k < S3_RES; ++k) res[k] = 0;
  arg[0] = e; arg[1] = q; arg[2] = C->com; res[0] = tip;
  if (SR_FN(tip_pose)(arg, res, iw, w, 0)) return 1;
  for (k = 0; k < 3; ++k) { double d = tip[k] - S->goal_position[k]; sq[k] = d * d; }
  *pos = sqrt(pp_sum(sq, 3, 1));
  *ang = s3_angle(tip + 3, S->goal_quat);
  *tilt = s3_angle(e, S->e0);
  return 0;
}

/* quat_cumprod(start, inc (count x 4)) into out (count + 1 rows): the Hillis-Steele prefix scan of
   the increments (in place in inc), each row of start ⊗ (1, scan) normalised. */
static void s3_cumprod(const double* start, double* inc, long long count, double* out) {
  static const double one[4] = {1.0, 0.0, 0.0, 0.0};
  long long d, k;
  for (d = 1; d < count; d *= 2)
    for (k = count - 1; k >= d; --k) {          /* downwards: inc[k - d] is still the last step's */
      double p[4];
      q_mul(inc + (k - d) * 4, inc + k * 4, p);
      memcpy(inc + k * 4, p, sizeof p);
    }
  q_mul(start, one, out);
  s3_normalise(out);
  for (k = 0; k < count; ++k) {
    q_mul(start, inc + k * 4, out + (k + 1) * 4);
    s3_normalise(out + (k + 1) * 4);
  }
}

/* The acceptance test of a move of rows i+1..j-1 of cand (planner/spatial/smooth.py): the
   window's attitudes integrated from e[i], every later one turned by the same rotation on the
   left, the final tip errors and tilt within their limits, then the moved stretch i..j and the
   turned rest j..K-1 valid.  e_new (K x 4) receives the candidate's attitudes; inc (window x 4) is
   scratch.  1 accepted, 0 not, -1 a generated function failed, -2 a step was NaN. */
static int s3_acceptable(const s3_checker* C, const s3_shortcut* S, s3_turns* T, long long K, const double* cand,
                         const double* e, double* e_new, double* inc, long long i, long long j) {
  casadi_real w[S3_W];
  casadi_int iw[S3_IW];
  const casadi_real* arg[S3_ARG];
  casadi_real* res[S3_RES];
  double turn[4], conj[4], pos, ang, tilt;
  long long k;
  int ok;
  for (k = 0; k < S3_ARG; ++k) arg[k] = 0;
  for (k = 0; k < S3_RES; ++k) res[k] = 0;
  for (k = i; k < j; ++k) {
    arg[0] = cand + k * NJ; arg[1] = cand + (k + 1) * NJ; res[0] = inc + (k - i) * 4;
    if (SR_FN(attitude_increment)(arg, res, iw, w, 0)) return -1;
  }
  memcpy(e_new, e, (size_t)(i * 4) * sizeof(double));
  s3_cumprod(e + i * 4, inc, j - i, e_new + i * 4);
  conj[0] = e[j * 4]; conj[1] = -e[j * 4 + 1]; conj[2] = -e[j * 4 + 2]; conj[3] = -e[j * 4 + 3];
  q_mul(e_new + j * 4, conj, turn);
  for (k = j + 1; k < K; ++k) {
    q_mul(turn, e + k * 4, e_new + k * 4);
    s3_normalise(e_new + k * 4);                /* no drift over many moves */
  }
  if (s3_tip_errors(C, S, e_new + (K - 1) * 4, cand + (K - 1) * NJ, &pos, &ang, &tilt)) return -1;
  if (pos > S->position_limit || ang > S->angle_limit || tilt > S->tilt_limit) return 0;
  ok = s3_valid_path(C, e_new, 4, cand, NJ, i, j + 1, 1);
  if (ok == 1 && K - j > 1) ok = s3_valid_turned(C, T, e_new, cand, j, K);
  return ok;
}

/* All sweeps of the shortcutting (planner/path/smooth.py's shortcut): the points strictly inside
   each window i..i+window (i advancing by stride) moved onto the chord at their arc-length
   fractions, kept if the acceptance test passes; until a sweep moves nothing.  q (K x NJ) and its
   attitudes e (K x 4) are updated in place; cand (K x NJ), e_new (K x 4), inc (window x 4) and
   lengths (window) are scratch, and so is T (its m zeroed: no segment kept), which counts the
   turned rest's segments skipped and kept.  counts: accepted moves, trials.  Returns 0, 1 if a
   generated function failed, 2 if a step was NaN. */
SR_EXPORT int SR_FN(shortcut_spatial)(const s3_checker* C, const s3_shortcut* S, s3_turns* T, long long K,
                                      double* q, double* e, double* cand, double* e_new, double* inc, double* len,
                                      long long* counts) {
  long long z = S->window, stride = S->stride > 1 ? S->stride : 1, sweep, i;
  counts[0] = counts[1] = 0;
  if (z < 2 || K <= z) return 0;
  memcpy(cand, q, (size_t)(K * NJ) * sizeof(double));
  for (sweep = 0; sweep < S->sweeps; ++sweep) {
    long long changed = 0;
    for (i = 0; i + z < K; i += stride) {
      int ok;
      if (!sw_chord(q, cand, i, z, len)) continue;
      counts[1]++;
      ok = s3_acceptable(C, S, T, K, cand, e, e_new, inc, i, i + z);
      if (ok < 0) return ok == -2 ? 2 : 1;
      sw_settle(q, cand, i, z, ok);
      if (ok) {
        memcpy(e, e_new, (size_t)(K * 4) * sizeof(double));
        ++changed;
      }
    }
    counts[0] += changed;
    if (!changed) break;
  }
  return 0;
}

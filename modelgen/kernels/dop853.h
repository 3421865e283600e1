/* Hairer's DOP853 with the step-size control, the initial step and the dense output of SciPy's
   solve_ivp(method="DOP853") (scipy/integrate/_ivp/dop853_coefficients.py and dop853.py), shared
   by the verifications of planar (verify.c) and spatial robots (verify3d.c), each one call.  The
   includer defines NQ (the coordinates' size), NY (the state's) and NM (3 NJ: q, dq, ddq of the
   reference motion), then vf_rhs(m, t, y, f), the right-hand side, after including this: its
   dynamics part is vf_dynamics.  It exports SR_FN(simulate_full).

   The reference motion is a piecewise cubic given by its coefficients (the timing's clamped
   spline: q, dq and ddq per piece).  One difference from SciPy, on request (knot_stops): no step
   crosses a knot of the spline.  The torque's derivative jumps there (the spline's third
   derivative does), which an order-8 method sees as a large local error: SciPy's steps across
   knots are mostly rejected (planar Scenario A: 1,500 of 2,700 steps), and the deviations it
   reports are its own global error, about 1e-6.  Steps that end at the knots meet a smooth
   right-hand side: about one step per piece, none rejected, and a global error near 1e-10.
   Without knot_stops the steps are SciPy's own. */
#ifndef SR_DOP853_H
#define SR_DOP853_H

#include <math.h>
#include <string.h>

#define N_STAGES 12
#define N_EXTENDED 16

static const double DP_C[16] = {0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778};
static const double DP_A[16][16] = {
  {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
  {2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0, 0.0, 0.0, 0.0, 0.0},
  {0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259, 0.0, 0.0, 0.0, 0.0},
  {0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0, 0.0},
  {0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0, 0.0},
  {-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987, 0.0}};
/* The solution's weights are row N_STAGES of DP_A. */
static const double DP_E3[13] = {-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0};
static const double DP_E5[13] = {0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0};
static const double DP_D[4][16] = {
  {-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894},
  {10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408},
  {19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279},
  {-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564}};

#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define ERROR_EXPONENT (-1.0 / 8.0)

typedef struct {
  long long pieces;
  const double* breaks;             /* pieces + 1 */
  const double* coeffs;             /* 4 x pieces x NM, highest power first (scipy's PPoly.c) */
  long long nfev;
  int failed;                       /* a generated function returned an error */
} vf_motion;

/* The piece of t (the first or last piece beyond the ends), as scipy's PPoly finds it. */
static long long vf_piece(const vf_motion* m, double t) {
  long long lo = 0, hi = m->pieces;   /* breaks[lo] <= t < breaks[hi] */
  if (!(t >= m->breaks[0])) return 0;
  if (t >= m->breaks[m->pieces]) return m->pieces - 1;
  while (hi - lo > 1) {
    long long mid = lo + (hi - lo) / 2;
    if (t >= m->breaks[mid]) lo = mid; else hi = mid;
  }
  return lo;
}

static void vf_rhs(vf_motion* m, double t, const double* y, double* f);

/* (q, dq, ddq) of the reference motion at t, as scipy's PPoly evaluates it. */
static void vf_motion_at(const vf_motion* m, double t, double* motion) {
  long long k = vf_piece(m, t), stride = m->pieces * NM, j;
  double s = t - m->breaks[k];
  for (j = 0; j < NM; ++j) {
    const double* c = m->coeffs + k * NM + j;
    motion[j] = ((c[0] * s + c[stride]) * s + c[2 * stride]) * s + c[3 * stride];
  }
}

/* Work arrays large enough for both generated functions a right-hand side calls. */
#define VF_W SR_MAX(SR_SZ(inverse_dynamics, W), SR_SZ(full_forward_dynamics, W))
#define VF_IW SR_MAX(SR_SZ(inverse_dynamics, IW), SR_SZ(full_forward_dynamics, IW))
#define VF_ARG SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, ARG), SR_SZ(full_forward_dynamics, ARG)), 4)
#define VF_RES SR_MAX(SR_MAX(SR_SZ(inverse_dynamics, RES), SR_SZ(full_forward_dynamics, RES)), 1)

/* ddQ = full_forward_dynamics(y's Q, y's dQ, u(t), no field) into f[NQ..], u = the reduced model's
   inverse dynamics along the reference motion at t; the right-hand sides' common part (the
   includer defines NQ, the coordinates' size).  A generated function's failure sets m->failed. */
static void vf_dynamics(vf_motion* m, double t, const double* y, double* f) {
  double motion[NM], u[NJ], zero[3] = {0.0, 0.0, 0.0};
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
  m->nfev++;
}

static double vf_rms(const double* x) {
  double s = 0.0;
  int i;
  for (i = 0; i < NY; ++i) s += x[i] * x[i];
  return sqrt(s) / sqrt((double)NY);
}

/* SciPy's select_initial_step (Hairer, Nørsett, Wanner, Sec. II.4), error estimator order 7. */
static double vf_initial_step(vf_motion* m, double t0, const double* y0, const double* f0, double span,
                              double rtol, double atol) {
  double scale[NY], x[NY], y1[NY], f1[NY], d0, d1, d2, h0, h1;
  int i;
  if (span == 0.0) return 0.0;
  for (i = 0; i < NY; ++i) scale[i] = atol + fabs(y0[i]) * rtol;
  for (i = 0; i < NY; ++i) x[i] = y0[i] / scale[i];
  d0 = vf_rms(x);
  for (i = 0; i < NY; ++i) x[i] = f0[i] / scale[i];
  d1 = vf_rms(x);
  h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  h0 = fmin(h0, span);
  for (i = 0; i < NY; ++i) y1[i] = y0[i] + h0 * f0[i];
  vf_rhs(m, t0 + h0, y1, f1);
  for (i = 0; i < NY; ++i) x[i] = (f1[i] - f0[i]) / scale[i];
  d2 = vf_rms(x) / h0;
  h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), 1.0 / 8.0);
  return fmin(fmin(100 * h0, h1), span);
}

/* Stages 1..last of a step of size h from (t, y); K[0] holds f(t, y). */
static void vf_stages(vf_motion* m, double t, const double* y, double h, double K[N_EXTENDED][NY], int first,
                      int last) {
  double z[NY];
  int s, r, i;
  for (s = first; s <= last; ++s) {
    for (i = 0; i < NY; ++i) {
      double dy = 0.0;
      for (r = 0; r < s; ++r) dy += K[r][i] * DP_A[s][r];
      z[i] = y[i] + dy * h;
    }
    vf_rhs(m, t + DP_C[s] * h, z, K[s]);
  }
}

/* SciPy's DOP853 error norm of a step (its _estimate_error_norm). */
static double vf_error_norm(double K[N_EXTENDED][NY], double h, const double* y, const double* y_new,
                            double rtol, double atol) {
  double e5 = 0.0, e3 = 0.0;
  int i, r;
  for (i = 0; i < NY; ++i) {
    double scale = atol + fmax(fabs(y[i]), fabs(y_new[i])) * rtol, a5 = 0.0, a3 = 0.0;
    for (r = 0; r <= N_STAGES; ++r) { a5 += K[r][i] * DP_E5[r]; a3 += K[r][i] * DP_E3[r]; }
    a5 /= scale; a3 /= scale;
    e5 += a5 * a5; e3 += a3 * a3;
  }
  if (e5 == 0.0 && e3 == 0.0) return 0.0;
  return fabs(h) * e5 / sqrt((e5 + 0.01 * e3) * NY);
}

/* The dense output of the accepted step [t_old, t_old + h] at the times t_eval[*next..] up to
   t_new: three more stages, then the order-7 interpolant (SciPy's Dop853DenseOutput). */
static void vf_dense(vf_motion* m, double K[N_EXTENDED][NY], double t_old, double h, const double* y_old,
                     const double* y_new, const double* f_new, const double* t_eval, long long n_eval,
                     long long* next, double t_new, double* y_out) {
  double F[7][NY];
  int i, k, r;
  if (*next >= n_eval || t_eval[*next] > t_new) return;
  vf_stages(m, t_old, y_old, h, K, N_STAGES + 1, N_EXTENDED - 1);
  for (i = 0; i < NY; ++i) {
    double dy = y_new[i] - y_old[i];
    F[0][i] = dy;
    F[1][i] = h * K[0][i] - dy;
    F[2][i] = 2 * dy - h * (f_new[i] + K[0][i]);
    for (k = 0; k < 4; ++k) {
      double acc = 0.0;
      for (r = 0; r < N_EXTENDED; ++r) acc += DP_D[k][r] * K[r][i];
      F[3 + k][i] = h * acc;
    }
  }
  for (; *next < n_eval && t_eval[*next] <= t_new; ++*next) {
    double x = (t_eval[*next] - t_old) / h, *out = y_out + *next * NY;
    for (i = 0; i < NY; ++i) {
      double v = 0.0;
      for (k = 6; k >= 0; --k) {
        v += F[k][i];
        v *= ((6 - k) % 2 == 0) ? x : 1 - x;
      }
      out[i] = v + y_old[i];
    }
  }
}

/* Integrate from y0 at t_eval[0] to t_eval[n_eval - 1] (increasing), writing the state at every
   t_eval into y_out (n_eval x NY); with knot_stops, every step ends at or before the next
   interior break.  info: right-hand-side evaluations, accepted steps, rejected steps.  Returns 0
   on success, 1 if a generated function failed, 2 if the step size fell below the spacing of the
   numbers (SciPy's failure), 3 after max_steps steps. */
SR_EXPORT int SR_FN(simulate_full)(long long pieces, const double* breaks, const double* coeffs,
                                   const double* y0, long long n_eval, const double* t_eval, double rtol,
                                   double atol, long long max_steps, int knot_stops, double* y_out,
                                   long long* info) {
  vf_motion m;
  double K[N_EXTENDED][NY], y[NY], y_new[NY], f[NY], t, t_end, h_abs;
  long long next = 0, steps = 0, rejected = 0, knot = 1;
  int i, r, rc = 0;
  m.pieces = pieces; m.breaks = breaks; m.coeffs = coeffs; m.nfev = 0; m.failed = 0;
  t = t_eval[0];
  t_end = t_eval[n_eval - 1];
  memcpy(y, y0, sizeof y);
  vf_rhs(&m, t, y, f);
  h_abs = vf_initial_step(&m, t, y, f, fabs(t_end - t), rtol, atol);
  while (next < n_eval && t_eval[next] <= t) {      /* output at the start */
    memcpy(y_out + next * NY, y, sizeof y);
    ++next;
  }
  while (t < t_end && !m.failed) {
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t), h = 0.0, t_new = t;
    int accepted = 0, was_rejected = 0;
    if (steps >= max_steps) { rc = 3; break; }
    if (h_abs < min_step) h_abs = min_step;
    while (!accepted) {
      double err;
      if (h_abs < min_step) { rc = 2; break; }
      t_new = t + h_abs;
      if (t_new > t_end) t_new = t_end;
      if (knot_stops) {
        while (knot < pieces && breaks[knot] <= t) ++knot;
        if (knot < pieces && t_new > breaks[knot]) t_new = breaks[knot];
      }
      h = t_new - t;
      h_abs = fabs(h);
      memcpy(K[0], f, sizeof f);
      vf_stages(&m, t, y, h, K, 1, N_STAGES - 1);
      for (i = 0; i < NY; ++i) {
        double acc = 0.0;
        for (r = 0; r < N_STAGES; ++r) acc += K[r][i] * DP_A[N_STAGES][r];
        y_new[i] = y[i] + h * acc;
      }
      vf_rhs(&m, t + h, y_new, K[N_STAGES]);
      err = vf_error_norm(K, h, y, y_new, rtol, atol);
      if (err < 1) {
        double factor = err == 0 ? MAX_FACTOR : fmin(MAX_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
        if (was_rejected) factor = fmin(1.0, factor);
        h_abs *= factor;
        accepted = 1;
      } else {
        h_abs *= fmax(MIN_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
        was_rejected = 1;
        ++rejected;
      }
      if (m.failed) break;
    }
    if (rc || m.failed) break;
    vf_dense(&m, K, t, h, y, y_new, K[N_STAGES], t_eval, n_eval, &next, t_new, y_out);
    memcpy(f, K[N_STAGES], sizeof f);
    memcpy(y, y_new, sizeof y);
    t = t_new;
    ++steps;
  }
  info[0] = m.nfev; info[1] = steps; info[2] = rejected;
  if (m.failed) return 1;
  return rc;
}

#endif

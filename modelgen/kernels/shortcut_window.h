/* The shortcutting's window, shared by postprocess.c (planar robots) and path3d.c (spatial ones):
   the points strictly inside rows i..i+z of a joint path q (K x NJ) moved onto the chord from row
   i to row i+z at their arc-length fractions, as planner/path/smooth.py's shortcut moves them
   (its norms and window length are NumPy's sums, numpy_sum.h).  Include after defining NJ. */
#ifndef SR_SHORTCUT_WINDOW_H
#define SR_SHORTCUT_WINDOW_H

#include <math.h>
#include <string.h>

#include "numpy_sum.h"

/* The moved points into cand's rows i+1..i+z-1 (lengths: z numbers of scratch).  Returns 0 if
   there is nothing to try: the window has no length, or no point would move by more than 1e-9
   (cand's rows are then q's again); else 1.  A NaN shift is a move, as in NumPy's max. */
static int sw_chord(const double* q, double* cand, long long i, long long z, double* lengths) {
  long long j = i + z, k;
  double total, acc = 0.0, off = 0.0;
  int c;
  for (k = 0; k < z; ++k) {
    double sq[NJ];
    for (c = 0; c < NJ; ++c) { double d = q[(i + k + 1) * NJ + c] - q[(i + k) * NJ + c]; sq[c] = d * d; }
    lengths[k] = sqrt(pp_sum(sq, NJ, 1));
  }
  total = pp_sum(lengths, z, 1);
  if (total <= 0) return 0;
  for (k = 1; k < z; ++k) {
    double frac;
    acc += lengths[k - 1];
    frac = acc / total;
    for (c = 0; c < NJ; ++c) {
      double v = q[i * NJ + c] + frac * (q[j * NJ + c] - q[i * NJ + c]), d = fabs(v - q[(i + k) * NJ + c]);
      cand[(i + k) * NJ + c] = v;
      off = d > off || d != d ? d : off;
    }
  }
  if (off <= 1e-9) {
    memcpy(cand + (i + 1) * NJ, q + (i + 1) * NJ, (size_t)((z - 1) * NJ) * sizeof(double));
    return 0;
  }
  return 1;
}

/* After a trial of the window at i: its moved points into q if kept, else q's back into cand. */
static void sw_settle(double* q, double* cand, long long i, long long z, int kept) {
  if (kept) memcpy(q + (i + 1) * NJ, cand + (i + 1) * NJ, (size_t)((z - 1) * NJ) * sizeof(double));
  else memcpy(cand + (i + 1) * NJ, q + (i + 1) * NJ, (size_t)((z - 1) * NJ) * sizeof(double));
}

#endif

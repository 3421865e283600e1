/* The spatial search's nearest node without evaluating the metric at every node.

   The search's statement (planner/spatial/space.py, SpatialSpace.distance) is Eq. 21 with the
   geodesic attitude angle,
       d^2 = theta^2 + rest,  theta = 2 acos(c),  c = min(max(|<e_a, e_b>|, 0), 1),
   rest the squared differences of the other coordinates, over every node of a tree, then the
   first node of least d.  NumPy's arccos is its own vector routine, which libm's acos differs
   from in the last bit for about a tenth of arguments, so this kernel does not decide: it returns
   the nodes that may be the nearest, for the statement to evaluate.

   For every node it computes c as NumPy does (the same products, the pairwise sum in NumPy's
   order, numpy_sum.h), the rest in any order, and the lower bound 8 (1 - c) + rest <= d^2
   (acos(c) = 2 asin(sqrt((1 - c) / 2)) and asin(s) >= s), lowered by a relative 1e-9 for the
   rounding of both sides.  It keeps the least upper bound met so far: libm's d^2 of a node whose
   lower bound is below it, raised by a relative 1e-9 (libm's acos and NumPy's arccos are within a
   few units in the last place of each other, a relative 1e-15; the rest's order changes it by
   less).  Every node whose lower bound is not above that bound is a candidate: the nearest nodes
   (ties included) are among them, in increasing order.  For those it computes c and the rest as
   NumPy does, and the statement's first least d over them is its first least d over the tree, to
   the last bit.

   Hand-written, compiled beside each spatial robot's generated code: model_config.h (generated)
   defines SR_FN and SR_NJ. */
#include <math.h>

#include "model_config.h"
#include "kernels.h"
#include "numpy_sum.h"

#define N3_D (7 + 2 * SR_NJ)        /* a node: attitude (4), joints, angular velocity (3), joint rates */
#define N3_REST (N3_D - 4)
#define N3_MARGIN 1e-9

/* |<e_a, e_b>| clipped to [0, 1], in NumPy's order. */
static double n3_cos(const double* a, const double* x) {
  double prod[4], c;
  int k;
  for (k = 0; k < 4; ++k) prod[k] = a[k] * x[k];
  c = fabs(pp_sum(prod, 4, 1));                 /* not below 0: the clip's lower side is a no-op */
  return c > 1.0 ? 1.0 : c;
}

/* The nodes [0, m) of `nodes` (m x N3_D, row-major) that may be nearest to x: their indices, in
   increasing order, into cand, and for each its c and rest as NumPy computes them (the statement
   takes the arccos and the rest: 2 acos(c), squared, plus rest, square-rooted); `bound` receives
   each node's lower bound.  Every array has room for m.  Returns how many.  A node with a NaN
   (or x with one) has a NaN bound, which no comparison excludes: it is a candidate, and the
   statement's first least d is its first NaN, as over the whole tree. */
SR_EXPORT long long SR_FN(nearest_candidates_spatial)(const double* nodes, long long m, const double* x,
                                                      long long* cand, double* c_out, double* rest_out,
                                                      double* bound) {
  double least = INFINITY, sq[N3_REST];
  long long i, count = 0;
  int k;
  for (i = 0; i < m; ++i) {
    const double* a = nodes + i * N3_D;
    double c = n3_cos(a, x), lane[4] = {0.0, 0.0, 0.0, 0.0}, rest, low;
    /* A bound: any order will do; four partial sums keep the additions from waiting on each other. */
    for (k = 4; k + 3 < N3_D; k += 4) {
      int j;
      for (j = 0; j < 4; ++j) lane[j] += (a[k + j] - x[k + j]) * (a[k + j] - x[k + j]);
    }
    for (; k < N3_D; ++k) lane[0] += (a[k] - x[k]) * (a[k] - x[k]);
    rest = (lane[0] + lane[1]) + (lane[2] + lane[3]);
    low = (8.0 * (1.0 - c) + rest) * (1.0 - N3_MARGIN);
    bound[i] = low;
    if (low <= least) {
      double theta = 2.0 * acos(c), d2 = (theta * theta + rest) * (1.0 + N3_MARGIN);
      if (d2 < least) least = d2;
    }
  }
  for (i = 0; i < m; ++i) {
    const double* a = nodes + i * N3_D;
    if (bound[i] > least) continue;
    for (k = 0; k < N3_REST; ++k) sq[k] = (a[4 + k] - x[4 + k]) * (a[4 + k] - x[4 + k]);
    cand[count] = i;
    c_out[count] = n3_cos(a, x);
    rest_out[count++] = pp_sum(sq, N3_REST, 1);
  }
  return count;
}

/* The tree connection's close cross-tree pairs (planner/spatial/connect.py): for each of the m2
   rows of `queries`, the nearest of the m1 rows of `rows` (both m x N3_D, row-major: nodes
   embedded so that the Euclidean distance approximates Eq. 21) at a distance below `bound`,
   ties to the lower index; index[i] receives it (-1 if none) and dist[i] its distance (INFINITY
   if none).  A distance is the square root of the squared differences summed as SciPy's cKDTree
   sums them (which the connection used before; the same doubles): four running sums over the
   coordinates in blocks of four, added in order, then the remaining coordinates one by one.

   `order` lists the rows sorted by their coordinate `axis`, and keys[r] is that coordinate of
   row order[r]: a row is closer than bound only if that one coordinate is, so each query reads
   only the run of keys within bound of its own (widened by a relative 1e-9, far beyond the
   rounding of a difference and a square root).  A row with a NaN is never a query's nearest. */
SR_EXPORT void SR_FN(close_pairs_spatial)(const double* rows, long long m1, const double* queries, long long m2,
                                          long long axis, const long long* order, const double* keys, double bound,
                                          long long* index, double* dist) {
  const double reach = bound * (1.0 + N3_MARGIN), limit = reach * reach;
  long long i;
  for (i = 0; i < m2; ++i) {
    const double* x = queries + i * N3_D;
    long long lo = 0, hi = m1, r, best = -1;
    double best_s = limit;
    while (lo < hi) {                           /* the first key not below x's coordinate less reach */
      long long mid = lo + (hi - lo) / 2;
      if (keys[mid] < x[axis] - reach) lo = mid + 1; else hi = mid;
    }
    for (r = lo; r < m1 && keys[r] <= x[axis] + reach; ++r) {
      const double* a = rows + order[r] * N3_D;
      double lane[4] = {0.0, 0.0, 0.0, 0.0}, s;
      int k, j;
      for (k = 0; k + 3 < N3_D; k += 4)
        for (j = 0; j < 4; ++j) lane[j] += (a[k + j] - x[k + j]) * (a[k + j] - x[k + j]);
      s = lane[0] + lane[1] + lane[2] + lane[3];
      for (; k < N3_D; ++k) s += (a[k] - x[k]) * (a[k] - x[k]);
      if (s < best_s || (s == best_s && order[r] < best)) { best_s = s; best = order[r]; }
    }
    dist[i] = best >= 0 && sqrt(best_s) < bound ? sqrt(best_s) : INFINITY;
    index[i] = dist[i] < INFINITY ? best : -1;
  }
}

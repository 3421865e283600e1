/* The spatial search's nearest node without evaluating the metric at every node.

   The search's statement (planner/spatial/space.py, SpatialSpace.distance) is Eq. 21 with the
   geodesic attitude angle,
       d^2 = theta^2 + rest,  theta = 2 acos(c),  c = min(max(|<e_a, e_b>|, 0), 1),
   rest the squared differences of the other coordinates, over every node of a tree, then the
   first node of least d.  The statement's acos is libm's (planner/libm.py; it was NumPy's arccos,
   which on a CPU with AVX-512 is a vector routine of NumPy's own), and this kernel does not
   decide: it returns the nodes that may be the nearest, for the statement to evaluate.

   For every node it computes c as NumPy does (the same products, the pairwise sum in NumPy's
   order, numpy_sum.h), the rest in any order, and the lower bound 8 (1 - c) + rest <= d^2
   (acos(c) = 2 asin(sqrt((1 - c) / 2)) and asin(s) >= s), lowered by a relative 1e-9 for the
   rounding of both sides.  It keeps the least upper bound met so far: libm's d^2 of a node whose
   lower bound is below it, raised by a relative 1e-9 (the rest's order changes it by less than a
   relative 1e-15).  Every node whose lower bound is not above that bound is a candidate: the nearest nodes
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

/* ---- the tree connection's close cross-tree pairs (planner/spatial/connect.py) ----
   For each tree-2 node, the nearest tree-1 node in an embedding of N3_D coordinates in which the
   Euclidean distance approximates Eq. 21, as SciPy's cKDTree finds it (the connection used it
   before): a distance is summed as cKDTree sums it, four running sums over the coordinates in
   blocks of four, added in order, then the remaining coordinates one by one (the same doubles),
   and a pair is kept if its squared distance is below the bound's square (cKDTree's test, which
   keeps a distance that rounds to the bound).  Ties go to the lower index.

   A k-d tree over tree 1's rows: leaves of at most N3_LEAF rows, inner nodes split at the median
   of their rows' widest spread, every node with the box of its rows.  A box's squared distance is
   summed in the same order from the per-coordinate gaps, each no larger than the difference of
   any row inside (rounding is monotone), so it never exceeds a row's: pruning a box farther than
   the best so far is exact, and ties are searched. */
#define N3_LEAF 8

typedef struct {
  double lo[N3_D], hi[N3_D];        /* the box of rows idx[begin, end) */
  long long begin, end, left, right;   /* children; -1 for a leaf */
  long long same;                   /* a leaf of equal rows (no NaN): the lowest of them, else -1 */
} n3_node;

/* The k-d nodes a tree of m rows needs (a split leaves at least N3_LEAF / 2 rows a side; a node of
   equal rows is a leaf however many) and their size, for planner/spatial/nearest.py to allocate. */
SR_EXPORT void SR_FN(close_pairs_sizes)(long long m, long long* nodes, long long* node_bytes) {
  *nodes = 2 * (m / (N3_LEAF / 2) + 1);
  *node_bytes = (long long)sizeof(n3_node);
}

/* The sum of the squares of e (N3_D numbers) as cKDTree sums them, or INFINITY as soon as the
   sum so far exceeds `above` (the sums only grow, rounding included). */
static double n3_blocked_sum(const double* e, double above) {
  double lane[4] = {0.0, 0.0, 0.0, 0.0}, s;
  int k, j;
  for (k = 0; k + 3 < N3_D; k += 4) {
    for (j = 0; j < 4; ++j) lane[j] += e[k + j] * e[k + j];
    if (lane[0] + lane[1] + lane[2] + lane[3] > above) return INFINITY;
  }
  s = lane[0] + lane[1] + lane[2] + lane[3];
  for (; k < N3_D; ++k) s += e[k] * e[k];
  return s;
}

static double n3_pair_dist2(const double* a, const double* x, double above) {
  double e[N3_D];
  int k;
  for (k = 0; k < N3_D; ++k) e[k] = a[k] - x[k];
  return n3_blocked_sum(e, above);
}

/* x's squared distance to the node's box: per coordinate the gap (0 inside, and for a NaN), never
   above |a - x| of a row a inside. */
static double n3_box_dist2(const n3_node* n, const double* x, double above) {
  double e[N3_D];
  int k;
  for (k = 0; k < N3_D; ++k) {
    double g = n->lo[k] - x[k];
    if (x[k] - n->hi[k] > g) g = x[k] - n->hi[k];
    e[k] = g > 0.0 ? g : 0.0;
  }
  return n3_blocked_sum(e, above);
}

/* Reorder idx[0, n) so that idx[m] holds the m-th smallest coordinate `axis`, the smaller or
   equal before it (quickselect).  With a NaN the order is not that, but the scans still end, and
   nothing depends on it: the boxes are made from the rows themselves. */
static void n3_select(const double* rows, long long* idx, long long n, long long m, int axis) {
  long long lo = 0, hi = n - 1;
  while (lo < hi) {
    double pivot = rows[idx[(lo + hi) / 2] * N3_D + axis];
    long long i = lo, j = hi;
    while (i <= j) {
      while (rows[idx[i] * N3_D + axis] < pivot) ++i;
      while (rows[idx[j] * N3_D + axis] > pivot) --j;
      if (i <= j) { long long t = idx[i]; idx[i] = idx[j]; idx[j] = t; ++i; --j; }
    }
    if (m <= j) hi = j; else if (m >= i) lo = i; else return;
  }
}

/* Node *used (then counted) over idx[begin, end), and its subtree.  Rows that are all equal (no
   NaN among them; -0 equals 0, at the same distance from every query) make one leaf, measured once
   at their lowest index: many tied rows would otherwise be searched row by row. */
static long long n3_build(const double* rows, long long* idx, n3_node* nodes, long long* used, long long begin,
                          long long end) {
  long long id = (*used)++, r, mid, lowest = idx[begin];
  n3_node* n = nodes + id;
  int k, axis = 0, nan = 0;
  for (k = 0; k < N3_D; ++k) { n->lo[k] = INFINITY; n->hi[k] = -INFINITY; }
  for (r = begin; r < end; ++r) {
    for (k = 0; k < N3_D; ++k) {
      double v = rows[idx[r] * N3_D + k];
      if (v < n->lo[k]) n->lo[k] = v;
      if (v > n->hi[k]) n->hi[k] = v;
      nan |= v != v;
    }
    if (idx[r] < lowest) lowest = idx[r];
  }
  n->begin = begin; n->end = end; n->left = n->right = -1; n->same = -1;
  for (k = 1; k < N3_D; ++k)
    if (n->hi[k] - n->lo[k] > n->hi[axis] - n->lo[axis]) axis = k;
  if (!nan && n->hi[axis] - n->lo[axis] == 0.0) { n->same = lowest; return id; }
  if (end - begin <= N3_LEAF) return id;
  mid = begin + (end - begin) / 2;
  n3_select(rows, idx + begin, end - begin, mid - begin, axis);
  n->left = n3_build(rows, idx, nodes, used, begin, mid);
  nodes[id].right = n3_build(rows, idx, nodes, used, mid, end);
  return id;
}

/* Row `row` against the best so far: taken if closer, or as close and of a lower index. */
static void n3_consider(const double* rows, long long row, const double* x, long long* best, double* best_s) {
  double s = n3_pair_dist2(rows + row * N3_D, x, *best_s);
  if (s < *best_s || (s == *best_s && row < *best)) { *best_s = s; *best = row; }
}

/* Depth first, the nearer child first; a node farther than the best so far is skipped. */
static void n3_search(const double* rows, const long long* idx, const n3_node* nodes, long long id,
                      const double* x, long long* best, double* best_s) {
  const n3_node* n = nodes + id;
  double d_near, d_far;
  long long r, near = n->left, far = n->right;
  if (n->same >= 0) {
    n3_consider(rows, n->same, x, best, best_s);
    return;
  }
  if (n->left < 0) {
    for (r = n->begin; r < n->end; ++r) n3_consider(rows, idx[r], x, best, best_s);
    return;
  }
  d_near = n3_box_dist2(nodes + near, x, *best_s);
  d_far = n3_box_dist2(nodes + far, x, *best_s);
  if (d_far < d_near) {             /* the right child is nearer (a tie goes left) */
    double d = d_near;
    near = n->right; far = n->left; d_near = d_far; d_far = d;
  }
  if (d_near <= *best_s) n3_search(rows, idx, nodes, near, x, best, best_s);
  if (d_far <= *best_s) n3_search(rows, idx, nodes, far, x, best, best_s);
}

/* For each of the m2 rows of `queries` (m2 x N3_D), the nearest of the m1 rows of `rows`
   (m1 x N3_D) within `bound`: index[i] (-1 if none) and dist[i] (INFINITY if none).  idx (m1) and
   nodes (close_pairs_sizes of m1, m1 >= 1) are scratch.  A row with a NaN is never a query's
   nearest (its distance is NaN); a query with a NaN finds none. */
SR_EXPORT void SR_FN(close_pairs_spatial)(const double* rows, long long m1, const double* queries, long long m2,
                                          double bound, long long* idx, n3_node* nodes, long long* index,
                                          double* dist) {
  const double limit = bound * bound;
  long long i, used = 0;
  for (i = 0; i < m1; ++i) idx[i] = i;
  n3_build(rows, idx, nodes, &used, 0, m1);
  for (i = 0; i < m2; ++i) {
    const double* x = queries + i * N3_D;
    long long best = -1;
    double best_s = limit;            /* with best = -1, the bound: only a row below it is taken */
    if (n3_box_dist2(nodes, x, best_s) <= best_s) n3_search(rows, idx, nodes, 0, x, &best, &best_s);
    dist[i] = best >= 0 ? sqrt(best_s) : INFINITY;
    index[i] = best;
  }
}

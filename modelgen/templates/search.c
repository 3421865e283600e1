/* The BiRRT main loop (paper Algorithm 1) over a block of iterations, in one call.

   Each iteration extends tree 0 (forward in time) and then tree 1 (backward in time, DESIGN.md
   step 5) once.  Every connect_every-th iteration a tree's seed is the other tree's node of the
   closest cross-tree pair; otherwise the next of the random samples drawn by the caller (NumPy,
   so a run is reproducible from its seed).  Nearest neighbours (Eq. 21, scaled coordinates) come
   from an incremental k-d tree per search tree; each accepted node is queried against the other
   tree to keep the closest pair up to date.  The extension is the PVM (@PREFIX@_extend_pvm) or
   the torque permutation (all combinations through @PREFIX@_propagate, the one closest to the
   seed kept); an edge is accepted if its states, and linear interpolations between consecutive
   ones no coarser than `resolution`, are valid (@PREFIX@_valid_configurations).
   planner/search_reference.py is the Python statement of the same loop that this is tested
   against, node for node. */
#include <string.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define SR_NJ @N@                   /* joints */
#define SR_C (SR_NJ + 1)            /* configuration (Θ, θ) */
#define SR_D (2 * SR_C)             /* node (Θ, θ, dΘ, dθ) */
#define SR_S @SUBSTEPS@             /* states per edge */
#define SR_MAXSUB 32                /* most interpolations between consecutive edge states */

int @PREFIX@_extend_pvm(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int @PREFIX@_propagate(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int @PREFIX@_tip_pose(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int @PREFIX@_valid_configurations(casadi_int n, const double* cfg, const double* com, const double* limits,
                                  const double* obstacles, casadi_int n_obst, const double* sat_half,
                                  double* out);

/* An inner node or a leaf of the k-d tree over the rows [lo, hi) of the tree-ordered points. */
struct sr_kd_node {
  long long lo, hi;
  long long left, right;            /* children; -1 for a leaf */
  long long axis;
  double split;                     /* rows [lo, middle) lie at or below it on `axis`, the rest at or above */
  double box_lo[SR_D], box_hi[SR_D];    /* the bounding box of its rows */
};

typedef struct {                    /* mirrored by planner/search_kernel.py */
  long long count, capacity;
  double* nodes;                    /* capacity x D */
  long long* parent;                /* capacity */
  double* edges;                    /* capacity x S x D: the states leading into each node */
  double* torques;                  /* capacity x NJ */
  double* scaled;                   /* capacity x D: nodes scaled by sqrt(zeta), the metric Euclidean */
  double* points;                   /* capacity x D: the indexed nodes' scaled rows in tree order */
  long long* perm;                  /* capacity: node index of each tree-ordered row */
  struct sr_kd_node* kd;            /* kd_capacity entries */
  long long kd_capacity;            /* at least capacity / 2 + 32 (leaves hold 8 to 16 rows) */
  long long scaled_count;           /* nodes [0, scaled_count) have their scaled rows */
  long long major_count;            /* tree-ordered rows [0, major_count) form the major k-d tree, */
  long long indexed;                /* rows [major_count, indexed) the minor one; nodes from indexed on
                                       are searched one by one until the next rebuild */
  long long root, minor_root;       /* -1: empty */
  long long kd_used;                /* k-d nodes of the major tree */
  long long last_near, last_target; /* this tree's previous connection step (-1: none yet) */
  double gains[6];                  /* extend_pvm gains, this tree's time direction included */
  double dt;                        /* signed step of the torque permutation */
} @PREFIX@_search_tree;

typedef struct {
  double scale[SR_D];
  double resolution;
  double com[2];
  const double* limits;             /* 2 NJ */
  const double* obstacles;          /* n_obst x 6, inflated */
  long long n_obst;
  double sat_half[2];
  long long connect_every;
  long long extension;              /* 0: PVM, 1: torque permutation */
  const double* combos;             /* n_combos x NJ torques of the permutation */
  long long n_combos;
} @PREFIX@_search_params;

typedef struct {
  long long pair[2];                /* closest cross-tree pair: node of tree 0, node of tree 1 */
  double best;                      /* its Eq. 21 distance */
  long long attempts, rejected;
  long long repeats;                /* connection steps skipped as exact repeats */
} @PREFIX@_search_state;

/* ---- k-d trees: static, bucketed, rebuilt as the tree grows ----
   Leaves hold up to SR_LEAF contiguous rows, so a leaf is one sequential scan; every node keeps
   the bounding box of its rows, the pruning test.  Two trees per search tree (the logarithmic
   method, two levels): a major one rebuilt when the minor one exceeds an eighth of it, and a
   minor one over the newer nodes rebuilt whenever SR_PENDING nodes have piled up; the newest
   ones are scanned one by one.  Rebuilds then cost O(log N) per node overall. */
#define SR_PENDING 512
#define SR_LEAF 32

/* The bounding box of the rows idx[0..n), written to lo and hi. */
static void sr_bounds(const @PREFIX@_search_tree* t, const long long* idx, long long n, double* lo, double* hi) {
  long long i;
  int k;
  for (k = 0; k < SR_D; ++k) { lo[k] = INFINITY; hi[k] = -INFINITY; }
  for (i = 0; i < n; ++i)
    for (k = 0; k < SR_D; ++k) {
      double v = t->scaled[idx[i] * SR_D + k];
      if (v < lo[k]) lo[k] = v;
      if (v > hi[k]) hi[k] = v;
    }
}

/* Reorder idx so that idx[m] holds the m-th smallest coordinate on `axis`, smaller or equal ones
   before it and larger or equal ones after it (quickselect). */
static void sr_select(const @PREFIX@_search_tree* t, long long* idx, long long n, long long m, int axis) {
  long long lo = 0, hi = n - 1;
  while (lo < hi) {
    double pivot = t->scaled[idx[(lo + hi) / 2] * SR_D + axis];
    long long i = lo, j = hi;
    while (i <= j) {
      while (t->scaled[idx[i] * SR_D + axis] < pivot) ++i;
      while (t->scaled[idx[j] * SR_D + axis] > pivot) --j;
      if (i <= j) { long long tmp = idx[i]; idx[i] = idx[j]; idx[j] = tmp; ++i; --j; }
    }
    if (m <= j) hi = j; else if (m >= i) lo = i; else return;
  }
}

/* The subtree over rows [lo, hi).  cell_lo, cell_hi bound the rows (the parent's cell cut at
   its split); the widest side of the cell is split at the median, and each node's tight box,
   the pruning test, is the union of its children's (a scan only at the leaves). */
static long long sr_kd_build(@PREFIX@_search_tree* t, long long lo, long long hi, long long* used,
                             const double* cell_lo, const double* cell_hi) {
  long long id = (*used)++, m = (lo + hi) / 2;
  struct sr_kd_node* n = t->kd + id;
  double child_lo[SR_D], child_hi[SR_D], widest = -1.0;
  int k, axis = 0;
  n->lo = lo; n->hi = hi; n->left = n->right = -1; n->split = 0.0; n->axis = 0;
  if (hi - lo <= SR_LEAF) {
    sr_bounds(t, t->perm + lo, hi - lo, n->box_lo, n->box_hi);
    return id;
  }
  for (k = 0; k < SR_D; ++k) if (cell_hi[k] - cell_lo[k] > widest) { widest = cell_hi[k] - cell_lo[k]; axis = k; }
  n->axis = axis;
  sr_select(t, t->perm + lo, hi - lo, m - lo, axis);
  n->split = t->scaled[t->perm[m] * SR_D + axis];
  memcpy(child_lo, cell_lo, sizeof child_lo);
  memcpy(child_hi, cell_hi, sizeof child_hi);
  child_hi[axis] = n->split;
  n->left = sr_kd_build(t, lo, m, used, child_lo, child_hi);
  child_hi[axis] = cell_hi[axis];
  child_lo[axis] = n->split;
  n->right = sr_kd_build(t, m, hi, used, child_lo, child_hi);
  for (k = 0; k < SR_D; ++k) {
    const struct sr_kd_node *a = t->kd + n->left, *b = t->kd + n->right;
    n->box_lo[k] = a->box_lo[k] < b->box_lo[k] ? a->box_lo[k] : b->box_lo[k];
    n->box_hi[k] = a->box_hi[k] > b->box_hi[k] ? a->box_hi[k] : b->box_hi[k];
  }
  return id;
}

/* The root of a subtree over rows [lo, hi): its cell is the rows' bounding box. */
static long long sr_kd_build_root(@PREFIX@_search_tree* t, long long lo, long long hi, long long* used) {
  double box_lo[SR_D], box_hi[SR_D];
  sr_bounds(t, t->perm + lo, hi - lo, box_lo, box_hi);
  return sr_kd_build(t, lo, hi, used, box_lo, box_hi);
}

/* Rebuild the minor tree over rows [major_count, count), or both trees over all rows. */
static void sr_kd_rebuild(@PREFIX@_search_tree* t, int major) {
  long long i, used, first = major ? 0 : t->major_count;
  for (i = first; i < t->count; ++i) t->perm[i] = i;     /* node i sits at row i until rebuilt */
  if (major) {
    used = 0;
    t->root = sr_kd_build_root(t, 0, t->count, &used);
    t->kd_used = used;
    t->major_count = t->count;
    t->minor_root = -1;
  } else {
    used = t->kd_used;
    t->minor_root = sr_kd_build_root(t, first, t->count, &used);
  }
  for (i = first; i < t->count; ++i) memcpy(t->points + i * SR_D, t->scaled + t->perm[i] * SR_D, sizeof(double) * SR_D);
  t->indexed = t->count;
}

static void sr_consider(long long node, double d2, long long* best, double* best_d2) {
  if (d2 < *best_d2 || (d2 == *best_d2 && node < *best)) { *best_d2 = d2; *best = node; }
}

static double sr_dist2(const double* a, const double* b) {
  double d2 = 0.0;
  int k;
  for (k = 0; k < SR_D; ++k) d2 += (a[k] - b[k]) * (a[k] - b[k]);
  return d2;
}

/* Squared distance from x to the box, 0 inside: no row of the node can be closer. */
static double sr_box_dist2(const struct sr_kd_node* n, const double* x) {
  double d2 = 0.0;
  int k;
  for (k = 0; k < SR_D; ++k) {
    double e = x[k] < n->box_lo[k] ? n->box_lo[k] - x[k] : (x[k] > n->box_hi[k] ? x[k] - n->box_hi[k] : 0.0);
    d2 += e * e;
  }
  return d2;
}

/* Depth first, the side of x's half first; a node is skipped if its bounding box is farther
   than the best so far (ties are searched: the lower node index wins them). */
static void sr_kd_search(const @PREFIX@_search_tree* t, long long id, const double* x, long long* best,
                         double* best_d2) {
  const struct sr_kd_node* n = t->kd + id;
  long long i;
  if (sr_box_dist2(n, x) > *best_d2) return;
  if (n->left < 0) {
    for (i = n->lo; i < n->hi; ++i) {
      const double* p = t->points + i * SR_D;
      double d2 = 0.0;
      int k;
      for (k = 0; k < SR_C; ++k) d2 += (p[k] - x[k]) * (p[k] - x[k]);
      if (d2 > *best_d2) continue;  /* the configuration part alone is too far */
      for (; k < SR_D; ++k) d2 += (p[k] - x[k]) * (p[k] - x[k]);
      sr_consider(t->perm[i], d2, best, best_d2);
    }
    return;
  }
  if (x[n->axis] < n->split) {
    sr_kd_search(t, n->left, x, best, best_d2);
    sr_kd_search(t, n->right, x, best, best_d2);
  } else {
    sr_kd_search(t, n->right, x, best, best_d2);
    sr_kd_search(t, n->left, x, best, best_d2);
  }
}

/* Nearest node to x (unscaled) closer than `bound`; returns its index (-1 if there is none),
   the distance in *dist.  A finite bound prunes most of the tree. */
static long long sr_nearest(const @PREFIX@_search_tree* t, const double* scale, const double* x, double bound,
                            double* dist) {
  double xs[SR_D], d2 = bound * bound;
  long long best = -1;
  int k;
  long long i;
  for (k = 0; k < SR_D; ++k) xs[k] = x[k] * scale[k];
  if (t->root >= 0) sr_kd_search(t, t->root, xs, &best, &d2);
  if (t->minor_root >= 0) sr_kd_search(t, t->minor_root, xs, &best, &d2);
  for (i = t->indexed; i < t->count; ++i) sr_consider(i, sr_dist2(t->scaled + i * SR_D, xs), &best, &d2);
  *dist = sqrt(d2);
  return best;
}

/* Scale the nodes added since the last call; rebuild the k-d tree if enough have piled up. */
static void sr_index_new_nodes(@PREFIX@_search_tree* t, const double* scale) {
  long long i;
  int k;
  for (i = t->scaled_count; i < t->count; ++i)
    for (k = 0; k < SR_D; ++k) t->scaled[i * SR_D + k] = t->nodes[i * SR_D + k] * scale[k];
  t->scaled_count = t->count;
  if (t->count - t->indexed > SR_PENDING)
    sr_kd_rebuild(t, t->count - t->major_count > t->major_count / 8);
}

/* ---- extension and edge validity ---- */

/* CasADi writes the S x D matrix column-major; edges are stored row-major (state after state). */
static void sr_store_states(const double* colmajor, double* rows) {
  int s, k;
  for (s = 0; s < SR_S; ++s)
    for (k = 0; k < SR_D; ++k) rows[s * SR_D + k] = colmajor[k * SR_S + s];
}

static int sr_extend(const @PREFIX@_search_params* P, const @PREFIX@_search_tree* t, const double* near,
                     const double* seed, double* states, double* torque) {
  casadi_real w[@SZ_W@], out[SR_S * SR_D];
  casadi_int iw[@SZ_IW@];
  const casadi_real* arg[@SZ_ARG@];
  casadi_real* res[@SZ_RES@];
  int i;
  for (i = 0; i < @SZ_ARG@; ++i) arg[i] = 0;
  for (i = 0; i < @SZ_RES@; ++i) res[i] = 0;
  if (P->extension == 0) {
    arg[0] = near; arg[1] = seed; arg[2] = t->gains;
    res[0] = out; res[1] = torque;
    if (@PREFIX@_extend_pvm(arg, res, iw, w, 0)) return 1;
    sr_store_states(out, states);
  } else {
    double best = INFINITY;
    long long c, k;
    for (c = 0; c < P->n_combos; ++c) {
      double d2 = 0.0;
      arg[0] = near; arg[1] = P->combos + c * SR_NJ; arg[2] = &t->dt;
      res[0] = out;
      if (@PREFIX@_propagate(arg, res, iw, w, 0)) return 1;
      for (k = 0; k < SR_D; ++k) {      /* the last state, row S - 1 of the column-major matrix */
        double diff = (out[k * SR_S + SR_S - 1] - seed[k]) * P->scale[k];
        d2 += diff * diff;
      }
      if (d2 < best) {
        best = d2;
        sr_store_states(out, states);
        for (k = 0; k < SR_NJ; ++k) torque[k] = P->combos[c * SR_NJ + k];
      }
    }
  }
  return 0;
}

static int sr_valid_edge(const @PREFIX@_search_params* P, const double* start, const double* states) {
  double cfg[(SR_S + 1) * SR_C], dense[SR_C], ok;
  double largest = 0.0;
  int s, k, m, j;
  for (k = 0; k < SR_C; ++k) cfg[k] = start[k];
  for (s = 0; s < SR_S; ++s)
    for (k = 0; k < SR_C; ++k) {
      cfg[(s + 1) * SR_C + k] = states[s * SR_D + k];
      largest = fmax(largest, fabs(cfg[(s + 1) * SR_C + k] - cfg[s * SR_C + k]));
    }
  m = (int)ceil(largest / P->resolution);
  m = m < 1 ? 1 : (m > SR_MAXSUB ? SR_MAXSUB : m);
  /* The new node first: it is where most rejected edges fail. */
  if (@PREFIX@_valid_configurations(1, cfg + SR_S * SR_C, P->com, P->limits, P->obstacles, P->n_obst,
                                    P->sat_half, &ok) || ok < 0.5) return 0;
  for (s = 0; s < SR_S; ++s)
    for (j = 1; j <= m; ++j) {
      if (s == SR_S - 1 && j == m) continue;   /* the new node, checked above */
      for (k = 0; k < SR_C; ++k)
        dense[k] = cfg[s * SR_C + k] + ((double)j / m) * (cfg[(s + 1) * SR_C + k] - cfg[s * SR_C + k]);
      if (@PREFIX@_valid_configurations(1, dense, P->com, P->limits, P->obstacles, P->n_obst,
                                        P->sat_half, &ok) || ok < 0.5) return 0;
    }
  return 1;
}

/* Extend tree `t` toward `seed`; on success add the node and update the closest pair. */
/* Extend `tree` toward seed; *added is the new node (-1 if none).  target >= 0 marks a
   connection step toward that node of the other tree: one from the same node toward the same
   target as this tree's previous one would repeat it exactly (the extension is deterministic),
   so it is skipped. */
static int sr_grow(const @PREFIX@_search_params* P, @PREFIX@_search_tree* tree, const double* seed,
                   long long target, @PREFIX@_search_state* st, long long* added) {
  double states[SR_S * SR_D], torque[SR_NJ], dist;
  long long near, i;
  *added = -1;
  near = sr_nearest(tree, P->scale, seed, INFINITY, &dist);
  if (target >= 0) {
    if (near == tree->last_near && target == tree->last_target) { st->repeats++; return 0; }
    tree->last_near = near;
    tree->last_target = target;
  }
  st->attempts++;
  if (sr_extend(P, tree, tree->nodes + near * SR_D, seed, states, torque)) return 1;
  if (!sr_valid_edge(P, tree->nodes + near * SR_D, states)) { st->rejected++; return 0; }
  if (tree->count >= tree->capacity) return 2;
  i = tree->count++;
  memcpy(tree->nodes + i * SR_D, states + (SR_S - 1) * SR_D, sizeof(double) * SR_D);
  memcpy(tree->edges + i * SR_S * SR_D, states, sizeof(double) * SR_S * SR_D);
  memcpy(tree->torques + i * SR_NJ, torque, sizeof(double) * SR_NJ);
  tree->parent[i] = near;
  sr_index_new_nodes(tree, P->scale);
  *added = i;
  return 0;
}

/* Iterations [first, first + count) of the main loop.  samples[t] holds one random seed (D
   numbers) per iteration that is not a connection iteration, in order.  Returns 0, or 1 if a
   generated function failed, 2 if a tree's capacity was exceeded. */
CASADI_SYMBOL_EXPORT int @PREFIX@_grow_birrt(const @PREFIX@_search_params* P, @PREFIX@_search_tree* t0,
                                             @PREFIX@_search_tree* t1, @PREFIX@_search_state* st,
                                             long long first, long long count, const double* samples0,
                                             const double* samples1) {
  @PREFIX@_search_tree* trees[2];
  const double* samples[2];
  long long it, added;
  int t, rc;
  double seed[SR_D];
  trees[0] = t0; trees[1] = t1;
  samples[0] = samples0; samples[1] = samples1;
  sr_index_new_nodes(t0, P->scale);     /* the roots, on the first call */
  sr_index_new_nodes(t1, P->scale);
  for (it = first; it < first + count; ++it) {
    int connect = (it + 1) % P->connect_every == 0;
    for (t = 0; t < 2; ++t) {
      if (connect) {
        memcpy(seed, trees[1 - t]->nodes + st->pair[1 - t] * SR_D, sizeof(double) * SR_D);
      } else {
        memcpy(seed, samples[t], sizeof(double) * SR_D);
        samples[t] += SR_D;
      }
      if ((rc = sr_grow(P, trees[t], seed, connect ? st->pair[1 - t] : -1, st, &added))) return rc;
      if (added >= 0) {
        /* Only a node closer than the best pair matters: the query is bounded by it. */
        double dist;
        long long j = sr_nearest(trees[1 - t], P->scale, trees[t]->nodes + added * SR_D, st->best, &dist);
        if (j >= 0 && dist < st->best) {
          st->best = dist;
          st->pair[t] = added;
          st->pair[1 - t] = j;
        }
      }
    }
  }
  return 0;
}

/* The RRT PVM baseline: one tree from the start, a random seed every iteration (samples: D
   numbers per iteration); st->pair[0] tracks the node of least Cartesian distance to the goal
   pose, D = xi1 |tip - goal| + xi2 |tip angle - goal angle| (paper Eq. 35), st->best its D.
   goal = (x, y, angle, xi1, xi2). */
CASADI_SYMBOL_EXPORT int @PREFIX@_grow_rrt(const @PREFIX@_search_params* P, @PREFIX@_search_tree* tree,
                                           @PREFIX@_search_state* st, long long count, const double* samples,
                                           const double* goal) {
  casadi_real w[@SZ_W@], tip[3];
  casadi_int iw[@SZ_IW@];
  const casadi_real* arg[@SZ_ARG@];
  casadi_real* res[@SZ_RES@];
  long long it, added;
  int i, rc;
  for (i = 0; i < @SZ_ARG@; ++i) arg[i] = 0;
  for (i = 0; i < @SZ_RES@; ++i) res[i] = 0;
  sr_index_new_nodes(tree, P->scale);
  for (it = 0; it < count; ++it, samples += SR_D) {
    if ((rc = sr_grow(P, tree, samples, -1, st, &added))) return rc;
    if (added >= 0) {
      const double* node = tree->nodes + added * SR_D;
      double dang, d;
      arg[0] = node; arg[1] = node + 1; arg[2] = P->com; res[0] = tip;
      if (@PREFIX@_tip_pose(arg, res, iw, w, 0)) return 1;
      dang = remainder(tip[2] - goal[2], 2.0 * M_PI);
      d = goal[3] * hypot(tip[0] - goal[0], tip[1] - goal[1]) + goal[4] * fabs(dang);
      if (d < st->best) { st->best = d; st->pair[0] = added; }
    }
  }
  return 0;
}

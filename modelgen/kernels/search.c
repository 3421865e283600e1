/* The BiRRT main loop (paper Algorithm 1) over a block of iterations, in one call.

   Each iteration extends tree 0 (forward in time) and then tree 1 (backward in time, see
   docs/design.md) once.  Every connect_every-th iteration a tree's seed is the other tree's node of the
   closest cross-tree pair; otherwise the next of the random samples drawn by the caller (NumPy,
   so a run is reproducible from its seed).  Nearest neighbours (Eq. 21, scaled coordinates) come
   from a k-d tree per search tree, grown by insertion; each accepted node is queried against the
   other tree to keep the closest pair up to date, and a connection step's node is kept only if it
   made progress toward its target.  The extension is the PVM (the model's extend_pvm) or the
   torque permutation (all combinations, SR_LANES at a time through lanes.c, the one closest to the seed kept),
   or the PVM in SIMD lanes (lanes.c's extend_pvm_lanes: both trees' random-seed extensions in one call);
   an edge is accepted if its states, and linear interpolations between consecutive ones no
   coarser than `resolution`, are valid (valid_configurations of collision.c).
   planner/search/reference.py is the Python statement of the same loop that this is tested
   against, node for node.

   The connection variants of the birrt-* planners beyond the paper's (docs/design.md, section
   3.13) are parameters of the same loop, off for the paper's planners: a connection step that
   continues while it makes progress (connect_steps), random samples replaced by nodes of the
   other tree (sample_stride D + 1), and the shooting problem of shoot.c at connection steps
   (shoot_steps).

   Hand-written, compiled beside each planar robot's generated code: model_config.h (generated)
   names the robot's functions and sizes (SR_FN, SR_SZ, SR_NJ, SR_SUBSTEPS). */
#include <float.h>
#include <math.h>
#include <string.h>

#include "model_config.h"
#include "kernels.h"
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define SR_C (SR_NJ + 1)            /* configuration (Θ, θ) */
#define SR_D (2 * SR_C)             /* node (Θ, θ, dΘ, dθ) */
#define SR_S SR_SUBSTEPS            /* states per edge */
#define SR_CP (SR_C & ~1)           /* the configuration's coordinates, rounded down to a pair */
#define SR_MAXSUB 32                /* most interpolations between consecutive edge states */
#define SR_CHUNK 64                 /* torque-permutation propagations per lanes.c call (a multiple of
                                       its lane groups, which then fall where they would in one call) */

#include "kd_distance.h"

/* Work arrays large enough for every model function the search calls. */
#define SR_W SR_MAX(SR_MAX(SR_SZ(extend_pvm, W), SR_SZ(propagate, W)), SR_SZ(tip_pose, W))
#define SR_IW SR_MAX(SR_MAX(SR_SZ(extend_pvm, IW), SR_SZ(propagate, IW)), SR_SZ(tip_pose, IW))
#define SR_ARG SR_MAX(SR_MAX(SR_SZ(extend_pvm, ARG), SR_SZ(propagate, ARG)), SR_MAX(SR_SZ(tip_pose, ARG), 3))
#define SR_RES SR_MAX(SR_MAX(SR_SZ(extend_pvm, RES), SR_SZ(propagate, RES)), SR_MAX(SR_SZ(tip_pose, RES), 2))

/* An inner node or a leaf of a search tree's k-d tree.  A leaf's rows (scaled nodes) are a block
   of SR_LEAF rows in `points`, of which the first n are used, stored coordinate by coordinate
   (kd_distance.h measures several at once).  An inner node's children are consecutive, right
   then left, so a search step reads their boxes from one stretch of memory.  The boxes are floats
   rounded outward (sr_box_add): a box's distance then still never exceeds that of a row inside
   it, and a node takes 96 bytes instead of 176 for the 3-joint arm; the search reads a few of
   them per level. */
struct sr_kd_node {
  long long right;                  /* children right and right + 1 (left); -1 for a leaf */
  long long block;                  /* a leaf's block */
  int n;                            /* a leaf's rows */
  int axis;
  double split;                     /* rows below it on `axis` went left, the others right */
  float box_lo[SR_D], box_hi[SR_D];     /* a box containing its rows */
};

typedef struct {                    /* mirrored by planner/search/kernel.py (sizes checked) */
  long long count, capacity;
  double* nodes;                    /* capacity x D */
  long long* parent;                /* capacity */
  double* edges;                    /* capacity x S x D: the states leading into each node */
  double* torques;                  /* capacity x NJ */
  double* scaled;                   /* capacity x D: nodes scaled by sqrt(zeta), the metric Euclidean */
  long long* order;                 /* capacity: scratch for a rebuild */
  double* points;                   /* block_capacity x D x SR_LEAF: the leaves' rows, by coordinate */
  long long* perm;                  /* block_capacity x SR_LEAF: node index of each row */
  long long block_capacity;         /* at least capacity / 8 + 2 (see SR_BUILD_LEAF) */
  struct sr_kd_node* kd;            /* kd_capacity entries */
  long long kd_capacity;            /* at least 2 block_capacity */
  long long indexed;                /* nodes [0, indexed) are in the k-d tree, or their first twins are */
  long long rebuild_at;             /* rebuilt balanced when `distinct` reaches it (4x the last) */
  long long root;                   /* -1: empty */
  long long kd_used, blocks_used;
  long long last_near, last_target; /* this tree's previous connection step (-1: none yet) */
  double gains[6];                  /* extend_pvm gains, this tree's time direction included */
  double dt;                        /* signed step of the torque permutation */
  /* The torque permutation's propagations from a node, kept for its next expansions: most of them
     start from a node expanded before (the trees' frontier nodes are the nearest to many samples),
     and the propagations of a node are a function of it alone.  A node's slot is its rank among
     the distinct rows (rank[], below) modulo expansion_slots: the most recent distinct nodes,
     where the frontier is, have a slot each. */
  double* expansions;               /* expansion_slots x n_combos x S x D, as propagate_lanes writes them */
  long long* expansion_node;        /* expansion_slots: the node a slot holds (-1: none) */
  long long expansion_slots;        /* 0: none kept */
  long long expansions_reused;      /* expansions that read a slot instead of propagating */
  /* A node whose scaled row is bit for bit an earlier node's (its first twin) stays out of the
     k-d tree: a query finds the first at the same distance, and ties go to the lower index, so the
     answer is the same.  The torque permutation's trees are mostly such twins (a frontier node's
     3^n children, added again at each expansion that picks the same combination). */
  long long* first;                 /* capacity: the lowest node of this node's row (itself if none) */
  long long* rank;                  /* capacity, with the table: how many distinct rows came before this
                                       node's */
  long long* rows_seen;             /* row_slots: the distinct rows' nodes, open addressing (-1: empty) */
  long long row_slots;              /* a power of two, at least 2 x capacity; 0: no table, every node its own first
                                       (the PVM's trees, which have almost no twins) */
  long long distinct;               /* nodes [0, indexed) that are their row's first: the k-d tree's rows */
} sr_search_tree;

typedef struct {
  double scale[SR_D];
  double resolution;
  double com[2];
  const double* limits;             /* 2 NJ */
  const double* obstacles;          /* n_obst x 6, inflated */
  long long n_obst;
  double sat_half[2];
  long long connect_every;
  double min_progress;              /* a connection step's least relative approach to its target */
  long long extension;              /* 0: PVM, 1: torque permutation, 2: PVM in SIMD lanes (lanes.c) */
  const double* combos;             /* n_combos x NJ torques of the permutation */
  long long n_combos;
  /* The connection variants (docs/design.md, section 3.13); 1, D, 0 for the paper's BiRRT. */
  long long connect_steps;          /* most extensions per tree and connection step (connect until stall) */
  long long sample_stride;          /* numbers per random sample: D, or D + 1 with the bias number */
  long long shoot_steps;            /* steps of the shooting problem at connection steps (0: none) */
  long long shoot_iterations;       /* its Levenberg-Marquardt iterations */
  double shoot_radius;              /* shoot only when the closest pair is closer than this (Eq. 21) */
  double shoot_accept;              /* a bridge is kept if it ends within this fraction of the pair distance */
  const double* max_torque;         /* NJ: the shooting's torque bounds */
} sr_search_params;

typedef struct {
  long long pair[2];                /* closest cross-tree pair: node of tree 0, node of tree 1 */
  double best;                      /* its Eq. 21 distance */
  long long attempts, rejected;
  long long repeats;                /* connection steps skipped as exact repeats */
  long long stalled;                /* connection steps whose node was dropped: too little progress */
  long long connect_more;           /* extensions after a connection step's first (connect until stall) */
  long long biased;                 /* random steps toward a node of the other tree (biased sampling) */
  long long shots, shots_accepted;  /* shooting problems solved; bridges added to tree 0 */
  long long shot_pair[2];           /* the pair of the last shooting problem (-1: none yet) */
} sr_search_state;

/* ---- k-d tree: bucketed, grown by insertion, rebuilt balanced whenever it has quadrupled ----
   A new node descends to its leaf, widening the boxes on the way; a leaf that overflows is split
   at the median of its rows' widest spread.  Every node keeps a box around its rows (floats
   rounded outward), the pruning test.  A rebuild leaves at most SR_BUILD_LEAF rows per leaf (at
   least half of that), so a leaf splits into two of at least SR_LEAF / 2: leaves never hold fewer
   than SR_BUILD_LEAF / 2 rows, except a lone root, which bounds the blocks needed. */
#define SR_LEAF 32
#define SR_BUILD_LEAF 16
#define SR_FIRST_REBUILD 64
#if SR_LEAF % SR_ROWS != 0
#error "a leaf's block must hold whole groups of the rows measured at once (SR_ROWS, kd_distance.h)"
#endif

/* The rows a leaf's distances take at once (kd_distance.h): 4 compiled for AVX, 2 for SSE2, 1 in
   plain C (the same sums). */
SR_EXPORT int SR_FN(search_row_lanes)(void) { return SR_ROWS; }

/* The k-d tree arrays a search tree of `capacity` nodes needs (planner/search/kernel.py
   allocates them): leaf blocks, rows per block, k-d nodes (inner nodes and leaves) and their size. */
SR_EXPORT void SR_FN(search_sizes)(long long capacity, long long* blocks, long long* block_rows,
                                               long long* kd_nodes, long long* kd_node_bytes) {
  *blocks = capacity / (SR_BUILD_LEAF / 2) + 2;
  *block_rows = SR_LEAF;
  *kd_nodes = 2 * *blocks;
  *kd_node_bytes = (long long)sizeof(struct sr_kd_node);
}

/* sizeof of the structs that planner/search/kernel.py mirrors with ctypes: tree, params, state
   (the binding refuses a library whose layout differs from its own). */
SR_EXPORT void SR_FN(search_struct_sizes)(long long* sizes) {
  sizes[0] = (long long)sizeof(sr_search_tree);
  sizes[1] = (long long)sizeof(sr_search_params);
  sizes[2] = (long long)sizeof(sr_search_state);
}

static void sr_box_reset(struct sr_kd_node* n) {
  int k;
  for (k = 0; k < SR_D; ++k) { n->box_lo[k] = INFINITY; n->box_hi[k] = -INFINITY; }
}

/* A float not above x, and one not below it (x not NaN): the nearest ones, except that a bound
   on the far side of zero is never subnormal (-FLT_MIN below, FLT_MIN above instead), since a
   CPU in denormals-are-zero mode (set by any library linked with -ffast-math) reads a subnormal
   as zero, which would leave x outside its box.  Decided on x, a double (normal there): the mode
   would read a subnormal float as zero in the test itself. */
static float sr_float_down(double x) {
  float f;
  if (x >= FLT_MAX) return FLT_MAX;
  if (x < -FLT_MAX) return -INFINITY;
  if (x < 0.0 && x > -(double)FLT_MIN) return -FLT_MIN;
  f = (float)x;
  return (double)f > x ? nextafterf(f, -INFINITY) : f;
}

static float sr_float_up(double x) {
  float f;
  if (x <= -FLT_MAX) return -FLT_MAX;
  if (x > FLT_MAX) return INFINITY;
  if (x > 0.0 && x < (double)FLT_MIN) return FLT_MIN;
  f = (float)x;
  return (double)f < x ? nextafterf(f, INFINITY) : f;
}

/* Widen the box to contain x: its float bounds are rounded outward. */
static void sr_box_add(struct sr_kd_node* n, const double* x) {
  int k;
  for (k = 0; k < SR_D; ++k) {
    if (x[k] < n->box_lo[k]) n->box_lo[k] = sr_float_down(x[k]);
    if (x[k] > n->box_hi[k]) n->box_hi[k] = sr_float_up(x[k]);
  }
}

static long long sr_new_leaf(sr_search_tree* t) {
  struct sr_kd_node* n = t->kd + t->kd_used;
  n->right = -1;
  n->block = t->blocks_used++;
  n->n = 0; n->axis = 0; n->split = 0.0;
  sr_box_reset(n);
  return t->kd_used++;
}

/* A row into the leaf's block, coordinate by coordinate (kd_distance.h measures the rows so). */
static void sr_leaf_append(sr_search_tree* t, struct sr_kd_node* leaf, long long node, const double* x) {
  double* block = t->points + leaf->block * (SR_LEAF * SR_D);
  int k, r = leaf->n++;
  for (k = 0; k < SR_D; ++k) block[k * SR_LEAF + r] = x[k];
  t->perm[leaf->block * SR_LEAF + r] = node;
  sr_box_add(leaf, x);
}

/* The axis along which the rows idx[0..count) spread widest. */
static int sr_widest(const sr_search_tree* t, const long long* idx, long long count) {
  double lo[SR_D], hi[SR_D];
  long long i;
  int k, axis = 0;
  for (k = 0; k < SR_D; ++k) { lo[k] = INFINITY; hi[k] = -INFINITY; }
  for (i = 0; i < count; ++i) {
    const double* x = t->scaled + idx[i] * SR_D;
    for (k = 0; k < SR_D; ++k) {
      if (x[k] < lo[k]) lo[k] = x[k];
      if (x[k] > hi[k]) hi[k] = x[k];
    }
  }
  for (k = 1; k < SR_D; ++k)
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  return axis;
}

/* Reorder idx so that idx[m] holds the m-th smallest scaled coordinate on `axis`, smaller or
   equal ones before it and larger or equal ones after it (quickselect). */
static void sr_select(const sr_search_tree* t, long long* idx, long long n, long long m, int axis) {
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

/* Make leaf `id` hold the `count` nodes idx[0..count) (its rows, or all nodes in a rebuild):
   while there are more than `leaf_rows`, it becomes an inner node split at the median of the
   rows' widest spread (the left child keeps its block).  Splitting the rows' own box rather than
   the node's cell (the box cut by the splits above) leaves the search fewer nodes and rows to
   visit.  Boxes are computed bottom up: a leaf's from its rows, an inner node's as the union of
   its children's. */
static void sr_kd_fill(sr_search_tree* t, long long id, long long* idx, long long count, long long leaf_rows) {
  struct sr_kd_node *n = t->kd + id, *left, *right;
  long long i, m = count / 2, r;
  int k, axis;
  if (count <= leaf_rows) {
    n->n = 0;
    sr_box_reset(n);
    for (i = 0; i < count; ++i) sr_leaf_append(t, n, idx[i], t->scaled + idx[i] * SR_D);
    return;
  }
  n->axis = axis = sr_widest(t, idx, count);
  sr_select(t, idx, count, m, axis);
  n->split = t->scaled[idx[m] * SR_D + axis];
  r = sr_new_leaf(t);
  ++t->kd_used;                  /* the left child, r + 1 */
  n->right = r;
  right = t->kd + r;
  left = right + 1;
  *left = *n;
  left->right = -1;
  n->block = -1;
  n->n = 0;
  sr_kd_fill(t, r + 1, idx, m, leaf_rows);
  sr_kd_fill(t, r, idx + m, count - m, leaf_rows);
  for (k = 0; k < SR_D; ++k) {
    n->box_lo[k] = left->box_lo[k] < right->box_lo[k] ? left->box_lo[k] : right->box_lo[k];
    n->box_hi[k] = left->box_hi[k] > right->box_hi[k] ? left->box_hi[k] : right->box_hi[k];
  }
}

/* The distinct ones of nodes [0, count) (their scaled rows written, first[] set) into a balanced
   tree. */
static void sr_kd_rebuild(sr_search_tree* t, long long count) {
  long long i, m = 0;
  for (i = 0; i < count; ++i)
    if (t->first[i] == i) t->order[m++] = i;
  t->kd_used = t->blocks_used = 0;
  t->root = sr_new_leaf(t);
  sr_kd_fill(t, t->root, t->order, m, SR_BUILD_LEAF);
  t->rebuild_at = 4 * m > SR_FIRST_REBUILD ? 4 * m : SR_FIRST_REBUILD;
}

/* Node i (its scaled row written) into the tree: down to its leaf, split if it overflows. */
static void sr_kd_insert(sr_search_tree* t, long long i) {
  const double* x = t->scaled + i * SR_D;
  long long id = t->root, k, idx[SR_LEAF + 1];
  struct sr_kd_node* n;
  while (t->kd[id].right >= 0) {
    n = t->kd + id;
    sr_box_add(n, x);
    id = x[n->axis] < n->split ? n->right + 1 : n->right;
  }
  n = t->kd + id;
  if (n->n < SR_LEAF) { sr_leaf_append(t, n, i, x); return; }
  for (k = 0; k < SR_LEAF; ++k) idx[k] = t->perm[n->block * SR_LEAF + k];
  idx[SR_LEAF] = i;
  sr_kd_fill(t, id, idx, SR_LEAF + 1, SR_LEAF / 2 + 1);
}

/* Depth first, the nearer child (by its bounding box) first; a node is skipped if its box is
   farther than the best so far, box_d2 being its distance (ties are searched: the lower node
   index wins them). */
static void sr_kd_search(const sr_search_tree* t, long long id, double box_d2, const double* x,
                         long long* best, double* best_d2) {
  const struct sr_kd_node *n = t->kd + id, *right;
  double dl, dr;
  if (box_d2 > *best_d2) return;
  if (n->right < 0) {
    sr_scan_rows(t->points + n->block * (SR_LEAF * SR_D), SR_LEAF, n->n, x, t->perm + n->block * SR_LEAF,
                 best, best_d2);
    return;
  }
  right = t->kd + n->right;
  sr_box_dist2_both(right[1].box_lo, right[1].box_hi, right->box_lo, right->box_hi, x, &dl, &dr);
  if (dl <= dr) {
    sr_kd_search(t, n->right + 1, dl, x, best, best_d2);
    sr_kd_search(t, n->right, dr, x, best, best_d2);
  } else {
    sr_kd_search(t, n->right, dr, x, best, best_d2);
    sr_kd_search(t, n->right + 1, dl, x, best, best_d2);
  }
}

/* Nearest node to x (unscaled), ties to the lowest index; returns it (-1 if there is none) and
   its distance in *dist.  The search starts from node `best` if it is >= 0 (any node: the closer
   to x, the more of the tree is pruned), else from the distance `bound` (INFINITY for none): a
   node is then found only if it is closer than that. */
static long long sr_nearest(const sr_search_tree* t, const double* scale, const double* x, long long best,
                            double bound, double* dist) {
  double xs[SR_D], d2;
  int k;
  for (k = 0; k < SR_D; ++k) xs[k] = x[k] * scale[k];
  d2 = best >= 0 ? sr_dist2(t->scaled + best * SR_D, xs) : bound * bound;
  if (t->root >= 0) {
    const struct sr_kd_node* root = t->kd + t->root;
    sr_kd_search(t, t->root, sr_box_dist2(root->box_lo, root->box_hi, xs), xs, &best, &d2);
  }
  *dist = sqrt(d2);
  return best;
}

/* Node i's first twin (the lowest node whose scaled row is bit for bit node i's), from the table of
   the distinct rows of nodes [0, i), to which node i is added if it has none (then it is its own);
   node i itself for a tree without the table. */
static long long sr_first_twin(sr_search_tree* t, long long i) {
  const unsigned char* row = (const unsigned char*)(t->scaled + i * SR_D);
  unsigned long long h = 1469598103934665603ULL, slot;
  size_t b;
  if (t->row_slots <= 0) return i;
  for (b = 0; b < sizeof(double) * SR_D; ++b) h = (h ^ row[b]) * 1099511628211ULL;    /* FNV-1a */
  for (slot = h & (unsigned long long)(t->row_slots - 1);; slot = (slot + 1) & (unsigned long long)(t->row_slots - 1)) {
    long long j = t->rows_seen[slot];
    if (j < 0) {
      t->rows_seen[slot] = i;
      return i;
    }
    if (memcmp(t->scaled + j * SR_D, row, sizeof(double) * SR_D) == 0) return j;
  }
}

/* Scale node i's row and find its first twin and rank (the distinct rows before it: t->distinct);
   1 if it is its row's first. */
static int sr_scale_row(sr_search_tree* t, long long i, const double* scale) {
  int k;
  for (k = 0; k < SR_D; ++k) t->scaled[i * SR_D + k] = t->nodes[i * SR_D + k] * scale[k];
  t->first[i] = sr_first_twin(t, i);
  if (t->row_slots > 0) t->rank[i] = t->first[i] == i ? t->distinct : t->rank[t->first[i]];
  return t->first[i] == i;
}

/* Scale the nodes added since the last call and put those that are their row's first in the k-d
   tree. */
static void sr_index_new_nodes(sr_search_tree* t, const double* scale) {
  for (; t->indexed < t->count; ++t->indexed) {
    long long i = t->indexed;
    if (!sr_scale_row(t, i, scale)) continue;
    if (t->root >= 0 && t->distinct < t->rebuild_at) sr_kd_insert(t, i);
    else sr_kd_rebuild(t, i + 1);
    ++t->distinct;
  }
}

/* For each of the n rows of `queries` (unscaled nodes), the nearest of t's nodes [0, count) closer
   than `bound` (Eq. 21, scaled coordinates; ties to the lowest index): index[i], -1 if none is,
   and its distance dist[i].  The tree connection's close cross-tree pairs after a search
   (planner/path/connect.py): one balanced k-d tree over t's nodes, built here, then the queries. */
SR_EXPORT void SR_FN(nearest_within)(sr_search_tree* t, const double* scale, const double* queries, long long n,
                                     double bound, long long* index, double* dist) {
  long long i;
  for (i = 0; i < t->row_slots; ++i) t->rows_seen[i] = -1;
  t->distinct = 0;
  for (i = 0; i < t->count; ++i) t->distinct += sr_scale_row(t, i, scale);
  t->indexed = t->count;
  t->root = -1;
  if (t->count > 0) sr_kd_rebuild(t, t->count);
  for (i = 0; i < n; ++i) index[i] = sr_nearest(t, scale, queries + i * SR_D, -1, bound, dist + i);
}

/* ---- extension and edge validity ---- */

/* CasADi writes the S x D matrix column-major; edges are stored row-major (state after state). */
static void sr_store_states(const double* colmajor, double* rows) {
  int s, k;
  for (s = 0; s < SR_S; ++s)
    for (k = 0; k < SR_D; ++k) rows[s * SR_D + k] = colmajor[k * SR_S + s];
}

/* The propagations of every combination from node `index` (at `near`) of tree t, in its slot of
   the kept expansions (computed there unless the slot holds that node); *out is NULL if the tree
   keeps none.  Returns 1 if a generated function failed (the slot is then left empty). */
static int sr_kept_expansion(const sr_search_params* P, sr_search_tree* t, long long index,
                             const double* near, const double** out) {
  const long long per = (long long)SR_S * SR_D;
  long long slot, c;
  double* kept;
  *out = 0;
  if (t->expansion_slots <= 0) return 0;
  slot = (t->row_slots > 0 ? t->rank[index] : index) % t->expansion_slots;
  kept = t->expansions + slot * P->n_combos * per;
  if (t->expansion_node[slot] != index) {
    t->expansion_node[slot] = -1;
    /* SR_CHUNK at a time, as without the slots: the lane groups fall where they would. */
    for (c = 0; c < P->n_combos; c += SR_CHUNK) {
      long long used = P->n_combos - c < SR_CHUNK ? P->n_combos - c : SR_CHUNK;
      if (SR_FN(propagate_lanes)(near, P->combos + c * SR_NJ, used, t->dt, kept + c * per)) return 1;
    }
    t->expansion_node[slot] = index;
  } else {
    t->expansions_reused++;
  }
  *out = kept;
  return 0;
}

/* One extension from node `index` of tree t (at `near`) toward `seed`: its states and torque. */
static int sr_extend(const sr_search_params* P, sr_search_tree* t, long long index, const double* near,
                     const double* seed, double* states, double* torque) {
  casadi_real w[SR_W], out[SR_S * SR_D];
  casadi_int iw[SR_IW];
  const casadi_real* arg[SR_ARG];
  casadi_real* res[SR_RES];
  int i;
  for (i = 0; i < SR_ARG; ++i) arg[i] = 0;
  for (i = 0; i < SR_RES; ++i) res[i] = 0;
  if (P->extension == 0) {
    arg[0] = near; arg[1] = seed; arg[2] = t->gains;
    res[0] = out; res[1] = torque;
    if (SR_FN(extend_pvm)(arg, res, iw, w, 0)) return 1;
    sr_store_states(out, states);
  } else if (P->extension == 2) {
    if (SR_FN(extend_pvm_lanes)(1, near, seed, t->gains, states, torque)) return 1;
  } else {
    /* The combinations SR_CHUNK at a time through lanes.c (which takes them in lane groups), or
       read from the node's kept expansion; the first closest is kept. */
    double best = INFINITY, group[SR_CHUNK * SR_S * SR_D];
    const double* kept;
    long long c, k, l;
    if (sr_kept_expansion(P, t, index, near, &kept)) return 1;
    for (c = 0; c < P->n_combos; c += SR_CHUNK) {
      long long used = P->n_combos - c < SR_CHUNK ? P->n_combos - c : SR_CHUNK;
      const double* chunk = kept ? kept + c * SR_S * SR_D : group;
      if (!kept && SR_FN(propagate_lanes)(near, P->combos + c * SR_NJ, used, t->dt, group)) return 1;
      for (l = 0; l < used; ++l) {
        const double* last = chunk + (l * SR_S + SR_S - 1) * SR_D;
        double d2 = 0.0;
        for (k = 0; k < SR_D; ++k) {
          double diff = (last[k] - seed[k]) * P->scale[k];
          d2 += diff * diff;
        }
        if (d2 < best) {
          best = d2;
          memcpy(states, chunk + l * SR_S * SR_D, sizeof(double) * SR_S * SR_D);
          for (k = 0; k < SR_NJ; ++k) torque[k] = P->combos[(c + l) * SR_NJ + k];
        }
      }
    }
  }
  return 0;
}

static int sr_valid_edge(const sr_search_params* P, const double* start, const double* states) {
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
  if (SR_FN(valid_configurations)(1, cfg + SR_S * SR_C, P->com, P->limits, P->obstacles, P->n_obst,
                                    P->sat_half, &ok) || ok < 0.5) return 0;
  for (s = 0; s < SR_S; ++s)
    for (j = 1; j <= m; ++j) {
      if (s == SR_S - 1 && j == m) continue;   /* the new node, checked above */
      for (k = 0; k < SR_C; ++k)
        dense[k] = cfg[s * SR_C + k] + ((double)j / m) * (cfg[(s + 1) * SR_C + k] - cfg[s * SR_C + k]);
      if (SR_FN(valid_configurations)(1, dense, P->com, P->limits, P->obstacles, P->n_obst,
                                        P->sat_half, &ok) || ok < 0.5) return 0;
    }
  return 1;
}

/* Does the new node get closer to the target than near was, by the fraction P->min_progress of
   its distance (near and target given by their scaled rows)?  A connection step that does not
   would start a chase: the two trees growing side by side at a constant distance, node after node. */
static int sr_progress(const sr_search_params* P, const double* near_scaled, const double* node,
                       const double* target_scaled) {
  double ns[SR_D], keep = 1.0 - P->min_progress;
  int k;
  for (k = 0; k < SR_D; ++k) ns[k] = node[k] * P->scale[k];
  return sr_dist2(ns, target_scaled) <= keep * keep * sr_dist2(near_scaled, target_scaled);
}

/* One extension of a tree, in three stages, so that the two trees' random-seed extensions can run
   back to back (the same result as one tree after the other). */
typedef struct {
  const double* seed;
  long long target;                 /* >= 0: a connection step toward this node of the other tree */
  long long near;                   /* -1: skipped */
  long long added;                  /* the new node, -1 if none */
  double states[SR_S * SR_D], torque[SR_NJ];
} sr_step;

/* The nearest node to the seed.  A connection step from the same node toward the same target as
   this tree's previous one would repeat it exactly (the extension is deterministic), so it is
   skipped.  hint >= 0 is a node of `tree` close to the seed (for a connection step, its end of
   the closest pair), where the nearest-node search starts. */
static void sr_step_start(const sr_search_params* P, sr_search_tree* tree, sr_step* step,
                          const double* seed, long long target, long long hint, sr_search_state* st) {
  double dist;
  step->seed = seed;
  step->target = target;
  step->near = sr_nearest(tree, P->scale, seed, hint, INFINITY, &dist);
  if (target >= 0) {
    if (step->near == tree->last_near && target == tree->last_target) {
      st->repeats++;
      step->near = -1;
      return;
    }
    tree->last_near = step->near;
    tree->last_target = target;
  }
  st->attempts++;
}

static int sr_step_extend(const sr_search_params* P, sr_search_tree* tree, sr_step* step) {
  if (step->near < 0) return 0;
  return sr_extend(P, tree, step->near, tree->nodes + step->near * SR_D, step->seed, step->states, step->torque);
}

/* The two trees' random-seed extensions of one iteration: in one lane call with PVM in SIMD lanes,
   else one after the other.  Each lane's result is the one a call of its own gives (the lanes do
   not mix), unless an angle beyond lane_math.h's range sends the pair to libm together. */
static int sr_steps_extend(const sr_search_params* P, sr_search_tree** trees, sr_step* steps) {
  double x0[2 * SR_D], seed[2 * SR_C], gains[2 * 6], states[2 * SR_S * SR_D], torque[2 * SR_NJ];
  int t, rc;
  if (P->extension != 2 || steps[0].near < 0 || steps[1].near < 0) {
    for (t = 0; t < 2; ++t)
      if ((rc = sr_step_extend(P, trees[t], steps + t))) return rc;
    return 0;
  }
  for (t = 0; t < 2; ++t) {
    memcpy(x0 + t * SR_D, trees[t]->nodes + steps[t].near * SR_D, sizeof(double) * SR_D);
    memcpy(seed + t * SR_C, steps[t].seed, sizeof(double) * SR_C);
    memcpy(gains + t * 6, trees[t]->gains, sizeof(double) * 6);
  }
  if (SR_FN(extend_pvm_lanes)(2, x0, seed, gains, states, torque)) return 1;
  for (t = 0; t < 2; ++t) {
    memcpy(steps[t].states, states + t * SR_S * SR_D, sizeof(double) * SR_S * SR_D);
    memcpy(steps[t].torque, torque + t * SR_NJ, sizeof(double) * SR_NJ);
  }
  return 0;
}

/* Add a node (the last of its edge's states) to tree t with its parent, edge and torque; then keep
   the closest pair up to date: only a node closer than the best pair matters, so the query of the
   other tree is bounded by it.  Returns the node's index, or -1 if the tree is full. */
static long long sr_add_node(const sr_search_params* P, sr_search_tree* tree, const sr_search_tree* other,
                             int t, long long parent, const double* states, const double* torque,
                             sr_search_state* st) {
  const double* node = states + (SR_S - 1) * SR_D;
  long long i, j;
  double dist;
  if (tree->count >= tree->capacity) return -1;
  i = tree->count++;
  memcpy(tree->nodes + i * SR_D, node, sizeof(double) * SR_D);
  memcpy(tree->edges + i * SR_S * SR_D, states, sizeof(double) * SR_S * SR_D);
  memcpy(tree->torques + i * SR_NJ, torque, sizeof(double) * SR_NJ);
  tree->parent[i] = parent;
  sr_index_new_nodes(tree, P->scale);
  /* A twin cannot come closer to the other tree than its first did: every pair of the first with
     a node of the other tree was measured, at whichever of the two came later. */
  if (other == 0 || tree->first[i] != i) return i;
  j = sr_nearest(other, P->scale, node, -1, st->best, &dist);
  if (j >= 0 && dist < st->best) {
    st->best = dist;
    st->pair[t] = i;
    st->pair[1 - t] = j;
  }
  return i;
}

/* Add the new node if its edge is valid (and a connection step made progress). */
static int sr_step_finish(const sr_search_params* P, sr_search_tree* tree, sr_search_tree* other,
                          int t, sr_step* step, sr_search_state* st) {
  const double* node = step->states + (SR_S - 1) * SR_D;
  long long near = step->near;
  step->added = -1;
  if (near < 0) return 0;
  if (!sr_valid_edge(P, tree->nodes + near * SR_D, step->states)) { st->rejected++; return 0; }
  if (step->target >= 0 &&
      !sr_progress(P, tree->scaled + near * SR_D, node, other->scaled + step->target * SR_D)) {
    st->stalled++;
    return 0;
  }
  step->added = sr_add_node(P, tree, other, t, near, step->states, step->torque, st);
  return step->added < 0 ? 2 : 0;
}

/* ---- the connection variants (docs/design.md, section 3.13) ---- */

/* One tree's connection step toward the other tree's end of the closest pair: one extension (the
   paper's), then, with connect_steps > 1, further extensions from the node just added toward the
   same target while each is valid and makes progress (RRT-Connect's connect, through the
   dynamics), at most connect_steps in all. */
static int sr_connect(const sr_search_params* P, sr_search_tree** trees, int t, sr_step* step,
                      sr_search_state* st) {
  sr_search_tree *tree = trees[t], *other = trees[1 - t];
  long long target = st->pair[1 - t], k;
  int rc;
  sr_step_start(P, tree, step, other->nodes + target * SR_D, target, st->pair[t], st);
  if ((rc = sr_step_extend(P, tree, step))) return rc;
  if ((rc = sr_step_finish(P, tree, other, t, step, st))) return rc;
  for (k = 1; k < P->connect_steps && step->added >= 0; ++k) {
    step->near = step->added;
    st->attempts++;
    st->connect_more++;
    if ((rc = sr_step_extend(P, tree, step))) return rc;
    if ((rc = sr_step_finish(P, tree, other, t, step, st))) return rc;
  }
  return 0;
}

/* The shooting problem (shoot.c) from tree 0's end of the closest pair to tree 1's, once per pair,
   only within shoot_radius and only if the satellite angles' difference, which the bridge does not
   aim at, leaves room for it.  The bridge's nodes join tree 0, each with its edge and torque, if it
   ends within shoot_accept of the pair's distance and every edge is valid (else nothing is added). */
static int sr_shoot_pair(const sr_search_params* P, sr_search_tree** trees, sr_search_state* st) {
  double u[SR_SHOOT_MAX_STEPS * SR_NJ], states[SR_SHOOT_MAX_STEPS * SR_S * SR_D], residual, end[SR_D];
  double target[SR_D], dist2;
  long long a = st->pair[0], b = st->pair[1], k, parent;
  int rc;
  if (st->best > P->shoot_radius || (a == st->shot_pair[0] && b == st->shot_pair[1])) return 0;
  if (fabs(trees[0]->scaled[a * SR_D] - trees[1]->scaled[b * SR_D]) >= P->shoot_accept * st->best) return 0;
  st->shot_pair[0] = a;
  st->shot_pair[1] = b;
  st->shots++;
  rc = SR_FN(shoot)(trees[0]->nodes + a * SR_D, trees[1]->nodes + b * SR_D, P->scale, P->max_torque,
                    P->shoot_steps, P->shoot_iterations, trees[0]->dt, u, states, &residual);
  if (rc) return rc == 3 ? 3 : 1;
  for (k = 0; k < SR_D; ++k) {
    end[k] = states[(P->shoot_steps * SR_S - 1) * SR_D + k] * P->scale[k];
    target[k] = trees[1]->scaled[b * SR_D + k];
  }
  dist2 = sr_dist2(end, target);
  if (!(dist2 <= P->shoot_accept * P->shoot_accept * st->best * st->best)) return 0;
  for (k = 0; k < P->shoot_steps; ++k)
    if (!sr_valid_edge(P, k == 0 ? trees[0]->nodes + a * SR_D : states + (k * SR_S - 1) * SR_D,
                       states + k * SR_S * SR_D)) { st->rejected++; return 0; }
  parent = a;
  for (k = 0; k < P->shoot_steps; ++k)
    if ((parent = sr_add_node(P, trees[0], trees[1], 0, parent, states + k * SR_S * SR_D, u + k * SR_NJ,
                              st)) < 0) return 2;
  st->shots_accepted++;
  return 0;
}

/* Iterations [first, first + count) of the main loop.  samples[t] holds one random seed (D
   numbers, and the bias number if sample_stride is D + 1) per iteration that is not a connection
   iteration, in order.  Returns 0, or 1 if a generated function failed, 2 if a tree's capacity was
   exceeded, 3 for shoot_steps outside 1 .. SR_SHOOT_MAX_STEPS. */
SR_EXPORT int SR_FN(grow_birrt)(const sr_search_params* P, sr_search_tree* t0,
                                             sr_search_tree* t1, sr_search_state* st,
                                             long long first, long long count, const double* samples0,
                                             const double* samples1) {
  sr_search_tree* trees[2];
  const double* samples[2];
  sr_step steps[2];
  long long it;
  int t, rc;
  trees[0] = t0; trees[1] = t1;
  samples[0] = samples0; samples[1] = samples1;
  sr_index_new_nodes(t0, P->scale);     /* the roots, on the first call */
  sr_index_new_nodes(t1, P->scale);
  for (it = first; it < first + count; ++it) {
    if ((it + 1) % P->connect_every == 0) {
      if (P->shoot_steps > 0 && (rc = sr_shoot_pair(P, trees, st))) return rc;
      /* Each tree toward the other's end of the closest pair, which tree 0's step may change. */
      for (t = 0; t < 2; ++t)
        if ((rc = sr_connect(P, trees, t, steps + t, st))) return rc;
    } else {
      /* Random seeds: tree 1's step does not depend on tree 0's, so both extensions run first.
         The result is the same as one tree after the other.  A biased sample (its extra number
         b >= 0) is instead the other tree's node floor(b x count), of the nodes it had when the
         iteration began. */
      for (t = 0; t < 2; ++t) {
        const double* seed_t = samples[t];
        if (P->sample_stride > SR_D && samples[t][SR_D] >= 0.0) {
          seed_t = trees[1 - t]->nodes + (long long)(samples[t][SR_D] * trees[1 - t]->count) * SR_D;
          st->biased++;
        }
        sr_step_start(P, trees[t], steps + t, seed_t, -1, -1, st);
        samples[t] += P->sample_stride;
      }
      if ((rc = sr_steps_extend(P, trees, steps))) return rc;
      for (t = 0; t < 2; ++t)
        if ((rc = sr_step_finish(P, trees[t], trees[1 - t], t, steps + t, st))) return rc;
    }
  }
  return 0;
}

/* The RRT PVM baseline: one tree from the start, a random seed every iteration (samples: D
   numbers per iteration); st->pair[0] tracks the node of least Cartesian distance to the goal
   pose, D = xi1 |tip - goal| + xi2 |tip angle - goal angle| (paper Eq. 35), st->best its D.
   goal = (x, y, angle, xi1, xi2). */
SR_EXPORT int SR_FN(grow_rrt)(const sr_search_params* P, sr_search_tree* tree,
                                           sr_search_state* st, long long count, const double* samples,
                                           const double* goal) {
  casadi_real w[SR_W], tip[3];
  casadi_int iw[SR_IW];
  const casadi_real* arg[SR_ARG];
  casadi_real* res[SR_RES];
  sr_step step;
  long long it;
  int i, rc;
  for (i = 0; i < SR_ARG; ++i) arg[i] = 0;
  for (i = 0; i < SR_RES; ++i) res[i] = 0;
  sr_index_new_nodes(tree, P->scale);
  for (it = 0; it < count; ++it, samples += SR_D) {
    sr_step_start(P, tree, &step, samples, -1, -1, st);
    if ((rc = sr_step_extend(P, tree, &step))) return rc;
    if ((rc = sr_step_finish(P, tree, 0, 0, &step, st))) return rc;
    if (step.added >= 0) {
      const double* node = tree->nodes + step.added * SR_D;
      double dang, d;
      arg[0] = node; arg[1] = node + 1; arg[2] = P->com; res[0] = tip;
      if (SR_FN(tip_pose)(arg, res, iw, w, 0)) return 1;
      dang = remainder(tip[2] - goal[2], 2.0 * M_PI);
      d = goal[3] * hypot(tip[0] - goal[0], tip[1] - goal[1]) + goal[4] * fabs(dang);
      if (d < st->best) { st->best = d; st->pair[0] = step.added; }
    }
  }
  return 0;
}

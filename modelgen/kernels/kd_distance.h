/* The squared distances of search.c's k-d trees: between two scaled nodes, from a node to a box,
   and from a query to a leaf's rows, in SR_D (even) coordinates, of which the first SR_CP are the
   configuration's rounded down to a pair.  Include after defining SR_D and SR_CP.

   Every one is summed in the same order: two lanes (the even and the odd coordinates), each in
   sequence, then the two lanes.  A box's distance then never exceeds that of a row inside it,
   rounding included (every rounded difference, square and sum is monotone, and the float bounds
   lie outside the rows), so pruning by it is exact; and every build computes the same doubles,
   so the trees do not depend on the instructions (tests/planner/search/test_kernel.py).

   - A pair of coordinates in an SSE2 register (the two lanes), or in plain C without SSE2: a
     box then needs no branches (they would be mispredicted half the time).
   - A leaf's rows are stored coordinate by coordinate (a block holds SR_D runs of SR_LEAF), so
     that SR_ROWS rows are measured at once, one row a register lane: 4 with AVX, 2 with SSE2,
     1 in plain C.  Each row's even and odd sums are then separate registers, added in the same
     order as above.
   - With AVX, both children of a k-d node are measured in one register, a pair of coordinates
     of each in its halves. */
#ifndef SR_KD_DISTANCE_H
#define SR_KD_DISTANCE_H

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__AVX__) && defined(__SSE2__)
#define SR_KD_AVX 1
#include <immintrin.h>
#endif

/* ---- a pair of coordinates in two lanes ---- */
#if defined(__SSE2__)
typedef __m128d sr_lanes;
static sr_lanes sr_lanes_zero(void) { return _mm_setzero_pd(); }
static double sr_lanes_total(sr_lanes v) { return _mm_cvtsd_f64(_mm_add_sd(v, _mm_unpackhi_pd(v, v))); }
/* acc + (a - b)^2 over coordinates k, k + 1 */
static sr_lanes sr_add_diff2(sr_lanes acc, const double* a, const double* b, int k) {
  __m128d e = _mm_sub_pd(_mm_loadu_pd(a + k), _mm_loadu_pd(b + k));
  return _mm_add_pd(acc, _mm_mul_pd(e, e));
}
/* Two floats as two doubles (exactly). */
static __m128d sr_load_floats(const float* f) {
  return _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64((const __m128i*)f)));
}
/* acc + (x's distance to [lo, hi])^2 over coordinates k, k + 1 */
static sr_lanes sr_add_gap2(sr_lanes acc, const float* lo, const float* hi, const double* x, int k) {
  __m128d xv = _mm_loadu_pd(x + k);
  __m128d below = _mm_sub_pd(sr_load_floats(lo + k), xv), above = _mm_sub_pd(xv, sr_load_floats(hi + k));
  __m128d e = _mm_max_pd(_mm_max_pd(below, above), _mm_setzero_pd());
  return _mm_add_pd(acc, _mm_mul_pd(e, e));
}
#else
typedef struct { double v[2]; } sr_lanes;
static sr_lanes sr_lanes_zero(void) { sr_lanes z = {{0.0, 0.0}}; return z; }
static double sr_lanes_total(sr_lanes v) { return v.v[0] + v.v[1]; }
static sr_lanes sr_add_diff2(sr_lanes acc, const double* a, const double* b, int k) {
  int j;
  for (j = 0; j < 2; ++j) acc.v[j] += (a[k + j] - b[k + j]) * (a[k + j] - b[k + j]);
  return acc;
}
static sr_lanes sr_add_gap2(sr_lanes acc, const float* lo, const float* hi, const double* x, int k) {
  int j;
  for (j = 0; j < 2; ++j) {
    double l = lo[k + j], h = hi[k + j];
    double e = x[k + j] < l ? l - x[k + j] : (x[k + j] > h ? x[k + j] - h : 0.0);
    acc.v[j] += e * e;
  }
  return acc;
}
#endif

/* Squared distance between two scaled nodes. */
static double sr_dist2(const double* a, const double* b) {
  sr_lanes acc = sr_lanes_zero();
  int k;
  for (k = 0; k < SR_D; k += 2) acc = sr_add_diff2(acc, a, b, k);
  return sr_lanes_total(acc);
}

/* Squared distance from x to the box [lo, hi], 0 inside: no row in it can be closer. */
static double sr_box_dist2(const float* lo, const float* hi, const double* x) {
  sr_lanes acc = sr_lanes_zero();
  int k;
  for (k = 0; k < SR_D; k += 2) acc = sr_add_gap2(acc, lo, hi, x, k);
  return sr_lanes_total(acc);
}

/* Both boxes' distances, *d0 to [lo0, hi0] and *d1 to [lo1, hi1]: with AVX in one register, the
   first box's pair of lanes in its lower half (the same sums as sr_box_dist2). */
static void sr_box_dist2_both(const float* lo0, const float* hi0, const float* lo1, const float* hi1,
                              const double* x, double* d0, double* d1) {
#if defined(SR_KD_AVX)
  __m256d acc = _mm256_setzero_pd();
  __m128d lower, upper;
  int k;
  for (k = 0; k < SR_D; k += 2) {
    __m256d xv = _mm256_broadcast_pd((const __m128d*)(x + k));
    __m256d l = _mm256_set_m128d(sr_load_floats(lo1 + k), sr_load_floats(lo0 + k));
    __m256d h = _mm256_set_m128d(sr_load_floats(hi1 + k), sr_load_floats(hi0 + k));
    __m256d e = _mm256_max_pd(_mm256_max_pd(_mm256_sub_pd(l, xv), _mm256_sub_pd(xv, h)), _mm256_setzero_pd());
    acc = _mm256_add_pd(acc, _mm256_mul_pd(e, e));
  }
  lower = _mm256_castpd256_pd128(acc);
  upper = _mm256_extractf128_pd(acc, 1);
  *d0 = sr_lanes_total(lower);
  *d1 = sr_lanes_total(upper);
#else
  *d0 = sr_box_dist2(lo0, hi0, x);
  *d1 = sr_box_dist2(lo1, hi1, x);
#endif
}

/* ---- a leaf's rows, SR_ROWS at a time ----
   sr_rows_diff2(acc, p, x): acc + (p[r] - x)^2 in row r's lane; sr_rows_sum(a, b): a + b lane by
   lane; sr_rows_any_within(v, bound): whether some lane is not above bound (a NaN lane is). */
#if defined(SR_KD_AVX)
#define SR_ROWS 4
typedef __m256d sr_rows;
static sr_rows sr_rows_zero(void) { return _mm256_setzero_pd(); }
static sr_rows sr_rows_diff2(sr_rows acc, const double* p, double x) {
  __m256d e = _mm256_sub_pd(_mm256_loadu_pd(p), _mm256_set1_pd(x));
  return _mm256_add_pd(acc, _mm256_mul_pd(e, e));
}
static sr_rows sr_rows_sum(sr_rows a, sr_rows b) { return _mm256_add_pd(a, b); }
static int sr_rows_any_within(sr_rows v, double bound) {
  return _mm256_movemask_pd(_mm256_cmp_pd(v, _mm256_set1_pd(bound), _CMP_NGT_UQ)) != 0;
}
static void sr_rows_store(double* out, sr_rows v) { _mm256_storeu_pd(out, v); }
#elif defined(__SSE2__)
#define SR_ROWS 2
typedef __m128d sr_rows;
static sr_rows sr_rows_zero(void) { return _mm_setzero_pd(); }
static sr_rows sr_rows_diff2(sr_rows acc, const double* p, double x) {
  __m128d e = _mm_sub_pd(_mm_loadu_pd(p), _mm_set1_pd(x));
  return _mm_add_pd(acc, _mm_mul_pd(e, e));
}
static sr_rows sr_rows_sum(sr_rows a, sr_rows b) { return _mm_add_pd(a, b); }
static int sr_rows_any_within(sr_rows v, double bound) { return _mm_movemask_pd(_mm_cmpngt_pd(v, _mm_set1_pd(bound))) != 0; }
static void sr_rows_store(double* out, sr_rows v) { _mm_storeu_pd(out, v); }
#else
#define SR_ROWS 1
typedef double sr_rows;
static sr_rows sr_rows_zero(void) { return 0.0; }
static sr_rows sr_rows_diff2(sr_rows acc, const double* p, double x) { return acc + (*p - x) * (*p - x); }
static sr_rows sr_rows_sum(sr_rows a, sr_rows b) { return a + b; }
static int sr_rows_any_within(sr_rows v, double bound) { return !(v > bound); }
static void sr_rows_store(double* out, sr_rows v) { *out = v; }
#endif

/* A row of node `node` at distance d2 from the query: the best so far if it is closer, or as close
   and of a lower node (ties go to the lower index, so the answer does not depend on the order in
   which the rows are measured). */
static void sr_consider(long long node, double d2, long long* best, double* best_d2) {
  if (d2 < *best_d2 || (d2 == *best_d2 && node < *best)) { *best_d2 = d2; *best = node; }
}

/* The `n` rows of a leaf's block against x (coordinate k of row r at block[k * leaf + r], leaf a
   multiple of SR_ROWS; perm[r] row r's node), SR_ROWS at a time.  A group whose configuration
   part alone is farther than the best so far in every lane is skipped: none of its rows can be
   closer.  The lanes beyond n are measured and not considered. */
/* The rows' even and odd sums over the coordinate pairs [k0, k1) (rows at col[k * leaf]). */
static void sr_rows_pairs(sr_rows* even, sr_rows* odd, const double* col, int leaf, const double* x, int k0, int k1) {
  int k;
  for (k = k0; k < k1; k += 2) {
    *even = sr_rows_diff2(*even, col + k * leaf, x[k]);
    *odd = sr_rows_diff2(*odd, col + (k + 1) * leaf, x[k + 1]);
  }
}

static void sr_scan_rows(const double* block, int leaf, int n, const double* x, const long long* perm,
                         long long* best, double* best_d2) {
  int r0, r;
  for (r0 = 0; r0 < n; r0 += SR_ROWS) {
    sr_rows even = sr_rows_zero(), odd = sr_rows_zero();
    double d[SR_ROWS];
    sr_rows_pairs(&even, &odd, block + r0, leaf, x, 0, SR_CP);
    if (!sr_rows_any_within(sr_rows_sum(even, odd), *best_d2)) continue;
    sr_rows_pairs(&even, &odd, block + r0, leaf, x, SR_CP, SR_D);
    sr_rows_store(d, sr_rows_sum(even, odd));
    for (r = 0; r < SR_ROWS && r0 + r < n; ++r) sr_consider(perm[r0 + r], d[r], best, best_d2);
  }
}

#endif

/* NumPy's pairwise summation (numpy/_core/src/umath/loops_utils.h.src), of n numbers a[k * stride]:
   a kernel that mirrors a NumPy statement sums (a norm, a window's length) in NumPy's order, so
   that its doubles are the statement's to the last bit.  Included by postprocess.c,
   path3d.c and nearest3d.c. */
#ifndef SR_NUMPY_SUM_H
#define SR_NUMPY_SUM_H

static double pp_sum(const double* a, long long n, long long stride) {
  if (n < 8) {
    double res = 0.0;
    long long i;
    for (i = 0; i < n; ++i) res += a[i * stride];
    return res;
  } else if (n <= 128) {
    double r[8], res;
    long long i;
    int k;
    for (k = 0; k < 8; ++k) r[k] = a[k * stride];
    for (i = 8; i < n - (n % 8); i += 8)
      for (k = 0; k < 8; ++k) r[k] += a[(i + k) * stride];
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i * stride];
    return res;
  } else {
    long long n2 = n / 2;
    n2 -= n2 % 8;
    return pp_sum(a, n2, stride) + pp_sum(a + n2 * stride, n - n2, stride);
  }
}

#endif

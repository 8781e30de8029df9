/* Small vector helpers of the runtime, each summing in the order its Python twin does
 * (static inline: every room that uses one gets its own copy, the same code). */
#ifndef CVFMU_VECTOR_H
#define CVFMU_VECTOR_H

#include <math.h>

static inline double cvfmu_norm2(const double *x, int n)
{
    double r = 0.0;
    for (int i = 0; i < n; ++i)
        r += x[i] * x[i];
    return sqrt(r);
}

/* numpy's max(|x|, initial=0.0); NaN propagates */
static inline double cvfmu_max_abs(const double *x, int n)
{
    double r = 0.0;
    for (int i = 0; i < n; ++i) {
        double a = fabs(x[i]);
        if (a > r || isnan(a))
            r = a;
    }
    return r;
}

/* out = A x, A (rows x cols) row-major, products summed in column order */
static inline void cvfmu_matvec(int rows, int cols, const double *a, const double *x,
                                double *out)
{
    for (int i = 0; i < rows; ++i) {
        double acc = 0.0;
        for (int j = 0; j < cols; ++j)
            acc += a[i * cols + j] * x[j];
        out[i] = acc;
    }
}

/* x . y as numpy's dot (BLAS ddot) sums it: in order, each product fused with the sum */
static inline double cvfmu_dot(const double *x, const double *y, int n)
{
    double acc = 0.0;
    for (int i = 0; i < n; ++i)
        acc = fma(x[i], y[i], acc);
    return acc;
}

/* the rms norm of scipy's common.norm: sqrt(x . x) / sqrt(size) */
static inline double cvfmu_rms(const double *x, int n)
{
    double acc = cvfmu_dot(x, x, n);
    return sqrt(acc) / sqrt((double)n);
}

#endif

/* Small dense linear algebra for the cvfmu runtime; see cvfmu_linalg.h. C99, libm only. */
#include "cvfmu_linalg.h"

#include <float.h>
#include <math.h>

int cvfmu_chol_upper(int n, double *a)
{
    for (int j = 0; j < n; ++j) {
        double ajj = a[j * n + j];
        double dot = 0.0;  /* the pivot's dot product fused, in order, as BLAS ddot */
        for (int i = 0; i < j; ++i)
            dot = fma(a[i * n + j], a[i * n + j], dot);
        ajj -= dot;
        if (!(ajj > 0.0))  /* also refuses NaN, as LAPACK does */
            return j + 1;
        ajj = sqrt(ajj);
        a[j * n + j] = ajj;
        /* row j right of the pivot: (a_jk - sum_i r_ij r_ik) scaled by 1/r_jj (dpotf2) */
        double inv = 1.0 / ajj;
        for (int k = j + 1; k < n; ++k) {
            double s = 0.0;
            for (int i = 0; i < j; ++i)
                s += a[i * n + j] * a[i * n + k];
            a[j * n + k] = (a[j * n + k] - s) * inv;
        }
        for (int k = 0; k < j; ++k)
            a[j * n + k] = 0.0;
    }
    return 0;
}

/* One update b - x r of the triangular solves, fused or not as the BLAS trsm kernel behind
 * the Python reference's dpotrs rounds it: OpenBLAS fuses it on some x86-64 kernels and not
 * on others, so the native build probes the build machine's and says which
 * (cvfmu.native.build.trsm_fused; a source FMU compiled elsewhere fuses). */
#ifndef CVFMU_FUSED_TRSM
#define CVFMU_FUSED_TRSM 1
#endif
static double trsm_update(double b, double x, double r)
{
    return CVFMU_FUSED_TRSM ? fma(-x, r, b) : b - x * r;
}

void cvfmu_chol_solve(int n, const double *r, int nrhs, double *b)
{
    /* R^T Y = B, then R X = Y; each a column-by-column elimination that multiplies by the
     * reciprocal pivot, as the BLAS trsm kernels behind scipy's dpotrs do on x86-64
     * (bit-equal for n <= 2, checked in tests/native/test_native_runtime.py) */
    for (int c = 0; c < nrhs; ++c) {
        for (int i = 0; i < n; ++i) {
            double bi = b[i * nrhs + c] * (1.0 / r[i * n + i]);
            b[i * nrhs + c] = bi;
            for (int k = i + 1; k < n; ++k)
                b[k * nrhs + c] = trsm_update(b[k * nrhs + c], bi, r[i * n + k]);
        }
        for (int i = n - 1; i >= 0; --i) {
            double bi = b[i * nrhs + c] * (1.0 / r[i * n + i]);
            b[i * nrhs + c] = bi;
            for (int k = 0; k < i; ++k)
                b[k * nrhs + c] = trsm_update(b[k * nrhs + c], bi, r[k * n + i]);
        }
    }
}

void cvfmu_trsv_upper_t(int n, const double *r, double *x)
{
    for (int i = 0; i < n; ++i) {
        double s = x[i];
        for (int k = 0; k < i; ++k)
            s -= r[k * n + i] * x[k];
        x[i] = s / r[i * n + i];
    }
}

void cvfmu_trsv_upper(int n, const double *r, double *x)
{
    for (int i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (int k = i + 1; k < n; ++k)
            s -= r[i * n + k] * x[k];
        x[i] = s / r[i * n + i];
    }
}

int cvfmu_lu_factor(int n, double *a, int *piv)
{
    int info = 0;
    for (int j = 0; j < n; ++j) {
        int p = j;
        double big = fabs(a[j * n + j]);
        for (int i = j + 1; i < n; ++i)
            if (fabs(a[i * n + j]) > big) {
                big = fabs(a[i * n + j]);
                p = i;
            }
        piv[j] = p;
        if (a[p * n + j] == 0.0) {
            if (!info)
                info = j + 1;
            continue;
        }
        if (p != j)
            for (int k = 0; k < n; ++k) {
                double tmp = a[j * n + k];
                a[j * n + k] = a[p * n + k];
                a[p * n + k] = tmp;
            }
        double inv = 1.0 / a[j * n + j];
        for (int i = j + 1; i < n; ++i) {
            double l = a[i * n + j] * inv;
            a[i * n + j] = l;
            for (int k = j + 1; k < n; ++k)
                a[i * n + k] -= l * a[j * n + k];
        }
    }
    return info;
}

void cvfmu_lu_solve(int n, const double *lu, const int *piv, double *b)
{
    for (int j = 0; j < n; ++j)
        if (piv[j] != j) {
            double tmp = b[j];
            b[j] = b[piv[j]];
            b[piv[j]] = tmp;
        }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < i; ++k)
            b[i] -= lu[i * n + k] * b[k];
    for (int i = n - 1; i >= 0; --i) {
        for (int k = i + 1; k < n; ++k)
            b[i] -= lu[i * n + k] * b[k];
        b[i] /= lu[i * n + i];
    }
}

int cvfmu_svd_jacobi(int rows, int cols, double *x, double *v, double *s)
{
    for (int i = 0; i < cols; ++i)
        for (int j = 0; j < cols; ++j)
            v[i * cols + j] = (i == j) ? 1.0 : 0.0;
    int sweep;
    int converged = 0;
    for (sweep = 1; sweep <= 60 && !converged; ++sweep) {
        converged = 1;
        /* a column at the rounding level of the largest is a lost rank, not a direction:
         * rotating it against the others never converges (a redundant constraint, the
         * N four-bar's flat positions), and it is cut by any rcond anyway */
        double largest = 0.0;
        for (int j = 0; j < cols; ++j) {
            double ss = 0.0;
            for (int i = 0; i < rows; ++i)
                ss += x[i * cols + j] * x[i * cols + j];
            if (ss > largest)
                largest = ss;
        }
        double negligible = DBL_EPSILON * DBL_EPSILON * largest;
        for (int p = 0; p < cols - 1; ++p)
            for (int q = p + 1; q < cols; ++q) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0;
                for (int i = 0; i < rows; ++i) {
                    double xp = x[i * cols + p], xq = x[i * cols + q];
                    alpha += xp * xp;
                    beta += xq * xq;
                    gamma += xp * xq;
                }
                if (alpha <= negligible || beta <= negligible
                    || !(fabs(gamma) > DBL_EPSILON * sqrt(alpha * beta)))
                    continue;
                converged = 0;
                double zeta = (beta - alpha) / (2.0 * gamma);
                double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t);
                double sn = c * t;
                for (int i = 0; i < rows; ++i) {
                    double xp = x[i * cols + p], xq = x[i * cols + q];
                    x[i * cols + p] = c * xp - sn * xq;
                    x[i * cols + q] = sn * xp + c * xq;
                }
                for (int i = 0; i < cols; ++i) {
                    double vp = v[i * cols + p], vq = v[i * cols + q];
                    v[i * cols + p] = c * vp - sn * vq;
                    v[i * cols + q] = sn * vp + c * vq;
                }
            }
    }
    for (int j = 0; j < cols; ++j) {
        double ss = 0.0;
        for (int i = 0; i < rows; ++i)
            ss += x[i * cols + j] * x[i * cols + j];
        s[j] = sqrt(ss);
    }
    return converged ? sweep - 1 : -1;
}

void cvfmu_singular_values(int rows, int cols, const double *a, double *s, double *work)
{
    double *x = work, *v = work + rows * cols;
    for (int i = 0; i < rows * cols; ++i)
        x[i] = a[i];
    cvfmu_svd_jacobi(rows, cols, x, v, s);
    for (int i = 1; i < cols; ++i)  /* insertion sort, descending: cols is tiny */
        for (int j = i; j > 0 && s[j] > s[j - 1]; --j) {
            double tmp = s[j];
            s[j] = s[j - 1];
            s[j - 1] = tmp;
        }
}

int cvfmu_lstsq_minnorm(int rows, int cols, const double *a, const double *b, double rcond,
                        double *x, double *work)
{
    /* Jacobi on X = A^T (cols x rows): X V = U S, so A = V S U^T and the minimum-norm
     * solution is x = U S^+ V^T b = sum_j (X V)_j (v_j . b) / s_j^2 over the kept j */
    double *xt = work, *v = work + cols * rows, *s = v + rows * rows;
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < cols; ++j)
            xt[j * rows + i] = a[i * cols + j];
    cvfmu_svd_jacobi(cols, rows, xt, v, s);
    double smax = 0.0;
    for (int j = 0; j < rows; ++j)
        if (s[j] > smax)
            smax = s[j];
    for (int i = 0; i < cols; ++i)
        x[i] = 0.0;
    int rank = 0;
    for (int j = 0; j < rows; ++j) {
        if (!(s[j] > rcond * smax) || s[j] == 0.0)
            continue;
        ++rank;
        double vb = 0.0;
        for (int i = 0; i < rows; ++i)
            vb += v[i * rows + j] * b[i];
        double coef = vb / (s[j] * s[j]);
        for (int i = 0; i < cols; ++i)
            x[i] += xt[i * rows + j] * coef;
    }
    return rank;
}

int cvfmu_sym_eigenvalues(int n, const double *a, double *eig, double *work)
{
    double *s = work;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            s[i * n + j] = 0.5 * (a[i * n + j] + a[j * n + i]);
    int converged = 0;
    for (int sweep = 0; sweep < 60 && !converged; ++sweep) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; ++i) {
            diag += s[i * n + i] * s[i * n + i];
            for (int j = i + 1; j < n; ++j)
                off += s[i * n + j] * s[i * n + j];
        }
        if (!(off > DBL_EPSILON * DBL_EPSILON * diag * 1e-4) || off == 0.0) {
            converged = 1;
            break;
        }
        for (int p = 0; p < n - 1; ++p)
            for (int q = p + 1; q < n; ++q) {
                double apq = s[p * n + q];
                if (apq == 0.0)
                    continue;
                double theta = (s[q * n + q] - s[p * n + p]) / (2.0 * apq);
                double t = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), sn = t * c;
                for (int k = 0; k < n; ++k) {  /* columns p, q */
                    double kp = s[k * n + p], kq = s[k * n + q];
                    s[k * n + p] = c * kp - sn * kq;
                    s[k * n + q] = sn * kp + c * kq;
                }
                for (int k = 0; k < n; ++k) {  /* rows p, q */
                    double pk = s[p * n + k], qk = s[q * n + k];
                    s[p * n + k] = c * pk - sn * qk;
                    s[q * n + k] = sn * pk + c * qk;
                }
                s[p * n + q] = s[q * n + p] = 0.0;
            }
    }
    for (int i = 0; i < n; ++i)
        eig[i] = s[i * n + i];
    for (int i = 1; i < n; ++i)
        for (int j = i; j > 0 && eig[j] < eig[j - 1]; --j) {
            double tmp = eig[j];
            eig[j] = eig[j - 1];
            eig[j - 1] = tmp;
        }
    return converged ? 0 : -1;
}

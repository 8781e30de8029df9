/* Small dense linear algebra for the cvfmu runtime (C99, libm only).
 *
 * Matrices are dense and row-major. Nothing here allocates: the caller hands in every
 * work array (sizes are stated per function). The operation order follows what scipy's
 * LAPACK (dpotrf/dpotrs) does for the small sizes a mechanism has, so that the native
 * runtime agrees with the Python reference to rounding: Cholesky rows are scaled by the
 * reciprocal of the pivot, the triangular solves multiply by reciprocal pivots, and the
 * sums that BLAS kernels fuse (ddot) use fma(), the trsm updates as the build machine's BLAS
 * rounds them (CVFMU_FUSED_TRSM). Beyond 2 x 2 the BLAS
 * kernels' blocking is not reproduced: results then agree to a few ulps, not bit for bit.
 */
#ifndef CVFMU_LINALG_H
#define CVFMU_LINALG_H

/* A = R^T R with R upper triangular, in place (LAPACK dpotrf, uplo = 'U', lower triangle
 * cleared). Reads the upper triangle only. Returns 0, or j + 1 where pivot j is not
 * positive (or NaN), as LAPACK's info. */
int cvfmu_chol_upper(int n, double *a);

/* Solves R^T R X = B in place for B (n x nrhs, row-major) with R from cvfmu_chol_upper
 * (LAPACK dpotrs). */
void cvfmu_chol_solve(int n, const double *r, int nrhs, double *b);

/* R^T x = b (forward) and R x = b (backward) in place, R upper triangular (n x n), by
 * division by the pivots (numpy.linalg.solve-style triangular solves). */
void cvfmu_trsv_upper_t(int n, const double *r, double *x);
void cvfmu_trsv_upper(int n, const double *r, double *x);

/* LU factorization with partial pivoting in place (LAPACK dgetrf): a (n x n), piv (n).
 * Returns 0, or j + 1 if U(j, j) is exactly zero (the matrix is singular). */
int cvfmu_lu_factor(int n, double *a, int *piv);
/* Solves A x = b in place with the factors of cvfmu_lu_factor (LAPACK dgetrs). */
void cvfmu_lu_solve(int n, const double *lu, const int *piv, double *b);

/* Singular value decomposition by one-sided (Hestenes) Jacobi of X (rows x cols,
 * row-major, rows >= 1): X V = U S. On return x holds U S (its columns orthogonal), v
 * (cols x cols) the right singular vectors by columns and s (cols) the column norms, i.e.
 * the singular values (not sorted). Returns the number of sweeps, or -1 if it did not
 * converge in 60 sweeps (the result is then still usable but less accurate). */
int cvfmu_svd_jacobi(int rows, int cols, double *x, double *v, double *s);

/* The singular values of A (rows x cols) in descending order into s (min(rows, cols)
 * values are meaningful; cols values are written). work: rows*cols + cols*cols. */
void cvfmu_singular_values(int rows, int cols, const double *a, double *s, double *work);

/* Minimum-norm least-squares solution of A x = b (numpy.linalg.lstsq with rcond):
 * A (rows x cols), b (rows), x (cols). Singular values <= rcond * largest count as zero.
 * Returns the numerical rank. work: cols*rows + rows*rows + rows doubles. */
int cvfmu_lstsq_minnorm(int rows, int cols, const double *a, const double *b, double rcond,
                        double *x, double *work);

/* Eigenvalues of the symmetric matrix A (n x n, both triangles read: the symmetric part
 * is used) in ascending order, by cyclic Jacobi rotations. work: n*n doubles. Returns 0,
 * or -1 if it did not converge in 60 sweeps. */
int cvfmu_sym_eigenvalues(int n, const double *a, double *eig, double *work);

#endif

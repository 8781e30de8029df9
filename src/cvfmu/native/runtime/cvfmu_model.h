/* The interface between a model's generated C code and the cvfmu runtime.
 *
 * A symbolic model (cvfmu.symbolic) is printed as C functions of plain arrays; the runtime
 * (integrators, the imposition in the mass metric, the FMI layer) reads a model only through
 * this table. Matrices are dense and row-major; a model with the sparse structure of many
 * bodies (symbolic/structure.py) also gives M, G and A as their nonzeros in compressed sparse
 * rows (CSR: the pattern here, the values from the *_values functions). Arguments: t the time, q the nq coordinates,
 * u the n speeds, w the inputs (held over a step), p the parameters, on the effect switches.
 * C99 and libm only.
 */
#ifndef CVFMU_MODEL_H
#define CVFMU_MODEL_H

/* What a sparse mass metric of M (n x n) and G (m x n) reads (symbolic/structure.py): the
 * patterns in compressed sparse rows, M's blocks (its connected components), W = G M^-1 G^T's
 * fill-reducing ordering and its upper triangle in that ordering. */
typedef struct cvfmu_pattern {
    int n, m;
    const int *M_rowptr, *M_cols;        /* n + 1; nnz(M) */
    const int *G_rowptr, *G_cols;        /* m + 1; nnz(G), holonomic rows first */
    int n_blocks;
    const int *block_ptr, *block_coords; /* n_blocks + 1; n: the coordinates of each block */
    const int *W_order;                  /* m: position k of the ordering holds row W_order[k] */
    const int *W_colptr, *W_rows;        /* m + 1; W's upper triangle in that ordering (CSC,
                                          * rows ascending, the diagonal last) */
} cvfmu_pattern;

typedef struct cvfmu_model {
    const char *name;
    int nq;      /* coordinates */
    int n;       /* speeds */
    int m;       /* constraint rows (holonomic rows first) */
    int nh;      /* holonomic rows */
    int nw;      /* inputs */
    int np;      /* parameters */
    int ne;      /* effects */
    int nout;    /* extra outputs */
    const int *dependent_speeds;        /* m indices into u (the V_k of the paper) */
    const int *dependent_coordinates;   /* nh indices into q (closed by consistent start) */

    /* q' = A u + b */
    void (*qdot)(double t, const double *q, const double *u, const double *w, const double *p,
                 double *qd /* nq */);
    void (*speed_map)(double t, const double *q, const double *w, const double *p,
                      double *A /* nq x n */);
    void (*mass_matrix)(double t, const double *q, const double *w, const double *p,
                        double *M /* n x n */);
    void (*forces)(double t, const double *q, const double *u, const double *w,
                   const double *p, const int *on, double *f /* n */);
    /* G u = g */
    void (*constraints)(double t, const double *q, const double *w, const double *p,
                        double *G /* m x n */, double *g /* m */);
    /* G u' = gamma */
    void (*gamma)(double t, const double *q, const double *u, const double *w,
                  const double *p, double *gamma /* m */);
    /* Phi(q, t) = 0 and Phi_q = dPhi/dq */
    void (*holonomic)(double t, const double *q, const double *w, const double *p,
                      double *Phi /* nh */, double *Phi_q /* nh x nq */);
    void (*outputs)(double t, const double *q, const double *u, const double *w,
                    const double *p, const int *on, double *y /* nout */);

    /* the structure: sparse = 1 where the runtime's sparse path is the faster one (chosen
     * when the model is printed); the rest is NULL/0 otherwise */
    int sparse;
    const cvfmu_pattern *metric_pattern;     /* of M and G */
    const cvfmu_pattern *violation_pattern;  /* of the identity and G_D (the V of Eq. 13) */
    const int *violation_G;                  /* per nonzero of G_D its index among G's */
    const int *A_rowptr, *A_cols;            /* nq + 1; nnz(A) */
    void (*mass_values)(double t, const double *q, const double *w, const double *p,
                        double *Mx /* nnz(M) */);
    void (*constraint_values)(double t, const double *q, const double *w, const double *p,
                              double *Gx /* nnz(G) */, double *g /* m */);
    void (*speed_map_values)(double t, const double *q, const double *w, const double *p,
                             double *Ax /* nnz(A) */);
    void (*residual_values)(double t, const double *q, const double *w, const double *p,
                            double *Phi /* nh */);
} cvfmu_model;

#endif

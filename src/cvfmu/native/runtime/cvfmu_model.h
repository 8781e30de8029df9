/* The interface between a model's generated C code and the cvfmu runtime.
 *
 * A symbolic model (cvfmu.symbolic) is printed as C functions of plain arrays; the runtime
 * (integrators, the imposition in the mass metric, the FMI layer) reads a model only through
 * this table. Matrices are dense and row-major. Arguments: t the time, q the nq coordinates,
 * u the n speeds, w the inputs (held over a step), p the parameters, on the effect switches.
 * C99 and libm only.
 */
#ifndef CVFMU_MODEL_H
#define CVFMU_MODEL_H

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
} cvfmu_model;

#endif

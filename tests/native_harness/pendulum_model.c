/* The Cartesian pendulum of models/benchmarks/pendulum.py, written by hand against
 * cvfmu_model.h, each expression in the order the generated Python module evaluates it
 * (p = m, g, L): M = m I, f = (0, -m g), Phi = x^2 + y^2 - L^2, G = Phi_q (q' = u),
 * gamma = -2 (vx^2 + vy^2). Dependent coordinate x, dependent speed vx. */
#include <stddef.h>

#include "cvfmu_model.h"

static const int dependent_speeds[1] = {0};
static const int dependent_coordinates[1] = {0};

static void qdot(double t, const double *q, const double *u, const double *w,
                 const double *p, double *qd)
{
    (void)t, (void)q, (void)w, (void)p;
    qd[0] = u[0];
    qd[1] = u[1];
}

static void speed_map(double t, const double *q, const double *w, const double *p, double *A)
{
    (void)t, (void)q, (void)w, (void)p;
    A[0] = 1, A[1] = 0, A[2] = 0, A[3] = 1;
}

static void mass_matrix(double t, const double *q, const double *w, const double *p,
                        double *M)
{
    (void)t, (void)q, (void)w;
    M[0] = p[0], M[1] = 0, M[2] = 0, M[3] = p[0];
}

static void forces(double t, const double *q, const double *u, const double *w,
                   const double *p, const int *on, double *f)
{
    (void)t, (void)q, (void)u, (void)w, (void)on;
    f[0] = 0;
    f[1] = -p[0] * p[1];
}

static void constraints(double t, const double *q, const double *w, const double *p,
                        double *G, double *g)
{
    (void)t, (void)w, (void)p;
    G[0] = 2 * q[0];
    G[1] = 2 * q[1];
    g[0] = 0;
}

static void gamma_(double t, const double *q, const double *u, const double *w,
                   const double *p, double *gam)
{
    (void)t, (void)q, (void)w, (void)p;
    gam[0] = -2 * (u[0] * u[0]) - 2 * (u[1] * u[1]);
}

static void holonomic(double t, const double *q, const double *w, const double *p,
                      double *Phi, double *Phi_q)
{
    (void)t, (void)w;
    Phi[0] = -(p[2] * p[2]) + q[0] * q[0] + q[1] * q[1];
    Phi_q[0] = 2 * q[0];
    Phi_q[1] = 2 * q[1];
}

static void outputs(double t, const double *q, const double *u, const double *w,
                    const double *p, const int *on, double *y)
{
    (void)t, (void)w, (void)on;
    y[0] = p[0] * p[1] * q[1] + (1.0 / 2) * p[0] * (u[0] * u[0] + u[1] * u[1]);
}

static const cvfmu_model pendulum = {
    "Pendulum", 2, 2, 1, 1, 0, 3, 0, 1, dependent_speeds, dependent_coordinates,
    qdot, speed_map, mass_matrix, forces, constraints, gamma_, holonomic, outputs,
    0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};  /* dense: no structure */

const cvfmu_model *pendulum_model(void) { return &pendulum; }

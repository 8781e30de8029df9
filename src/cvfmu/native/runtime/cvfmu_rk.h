/* An explicit Runge-Kutta engine with scipy's adaptive step-size control (the native twin of
 * scipy's RungeKutta as cvfmu.engine.integrators hooks it), driven by a tableau
 * (cvfmu_tableaux.h, printed for cvfmu.native.build.NATIVE_INTEGRATORS)
 * and knowing nothing of mechanics: the right-hand side and the post-step hook come in as
 * function pointers with a context. C99, libm only.
 */
#ifndef CVFMU_RK_H
#define CVFMU_RK_H

#include "cvfmu_sim.h"

/* One pair of the engine: its Butcher tableau and how the step uses it. */
typedef struct cvfmu_tableau {
    const char *name;          /* as the option names it (cvfmu.engine.integrators) */
    int stages;                /* s; A is s x s row-major, B and C have s entries */
    int order;                 /* the order of the propagated solution */
    int error_order;           /* the order of the error estimator */
    const double *A, *B, *C;
    const double *E;           /* s + 1 weights of the error estimate (DOP853: its E5) */
    const double *E3;          /* DOP853's second estimate (its combined norm), else NULL */
    int error_stages;          /* stages the error estimate sums: s + 1 where it uses
                                * f(t + h, y_new), s where it does not (Kutta-Merson) */
    int hook_before_last_stage;  /* cvfmu.engine.integrators._ImposeBeforeLastStage: the post-step
                                  * hook runs before f(t + h, y_new), which then seeds the
                                  * next step, at the hooked state (no extra f per step);
                                  * else scipy's order: f(t + h, y_new) first, the hook after
                                  * it and f once more where it moved the state */
} cvfmu_tableau;

/* the tableau of an integrator (an index into CVFMU_TABLEAUX, cvfmu_sim.h), or NULL */
const cvfmu_tableau *cvfmu_tableau_of(int integrator);

/* f(t, y) into ydot (ny) */
typedef cvfmu_status (*cvfmu_rhs_fn)(void *context, double t, const double *y, double *ydot);
/* after an accepted step to (t, y): *moved = 1 with the new state in out (ny), or 0 */
typedef cvfmu_status (*cvfmu_hook_fn)(void *context, double t, const double *y, double *out,
                                      int *moved);

/* The engine's state (scipy's OdeSolver's) and its work arrays, each holding one thing. */
typedef struct cvfmu_rk {
    const cvfmu_tableau *tableau;
    int ny;
    double atol, rtol;           /* rtol as scipy raises it: at least 100 eps */
    double error_exponent;       /* -1 / (error_order + 1) */
    cvfmu_rhs_fn rhs;
    cvfmu_hook_fn post_step;
    void *context;
    /* where the engine is */
    double t, h_abs, t_bound;
    int finished;                /* t reached t_bound */
    double *y, *f;               /* the state at t and f(t, y) */
    /* one step */
    double *K;                   /* (stages + 1) x ny: the stages, the last f(t + h, y_new) */
    double *stage_sum;           /* K[:k]^T a for the row a of a stage (or B) */
    double *y_stage;             /* the state a stage evaluates f at */
    double *y_new;               /* the step's end before the hook */
    double *y_hooked;            /* the step's end the hook gave */
    double *scale;               /* atol + max(|y|, |y_new|) rtol */
    double *error, *error3;      /* the scaled error estimates (error3: DOP853's E3) */
    /* the first step size */
    double *scaled;              /* y0 / scale, f0 / scale, (f1 - f0) / scale in turn */
    double *y_trial, *f_trial;   /* y0 + h0 f0 and f there */
} cvfmu_rk;

/* Allocates the work arrays for ny states; CVFMU_ERROR if there is no memory (free then). */
cvfmu_status cvfmu_rk_alloc(cvfmu_rk *rk, const cvfmu_tableau *tableau, int ny, double rtol,
                            double atol, cvfmu_rhs_fn rhs, cvfmu_hook_fn post_step,
                            void *context);
void cvfmu_rk_free(cvfmu_rk *rk);

/* make_solver: from (t0, y0) towards t_bound, f at the start, then first_step (clipped to
 * the interval) or, where first_step <= 0, scipy's select_initial_step. */
cvfmu_status cvfmu_rk_start(cvfmu_rk *rk, double t0, const double *y0, double t_bound,
                            double first_step);

/* One accepted step (with its rejected tries) and the hook; CVFMU_OK, CVFMU_ERROR (the rhs
 * or the hook failed: its reason is theirs) or CVFMU_STEP_TOO_SMALL. */
cvfmu_status cvfmu_rk_step(cvfmu_rk *rk);

#endif

/* One simulated mechanism in C: the native twin of cvfmu.simulation.Simulation.
 *
 * A cvfmu_sim owns everything a run needs (allocated once by cvfmu_sim_new from the
 * model's sizes; no globals), so several instances and several FMUs share a process.
 * It integrates the second approach (Kane's constrained equations) with one method
 * (none | reimpose | baumgarte) and one integrator (an explicit Runge-Kutta pair of
 * cvfmu_tableaux.h: cvfmu_integrator_name and _count below say which there are), with
 * the same step-size control, stage order and counters as the Python reference, so the
 * two agree to rounding. No function exits or aborts; a failure returns CVFMU_ERROR and
 * leaves its reason in cvfmu_sim_error().
 *
 * The implementation is in rooms that mirror the Python package: cvfmu_messages.c (error
 * texts, Python's float repr), cvfmu_options.c (the options' check and the allocation),
 * cvfmu_paths.c (the dense and the sparse path of the mass metric, chosen once: a table of
 * operations over cvfmu_metric.c, the dense metric, and cvfmu_sparse.c, the sparse one),
 * cvfmu_methods.c (none, reimpose, baumgarte: a table
 * of operations), cvfmu_rk.c (the Runge-Kutta engine, driven by the data of
 * cvfmu_tableaux.h), cvfmu_violation.c (V of Eq. 13), cvfmu_start.c (the consistent start
 * and the check of M), cvfmu_sim.c (the life cycle: init, advance_to, inputs, queries) and
 * cvfmu_saved_state.c (get_state / set_state); what they share is in cvfmu_sim_internal.h.
 *
 * Build with -ffp-contract=off (no fused multiply-add contraction): the reference rounds
 * every product and sum on its own.
 */
#ifndef CVFMU_SIM_H
#define CVFMU_SIM_H

#include <stddef.h>

#include "cvfmu_model.h"

/* What every function that can fail returns. */
typedef enum cvfmu_status {
    CVFMU_OK = 0,
    CVFMU_ERROR = 1,           /* the reason is in cvfmu_sim_error() */
    CVFMU_STEP_TOO_SMALL = 2   /* inside the integrator only: the step size fell below the
                                * spacing of the numbers (advance_to reports CVFMU_ERROR) */
} cvfmu_status;

enum cvfmu_method {
    CVFMU_METHOD_NONE = 0, CVFMU_METHOD_REIMPOSE = 1, CVFMU_METHOD_BAUMGARTE = 2
};
#define CVFMU_N_METHODS 3

/* The integrators: an integrator is an index into the table of cvfmu_tableaux.h (printed
 * for cvfmu.native.build.NATIVE_INTEGRATORS, in its order), the one list the C side has. */
int cvfmu_integrator_count(void);
const char *cvfmu_integrator_name(int integrator);  /* NULL outside 0 .. count - 1 */
int cvfmu_integrator_index(const char *name);       /* -1 where no integrator has the name */
/* the names, "kutta_merson, RK45, ...", into out (size bytes, cut short if need be) */
void cvfmu_integrator_names(char *out, size_t size);

typedef struct cvfmu_options {
    int method;              /* CVFMU_METHOD_* */
    int project_positions;   /* reimpose only: also project q onto Phi(q) = 0 */
    int integrator;          /* cvfmu_integrator_index(its name) */
    double rtol, atol;
    const double *alpha;     /* m Baumgarte gains, or NULL for zeros (copied) */
    const double *beta;      /* m gains, or NULL for zeros; any beta != 0 adds m states */
    int track_diagnostics;   /* keep max_abs_V and max_residual (a solve per step) */
    /* names for messages (NULL: "q[i]", "u[i]"); the arrays must outlive the sim */
    const char *const *coordinate_names;  /* nq */
    const char *const *speed_names;       /* n */
    /* the bound on the work of one advance (Simulation's options of the same names): at
     * most max(max_steps, max_steps_per_second * (t_target - t)) accepted steps, rounded
     * down; past it the advance fails with the state kept (CVFMU_MAX_STEPS, ... below) */
    double max_steps, max_steps_per_second;
} cvfmu_options;

/* the defaults of max_steps and max_steps_per_second (cvfmu.engine.simulation's) */
#define CVFMU_MAX_STEPS 10000.0
#define CVFMU_MAX_STEPS_PER_SECOND 100000.0

typedef struct cvfmu_sim cvfmu_sim;

/* Allocates a simulation for `model` with `options` (checked: the messages of
 * cvfmu.simulation.Options and cvfmu.methods.make_method). Returns NULL on a bad option
 * or no memory, with the reason in err (errlen bytes; may be NULL). */
cvfmu_sim *cvfmu_sim_new(const cvfmu_model *model, const cvfmu_options *options,
                         char *err, size_t errlen);
void cvfmu_sim_free(cvfmu_sim *sim);

/* The start: parameters p (np), effect switches on (ne; NULL: all on), start values q0
 * (nq) and u0 (n), inputs w0 (nw; NULL: zeros), t0. With consistent_start the dependent
 * coordinates are closed by Newton's method and the dependent speeds solved from the
 * constraints; then M is checked (finite, symmetric, positive definite). Returns CVFMU_OK,
 * or CVFMU_ERROR with the reason in cvfmu_sim_error(). May be called again to restart. */
cvfmu_status cvfmu_sim_init(cvfmu_sim *sim, const double *p, const int *on, const double *q0,
                   const double *u0, const double *w0, int consistent_start, double t0);

/* Integrates to t_target exactly (Simulation.advance_to). Returns CVFMU_OK; or CVFMU_ERROR
 * with the reason in cvfmu_sim_error() and the whole state as it was before the call. */
cvfmu_status cvfmu_sim_advance_to(cvfmu_sim *sim, double t_target);

/* Sets input k (held over the following steps). Refuses a non-finite value or a bad k
 * (CVFMU_ERROR, message naming the index). */
cvfmu_status cvfmu_sim_set_input(cvfmu_sim *sim, int k, double value);

const char *cvfmu_sim_error(const cvfmu_sim *sim);  /* the last failure's reason, or "" */

double cvfmu_sim_time(const cvfmu_sim *sim);
const double *cvfmu_sim_q(const cvfmu_sim *sim);   /* nq, valid until the next call */
const double *cvfmu_sim_u(const cvfmu_sim *sim);   /* n */
const double *cvfmu_sim_inputs(const cvfmu_sim *sim);  /* nw */
/* V (m) of Eq. 13 at the current state (violation_and_residual's V); residual = G u - g
 * (m) if not NULL. */
void cvfmu_sim_violation(cvfmu_sim *sim, double *V, double *residual);
/* The model's extra outputs (nout) at the current state. */
void cvfmu_sim_outputs(cvfmu_sim *sim, double *y);

typedef struct cvfmu_counters {
    long n_steps;              /* accepted integration steps */
    long n_rhs;                /* right-hand sides, the integrators' internal ones too */
    double max_abs_V;          /* after accepted steps (tracked only if asked) */
    double max_residual;
    double projection_energy;  /* kinetic energy removed by the impositions [J] */
    double h;                  /* the integrator's next step size (0: not stepped yet) */
} cvfmu_counters;
void cvfmu_sim_counters(const cvfmu_sim *sim, cvfmu_counters *c);

/* Notes (the rank notes of methods.py), in the order given. */
int cvfmu_sim_note_count(const cvfmu_sim *sim);
const char *cvfmu_sim_note(const cvfmu_sim *sim, int k);

/* The whole numeric state as a flat array (Simulation.get_state / set_state): time, step
 * size, counters, integrated states, inputs. Restoring drops the integrator, which
 * restarts from the saved step size at the next advance, as in Python. */
size_t cvfmu_sim_state_size(const cvfmu_sim *sim);
void cvfmu_sim_get_state(const cvfmu_sim *sim, double *state);
cvfmu_status cvfmu_sim_set_state(cvfmu_sim *sim, const double *state, size_t size);

#endif

/* What the rooms of the native simulation share (not part of the API of cvfmu_sim.h): the
 * simulation's structure, the table of methods and the functions one room offers another.
 */
#ifndef CVFMU_SIM_INTERNAL_H
#define CVFMU_SIM_INTERNAL_H

#include <stddef.h>

#include "cvfmu_metric.h"
#include "cvfmu_rk.h"
#include "cvfmu_sim.h"
#include "cvfmu_sparse.h"

#define CVFMU_ERROR_LEN 1024
#define CVFMU_NOTE_LEN 512
#define CVFMU_MAX_NOTES 4

/* One method of cvfmu.methods as a table of operations (NULL: the method has none). */
typedef struct cvfmu_method_ops {
    const char *name;
    /* Method.create: take the options this method uses (gains, position projection) */
    void (*configure)(cvfmu_sim *s, const cvfmu_options *options);
    /* a new run starts: forget the method's memory (the reimpose rank watch) */
    void (*reset)(cvfmu_sim *s);
    /* Method.acceleration_target: the right-hand side of G u' = target, from the model's
     * evaluation at (t, y) in the sim's buffers (gamma, G, g) */
    const double *(*acceleration_target)(cvfmu_sim *s, const double *u, const double *y);
    /* Method.own_rate: the rates of the method's own states (n_own of them) */
    void (*own_rate)(cvfmu_sim *s, const double *u, double *rate);
    /* Method.post_step: the state after an accepted step at (t, y) into out, and the
     * kinetic energy it removed in s->energy_change */
    cvfmu_status (*post_step)(cvfmu_sim *s, double t, const double *y, double *out);
} cvfmu_method_ops;

/* the operations of a method (enum cvfmu_method), or NULL */
const cvfmu_method_ops *cvfmu_method_of(int method);

/* The mass metric's path, chosen once at instantiation from the model's structure
 * (cvfmu_model.sparse, decided when the model is printed): dense (M and G as matrices, the
 * metric of cvfmu_metric.h) or sparse (their nonzeros, the metric of cvfmu_sparse.h). Each
 * operation reads and writes the sim's buffers of its path; the methods, the violation and
 * the start reach M and G only through this table. */
typedef struct cvfmu_metric_ops {
    const char *name;
    /* the path's work arrays (cvfmu_sim_new), and their release (NULL-safe) */
    cvfmu_status (*alloc)(cvfmu_sim *s);
    void (*free)(cvfmu_sim *s);
    /* the model's M, and its G and g, at (t, q), held for the operations below */
    void (*evaluate_mass)(cvfmu_sim *s, double t, const double *q);
    void (*evaluate_constraints)(cvfmu_sim *s, double t, const double *q);
    /* MassMetric of the evaluated M and the first `rows` rows of the evaluated G, or the
     * sim's error "mass matrix M is not positive definite". Sparse: where a row is lost,
     * `cluster` leaves every nearly dependent row out together (the accelerations); without
     * it no more rows than must (the impositions: a row left out keeps its residual) */
    cvfmu_status (*factor)(cvfmu_sim *s, int rows, int cluster);
    /* out = M^-1 f; out = M^-1 G^T (G M^-1 G^T)^+ r over the rows factored */
    void (*solve)(cvfmu_sim *s, const double *f, double *out);
    void (*correction)(cvfmu_sim *s, const double *r, double *out);
    /* out = G x (m rows); x^T M y */
    void (*G_times)(cvfmu_sim *s, const double *x, double *out);
    double (*M_form)(cvfmu_sim *s, const double *x, const double *y);
    /* the directions of the constraints the last factorization lost (sparse: counted as the
     * accelerations count them, the nearly dependent rows together) */
    int (*lost_rank)(cvfmu_sim *s);
    /* the position projection's Newton: A at q (held); Phi at q into s->Phi; G_h = Phi_q A
     * as the first nh rows of G, at the q of the last evaluate_holonomic; q -= A dx; and the
     * scale Phi's rounding grows with (its stopping test) */
    void (*evaluate_speed_map)(cvfmu_sim *s, double t, const double *q);
    void (*evaluate_holonomic)(cvfmu_sim *s, double t, const double *q);
    void (*holonomic_rows)(cvfmu_sim *s, double t, const double *q);
    void (*move_coordinates)(cvfmu_sim *s, const double *dx, double *q);
    double (*rounding_scale)(const cvfmu_sim *s, const double *q);
    /* V = G_D^-1 (G u - g) and the residual G u - g (cvfmu_violation.c) */
    void (*violation)(cvfmu_sim *s, double t, const double *q, const double *u, double *V,
                      double *residual);
    /* u_D solved from G u = g at q; CVFMU_ERROR (no message) where G_D is singular
     * (cvfmu_start.c) */
    cvfmu_status (*dependent_speeds)(cvfmu_sim *s, const double *q, double *u);
    /* the eigenvalues of the (finite, symmetric) M, ascending, into eig (cvfmu_start.c) */
    void (*mass_eigenvalues)(cvfmu_sim *s, const double *M, double *eig);
} cvfmu_metric_ops;

/* the path of a model's structure (cvfmu_paths.c) */
const cvfmu_metric_ops *cvfmu_metric_path_of(const cvfmu_model *model);

struct cvfmu_sim {
    const cvfmu_model *model;
    int nq, n, m, nh, nw, np, ne, nout;
    int n_own;               /* the method's own states (Baumgarte's integrals of V) */
    int ny;                  /* integrated states: nq + n + n_own */
    const cvfmu_method_ops *method;
    const cvfmu_tableau *tableau;
    int project;             /* reimpose: project q onto Phi(q) = 0 first */
    int track;               /* keep max_abs_V and max_residual */
    double rtol, atol;
    double max_steps, max_steps_per_second;  /* the bound on the work of one advance */
    double *alpha, *beta;    /* m Baumgarte gains (zeros for the other methods) */
    const char *const *qnames;
    const char *const *unames;
    int initialized;

    double *p, *w;
    int *on;

    /* Simulation's own state */
    double t;
    double *y;               /* ny: q, u, the method's own states */
    cvfmu_counters counters; /* the step size too: what cvfmu_sim_counters reports */
    int inputs_changed;
    int consistent;          /* the consistent start was asked: again for inputs set before
                              * the first step */
    double *saved;           /* the state before an advance, restored where it fails */
    double *y_imposed;       /* the state the method imposed when an input changed */

    /* the integrator (scipy's OdeSolver), made at the first advance */
    cvfmu_rk rk;
    int has_solver;

    /* the reimpose method's memory (not part of a saved state, as in Python) */
    int watch_rank, rank_lost_before; /* -1: not stepped yet */
    double energy_change;

    const cvfmu_metric_ops *path;  /* dense or sparse, from the model's structure */
    cvfmu_metric metric;     /* dense path: the mass metric of the configuration at hand */
    cvfmu_sparse_metric sparse_metric;     /* sparse path: of M and G, on their nonzeros */
    cvfmu_sparse_metric sparse_violation;  /* of the identity and G_D: V = G_D^-1 r */
    double *A_values;        /* nnz(A): the nonzeros of A (sparse path) */

    /* the model's evaluation (the last one: rhs, imposition, start) */
    double *qdot, *M, *f;    /* nq; n x n; n */
    double *G, *g, *gamma;   /* m x n; m; m */
    /* the constrained accelerations (Method.rhs) */
    double *target;          /* m: Baumgarte's acceleration target */
    double *Gu;              /* m: G u */
    double *accel_free;      /* n: M^-1 f */
    double *accel_residual;  /* m: target - G u' of the current u' */
    double *accel_correction;/* n: the metric's correction of u' */
    double *accel;           /* n: u' after the first correction */
    /* the violation (Mechanism.violation_and_residual) */
    double *G_dep;           /* m x m: the columns of G of the dependent speeds (G_D) */
    double *G_dep_lu;        /* m x m: its LU factors */
    int *G_dep_piv;          /* m: their pivots */
    double *violation_work;  /* the least squares where G_D is (nearly) singular */
    double *V_track, *residual_track;  /* m, m: the diagnostics after a step */
    double *residual_query;  /* m: the residual cvfmu_sim_violation was not asked for */
    /* the imposition (Reimpose.post_step) */
    double *q_imposed, *u_imposed;     /* nq, n: the state it gives */
    double *speed_residual;  /* m: G u - g */
    double *speed_correction;/* n: the metric's correction of u */
    double *half_jump;       /* n: (u - u+) / 2, for the energy removed */
    /* the position projection (Reimpose.project_coordinates) */
    double *A_map;           /* nq x n: q' = A u + b */
    double *Phi, *Phi_q;     /* nh; nh x nq */
    double *position_correction;  /* n: the metric's correction for Phi */
    double *q_correction;    /* nq: A times it */
    /* the consistent start */
    double *newton_q, *newton_candidate, *newton_best;  /* nq each */
    double *newton_J;        /* nh x nh: Phi_q in the dependent coordinates, LU factors */
    int *newton_piv;         /* nh */
    double *newton_dx;       /* nh */
    double *G_dep_singular;  /* m: the singular values of G_D */
    double *singular_work;
    double *u_dep;           /* m: the dependent speeds solved from the constraints */
    double *mass_eigenvalues;/* n */
    double *eigen_work;

    int n_notes;
    char notes[CVFMU_MAX_NOTES][CVFMU_NOTE_LEN];
    char err_msg[CVFMU_ERROR_LEN];
};

/* -- cvfmu_messages.c */
void cvfmu_set_error(cvfmu_sim *s, const char *fmt, ...);
void cvfmu_add_note(cvfmu_sim *s, const char *text);
/* a coordinate's or speed's name for messages: its name, or kind[i] */
void cvfmu_name_of(const char *const *names, char kind, int i, char *out, size_t len);
/* Python's repr(float), for messages that must read as the Python runtime's */
void cvfmu_python_float_repr(double v, char *out, size_t len);

/* -- cvfmu_options.c */
/* the options' problems as the Python Options and make_method word them; nonzero if any */
int cvfmu_options_problem(const cvfmu_model *model, const cvfmu_options *o, char *err,
                          size_t errlen);

/* -- cvfmu_methods.c */
/* Method.rhs: f(t, y) of the second approach with the sim's method (counts nothing) */
cvfmu_status cvfmu_method_rhs(cvfmu_sim *s, double t, const double *y, double *out);

/* -- cvfmu_violation.c */
/* V = G_D^-1 (G u - g) (m), least squares where G_D is (nearly) singular; residual (m) */
void cvfmu_violation_and_residual(cvfmu_sim *s, double t, const double *q, const double *u,
                                  double *V, double *residual);
/* the two paths' ways (cvfmu_metric_ops.violation) */
void cvfmu_violation_dense(cvfmu_sim *s, double t, const double *q, const double *u,
                           double *V, double *residual);
void cvfmu_violation_sparse(cvfmu_sim *s, double t, const double *q, const double *u,
                            double *V, double *residual);

/* -- cvfmu_sim.c: Simulation._rhs and Simulation._post_step, for the engine */
cvfmu_status cvfmu_sim_rhs(void *sim, double t, const double *y, double *ydot);
cvfmu_status cvfmu_sim_post_step(void *sim, double t, const double *y, double *out,
                                 int *moved);

/* -- cvfmu_start.c */
/* Mechanism.consistent_start on q (nq) and u (n), in place */
cvfmu_status cvfmu_consistent_start(cvfmu_sim *s, double *q, double *u);
/* GeneratedMechanism.check_start: M at q finite, symmetric and positive definite */
cvfmu_status cvfmu_check_start(cvfmu_sim *s, const double *q);
/* the two paths' ways (cvfmu_metric_ops.dependent_speeds and .mass_eigenvalues) */
cvfmu_status cvfmu_dependent_speeds_dense(cvfmu_sim *s, const double *q, double *u);
cvfmu_status cvfmu_dependent_speeds_sparse(cvfmu_sim *s, const double *q, double *u);
void cvfmu_mass_eigenvalues_dense(cvfmu_sim *s, const double *M, double *eig);
void cvfmu_mass_eigenvalues_blocks(cvfmu_sim *s, const double *M, double *eig);

#endif

/* The options' check (the messages of cvfmu.simulation.Options and cvfmu.methods.make_method)
 * and the allocation of everything a simulation needs: cvfmu_sim_new and cvfmu_sim_free. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_sim_internal.h"

int cvfmu_options_problem(const cvfmu_model *model, const cvfmu_options *o, char *err,
                          size_t errlen)
{
    char msg[CVFMU_ERROR_LEN] = "", num[64];
    size_t k = 0;
#define PROBLEM(...)                                                                   \
    do {                                                                               \
        if (k && k < sizeof msg - 1)                                                   \
            msg[k++] = '\n';                                                           \
        if (k < sizeof msg)                                                            \
            k += (size_t)snprintf(msg + k, sizeof msg - k, __VA_ARGS__);               \
        if (k > sizeof msg)                                                            \
            k = sizeof msg;                                                            \
    } while (0)
    const cvfmu_method_ops *method = cvfmu_method_of(o->method);
    if (!method)
        PROBLEM("option `method` must be one of none, baumgarte, reimpose, eliminate, got %d "
                "(the native runtime has none, reimpose and baumgarte)", o->method);
    if (!cvfmu_tableau_of(o->integrator)) {
        char names[256];
        cvfmu_integrator_names(names, sizeof names);
        PROBLEM("option `integrator` must be one of %s, got %d", names, o->integrator);
    }
    const struct { const char *name; double value; } positive[] = {
        {"rtol", o->rtol}, {"atol", o->atol}, {"max_steps", o->max_steps},
        {"max_steps_per_second", o->max_steps_per_second}};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; ++i)
        if (!(isfinite(positive[i].value) && positive[i].value > 0))
            PROBLEM("option `%s` must be positive, got %.15g", positive[i].name,
                    positive[i].value);
    if (!k && o->project_positions && o->method != CVFMU_METHOD_REIMPOSE)
        PROBLEM("`project_positions` works with method 'reimpose' only, got method '%s'",
                method->name);
    if (!k && o->project_positions && model->nh == 0)
        PROBLEM("`project_positions` needs holonomic constraints; mechanism '%s' has none",
                model->name ? model->name : "");
    for (int which = 0; which < 2 && !k; ++which) {
        const double *gains = which ? o->beta : o->alpha;
        if (!gains || o->method != CVFMU_METHOD_BAUMGARTE)
            continue;
        for (int i = 0; i < model->m; ++i)
            if (!isfinite(gains[i])) {
                char list[512] = "[";
                size_t l = 1;
                for (int j = 0; j < model->m && l < sizeof list; ++j) {
                    cvfmu_python_float_repr(gains[j], num, sizeof num);
                    l += (size_t)snprintf(list + l, sizeof list - l, "%s%s", j ? ", " : "",
                                          num);
                }
                if (l < sizeof list - 1)
                    snprintf(list + l, sizeof list - l, "]");
                PROBLEM("`%s` must be finite, got %s", which ? "beta" : "alpha", list);
                break;
            }
    }
#undef PROBLEM
    if (k && err && errlen)
        snprintf(err, errlen, "%s", msg);
    return k != 0;
}

/* -- the buffers: one table of (field, size in doubles) for the allocation and the free */

#define MAX_BUFFERS 64

typedef struct buffer {
    double **field;
    size_t count;
} buffer;

static size_t buffers(cvfmu_sim *s, buffer *b)
{
    size_t nq = (size_t)s->nq, n = (size_t)s->n, m = (size_t)s->m, nh = (size_t)s->nh;
    size_t ny = (size_t)s->ny, k = 0;
#define BUFFER(name, size) (b[k].field = &s->name, b[k].count = (size), ++k)
    BUFFER(alpha, m);
    BUFFER(beta, m);
    BUFFER(p, (size_t)s->np);
    BUFFER(w, (size_t)s->nw);
    BUFFER(y, ny);
    BUFFER(saved, cvfmu_sim_state_size(s));
    BUFFER(y_imposed, ny);
    BUFFER(qdot, nq);
    BUFFER(M, n * n);
    BUFFER(f, n);
    BUFFER(G, m * n);
    BUFFER(g, m);
    BUFFER(gamma, m);
    BUFFER(target, m);
    BUFFER(Gu, m);
    BUFFER(accel_free, n);
    BUFFER(accel_residual, m);
    BUFFER(accel_correction, n);
    BUFFER(accel, n);
    BUFFER(G_dep, m * m);
    BUFFER(G_dep_lu, m * m);
    BUFFER(violation_work, 2 * m * m + m);   /* cvfmu_lstsq_minnorm(m, m) */
    BUFFER(V_track, m);
    BUFFER(residual_track, m);
    BUFFER(residual_query, m);
    BUFFER(q_imposed, nq);
    BUFFER(u_imposed, n);
    BUFFER(speed_residual, m);
    BUFFER(speed_correction, n);
    BUFFER(half_jump, n);
    BUFFER(A_map, nq * n);
    BUFFER(Phi, nh);
    BUFFER(Phi_q, nh * nq);
    BUFFER(position_correction, n);
    BUFFER(q_correction, nq);
    BUFFER(newton_q, nq);
    BUFFER(newton_candidate, nq);
    BUFFER(newton_best, nq);
    BUFFER(newton_J, nh * nh);
    BUFFER(newton_dx, nh);
    BUFFER(G_dep_singular, m);
    BUFFER(singular_work, 2 * m * m);        /* cvfmu_singular_values(m, m) */
    BUFFER(u_dep, m);
    BUFFER(mass_eigenvalues, n);
    BUFFER(eigen_work, n * n);               /* cvfmu_sym_eigenvalues(n) */
#undef BUFFER
    return k;
}

void cvfmu_sim_free(cvfmu_sim *s)
{
    buffer b[MAX_BUFFERS];
    if (!s)
        return;
    size_t count = buffers(s, b);
    for (size_t i = 0; i < count; ++i)
        free(*b[i].field);
    free(s->on);
    free(s->G_dep_piv);
    free(s->newton_piv);
    cvfmu_rk_free(&s->rk);
    if (s->path)
        s->path->free(s);
    free(s);
}

cvfmu_sim *cvfmu_sim_new(const cvfmu_model *model, const cvfmu_options *o, char *err,
                         size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!model || !o) {
        if (err && errlen)
            snprintf(err, errlen, "no model or no options");
        return NULL;
    }
    if (cvfmu_options_problem(model, o, err, errlen))
        return NULL;
    cvfmu_sim *s = calloc(1, sizeof *s);
    if (!s) {
        if (err && errlen)
            snprintf(err, errlen, "out of memory");
        return NULL;
    }
    s->model = model;
    s->nq = model->nq;
    s->n = model->n;
    s->m = model->m;
    s->nh = model->nh;
    s->nw = model->nw;
    s->np = model->np;
    s->ne = model->ne;
    s->nout = model->nout;
    s->method = cvfmu_method_of(o->method);
    s->tableau = cvfmu_tableau_of(o->integrator);
    s->track = o->track_diagnostics;
    s->rtol = o->rtol;
    s->atol = o->atol;
    s->max_steps = o->max_steps;
    s->max_steps_per_second = o->max_steps_per_second;
    s->qnames = o->coordinate_names;
    s->unames = o->speed_names;
    int fail = 0;
    s->alpha = calloc(s->m ? (size_t)s->m : 1, sizeof(double));
    s->beta = calloc(s->m ? (size_t)s->m : 1, sizeof(double));
    if (!s->alpha || !s->beta) {
        fail = 1;
    } else if (s->method->configure) {
        s->method->configure(s, o);  /* gains and n_own, position projection */
    }
    s->ny = s->nq + s->n + s->n_own;
    buffer b[MAX_BUFFERS];
    size_t count = buffers(s, b);
    for (size_t i = 2; i < count && !fail; ++i) {  /* alpha and beta are there */
        *b[i].field = calloc(b[i].count ? b[i].count : 1, sizeof(double));
        fail |= !*b[i].field;
    }
    s->on = calloc(s->ne ? (size_t)s->ne : 1, sizeof(int));
    s->G_dep_piv = calloc(s->m ? (size_t)s->m : 1, sizeof(int));
    s->newton_piv = calloc(s->nh ? (size_t)s->nh : 1, sizeof(int));
    fail |= !s->on || !s->G_dep_piv || !s->newton_piv;
    fail |= cvfmu_rk_alloc(&s->rk, s->tableau, s->ny, s->rtol, s->atol, cvfmu_sim_rhs,
                           cvfmu_sim_post_step, s) != CVFMU_OK;
    s->path = cvfmu_metric_path_of(model);  /* dense or sparse, once */
    fail |= s->path->alloc(s) != CVFMU_OK;
    if (fail) {
        cvfmu_sim_free(s);
        if (err && errlen)
            snprintf(err, errlen, "out of memory");
        return NULL;
    }
    s->rank_lost_before = -1;
    return s;
}

/* The native simulation: the methods of cvfmu.methods and the integrators of
 * cvfmu.integrators (with scipy's step-size control) behind cvfmu_sim.h. C99, libm only.
 *
 * The arithmetic follows the Python reference expression by expression (stage sums in
 * stage order, y + h * (K^T a) or (K^T a) * h where scipy writes it so), which keeps the
 * two equal to rounding; the remaining differences come from the BLAS kernels numpy uses
 * (vectorized sums, fused multiply-adds) and stay at the level of a few ulps per step.
 */
#include "cvfmu_sim.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_linalg.h"
#include "cvfmu_tableaux.h"

#define ERR_LEN 1024
#define NOTE_LEN 512
#define MAX_NOTES 4
#define RANK_CUTOFF 1e-4
#define SAFETY 0.9
#define MIN_FACTOR 0.2
#define MAX_FACTOR 10.0
#define POSITION_TOL 1e-14
#define MAX_NEWTON 20
#define STATE_HEAD 9  /* ny, nw, t, h, n_steps, n_rhs, max_abs_V, max_residual, energy */

struct cvfmu_sim {
    const cvfmu_model *model;
    int nq, n, m, nh, nw, np, ne, nout, ny;
    int method, project, integrator, track, integral;
    double rtol, atol;
    double *alpha, *beta;
    const char *const *qnames;
    const char *const *unames;
    int initialized;

    double *p, *w;
    int *on;

    /* Simulation's own state */
    double t, h;
    double *y;
    long n_steps, n_rhs;
    double max_abs_V, max_residual, projection_energy;
    int inputs_changed;
    int consistent;  /* the consistent start was asked: again for inputs set before step 1 */

    /* the integrator (scipy's OdeSolver state) */
    int has_solver, finished;
    const double *tA, *tB, *tC, *tE, *tE3;
    int stages;
    double error_exponent, solver_rtol;
    double st, h_abs, t_bound;
    double *sy, *sf, *K, *ynew, *ytmp, *scale, *err, *err3, *ymoved;

    /* the reimpose method's memory (not part of a saved state, as in Python) */
    int watch_rank, rank_lost_before; /* -1: not stepped yet */
    double energy_change;

    /* the mass metric of one configuration */
    double *M, *R, *X, *W, *RW, *gain, *Bm, *lsq_work, *zv;
    const double *metric_G;
    int metric_rows, has_gain, lost_rank;

    /* model evaluations and scratch */
    double *G, *g, *gam, *qd, *f, *a0, *ud, *rv, *cv, *tn, *tn2, *target;
    double *Amap, *Phi, *Phiq, *GA, *qtmp, *unew, *GD, *Vv, *resid, *svd_work;
    int *piv;
    double *saved;

    cvfmu_note_fn note_fn;
    void *note_ctx;
    int n_notes;
    char notes[MAX_NOTES][NOTE_LEN];
    char err_msg[ERR_LEN];
};

/* ---------------------------------------------------------------- messages */

static void set_error(cvfmu_sim *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->err_msg, ERR_LEN, fmt, ap);
    va_end(ap);
}

/* Python's repr of a float: the shortest digits that read back the same, in fixed
 * notation for exponents -4..15 and with ".0" on whole numbers, else as 1e-05. */
static void py_repr(double v, char *out, size_t len)
{
    if (isnan(v)) {
        snprintf(out, len, "nan");
        return;
    }
    if (isinf(v)) {
        snprintf(out, len, v > 0 ? "inf" : "-inf");
        return;
    }
    char buf[64];
    int prec;
    for (prec = 1; prec <= 17; ++prec) {
        snprintf(buf, sizeof buf, "%.*e", prec - 1, v);
        if (strtod(buf, NULL) == v)
            break;
    }
    /* buf = [-]d.ddde[+-]xx: split digits and exponent */
    char digits[32];
    int nd = 0, neg = buf[0] == '-';
    const char *c = buf + neg;
    for (; *c && *c != 'e'; ++c)
        if (*c >= '0' && *c <= '9')
            digits[nd++] = *c;
    digits[nd] = '\0';
    int ex = atoi(c + 1);
    while (nd > 1 && digits[nd - 1] == '0')
        digits[--nd] = '\0';
    char body[48];
    size_t k = 0;
    if (ex >= -4 && ex < 16) {
        if (ex < 0) {
            k += (size_t)snprintf(body + k, sizeof body - k, "0.");
            for (int i = 0; i < -ex - 1; ++i)
                body[k++] = '0';
            for (int i = 0; i < nd; ++i)
                body[k++] = digits[i];
        } else {
            for (int i = 0; i <= ex; ++i)
                body[k++] = i < nd ? digits[i] : '0';
            body[k++] = '.';
            if (nd > ex + 1)
                for (int i = ex + 1; i < nd; ++i)
                    body[k++] = digits[i];
            else
                body[k++] = '0';
        }
        body[k] = '\0';
    } else {
        k += (size_t)snprintf(body, sizeof body, "%c", digits[0]);
        if (nd > 1)
            k += (size_t)snprintf(body + k, sizeof body - k, ".%s", digits + 1);
        snprintf(body + k, sizeof body - k, "e%c%02d", ex < 0 ? '-' : '+', abs(ex));
    }
    snprintf(out, len, "%s%s", neg ? "-" : "", body);
}

static void add_note(cvfmu_sim *s, const char *text)
{
    if (s->n_notes < MAX_NOTES) {
        snprintf(s->notes[s->n_notes], NOTE_LEN, "%s", text);
        s->n_notes++;
    }
    if (s->note_fn)
        s->note_fn(s->note_ctx, text);
}

static void name_of(const char *const *names, char kind, int i, char *out, size_t len)
{
    if (names && names[i])
        snprintf(out, len, "%s", names[i]);
    else
        snprintf(out, len, "%c[%d]", kind, i);
}

/* ---------------------------------------------------------------- small vector helpers */

static double norm2(const double *x, int n)
{
    double r = 0.0;
    for (int i = 0; i < n; ++i)
        r += x[i] * x[i];
    return sqrt(r);
}

static double max_abs(const double *x, int n)
{
    double r = 0.0;  /* numpy's max(initial=0.0) of |x|; NaN propagates */
    for (int i = 0; i < n; ++i) {
        double a = fabs(x[i]);
        if (a > r || isnan(a))
            r = a;
    }
    return r;
}

/* out = A x, A (rows x cols) row-major, products summed in column order */
static void matvec(int rows, int cols, const double *a, const double *x, double *out)
{
    for (int i = 0; i < rows; ++i) {
        double acc = 0.0;
        for (int j = 0; j < cols; ++j)
            acc += a[i * cols + j] * x[j];
        out[i] = acc;
    }
}

/* x . y as numpy's dot (BLAS ddot) sums it: in order, each product fused with the sum */
static double dot(const double *x, const double *y, int n)
{
    double acc = 0.0;
    for (int i = 0; i < n; ++i)
        acc = fma(x[i], y[i], acc);
    return acc;
}

/* rms norm of scipy's common.norm: sqrt(x . x) / sqrt(size) */
static double rms(const double *x, int n)
{
    double acc = dot(x, x, n);
    return sqrt(acc) / sqrt((double)n);
}

/* ---------------------------------------------------------------- allocation */

static void *zalloc(size_t count, size_t size, int *fail)
{
    void *ptr = calloc(count ? count : 1, size);
    if (!ptr)
        *fail = 1;
    return ptr;
}

void cvfmu_sim_free(cvfmu_sim *s)
{
    if (!s)
        return;
    double **d[] = {&s->alpha, &s->beta, &s->p, &s->w, &s->y, &s->sy, &s->sf, &s->K,
                    &s->ynew, &s->ytmp, &s->scale, &s->err, &s->err3, &s->ymoved, &s->M,
                    &s->R, &s->X, &s->W, &s->RW, &s->gain, &s->Bm, &s->lsq_work, &s->zv,
                    &s->G, &s->g, &s->gam, &s->qd, &s->f, &s->a0, &s->ud, &s->rv, &s->cv,
                    &s->tn, &s->tn2, &s->target, &s->Amap, &s->Phi, &s->Phiq, &s->GA,
                    &s->qtmp, &s->unew, &s->GD, &s->Vv, &s->resid, &s->svd_work, &s->saved};
    for (size_t i = 0; i < sizeof d / sizeof d[0]; ++i)
        free(*d[i]);
    free(s->on);
    free(s->piv);
    free(s);
}

static const char *integrator_name(int k)
{
    return k == CVFMU_KUTTA_MERSON ? "kutta_merson" : k == CVFMU_RK45 ? "RK45" : "DOP853";
}

static const char *method_name(int k)
{
    return k == CVFMU_METHOD_NONE ? "none" : k == CVFMU_METHOD_REIMPOSE ? "reimpose"
                                                                         : "baumgarte";
}

static int options_problem(const cvfmu_model *model, const cvfmu_options *o, char *err,
                           size_t errlen)
{
    char msg[ERR_LEN] = "", num[64];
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
    if (o->method < 0 || o->method > 2)
        PROBLEM("`method` must be one of none, baumgarte, reimpose, eliminate, got %d "
                "(the native runtime has none, reimpose and baumgarte)", o->method);
    if (o->integrator < 0 || o->integrator > 2)
        PROBLEM("`integrator` must be one of kutta_merson, RK45, DOP853, got %d",
                o->integrator);
    if (!(isfinite(o->rtol) && o->rtol > 0)) {
        py_repr(o->rtol, num, sizeof num);
        PROBLEM("`rtol` must be a positive finite number, got %s", num);
    }
    if (!(isfinite(o->atol) && o->atol > 0)) {
        py_repr(o->atol, num, sizeof num);
        PROBLEM("`atol` must be a positive finite number, got %s", num);
    }
    if (!k && o->project_positions && o->method != CVFMU_METHOD_REIMPOSE)
        PROBLEM("`project_positions` works with method 'reimpose' only, got method '%s'",
                method_name(o->method));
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
                    py_repr(gains[j], num, sizeof num);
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
    if (options_problem(model, o, err, errlen))
        return NULL;
    int fail = 0;
    cvfmu_sim *s = zalloc(1, sizeof *s, &fail);
    if (fail) {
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
    s->method = o->method;
    s->project = o->project_positions && o->method == CVFMU_METHOD_REIMPOSE;
    s->integrator = o->integrator;
    s->track = o->track_diagnostics;
    s->rtol = o->rtol;
    s->atol = o->atol;
    s->qnames = o->coordinate_names;
    s->unames = o->speed_names;
    int nq = s->nq, n = s->n, m = s->m, nh = s->nh;
    size_t sz = sizeof(double);
    s->alpha = zalloc((size_t)m, sz, &fail);
    s->beta = zalloc((size_t)m, sz, &fail);
    if (!fail && s->method == CVFMU_METHOD_BAUMGARTE) {
        for (int i = 0; i < m; ++i) {
            s->alpha[i] = o->alpha ? o->alpha[i] : 0.0;
            s->beta[i] = o->beta ? o->beta[i] : 0.0;
            if (s->beta[i] != 0.0)
                s->integral = 1;
        }
    }
    s->ny = nq + n + (s->integral ? m : 0);
    int ny = s->ny;
    switch (s->integrator) {
    case CVFMU_KUTTA_MERSON:
        s->tA = cvfmu_km_A, s->tB = cvfmu_km_B, s->tC = cvfmu_km_C, s->tE = cvfmu_km_E;
        s->stages = CVFMU_KM_STAGES;
        s->error_exponent = -1.0 / (CVFMU_KM_ERROR_ORDER + 1);
        break;
    case CVFMU_RK45:
        s->tA = cvfmu_rk45_A, s->tB = cvfmu_rk45_B, s->tC = cvfmu_rk45_C, s->tE = cvfmu_rk45_E;
        s->stages = CVFMU_RK45_STAGES;
        s->error_exponent = -1.0 / (CVFMU_RK45_ERROR_ORDER + 1);
        break;
    default:
        s->tA = cvfmu_dop853_A, s->tB = cvfmu_dop853_B, s->tC = cvfmu_dop853_C;
        s->tE = cvfmu_dop853_E5, s->tE3 = cvfmu_dop853_E3;
        s->stages = CVFMU_DOP853_STAGES;
        s->error_exponent = -1.0 / (CVFMU_DOP853_ERROR_ORDER + 1);
        break;
    }
    int mm = m > nh ? m : nh;
    size_t mx = (size_t)(n > nq ? n : nq);
    s->p = zalloc((size_t)model->np, sz, &fail);
    s->w = zalloc((size_t)model->nw, sz, &fail);
    s->on = zalloc((size_t)model->ne, sizeof(int), &fail);
    s->y = zalloc((size_t)ny, sz, &fail);
    s->sy = zalloc((size_t)ny, sz, &fail);
    s->sf = zalloc((size_t)ny, sz, &fail);
    s->K = zalloc((size_t)(s->stages + 1) * (size_t)ny, sz, &fail);
    s->ynew = zalloc((size_t)ny, sz, &fail);
    s->ytmp = zalloc((size_t)ny, sz, &fail);
    s->scale = zalloc((size_t)ny, sz, &fail);
    s->err = zalloc((size_t)ny, sz, &fail);
    s->err3 = zalloc((size_t)ny, sz, &fail);
    s->ymoved = zalloc((size_t)ny, sz, &fail);
    s->M = zalloc((size_t)(n * n), sz, &fail);
    s->R = zalloc((size_t)(n * n), sz, &fail);
    s->X = zalloc((size_t)(n * mm), sz, &fail);
    s->W = zalloc((size_t)(mm * mm), sz, &fail);
    s->RW = zalloc((size_t)(mm * mm), sz, &fail);
    s->gain = zalloc((size_t)(n * mm), sz, &fail);
    s->Bm = zalloc((size_t)(n * mm), sz, &fail);
    s->lsq_work = zalloc((size_t)(n * mm + mm * mm + mm + n * n + n), sz, &fail);
    s->zv = zalloc((size_t)n, sz, &fail);
    s->G = zalloc((size_t)(m * n), sz, &fail);
    s->g = zalloc((size_t)m, sz, &fail);
    s->gam = zalloc((size_t)m, sz, &fail);
    s->qd = zalloc((size_t)nq, sz, &fail);
    s->f = zalloc((size_t)n, sz, &fail);
    s->a0 = zalloc((size_t)n, sz, &fail);
    s->ud = zalloc((size_t)n, sz, &fail);
    s->rv = zalloc((size_t)mm, sz, &fail);
    s->cv = zalloc(mx, sz, &fail);
    s->tn = zalloc(mx, sz, &fail);
    s->tn2 = zalloc(mx, sz, &fail);
    s->target = zalloc((size_t)m, sz, &fail);
    s->Amap = zalloc((size_t)(nq * n), sz, &fail);
    s->Phi = zalloc((size_t)nh, sz, &fail);
    s->Phiq = zalloc((size_t)(nh * nq), sz, &fail);
    s->GA = zalloc((size_t)(nh * n), sz, &fail);
    s->qtmp = zalloc((size_t)nq, sz, &fail);
    s->unew = zalloc((size_t)n, sz, &fail);
    s->GD = zalloc((size_t)(mm * mm), sz, &fail);
    s->Vv = zalloc((size_t)mm, sz, &fail);
    s->resid = zalloc((size_t)mm, sz, &fail);
    s->svd_work = zalloc((size_t)(2 * mm * mm + mm + n * n + 2 * n), sz, &fail);
    s->piv = zalloc((size_t)(mm > 0 ? mm : 1), sizeof(int), &fail);
    s->saved = zalloc(cvfmu_sim_state_size(s), sz, &fail);
    if (fail) {
        cvfmu_sim_free(s);
        if (err && errlen)
            snprintf(err, errlen, "out of memory");
        return NULL;
    }
    s->rank_lost_before = -1;
    return s;
}

/* ---------------------------------------------------------------- the mass metric */

/* MassMetric(M, G) with G (rows x n): Cholesky of M, W = G M^-1 G^T and, where W is well
 * conditioned, the gain M^-1 G^T W^-1. Fails where M is not positive definite. */
static int metric_factor(cvfmu_sim *s, const double *M, const double *G, int rows)
{
    int n = s->n;
    memcpy(s->R, M, sizeof(double) * (size_t)(n * n));
    if (cvfmu_chol_upper(n, s->R) != 0) {
        set_error(s, "mass matrix M is not positive definite");
        return -1;
    }
    s->metric_G = G;
    s->metric_rows = rows;
    s->has_gain = 0;
    s->lost_rank = 0;
    if (rows == 0)
        return 0;
    for (int k = 0; k < n; ++k)  /* X = M^-1 G^T */
        for (int j = 0; j < rows; ++j)
            s->X[k * rows + j] = G[j * n + k];
    cvfmu_chol_solve(n, s->R, rows, s->X);
    for (int i = 0; i < rows; ++i)
        for (int j = 0; j < rows; ++j) {
            double acc = 0.0;
            for (int k = 0; k < n; ++k)  /* numpy's matmul (dgemm): fused, in order */
                acc = fma(G[i * n + k], s->X[k * rows + j], acc);
            s->W[i * rows + j] = acc;
        }
    memcpy(s->RW, s->W, sizeof(double) * (size_t)(rows * rows));
    if (cvfmu_chol_upper(rows, s->RW) == 0) {
        double dmin = INFINITY, dmax = -INFINITY;
        for (int i = 0; i < rows; ++i) {
            double d = s->RW[i * rows + i];
            d = d * d;
            if (d < dmin)
                dmin = d;
            if (d > dmax)
                dmax = d;
        }
        if (dmin > RANK_CUTOFF * RANK_CUTOFF * dmax) {
            /* gain = (W^-1 X^T)^T, solved for the n columns of X^T */
            double *Y = s->Bm;
            for (int i = 0; i < rows; ++i)
                for (int k = 0; k < n; ++k)
                    Y[i * n + k] = s->X[k * rows + i];
            cvfmu_chol_solve(rows, s->RW, n, Y);
            for (int k = 0; k < n; ++k)
                for (int i = 0; i < rows; ++i)
                    s->gain[k * rows + i] = Y[i * n + k];
            s->has_gain = 1;
        }
    }
    return 0;
}

static void metric_solve(cvfmu_sim *s, const double *f, double *out)
{
    memcpy(out, f, sizeof(double) * (size_t)s->n);
    cvfmu_chol_solve(s->n, s->R, 1, out);
}

/* out = M^-1 G^T (G M^-1 G^T)^+ r: the gain where W is well conditioned, else the
 * minimum-norm z of B^T z = r with B = L^-1 G^T (rcond RANK_CUTOFF), out = L^-T z */
static void metric_correction(cvfmu_sim *s, const double *r, double *out)
{
    int n = s->n, rows = s->metric_rows;
    if (s->has_gain) {
        matvec(n, rows, s->gain, r, out);
        return;
    }
    if (rows == 0) {
        for (int i = 0; i < n; ++i)
            out[i] = 0.0;
        return;
    }
    const double *G = s->metric_G;
    double *BT = s->Bm;  /* B^T (rows x n): row j = (L^-1 G^T)_j column */
    for (int j = 0; j < rows; ++j) {
        memcpy(BT + j * n, G + j * n, sizeof(double) * (size_t)n);
        cvfmu_trsv_upper_t(n, s->R, BT + j * n);
    }
    int rank = cvfmu_lstsq_minnorm(rows, n, BT, r, RANK_CUTOFF, s->zv, s->lsq_work);
    s->lost_rank = rows - rank;
    memcpy(out, s->zv, sizeof(double) * (size_t)n);
    cvfmu_trsv_upper(n, s->R, out);
}

/* ---------------------------------------------------------------- the model, per method */

static int rhs(cvfmu_sim *s, double t, const double *y, double *out)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, m = s->m;
    const double *q = y, *u = y + nq;
    s->n_rhs++;
    md->qdot(t, q, u, s->w, s->p, s->qd);
    md->mass_matrix(t, q, s->w, s->p, s->M);
    md->forces(t, q, u, s->w, s->p, s->on, s->f);
    if (m)
        md->constraints(t, q, s->w, s->p, s->G, s->g);
    if (m)
        md->gamma(t, q, u, s->w, s->p, s->gam);
    double *target = s->gam;
    if (s->method == CVFMU_METHOD_BAUMGARTE && m) {
        /* gamma - 2 alpha (G u - g) - beta^2 int V */
        matvec(m, n, s->G, u, s->rv);
        for (int i = 0; i < m; ++i) {
            s->target[i] = s->gam[i] - 2.0 * s->alpha[i] * (s->rv[i] - s->g[i]);
            if (s->integral)
                s->target[i] = s->target[i] - s->beta[i] * s->beta[i] * y[nq + n + i];
        }
        target = s->target;
    }
    if (metric_factor(s, s->M, s->G, m))
        return -1;
    /* constrained accelerations with one refinement pass */
    metric_solve(s, s->f, s->a0);
    matvec(m, n, s->G, s->a0, s->rv);
    for (int i = 0; i < m; ++i)
        s->rv[i] = target[i] - s->rv[i];
    metric_correction(s, s->rv, s->cv);
    for (int i = 0; i < n; ++i)
        s->ud[i] = s->a0[i] + s->cv[i];
    matvec(m, n, s->G, s->ud, s->rv);
    for (int i = 0; i < m; ++i)
        s->rv[i] = target[i] - s->rv[i];
    metric_correction(s, s->rv, s->cv);
    for (int i = 0; i < nq; ++i)
        out[i] = s->qd[i];
    for (int i = 0; i < n; ++i)
        out[nq + i] = s->ud[i] + s->cv[i];
    if (s->integral) {
        matvec(m, n, s->G, u, s->rv);
        for (int i = 0; i < m; ++i)
            out[nq + n + i] = s->rv[i] - s->g[i];
    }
    return 0;
}

/* V = G_D^-1 (G u - g), or its minimum-norm least-squares value where G_D is (nearly)
 * singular (Mechanism.violation_and_residual) */
static void violation_and_residual(cvfmu_sim *s, double t, const double *q, const double *u,
                                   double *V, double *residual)
{
    int n = s->n, m = s->m;
    if (!m)
        return;
    const int *dep = s->model->dependent_speeds;
    s->model->constraints(t, q, s->w, s->p, s->G, s->g);
    matvec(m, n, s->G, u, residual);
    for (int i = 0; i < m; ++i)
        residual[i] -= s->g[i];
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            s->GD[i * m + j] = s->G[i * n + dep[j]];
    double gd_max = max_abs(s->GD, m * m);
    if (cvfmu_lu_factor(m, s->GD, s->piv) == 0) {
        memcpy(V, residual, sizeof(double) * (size_t)m);
        cvfmu_lu_solve(m, s->GD, s->piv, V);
        int finite = 1;
        for (int i = 0; i < m; ++i)
            finite &= isfinite(V[i]) != 0;
        double gain = max_abs(V, m) * gd_max;
        if (finite && gain * RANK_CUTOFF <= max_abs(residual, m))
            return;
    }
    for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j)
            s->GD[i * m + j] = s->G[i * n + dep[j]];
    cvfmu_lstsq_minnorm(m, m, s->GD, residual, RANK_CUTOFF, V, s->svd_work);
}

static void rank_note(cvfmu_sim *s, double t, int lost, int rows, int first)
{
    char text[NOTE_LEN];
    if (first)
        snprintf(text, sizeof text,
                 "from the first step (t = %.4g s) the constraints have rank %d with %d rows: "
                 "%d redundant (or the start is a singular position); the imposition leaves "
                 "the redundant directions out (the minimum-norm correction in the mass "
                 "metric)", t, rows - lost, rows, lost);
    else
        snprintf(text, sizeof text,
                 "at t = %.4g s the constraints lost %d of their %d ranks (a singular "
                 "position): imposing the speeds alone cannot tell the branches apart there "
                 "and takes kinetic energy out at each such crossing; set project_positions "
                 "= true to hold the positions on Phi(q) = 0", t, lost, rows);
    add_note(s, text);
}

/* Newton with the metric frozen at the step's end: q <- q - A M^-1 G_h^T (G_h M^-1
 * G_h^T)^+ Phi, G_h = Phi_q A, to max|Phi| <= tol (Reimpose.project_coordinates) */
static int project_coordinates(cvfmu_sim *s, double t, double *q)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, nh = s->nh;
    md->mass_matrix(t, q, s->w, s->p, s->M);
    int have_A = md->speed_map != NULL;
    if (have_A)
        md->speed_map(t, q, s->w, s->p, s->Amap);
    for (int it = 0; it < MAX_NEWTON; ++it) {
        md->holonomic(t, q, s->w, s->p, s->Phi, s->Phiq);
        if (max_abs(s->Phi, nh) <= POSITION_TOL)
            return 0;
        const double *Gh = s->Phiq;
        if (have_A) {
            for (int i = 0; i < nh; ++i)
                for (int j = 0; j < n; ++j) {
                    double acc = 0.0;
                    for (int k = 0; k < nq; ++k)  /* dgemm: fused, in order */
                        acc = fma(s->Phiq[i * nq + k], s->Amap[k * n + j], acc);
                    s->GA[i * n + j] = acc;
                }
            Gh = s->GA;
        }
        if (metric_factor(s, s->M, Gh, nh))
            return -1;
        metric_correction(s, s->Phi, s->tn);
        if (have_A) {
            matvec(nq, n, s->Amap, s->tn, s->tn2);
            for (int i = 0; i < nq; ++i)
                q[i] = q[i] - s->tn2[i];
        } else {
            for (int i = 0; i < nq; ++i)
                q[i] = q[i] - s->tn[i];
        }
    }
    md->holonomic(t, q, s->w, s->p, s->Phi, s->Phiq);
    double worst = max_abs(s->Phi, nh);
    if (worst <= 100 * POSITION_TOL)
        return 0;
    set_error(s, "position projection did not converge: max|Phi| = %.3e after %d Newton "
              "steps", worst, MAX_NEWTON);
    return -1;
}

/* Reimpose.post_step: u jumps onto G u = g in the kinetic-energy metric (two passes) */
static int reimpose(cvfmu_sim *s, double t, const double *y, double *out)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, m = s->m;
    double *q = s->qtmp;
    const double *u = y + nq;
    memcpy(q, y, sizeof(double) * (size_t)nq);
    if (s->project && project_coordinates(s, t, q))
        return -1;
    if (m)
        md->constraints(t, q, s->w, s->p, s->G, s->g);
    md->mass_matrix(t, q, s->w, s->p, s->M);
    if (metric_factor(s, s->M, s->G, m))
        return -1;
    double *u1 = s->unew;
    matvec(m, n, s->G, u, s->rv);
    for (int i = 0; i < m; ++i)
        s->rv[i] -= s->g[i];
    metric_correction(s, s->rv, s->cv);
    for (int i = 0; i < n; ++i)
        u1[i] = u[i] - s->cv[i];
    matvec(m, n, s->G, u1, s->rv);
    for (int i = 0; i < m; ++i)
        s->rv[i] -= s->g[i];
    metric_correction(s, s->rv, s->cv);
    for (int i = 0; i < n; ++i)
        u1[i] = u1[i] - s->cv[i];
    if (s->watch_rank) {
        int first = s->rank_lost_before < 0;
        if (s->lost_rank > (first ? 0 : s->rank_lost_before))
            rank_note(s, t, s->lost_rank, m, first);
        if (first)
            s->rank_lost_before = s->lost_rank;
        else if (s->lost_rank > s->rank_lost_before)
            s->watch_rank = 0;
    }
    /* KE(u) - KE(u+) as 1/2 (u - u+)^T M (u + u+): no cancellation of large terms */
    for (int i = 0; i < n; ++i)
        s->tn[i] = 0.5 * (u[i] - u1[i]);
    double e = 0.0;
    for (int j = 0; j < n; ++j) {
        double acc = 0.0;
        for (int i = 0; i < n; ++i)
            acc += s->tn[i] * s->M[i * n + j];
        e += acc * (u[j] + u1[j]);
    }
    s->energy_change = e;
    memcpy(out, q, sizeof(double) * (size_t)nq);
    memcpy(out + nq, u1, sizeof(double) * (size_t)n);
    for (int i = nq + n; i < s->ny; ++i)
        out[i] = y[i];
    return 0;
}

/* Simulation._post_step: the method's hook, then the diagnostics. *moved says whether
 * the hook gave a new state (out), which makes the integrator re-evaluate f there. */
static int post_step(cvfmu_sim *s, double t, const double *y, double *out, int *moved)
{
    const double *ynew = y;
    *moved = 0;
    if (s->method == CVFMU_METHOD_REIMPOSE) {
        if (reimpose(s, t, y, out))
            return -1;
        ynew = out;
        *moved = 1;
    }
    s->projection_energy += s->method == CVFMU_METHOD_REIMPOSE ? s->energy_change : 0.0;
    if (s->track && s->m) {
        violation_and_residual(s, t, ynew, ynew + s->nq, s->Vv, s->resid);
        double v = max_abs(s->Vv, s->m), r = max_abs(s->resid, s->m);
        if (v > s->max_abs_V || isnan(v))
            s->max_abs_V = v;
        if (r > s->max_residual || isnan(r))
            s->max_residual = r;
    }
    return 0;
}

/* ---------------------------------------------------------------- the integrators */

/* scipy's select_initial_step (Hairer, Norsett & Wanner, II.4) */
static int select_initial_step(cvfmu_sim *s, double *h_out)
{
    int ny = s->ny;
    double t0 = s->st, interval = fabs(s->t_bound - t0);
    if (ny == 0) {
        *h_out = INFINITY;
        return 0;
    }
    if (interval == 0.0) {
        *h_out = 0.0;
        return 0;
    }
    int order = s->integrator == CVFMU_KUTTA_MERSON ? CVFMU_KM_ERROR_ORDER
              : s->integrator == CVFMU_RK45         ? CVFMU_RK45_ERROR_ORDER
                                                    : CVFMU_DOP853_ERROR_ORDER;
    double *scale = s->scale, *tmp = s->err;
    for (int i = 0; i < ny; ++i)
        scale[i] = s->atol + fabs(s->sy[i]) * s->solver_rtol;
    for (int i = 0; i < ny; ++i)
        tmp[i] = s->sy[i] / scale[i];
    double d0 = rms(tmp, ny);
    for (int i = 0; i < ny; ++i)
        tmp[i] = s->sf[i] / scale[i];
    double d1 = rms(tmp, ny);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (interval < h0)
        h0 = interval;
    for (int i = 0; i < ny; ++i)
        s->ytmp[i] = s->sy[i] + h0 * s->sf[i];
    double *f1 = s->ynew;
    if (rhs(s, t0 + h0, s->ytmp, f1))
        return -1;
    for (int i = 0; i < ny; ++i)
        tmp[i] = (f1[i] - s->sf[i]) / scale[i];
    double d2 = rms(tmp, ny) / h0;
    double h1;
    if (d1 <= 1e-15 && d2 <= 1e-15)
        h1 = fmax(1e-6, h0 * 1e-3);
    else
        h1 = pow(0.01 / (d2 > d1 ? d2 : d1), 1.0 / (order + 1));
    double h = 100 * h0;
    if (h1 < h)
        h = h1;
    if (interval < h)
        h = interval;
    *h_out = h;
    return 0;
}

/* make_solver: f at the start, then scipy's first step or min(first_step, t_bound - t0) */
static int make_solver(cvfmu_sim *s, double t_bound, double first_step)
{
    s->st = s->t;
    s->t_bound = t_bound;
    memcpy(s->sy, s->y, sizeof(double) * (size_t)s->ny);
    s->solver_rtol = s->rtol < 100 * DBL_EPSILON ? 100 * DBL_EPSILON : s->rtol;
    s->finished = 0;
    if (rhs(s, s->st, s->sy, s->sf))
        return -1;
    if (first_step > 0) {
        double room = t_bound - s->st;
        s->h_abs = first_step < room ? first_step : room;
    } else if (select_initial_step(s, &s->h_abs)) {
        return -1;
    }
    s->has_solver = 1;
    return 0;
}

static void stage_sum(const cvfmu_sim *s, int rows, const double *a, double *out)
{
    /* out = K[:rows]^T a, stage by stage */
    int ny = s->ny;
    for (int i = 0; i < ny; ++i) {
        double acc = 0.0;
        for (int j = 0; j < rows; ++j)
            acc += s->K[j * ny + i] * a[j];
        out[i] = acc;
    }
}

static double error_norm(cvfmu_sim *s, double h)
{
    int ny = s->ny, st = s->stages;
    if (s->integrator == CVFMU_KUTTA_MERSON) {
        /* norm(h * (K[:5]^T E[:5]) / scale) */
        stage_sum(s, st, s->tE, s->err);
        for (int i = 0; i < ny; ++i)
            s->err[i] = h * s->err[i] / s->scale[i];
        return rms(s->err, ny);
    }
    if (s->integrator == CVFMU_RK45) {
        /* norm(np.dot(K.T, E) * h / scale) */
        stage_sum(s, st + 1, s->tE, s->err);
        for (int i = 0; i < ny; ++i)
            s->err[i] = s->err[i] * h / s->scale[i];
        return rms(s->err, ny);
    }
    /* DOP853._estimate_error_norm */
    stage_sum(s, st + 1, s->tE, s->err);
    stage_sum(s, st + 1, s->tE3, s->err3);
    for (int i = 0; i < ny; ++i) {
        s->err[i] = s->err[i] / s->scale[i];
        s->err3[i] = s->err3[i] / s->scale[i];
    }
    double n5 = sqrt(dot(s->err, s->err, ny)), n3 = sqrt(dot(s->err3, s->err3, ny));
    double e5n2 = n5 * n5, e3n2 = n3 * n3;
    if (e5n2 == 0 && e3n2 == 0)
        return 0.0;
    double denom = e5n2 + 0.01 * e3n2;
    return fabs(h) * e5n2 / sqrt(denom * ny);
}

/* One accepted step of scipy's RungeKutta._step_impl (RK45, DOP853) followed by the
 * _PostStep hook; or of _ImposeBeforeLastStage (Kutta-Merson), where the hook runs before
 * f(t_new, y_new), which seeds the next step. Returns 0, or -1 with the reason set;
 * *too_small says the step size fell below the spacing of the numbers. */
static int rk_step(cvfmu_sim *s, int *too_small)
{
    int ny = s->ny, st = s->stages, km = s->integrator == CVFMU_KUTTA_MERSON;
    double t = s->st;
    const double *y = s->sy;
    double min_step = 10 * fabs(nextafter(t, INFINITY) - t);
    double h_abs = s->h_abs;
    if (h_abs < min_step)
        h_abs = min_step;
    int rejected = 0;
    double t_new, h;
    *too_small = 0;
    for (;;) {
        if (h_abs < min_step) {
            *too_small = 1;
            return -1;
        }
        t_new = t + h_abs;
        if (t_new - s->t_bound > 0)
            t_new = s->t_bound;
        h = t_new - t;
        h_abs = fabs(h);
        memcpy(s->K, s->sf, sizeof(double) * (size_t)ny);
        for (int k = 1; k < st; ++k) {
            stage_sum(s, k, s->tA + k * st, s->err);
            if (km)
                for (int i = 0; i < ny; ++i)
                    s->ytmp[i] = y[i] + h * s->err[i];
            else
                for (int i = 0; i < ny; ++i)
                    s->ytmp[i] = y[i] + s->err[i] * h;
            if (rhs(s, t + s->tC[k] * h, s->ytmp, s->K + k * ny))
                return -1;
        }
        stage_sum(s, st, s->tB, s->err);
        for (int i = 0; i < ny; ++i)
            s->ynew[i] = y[i] + h * s->err[i];
        if (!km && rhs(s, t + h, s->ynew, s->K + st * ny))
            return -1;
        for (int i = 0; i < ny; ++i) {
            double a = fabs(y[i]), b = fabs(s->ynew[i]);
            s->scale[i] = s->atol + (a > b || isnan(a) ? a : b) * s->solver_rtol;
        }
        double en = error_norm(s, h);
        if (en < 1) {
            double factor = en == 0 ? MAX_FACTOR : SAFETY * pow(en, s->error_exponent);
            if (factor > MAX_FACTOR)
                factor = MAX_FACTOR;
            if (rejected && factor > 1)
                factor = 1;
            h_abs *= factor;
            break;
        }
        double shrink = SAFETY * pow(en, s->error_exponent);
        h_abs *= shrink > MIN_FACTOR ? shrink : MIN_FACTOR;
        rejected = 1;
    }
    int moved;
    if (km) {
        if (post_step(s, t_new, s->ynew, s->ymoved, &moved))
            return -1;
        const double *yn = moved ? s->ymoved : s->ynew;
        if (rhs(s, t_new, yn, s->K + st * ny))
            return -1;
        memcpy(s->sy, yn, sizeof(double) * (size_t)ny);
        memcpy(s->sf, s->K + st * ny, sizeof(double) * (size_t)ny);
        s->st = t_new;
        s->h_abs = h_abs;
    } else {
        memcpy(s->sy, s->ynew, sizeof(double) * (size_t)ny);
        memcpy(s->sf, s->K + st * ny, sizeof(double) * (size_t)ny);
        s->st = t_new;
        s->h_abs = h_abs;
        if (post_step(s, s->st, s->sy, s->ymoved, &moved))
            return -1;
        if (moved) {  /* _move_state: the first stage of the next step is f at the new y */
            memcpy(s->sy, s->ymoved, sizeof(double) * (size_t)ny);
            if (rhs(s, s->st, s->sy, s->sf))
                return -1;
        }
    }
    if (s->st - s->t_bound >= 0)
        s->finished = 1;
    return 0;
}

/* ---------------------------------------------------------------- start */

static int consistent_start(cvfmu_sim *s, double *q, double *u)
{
    const cvfmu_model *md = s->model;
    int nq = s->nq, n = s->n, m = s->m, nh = s->nh;
    const int *dq = md->dependent_coordinates;
    if (nh && dq) {
        /* Newton's method on Phi(q) = 0 in the dependent coordinates, from the given q,
         * damped (the step halved until |Phi| falls): from a far guess a full step can
         * overshoot the assembly it should close (the Python start uses MINPACK's hybrid
         * method, which is as robust; both then polish to rounding) */
        double *trial = s->tn2, *cand = s->ynew, *best = s->ytmp, *J = s->GD, *dx = s->Vv;
        memcpy(trial, q, sizeof(double) * (size_t)nq);
        md->holonomic(0.0, trial, s->w, s->p, s->Phi, s->Phiq);
        double res = max_abs(s->Phi, nh), best_res = res, merit = norm2(s->Phi, nh);
        memcpy(best, trial, sizeof(double) * (size_t)nq);
        for (int it = 0; it < 100 && res > 0.0; ++it) {
            for (int i = 0; i < nh; ++i)
                for (int j = 0; j < nh; ++j)
                    J[i * nh + j] = s->Phiq[i * nq + dq[j]];
            if (cvfmu_lu_factor(nh, J, s->piv) != 0)
                break;
            memcpy(dx, s->Phi, sizeof(double) * (size_t)nh);
            cvfmu_lu_solve(nh, J, s->piv, dx);
            double lambda = 1.0, cand_merit = merit;
            for (int k = 0; k < 40; ++k, lambda *= 0.5) {
                memcpy(cand, trial, sizeof(double) * (size_t)nq);
                for (int j = 0; j < nh; ++j)
                    cand[dq[j]] -= lambda * dx[j];
                md->holonomic(0.0, cand, s->w, s->p, s->Phi, s->Phiq);
                cand_merit = norm2(s->Phi, nh);
                if (cand_merit < (1.0 - 0.25 * lambda) * merit || merit <= 1e-15)
                    break;
            }
            memcpy(trial, cand, sizeof(double) * (size_t)nq);
            merit = cand_merit;
            res = max_abs(s->Phi, nh);
            if (!(res < best_res)) {
                if (best_res <= 1e-14 || it > 60)  /* converged to rounding, or stuck */
                    break;
                continue;
            }
            best_res = res;
            memcpy(best, trial, sizeof(double) * (size_t)nq);
        }
        if (!(best_res <= 1e-10)) {
            char names[512] = "", fixed[512] = "", nm[128];
            size_t a = 0, b = 0;
            for (int j = 0; j < nh && a < sizeof names; ++j) {
                name_of(s->qnames, 'q', dq[j], nm, sizeof nm);
                a += (size_t)snprintf(names + a, sizeof names - a, "%s%s", j ? ", " : "", nm);
            }
            int first = 1;
            for (int i = 0; i < nq && b < sizeof fixed; ++i) {
                int dep = 0;
                for (int j = 0; j < nh; ++j)
                    dep |= dq[j] == i;
                if (dep)
                    continue;
                name_of(s->qnames, 'q', i, nm, sizeof nm);
                b += (size_t)snprintf(fixed + b, sizeof fixed - b, "%s%s = %.6g",
                                      first ? "" : ", ", nm, q[i]);
                first = 0;
            }
            set_error(s, "the holonomic constraints cannot be closed in %s with %s (largest "
                      "|Phi| = %.3g after Newton's method); change the start values or the "
                      "parameters", names, fixed, best_res);
            return -1;
        }
        for (int j = 0; j < nh; ++j)
            q[dq[j]] = best[dq[j]];
    }
    const int *du = md->dependent_speeds;
    if (m && du) {
        md->constraints(0.0, q, s->w, s->p, s->G, s->g);
        for (int i = 0; i < m; ++i)
            for (int j = 0; j < m; ++j)
                s->GD[i * m + j] = s->G[i * n + du[j]];
        /* numpy's matrix_rank: singular values above max(s) * m * eps */
        double *sv = s->Vv;
        cvfmu_singular_values(m, m, s->GD, sv, s->svd_work);
        double tol = sv[0] * m * DBL_EPSILON;
        int rank = 0;
        for (int j = 0; j < m; ++j)
            rank += sv[j] > tol;
        if (rank != m) {
            char names[512] = "", nm[128];
            size_t a = 0;
            for (int j = 0; j < m && a < sizeof names; ++j) {
                name_of(s->unames, 'u', du[j], nm, sizeof nm);
                a += (size_t)snprintf(names + a, sizeof names - a, "%s%s", j ? ", " : "", nm);
            }
            set_error(s, "the constraints cannot be solved for the dependent speeds %s at the "
                      "start (their columns of G are singular there); start elsewhere or "
                      "choose other dependent speeds", names);
            return -1;
        }
        /* u_D = G_D^-1 (g - G_I u_I) */
        double *rhs_v = s->resid;
        for (int i = 0; i < m; ++i) {
            double acc = 0.0;
            for (int k = 0; k < n; ++k) {
                int dep = 0;
                for (int j = 0; j < m; ++j)
                    dep |= du[j] == k;
                if (!dep)
                    acc += s->G[i * n + k] * u[k];
            }
            rhs_v[i] = s->g[i] - acc;
        }
        cvfmu_lu_factor(m, s->GD, s->piv);
        cvfmu_lu_solve(m, s->GD, s->piv, rhs_v);
        for (int j = 0; j < m; ++j)
            u[du[j]] = rhs_v[j];
    }
    return 0;
}

/* GeneratedMechanism.check_start: M finite, symmetric and positive definite */
static int check_start(cvfmu_sim *s, const double *q)
{
    int n = s->n;
    double *M = s->M;
    s->model->mass_matrix(0.0, q, s->w, s->p, M);
    double big = max_abs(M, n * n);
    int ok = 1;
    for (int i = 0; i < n * n; ++i)
        ok &= isfinite(M[i]) != 0;
    double atol = 1e-14 * (big > 1.0 ? big : 1.0);
    for (int i = 0; ok && i < n; ++i)
        for (int j = 0; j < n; ++j)
            if (!(fabs(M[i * n + j] - M[j * n + i]) <= atol + 1e-10 * fabs(M[j * n + i])))
                ok = 0;
    if (!ok) {
        set_error(s, "the mass matrix at the start is not finite and symmetric");
        return -1;
    }
    double *eig = s->tn;
    cvfmu_sym_eigenvalues(n, M, eig, s->svd_work);
    double top = n ? eig[n - 1] : 0.0;
    if (!(n == 0 || eig[0] > 1e-12 * (top > DBL_EPSILON ? top : DBL_EPSILON))) {
        char list[ERR_LEN / 2] = "";
        size_t a = 0;
        for (int i = 0; i < n && a < sizeof list; ++i)
            a += (size_t)snprintf(list + a, sizeof list - a, "%s%.3g", i ? ", " : "", eig[i]);
        set_error(s, "the mass matrix is singular at the start (eigenvalues %s); every speed "
                  "needs inertia (a massless body or a speed that moves nothing?)", list);
        return -1;
    }
    return 0;
}

int cvfmu_sim_init(cvfmu_sim *s, const double *p, const int *on, const double *q0,
                   const double *u0, const double *w0, int consistent, double t0)
{
    int nq = s->nq, n = s->n;
    s->err_msg[0] = '\0';
    s->initialized = 0;
    for (int i = 0; i < s->np; ++i)
        s->p[i] = p[i];
    for (int i = 0; i < s->ne; ++i)
        s->on[i] = on ? on[i] : 1;
    for (int i = 0; i < s->nw; ++i) {
        s->w[i] = w0 ? w0[i] : 0.0;
        if (!isfinite(s->w[i])) {
            char num[64];
            py_repr(s->w[i], num, sizeof num);
            set_error(s, "input %d must be finite, got %s", i, num);
            return -1;
        }
    }
    for (int i = 0; i < nq; ++i)
        s->y[i] = q0[i];
    for (int i = 0; i < n; ++i)
        s->y[nq + i] = u0[i];
    for (int i = nq + n; i < s->ny; ++i)
        s->y[i] = 0.0;
    for (int i = 0; i < nq + n; ++i)
        if (!isfinite(s->y[i])) {
            char nm[128], num[64];
            if (i < nq)
                name_of(s->qnames, 'q', i, nm, sizeof nm);
            else
                name_of(s->unames, 'u', i - nq, nm, sizeof nm);
            py_repr(s->y[i], num, sizeof num);
            set_error(s, "start value `%s` must be a finite number, got %s", nm, num);
            return -1;
        }
    s->consistent = consistent;
    if (consistent && consistent_start(s, s->y, s->y + nq))
        return -1;
    if (check_start(s, s->y))
        return -1;
    s->t = t0;
    s->h = 0.0;
    s->n_steps = s->n_rhs = 0;
    s->max_abs_V = s->max_residual = s->projection_energy = 0.0;
    s->has_solver = 0;
    s->inputs_changed = 0;
    s->energy_change = 0.0;
    s->watch_rank = s->method == CVFMU_METHOD_REIMPOSE && !s->project && s->nh > 0;
    s->rank_lost_before = -1;
    s->n_notes = 0;
    s->initialized = 1;
    return 0;
}

/* ---------------------------------------------------------------- stepping */

int cvfmu_sim_advance_to(cvfmu_sim *s, double t_target)
{
    char a[64], b[64];
    if (!s->initialized) {
        set_error(s, "the simulation is not initialized");
        return -1;
    }
    if (!(t_target > s->t)) {
        if (t_target == s->t)
            return 0;
        py_repr(t_target, a, sizeof a);
        py_repr(s->t, b, sizeof b);
        set_error(s, "target time %s lies before the current time %s", a, b);
        return -1;
    }
    size_t size = cvfmu_sim_state_size(s);
    cvfmu_sim_get_state(s, s->saved);
    int inputs_changed = s->inputs_changed;  /* kept through a failure: the retry needs it */
    int failed = 0;
    /* Simulation._complete_start: inputs set after initialization, before the first step,
     * belong to the start */
    if (s->inputs_changed && s->n_steps == 0 && s->consistent) {
        if (consistent_start(s, s->y, s->y + s->nq))
            failed = 1;
        else if (s->has_solver)
            memcpy(s->sy, s->y, sizeof(double) * (size_t)s->ny);
    }
    /* Simulation._impose_now: an input the constraints depend on (a steering angle) moved
     * the manifold at this instant; imposing here keeps the motion from depending on where
     * the integrator's first step ends; inputs set before the first step are the start's */
    if (s->inputs_changed && s->n_steps > 0 && s->method == CVFMU_METHOD_REIMPOSE) {
        if (reimpose(s, s->t, s->y, s->ymoved)) {
            failed = 1;
        } else {
            memcpy(s->y, s->ymoved, sizeof(double) * (size_t)s->ny);
            if (s->has_solver)
                memcpy(s->sy, s->y, sizeof(double) * (size_t)s->ny);
            s->projection_energy += s->energy_change;
        }
    }
    if (!failed && !s->has_solver) {
        if (make_solver(s, t_target, s->h))
            failed = 1;
    } else if (!failed) {
        s->t_bound = t_target;  /* retarget: history kept */
        s->finished = 0;
        if (s->inputs_changed && rhs(s, s->st, s->sy, s->sf))
            failed = 1;  /* the cached f(t, y) used the old inputs */
    }
    s->inputs_changed = 0;
    while (!failed && !s->finished) {
        int too_small;
        if (s->st == s->t_bound) {  /* OdeSolver.step's corner case */
            s->finished = 1;
        } else if (rk_step(s, &too_small)) {
            if (too_small)
                set_error(s, "%s failed at t = %.9g s: Required step size is less than "
                          "spacing between numbers.", integrator_name(s->integrator), s->st);
            failed = 1;
            break;
        }
        for (int i = 0; i < s->ny; ++i)
            if (!isfinite(s->sy[i])) {
                set_error(s, "non-finite state at t = %.9g s", s->st);
                failed = 1;
                break;
            }
        if (failed)
            break;
        s->n_steps++;
        s->t = s->st;
        memcpy(s->y, s->sy, sizeof(double) * (size_t)s->ny);
    }
    if (failed) {
        char why[ERR_LEN];
        memcpy(why, s->err_msg, ERR_LEN);
        cvfmu_sim_set_state(s, s->saved, size);
        s->inputs_changed = inputs_changed;
        memcpy(s->err_msg, why, ERR_LEN);
        return -1;
    }
    s->t = s->st;
    memcpy(s->y, s->sy, sizeof(double) * (size_t)s->ny);
    s->h = s->h_abs;
    return 0;
}

int cvfmu_sim_set_input(cvfmu_sim *s, int k, double value)
{
    char num[64];
    if (k < 0 || k >= s->nw) {
        set_error(s, "unknown input %d for %s; it has %d inputs", k,
                  s->model->name ? s->model->name : "", s->nw);
        return -1;
    }
    if (!isfinite(value)) {
        py_repr(value, num, sizeof num);
        set_error(s, "input %d must be finite, got %s", k, num);
        return -1;
    }
    if (value != s->w[k]) {
        s->w[k] = value;
        s->inputs_changed = 1;
    }
    return 0;
}

/* ---------------------------------------------------------------- queries */

const char *cvfmu_sim_error(const cvfmu_sim *s) { return s->err_msg; }
double cvfmu_sim_time(const cvfmu_sim *s) { return s->t; }
const double *cvfmu_sim_q(const cvfmu_sim *s) { return s->y; }
const double *cvfmu_sim_u(const cvfmu_sim *s) { return s->y + s->nq; }
const double *cvfmu_sim_inputs(const cvfmu_sim *s) { return s->w; }
int cvfmu_sim_state_size_y(const cvfmu_sim *s) { return s->ny; }

void cvfmu_sim_violation(cvfmu_sim *s, double *V, double *residual)
{
    double *r = residual ? residual : s->resid;
    violation_and_residual(s, s->t, s->y, s->y + s->nq, V, r);
}

void cvfmu_sim_outputs(cvfmu_sim *s, double *y)
{
    if (s->nout && s->model->outputs)
        s->model->outputs(s->t, s->y, s->y + s->nq, s->w, s->p, s->on, y);
}

void cvfmu_sim_counters(const cvfmu_sim *s, cvfmu_counters *c)
{
    c->n_steps = s->n_steps;
    c->n_rhs = s->n_rhs;
    c->max_abs_V = s->max_abs_V;
    c->max_residual = s->max_residual;
    c->projection_energy = s->projection_energy;
    c->h = s->h;
}

void cvfmu_sim_set_note_callback(cvfmu_sim *s, cvfmu_note_fn fn, void *context)
{
    s->note_fn = fn;
    s->note_ctx = context;
}

int cvfmu_sim_note_count(const cvfmu_sim *s) { return s->n_notes; }

const char *cvfmu_sim_note(const cvfmu_sim *s, int k)
{
    return (k >= 0 && k < s->n_notes) ? s->notes[k] : "";
}

/* ---------------------------------------------------------------- saved states */

size_t cvfmu_sim_state_size(const cvfmu_sim *s)
{
    return (size_t)(STATE_HEAD + s->ny + s->nw);
}

void cvfmu_sim_get_state(const cvfmu_sim *s, double *st)
{
    st[0] = s->ny;
    st[1] = s->nw;
    st[2] = s->t;
    st[3] = s->h;
    st[4] = (double)s->n_steps;
    st[5] = (double)s->n_rhs;
    st[6] = s->max_abs_V;
    st[7] = s->max_residual;
    st[8] = s->projection_energy;
    memcpy(st + STATE_HEAD, s->y, sizeof(double) * (size_t)s->ny);
    memcpy(st + STATE_HEAD + s->ny, s->w, sizeof(double) * (size_t)s->nw);
}

int cvfmu_sim_set_state(cvfmu_sim *s, const double *st, size_t size)
{
    if (size != cvfmu_sim_state_size(s) || st[0] != s->ny || st[1] != s->nw) {
        set_error(s, "saved state has %.0f states, expected %d", size >= 1 ? st[0] : 0.0,
                  s->ny);
        return -1;
    }
    s->t = st[2];
    s->h = st[3];
    s->n_steps = (long)st[4];
    s->n_rhs = (long)st[5];
    s->max_abs_V = st[6];
    s->max_residual = st[7];
    s->projection_energy = st[8];
    memcpy(s->y, st + STATE_HEAD, sizeof(double) * (size_t)s->ny);
    memcpy(s->w, st + STATE_HEAD + s->ny, sizeof(double) * (size_t)s->nw);
    s->has_solver = 0;  /* the integrator restarts from t, y and h at the next advance */
    s->inputs_changed = 0;
    s->initialized = 1;
    return 0;
}

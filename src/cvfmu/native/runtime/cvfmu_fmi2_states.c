/* Saved FMU states of a native FMU (fmi2GetFMUstate and the rest): the settable values and
 * the run as one flat array of doubles, and its serialized form. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_fmi2_instance.h"

/* -- saved states: the settable values and the run, as one flat array of doubles */
typedef struct saved {
    size_t size;
    double *data;
} saved;

static size_t values_size(const cvfmu_model *m)
{
    /* p, on, alpha, beta, q0, u0, w, and 8 scalars */
    return (size_t)(m->np + m->ne + 2 * m->m + m->nq + m->n + m->nw) + 8;
}

static size_t state_size(instance *c)
{
    return values_size(c->model) + (c->sim ? cvfmu_sim_state_size(c->sim) : 0);
}

static void pack(instance *c, double *d)
{
    const cvfmu_model *m = c->model;
    size_t k = 0;
    for (int i = 0; i < m->np; i++) d[k++] = c->p[i];
    for (int i = 0; i < m->ne; i++) d[k++] = c->on[i];
    for (int i = 0; i < m->m; i++) d[k++] = c->alpha[i];
    for (int i = 0; i < m->m; i++) d[k++] = c->beta[i];
    for (int i = 0; i < m->nq; i++) d[k++] = c->q0[i];
    for (int i = 0; i < m->n; i++) d[k++] = c->u0[i];
    for (int i = 0; i < m->nw; i++) d[k++] = c->w[i];
    d[k++] = c->method; d[k++] = c->integrator; d[k++] = c->project_positions;
    d[k++] = c->consistent_start; d[k++] = c->rtol; d[k++] = c->atol; d[k++] = c->n_refused;
    d[k++] = c->sim != NULL;
    if (c->sim)
        cvfmu_sim_get_state(c->sim, d + k);
}

/* the saved values and run into the instance; a state that cannot be restored changes
 * nothing (it is refused before anything is written) */
static fmi2Status unpack(instance *c, const double *d, size_t size)
{
    const cvfmu_model *m = c->model;
    size_t k = 0, head = values_size(m);
    if (size < head) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "the saved state does not belong to this FMU "
            "(%zu values)", size);
        return fmi2Error;
    }
    int has_run = d[head - 1] != 0.0;
    if (has_run && !c->sim) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError",
                       "a saved state of a running FMU cannot be set "
            "before initialization");
        return fmi2Error;
    }
    if (has_run && cvfmu_sim_set_state(c->sim, d + head, size - head) != CVFMU_OK) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "saved state not restored: %s",
            cvfmu_sim_error(c->sim));
        return fmi2Error;
    }
    for (int i = 0; i < m->np; i++) c->p[i] = d[k++];
    for (int i = 0; i < m->ne; i++) c->on[i] = (int)d[k++];
    for (int i = 0; i < m->m; i++) c->alpha[i] = d[k++];
    for (int i = 0; i < m->m; i++) c->beta[i] = d[k++];
    for (int i = 0; i < m->nq; i++) c->q0[i] = d[k++];
    for (int i = 0; i < m->n; i++) c->u0[i] = d[k++];
    for (int i = 0; i < m->nw; i++) c->w[i] = d[k++];
    c->method = (int)d[k++]; c->integrator = (int)d[k++]; c->project_positions = (int)d[k++];
    c->consistent_start = (int)d[k++]; c->rtol = d[k++]; c->atol = d[k++];
    c->n_refused = (int)d[k++];
    if (has_run) {
        cvfmu_fmi2_publish(c);
        /* the run is back where it was saved: a running instance, whatever its state */
        c->state = STATE_STEP_COMPLETE;
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN(fmi2GetFMUstate);
    NEED(state, "fmi2GetFMUstate");
    saved *s = *state ? *state : calloc(1, sizeof *s);
    size_t size = state_size(c);
    if (!s)
        return fmi2Error;
    if (s->size != size) {
        free(s->data);
        s->data = malloc(sizeof(double) * size);
        s->size = size;
    }
    if (!s->data)
        return fmi2Error;
    pack(c, s->data);
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    BEGIN(fmi2SetFMUstate);
    NEED(state, "fmi2SetFMUstate");
    saved *s = state;
    return unpack(c, s->data, s->size);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    BEGIN(fmi2FreeFMUstate);
    if (state && *state) {
        saved *s = *state;
        free(s->data);
        free(s);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state,
                                      size_t *size)
{
    BEGIN(fmi2SerializedFMUstateSize);
    NEED(state, "fmi2SerializedFMUstateSize");
    NEED(size, "fmi2SerializedFMUstateSize");
    *size = sizeof(size_t) + sizeof(double) * ((saved *)state)->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size)
{
    BEGIN(fmi2SerializeFMUstate);
    NEED(state, "fmi2SerializeFMUstate");
    NEED(bytes, "fmi2SerializeFMUstate");
    saved *s = state;
    size_t need = sizeof(size_t) + sizeof(double) * s->size;
    if (size < need) {
        cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "serialization buffer too small");
        return fmi2Error;
    }
    memcpy(bytes, &s->size, sizeof(size_t));
    memcpy(bytes + sizeof(size_t), s->data, sizeof(double) * s->size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    BEGIN(fmi2DeSerializeFMUstate);
    NEED(bytes, "fmi2DeSerializeFMUstate");
    NEED(state, "fmi2DeSerializeFMUstate");
    saved *s = calloc(1, sizeof *s);
    if (!s || size < sizeof(size_t))
        goto bad;
    memcpy(&s->size, bytes, sizeof(size_t));
    if (size != sizeof(size_t) + sizeof(double) * s->size)
        goto bad;
    s->data = malloc(sizeof(double) * s->size);
    if (!s->data)
        goto bad;
    memcpy(s->data, bytes + sizeof(size_t), sizeof(double) * s->size);
    *state = s;
    return fmi2OK;
bad:
    free(s);
    cvfmu_fmi2_say(c, fmi2Error, "logStatusError", "not a serialized state of this FMU");
    return fmi2Error;
}

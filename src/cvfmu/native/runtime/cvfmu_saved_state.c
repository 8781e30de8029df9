/* The whole numeric state of a simulation as a flat array (Simulation.get_state /
 * set_state): a head of STATE_HEAD numbers, the integrated states, the inputs. */
#include <string.h>

#include "cvfmu_sim_internal.h"

#define STATE_HEAD 9  /* ny, nw, t, h, n_steps, n_rhs, max_abs_V, max_residual, energy */

size_t cvfmu_sim_state_size(const cvfmu_sim *s)
{
    return (size_t)(STATE_HEAD + s->ny + s->nw);
}

void cvfmu_sim_get_state(const cvfmu_sim *s, double *st)
{
    st[0] = s->ny;
    st[1] = s->nw;
    st[2] = s->t;
    st[3] = s->counters.h;
    st[4] = (double)s->counters.n_steps;
    st[5] = (double)s->counters.n_rhs;
    st[6] = s->counters.max_abs_V;
    st[7] = s->counters.max_residual;
    st[8] = s->counters.projection_energy;
    memcpy(st + STATE_HEAD, s->y, sizeof(double) * (size_t)s->ny);
    memcpy(st + STATE_HEAD + s->ny, s->w, sizeof(double) * (size_t)s->nw);
}

cvfmu_status cvfmu_sim_set_state(cvfmu_sim *s, const double *st, size_t size)
{
    if (size != cvfmu_sim_state_size(s) || st[0] != s->ny || st[1] != s->nw) {
        cvfmu_set_error(s, "saved state has %.0f states, expected %d",
                        size >= 1 ? st[0] : 0.0, s->ny);
        return CVFMU_ERROR;
    }
    s->t = st[2];
    s->counters.h = st[3];
    s->counters.n_steps = (long)st[4];
    s->counters.n_rhs = (long)st[5];
    s->counters.max_abs_V = st[6];
    s->counters.max_residual = st[7];
    s->counters.projection_energy = st[8];
    memcpy(s->y, st + STATE_HEAD, sizeof(double) * (size_t)s->ny);
    memcpy(s->w, st + STATE_HEAD + s->ny, sizeof(double) * (size_t)s->nw);
    s->has_solver = 0;  /* the integrator restarts from t, y and h at the next advance */
    s->inputs_changed = 0;
    s->initialized = 1;
    return CVFMU_OK;
}

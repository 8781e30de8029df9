/* What a native FMU instance tells its host, whatever the FMI version: its messages (errors
 * and warnings always, information when debug logging is on) and the refusal of a call its
 * state does not allow, naming the call, the state and the states it is legal in. Every room
 * of the instance (cvfmu_fmi_unit.c, cvfmu_fmi_values.c, cvfmu_fmi_states.c) and the
 * bindings speak through it. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "cvfmu_fmi_unit.h"

static const struct { cvfmu_fmi_state state; const char *name; } STATE_NAMES[] = {
    {STATE_INSTANTIATED, "instantiated"}, {STATE_INITIALIZATION_MODE, "initialization mode"},
    {STATE_STEP_COMPLETE, "step complete"}, {STATE_STEP_FAILED, "step failed"},
    {STATE_TERMINATED, "terminated"}, {STATE_ERROR, "error"}, {STATE_FATAL, "fatal"},
};
#define N_STATES ((int)(sizeof STATE_NAMES / sizeof STATE_NAMES[0]))

static const char *category(cvfmu_fmi_status status)
{
    static const char *const CATEGORIES[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal"};
    return CATEGORIES[status <= CVFMU_FMI_FATAL ? status : CVFMU_FMI_FATAL];
}

void cvfmu_unit_say(cvfmu_unit *c, cvfmu_fmi_status status, const char *fmt, ...)
{
    char text[CVFMU_MESSAGE];
    va_list args;
    if (status == CVFMU_FMI_OK && !c->logging_on)
        return;   /* errors and warnings always; information only when asked */
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    if (c->log)
        c->log(c->environment, c->name, status, category(status), text);
}

static const char *state_name(cvfmu_fmi_state state)
{
    for (int k = 0; k < N_STATES; k++)
        if (STATE_NAMES[k].state == state)
            return STATE_NAMES[k].name;
    return "?";
}

int cvfmu_unit_allowed(cvfmu_unit *c, int mask, const char *call)
{
    char where[256] = "";
    if (c->state & mask)
        return 1;
    for (int k = 0; k < N_STATES; k++)
        if (STATE_NAMES[k].state & mask) {
            strncat(where, where[0] ? ", " : " (legal in ", sizeof where - strlen(where) - 1);
            strncat(where, STATE_NAMES[k].name, sizeof where - strlen(where) - 1);
        }
    strncat(where, where[0] ? ")" : " (legal in no state of this FMU: no step is ever in "
            "progress)", sizeof where - strlen(where) - 1);
    if (c->state == STATE_ERROR && c->refusal[0])
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: illegal call in state %s%s; the "
            "initialization failed: %s", call, state_name(c->state), where, c->refusal);
    else
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: illegal call in state %s%s", call,
            state_name(c->state), where);
    return 0;
}

/* What a native cvfmu FMU declares about itself, as data the generated file fills in:
 * one row per FMI variable (value reference = row), in the order of the Python FMU's
 * table (cvfmu.fmu_core.mechanism_layout), and the defaults of everything settable. */
#ifndef CVFMU_FMU_H
#define CVFMU_FMU_H

#include "cvfmu_model.h"

/* what a variable reads or writes; the parameters (set before initialization ends) come
 * first, up to CVFMU_KIND_CONSISTENT_START */
enum cvfmu_kind {
    CVFMU_KIND_PARAMETER, CVFMU_KIND_EFFECT, CVFMU_KIND_METHOD, CVFMU_KIND_PROJECT_POSITIONS,
    CVFMU_KIND_INTEGRATOR, CVFMU_KIND_RTOL, CVFMU_KIND_ATOL, CVFMU_KIND_OUTPUTS,
    CVFMU_KIND_ALPHA, CVFMU_KIND_BETA, CVFMU_KIND_Q0, CVFMU_KIND_U0,
    CVFMU_KIND_MAX_STEPS, CVFMU_KIND_MAX_STEPS_PER_SECOND, CVFMU_KIND_CONSISTENT_START,
    CVFMU_KIND_INPUT, CVFMU_KIND_Q, CVFMU_KIND_U, CVFMU_KIND_V, CVFMU_KIND_OUTPUT,
    CVFMU_KIND_N_STEPS, CVFMU_KIND_N_RHS, CVFMU_KIND_MAX_ABS_V, CVFMU_KIND_MAX_RESIDUAL,
    CVFMU_KIND_PROJECTION_ENERGY, CVFMU_KIND_N_REFUSED
};

enum cvfmu_type { CVFMU_TYPE_REAL, CVFMU_TYPE_INTEGER, CVFMU_TYPE_BOOLEAN, CVFMU_TYPE_STRING };

typedef struct cvfmu_variable {
    const char *name;
    int kind;       /* enum cvfmu_kind */
    int index;      /* into the array the kind names (parameters, inputs, q, ...) */
    int type;       /* enum cvfmu_type */
    int positive;   /* a parameter that must be > 0 */
    double minimum, maximum;   /* inclusive bounds (-HUGE_VAL, HUGE_VAL: none) */
    /* a refused value's words, as every cvfmu FMU says them (cvfmu.engine.requirements):
     * "<role> `<name>` must be <requirement>, got <value>" */
    const char *role;          /* "parameter" or "input" ("" for an output) */
    const char *requirement;   /* e.g. "positive [m]", "one of none, reimpose" (NULL: none) */
} cvfmu_variable;

typedef struct cvfmu_fmu {
    const cvfmu_model *model;
    const char *guid;
    int n_variables;
    const cvfmu_variable *variables;
    const double *parameter_defaults;   /* np */
    const int *effect_defaults;         /* ne */
    const double *q_start, *u_start;    /* nq, n */
    const double *input_start;          /* nw */
    int consistent_start;
    const char *const *coordinate_names;   /* nq, for messages */
    const char *const *speed_names;        /* n */
} cvfmu_fmu;

/* Data the files of one FMU share and never export: hidden, so that the sources link into a
 * shared library as they are (cc -shared sources/*.c -lm: no -fPIC needed where the compiler
 * makes position-independent executables by default). */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#define CVFMU_INTERNAL __attribute__((visibility("hidden")))
#else
#define CVFMU_INTERNAL
#endif

extern CVFMU_INTERNAL const cvfmu_fmu CVFMU_FMU;

#endif

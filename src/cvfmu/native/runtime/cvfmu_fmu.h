/* What a native cvfmu FMU declares about itself, as data the generated file fills in:
 * one row per FMI variable (value reference = row), in the order of the Python FMU's
 * table (cvfmu.fmu_core.mechanism_layout), and the defaults of everything settable. */
#ifndef CVFMU_FMU_H
#define CVFMU_FMU_H

#include "cvfmu_model.h"

/* what a variable reads or writes */
enum cvfmu_kind {
    K_PARAMETER, K_EFFECT, K_METHOD, K_PROJECT_POSITIONS, K_INTEGRATOR, K_RTOL, K_ATOL,
    K_OUTPUTS, K_ALPHA, K_BETA, K_Q0, K_U0, K_CONSISTENT_START, K_INPUT, K_Q, K_U, K_V,
    K_OUTPUT, K_N_STEPS, K_N_RHS, K_MAX_ABS_V, K_MAX_RESIDUAL, K_PROJECTION_ENERGY,
    K_N_REFUSED
};

enum cvfmu_type { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };

typedef struct cvfmu_variable {
    const char *name;
    int kind;       /* enum cvfmu_kind */
    int index;      /* into the array the kind names (parameters, inputs, q, ...) */
    int type;       /* enum cvfmu_type */
    int positive;   /* a parameter that must be > 0 */
    double minimum, maximum;   /* inclusive bounds (-HUGE_VAL, HUGE_VAL: none) */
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

extern const cvfmu_fmu CVFMU_FMU;

#endif

/* What a native cvfmu FMU declares about itself, as data the generated file fills in
 * (cvfmu.native.build.fmu_table): one row per FMI variable (value reference = row), in the
 * order of the Python FMU's table (cvfmu.fmi.interface), each saying where its value lives;
 * the defaults of everything settable. Get, set, the defaults and the saved state read
 * this table only, so a new variable is a new row. */
#ifndef CVFMU_FMU_H
#define CVFMU_FMU_H

#include <stddef.h>

#include "cvfmu_model.h"

/* the table's enums (where a value lives, its type, when it is set), printed from
 * cvfmu.native.build for every FMU */
#include "cvfmu_fmu_enums.h"

/* the longest text a text variable (the outputs' list) keeps */
#define CVFMU_TEXT_LEN 256

typedef struct cvfmu_variable {
    const char *name;
    int place;      /* enum cvfmu_place: where its value lives */
    size_t index;   /* there: a slot of the values, a text, an element of q, u, V or the
                     * outputs, a byte offset into cvfmu_counters */
    int type;       /* enum cvfmu_type */
    int setting;    /* enum cvfmu_setting: never (an output), before the run, any time */
    int positive;   /* a number that must be > 0 */
    double minimum, maximum;   /* inclusive bounds (-HUGE_VAL, HUGE_VAL: none) */
    /* a refused value's words, as every cvfmu FMU says them (cvfmu.engine.requirements):
     * "<role> `<name>` must be <requirement>, got <value>" */
    const char *role;          /* "parameter" or "input" ("" for an output) */
    const char *requirement;   /* e.g. "positive [m]", "one of none, reimpose" (NULL: none) */
    const char *const *choices;   /* a choice's names, its value the index (NULL: none) */
    int n_choices;
} cvfmu_variable;

/* Where the runtime finds what it reads among the settable values: the first slot of each
 * array, the slot of each option (the fields are cvfmu.native.build's VALUE_ARRAYS and
 * NATIVE_OPTIONS). */
typedef struct cvfmu_slots {
    int p, on, alpha, beta, q0, u0, w;
    int method, project_positions, integrator, rtol, atol, max_steps, max_steps_per_second,
        consistent_start;
} cvfmu_slots;

typedef struct cvfmu_fmu {
    const cvfmu_model *model;
    const char *guid;
    int n_variables;
    const cvfmu_variable *variables;
    /* every settable value but the texts, as one array of doubles (a boolean 0 or 1, a
     * choice its index): a variable's slot is its index there */
    int n_values;
    const double *defaults;             /* n_values */
    int n_texts;
    cvfmu_slots slots;
    const char *const *coordinate_names;   /* nq, for messages */
    const char *const *speed_names;        /* n */
} cvfmu_fmu;

/* Data the files of one FMU share and never export: hidden, so that the sources link into a
 * shared library as they are (cc -shared with every .c file of sources/ and -lm: no -fPIC
 * needed where the compiler makes position-independent executables by default). */
#if defined(__GNUC__) && !defined(_WIN32) && !defined(__CYGWIN__)
#define CVFMU_INTERNAL __attribute__((visibility("hidden")))
#else
#define CVFMU_INTERNAL
#endif

extern CVFMU_INTERNAL const cvfmu_fmu CVFMU_FMU;

#endif

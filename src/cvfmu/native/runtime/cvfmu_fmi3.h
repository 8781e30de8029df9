/* What the rooms of the FMI 3.0 binding share (cvfmu_fmi3.c, cvfmu_fmi3_refused.c): the
 * instance, and the FMI 3.0 variables of a native FMU, as data the generated fmi3_table.c
 * fills in: one row per FMI 3.0 variable (value reference = row), each a scalar or an array
 * over rows of the table of cvfmu_fmu.h (the arrays q, u, q_0 and u_0 of the Python FMI 3.0
 * build), or the independent variable time. */
#ifndef CVFMU_FMI3_H
#define CVFMU_FMI3_H

#include "fmi3Functions.h"
#include "cvfmu_fmi_unit.h"
#include "cvfmu_fmu.h"

typedef struct cvfmu_fmi3_variable {
    const char *name;
    int type;       /* enum cvfmu_type */
    int is_time;    /* the independent variable: the run's time, read only */
    int first;      /* its elements: rows[first .. first + count - 1] */
    int count;
} cvfmu_fmi3_variable;

typedef struct cvfmu_fmi3_table {
    int n_variables;
    const cvfmu_fmi3_variable *variables;
    const int *rows;   /* value references of the table of cvfmu_fmu.h */
} cvfmu_fmi3_table;

extern CVFMU_INTERNAL const cvfmu_fmi3_table CVFMU_FMI3;   /* (cvfmu_fmu.h) */

/* an instance: the unit and the host's logger */
typedef struct fmi3_instance {
    cvfmu_unit *unit;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} fmi3_instance;

/* the unit of an instance (NULL: none) */
cvfmu_unit *cvfmu_fmi3_unit(fmi3Instance instance);
/* the log line of an instantiation refused (`kind`: what this FMU is not) */
void cvfmu_fmi3_refuse_type(fmi3String name, fmi3InstanceEnvironment environment,
                            fmi3LogMessageCallback log, const char *kind);

#endif

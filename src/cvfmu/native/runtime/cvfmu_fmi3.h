/* The FMI 3.0 variables of a native FMU, as data the generated fmi3_table.c fills in: one
 * row per FMI 3.0 variable (value reference = row), each a scalar or an array over rows of
 * the FMI 2.0 table of cvfmu_fmu.h (the arrays q, u, q_0 and u_0 of the Python FMI 3.0
 * build), or the independent variable time. */
#ifndef CVFMU_FMI3_H
#define CVFMU_FMI3_H

#include "cvfmu_fmu.h"

typedef struct cvfmu_fmi3_variable {
    const char *name;
    int type;       /* enum cvfmu_type */
    int is_time;    /* the independent variable: the run's time, read only */
    int first;      /* its elements: rows[first .. first + count - 1] of the FMI 2.0 table */
    int count;
} cvfmu_fmi3_variable;

typedef struct cvfmu_fmi3_table {
    int n_variables;
    const cvfmu_fmi3_variable *variables;
    const int *rows;   /* value references of the FMI 2.0 table */
} cvfmu_fmi3_table;

extern CVFMU_INTERNAL const cvfmu_fmi3_table CVFMU_FMI3;   /* (cvfmu_fmu.h) */

#endif

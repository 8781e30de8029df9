/* The simulation's messages: the last failure's reason, the notes, names, and Python's
 * float repr, which the texts shared with the Python runtime need. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_sim_internal.h"

void cvfmu_set_error(cvfmu_sim *s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(s->err_msg, CVFMU_ERROR_LEN, fmt, ap);
    va_end(ap);
}

void cvfmu_add_note(cvfmu_sim *s, const char *text)
{
    if (s->n_notes < CVFMU_MAX_NOTES) {
        snprintf(s->notes[s->n_notes], CVFMU_NOTE_LEN, "%s", text);
        s->n_notes++;
    }
}

void cvfmu_name_of(const char *const *names, char kind, int i, char *out, size_t len)
{
    if (names && names[i])
        snprintf(out, len, "%s", names[i]);
    else
        snprintf(out, len, "%c[%d]", kind, i);
}

/* Python's repr of a float, so that a message of the native runtime reads as the Python
 * runtime's (`rtol` ... got -1.0, target time 0.25 lies before ...: the tests compare them).
 * Its digits are the shortest that read back as the same double (the first precision of
 * %.*e, 1 to 17, that round-trips: what %.17g gives with the superfluous digits trimmed);
 * its layout is Python's, which no printf format has: fixed notation for decimal exponents
 * -4 to 15 with ".0" on whole numbers (1e+15 is 1000000000000000.0), else 1e-05, 1.5e+16. */
void cvfmu_python_float_repr(double v, char *out, size_t len)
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
    for (int prec = 1; prec <= 17; ++prec) {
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

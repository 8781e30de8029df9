/* One allocation for many arrays, the runtime metrics' one idiom: a layout function takes each
 * array from a carver in turn (CVFMU_TAKE, its count beside it: the layout is written once).
 * cvfmu_alloc_layout runs it twice: on an empty carver it measures, on the allocated block
 * (zeroed) it hands the arrays out, each aligned for a double. One free releases them all.
 */
#ifndef CVFMU_CARVE_H
#define CVFMU_CARVE_H

#include <stdlib.h>

typedef struct cvfmu_carver {
    char *base;   /* NULL while measuring */
    size_t used;  /* bytes taken so far */
} cvfmu_carver;

static inline void *cvfmu_take(cvfmu_carver *c, size_t count, size_t size)
{
    const size_t align = sizeof(double);
    void *p = c->base ? c->base + c->used : NULL;
    c->used += (count * size + align - 1) / align * align;
    return p;
}

/* field = the next `count` elements of the field's type */
#define CVFMU_TAKE(carver, field, count) \
    ((field) = cvfmu_take((carver), (size_t)(count), sizeof *(field)))

typedef void cvfmu_layout(void *target, const void *sizes, cvfmu_carver *c);

/* the block of every array `layout` takes for target (zeroed), or NULL: no memory */
static inline void *cvfmu_alloc_layout(cvfmu_layout *layout, void *target, const void *sizes)
{
    cvfmu_carver c = {NULL, 0};
    layout(target, sizes, &c);
    c.base = calloc(1, c.used ? c.used : 1);
    if (!c.base)
        return NULL;
    c.used = 0;
    layout(target, sizes, &c);
    return c.base;
}

#endif

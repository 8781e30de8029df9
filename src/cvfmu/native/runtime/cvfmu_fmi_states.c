/* Saved FMU states of a native FMU, whatever the FMI version: the settable values and the
 * run as one flat array of doubles, and its serialized form.
 *
 * The serialized form carries what it takes to refuse a wrong one. Every integer is
 * little-endian, every value an IEEE 754 binary64 written little-endian:
 *
 *   offset     bytes  what
 *   0          4      "CVFS", the mark of a cvfmu saved state
 *   4          2      format version (1)
 *   6          2      payload encoding: 1 = binary64 values (this runtime); 2 = JSON (the
 *                     Python FMU's, whose blobs begin with '{"cvfmu_state":' instead)
 *   8          4      L, the length of the identity
 *   12         8      P, the payload size in bytes (8 per value)
 *   20         4      CRC-32 of bytes 0-19 (the header: a corrupted size is told from a
 *                     truncated blob)
 *   24         L      the identity: the FMU's GUID (as in its model description), ASCII
 *   24+L       P      the payload: the values and the run as a get of the state saves them
 *   24+L+P     4      CRC-32 of every byte before it
 *
 * CRC-32 is IEEE 802.3's, as zlib's (state_crc32 below); it detects every error of up to 32
 * consecutive bits. The deserialization checks, in this order, the mark, the header's
 * checksum, the size the header announces (truncated, or too long), the checksum, the
 * version, the encoding and the identity, and refuses a blob that fails one with Error and
 * a log line naming what is wrong; it then makes nothing, and the instance is as it was (it
 * steps on from its own state). */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cvfmu_fmi_unit.h"

/* -- saved states: the settable values and the run, as one flat array of doubles */
typedef struct saved {
    size_t size;
    double *data;
} saved;

/* the settable values (the table's slots, cvfmu_fmu.h), the refusals so far and whether a
 * run follows */
static size_t values_size(const cvfmu_fmu *f)
{
    return (size_t)f->n_values + 2;
}

static size_t state_size(cvfmu_unit *c)
{
    return values_size(c->fmu) + (c->sim ? cvfmu_sim_state_size(c->sim) : 0);
}

static void pack(cvfmu_unit *c, double *d)
{
    size_t k = (size_t)c->fmu->n_values;
    memcpy(d, c->values, sizeof(double) * k);
    d[k++] = c->n_refused;
    d[k++] = c->sim != NULL;
    if (c->sim)
        cvfmu_sim_get_state(c->sim, d + k);
}

/* the saved values and run into the instance; a state that cannot be restored changes
 * nothing (it is refused before anything is written) */
static cvfmu_fmi_status unpack(cvfmu_unit *c, const double *d, size_t size)
{
    size_t head = values_size(c->fmu);
    if (size < head) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "the saved state does not belong to this FMU "
            "(%zu values)", size);
        return CVFMU_FMI_ERROR;
    }
    int has_run = d[head - 1] != 0.0;
    if (has_run && !c->sim) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "a saved state of a running FMU cannot be set "
            "before initialization");
        return CVFMU_FMI_ERROR;
    }
    if (has_run && cvfmu_sim_set_state(c->sim, d + head, size - head) != CVFMU_OK) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "saved state not restored: %s",
            cvfmu_sim_error(c->sim));
        return CVFMU_FMI_ERROR;
    }
    memcpy(c->values, d, sizeof(double) * (size_t)c->fmu->n_values);
    c->n_refused = (int)d[head - 2];
    if (has_run) {
        cvfmu_unit_publish(c);
        /* the run is back where it was saved: a running instance, whatever its state */
        c->state = STATE_STEP_COMPLETE;
    }
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_get_state(cvfmu_unit *c, void **state)
{
    saved *s = *state ? *state : calloc(1, sizeof *s);
    size_t size = state_size(c);
    if (!s)
        return CVFMU_FMI_ERROR;
    if (s->size != size) {
        free(s->data);
        s->data = malloc(sizeof(double) * size);
        s->size = size;
    }
    if (!s->data)
        return CVFMU_FMI_ERROR;
    pack(c, s->data);
    *state = s;
    return CVFMU_FMI_OK;
}

cvfmu_fmi_status cvfmu_unit_set_state(cvfmu_unit *c, void *state)
{
    saved *s = state;
    return unpack(c, s->data, s->size);
}

void cvfmu_unit_free_state(void **state)
{
    if (state && *state) {
        saved *s = *state;
        free(s->data);
        free(s);
        *state = NULL;
    }
}

/* -- the serialized form (the layout is described at the top of this file) */

/* CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, initial value and final xor
 * 0xFFFFFFFF), the one of zlib's crc32 and Python's zlib.crc32; of "123456789" it is
 * 0xCBF43926. Four bits at a time from a constant 16-entry table (no initialization, so
 * any thread may call it). It lives here, not in a file of its own, because the native
 * FMU's source list is part of its tested interface. */
static const uint32_t CRC_NIBBLE[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu
};

static uint32_t state_crc32(const unsigned char *bytes, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
        crc = (crc >> 4) ^ CRC_NIBBLE[crc & 15u];
    }
    return crc ^ 0xFFFFFFFFu;
}

#define MARK "CVFS"
#define FORMAT_VERSION 1u
#define ENCODING_BINARY64 1u
#define ENCODING_JSON 2u
#define HEAD 24u           /* mark, version, encoding, L, P, the header's CRC */
#define FRAME (HEAD + 4u)  /* and the last CRC */
#define PYTHON_MARK "{\"cvfmu_state\":"
#define MAX_IDENTITY 1024u

static size_t serialized_size(const cvfmu_unit *c, const saved *s)
{
    return FRAME + strlen(c->fmu->guid) + sizeof(double) * s->size;
}

static void put_le(unsigned char *at, uint64_t value, int bytes)
{
    for (int i = 0; i < bytes; i++)
        at[i] = (unsigned char)(value >> (8 * i));
}

static uint64_t get_le(const unsigned char *at, int bytes)
{
    uint64_t value = 0;
    for (int i = bytes - 1; i >= 0; i--)
        value = (value << 8) | at[i];
    return value;
}

size_t cvfmu_unit_serialized_size(const cvfmu_unit *c, const void *state)
{
    return serialized_size(c, state);
}

cvfmu_fmi_status cvfmu_unit_serialize(cvfmu_unit *c, const void *state, unsigned char *b,
                                      size_t size, const char *call)
{
    const saved *s = state;
    size_t need = serialized_size(c, s), L = strlen(c->fmu->guid), P = sizeof(double) * s->size;
    if (size < need) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: the buffer has %zu bytes, the serialized "
                       "state %zu", call, size, need);
        return CVFMU_FMI_ERROR;
    }
    memcpy(b, MARK, 4);
    put_le(b + 4, FORMAT_VERSION, 2);
    put_le(b + 6, ENCODING_BINARY64, 2);
    put_le(b + 8, L, 4);
    put_le(b + 12, P, 8);
    put_le(b + 20, state_crc32(b, 20), 4);
    memcpy(b + HEAD, c->fmu->guid, L);
    for (size_t i = 0; i < s->size; i++) {
        uint64_t bits;
        memcpy(&bits, &s->data[i], sizeof bits);
        put_le(b + HEAD + L + 8 * i, bits, 8);
    }
    put_le(b + HEAD + L + P, state_crc32(b, HEAD + L + P), 4);
    return CVFMU_FMI_OK;
}

/* why `b` (n bytes) is not a serialized state of this FMU, in `why` (empty: it is one) */
static void check_blob(const cvfmu_unit *c, const unsigned char *b, size_t n, char *why,
                       size_t room)
{
    size_t L_own = strlen(c->fmu->guid);
    why[0] = '\0';
    if (n >= sizeof PYTHON_MARK - 1 && memcmp(b, PYTHON_MARK, sizeof PYTHON_MARK - 1) == 0) {
        snprintf(why, room, "it is a state saved by a Python FMU (JSON values by variable "
                 "name); a native FMU restores only native saved states, whose values are "
                 "laid out otherwise (binary, by the runtime's arrays)");
        return;
    }
    if (memcmp(b, MARK, n < 4 ? n : 4) != 0) {
        snprintf(why, room, "not a cvfmu saved state (it does not begin with \"%s\")", MARK);
        return;
    }
    if (n < FRAME) {
        snprintf(why, room, "truncated: %zu bytes, a saved state has at least %u", n, FRAME);
        return;
    }
    if (get_le(b + 20, 4) != state_crc32(b, 20)) {
        snprintf(why, room, "bad checksum of the header (its sizes and version): the saved "
                 "state is corrupted");
        return;
    }
    uint64_t L = get_le(b + 8, 4), P = get_le(b + 12, 8);
    if (L > MAX_IDENTITY || P > ((uint64_t)1 << 40)) {
        snprintf(why, room, "corrupted: its header announces an identity of %llu bytes and a "
                 "payload of %llu", (unsigned long long)L, (unsigned long long)P);
        return;
    }
    uint64_t total = FRAME + L + P;
    if (n < total) {
        snprintf(why, room, "truncated: %zu of the %llu bytes its header announces", n,
                 (unsigned long long)total);
        return;
    }
    if (n > total) {
        snprintf(why, room, "corrupted: %zu bytes, its header announces %llu", n,
                 (unsigned long long)total);
        return;
    }
    uint32_t stored = (uint32_t)get_le(b + n - 4, 4), computed = state_crc32(b, n - 4);
    if (stored != computed) {
        snprintf(why, room, "bad checksum (CRC-32 0x%08lx stored, 0x%08lx computed): the "
                 "saved state is corrupted", (unsigned long)stored, (unsigned long)computed);
        return;
    }
    unsigned version = (unsigned)get_le(b + 4, 2), encoding = (unsigned)get_le(b + 6, 2);
    if (version != FORMAT_VERSION) {
        snprintf(why, room, "wrong version: format version %u, this FMU reads version %u",
                 version, FORMAT_VERSION);
        return;
    }
    if (encoding != ENCODING_BINARY64) {
        snprintf(why, room, "payload encoding %u (%s); a native FMU reads only its own "
                 "(binary64 values, encoding %u)", encoding,
                 encoding == ENCODING_JSON ? "JSON, a Python FMU's" : "unknown",
                 ENCODING_BINARY64);
        return;
    }
    if (L != L_own || memcmp(b + HEAD, c->fmu->guid, L_own) != 0) {
        char other[80];
        size_t k = 0;
        for (uint64_t i = 0; i < L && k + 4 < sizeof other; i++) {
            unsigned char ch = b[HEAD + i];
            other[k++] = (ch >= 32 && ch < 127 && ch != '%') ? (char)ch : '?';
        }
        if (L > k)
            other[k++] = '.', other[k++] = '.', other[k++] = '.';
        other[k] = '\0';
        snprintf(why, room, "wrong FMU: saved by the FMU with GUID %s, this FMU's GUID is %s "
                 "(another model or another build)", other, c->fmu->guid);
        return;
    }
    if (P % sizeof(double) != 0 || P / sizeof(double) < values_size(c->fmu)) {
        snprintf(why, room, "a payload of %llu bytes is not a state of this FMU's layout",
                 (unsigned long long)P);
        return;
    }
}

cvfmu_fmi_status cvfmu_unit_deserialize(cvfmu_unit *c, const unsigned char *b, size_t size,
                                        void **state, const char *call)
{
    char why[CVFMU_MESSAGE - 128];
    check_blob(c, b, size, why, sizeof why);
    if (why[0]) {
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: saved state refused: %s; the instance is as "
                       "it was", call, why);
        return CVFMU_FMI_ERROR;
    }
    size_t L = (size_t)get_le(b + 8, 4), count = (size_t)get_le(b + 12, 8) / sizeof(double);
    saved *s = calloc(1, sizeof *s);
    double *data = malloc(sizeof(double) * count);
    if (!s || !data) {
        free(s);
        free(data);
        cvfmu_unit_say(c, CVFMU_FMI_ERROR, "%s: out of memory for a saved state of %zu "
                       "values", call, count);
        return CVFMU_FMI_ERROR;
    }
    for (size_t i = 0; i < count; i++) {
        uint64_t bits = get_le(b + HEAD + L + 8 * i, 8);
        memcpy(&data[i], &bits, sizeof bits);
    }
    s->size = count;
    s->data = data;
    *state = s;
    return CVFMU_FMI_OK;
}

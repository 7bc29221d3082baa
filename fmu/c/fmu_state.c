/*
 * FMU states and their serialized form, for both FMI glues (fmu/CONTROLLER.md, "Serialized FMU state").
 *
 * A snapshot is the whole InstanceState. Serialized layout: the standard's magic (8 bytes), the GUID or
 * instantiation token (64, NUL padded), the InstanceState bytes (this binary's layout), and a CRC-32 of all
 * before it (4, little endian). Deserialisation refuses, with a logged message, bytes of another FMU, any
 * changed byte (CRC mismatch) and a state any field of which is out of what the FMU can reach: every variable as
 * at set time (finite, its own range, the model's rules across parameters), every other field by the rule its
 * struct's field list gives it (state_fields.h: the glue's, the sample clock's, the model's in model_check_state),
 * and the rules across fields (the state machine exactly one state, the clock's position, the last good sample's
 * instant).
 */
#include "fmu_instance.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SERIAL_GUID_BYTES 64
#define SERIAL_HEADER (8 + SERIAL_GUID_BYTES)
#define SERIAL_SIZE (SERIAL_HEADER + sizeof(InstanceState) + 4) /* header, payload, CRC-32 */

FmuStatus fmu_get_state(ModelInstance *inst, const char *function, void **state) {
    if (state == NULL) return fmu_refuse(inst, function, "FMUstate is NULL");
    if (*state == NULL) *state = inst->standard->allocate(inst, sizeof(InstanceState));
    if (*state == NULL) return fmu_refuse(inst, function, "out of memory");
    memcpy(*state, &inst->s, sizeof(InstanceState));
    return FMU_OK;
}

FmuStatus fmu_set_state(ModelInstance *inst, const char *function, const void *state) {
    if (state == NULL) return fmu_refuse(inst, function, "FMUstate is NULL");
    memcpy(&inst->s, state, sizeof(InstanceState));
    return FMU_OK;
}

FmuStatus fmu_free_state(ModelInstance *inst, const char *function, void **state) {
    (void)function;
    if (state != NULL && *state != NULL) {
        inst->standard->release(inst, *state);
        *state = NULL;
    }
    return FMU_OK;
}

FmuStatus fmu_serialized_size(ModelInstance *inst, const char *function, size_t *size) {
    if (size == NULL) return fmu_refuse(inst, function, "size is NULL");
    *size = SERIAL_SIZE;
    return FMU_OK;
}

/* CRC-32 (IEEE 802.3, the polynomial of zlib's crc32) of n bytes: detects every change of up to 4 bytes in a row. */
static unsigned long crc32_of(const unsigned char *bytes, size_t n) {
    unsigned long crc = 0xFFFFFFFFUL;
    size_t i;
    int bit;
    for (i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (bit = 0; bit < 8; bit++) crc = (crc >> 1) ^ (0xEDB88320UL & (0UL - (crc & 1UL)));
    }
    return crc ^ 0xFFFFFFFFUL;
}

#define INSTANCE_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(InstanceState, type, name, kind, lower, upper)
static const StateField INSTANCE_TABLE[] = {INSTANCE_FIELDS(INSTANCE_ROW)};

static int corrupt(ModelInstance *inst, const char *function, const char *why) {
    fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: corrupt state: %s", function, why);
    return 0;
}

/* The glue's fields: each in its range, the machine one state, the last good sample's instant on the clock's past. */
static int instance_fields_valid(ModelInstance *inst, const char *function, const InstanceState *r) {
    char why[512];
    int bit, machine_ok = 0;
    double now;
    if (!state_fields_valid(INSTANCE_TABLE, sizeof INSTANCE_TABLE / sizeof INSTANCE_TABLE[0], r, "", why, sizeof why))
        return corrupt(inst, function, why);
    for (bit = 0; bit < ST_NUMBER; bit++) machine_ok |= r->machine == 1 << bit;
    if (!machine_ok) {
        snprintf(why, sizeof why, "machine = %d is not an FMI state", r->machine);
        return corrupt(inst, function, why);
    }
    if (!sample_clock_is_valid(&r->clock, model_sample_period(&r->data), why, sizeof why)) return corrupt(inst, function, why);
    now = sample_clock_time(&r->clock, model_sample_period(&r->data));
    if (r->have_good_sample ? !(r->good_time >= r->clock.start_time && r->good_time <= now) : r->good_time != 0.0) {
        snprintf(why, sizeof why, "good_time = %.16g s with have_good_sample = %d: a good sample's instant is in [start_time, t] = [%.16g, %.16g], else 0",
                 r->good_time, r->have_good_sample, r->clock.start_time, now);
        return corrupt(inst, function, why);
    }
    return 1;
}

/* Every field of a restored state within what the glue and the model can produce; else log and 0. */
static int state_is_valid(ModelInstance *inst, const char *function, const InstanceState *r) {
    size_t i;
    for (i = 0; i < MODEL_NUMBER_OF_VARIABLES; i++) { /* first: the clock's checks use the sample period */
        const ModelVariable *v = &MODEL_VARIABLES[i];
        const char *field = (const char *)&r->data + v->offset;
        if (v->type == VARIABLE_REAL) {
            double x;
            memcpy(&x, field, sizeof x);
            if (!isfinite(x)) {
                fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: corrupt state: %s = %g is not finite", function, v->name, x);
                return 0;
            }
            if (v->causality == CAUSALITY_PARAMETER && !fmu_in_range(inst, function, v, x)) return 0;
        } else {
            int n;
            memcpy(&n, field, sizeof n);
            if (v->type == VARIABLE_BOOLEAN && !(n == 0 || n == 1)) {
                fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: corrupt state: Boolean %s = %d is neither 0 nor 1", function, v->name, n);
                return 0;
            }
            if (v->type == VARIABLE_INTEGER && !fmu_in_range(inst, function, v, (double)n)) return 0;
        }
    }
    return instance_fields_valid(inst, function, r) && model_check_state(inst, function, &r->data) < FMU_ERROR;
}

FmuStatus fmu_serialize(ModelInstance *inst, const char *function, const void *state, unsigned char *out, size_t size) {
    char guid[SERIAL_GUID_BYTES];
    unsigned long crc;
    int j;
    if (state == NULL || out == NULL || size < SERIAL_SIZE) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: need a state and a buffer of %u bytes, got %u bytes", function, (unsigned)SERIAL_SIZE,
                (unsigned)size);
        return fmu_finish(inst, FMU_ERROR);
    }
    memset(guid, 0, sizeof guid);
    strncpy(guid, MODEL_GUID, sizeof guid - 1);
    memcpy(out, inst->standard->serial_magic, 8);
    memcpy(out + 8, guid, SERIAL_GUID_BYTES);
    memcpy(out + SERIAL_HEADER, state, sizeof(InstanceState));
    crc = crc32_of(out, SERIAL_SIZE - 4);
    for (j = 0; j < 4; j++) out[SERIAL_SIZE - 4 + j] = (unsigned char)((crc >> (8 * j)) & 0xFFUL);
    return FMU_OK;
}

FmuStatus fmu_deserialize(ModelInstance *inst, const char *function, const unsigned char *in, size_t size, void **state) {
    InstanceState restored;
    unsigned long stored = 0, computed;
    int j;
    if (in == NULL || state == NULL || size != SERIAL_SIZE || memcmp(in, inst->standard->serial_magic, 8) != 0 ||
        strncmp((const char *)in + 8, MODEL_GUID, SERIAL_GUID_BYTES) != 0) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR, "%s: not a state of this FMU (expected %u bytes starting with %s and GUID %s, got %u bytes)",
                function, (unsigned)SERIAL_SIZE, inst->standard->serial_magic, MODEL_GUID, (unsigned)size);
        return fmu_finish(inst, FMU_ERROR);
    }
    for (j = 0; j < 4; j++) stored |= (unsigned long)in[SERIAL_SIZE - 4 + j] << (8 * j);
    computed = crc32_of(in, SERIAL_SIZE - 4);
    if (stored != computed) {
        fmu_log(inst, FMU_ERROR, LOG_STATUS_ERROR,
                "%s: checksum mismatch (stored CRC-32 0x%08lx, computed 0x%08lx): the bytes were changed after they were serialized",
                function, stored, computed);
        return fmu_finish(inst, FMU_ERROR);
    }
    memcpy(&restored, in + SERIAL_HEADER, sizeof restored);
    if (!state_is_valid(inst, function, &restored)) return fmu_finish(inst, FMU_ERROR);
    if (*state == NULL) *state = inst->standard->allocate(inst, sizeof(InstanceState));
    if (*state == NULL) return fmu_refuse(inst, function, "out of memory");
    memcpy(*state, &restored, sizeof restored);
    return FMU_OK;
}

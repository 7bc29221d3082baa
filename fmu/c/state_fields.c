/* The rules of the fields of a restored state; see state_fields.h. */
#include "state_fields.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static size_t element_size(FieldKind kind) {
    return kind == FIELD_REAL ? sizeof(double) : kind == FIELD_INT ? sizeof(int) : sizeof(long long);
}

/* Element i of an integer field (FIELD_INT or FIELD_COUNT), exactly. */
static long long integer_element(const StateField *f, const char *at, size_t i) {
    if (f->kind == FIELD_INT) {
        int n;
        memcpy(&n, at + i * sizeof n, sizeof n);
        return n;
    }
    {
        long long c;
        memcpy(&c, at + i * sizeof c, sizeof c);
        return c;
    }
}

/* 1 if element i of f is within its rule; else 0 and its value in text[text_size]. Integers are compared as doubles:
 * exact up to 2^53, beyond that still ordered correctly against bounds of at most 2^53. */
static int element_valid(const StateField *f, const char *at, size_t i, char *text, size_t text_size) {
    if (f->kind == FIELD_REAL) {
        double x;
        memcpy(&x, at + i * sizeof x, sizeof x);
        if (isfinite(x) && x >= f->lower && x <= f->upper) return 1;
        snprintf(text, text_size, "%.17g", x);
    } else {
        const long long n = integer_element(f, at, i);
        if ((double)n >= f->lower && (double)n <= f->upper) return 1;
        snprintf(text, text_size, "%lld", n);
    }
    return 0;
}

int state_fields_valid(const StateField *table, size_t n, const void *base, const char *prefix, char *why, size_t why_size) {
    char index[48], value[40];
    size_t j, i;
    for (j = 0; j < n; j++) {
        const StateField *f = &table[j];
        const size_t count = f->size / element_size(f->kind);
        for (i = 0; i < count; i++) {
            if (element_valid(f, (const char *)base + f->offset, i, value, sizeof value)) continue;
            if (count > 1)
                snprintf(index, sizeof index, " (element %u of %u)", (unsigned)i, (unsigned)count);
            else
                index[0] = '\0';
            snprintf(why, why_size, "%s%s%s = %s is outside what the FMU can reach: %s[%.17g, %.17g]", prefix, f->name, index, value,
                     f->kind == FIELD_REAL ? "finite and in " : "", f->lower, f->upper);
            return 0;
        }
    }
    return 1;
}

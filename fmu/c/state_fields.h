/*
 * Structs whose every field has a rule for a restored FMU state: the struct is declared from a list of its fields
 * (an X-macro), and the same list gives the table that checks a restored copy, so a field cannot be added without
 * its rule. An entry of a list is X(type, name, dims, kind, lower, upper): the member `type name dims;` (dims empty
 * or like [3][4]), every element of which must be within [lower, upper] (and finite: kind FIELD_REAL).
 *
 *     #define POINT_FIELDS(X) X(double, p, [3], FIELD_REAL, -DBL_MAX, DBL_MAX) X(int, valid, , FIELD_INT, 0, 1)
 *     typedef struct { POINT_FIELDS(STATE_MEMBER) } Point;
 *     #define POINT_ROW(type, name, dims, kind, lower, upper) STATE_FIELD_ROW(Point, type, name, kind, lower, upper)
 *     static const StateField POINT_TABLE[] = {POINT_FIELDS(POINT_ROW)};
 *
 * A row also checks at compile time that the kind reads the member's element type (a negative array size if not).
 * Plain data, tied to no FMI version.
 */
#ifndef STATE_FIELDS_H
#define STATE_FIELDS_H

#include <stddef.h>

typedef enum {
    FIELD_REAL, /* double */
    FIELD_INT,  /* int: flags, indices, enumerations */
    FIELD_COUNT /* long long: counters */
} FieldKind;

#define FIELD_SIZE_FIELD_REAL sizeof(double)
#define FIELD_SIZE_FIELD_INT sizeof(int)
#define FIELD_SIZE_FIELD_COUNT sizeof(long long)

typedef struct {
    const char *name;
    size_t offset; /* bytes from the start of the struct */
    size_t size;   /* bytes of the whole member (all its elements) */
    FieldKind kind;
    double lower, upper;
} StateField;

#define STATE_MEMBER(type, name, dims, kind, lower, upper) type name dims;

/* The table row of member `name` of struct S; its size is 0 (a compile error) if kind does not read type. */
#define STATE_FIELD_ROW(S, type, name, kind, lower, upper)                                                                  \
    {#name, offsetof(S, name), sizeof(((S *)0)->name) * (sizeof(char[sizeof(type) == FIELD_SIZE_##kind ? 1 : -1]) == 1), kind, \
     (double)(lower), (double)(upper)},

/* 1 if every element of every field of table[0 .. n-1] in the struct at base is within its rule; else 0 and why (the
 * field prefixed by `prefix`, the element and its value). */
int state_fields_valid(const StateField *table, size_t n, const void *base, const char *prefix, char *why, size_t why_size);

#endif

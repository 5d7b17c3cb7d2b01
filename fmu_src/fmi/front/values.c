/*
 * values.c - variables and their values: the checks of every get and set (the variable of a
 * value reference is variable(), in front.h), the mirror shared with the slave (see
 * mirror_header in front.h), and the fmi2Get* and fmi2Set* functions.
 */
#include "front.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* -- the mirror ---------------------------------------------------------------------------- */

/* Hand the mirror m to the slave; 1 if it takes it. */
static int offer_mirror(component *c, mirror_header *m)
{
    char address[32];
    snprintf(address, sizeof address, "%" PRIuPTR, (uintptr_t)m);
    const fmi2ValueReference vr = MIRROR_VR;
    fmi2String value = address;
    fmi2Status s = bridge.SetString(c->inner, &vr, 1, &value);
    c->call_status = fmi2OK;
    return s == fmi2OK && m->consumes == 1;
}

void attach_mirror(component *c)
{
    const char *setting = getenv("BICYCLE_FMU_MIRROR");
    if (setting && strcmp(setting, "off") == 0) return; /* every call forwarded (for comparison) */
    size_t bytes = sizeof(mirror_header) + FRONT_SLOTS * (sizeof(double) + 1);
    mirror_header *m = calloc(1, bytes);
    if (!m) return; /* no mirror: slower, not wrong */
    m->slots = FRONT_SLOTS;
    if (!offer_mirror(c, m)) {
        free(m);
        return;
    }
    c->mirror = m;
    c->mirrored = (double *)(m + 1);
    c->dirty = (unsigned char *)(c->mirrored + FRONT_SLOTS);
    const char *native = getenv("BICYCLE_FMU_NATIVE_STEP");
    c->native_allowed = !(native && strcmp(native, "off") == 0); /* off: fmi2DoStep always forwarded */
}

/* After fmi2Reset the bridge runs a new slave: forget what the old one offered and published, and
   hand the mirror to the new one (without it, every call is forwarded). */
void reattach_mirror(component *c)
{
    mirror_header *m = c->mirror;
    if (!m) return;
    m->step_function = 0;
    m->consumes = 0;
    m->pending = 0;
    memset(c->dirty, 0, FRONT_SLOTS);
    c->mirror_valid = 0;
    if (!offer_mirror(c, m)) {
        free(m);
        c->mirror = NULL;
        c->mirrored = NULL;
        c->dirty = NULL;
    }
}

uint64_t generation(const component *c) { return c->mirror ? c->mirror->generation : 0u; }

/* Pass the inputs the front holds on to the slave (one fmi2SetReal). */
void flush_inputs(component *c)
{
    if (!c->mirror || !c->mirror->pending) return;
    fmi2ValueReference vr[FRONT_SLOTS];
    fmi2Real value[FRONT_SLOTS];
    size_t n = 0;
    for (fmi2ValueReference i = 0; i < FRONT_SLOTS; i++) {
        if (c->dirty[i]) {
            vr[n] = i;
            value[n++] = c->mirrored[i];
            c->dirty[i] = 0;
        }
    }
    c->mirror->pending = 0;
    uint64_t g = generation(c);
    fmi2Status s = bridge.SetReal(c->inner, vr, n, value);
    c->call_status = worst(c->call_status, s);
    c->mirror_valid = generation(c) != g;
}

/* The status of a call that reached the slave; the mirror is valid if the slave published. */
fmi2Status forwarded(component *c, uint64_t before, fmi2Status bridge_status)
{
    c->mirror_valid = generation(c) != before;
    return finish(c, bridge_status);
}

/* -- checks of the values ------------------------------------------------------------------ */

/* Can fmi2Get* of these be answered from the mirror? */
static int mirrored(component *c, const fmi2ValueReference vr[], size_t nvr)
{
    if (!c->mirror_valid) return 0;
    for (size_t i = 0; i < nvr; i++) {
        const front_variable *v = variable(vr[i]);
        if (v->causality != C_INPUT && v->causality != C_OUTPUT) return 0;
        if (v->feedthrough && c->mirror->pending) { /* its value waits for the inputs */
            flush_inputs(c);
            if (!c->mirror_valid) return 0;
        }
    }
    return 1;
}

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

static int check_refs(component *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int type)
{
    for (size_t i = 0; i < nvr; i++) {
        const front_variable *v = variable(vr[i]);
        if (!v) {
            front_log(c, fmi2Error, "%s: unknown value reference %u", function, (unsigned)vr[i]);
            return 0;
        }
        if (v->type != type) {
            front_log(c, fmi2Error, "%s: %s (value reference %u) is a%s %s, not a%s %s", function, v->name,
                      (unsigned)vr[i], v->type == T_INTEGER ? "n" : "", TYPE_NAMES[v->type],
                      type == T_INTEGER ? "n" : "", TYPE_NAMES[type]);
            return 0;
        }
    }
    return 1;
}

/* May `v` be set in the current state? (FMI 2.0.4, table in section 4.2.4) */
static int check_settable(component *c, const char *function, const front_variable *v)
{
    int allowed;
    if (v->causality == C_PARAMETER && v->variability == V_FIXED) allowed = S_INSTANTIATED | S_INITIALIZATION;
    else if (v->causality == C_PARAMETER && v->variability == V_TUNABLE) allowed = MASK_Set;
    else if (v->causality == C_INPUT) allowed = MASK_Set;
    else {
        front_log(c, fmi2Error, "%s: %s is %s and cannot be set", function, v->name,
                  v->causality == C_OUTPUT ? "an output" : "not a parameter or an input");
        return 0;
    }
    if (!(c->state & allowed)) {
        front_log(c, fmi2Error, "%s: %s is a %s and cannot be set in state %s", function, v->name,
                  v->causality == C_INPUT ? "input" : "fixed parameter", state_name(c->state));
        return 0;
    }
    return 1;
}

#define CHECK_ARRAYS() do { if (nvr > 0) { NOT_NULL(vr); NOT_NULL(value); } } while (0)

/* -- fmi2Get* and fmi2Set* ----------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN(GetReal, MASK_Get);
    CHECK_ARRAYS();
    if (!check_refs(c, "fmi2GetReal", vr, nvr, T_REAL)) return fmi2Error;
    fmi2Status s;
    if (mirrored(c, vr, nvr)) {
        for (size_t i = 0; i < nvr; i++) value[i] = c->mirrored[vr[i]];
        s = finish(c, fmi2OK);
    } else {
        flush_inputs(c);
        s = finish(c, bridge.GetReal(c->inner, vr, nvr, value));
    }
    for (size_t i = 0; s < fmi2Error && i < nvr; i++) {
        if (!isfinite(value[i])) {
            char a[REAL_TEXT];
            front_log(c, fmi2Error, "fmi2GetReal: %s = %s is not finite", variable(vr[i])->name,
                      real_text(value[i], a));
            s = fmi2Error;
        }
    }
    return s;
}

/* Integers and Booleans are mirrored as doubles (exact); Strings are always forwarded. */
#define GETTER(F, TYPE, T) \
fmi2Status fmi2Get##F(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, TYPE value[]) \
{ \
    BEGIN(Get##F, MASK_Get); \
    CHECK_ARRAYS(); \
    if (!check_refs(c, "fmi2Get" #F, vr, nvr, T)) return fmi2Error; \
    if (mirrored(c, vr, nvr)) { \
        for (size_t i = 0; i < nvr; i++) value[i] = (TYPE)c->mirrored[vr[i]]; \
        return finish(c, fmi2OK); \
    } \
    flush_inputs(c); \
    return finish(c, bridge.Get##F(c->inner, vr, nvr, value)); \
}
GETTER(Integer, fmi2Integer, T_INTEGER)
GETTER(Boolean, fmi2Boolean, T_BOOLEAN)

fmi2Status fmi2GetString(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN(GetString, MASK_Get);
    CHECK_ARRAYS();
    if (!check_refs(c, "fmi2GetString", vr, nvr, T_STRING)) return fmi2Error;
    flush_inputs(c);
    return finish(c, bridge.GetString(c->inner, vr, nvr, value));
}

/* Setters: all values are checked before any is passed on, so a refused call sets nothing. */
static int check_set(component *c, const char *function, const fmi2ValueReference vr[], size_t nvr, int type)
{
    if (!check_refs(c, function, vr, nvr, type)) return 0;
    for (size_t i = 0; i < nvr; i++) {
        if (!check_settable(c, function, variable(vr[i]))) return 0;
    }
    return 1;
}

fmi2Status fmi2SetReal(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN(SetReal, MASK_Set);
    CHECK_ARRAYS();
    if (!check_set(c, "fmi2SetReal", vr, nvr, T_REAL)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (!isfinite(value[i])) {
            char a[REAL_TEXT];
            front_log(c, fmi2Error, "fmi2SetReal: %s = %s refused: values must be finite (%s keeps its value)",
                      variable(vr[i])->name, real_text(value[i], a), variable(vr[i])->name);
            return fmi2Error;
        }
    }
    if (c->mirror && c->mirror_valid && c->state == S_STEP_COMPLETE) {
        size_t i = 0;
        while (i < nvr && variable(vr[i])->causality == C_INPUT) i++;
        if (i == nvr) { /* inputs only: kept for the slave's next step */
            for (i = 0; i < nvr; i++) {
                c->mirrored[vr[i]] = value[i];
                c->mirror->pending += !c->dirty[vr[i]];
                c->dirty[vr[i]] = 1;
            }
            return finish(c, fmi2OK);
        }
    }
    fmi2Status s;
    FORWARD(s, bridge.SetReal(c->inner, vr, nvr, value));
    return s;
}

/* Integers and Booleans: checked, then forwarded (never kept in the mirror). */
#define SETTER(F, TYPE, T) \
fmi2Status fmi2Set##F(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, const TYPE value[]) \
{ \
    BEGIN(Set##F, MASK_Set); \
    CHECK_ARRAYS(); \
    if (!check_set(c, "fmi2Set" #F, vr, nvr, T)) return fmi2Error; \
    fmi2Status s; \
    FORWARD(s, bridge.Set##F(c->inner, vr, nvr, value)); \
    return s; \
}
SETTER(Integer, fmi2Integer, T_INTEGER)
SETTER(Boolean, fmi2Boolean, T_BOOLEAN)

fmi2Status fmi2SetString(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    BEGIN(SetString, MASK_Set);
    CHECK_ARRAYS();
    if (!check_set(c, "fmi2SetString", vr, nvr, T_STRING)) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) NOT_NULL(value[i]);
    fmi2Status s;
    FORWARD(s, bridge.SetString(c->inner, vr, nvr, value));
    return s;
}

/*
 * equations.c - Model Exchange's values: the slave's native equations (native_equations in front.h)
 * at the front's continuous states, giving the derivatives, the outputs and the event indicators;
 * the inputs' bounds; the end of the simulation where an event indicator reaches zero.
 */
#include "front.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The i-th of the n texts at `texts`, each after the other's NUL ("" where there is none). */
static const char *nth_text(uint64_t texts, uint64_t n, uint64_t i)
{
    const char *p = (const char *)(uintptr_t)texts;
    if (!p || i >= n) return "";
    for (uint64_t k = 0; k < i; k++) p += strlen(p) + 1;
    return p;
}

static int refs_are(uint64_t refs, uint64_t n, int type, int causality)
{
    const uint32_t *vr = (const uint32_t *)(uintptr_t)refs;
    for (uint64_t i = 0; i < n; i++) {
        const front_variable *v = variable(vr[i]);
        if (!v || v->type != type || v->causality != causality) return 0;
    }
    return 1;
}

const native_equations *equations_offer(component *c, const char **why)
{
    *why = "the slave offers no native equations (Model Exchange needs them)";
    if (!c->mirror || !c->mirror->equations) return NULL;
    const native_equations *e = (const native_equations *)(uintptr_t)c->mirror->equations;
    if (!e->function || !e->context) return NULL;
    *why = "the slave's native equations do not match its model description";
    if (e->n_states != FRONT_N_STATES || e->n_indicators != FRONT_N_EVENT_INDICATORS || !e->state_refs ||
        !e->reasons || e->n_inputs > FRONT_SLOTS || e->n_outputs > FRONT_SLOTS ||
        (e->n_inputs && (!e->input_refs || !e->input_min || !e->input_max)) || (e->n_outputs && !e->output_refs))
        return NULL;
    const uint32_t *states = (const uint32_t *)(uintptr_t)e->state_refs;
    for (size_t i = 0; i < FRONT_N_STATES; i++) {
        if (states[i] != FRONT_STATE_REFS[i]) return NULL;
    }
    const front_variable *terminal = e->terminal_ref < FRONT_SLOTS ? variable((fmi2ValueReference)e->terminal_ref)
                                                                    : NULL;
    if (!refs_are(e->input_refs, e->n_inputs, T_REAL, C_INPUT) ||
        !refs_are(e->output_refs, e->n_outputs, T_REAL, C_OUTPUT) || !terminal || terminal->type != T_BOOLEAN ||
        terminal->causality != C_OUTPUT)
        return NULL;
    c->offer = *e;
    return &c->offer;
}

/* The values the front answers itself: the equations' outputs, the states, their derivatives, the
   terminal Boolean. */
static void claim(component *c, const native_equations *e)
{
    memset(c->owned, 0, sizeof c->owned);
    const uint32_t *outputs = (const uint32_t *)(uintptr_t)e->output_refs;
    for (uint64_t i = 0; i < e->n_outputs; i++) c->owned[outputs[i]] = 1;
    for (size_t i = 0; i < FRONT_N_STATES; i++) {
        c->owned[FRONT_STATE_REFS[i]] = c->owned[FRONT_DERIVATIVE_REFS[i]] = 1;
    }
    c->owned[e->terminal_ref] = 1;
    c->evaluated = 0;
}

int start_continuous(component *c, const char *function)
{
    const char *why;
    const native_equations *e = equations_offer(c, &why);
    if (!e || !c->mirror_valid) {
        front_log(c, fmi2Error, "%s: %s: Model Exchange cannot run", function,
                  e ? "the slave published no states" : why);
        return 0;
    }
    claim(c, e);
    for (size_t i = 0; i < FRONT_N_STATES; i++) c->x[i] = c->mirrored[FRONT_STATE_REFS[i]];
    c->continuous = 1;
    c->ended = 0;
    return 1;
}

int restore_continuous(component *c, const char *function)
{
    const char *why;
    const native_equations *e = equations_offer(c, &why);
    if (!e) {
        front_log(c, fmi2Error, "%s: %s: the state's Model Exchange cannot go on", function, why);
        return 0;
    }
    claim(c, e);
    return 1;
}

/* The states by name, for a message. */
static void states_text(const double *x, char *text, size_t size)
{
    char v[REAL_TEXT];
    text[0] = '\0';
    for (size_t i = 0; i < FRONT_N_STATES; i++) {
        append(text, size, "%s%s = %s", i ? ", " : "", variable(FRONT_STATE_REFS[i])->name, real_text(x[i], v));
    }
}

static void held_inputs(const component *c, const native_equations *e, double *inputs)
{
    const uint32_t *vr = (const uint32_t *)(uintptr_t)e->input_refs;
    for (uint64_t i = 0; i < e->n_inputs; i++) inputs[i] = c->mirrored[vr[i]];
}

fmi2Status evaluate(component *c, const char *function)
{
    if (c->evaluated) return fmi2OK;
    const char *why;
    const native_equations *e = equations_offer(c, &why);
    if (!e) {
        front_log(c, fmi2Error, "%s: %s", function, why);
        return fmi2Error;
    }
    double inputs[FRONT_SLOTS], dx[FRONT_STATE_SLOTS], outputs[FRONT_SLOTS];
    held_inputs(c, e, inputs);
    native_equations_function *f = (native_equations_function *)(uintptr_t)e->function;
    int status = f((void *)(uintptr_t)e->context, inputs, c->x, dx, NULL, outputs);
    for (uint64_t i = 0; status == 0 && i < e->n_outputs; i++) {
        if (!isfinite(outputs[i])) status = -1;
    }
    if (status != 0) {
        char states[2048], t[REAL_TEXT];
        states_text(c->x, states, sizeof states);
        front_log(c, fmi2Discard, "%s: the equations cannot be evaluated at t = %s s, %s: %s", function,
                  real_text(c->time, t), states, status > 0 ? nth_text(e->failures, e->n_failures,
                                                                         (uint64_t)status - 1u)
                                                            : "an output is not finite");
        return fmi2Discard;
    }
    const uint32_t *vr = (const uint32_t *)(uintptr_t)e->output_refs;
    for (uint64_t i = 0; i < e->n_outputs; i++) c->computed[vr[i]] = outputs[i];
    for (size_t i = 0; i < FRONT_N_STATES; i++) {
        c->computed[FRONT_DERIVATIVE_REFS[i]] = dx[i];
        c->computed[FRONT_STATE_REFS[i]] = c->x[i];
    }
    c->evaluated = 1;
    return fmi2OK;
}

fmi2Status event_indicators(component *c, const double *x, double *z, const char *function)
{
    const char *why;
    const native_equations *e = equations_offer(c, &why);
    if (!e) {
        front_log(c, fmi2Error, "%s: %s", function, why);
        return fmi2Error;
    }
    double inputs[FRONT_SLOTS];
    held_inputs(c, e, inputs);
    native_equations_function *f = (native_equations_function *)(uintptr_t)e->function;
    (void)f((void *)(uintptr_t)e->context, inputs, x, NULL, z, NULL); /* z is made whatever the status */
    for (size_t i = 0; i < FRONT_N_EVENT_INDICATORS; i++) {
        if (!isfinite(z[i])) {
            char states[2048], a[REAL_TEXT];
            states_text(x, states, sizeof states);
            front_log(c, fmi2Error, "%s: event indicator %zu = %s is not finite at %s", function, i + 1,
                      real_text(z[i], a), states);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

int check_end(component *c, const char *function)
{
    if (c->ended) return 1;
    double z[FRONT_INDICATOR_SLOTS];
    if (FRONT_N_EVENT_INDICATORS == 0) return 0;
    if (event_indicators(c, c->x, z, function) != fmi2OK) return -1;
    size_t lowest = 0; /* the one furthest beyond its zero */
    for (size_t i = 1; i < FRONT_N_EVENT_INDICATORS && i < FRONT_INDICATOR_SLOTS; i++) {
        if (z[i] < z[lowest]) lowest = i;
    }
    if (z[lowest] > 0.0) return 0;
    c->ended = (int)lowest + 1;
    c->end_time = c->time;
    char t[REAL_TEXT], states[2048];
    states_text(c->x, states, sizeof states);
    front_log(c, fmi2OK, "%s: %s at t = %s s (event indicator %zu reached zero; %s): the simulation ends "
              "here (terminateSimulation)", function, nth_text(c->offer.reasons, FRONT_N_EVENT_INDICATORS, lowest),
              real_text(c->time, t), lowest + 1, states);
    return 1;
}

const char *input_problem(component *c, const front_variable *v, double value, char *why, size_t size)
{
    why[0] = '\0';
    const char *none;
    const native_equations *e = equations_offer(c, &none);
    if (!e) return why;
    const uint32_t *vr = (const uint32_t *)(uintptr_t)e->input_refs;
    const double *low = (const double *)(uintptr_t)e->input_min, *high = (const double *)(uintptr_t)e->input_max;
    for (uint64_t i = 0; i < e->n_inputs; i++) {
        if (variable(vr[i]) == v && !(value >= low[i] && value <= high[i])) {
            char a[REAL_TEXT], b[REAL_TEXT], d[REAL_TEXT], t[REAL_TEXT];
            snprintf(why, size, "%s = %s at t = %s s: outside its physical bounds [%s, %s] (the FMU's min and "
                     "max): refused, %s keeps its value", v->name, real_text(value, a), real_text(c->time, t),
                     real_text(low[i], b), real_text(high[i], d), v->name);
        }
    }
    return why;
}

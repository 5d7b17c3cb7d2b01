/*
 * step.c - fmi2DoStep, through the slave's native step when it offers one (see mirror_header
 * in front.h) and through the slave otherwise, and fmi2CancelStep.
 */
#include "front.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

/* -- the native step (see mirror_header in front.h) ---------------------------------------- */

/* Is the slave's native step offered, and are its value references its Real inputs and outputs? */
static native_step_function *native_offer(const component *c)
{
    const mirror_header *m = c->mirror;
    if (!m || !m->step_function || !m->step_context || m->context_bytes > NATIVE_CONTEXT_MAX ||
        m->n_inputs > FRONT_SLOTS || m->n_outputs > FRONT_SLOTS || !m->input_refs || !m->input_min ||
        !m->input_max || !m->output_refs)
        return NULL;
    const uint32_t *in = (const uint32_t *)(uintptr_t)m->input_refs;
    const uint32_t *out = (const uint32_t *)(uintptr_t)m->output_refs;
    for (uint64_t i = 0; i < m->n_inputs; i++) {
        const front_variable *v = variable(in[i]);
        if (!v || v->type != T_REAL || v->causality != C_INPUT) return NULL;
    }
    for (uint64_t i = 0; i < m->n_outputs; i++) {
        const front_variable *v = variable(out[i]);
        if (!v || v->type != T_REAL || v->causality != C_OUTPUT) return NULL;
    }
    return (native_step_function *)(uintptr_t)m->step_function;
}

/* fmi2DoStep to t_end through the slave's native step; 0 (nothing changed) if it was not made. */
static int native_step(component *c, double t_end)
{
    if (!c->mirror_valid || !c->native_allowed) return 0;
    native_step_function *step = native_offer(c);
    if (!step) return 0;
    mirror_header *m = c->mirror;
    const uint32_t *in_vr = (const uint32_t *)(uintptr_t)m->input_refs;
    const uint32_t *out_vr = (const uint32_t *)(uintptr_t)m->output_refs;
    const double *low = (const double *)(uintptr_t)m->input_min;
    const double *high = (const double *)(uintptr_t)m->input_max;
    double inputs[FRONT_SLOTS], outputs[FRONT_SLOTS];
    for (uint64_t i = 0; i < m->n_inputs; i++) {
        inputs[i] = c->mirrored[in_vr[i]];
        if (!(inputs[i] >= low[i] && inputs[i] <= high[i])) return 0; /* the slave refuses it */
    }
    void *context = (void *)(uintptr_t)m->step_context;
    unsigned char saved[NATIVE_CONTEXT_MAX];
    memcpy(saved, context, m->context_bytes);
    int status = step(context, t_end, inputs, outputs);
    for (uint64_t i = 0; status == 0 && i < m->n_outputs; i++) {
        if (!isfinite(outputs[i])) status = -1;
    }
    if (status != 0) {
        memcpy(context, saved, m->context_bytes);
        return 0;
    }
    for (uint64_t i = 0; i < m->n_outputs; i++) c->mirrored[out_vr[i]] = outputs[i];
    if (m->pending) { /* the inputs the step took */
        memset(c->dirty, 0, FRONT_SLOTS);
        m->pending = 0;
    }
    m->native_steps++;
    return 1;
}

fmi2Status fmi2CancelStep(fmi2Component cv)
{
    BEGIN(CancelStep, MASK_Status);
    front_log(c, fmi2Error, "fmi2CancelStep: no step is in progress (fmi2DoStep never returns fmi2Pending)");
    return fmi2Error;
}

/* -- stepping ------------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component cv, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    BEGIN(DoStep, MASK_DoStep);
    const double t = currentCommunicationPoint, h = communicationStepSize;
    char a[REAL_TEXT], b[REAL_TEXT];
    if (!(isfinite(h) && h > 0.0)) {
        front_log(c, fmi2Error, "fmi2DoStep: communicationStepSize = %s s must be positive and finite",
                  real_text(h, a));
        return fmi2Error;
    }
    if (!isfinite(t) || fabs(t - c->time) > 1e-9 * fmax(1.0, fabs(c->time))) {
        front_log(c, fmi2Error, "fmi2DoStep: currentCommunicationPoint = %s s, but the FMU is at t = %s s",
                  real_text(t, a), real_text(c->time, b));
        return fmi2Error;
    }
    if (t + h == t) {
        front_log(c, fmi2Error, "fmi2DoStep: communicationStepSize = %s s is below the resolution of the "
                  "time at t = %s s (t + h == t)", real_text(h, a), real_text(t, b));
        return fmi2Error;
    }
    if (native_step(c, t + h)) {
        c->time = c->last_successful_time = t + h;
        return finish(c, fmi2OK);
    }
    /* the slave takes the pending inputs from the mirror itself */
    uint64_t before = generation(c);
    fmi2Status s = forwarded(c, before, bridge.DoStep(c->inner, t, h, noSetFMUStatePriorToCurrentPoint));
    if (s <= fmi2Warning) {
        c->time = c->last_successful_time = t + h;
    } else if (s == fmi2Discard) {
        c->state = S_STEP_FAILED;
        c->terminated = 1;
        c->time = c->last_successful_time = c->slave_time_reported ? c->slave_time : t;
    }
    return s;
}

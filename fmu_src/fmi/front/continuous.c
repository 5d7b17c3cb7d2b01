/*
 * continuous.c - the functions of Model Exchange (FMI 2.0.4, section 3): Event Mode and
 * Continuous-Time Mode, the continuous states, their derivatives and nominals, the event
 * indicators.  Once initialized, the front holds the states and answers from the slave's native
 * equations (equations.c) without entering Python; in Initialization Mode the states are the
 * slave's outputs.  Where an event indicator reaches zero (a state event, which the host finds),
 * fmi2NewDiscreteStates sets the offer's terminal Boolean and asks for terminateSimulation, as does
 * every fmi2CompletedIntegratorStep after it.  Once ended, the states and the time cannot be moved
 * on.
 */
#include "front.h"

#include <math.h>
#include <string.h>

static int counted(component *c, const char *function, const char *what, size_t n, size_t expected)
{
    if (n == expected) return 1;
    front_log(c, fmi2Error, "%s: %s = %zu, but %s has %zu %s", function, what, n, FRONT_MODEL_IDENTIFIER, expected,
              strcmp(what, "ni") == 0 ? "event indicators" : "continuous states");
    return 0;
}

/* Refuse moving on past the end of the simulation. */
static int not_ended(component *c, const char *function)
{
    if (!c->ended) return 1;
    char t[REAL_TEXT];
    front_log(c, fmi2Error, "%s: the simulation ended at t = %s s (event indicator %d reached zero; "
              "terminateSimulation was asked): call fmi2Terminate", function, real_text(c->end_time, t), c->ended);
    return 0;
}

/* The states the slave's outputs give in Initialization Mode. */
static fmi2Status initial_states(fmi2Component cv, double *x)
{
    return fmi2GetReal(cv, FRONT_STATE_REFS, FRONT_N_STATES, x);
}

/* -- modes --------------------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component cv)
{
    BEGIN(EnterEventMode, MASK_EnterEventMode);
    c->state = S_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component cv, fmi2EventInfo *eventInfo)
{
    BEGIN(NewDiscreteStates, MASK_NewDiscreteStates);
    NOT_NULL(eventInfo);
    int ended = check_end(c, "fmi2NewDiscreteStates");
    if (ended < 0) return fmi2Error;
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = ended ? fmi2True : fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component cv)
{
    BEGIN(EnterContinuousTimeMode, MASK_EnterContinuousTimeMode);
    c->state = S_CONTINUOUS_TIME;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component cv, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN(CompletedIntegratorStep, MASK_CompletedIntegratorStep);
    NOT_NULL(enterEventMode);
    NOT_NULL(terminateSimulation);
    /* no step events: the zeros of the event indicators are the host's to find (a host that keeps its
       own flag of a step event asked for, as OMSimulator 3.0 does, would enter Event Mode for ever) */
    *enterEventMode = fmi2False;
    *terminateSimulation = c->ended ? fmi2True : fmi2False;
    return fmi2OK;
}

/* -- time and states ----------------------------------------------------------------------- */

fmi2Status fmi2SetTime(fmi2Component cv, fmi2Real time)
{
    BEGIN(SetTime, MASK_SetTime);
    char a[REAL_TEXT];
    if (!isfinite(time)) {
        front_log(c, fmi2Error, "fmi2SetTime: time = %s s must be finite", real_text(time, a));
        return fmi2Error;
    }
    if (c->ended && time > c->end_time) {
        not_ended(c, "fmi2SetTime");
        return fmi2Error;
    }
    c->time = time; /* the equations are autonomous: nothing to evaluate again */
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component cv, const fmi2Real x[], size_t nx)
{
    BEGIN(SetContinuousStates, MASK_SetContinuousStates);
    if (!counted(c, "fmi2SetContinuousStates", "nx", nx, FRONT_N_STATES)) return fmi2Error;
    if (nx) NOT_NULL(x);
    if (!not_ended(c, "fmi2SetContinuousStates")) return fmi2Error;
    for (size_t i = 0; i < nx; i++) {
        if (!isfinite(x[i])) {
            char a[REAL_TEXT];
            const char *name = variable(FRONT_STATE_REFS[i])->name;
            front_log(c, fmi2Error, "fmi2SetContinuousStates: x[%zu] (%s) = %s refused: states must be finite "
                      "(the states keep their values)", i, name, real_text(x[i], a));
            return fmi2Error;
        }
    }
    memcpy(c->x, x, nx * sizeof x[0]);
    c->evaluated = 0;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component cv, fmi2Real x[], size_t nx)
{
    BEGIN(GetContinuousStates, MASK_GetContinuousStates);
    if (!counted(c, "fmi2GetContinuousStates", "nx", nx, FRONT_N_STATES)) return fmi2Error;
    if (nx) NOT_NULL(x);
    if (!c->continuous) return initial_states(cv, x);
    memcpy(x, c->x, nx * sizeof x[0]);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component cv, fmi2Real x_nominal[], size_t nx)
{
    BEGIN(GetNominalsOfContinuousStates, MASK_GetNominalsOfContinuousStates);
    if (!counted(c, "fmi2GetNominalsOfContinuousStates", "nx", nx, FRONT_N_STATES)) return fmi2Error;
    if (nx) NOT_NULL(x_nominal);
    memcpy(x_nominal, FRONT_STATE_NOMINALS, nx * sizeof x_nominal[0]);
    return fmi2OK;
}

/* -- the equations ------------------------------------------------------------------------- */

fmi2Status fmi2GetDerivatives(fmi2Component cv, fmi2Real derivatives[], size_t nx)
{
    BEGIN(GetDerivatives, MASK_GetDerivatives);
    if (!counted(c, "fmi2GetDerivatives", "nx", nx, FRONT_N_STATES)) return fmi2Error;
    if (nx) NOT_NULL(derivatives);
    fmi2Status s = evaluate(c, "fmi2GetDerivatives");
    if (s != fmi2OK) return s;
    for (size_t i = 0; i < nx; i++) derivatives[i] = c->computed[FRONT_DERIVATIVE_REFS[i]];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component cv, fmi2Real eventIndicators[], size_t ni)
{
    BEGIN(GetEventIndicators, MASK_GetEventIndicators);
    if (!counted(c, "fmi2GetEventIndicators", "ni", ni, FRONT_N_EVENT_INDICATORS)) return fmi2Error;
    if (ni) NOT_NULL(eventIndicators);
    if (c->continuous) return ni ? event_indicators(c, c->x, eventIndicators, "fmi2GetEventIndicators") : fmi2OK;
    /* Initialization Mode: at the states of the values set, with the equations the slave offers for them */
    double x[FRONT_STATE_SLOTS];
    fmi2Status s = initial_states(cv, x);
    if (s > fmi2Warning || ni == 0) return s;
    const char *why;
    if (!equations_offer(c, &why)) {
        front_log(c, fmi2Error, "fmi2GetEventIndicators: the values set give no state yet (%s; "
                  "fmi2ExitInitializationMode names what is wrong)", why);
        return fmi2Error;
    }
    return worst(s, event_indicators(c, x, eventIndicators, "fmi2GetEventIndicators"));
}

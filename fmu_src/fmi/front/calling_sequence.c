/*
 * calling_sequence.c - the FMI 2.0 co-simulation calling sequence (FMI 2.0.4, section 4.2.4):
 * the FMI functions that make or free an instance, set it up, move it between states, and
 * answer its status, as well as those the FMUs do not provide.  Each opens with begin (calls.c)
 * on the mask of the states it is allowed in (front.h).
 */
#include "front.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* -- FMI functions ------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

/* The environment variables the FMUs read, with their values; NULL if all are unset or valid, else
   the message for the first that is not. */
static const char *environment_problem(char *out, size_t size)
{
    static const struct {
        const char *name, *values[3], *meaning;
    } variables[] = {
        {"BICYCLE_BACKEND", {"native", "python", NULL}, "where the physics runs"},
        {"BICYCLE_FMU_NATIVE_STEP", {"on", "off", NULL}, "whether fmi2DoStep may skip Python"},
        {"BICYCLE_FMU_MIRROR", {"on", "off", NULL}, "whether the front keeps inputs and outputs"},
    };
    for (size_t i = 0; i < sizeof variables / sizeof variables[0]; i++) {
        const char *value = getenv(variables[i].name);
        if (!value || !*value) continue;
        int known = 0;
        for (size_t j = 0; variables[i].values[j]; j++) known |= strcmp(value, variables[i].values[j]) == 0;
        if (!known) {
            snprintf(out, size, "the environment variable %s = \"%.200s\" is not one of %s, %s (or unset): "
                     "it says %s", variables[i].name, value, variables[i].values[0], variables[i].values[1],
                     variables[i].meaning);
            return out;
        }
    }
    return NULL;
}

static int hex_digit(char ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* The folder a file: URI names (RFC 8089: file:///p, file://localhost/p, file:/p), its %XX decoded
   once; 0 with `why` set if it is not one. */
static int resource_path(const char *uri, char *path, size_t size, const char **why)
{
    const char *p;
    *why = "is not a file: URI";
    if (strncmp(uri, "file://localhost/", 17) == 0) p = uri + 16;
    else if (strncmp(uri, "file:///", 8) == 0) p = uri + 7;
    else if (strncmp(uri, "file://", 7) == 0) {
        *why = "names another host (only local folders can be resources)";
        return 0;
    } else if (strncmp(uri, "file:/", 6) == 0) p = uri + 5;
    else return 0;
    size_t j = 0;
    for (size_t i = 0; p[i]; i++) {
        if (j + 1 >= size) {
            *why = "is too long for a path of this system";
            return 0;
        }
        char ch = p[i];
        if (ch == '%') {
            int hi = hex_digit(p[i + 1]), lo = hi < 0 ? -1 : hex_digit(p[i + 2]);
            if (hi < 0 || lo < 0 || (hi == 0 && lo == 0)) {
                *why = "has a % not followed by two hexadecimal digits (or %00)";
                return 0;
            }
            ch = (char)(hi * 16 + lo);
            i += 2;
        }
        path[j++] = ch;
    }
    while (j > 1 && path[j - 1] == '/') j--;
    path[j] = '\0';
    return j > 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!functions || !functions->logger) return NULL;
    const char *name = instanceName ? instanceName : "";
    char reason[MESSAGE_SIZE], path[PATH_MAX], marker[PATH_MAX + 32];
    const char *uri_problem = "";
    reason[0] = '\0';
    if (!instanceName) {
        snprintf(reason, sizeof reason, "instanceName must not be NULL");
    } else if (fmuType != fmi2CoSimulation) {
        snprintf(reason, sizeof reason, "fmuType = %d: %s is a co-simulation FMU only (fmi2CoSimulation = %d)",
                 (int)fmuType, FRONT_MODEL_IDENTIFIER, (int)fmi2CoSimulation);
    } else if (!fmuGUID || strcmp(fmuGUID, FRONT_GUID) != 0) {
        snprintf(reason, sizeof reason, "fmuGUID = \"%.100s\" is not this FMU's GUID \"%s\"",
                 fmuGUID ? fmuGUID : "(NULL)", FRONT_GUID);
    } else if (!fmuResourceLocation || !resource_path(fmuResourceLocation, path, sizeof path, &uri_problem)) {
        snprintf(reason, sizeof reason, "fmuResourceLocation = \"%.1000s\" %s",
                 fmuResourceLocation ? fmuResourceLocation : "(NULL)", fmuResourceLocation ? uri_problem :
                 "must not be NULL");
    } else if (snprintf(marker, sizeof marker, "%s/slavemodule.txt", path), !is_dir(path) || !is_file(marker)) {
        snprintf(reason, sizeof reason, "fmuResourceLocation = \"%.1000s\": %.1000s is not this FMU's "
                 "resources folder (no slavemodule.txt)", fmuResourceLocation, path);
    } else if (environment_problem(reason, sizeof reason)) {
        /* reason set */
    } else if (!ensure_python()) {
        host_log(functions, name, fmi2Error, "logStatusError", python_problem); /* long: never cut */
        return NULL;
    }
    if (reason[0]) {
        host_log(functions, name, fmi2Error, "logStatusError", reason);
        return NULL;
    }

    component *c = calloc(1, sizeof *c);
    if (!c || !(c->name = strdup(name))) {
        free(c);
        host_log(functions, name, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        return NULL;
    }
    c->host = *functions;
    c->to_bridge = *functions;
    c->to_bridge.logger = bridge_logger;
    c->to_bridge.componentEnvironment = c;
    c->logging_on = loggingOn != fmi2False;
    c->categories = (1u << N_CATEGORIES) - 1u;
    c->state = S_INSTANTIATED;
    front_log(c, fmi2OK, "fmi2Instantiate: the slave runs on %s", python_description);
    /* the bridge logs everything; the front decides what reaches the host */
    c->inner = bridge.Instantiate(name, fmuType, fmuGUID, path, &c->to_bridge, visible, fmi2True);
    if (!c->inner) {
        front_log(c, fmi2Error, "fmi2Instantiate: the Python slave could not be created (see above)");
        free(c->name);
        free(c);
        return NULL;
    }
    attach_mirror(c);
    register_instance(c);
    return c;
}

void fmi2FreeInstance(fmi2Component cv)
{
    component *c = unregister_instance(cv);
    if (!c) return; /* NULL, freed or never issued: nothing to do */
    while (c->states) {
        front_state *s = c->states;
        c->states = s->next;
        bridge.FreeFMUstate(c->inner, &s->inner);
        free(s);
    }
    bridge.FreeInstance(c->inner);
    free(c->mirror);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component cv, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN(SetDebugLogging, MASK_SetDebugLogging);
    if (nCategories > 0) NOT_NULL(categories);
    unsigned chosen = nCategories == 0 ? (1u << N_CATEGORIES) - 1u : 0u;
    for (size_t i = 0; i < nCategories; i++) {
        int k = category_index(categories[i]);
        if (k < 0) {
            char known[512] = "";
            for (size_t j = 0; j < N_CATEGORIES; j++) append(known, sizeof known, "%s%s", j ? ", " : "",
                                                             FRONT_LOG_CATEGORIES[j]);
            front_log(c, fmi2Error, "fmi2SetDebugLogging: unknown log category \"%.200s\" (this FMU has %s)",
                      categories[i] ? categories[i] : "(NULL)", known);
            return fmi2Error;
        }
        chosen |= 1u << k;
    }
    c->logging_on = loggingOn != fmi2False;
    c->categories = chosen;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component cv, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    BEGIN(SetupExperiment, MASK_SetupExperiment);
    if (!isfinite(startTime)) {
        char a[REAL_TEXT];
        front_log(c, fmi2Error, "fmi2SetupExperiment: startTime = %s s must be finite", real_text(startTime, a));
        return fmi2Error;
    }
    if (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) {
        char a[REAL_TEXT], b[REAL_TEXT];
        front_log(c, fmi2Error, "fmi2SetupExperiment: stopTime = %s s must be finite and not before "
                  "startTime = %s s", real_text(stopTime, a), real_text(startTime, b));
        return fmi2Error;
    }
    if (toleranceDefined && !(isfinite(tolerance) && tolerance > 0.0)) {
        char a[REAL_TEXT];
        front_log(c, fmi2Error, "fmi2SetupExperiment: tolerance = %s must be positive and finite",
                  real_text(tolerance, a));
        return fmi2Error;
    }
    fmi2Status s;
    FORWARD(s, bridge.SetupExperiment(c->inner, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                      stopTime));
    if (s <= fmi2Warning) c->time = c->last_successful_time = startTime;
    return s;
}

/* A forwarded call that moves the instance to NEXT when it succeeds. */
#define TRANSITION(F, MASK, NEXT) \
fmi2Status fmi2##F(fmi2Component cv) \
{ \
    BEGIN(F, MASK); \
    fmi2Status s; \
    FORWARD(s, bridge.F(c->inner)); \
    if (s <= fmi2Warning) c->state = (NEXT); \
    return s; \
}
TRANSITION(EnterInitializationMode, MASK_EnterInitializationMode, S_INITIALIZATION)
TRANSITION(ExitInitializationMode, MASK_ExitInitializationMode, S_STEP_COMPLETE)
TRANSITION(Terminate, MASK_Terminate, S_TERMINATED)

fmi2Status fmi2Reset(fmi2Component cv)
{
    BEGIN(Reset, MASK_Reset);
    fmi2Status s;
    FORWARD(s, bridge.Reset(c->inner));
    if (s <= fmi2Warning) {
        c->state = S_INSTANTIATED;
        c->time = c->last_successful_time = 0.0;
        c->terminated = 0;
        reattach_mirror(c);
    }
    return s;
}

/* Getters: a non-finite Real is never answered OK. */
/* -- not provided (the model description says so) ----------------------------------------- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component cv, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    BEGIN(GetDirectionalDerivative, MASK_Get);
    front_log(c, fmi2Error, "fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    BEGIN(SetRealInputDerivatives, MASK_Set);
    front_log(c, fmi2Error, "fmi2SetRealInputDerivatives: not provided (canInterpolateInputs=false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component cv, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    BEGIN(GetRealOutputDerivatives, MASK_Get);
    front_log(c, fmi2Error, "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

/* -- status -------------------------------------------------------------------------------- */

fmi2Status fmi2GetStatus(fmi2Component cv, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN(GetStatus, MASK_Status);
    NOT_NULL(value);
    front_log(c, fmi2Discard, "fmi2GetStatus(%d): no status of this kind (fmi2DoStep never returns "
              "fmi2Pending)", (int)s);
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component cv, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN(GetRealStatus, MASK_Status);
    NOT_NULL(value);
    if (s == fmi2LastSuccessfulTime) {
        *value = c->last_successful_time;
        return fmi2OK;
    }
    front_log(c, fmi2Discard, "fmi2GetRealStatus(%d): only fmi2LastSuccessfulTime is a Real status", (int)s);
    return fmi2Discard;
}

#define NO_STATUS(F, TYPE) \
fmi2Status fmi2Get##F##Status(fmi2Component cv, const fmi2StatusKind s, TYPE *value) \
{ \
    BEGIN(Get##F##Status, MASK_Status); \
    NOT_NULL(value); \
    front_log(c, fmi2Discard, "fmi2Get" #F "Status(%d): there is no " #F " status", (int)s); \
    return fmi2Discard; \
}
NO_STATUS(Integer, fmi2Integer)
NO_STATUS(String, fmi2String)

fmi2Status fmi2GetBooleanStatus(fmi2Component cv, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN(GetBooleanStatus, MASK_Status);
    NOT_NULL(value);
    if (s == fmi2Terminated) {
        *value = c->terminated ? fmi2True : fmi2False;
        return fmi2OK;
    }
    front_log(c, fmi2Discard, "fmi2GetBooleanStatus(%d): only fmi2Terminated is a Boolean status", (int)s);
    return fmi2Discard;
}

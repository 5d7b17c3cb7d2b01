/*
 * calls.c - what opens and closes every FMI call of the front: the states' names, the instances
 * the front issued (the registry), the check that opens every call (begin: the pointer is one
 * of them, the state allows the call) and the status that closes it (finish, worst).  Every
 * file that implements FMI calls uses it; it calls only log.c.
 */
#include "front.h"

#include <pthread.h>

const char *state_name(int state)
{
    switch (state) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "Initialization Mode";
    case S_STEP_COMPLETE: return "Step Complete";
    case S_STEP_FAILED: return "Step Failed";
    case S_TERMINATED: return "Terminated";
    case S_FATAL: return "Fatal";
    default: return "unknown";
    }
}

/* -- the instances the front issued -------------------------------------------------------- */

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static component *instances;

static component *lookup(fmi2Component c)
{
    component *found = NULL;
    pthread_mutex_lock(&registry_lock);
    for (component *i = instances; i && !found; i = i->next) {
        if ((fmi2Component)i == c) found = i;
    }
    pthread_mutex_unlock(&registry_lock);
    return found;
}

void register_instance(component *c)
{
    pthread_mutex_lock(&registry_lock);
    c->next = instances;
    instances = c;
    pthread_mutex_unlock(&registry_lock);
}

component *unregister_instance(fmi2Component cv)
{
    pthread_mutex_lock(&registry_lock);
    component **link = &instances;
    while (*link && (fmi2Component)*link != cv) link = &(*link)->next;
    component *c = *link;
    if (c) *link = c->next;
    pthread_mutex_unlock(&registry_lock);
    return c;
}

/* -- helpers for the calls ----------------------------------------------------------------- */

fmi2Status worst(fmi2Status a, fmi2Status b) { return a > b ? a : b; }

/* Look up the instance and check the state; the caller returns fmi2Error on NULL. */
component *begin(fmi2Component cv, int mask, const char *function)
{
    component *c = lookup(cv);
    if (!c) return NULL;
    if (!(c->state & mask)) {
        front_log(c, fmi2Error, "%s is not allowed in state %s%s", function, state_name(c->state),
                  c->state == S_FATAL ? " (after fmi2Fatal only fmi2FreeInstance may be called)" : "");
        return NULL;
    }
    c->call_status = fmi2OK;
    c->slave_time_reported = 0;
    return c;
}

/* The status of a forwarded call; fmi2Fatal ends the instance. */
fmi2Status finish(component *c, fmi2Status bridge_status)
{
    fmi2Status s = worst(bridge_status, c->call_status);
    if (s == fmi2Fatal) c->state = S_FATAL;
    return s;
}

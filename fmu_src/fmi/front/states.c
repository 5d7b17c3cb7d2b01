/*
 * states.c - FMU states: the front's own part of each (FMI state, time, terminated; in Model
 * Exchange the continuous states and the end) around the bridge's, and the header and checksum
 * that wrap a serialized state.
 */
#include "front.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* -- FMU state ----------------------------------------------------------------------------- */

static front_state *find_state(component *c, fmi2FMUstate s)
{
    for (front_state *i = c->states; i; i = i->next) {
        if ((fmi2FMUstate)i == s) return i;
    }
    return NULL;
}

static fmi2Status unknown_state(component *c, const char *function, fmi2FMUstate s)
{
    front_log(c, fmi2Error, "%s: FMUstate %p is not a live state of this instance (freed, never issued, or "
              "another instance's)", function, s);
    return fmi2Error;
}

static void capture(const component *c, front_state *s)
{
    s->state = c->state;
    s->terminated = c->terminated;
    s->time = c->time;
    s->last_successful_time = c->last_successful_time;
    s->continuous = c->continuous;
    s->ended = c->ended;
    s->end_time = c->end_time;
    memcpy(s->x, c->x, sizeof s->x);
}

/* *FMUstate NULL: a new state; else a live state of this instance, overwritten. */
static front_state *state_slot(component *c, const char *function, fmi2FMUstate *FMUstate, int *created)
{
    *created = 0;
    if (*FMUstate) {
        front_state *s = find_state(c, *FMUstate);
        if (!s) unknown_state(c, function, *FMUstate);
        return s;
    }
    front_state *s = calloc(1, sizeof *s);
    if (!s) front_log(c, fmi2Error, "%s: out of memory", function);
    *created = s != NULL;
    return s;
}

static void keep_state(component *c, front_state *s, fmi2FMUstate *FMUstate)
{
    s->next = c->states;
    c->states = s;
    *FMUstate = s;
}

fmi2Status fmi2GetFMUstate(fmi2Component cv, fmi2FMUstate *FMUstate)
{
    BEGIN(GetFMUstate, MASK_FMUstate);
    NOT_NULL(FMUstate);
    int created;
    front_state *s = state_slot(c, "fmi2GetFMUstate", FMUstate, &created);
    if (!s) return fmi2Error;
    fmi2FMUstate inner = NULL;
    flush_inputs(c); /* the state includes the inputs set */
    fmi2Status st = finish(c, bridge.GetFMUstate(c->inner, &inner));
    if (st > fmi2Warning || !inner) {
        if (inner) bridge.FreeFMUstate(c->inner, &inner);
        if (created) free(s);
        return st > fmi2Warning ? st : fmi2Error;
    }
    if (s->inner) bridge.FreeFMUstate(c->inner, &s->inner);
    s->inner = inner;
    capture(c, s);
    if (created) keep_state(c, s, FMUstate);
    return st;
}

fmi2Status fmi2SetFMUstate(fmi2Component cv, fmi2FMUstate FMUstate)
{
    BEGIN(SetFMUstate, MASK_FMUstate);
    NOT_NULL(FMUstate);
    front_state *s = find_state(c, FMUstate);
    if (!s) return unknown_state(c, "fmi2SetFMUstate", FMUstate);
    fmi2Status st;
    FORWARD(st, bridge.SetFMUstate(c->inner, s->inner));
    if (st <= fmi2Warning) {
        c->state = s->state;
        c->terminated = s->terminated;
        c->time = s->time;
        c->last_successful_time = s->last_successful_time;
        c->continuous = s->continuous;
        c->ended = s->ended;
        c->end_time = s->end_time;
        memcpy(c->x, s->x, sizeof c->x);
        c->evaluated = 0;
        if (c->continuous && !restore_continuous(c, "fmi2SetFMUstate")) st = fmi2Error;
    }
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component cv, fmi2FMUstate *FMUstate)
{
    BEGIN(FreeFMUstate, MASK_FMUstate);
    if (!FMUstate || !*FMUstate) return fmi2OK; /* nothing to free */
    front_state **link = &c->states;
    while (*link && (fmi2FMUstate)*link != *FMUstate) link = &(*link)->next;
    if (!*link) return unknown_state(c, "fmi2FreeFMUstate", *FMUstate);
    front_state *s = *link;
    *link = s->next;
    bridge.FreeFMUstate(c->inner, &s->inner);
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

/*
 * Serialized state: header | Model Exchange's part | payload (the bridge's bytes) | checksum.
 * Numbers are native-endian: a state is restored on the platform that saved it.  Model Exchange's
 * part is CONTINUOUS_DOUBLES doubles (continuous, ended, end_time, the states), only in a state of
 * a Model Exchange instance; a co-simulation state has none (`continuous` 0 in its header).
 */
#define CONTINUOUS_DOUBLES (3u + FRONT_STATE_SLOTS)
#define STATE_MAGIC "BFMUSTAT"
#define STATE_FORMAT 1u
#define GUID_FIELD 64

typedef struct {
    char magic[8];
    uint32_t format;
    uint32_t state;
    char guid[GUID_FIELD];
    double time;
    double last_successful_time;
    uint32_t terminated;
    uint32_t continuous; /* Model Exchange: 1 + CONTINUOUS_DOUBLES; co-simulation: 0 */
    uint64_t payload_size;
} state_header;

static size_t continuous_bytes(const component *c)
{
    return c->model_exchange ? CONTINUOUS_DOUBLES * sizeof(double) : 0u;
}

static void continuous_part(const front_state *s, double *out)
{
    out[0] = s->continuous;
    out[1] = s->ended;
    out[2] = s->end_time;
    for (size_t i = 0; i < FRONT_N_STATES; i++) out[3 + i] = s->x[i];
}

static uint64_t fnv1a(const unsigned char *data, size_t n, uint64_t h)
{
    for (size_t i = 0; i < n; i++) {
        h ^= data[i];
        h *= 1099511628211ull;
    }
    return h;
}

#define FNV_OFFSET 14695981039346656037ull

static fmi2Status payload_size(component *c, front_state *s, size_t *size)
{
    *size = 0;
    return finish(c, bridge.SerializedFMUstateSize(c->inner, s->inner, size));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component cv, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN(SerializedFMUstateSize, MASK_FMUstate);
    NOT_NULL(size);
    front_state *s = find_state(c, FMUstate);
    if (!s) return unknown_state(c, "fmi2SerializedFMUstateSize", FMUstate);
    size_t n;
    fmi2Status st = payload_size(c, s, &n);
    if (st <= fmi2Warning) *size = sizeof(state_header) + continuous_bytes(c) + n + sizeof(uint64_t);
    return st;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component cv, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    BEGIN(SerializeFMUstate, MASK_FMUstate);
    NOT_NULL(serializedState);
    front_state *s = find_state(c, FMUstate);
    if (!s) return unknown_state(c, "fmi2SerializeFMUstate", FMUstate);
    size_t n, k = continuous_bytes(c);
    fmi2Status st = payload_size(c, s, &n);
    if (st > fmi2Warning) return st;
    if (size != sizeof(state_header) + k + n + sizeof(uint64_t)) {
        front_log(c, fmi2Error, "fmi2SerializeFMUstate: size = %zu, but the state needs %zu bytes "
                  "(fmi2SerializedFMUstateSize)", size, sizeof(state_header) + k + n + sizeof(uint64_t));
        return fmi2Error;
    }
    state_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, STATE_MAGIC, sizeof h.magic);
    h.format = STATE_FORMAT;
    h.state = (uint32_t)s->state;
    snprintf(h.guid, sizeof h.guid, "%s", FRONT_GUID);
    h.time = s->time;
    h.last_successful_time = s->last_successful_time;
    h.terminated = (uint32_t)s->terminated;
    h.continuous = k ? 1u + CONTINUOUS_DOUBLES : 0u;
    h.payload_size = n;
    unsigned char *out = (unsigned char *)serializedState;
    memcpy(out, &h, sizeof h);
    if (k) {
        double part[CONTINUOUS_DOUBLES];
        continuous_part(s, part);
        memcpy(out + sizeof h, part, k);
    }
    st = worst(st, finish(c, bridge.SerializeFMUstate(c->inner, s->inner, (fmi2Byte *)out + sizeof h + k, n)));
    if (st > fmi2Warning) return st;
    uint64_t sum = fnv1a(out, sizeof h + k + n, FNV_OFFSET);
    memcpy(out + sizeof h + k + n, &sum, sizeof sum);
    return st;
}

static const char *check_serialized(const component *c, const unsigned char *in, size_t size, state_header *h,
                                    double *part)
{
    if (size < sizeof *h + sizeof(uint64_t)) return "too short to be a serialized state of this FMU";
    memcpy(h, in, sizeof *h);
    if (memcmp(h->magic, STATE_MAGIC, sizeof h->magic) != 0) return "not a serialized state of this FMU";
    if (h->format != STATE_FORMAT) return "a state of another format version";
    if (memchr(h->guid, '\0', sizeof h->guid) == NULL || strcmp(h->guid, FRONT_GUID) != 0) {
        return "a state of another FMU (its GUID differs)";
    }
    size_t k = continuous_bytes(c);
    if (h->continuous != (k ? 1u + CONTINUOUS_DOUBLES : 0u)) {
        return c->model_exchange ? "a state of a co-simulation instance, and this one is Model Exchange"
                                 : "a state of a Model Exchange instance, and this one is co-simulation";
    }
    if (size < sizeof *h + k + sizeof(uint64_t) || h->payload_size != size - sizeof *h - k - sizeof(uint64_t))
        return "its length does not match its header";
    uint64_t sum;
    memcpy(&sum, in + size - sizeof sum, sizeof sum);
    if (sum != fnv1a(in, size - sizeof sum, FNV_OFFSET)) return "its checksum does not match (corrupted)";
    if (!(h->state & ANY_BUT_FATAL) || (h->state & (h->state - 1u))) return "its FMI state is not valid";
    if ((h->state & (S_STEP_COMPLETE | S_STEP_FAILED)) ? c->model_exchange :
        (h->state & (S_EVENT | S_CONTINUOUS_TIME)) ? !c->model_exchange : 0)
        return "its FMI state is not one of this instance's interface";
    if (!isfinite(h->time) || !isfinite(h->last_successful_time)) return "its time is not finite";
    if (k) {
        memcpy(part, in + sizeof *h, k);
        for (size_t i = 0; i < CONTINUOUS_DOUBLES; i++) {
            if (!isfinite(part[i])) return "its continuous states are not finite";
        }
        if ((part[0] != 0.0 && part[0] != 1.0) || !(part[1] >= 0.0 && part[1] <= FRONT_N_EVENT_INDICATORS) ||
            part[1] != (int)part[1])
            return "its Model Exchange part is not valid";
        if (part[0] == 0.0 && (h->state & (S_EVENT | S_CONTINUOUS_TIME | S_TERMINATED)))
            return "its Model Exchange part is not valid";
    }
    return NULL;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component cv, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN(DeSerializeFMUstate, MASK_FMUstate);
    NOT_NULL(serializedState);
    NOT_NULL(FMUstate);
    state_header h;
    double part[CONTINUOUS_DOUBLES];
    const char *problem = check_serialized(c, (const unsigned char *)serializedState, size, &h, part);
    if (problem) {
        front_log(c, fmi2Error, "fmi2DeSerializeFMUstate: refused %zu bytes: %s", size, problem);
        return fmi2Error;
    }
    int created;
    front_state *s = state_slot(c, "fmi2DeSerializeFMUstate", FMUstate, &created);
    if (!s) return fmi2Error;
    fmi2FMUstate inner = NULL;
    size_t k = continuous_bytes(c);
    fmi2Status st = finish(c, bridge.DeSerializeFMUstate(c->inner, serializedState + sizeof h + k,
                                                         (size_t)h.payload_size, &inner));
    if (st > fmi2Warning || !inner) {
        if (inner) bridge.FreeFMUstate(c->inner, &inner);
        if (created) free(s);
        return st > fmi2Warning ? st : fmi2Error;
    }
    double content_time;
    if (bridge_state_time(c->inner, inner, &content_time) && content_time != h.time) {
        char a[REAL_TEXT], b[REAL_TEXT];
        front_log(c, fmi2Error, "fmi2DeSerializeFMUstate: refused %zu bytes: its header says t = %s s, its "
                  "content t = %s s (edited?)", size, real_text(h.time, a), real_text(content_time, b));
        bridge.FreeFMUstate(c->inner, &inner);
        if (created) free(s);
        return fmi2Error;
    }
    if (s->inner) bridge.FreeFMUstate(c->inner, &s->inner);
    s->inner = inner;
    s->state = (int)h.state;
    s->terminated = h.terminated != 0;
    s->time = h.time;
    s->last_successful_time = h.last_successful_time;
    if (k) {
        s->continuous = (int)part[0];
        s->ended = (int)part[1];
        s->end_time = part[2];
        for (size_t i = 0; i < FRONT_N_STATES; i++) s->x[i] = part[3 + i];
    }
    if (created) keep_state(c, s, FMUstate);
    return st;
}

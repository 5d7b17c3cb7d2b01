/*
 * bridge.c - the bridge: the front's calls into the Python slave (a pythonfmu Fmi2Slave).
 *
 * The functions here have the signatures of the FMI functions they stand for (bridge_functions
 * in front.h), so that the rest of the front forwards to them as to any FMU.  Each takes the
 * GIL, calls the slave through bridge.py's call() (compiled into the binary, started by
 * python.c) and passes what the slave logged to the front's logger; the status of a call is
 * the worst the slave logged (log.c), or fmi2Fatal where an exception escaped the slave.  They
 * replace pythonfmu's own binary, which was tied to one libpython, decoded the resource path a
 * second time, crashed on a missing module and raced when threads instantiated at once.
 */
#include "front.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    PyObject *slave;                       /* the Fmi2Slave instance */
    PyObject *strings;                     /* the bytes of the last fmi2GetString, kept for the host */
    const fmi2CallbackFunctions *callbacks; /* the front's, which outlive the instance */
    char *name;
} py_slave;

#define PY (*python)

/* Pass the (status, category, message) tuples of `log` to the logger. */
static void pass_log(const fmi2CallbackFunctions *cb, const char *name, PyObject *log)
{
    Py_ssize_t n = log ? PY.PyList_Size(log) : 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PY.PyList_GetItem(log, i);
        long status = PY.PyLong_AsLong(PY.PyTuple_GetItem(item, 0));
        PyObject *category = PY.PyTuple_GetItem(item, 1);
        PyObject *text = PY.PyUnicode_AsUTF8String(PY.PyTuple_GetItem(item, 2));
        PyObject *cat = PY.PyObject_IsTrue(category) ? PY.PyUnicode_AsUTF8String(category) : NULL;
        if (!text || PY.PyErr_Occurred()) {
            PY.PyErr_Clear();
            cb->logger(cb->componentEnvironment, name, fmi2Fatal, "logStatusFatal",
                       "the slave logged a message that is not text");
        } else {
            cb->logger(cb->componentEnvironment, name, (fmi2Status)status, cat ? PY.PyBytes_AsString(cat) : NULL,
                       PY.PyBytes_AsString(text));
        }
        if (cat) PY.Py_DecRef(cat);
        if (text) PY.Py_DecRef(text);
    }
}

/* One line for a Python error of the bridge itself (not the slave's): it should never happen. */
static void bridge_error(const fmi2CallbackFunctions *cb, const char *name, const char *what)
{
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    PY.PyErr_Fetch(&type, &value, &trace);
    PyObject *text = value ? PY.PyObject_Str(value) : NULL;
    PyObject *bytes = text ? PY.PyUnicode_AsUTF8String(text) : NULL;
    char message[MESSAGE_SIZE];
    snprintf(message, sizeof message, "%s: the front's bridge failed: %s", what,
             bytes ? PY.PyBytes_AsString(bytes) : "(no message)");
    PY.PyErr_Clear();
    if (bytes) PY.Py_DecRef(bytes);
    if (text) PY.Py_DecRef(text);
    if (type) PY.Py_DecRef(type);
    if (value) PY.Py_DecRef(value);
    if (trace) PY.Py_DecRef(trace);
    cb->logger(cb->componentEnvironment, name, fmi2Fatal, "logStatusFatal", message);
}

/* bridge.<function>(*args) (args stolen); what it returned first, the log passed on; NULL on failure. */
static PyObject *run(const fmi2CallbackFunctions *cb, const char *name, const char *function, PyObject *args)
{
    PyObject *f = PY.PyDict_GetItemString(python_bridge, function); /* borrowed */
    PyObject *pair = f && args ? PY.PyObject_CallObject(f, args) : NULL;
    if (args) PY.Py_DecRef(args);
    if (!pair) {
        bridge_error(cb, name, function);
        return NULL;
    }
    pass_log(cb, name, PY.PyTuple_GetItem(pair, 1));
    PyObject *result = PY.PyTuple_GetItem(pair, 0);
    PY.Py_IncRef(result);
    PY.Py_DecRef(pair);
    return result;
}

static PyObject *tuple(Py_ssize_t n, PyObject *const *items) /* steals the items */
{
    PyObject *t = PY.PyTuple_New(n);
    for (Py_ssize_t i = 0; i < n; i++) {
        if (t && items[i]) PY.PyTuple_SetItem(t, i, items[i]);
        else if (items[i]) PY.Py_DecRef(items[i]);
    }
    return t;
}

/* A message of the bridge's own about the slave, e.g. a result of the wrong type. */
__attribute__((format(printf, 3, 4)))
static void slave_log(py_slave *s, fmi2Status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    s->callbacks->logger(s->callbacks->componentEnvironment, s->name, status, "logStatusFatal", message);
}

static PyObject *none(void)
{
    PY.Py_IncRef(python_none);
    return python_none;
}

/* slave.<method>(*args) through bridge.call; the result (new reference) or NULL; status in *status. */
static PyObject *call(py_slave *s, const char *method, PyObject *args, fmi2Status *status)
{
    PY.Py_IncRef(s->slave);
    PyObject *items[3] = {s->slave, PY.PyUnicode_FromString(method), args ? args : PY.PyTuple_New(0)};
    PyObject *result = run(s->callbacks, s->name, "call", tuple(3, items));
    *status = result ? fmi2OK : fmi2Fatal;
    return result;
}

static PyObject *references(const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = PY.PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list && i < nvr; i++) PY.PyList_SetItem(list, (Py_ssize_t)i, PY.PyLong_FromLong((long)vr[i]));
    return list;
}

/* The GIL for one call; every bridge function holds it throughout. */
#define ENTER PyGILState_STATE gil_ = PY.PyGILState_Ensure()
#define LEAVE PY.PyGILState_Release(gil_)

/* -- life cycle ---------------------------------------------------------------------------- */

static fmi2Component instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                 const fmi2CallbackFunctions *callbacks, fmi2Boolean visible, fmi2Boolean logging)
{
    (void)type; (void)guid; (void)logging; /* checked by the front; the bridge logs everything */
    py_slave *s = calloc(1, sizeof *s);
    if (!s || !(s->name = strdup(name))) {
        free(s);
        return NULL;
    }
    s->callbacks = callbacks;
    ENTER;
    PyObject *items[5] = {PY.PyUnicode_DecodeFSDefault(resources), PY.PyUnicode_FromString(name),
                          PY.PyBool_FromLong(visible != fmi2False), PY.PyUnicode_FromString(FRONT_SLAVE_MODULE),
                          PY.PyUnicode_FromString(FRONT_MODEL_IDENTIFIER)};
    PyObject *slave = run(callbacks, name, "start", tuple(5, items));
    if (slave && slave != python_none) s->slave = slave;
    else if (slave) PY.Py_DecRef(slave);
    LEAVE;
    if (!s->slave) {
        free(s->name);
        free(s);
        return NULL;
    }
    return s;
}

static void free_instance(fmi2Component c)
{
    py_slave *s = c;
    ENTER;
    PY.Py_IncRef(s->slave);
    PyObject *items[1] = {s->slave};
    PyObject *r = run(s->callbacks, s->name, "free", tuple(1, items));
    if (r) PY.Py_DecRef(r);
    PY.Py_DecRef(s->slave);
    if (s->strings) PY.Py_DecRef(s->strings);
    LEAVE;
    free(s->name);
    free(s);
}

static fmi2Status reset(fmi2Component c)
{
    py_slave *s = c;
    ENTER;
    PY.Py_IncRef(s->slave);
    PyObject *items[1] = {s->slave};
    PyObject *fresh = run(s->callbacks, s->name, "reset", tuple(1, items));
    fmi2Status status = fmi2Fatal;
    if (fresh && fresh != python_none) {
        PY.Py_DecRef(s->slave);
        s->slave = fresh;
        status = fmi2OK;
    } else if (fresh) {
        PY.Py_DecRef(fresh);
    }
    LEAVE;
    return status;
}

/* A call with no result worth keeping; `args` stolen. */
static fmi2Status simple(fmi2Component c, const char *method, PyObject *args)
{
    py_slave *s = c;
    fmi2Status status;
    PyObject *r = call(s, method, args, &status);
    if (r) PY.Py_DecRef(r);
    return status;
}

static fmi2Status setup_experiment(fmi2Component c, fmi2Boolean has_tolerance, fmi2Real tolerance, fmi2Real start,
                                   fmi2Boolean has_stop, fmi2Real stop)
{
    ENTER;
    /* None for an undefined stop time or tolerance: the slave's own default applies */
    PyObject *items[3] = {PY.PyFloat_FromDouble(start), has_stop ? PY.PyFloat_FromDouble(stop) : none(),
                          has_tolerance ? PY.PyFloat_FromDouble(tolerance) : none()};
    fmi2Status status = simple(c, "setup_experiment", tuple(3, items));
    LEAVE;
    return status;
}

#define NO_ARGUMENT_CALL(F, METHOD) \
static fmi2Status F(fmi2Component c) \
{ \
    ENTER; \
    fmi2Status status = simple(c, METHOD, NULL); \
    LEAVE; \
    return status; \
}
NO_ARGUMENT_CALL(enter_initialization_mode, "enter_initialization_mode")
NO_ARGUMENT_CALL(exit_initialization_mode, "exit_initialization_mode")
NO_ARGUMENT_CALL(terminate, "terminate")

static fmi2Status do_step(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void)no_set_prior;
    py_slave *s = c;
    ENTER;
    fmi2Status status;
    PyObject *items[2] = {PY.PyFloat_FromDouble(t), PY.PyFloat_FromDouble(h)};
    PyObject *r = call(s, "do_step", tuple(2, items), &status);
    if (r) {
        int done = PY.PyObject_IsTrue(r);
        PY.Py_DecRef(r);
        if (done < 0) PY.PyErr_Clear();
        if (done <= 0) status = fmi2Discard;
    }
    LEAVE;
    return status;
}

/* -- values -------------------------------------------------------------------------------- */

enum { AS_REAL, AS_INTEGER, AS_BOOLEAN };

/* slave.get_<kind>(vrs) into `out` (double, fmi2Integer or fmi2Boolean, by `as`). */
static fmi2Status get_values(fmi2Component c, const char *method, const fmi2ValueReference vr[], size_t nvr,
                             void *out, int as)
{
    py_slave *s = c;
    ENTER;
    fmi2Status status;
    PyObject *items[1] = {references(vr, nvr)};
    PyObject *r = call(s, method, tuple(1, items), &status);
    if (r) {
        if (PY.PyList_Size(r) != (Py_ssize_t)nvr) {
            PY.PyErr_Clear();
            slave_log(s, fmi2Fatal, "the slave's %s returned no list of %d values", method, (int)nvr);
            status = fmi2Fatal;
        }
        for (size_t i = 0; status != fmi2Fatal && i < nvr; i++) {
            PyObject *v = PY.PyList_GetItem(r, (Py_ssize_t)i);
            if (as == AS_REAL) ((fmi2Real *)out)[i] = PY.PyFloat_AsDouble(v);
            else if (as == AS_INTEGER) ((fmi2Integer *)out)[i] = (fmi2Integer)PY.PyLong_AsLong(v);
            else ((fmi2Boolean *)out)[i] = PY.PyObject_IsTrue(v) > 0 ? fmi2True : fmi2False;
        }
        if (PY.PyErr_Occurred()) {
            PY.PyErr_Clear();
            slave_log(s, fmi2Fatal, "the slave's %s returned a value that is not of its type", method);
            status = fmi2Fatal;
        }
        PY.Py_DecRef(r);
    }
    LEAVE;
    return status;
}

static fmi2Status get_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return get_values(c, "get_real", vr, nvr, value, AS_REAL);
}

static fmi2Status get_integer(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values(c, "get_integer", vr, nvr, value, AS_INTEGER);
}

static fmi2Status get_boolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values(c, "get_boolean", vr, nvr, value, AS_BOOLEAN);
}

static fmi2Status get_string(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    py_slave *s = c;
    ENTER;
    fmi2Status status;
    PyObject *items[1] = {references(vr, nvr)};
    PyObject *r = call(s, "get_string", tuple(1, items), &status);
    if (r) {
        PyObject *kept = PY.PyList_New((Py_ssize_t)nvr); /* the texts live until the next call */
        for (size_t i = 0; kept && i < nvr && status != fmi2Fatal; i++) {
            PyObject *v = PY.PyList_GetItem(r, (Py_ssize_t)i);
            PyObject *bytes = v ? PY.PyUnicode_AsUTF8String(v) : NULL;
            if (!bytes) {
                PY.PyErr_Clear();
                slave_log(s, fmi2Fatal, "the slave's get_string returned a value that is not text");
                status = fmi2Fatal;
                break;
            }
            value[i] = PY.PyBytes_AsString(bytes);
            PY.PyList_SetItem(kept, (Py_ssize_t)i, bytes);
        }
        if (s->strings) PY.Py_DecRef(s->strings);
        s->strings = kept;
        PY.Py_DecRef(r);
    }
    LEAVE;
    return status;
}

/* slave.set_<kind>(vrs, values) from `in` (read as `as`, or strings). */
static fmi2Status set_values(fmi2Component c, const char *method, const fmi2ValueReference vr[], size_t nvr,
                             const void *in, int as, int strings)
{
    ENTER;
    PyObject *values = PY.PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; values && i < nvr; i++) {
        PyObject *v;
        if (strings) v = PY.PyUnicode_FromString(((const fmi2String *)in)[i]);
        else if (as == AS_REAL) v = PY.PyFloat_FromDouble(((const fmi2Real *)in)[i]);
        else if (as == AS_INTEGER) v = PY.PyLong_FromLong(((const fmi2Integer *)in)[i]);
        else v = PY.PyBool_FromLong(((const fmi2Boolean *)in)[i] != fmi2False);
        PY.PyList_SetItem(values, (Py_ssize_t)i, v);
    }
    PyObject *items[2] = {references(vr, nvr), values};
    fmi2Status status = simple(c, method, tuple(2, items));
    LEAVE;
    return status;
}

static fmi2Status set_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, "set_real", vr, nvr, value, AS_REAL, 0);
}

static fmi2Status set_integer(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values(c, "set_integer", vr, nvr, value, AS_INTEGER, 0);
}

static fmi2Status set_boolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, "set_boolean", vr, nvr, value, AS_BOOLEAN, 0);
}

static fmi2Status set_string(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return set_values(c, "set_string", vr, nvr, value, AS_REAL, 1);
}

/* -- FMU states (a state is the Python object the slave's _get_fmu_state returned) -------- */

static fmi2Status get_state(fmi2Component c, fmi2FMUstate *state)
{
    py_slave *s = c;
    ENTER;
    fmi2Status status;
    PyObject *r = call(s, "_get_fmu_state", NULL, &status);
    *state = r;
    LEAVE;
    return status;
}

static fmi2Status set_state(fmi2Component c, fmi2FMUstate state)
{
    ENTER;
    PY.Py_IncRef((PyObject *)state);
    PyObject *items[1] = {(PyObject *)state};
    fmi2Status status = simple(c, "_set_fmu_state", tuple(1, items));
    LEAVE;
    return status;
}

static fmi2Status free_state(fmi2Component c, fmi2FMUstate *state)
{
    (void)c;
    if (!*state) return fmi2OK;
    ENTER;
    PY.Py_DecRef((PyObject *)*state);
    LEAVE;
    *state = NULL;
    return fmi2OK;
}

static PyObject *state_bytes(py_slave *s, fmi2FMUstate state, fmi2Status *status)
{
    PY.Py_IncRef((PyObject *)state);
    PyObject *items[1] = {(PyObject *)state};
    PyObject *r = call(s, "_fmu_state_to_bytes", tuple(1, items), status);
    if (r && PY.PyBytes_Size(r) < 0) {
        PY.PyErr_Clear();
        PY.Py_DecRef(r);
        slave_log(s, fmi2Fatal, "the slave's _fmu_state_to_bytes returned no bytes");
        *status = fmi2Fatal;
        return NULL;
    }
    return r;
}

static fmi2Status state_size(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    ENTER;
    fmi2Status status;
    PyObject *r = state_bytes(c, state, &status);
    if (r) {
        *size = (size_t)PY.PyBytes_Size(r);
        PY.Py_DecRef(r);
    }
    LEAVE;
    return status;
}

static fmi2Status serialize(fmi2Component c, fmi2FMUstate state, fmi2Byte out[], size_t size)
{
    ENTER;
    fmi2Status status;
    PyObject *r = state_bytes(c, state, &status);
    if (r) {
        if ((size_t)PY.PyBytes_Size(r) == size) {
            memcpy(out, PY.PyBytes_AsString(r), size);
        } else { /* the front asked for the size just before */
            slave_log(c, fmi2Fatal, "the slave's serialized state changed its size between two calls");
            status = fmi2Fatal;
        }
        PY.Py_DecRef(r);
    }
    LEAVE;
    return status;
}

static fmi2Status deserialize(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *state)
{
    py_slave *s = c;
    ENTER;
    fmi2Status status;
    PyObject *items[1] = {PY.PyBytes_FromStringAndSize(in, (Py_ssize_t)size)};
    *state = call(s, "_fmu_state_from_bytes", tuple(1, items), &status);
    LEAVE;
    return status;
}

/* -- not FMI: the time a state's outputs hold, from the slave (the serialized header is checked against it) */

int bridge_state_time(fmi2Component c, fmi2FMUstate state, double *time)
{
    py_slave *s = c;
    ENTER;
    PY.Py_IncRef(s->slave);
    PY.Py_IncRef((PyObject *)state);
    PyObject *items[2] = {s->slave, (PyObject *)state};
    PyObject *r = run(s->callbacks, s->name, "state_time", tuple(2, items));
    int known = 0;
    if (r && r != python_none) {
        *time = PY.PyFloat_AsDouble(r);
        known = !PY.PyErr_Occurred();
        PY.PyErr_Clear();
    }
    if (r) PY.Py_DecRef(r);
    LEAVE;
    return known;
}

const bridge_functions python_slaves = {
    instantiate, free_instance, setup_experiment, enter_initialization_mode, exit_initialization_mode,
    terminate, reset, get_real, get_integer, get_boolean, get_string, set_real, set_integer, set_boolean,
    set_string, get_state, set_state, free_state, state_size, serialize, deserialize, do_step,
};

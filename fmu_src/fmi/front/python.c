/*
 * python.c - starting Python: the interpreter the host runs, or one found (python_find.c).
 *
 * In a Python host the running interpreter is used, whatever its version from 3.9 to 3.13.
 * Elsewhere the front loads the libpython of the Python it found into the global symbol scope,
 * starts it once per process with that Python's own executable as the program name and its
 * base prefix as the home (so that it finds its own standard library and, for a virtual
 * environment, its site-packages), without reading the environment's PYTHON* variables (one
 * naming another Python's home or modules would stop it), without signal handlers (the host's
 * signals stay the host's), and keeps it until the process ends (extension modules such as numpy
 * cannot be initialized twice in one process).  Either way the C API is bound by name
 * (python_api.h) and the bridge's Python half (bridge.py, compiled into this binary as
 * FRONT_BRIDGE_SOURCE) is run once per process, under a private name, and kept in the interpreter
 * (sys._bicycle_fmu_bridges): the host may unload this library and load it again, and nothing
 * of it is run or kept twice.  A front that found no Python stays loaded, with its verdict, so
 * that the host's next try does not search again.
 */
#include "front.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready;
static python_api api;
const python_api *python = &api;
PyObject *python_bridge; /* the bridge module's namespace */
PyObject *python_none;
char python_problem[PROBLEM_SIZE];
char python_description[2 * PATH_MAX + 64];
bridge_functions bridge;

/* Bind the C API from `handle`; 0 with python_problem set if `where` lacks a function. */
static int bind_api(void *handle, const char *where)
{
#define BIND(name, result, parameters) \
    *(void **)&api.name = dlsym(handle, #name); \
    if (!api.name) { \
        snprintf(python_problem, sizeof python_problem, "%s is not a CPython 3.%d to 3.%d: it has no %s", where, \
                 FRONT_PYTHON_MIN_MINOR, FRONT_PYTHON_MAX_MINOR, #name); \
        return 0; \
    }
    PYTHON_FUNCTIONS(BIND)
#undef BIND
    return 1;
}

/* The minor version of a CPython 3 version text ("3.12.1 (main, ...)"), or -1. */
static int minor_version(const char *version)
{
    int major = 0, minor = -1;
    if (sscanf(version, "%d.%d", &major, &minor) != 2 || major != 3) return -1;
    return minor;
}

/* The running interpreter (a Python host, or another FMU of this process started one). */
static int use_running(void)
{
    if (!bind_api(RTLD_DEFAULT, "the running interpreter")) return 0;
    const char *version = api.Py_GetVersion();
    int minor = minor_version(version);
    if (minor < FRONT_PYTHON_MIN_MINOR || minor > FRONT_PYTHON_MAX_MINOR) {
        size_t len = strcspn(version, " ");
        snprintf(python_problem, sizeof python_problem, "this FMU runs on CPython 3.%d to 3.%d, but the running "
                 "interpreter is Python %.*s", FRONT_PYTHON_MIN_MINOR, FRONT_PYTHON_MAX_MINOR, (int)len, version);
        return 0;
    }
    snprintf(python_description, sizeof python_description, "the running interpreter, Python %.*s",
             (int)strcspn(version, " "), version);
    return 1;
}

/* Load and start the Python `choice` (python_find.c found it). */
static int start_found(const python_choice *choice)
{
    void *handle = dlopen(choice->lib, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!handle) {
        snprintf(python_problem, sizeof python_problem, "cannot load %s (the libpython of %s): %s", choice->lib,
                 choice->exe, dlerror());
        return 0;
    }
    if (!bind_api(handle, choice->lib)) return 0;
    if (minor_version(api.Py_GetVersion()) != minor_version(choice->version)) {
        snprintf(python_problem, sizeof python_problem, "%s is Python %.8s, but %s is Python %s", choice->lib,
                 api.Py_GetVersion(), choice->exe, choice->version);
        return 0;
    }
    /* PyConfig is not in the stable ABI: the legacy flag, which Py_InitializeEx still reads in 3.9 to
       3.13, keeps the environment's PYTHONHOME, PYTHONPATH, PYTHONSTARTUP, ... out (python -E) */
    int *ignore_environment = NULL;
    *(void **)&ignore_environment = dlsym(handle, "Py_IgnoreEnvironmentFlag");
    if (!ignore_environment) {
        snprintf(python_problem, sizeof python_problem, "%s is not a CPython 3.%d to 3.%d: it has no "
                 "Py_IgnoreEnvironmentFlag", choice->lib, FRONT_PYTHON_MIN_MINOR, FRONT_PYTHON_MAX_MINOR);
        return 0;
    }
    *ignore_environment = 1;
    wchar_t *program = api.Py_DecodeLocale(choice->exe, NULL);
    wchar_t *home = choice->home[0] ? api.Py_DecodeLocale(choice->home, NULL) : NULL;
    if (!program || (choice->home[0] && !home)) {
        snprintf(python_problem, sizeof python_problem, "cannot decode the path %s", program ? choice->home :
                 choice->exe);
        return 0;
    }
    api.Py_SetProgramName(program); /* both kept: Python refers to them as long as it runs */
    if (home) api.Py_SetPythonHome(home);
    api.Py_InitializeEx(0);         /* no signal handlers */
    if (!api.Py_IsInitialized()) {
        snprintf(python_problem, sizeof python_problem, "starting Python %s (%s) failed", choice->version,
                 choice->exe);
        return 0;
    }
    api.PyEval_SaveThread(); /* release the GIL: each call takes it, from any thread */
    snprintf(python_description, sizeof python_description, "CPython %s, %s (%s)", choice->version, choice->exe,
             choice->lib);
    return 1;
}

/* sys._bicycle_fmu_bridges (made where missing): the bridges' namespaces, by model and text (new reference). */
static PyObject *bridges(void)
{
    PyObject *sys = api.PyImport_ImportModule("sys");
    PyObject *registry = sys ? api.PyObject_GetAttrString(sys, "_bicycle_fmu_bridges") : NULL;
    if (sys && !registry) {
        api.PyErr_Clear();
        registry = api.PyDict_New();
        if (registry && api.PyObject_SetAttrString(sys, "_bicycle_fmu_bridges", registry) != 0) {
            api.Py_DecRef(registry);
            registry = NULL;
        }
    }
    if (sys) api.Py_DecRef(sys);
    if (!registry) api.PyErr_Clear();
    return registry;
}

/* Run bridge.py, or take its namespace from an earlier load of this FMU's library: python_bridge (needs the GIL). */
static int start_bridge(void)
{
    static const char key[] = FRONT_MODEL_IDENTIFIER " " FRONT_BRIDGE_DIGEST;
    PyObject *registry = bridges();
    PyObject *known = registry ? api.PyDict_GetItemString(registry, key) : NULL; /* borrowed */
    if (known) {
        api.Py_IncRef(known);
        api.Py_DecRef(registry);
        python_bridge = known;
        python_none = api.PyDict_GetItemString(known, "NONE");
        return python_none != NULL;
    }
    PyObject *code = api.Py_CompileString(FRONT_BRIDGE_SOURCE, "<" FRONT_MODEL_IDENTIFIER " front: bridge.py>",
                                          PY_FILE_INPUT);
    PyObject *globals = code ? api.PyDict_New() : NULL;
    PyObject *result = NULL;
    if (globals && api.PyDict_SetItemString(globals, "__builtins__", api.PyEval_GetBuiltins()) == 0) {
        PyObject *name = api.PyUnicode_FromString("_" FRONT_MODEL_IDENTIFIER "_front_bridge");
        if (name) {
            api.PyDict_SetItemString(globals, "__name__", name);
            api.Py_DecRef(name);
            result = api.PyEval_EvalCode(code, globals, globals);
        }
    }
    if (code) api.Py_DecRef(code);
    if (!result) {
        PyObject *type = NULL, *value = NULL, *trace = NULL;
        api.PyErr_Fetch(&type, &value, &trace);
        PyObject *text = value ? api.PyObject_Str(value) : NULL;
        PyObject *bytes = text ? api.PyUnicode_AsUTF8String(text) : NULL;
        snprintf(python_problem, sizeof python_problem, "the front's bridge does not run in Python %.8s: %s",
                 api.Py_GetVersion(), bytes ? api.PyBytes_AsString(bytes) : "(no message)");
        api.PyErr_Clear();
        PyObject *objects[] = {bytes, text, type, value, trace, globals, registry};
        for (size_t i = 0; i < sizeof objects / sizeof objects[0]; i++) {
            if (objects[i]) api.Py_DecRef(objects[i]);
        }
        return 0;
    }
    api.Py_DecRef(result);
    if (registry) {
        if (api.PyDict_SetItemString(registry, key, globals) != 0) api.PyErr_Clear();
        api.Py_DecRef(registry);
    }
    python_bridge = globals; /* kept until the process ends */
    python_none = api.PyDict_GetItemString(globals, "NONE");
    return python_none != NULL;
}

/* Keep this library loaded whatever the host unloads (the verdict that no Python can run is kept). */
static void stay_loaded(void)
{
    Dl_info self;
    if (dladdr((void *)&python_lock, &self) && self.dli_fname)
        dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}

int ensure_python(void)
{
    pthread_mutex_lock(&python_lock);
    if (!python_ready && !python_problem[0]) {
        int (*initialized)(void) = NULL;
        *(void **)&initialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        int started;
        if (initialized && initialized()) {
            started = use_running();
        } else if (initialized) {
            Dl_info where;
            started = 0;
            snprintf(python_problem, sizeof python_problem, "a libpython (%s) is loaded in this process but not "
                     "started; the FMU cannot start a second one",
                     dladdr(*(void **)&initialized, &where) && where.dli_fname ? where.dli_fname : "?");
        } else {
            python_choice choice;
            started = find_python(&choice, python_problem, sizeof python_problem) && start_found(&choice);
        }
        if (started) {
            PyGILState_STATE gil = api.PyGILState_Ensure();
            python_ready = start_bridge();
            api.PyGILState_Release(gil);
            bridge = python_slaves;
        }
    }
    if (!python_ready && !python_problem[0]) snprintf(python_problem, sizeof python_problem, "Python could not be started");
    if (!python_ready) stay_loaded();
    int ready = python_ready;
    pthread_mutex_unlock(&python_lock);
    return ready;
}

/*
 * fmi2_front.c - the FMI 2.0 boundary of the project's Python-backed FMUs.
 *
 * This is the binary a host loads (binaries/linux64/<modelIdentifier>.so).
 * It is the same source for every FMU of the project; what differs (GUID,
 * model identifier, variable table, the Python that built the FMU) comes
 * from the generated header front_model.h, written by build_fmu.py from
 * the FMU's model description.
 *
 * What it does, before any Python runs:
 *   - finds a Python (see find_python), loads its libpython into the global
 *     symbol scope and initializes the interpreter once per process; the
 *     interpreter is kept until the process ends (extension modules such as
 *     numpy cannot be initialized twice in one process);
 *   - checks every instance and FMU-state pointer against the ones it issued;
 *   - enforces the FMI 2.0 co-simulation calling sequence (FMI 2.0.4,
 *     section 4.2.4) with one mask of allowed states per function;
 *   - checks value references, types, causality and variability of every
 *     get and set, and refuses non-finite Reals;
 *   - wraps serialized FMU states in a header with a format version, the
 *     GUID and a checksum;
 *   - reports every error to the logger callback, whatever loggingOn says.
 * Then it forwards the call to pythonfmu's binary (the "bridge",
 * binaries/linux64/<modelIdentifier>_pythonfmu.so), which runs the slave.
 *
 * The slave tells the front how a call went through the log: the status of
 * a call is the worst status among the messages the slave logged during it
 * (see fmu_src/fmi/slave), and it reports the time its outputs hold
 * after a refused step on the internal category FRONT_CHANNEL.
 *
 * A call refused with fmi2Error changes nothing: the instance stays in the
 * state it was in and can be used on.
 */
#include <Python.h> /* first, as Python asks; it also defines _GNU_SOURCE */

#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmi2Functions.h"

/* -- the model's table (generated) --------------------------------------------------------- */

enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
enum { C_PARAMETER, C_CALCULATED_PARAMETER, C_INPUT, C_OUTPUT, C_LOCAL, C_INDEPENDENT };
enum { V_CONSTANT, V_FIXED, V_TUNABLE, V_DISCRETE, V_CONTINUOUS };

typedef struct {
    fmi2ValueReference vr;
    const char *name;
    int type;
    int causality;
    int variability;
    int feedthrough; /* an output that depends directly on an input */
} front_variable;

#include "front_model.h"

#define N_VARIABLES (sizeof FRONT_VARIABLES / sizeof FRONT_VARIABLES[0])
#define N_CATEGORIES (sizeof FRONT_LOG_CATEGORIES / sizeof FRONT_LOG_CATEGORIES[0])
#define FRONT_CHANNEL "frontChannel"
#define MESSAGE_SIZE 2048

/* -- states of the FMI 2.0 co-simulation state machine ------------------------------------- */

enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_FATAL = 1 << 5
};

#define ANY_BUT_FATAL (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)
#define MASK_SetDebugLogging ANY_BUT_FATAL
#define MASK_SetupExperiment S_INSTANTIATED
#define MASK_EnterInitializationMode S_INSTANTIATED
#define MASK_ExitInitializationMode S_INITIALIZATION
#define MASK_Terminate (S_STEP_COMPLETE | S_STEP_FAILED)
#define MASK_Reset ANY_BUT_FATAL
#define MASK_Get (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)
#define MASK_Set (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
#define MASK_FMUstate ANY_BUT_FATAL
#define MASK_DoStep S_STEP_COMPLETE
#define MASK_Status (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)

static const char *state_name(int state)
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

/* -- the bridge: pythonfmu's binary -------------------------------------------------------- */

typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetStringTYPE *GetString;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetStringTYPE *SetString;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2DoStepTYPE *DoStep;
    void (*finalizePythonInterpreter)(void);
} bridge_functions;

/*
 * -- the mirror ------------------------------------------------------------------------------
 * Memory the front shares with its Python slave, one slot of double per value reference.
 * After every call that changes it (fmi2DoStep, fmi2ExitInitializationMode, ...), a slave that
 * is running publishes there what fmi2Get* would answer for its inputs and outputs and adds 1
 * to `generation`; until the next call that reaches the slave, the front answers fmi2Get* of
 * those variables from the mirror.  In Step Complete the front also keeps fmi2SetReal of inputs
 * there (`dirty`, `pending`), and the slave takes them at the start of fmi2DoStep; before any
 * other call reaches the slave they are passed on as one fmi2SetReal.  So one communication
 * step of a master is one call into Python (none with the native step below).  The front hands
 * the mirror's address to the slave as fmi2SetString of MIRROR_VR, a value reference no model
 * description has; a slave that does not answer by setting `consumes` gets every call forwarded.
 *
 * A slave whose step is native code may also offer the front that code (the native step): a C
 * function `int step(void *context, double t_end, const double *inputs, double *outputs)`, its
 * context (the complete state of the step, `context_bytes` long, constant data only by pointer),
 * the value references of its inputs with their bounds and those of its outputs.  fmi2DoStep
 * then calls it without entering Python when the inputs are within their bounds; it returns 0
 * for a completed step.  For anything else (a fall, a failure, inputs out of bounds) the front
 * restores the context it saved before the call and forwards fmi2DoStep, so the slave does the
 * same step itself and says what happened.  The front counts the native steps (`native_steps`):
 * the slave brings what it keeps in Python up to date from the context when it next runs.  The
 * slave sets or clears the offer after every call that reaches it.
 */
#define MIRROR_VR 0x7FFFFFFFu /* pythonfmu passes value references to Python as C int */
#define NATIVE_CONTEXT_MAX 16384u /* a larger context is never stepped natively */

typedef int native_step_function(void *context, double t_end, const double *inputs, double *outputs);

typedef struct {
    uint64_t generation; /* the slave adds 1 each time it has published */
    uint64_t slots;      /* FRONT_SLOTS */
    uint64_t consumes;   /* set by the slave: it takes pending inputs at fmi2DoStep */
    uint64_t pending;    /* inputs set since the slave last took them */
    /* the native step, set by the slave (0: none) */
    uint64_t step_function;  /* address of a native_step_function */
    uint64_t step_context;   /* its first argument */
    uint64_t context_bytes;  /* the size of the context */
    uint64_t n_inputs;       /* number of inputs, in the order of the function's `inputs` */
    uint64_t input_refs;     /* address of uint32 value references [n_inputs] */
    uint64_t input_min;      /* address of double [n_inputs]: lower bounds */
    uint64_t input_max;      /* address of double [n_inputs]: upper bounds */
    uint64_t n_outputs;      /* number of outputs, in the order of the function's `outputs` */
    uint64_t output_refs;    /* address of uint32 value references [n_outputs] */
    uint64_t native_steps;   /* steps the front made natively, counted by the front */
    uint64_t reserved[2];
    /* followed by double value[slots], then unsigned char dirty[slots] */
} mirror_header;

/* -- instances and FMU states -------------------------------------------------------------- */

typedef struct front_state front_state;

typedef struct component {
    struct component *next;
    fmi2Component inner;             /* the bridge's instance */
    fmi2CallbackFunctions host;      /* the host's callbacks */
    fmi2CallbackFunctions to_bridge; /* ours, given to the bridge; must outlive it */
    char *name;
    int state;
    int logging_on;
    unsigned categories; /* bit i: FRONT_LOG_CATEGORIES[i] enabled */
    fmi2Status call_status; /* worst status the slave logged during the current call */
    int abandoned;          /* the bridge returned fmi2Fatal: its instance must not be touched */
    int slave_time_reported;
    double slave_time;
    double time;
    double last_successful_time;
    int terminated;
    front_state *states;
    mirror_header *mirror; /* NULL: every call is forwarded */
    double *mirrored;      /* the mirror's values, by value reference */
    unsigned char *dirty;  /* inputs set but not yet taken by the slave */
    int mirror_valid;      /* the slave has published since the last call that reached it */
    int native_allowed;    /* the slave's native step may be used (BICYCLE_FMU_NATIVE_STEP != off) */
} component;

struct front_state {
    front_state *next;
    fmi2FMUstate inner;
    int state;
    int terminated;
    double time;
    double last_successful_time;
};

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static component *instances;
static bridge_functions bridge;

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

/* -- logging ------------------------------------------------------------------------------- */

static int category_index(const char *category)
{
    for (size_t i = 0; category && i < N_CATEGORIES; i++) {
        if (strcmp(category, FRONT_LOG_CATEGORIES[i]) == 0) return (int)i;
    }
    return -1;
}

static int wants_message(const component *c, fmi2Status status, const char *category)
{
    /* warnings and worse explain a status the host receives: always passed on */
    if (status != fmi2OK) return 1;
    if (!c->logging_on) return 0;
    int all = category_index("logAll");
    int i = category_index(category);
    return (all >= 0 && (c->categories & (1u << all))) || (i >= 0 && (c->categories & (1u << i)));
}

/* The FMI logger is printf-like: a literal '%' in a message is passed on as "%%". */
static void escape_percent(const char *in, char *out, size_t size)
{
    size_t j = 0;
    for (size_t i = 0; in[i] && j + 2 < size; i++) {
        if (in[i] == '%') out[j++] = '%';
        out[j++] = in[i];
    }
    out[j] = '\0';
}

static void host_log(const fmi2CallbackFunctions *host, const char *name, fmi2Status status,
                     const char *category, const char *message)
{
    char escaped[2 * MESSAGE_SIZE];
    escape_percent(message, escaped, sizeof escaped);
    host->logger(host->componentEnvironment, name, status, category, escaped);
}

static const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

__attribute__((format(printf, 3, 4)))
static void front_log(component *c, fmi2Status status, const char *format, ...)
{
    char message[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (wants_message(c, status, status_category(status))) {
        host_log(&c->host, c->name, status, status_category(status), message);
    }
}

/* The logger the bridge calls with the slave's messages. */
static void bridge_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                          fmi2String category, fmi2String message, ...)
{
    component *c = (component *)env;
    (void)name;
    if (!message) message = "";
    if (category && strcmp(category, FRONT_CHANNEL) == 0) {
        char *end = NULL;
        double t = strtod(message, &end);
        if (end != message && isfinite(t)) {
            c->slave_time = t;
            c->slave_time_reported = 1;
        }
        return;
    }
    if (status > c->call_status && status <= fmi2Fatal) c->call_status = status;
    if (wants_message(c, status, category)) host_log(&c->host, c->name, status, category, message);
}

/* -- finding and starting Python ----------------------------------------------------------- */

typedef void PyConfig_InitPythonConfig_f(PyConfig *);
typedef PyStatus PyConfig_SetBytesString_f(PyConfig *, wchar_t **, const char *);
typedef PyStatus Py_InitializeFromConfig_f(const PyConfig *);
typedef void PyConfig_Clear_f(PyConfig *);
typedef int PyStatus_Exception_f(PyStatus);
typedef int Py_IsInitialized_f(void);
typedef PyThreadState *PyEval_SaveThread_f(void);
typedef const char *Py_GetVersion_f(void);

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready;
static char python_problem[MESSAGE_SIZE];

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_dir(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static void parent(char *path)
{
    char *slash = strrchr(path, '/');
    if (slash && slash != path) *slash = '\0';
    else if (slash) slash[1] = '\0';
}

/* A venv's interpreter names its base installation in pyvenv.cfg ("home = <base>/bin"). */
static int venv_home(const char *exe, char *home, size_t size)
{
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", exe);
    parent(dir);
    for (int up = 0; up < 2; up++) {
        char cfg[PATH_MAX + 16];
        snprintf(cfg, sizeof cfg, "%s/pyvenv.cfg", dir);
        FILE *f = fopen(cfg, "r");
        if (f) {
            char line[PATH_MAX + 32];
            int found = 0;
            while (!found && fgets(line, sizeof line, f)) {
                char *p = line;
                while (*p == ' ') p++;
                if (strncmp(p, "home", 4) != 0) continue;
                p += 4;
                while (*p == ' ' || *p == '=') p++;
                p[strcspn(p, "\r\n")] = '\0';
                snprintf(home, size, "%s", p);
                found = 1;
            }
            fclose(f);
            return found;
        }
        parent(dir);
    }
    return 0;
}

/* The libpython of the interpreter `exe`, of this FMU's Python version; 0 if there is none. */
static int libpython_of(const char *exe, char *lib, size_t size, char *why, size_t why_size)
{
    char real[PATH_MAX];
    if (access(exe, X_OK) != 0 || !realpath(exe, real)) {
        snprintf(why, why_size, "not found");
        return 0;
    }
    if (strcmp(real, FRONT_BUILD_PYTHON_REAL) == 0 && is_file(FRONT_BUILD_LIBPYTHON)) {
        snprintf(lib, size, "%s", FRONT_BUILD_LIBPYTHON);
        return 1;
    }
    char prefixes[2][PATH_MAX];
    int n = 0;
    char home[PATH_MAX];
    if (venv_home(exe, home, sizeof home)) {
        snprintf(prefixes[n], PATH_MAX, "%s", home);
        parent(prefixes[n++]);
    }
    snprintf(prefixes[n], PATH_MAX, "%s", real);
    parent(prefixes[n]);
    parent(prefixes[n++]);
    static const char *const patterns[] = {
        "%s/lib/libpython" FRONT_PYTHON_VERSION ".so.1.0",
        "%s/lib/libpython" FRONT_PYTHON_VERSION ".so",
        "%s/lib/" FRONT_MULTIARCH "/libpython" FRONT_PYTHON_VERSION ".so.1.0",
    };
    for (int i = 0; i < n; i++) {
        for (size_t j = 0; j < sizeof patterns / sizeof patterns[0]; j++) {
            char candidate[2 * PATH_MAX];
            snprintf(candidate, sizeof candidate, patterns[j], prefixes[i]);
            if (is_file(candidate)) {
                snprintf(lib, size, "%s", candidate);
                return 1;
            }
        }
    }
    snprintf(why, why_size, "no libpython" FRONT_PYTHON_VERSION ".so under %s/lib", prefixes[n - 1]);
    return 0;
}

static int on_path(const char *program, char *out, size_t size)
{
    const char *path = getenv("PATH");
    while (path && *path) {
        size_t len = strcspn(path, ":");
        if (len > 0 && len < PATH_MAX) {
            snprintf(out, size, "%.*s/%s", (int)len, path, program);
            if (access(out, X_OK) == 0 && is_file(out)) return 1;
        }
        path += len;
        if (*path == ':') path++;
    }
    return 0;
}

static void append(char *buffer, size_t size, const char *format, ...)
    __attribute__((format(printf, 3, 4)));
static void append(char *buffer, size_t size, const char *format, ...)
{
    size_t used = strlen(buffer);
    if (used + 1 >= size) return;
    va_list args;
    va_start(args, format);
    vsnprintf(buffer + used, size - used, format, args);
    va_end(args);
}

/*
 * The rule: the interpreter already running in this process, if there is one;
 * else the first usable of
 *   1. $BICYCLE_FMU_PYTHON (when set, the only one tried),
 *   2. $VIRTUAL_ENV/bin/python,
 *   3. the Python that built the FMU,
 *   4. python<version>, then python3, on PATH;
 * usable: CPython FRONT_PYTHON_VERSION with its shared libpython.
 */
static int find_python(char *exe, size_t exe_size, char *lib, size_t lib_size, char *looked, size_t looked_size)
{
    char candidate[PATH_MAX + 32], why[PATH_MAX + 64];
    looked[0] = '\0';
    const char *chosen = getenv("BICYCLE_FMU_PYTHON");
    if (chosen && *chosen) {
        if (libpython_of(chosen, lib, lib_size, why, sizeof why)) {
            snprintf(exe, exe_size, "%s", chosen);
            return 1;
        }
        append(looked, looked_size, "BICYCLE_FMU_PYTHON=%s (%s)", chosen, why);
        return 0;
    }
    const char *venv = getenv("VIRTUAL_ENV");
    if (venv && *venv) {
        snprintf(candidate, sizeof candidate, "%s/bin/python", venv);
        if (libpython_of(candidate, lib, lib_size, why, sizeof why)) {
            snprintf(exe, exe_size, "%s", candidate);
            return 1;
        }
        append(looked, looked_size, "VIRTUAL_ENV: %s (%s); ", candidate, why);
    }
    if (libpython_of(FRONT_BUILD_PYTHON, lib, lib_size, why, sizeof why)) {
        snprintf(exe, exe_size, "%s", FRONT_BUILD_PYTHON);
        return 1;
    }
    append(looked, looked_size, "the Python that built the FMU: %s (%s); ", FRONT_BUILD_PYTHON, why);
    static const char *const programs[] = {"python" FRONT_PYTHON_VERSION, "python3"};
    for (size_t i = 0; i < 2; i++) {
        if (!on_path(programs[i], candidate, sizeof candidate)) {
            append(looked, looked_size, "%s on PATH (not found)%s", programs[i], i == 0 ? "; " : "");
            continue;
        }
        if (libpython_of(candidate, lib, lib_size, why, sizeof why)) {
            snprintf(exe, exe_size, "%s", candidate);
            return 1;
        }
        append(looked, looked_size, "%s (%s)%s", candidate, why, i == 0 ? "; " : "");
    }
    return 0;
}

static int version_matches(const char *version)
{
    size_t n = strlen(FRONT_PYTHON_VERSION);
    return strncmp(version, FRONT_PYTHON_VERSION, n) == 0 && (version[n] == '.' || version[n] == ' ');
}

/* Start the interpreter of `exe` from `lib` (already loaded) unless one runs. */
static int start_python(void *handle, const char *exe, const char *lib)
{
    Py_IsInitialized_f *is_initialized = (Py_IsInitialized_f *)dlsym(handle, "Py_IsInitialized");
    Py_GetVersion_f *get_version = (Py_GetVersion_f *)dlsym(handle, "Py_GetVersion");
    PyConfig_InitPythonConfig_f *init_config = (PyConfig_InitPythonConfig_f *)dlsym(handle, "PyConfig_InitPythonConfig");
    PyConfig_SetBytesString_f *set_string = (PyConfig_SetBytesString_f *)dlsym(handle, "PyConfig_SetBytesString");
    Py_InitializeFromConfig_f *initialize = (Py_InitializeFromConfig_f *)dlsym(handle, "Py_InitializeFromConfig");
    PyConfig_Clear_f *clear = (PyConfig_Clear_f *)dlsym(handle, "PyConfig_Clear");
    PyStatus_Exception_f *failed = (PyStatus_Exception_f *)dlsym(handle, "PyStatus_Exception");
    PyEval_SaveThread_f *save_thread = (PyEval_SaveThread_f *)dlsym(handle, "PyEval_SaveThread");
    if (!is_initialized || !get_version || !init_config || !set_string || !initialize || !clear || !failed ||
        !save_thread) {
        snprintf(python_problem, sizeof python_problem, "%s is not a CPython %s library", lib,
                 FRONT_PYTHON_VERSION);
        return 0;
    }
    if (!version_matches(get_version())) {
        snprintf(python_problem, sizeof python_problem, "this FMU needs CPython %s, but %s is Python %.20s",
                 FRONT_PYTHON_VERSION, lib, get_version());
        return 0;
    }
    if (is_initialized()) return 1;
    PyConfig config;
    init_config(&config);
    config.install_signal_handlers = 0; /* the host's signals stay the host's */
    config.parse_argv = 0;
    config.configure_c_stdio = 0;
    PyStatus status = set_string(&config, &config.program_name, exe);
    if (!failed(status)) status = set_string(&config, &config.executable, exe);
    if (!failed(status)) status = initialize(&config);
    clear(&config);
    if (failed(status)) {
        snprintf(python_problem, sizeof python_problem, "starting Python %s failed: %s", exe,
                 status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    save_thread(); /* release the GIL: the bridge takes it for each call, from any thread */
    return 1;
}

static int load_bridge(const char *path)
{
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        snprintf(python_problem, sizeof python_problem, "cannot load %s: %s", path, dlerror());
        return 0;
    }
#define BIND(F) bridge.F = (fmi2##F##TYPE *)dlsym(h, "fmi2" #F); if (!bridge.F) goto missing
    BIND(Instantiate); BIND(FreeInstance); BIND(SetupExperiment); BIND(EnterInitializationMode);
    BIND(ExitInitializationMode); BIND(Terminate); BIND(Reset); BIND(GetReal); BIND(GetInteger);
    BIND(GetBoolean); BIND(GetString); BIND(SetReal); BIND(SetInteger); BIND(SetBoolean);
    BIND(SetString); BIND(GetFMUstate); BIND(SetFMUstate); BIND(FreeFMUstate);
    BIND(SerializedFMUstateSize); BIND(SerializeFMUstate); BIND(DeSerializeFMUstate); BIND(DoStep);
#undef BIND
    /* pythonfmu 0.7.0 releases its interpreter holder twice when the library is finalized (at
       process exit); released here after each instantiation, it is empty by then */
    *(void **)&bridge.finalizePythonInterpreter = dlsym(h, "finalizePythonInterpreter");
    if (!bridge.finalizePythonInterpreter) goto missing;
    return 1;
missing:
    snprintf(python_problem, sizeof python_problem, "%s lacks an FMI 2.0 function", path);
    return 0;
}

/* Python running, the bridge loaded; 0 with python_problem set if not possible. */
static int ensure_python(void)
{
    pthread_mutex_lock(&python_lock);
    if (!python_ready && !python_problem[0]) {
        char exe[PATH_MAX + 32], lib[PATH_MAX + 32], looked[3 * MESSAGE_SIZE / 4];
        void *handle = NULL;
        int found = 0;
        Py_IsInitialized_f *running = (Py_IsInitialized_f *)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        if (running && running()) {
            handle = RTLD_DEFAULT; /* a Python host, or an FMU loaded before (RTLD_DEFAULT is NULL) */
            found = 1;
            snprintf(exe, sizeof exe, "the running interpreter");
            snprintf(lib, sizeof lib, "the running interpreter");
        } else if (find_python(exe, sizeof exe, lib, sizeof lib, looked, sizeof looked)) {
            handle = dlopen(lib, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
            found = handle != NULL;
            if (!found) snprintf(python_problem, sizeof python_problem, "cannot load %s: %s", lib, dlerror());
        } else {
            snprintf(python_problem, sizeof python_problem,
                     "no usable Python (CPython %s with its shared libpython) was found; looked at: %s",
                     FRONT_PYTHON_VERSION, looked);
        }
        if (found && start_python(handle, exe, lib)) {
            Dl_info self;
            char path[PATH_MAX + 64];
            if (dladdr((void *)&fmi2Instantiate, &self) && self.dli_fname) {
                snprintf(path, sizeof path, "%s", self.dli_fname);
                parent(path);
                append(path, sizeof path, "/%s_pythonfmu.so", FRONT_MODEL_IDENTIFIER);
                python_ready = load_bridge(path);
            } else {
                snprintf(python_problem, sizeof python_problem, "cannot locate the FMU's binary folder");
            }
        }
    }
    if (!python_ready && !python_problem[0]) snprintf(python_problem, sizeof python_problem, "Python could not be started");
    int ready = python_ready;
    pthread_mutex_unlock(&python_lock);
    return ready;
}

/* -- helpers for the calls ----------------------------------------------------------------- */

static fmi2Status worst(fmi2Status a, fmi2Status b) { return a > b ? a : b; }

/* Look up the instance and check the state; the caller returns fmi2Error on NULL. */
static component *begin(fmi2Component cv, int mask, const char *function)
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
static fmi2Status finish(component *c, fmi2Status bridge_status)
{
    fmi2Status s = worst(bridge_status, c->call_status);
    if (bridge_status == fmi2Fatal) c->abandoned = 1;
    if (s == fmi2Fatal) c->state = S_FATAL;
    return s;
}

#define BEGIN(F, MASK) component *c = begin(cv, (MASK), "fmi2" #F); if (!c) return fmi2Error
#define NOT_NULL(p) do { if (!(p)) { front_log(c, fmi2Error, "%s: argument %s must not be NULL", \
    __func__, #p); return fmi2Error; } } while (0)

static const front_variable *variable(fmi2ValueReference vr)
{
    if (vr >= FRONT_SLOTS || FRONT_INDEX_OF_VR[vr] < 0) return NULL;
    return &FRONT_VARIABLES[FRONT_INDEX_OF_VR[vr]];
}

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

static void attach_mirror(component *c)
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
static void reattach_mirror(component *c)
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

static uint64_t generation(const component *c) { return c->mirror ? c->mirror->generation : 0u; }

/* Pass the inputs the front holds on to the slave (one fmi2SetReal). */
static void flush_inputs(component *c)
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
static fmi2Status forwarded(component *c, uint64_t before, fmi2Status bridge_status)
{
    c->mirror_valid = generation(c) != before;
    return finish(c, bridge_status);
}

#define FORWARD(S, CALL) do { flush_inputs(c); uint64_t g_ = generation(c); fmi2Status b_ = (CALL); \
    (S) = forwarded(c, g_, b_); } while (0)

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

/* The shortest text that reads back as `v` (like Python's repr), in `buf` of REAL_TEXT bytes. */
#define REAL_TEXT 32
static const char *real_text(double v, char *buf)
{
    for (int digits = 1; digits <= 17; digits++) {
        snprintf(buf, REAL_TEXT, "%.*g", digits, v);
        if (!isfinite(v) || strtod(buf, NULL) == v) break;
    }
    return buf;
}

/* -- FMI functions ------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

static int resource_path(const char *uri, char *path, size_t size)
{
    const char *p;
    if (strncmp(uri, "file://localhost/", 17) == 0) p = uri + 16;
    else if (strncmp(uri, "file:///", 8) == 0) p = uri + 7;
    else if (strncmp(uri, "file:/", 6) == 0) p = uri + 5;
    else return 0;
    size_t j = 0;
    for (size_t i = 0; p[i]; i++) {
        if (j + 1 >= size) return 0;
        char ch = p[i];
        if (ch == '%') {
            char hex[3] = {p[i + 1], p[i + 1] ? p[i + 2] : '\0', '\0'};
            char *end;
            long code = strtol(hex, &end, 16);
            if (end != hex + 2 || code == 0) return 0;
            ch = (char)code;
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
    reason[0] = '\0';
    if (!instanceName) {
        snprintf(reason, sizeof reason, "instanceName must not be NULL");
    } else if (fmuType != fmi2CoSimulation) {
        snprintf(reason, sizeof reason, "fmuType = %d: %s is a co-simulation FMU only (fmi2CoSimulation = %d)",
                 (int)fmuType, FRONT_MODEL_IDENTIFIER, (int)fmi2CoSimulation);
    } else if (!fmuGUID || strcmp(fmuGUID, FRONT_GUID) != 0) {
        snprintf(reason, sizeof reason, "fmuGUID = \"%.100s\" is not this FMU's GUID \"%s\"",
                 fmuGUID ? fmuGUID : "(NULL)", FRONT_GUID);
    } else if (!fmuResourceLocation || !resource_path(fmuResourceLocation, path, sizeof path)) {
        snprintf(reason, sizeof reason, "fmuResourceLocation = \"%.1000s\" is not a file: URI",
                 fmuResourceLocation ? fmuResourceLocation : "(NULL)");
    } else if (snprintf(marker, sizeof marker, "%s/slavemodule.txt", path), !is_dir(path) || !is_file(marker)) {
        snprintf(reason, sizeof reason, "fmuResourceLocation = \"%.1000s\": %.1000s is not this FMU's "
                 "resources folder (no slavemodule.txt)", fmuResourceLocation, path);
    } else if (!ensure_python()) {
        snprintf(reason, sizeof reason, "%s", python_problem);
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
    /* the bridge logs everything; the front decides what reaches the host */
    c->inner = bridge.Instantiate(name, fmuType, fmuGUID, path, &c->to_bridge, visible, fmi2True);
    bridge.finalizePythonInterpreter(); /* see load_bridge; the interpreter is the front's, not touched */
    if (!c->inner) {
        front_log(c, fmi2Error, "fmi2Instantiate: the Python slave could not be created (see above)");
        free(c->name);
        free(c);
        return NULL;
    }
    attach_mirror(c);
    pthread_mutex_lock(&registry_lock);
    c->next = instances;
    instances = c;
    pthread_mutex_unlock(&registry_lock);
    return c;
}

void fmi2FreeInstance(fmi2Component cv)
{
    pthread_mutex_lock(&registry_lock);
    component **link = &instances;
    while (*link && (fmi2Component)*link != cv) link = &(*link)->next;
    component *c = *link;
    if (c) *link = c->next;
    pthread_mutex_unlock(&registry_lock);
    if (!c) return; /* NULL, freed or never issued: nothing to do */
    while (c->states) {
        front_state *s = c->states;
        c->states = s->next;
        if (!c->abandoned) bridge.FreeFMUstate(c->inner, &s->inner);
        free(s);
    }
    if (!c->abandoned) bridge.FreeInstance(c->inner); /* pythonfmu's binary has released it already */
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
        if (inner && !c->abandoned) bridge.FreeFMUstate(c->inner, &inner);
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
 * Serialized state: header | payload (the bridge's bytes) | checksum.
 * Numbers are native-endian: a state is restored on the platform that saved it.
 */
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
    uint32_t reserved;
    uint64_t payload_size;
} state_header;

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
    if (st <= fmi2Warning) *size = sizeof(state_header) + n + sizeof(uint64_t);
    return st;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component cv, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    BEGIN(SerializeFMUstate, MASK_FMUstate);
    NOT_NULL(serializedState);
    front_state *s = find_state(c, FMUstate);
    if (!s) return unknown_state(c, "fmi2SerializeFMUstate", FMUstate);
    size_t n;
    fmi2Status st = payload_size(c, s, &n);
    if (st > fmi2Warning) return st;
    if (size != sizeof(state_header) + n + sizeof(uint64_t)) {
        front_log(c, fmi2Error, "fmi2SerializeFMUstate: size = %zu, but the state needs %zu bytes "
                  "(fmi2SerializedFMUstateSize)", size, sizeof(state_header) + n + sizeof(uint64_t));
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
    h.payload_size = n;
    unsigned char *out = (unsigned char *)serializedState;
    memcpy(out, &h, sizeof h);
    st = worst(st, finish(c, bridge.SerializeFMUstate(c->inner, s->inner, (fmi2Byte *)out + sizeof h, n)));
    if (st > fmi2Warning) return st;
    uint64_t sum = fnv1a(out, sizeof h + n, FNV_OFFSET);
    memcpy(out + sizeof h + n, &sum, sizeof sum);
    return st;
}

static const char *check_serialized(const unsigned char *in, size_t size, state_header *h)
{
    if (size < sizeof *h + sizeof(uint64_t)) return "too short to be a serialized state of this FMU";
    memcpy(h, in, sizeof *h);
    if (memcmp(h->magic, STATE_MAGIC, sizeof h->magic) != 0) return "not a serialized state of this FMU";
    if (h->format != STATE_FORMAT) return "a state of another format version";
    if (memchr(h->guid, '\0', sizeof h->guid) == NULL || strcmp(h->guid, FRONT_GUID) != 0) {
        return "a state of another FMU (its GUID differs)";
    }
    if (h->payload_size != size - sizeof *h - sizeof(uint64_t)) return "its length does not match its header";
    uint64_t sum;
    memcpy(&sum, in + size - sizeof sum, sizeof sum);
    if (sum != fnv1a(in, size - sizeof sum, FNV_OFFSET)) return "its checksum does not match (corrupted)";
    if (!(h->state & ANY_BUT_FATAL) || (h->state & (h->state - 1u))) return "its FMI state is not valid";
    if (!isfinite(h->time) || !isfinite(h->last_successful_time)) return "its time is not finite";
    return NULL;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component cv, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN(DeSerializeFMUstate, MASK_FMUstate);
    NOT_NULL(serializedState);
    NOT_NULL(FMUstate);
    state_header h;
    const char *problem = check_serialized((const unsigned char *)serializedState, size, &h);
    if (problem) {
        front_log(c, fmi2Error, "fmi2DeSerializeFMUstate: refused %zu bytes: %s", size, problem);
        return fmi2Error;
    }
    int created;
    front_state *s = state_slot(c, "fmi2DeSerializeFMUstate", FMUstate, &created);
    if (!s) return fmi2Error;
    fmi2FMUstate inner = NULL;
    fmi2Status st = finish(c, bridge.DeSerializeFMUstate(c->inner, serializedState + sizeof h,
                                                         (size_t)h.payload_size, &inner));
    if (st > fmi2Warning || !inner) {
        if (inner && !c->abandoned) bridge.FreeFMUstate(c->inner, &inner);
        if (created) free(s);
        return st > fmi2Warning ? st : fmi2Error;
    }
    if (s->inner) bridge.FreeFMUstate(c->inner, &s->inner);
    s->inner = inner;
    s->state = (int)h.state;
    s->terminated = h.terminated != 0;
    s->time = h.time;
    s->last_successful_time = h.last_successful_time;
    if (created) keep_state(c, s, FMUstate);
    return st;
}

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

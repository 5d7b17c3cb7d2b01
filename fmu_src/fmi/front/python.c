/*
 * python.c - finding and starting a Python (see find_python) and loading the bridge,
 * pythonfmu's binary, whose functions the front forwards its calls to.
 */
#include "front.h"

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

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
char python_problem[MESSAGE_SIZE];
bridge_functions bridge;

int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int is_dir(const char *path)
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

void append(char *buffer, size_t size, const char *format, ...)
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
int ensure_python(void)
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

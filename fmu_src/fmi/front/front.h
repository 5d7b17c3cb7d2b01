/*
 * front.h - the FMI 2.0 boundary of the project's Python-backed FMUs (the "front"): what its
 * files share.
 *
 * The front is the binary a host loads (binaries/linux64/<modelIdentifier>.so).
 * It is built from the same sources for every FMU of the project; what differs
 * (GUID, model identifier, variable table, the Python that built the FMU) comes
 * from the generated front_model.h and front_model.c, written by
 * fmu_src/fmi/builder/front.py from the FMU's model description.
 *
 * What it does, before any Python runs:
 *   - finds a Python (see find_python), loads its libpython into the global
 *     symbol scope and initializes the interpreter once per process; the
 *     interpreter is kept until the process ends (extension modules such as
 *     numpy cannot be initialized twice in one process) (python.c);
 *   - checks every instance and FMU-state pointer against the ones it issued
 *     (calling_sequence.c, states.c);
 *   - enforces the FMI 2.0 co-simulation calling sequence (FMI 2.0.4,
 *     section 4.2.4) with one mask of allowed states per function
 *     (calling_sequence.c);
 *   - checks value references, types, causality and variability of every
 *     get and set, and refuses non-finite Reals (values.c);
 *   - wraps serialized FMU states in a header with a format version, the
 *     GUID and a checksum (states.c);
 *   - reports every error to the logger callback, whatever loggingOn says
 *     (log.c).
 * Then it forwards the call to pythonfmu's binary (the "bridge",
 * binaries/linux64/<modelIdentifier>_pythonfmu.so), which runs the slave;
 * fmi2DoStep may instead make the slave's native step (step.c).
 *
 * The slave tells the front how a call went through the log: the status of
 * a call is the worst status among the messages the slave logged during it
 * (see fmu_src/fmi/slave), and it reports the time its outputs hold
 * after a refused step on the internal category FRONT_CHANNEL.
 *
 * A call refused with fmi2Error changes nothing: the instance stays in the
 * state it was in and can be used on.
 *
 * Every file includes this header first.  What is declared here and is not an FMI function is
 * internal to the binary (FRONT_HIDDEN); the FMI functions are exported by fmi2Functions.h.
 */
#ifndef FRONT_H
#define FRONT_H

#ifndef _GNU_SOURCE
#define _GNU_SOURCE /* dladdr, RTLD_DEFAULT */
#endif

#include <limits.h>
#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"
#include "python_api.h"

/* not exported from the binary (the build also sets -fvisibility=hidden) */
#define FRONT_HIDDEN __attribute__((visibility("hidden")))

/* -- the model's table (generated: front_model.h, front_model.c) --------------------------- */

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
#define PROBLEM_SIZE 16384 /* why no Python can run: every candidate with its reason, never cut */

/* the CPython versions the front starts and the FMUs are tested with: 3.9 to 3.13 */
#define FRONT_PYTHON_MIN_MINOR 9
#define FRONT_PYTHON_MAX_MINOR 13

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

FRONT_HIDDEN const char *state_name(int state);

/* -- the bridge: the calls into the Python slave (bridge.c) ------------------------------- */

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

/* -- shared state -------------------------------------------------------------------------- */

FRONT_HIDDEN extern bridge_functions bridge; /* set by ensure_python (python.c): python_slaves */
FRONT_HIDDEN extern char python_problem[PROBLEM_SIZE]; /* why Python cannot run here ("" if it can) */
FRONT_HIDDEN extern char python_description[2 * PATH_MAX + 64]; /* which Python runs the slaves */
FRONT_HIDDEN extern const python_api *python; /* the C API, bound by ensure_python */
FRONT_HIDDEN extern PyObject *python_bridge; /* the namespace of bridge.py, run by ensure_python */
FRONT_HIDDEN extern PyObject *python_none;

/* -- calling_sequence.c -------------------------------------------------------------------- */

FRONT_HIDDEN fmi2Status worst(fmi2Status a, fmi2Status b);
FRONT_HIDDEN component *begin(fmi2Component cv, int mask, const char *function);
FRONT_HIDDEN fmi2Status finish(component *c, fmi2Status bridge_status);

#define BEGIN(F, MASK) component *c = begin(cv, (MASK), "fmi2" #F); if (!c) return fmi2Error
#define NOT_NULL(p) do { if (!(p)) { front_log(c, fmi2Error, "%s: argument %s must not be NULL", \
    __func__, #p); return fmi2Error; } } while (0)

/* -- log.c --------------------------------------------------------------------------------- */

FRONT_HIDDEN int category_index(const char *category);
FRONT_HIDDEN void host_log(const fmi2CallbackFunctions *host, const char *name, fmi2Status status,
                           const char *category, const char *message);
__attribute__((format(printf, 3, 4)))
FRONT_HIDDEN void front_log(component *c, fmi2Status status, const char *format, ...);
FRONT_HIDDEN void bridge_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                                fmi2String category, fmi2String message, ...);

/* -- python.c, python_find.c, bridge.c ----------------------------------------------------- */

typedef struct {
    char exe[PATH_MAX];  /* the interpreter (its sys.executable: a virtual environment's own) */
    char lib[PATH_MAX];  /* its shared libpython */
    char version[32];    /* e.g. 3.12.1 */
} python_choice;

FRONT_HIDDEN int find_python(python_choice *choice, char *problem, size_t size);
FRONT_HIDDEN extern const bridge_functions python_slaves;
/* the time the outputs of a slave's state hold, as the slave says; 0 where it cannot say */
FRONT_HIDDEN int bridge_state_time(fmi2Component inner, fmi2FMUstate state, double *time);
FRONT_HIDDEN int is_file(const char *path);
FRONT_HIDDEN int is_dir(const char *path);
FRONT_HIDDEN void append(char *buffer, size_t size, const char *format, ...)
    __attribute__((format(printf, 3, 4)));
FRONT_HIDDEN int ensure_python(void);

/* -- values.c ------------------------------------------------------------------------------ */

/* here, to be inlined: the native step (step.c) looks up its inputs and outputs on every step */
static inline const front_variable *variable(fmi2ValueReference vr)
{
    if (vr >= FRONT_SLOTS || FRONT_INDEX_OF_VR[vr] < 0) return NULL;
    return &FRONT_VARIABLES[FRONT_INDEX_OF_VR[vr]];
}

FRONT_HIDDEN void attach_mirror(component *c);
FRONT_HIDDEN void reattach_mirror(component *c);
FRONT_HIDDEN uint64_t generation(const component *c);
FRONT_HIDDEN void flush_inputs(component *c);
FRONT_HIDDEN fmi2Status forwarded(component *c, uint64_t before, fmi2Status bridge_status);

#define FORWARD(S, CALL) do { flush_inputs(c); uint64_t g_ = generation(c); fmi2Status b_ = (CALL); \
    (S) = forwarded(c, g_, b_); } while (0)

/* The shortest text that reads back as `v` (like Python's repr), in `buf` of REAL_TEXT bytes. */
#define REAL_TEXT 32
FRONT_HIDDEN const char *real_text(double v, char *buf);

#endif

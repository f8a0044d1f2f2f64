/* The version-independent half of a blocks FMU: one instance's data, its state machine,
   variable access and stepping. Included once by fmi2.c or fmi3.c (one translation unit, no
   globals: every value lives in the instance, so instances are independent).

   config.h (generated per FMU) defines MODEL_IDENTIFIER, INSTANTIATION_TOKEN, the value slots
   (N_FLOAT, N_INT, SLOT_*), their start values and limits, and the variable table VARS[].
   model.c (per model) defines ModelState (plain data, no pointers) and
       model_start(ModelState*, double f[], const int n[], char *why, size_t len) -> 0 | nonzero
       model_outputs(ModelState*, double f[])          outputs from the state (and inputs)
       model_step(ModelState*, double f[], const int n[], double h, double *reached,
                  char *why, size_t len) -> STEP_DONE | STEP_PARTIAL (only *reached s done, the
                  state is the last good one: Discard) | STEP_REFUSED (h unusable: Error) |
                  STEP_TERMINATED (the model ends the simulation after *reached s, why says
                  why: FMI 3 terminateSimulation, FMI 2 Discard with fmi2Terminated)
   (model_outputs and model_step: where config.h says HAS_CO_SIMULATION; a model with
   HAS_MODEL_EXCHANGE also defines the functions fmu_me.h lists.) */
#ifndef BLOCKS_FMU_CORE_H
#define BLOCKS_FMU_CORE_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { S_OK = 0, S_WARNING = 1, S_DISCARD = 2, S_ERROR = 3, S_FATAL = 4 };

/* KIND_STATE_OUTPUT: an output with a start value (initial="exact"), set before initialisation ends */
/* KIND_LOCAL: a calculated local (a state derivative, an event indicator): read, never set */
enum { KIND_PARAMETER = 1, KIND_INPUT = 2, KIND_OUTPUT = 3, KIND_TIME = 4, KIND_STATE_OUTPUT = 5,
       KIND_LOCAL = 6 };
enum { TYPE_FLOAT64 = 1, TYPE_INT32 = 2 };
enum { STEP_DONE = 0, STEP_PARTIAL = 1, STEP_REFUSED = 2, STEP_TERMINATED = 3 };

/* one variable as the importer addresses it: FMI 2 has one per scalar, FMI 3 one per array */
typedef struct {
    unsigned int vr;
    int type;
    int slot;   /* first element in f[] (TYPE_FLOAT64) or n[] (TYPE_INT32) */
    int size;
    int kind;
    const char *name;
} VarInfo;

/* the machine's states (bit flags, so a call names the set of states it is allowed in) */
enum {
    M_INSTANTIATED = 1 << 0,
    M_INITIALIZATION = 1 << 1,
    M_STEP = 1 << 2,          /* FMI 2 stepComplete, FMI 3 Step Mode */
    M_STEP_DISCARDED = 1 << 3, /* doStep returned Discard: state at the last good substep */
    M_TERMINATED = 1 << 4,
    M_ERROR = 1 << 5,
    M_EVENT = 1 << 6,         /* model exchange: Event Mode */
    M_CONTINUOUS = 1 << 7     /* model exchange: Continuous-Time Mode */
};
#define M_ANY (M_INSTANTIATED | M_INITIALIZATION | M_STEP | M_STEP_DISCARDED | M_TERMINATED | \
               M_ERROR | M_EVENT | M_CONTINUOUS)

/* log categories, in the order of <LogCategories> in modelDescription.xml */
enum { LOG_EVENTS = 1 << 0, LOG_WARNING = 1 << 1, LOG_DISCARD = 1 << 2, LOG_ERROR = 1 << 3,
       LOG_FATAL = 1 << 4 };
#define LOG_ALL (LOG_EVENTS | LOG_WARNING | LOG_DISCARD | LOG_ERROR | LOG_FATAL)
static const char *const LOG_CATEGORY_NAMES[] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"};
#define N_LOG_CATEGORIES 5

#include "config.h"

/* What a model-exchange model's event update reports (FMI 2 fmi2EventInfo, FMI 3
   fmi3UpdateDiscreteStates); the wrapper clears it before each call. */
typedef struct {
    int discrete_states_need_update; /* call the update again before leaving Event Mode */
    int terminate;                   /* the model ends the simulation (why says why) */
    int values_changed;              /* the continuous states changed: the importer re-reads them */
    int next_time_defined;           /* a time event is due at next_time s */
    double next_time;
} EventUpdate;

#include "model.c"

#define N_FLOAT_ALLOC (N_FLOAT > 0 ? N_FLOAT : 1)
#define N_INT_ALLOC (N_INT > 0 ? N_INT : 1)
#define N_VARS ((int)(sizeof(VARS) / sizeof(VARS[0])))

/* Everything a saved FMU state holds: plain bytes, no pointers, so it serialises as is. */
typedef struct {
    double time;
    double last_successful_time;
    int machine;
    int model_terminated; /* the model ended the simulation (STEP_TERMINATED, or an event update) */
    int n[N_INT_ALLOC];
    double f[N_FLOAT_ALLOC];
    ModelState model;
} Snapshot;

typedef struct Core Core;
typedef void (*LogSink)(Core *core, int status, const char *category, const char *message);

struct Core {
    Snapshot s;
    char name[128];
    int logging_on;
    unsigned int categories;
    LogSink sink;
    double start_time;
    int model_exchange; /* instantiated for model exchange (else co-simulation) */
};

#define SERIAL_MAGIC 0x424c4b53u /* "BLKS" */
typedef struct {
    unsigned int magic;
    unsigned int size;
    char token[48];
} SerialHeader;

static const char *machine_name(int machine) {
    switch (machine) {
    case M_INSTANTIATED: return "Instantiated";
    case M_INITIALIZATION: return "Initialization Mode";
    case M_STEP: return "Step Mode";
    case M_STEP_DISCARDED: return "Step Discarded";
    case M_TERMINATED: return "Terminated";
    case M_ERROR: return "Error";
    case M_EVENT: return "Event Mode";
    case M_CONTINUOUS: return "Continuous-Time Mode";
    default: return "unknown";
    }
}

static unsigned int category_of(int status) {
    switch (status) {
    case S_WARNING: return LOG_WARNING;
    case S_DISCARD: return LOG_DISCARD;
    case S_ERROR: return LOG_ERROR;
    case S_FATAL: return LOG_FATAL;
    default: return LOG_EVENTS;
    }
}

/* Errors are always reported (the importer needs to know why); the rest only when enabled. */
static void core_log(Core *c, int status, const char *fmt, ...) {
    char message[512];
    unsigned int category = category_of(status);
    int i = 0;
    va_list args;
    if (c->sink == NULL) return;
    if (status < S_ERROR && !(c->logging_on && (c->categories & category))) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    while ((1u << i) != category) i++;
    c->sink(c, status, LOG_CATEGORY_NAMES[i], message);
}

/* An illegal call: log why, and the instance is in the Error state (FMI 2 §2.1.3, FMI 3 §2.3). */
static int core_fail(Core *c, const char *fmt, ...) {
    char message[480];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    c->s.machine = M_ERROR;
    core_log(c, S_ERROR, "%s", message);
    return S_ERROR;
}

static int core_allowed(Core *c, const char *function, int states) {
    if (c->s.machine & states) return 1;
    core_fail(c, "%s is not allowed in state %s", function, machine_name(c->s.machine));
    return 0;
}

static void core_defaults(Core *c) {
    int i;
    memset(&c->s, 0, sizeof c->s);
    for (i = 0; i < N_FLOAT; i++) c->s.f[i] = FLOAT_START[i];
    for (i = 0; i < N_INT; i++) c->s.n[i] = INT_START[i];
    c->s.machine = M_INSTANTIATED;
    c->start_time = 0.0;
}

static void core_init(Core *c, const char *name, int logging_on, LogSink sink) {
    memset(c, 0, sizeof *c);
    strncpy(c->name, name ? name : "", sizeof c->name - 1);
    c->logging_on = logging_on;
    c->categories = logging_on ? LOG_ALL : 0;
    c->sink = sink;
    core_defaults(c);
}

static int core_set_debug_logging(Core *c, int on, size_t n, const char *const categories[]) {
    size_t k;
    int i;
    unsigned int mask = 0;
    if (n == 0) mask = LOG_ALL;
    for (k = 0; k < n; k++) {
        for (i = 0; i < N_LOG_CATEGORIES; i++)
            if (categories[k] && strcmp(categories[k], LOG_CATEGORY_NAMES[i]) == 0) break;
        if (i == N_LOG_CATEGORIES)
            return core_fail(c, "SetDebugLogging: unknown log category '%s'",
                             categories[k] ? categories[k] : "(null)");
        mask |= 1u << i;
    }
    c->categories = on ? (c->categories | mask) : (c->categories & ~mask);
    c->logging_on = c->categories != 0;
    return S_OK;
}

static const VarInfo *core_find(Core *c, const char *function, unsigned int vr, int type) {
    int i;
    for (i = 0; i < N_VARS; i++)
        if (VARS[i].vr == vr && VARS[i].type == type) return &VARS[i];
    core_fail(c, "%s: no variable of this type has value reference %u", function, vr);
    return NULL;
}

/* A get or set of a type this FMU has no variables of: an error naming the first reference
   (nothing to do for none; NULL references are the importer's error, never read). */
static int core_no_variables(Core *c, const char *function, const unsigned int vr[], size_t nvr) {
    if (nvr == 0) return S_OK;
    if (vr == NULL) return core_fail(c, "%s: NULL value references", function);
    return core_fail(c, "%s: no variable of this type has value reference %u", function, vr[0]);
}

/* Where a set of this kind of variable is allowed (FMI 2 Table 2.1, FMI 3 §2.3.3). */
static int settable(int kind, int machine) {
    if (kind == KIND_PARAMETER || kind == KIND_STATE_OUTPUT)
        return machine & (M_INSTANTIATED | M_INITIALIZATION);
    if (kind == KIND_INPUT)
        return machine & (M_INSTANTIATED | M_INITIALIZATION | M_STEP | M_EVENT | M_CONTINUOUS);
    return 0;
}

#define GET_STATES (M_INITIALIZATION | M_STEP | M_STEP_DISCARDED | M_TERMINATED | M_ERROR | \
                    M_EVENT | M_CONTINUOUS)
#define SET_STATES (M_INSTANTIATED | M_INITIALIZATION | M_STEP | M_EVENT | M_CONTINUOUS)

/* The calculated Float64 values from the model state m (and f[]'s states, inputs and time):
   a co-simulation instance's outputs, a model-exchange instance's outputs, derivatives and
   event indicators. */
static void core_evaluate(Core *c, ModelState *m) {
#if HAS_MODEL_EXCHANGE
    if (c->model_exchange) {
        model_evaluate(m, c->s.f, c->s.n, c->s.time);
        return;
    }
#endif
#if HAS_CO_SIMULATION
    model_outputs(m, c->s.f);
#else
    (void)c; (void)m;
#endif
}

/* core_evaluate; in Initialization Mode from the start that the values set so far give */
static void core_refresh(Core *c) {
    if (c->s.machine == M_INITIALIZATION) {
        ModelState start;
        char why[400];
        memset(&start, 0, sizeof start);
        if (model_start(&start, c->s.f, c->s.n, why, sizeof why) == 0) core_evaluate(c, &start);
    } else {
        core_evaluate(c, &c->s.model);
    }
}

/* Float64 values live in f[], Int32 values in n[]: one accessor per type keeps the set and
   get code below the same for both. */
static size_t element_size(int type) { return type == TYPE_FLOAT64 ? sizeof(double) : sizeof(int); }

static void *slot_address(Core *c, int type, int slot) {
    return type == TYPE_FLOAT64 ? (void *)&c->s.f[slot] : (void *)&c->s.n[slot];
}

static double element(int type, const void *values, size_t i) {
    return type == TYPE_FLOAT64 ? ((const double *)values)[i] : (double)((const int *)values)[i];
}

static double lowest(int type, int slot) {
    return type == TYPE_FLOAT64 ? FLOAT_MIN[slot] : (double)INT_MIN_VALUE[slot];
}

static double highest(int type, int slot) {
    return type == TYPE_FLOAT64 ? FLOAT_MAX[slot] : (double)INT_MAX_VALUE[slot];
}

/* Values are taken all-or-nothing: a non-finite or out-of-range value rejects the whole call
   (Discard), leaving every variable as it was. */
static int core_set(Core *c, const char *function, int type, const unsigned int vr[], size_t nvr,
                    const void *values, size_t nvalues) {
    size_t k, pos = 0;
    int e;
    if (!core_allowed(c, function, SET_STATES)) return S_ERROR;
    if (nvr > 0 && (vr == NULL || values == NULL))
        return core_fail(c, "%s: NULL value references or values", function);
    for (k = 0; k < nvr; k++) {
        const VarInfo *v = core_find(c, function, vr[k], type);
        if (v == NULL) return S_ERROR;
        if (!settable(v->kind, c->s.machine))
            return core_fail(c, "%s: '%s' cannot be set in state %s", function, v->name,
                             machine_name(c->s.machine));
        if (pos + (size_t)v->size > nvalues)
            return core_fail(c, "%s: %u values given, more needed for '%s'", function,
                             (unsigned int)nvalues, v->name);
        for (e = 0; e < v->size; e++) {
            double x = element(type, values, pos + (size_t)e);
            double lo = lowest(type, v->slot + e), hi = highest(type, v->slot + e);
            if (!isfinite(x) || x < lo || x > hi) {
                core_log(c, S_DISCARD, "%s: rejected %s = %g (element %d): must be finite and in "
                         "[%g, %g]; nothing was set", function, v->name, x, e + 1, lo, hi);
                return S_DISCARD;
            }
        }
        pos += (size_t)v->size;
    }
    if (pos != nvalues)
        return core_fail(c, "%s: %u values given for %u", function, (unsigned int)nvalues,
                         (unsigned int)pos);
    for (k = 0, pos = 0; k < nvr; k++) {
        const VarInfo *v = core_find(c, function, vr[k], type);
        memcpy(slot_address(c, type, v->slot), (const char *)values + pos * element_size(type),
               element_size(type) * (size_t)v->size);
        pos += (size_t)v->size;
    }
    return S_OK;
}

static int core_get(Core *c, const char *function, int type, const unsigned int vr[], size_t nvr,
                    void *values, size_t nvalues) {
    size_t k, pos = 0;
    if (!core_allowed(c, function, GET_STATES)) return S_ERROR;
    if (nvr > 0 && (vr == NULL || values == NULL))
        return core_fail(c, "%s: NULL value references or values", function);
    /* in Initialization Mode: outputs as they will start, from the values set so far */
    if (type == TYPE_FLOAT64) core_refresh(c);
    for (k = 0; k < nvr; k++) {
        const VarInfo *v = core_find(c, function, vr[k], type);
        if (v == NULL) return S_ERROR;
        if (pos + (size_t)v->size > nvalues)
            return core_fail(c, "%s: %u values requested, more needed for '%s'", function,
                             (unsigned int)nvalues, v->name);
        if (v->kind == KIND_TIME) /* FMI 3 'time' */
            ((double *)values)[pos] = c->s.time;
        else
            memcpy((char *)values + pos * element_size(type), slot_address(c, type, v->slot),
                   element_size(type) * (size_t)v->size);
        pos += (size_t)v->size;
    }
    if (pos != nvalues)
        return core_fail(c, "%s: %u values requested for %u", function, (unsigned int)nvalues,
                         (unsigned int)pos);
    return S_OK;
}

static int core_enter_initialization(Core *c, const char *function, double start_time) {
    if (!core_allowed(c, function, M_INSTANTIATED)) return S_ERROR;
    if (!isfinite(start_time)) return core_fail(c, "%s: start time %g is not finite", function, start_time);
    c->start_time = start_time;
    c->s.time = c->s.last_successful_time = start_time;
    c->s.machine = M_INITIALIZATION;
    core_log(c, S_OK, "%s at t = %g s", function, start_time);
    return S_OK;
}

static int core_exit_initialization(Core *c, const char *function) {
    char why[400] = "";
    if (!core_allowed(c, function, M_INITIALIZATION)) return S_ERROR;
    if (model_start(&c->s.model, c->s.f, c->s.n, why, sizeof why) != 0)
        return core_fail(c, "%s: %s", function, why);
    core_evaluate(c, &c->s.model);
    c->s.machine = c->model_exchange ? M_EVENT : M_STEP; /* model exchange: Event Mode */
    core_log(c, S_OK, "%s: initialised", function);
    return S_OK;
}

/* One communication step from t to t + h, h > 0. The importer's t must be the FMU's time
   (up to round-off of a sum of steps); the FMU then takes the importer's clock as its own. */
static int core_do_step(Core *c, const char *function, double t, double h) {
#if HAS_CO_SIMULATION
    char why[400] = "";
    double reached = 0.0, tol;
    if (!core_allowed(c, function, M_STEP)) return S_ERROR;
    if (!(isfinite(h) && h > 0.0))
        return core_fail(c, "%s: communication step size %g must be finite and > 0", function, h);
    tol = 1e-9 * (fabs(c->s.time) > 1.0 ? fabs(c->s.time) : 1.0);
    if (!isfinite(t) || fabs(t - c->s.time) > tol)
        return core_fail(c, "%s: communication point %.17g s is not the FMU's time %.17g s",
                         function, t, c->s.time);
    switch (model_step(&c->s.model, c->s.f, c->s.n, h, &reached, why, sizeof why)) {
    case STEP_DONE:
        break;
    case STEP_PARTIAL:
        c->s.time = c->s.last_successful_time = t + reached;
        c->s.machine = M_STEP_DISCARDED;
        model_outputs(&c->s.model, c->s.f);
        core_log(c, S_DISCARD, "%s from t = %g s: %s; the state is kept at t = %.17g s "
                 "(LastSuccessfulTime)", function, t, why, c->s.time);
        return S_DISCARD;
    case STEP_TERMINATED: /* Discard here; fmi3DoStep turns it into OK + terminateSimulation */
        c->s.time = c->s.last_successful_time = t + reached;
        c->s.machine = M_STEP_DISCARDED;
        c->s.model_terminated = 1;
        model_outputs(&c->s.model, c->s.f);
        core_log(c, S_OK, "%s: the model ends the simulation at t = %.17g s: %s", function,
                 c->s.time, why);
        return S_DISCARD;
    default:
        return core_fail(c, "%s from t = %g s: %s", function, t, why);
    }
    c->s.time = c->s.last_successful_time = t + h;
    return S_OK;
#else
    (void)t; (void)h;
    return core_fail(c, "%s: " MODEL_NAME " is a model-exchange FMU only", function);
#endif
}

static int core_terminate(Core *c, const char *function) {
    if (!core_allowed(c, function, M_STEP | M_STEP_DISCARDED | M_EVENT | M_CONTINUOUS)) return S_ERROR;
    c->s.machine = M_TERMINATED;
    core_log(c, S_OK, "%s at t = %g s", function, c->s.time);
    return S_OK;
}

static int core_reset(Core *c, const char *function) {
    core_defaults(c);
    core_log(c, S_OK, "%s: back to the start values", function);
    return S_OK;
}

/* --- FMU state: a Snapshot copy, and its serialisation as header + bytes ----------------- */
static size_t core_serialized_size(void) { return sizeof(SerialHeader) + sizeof(Snapshot); }

static void core_serialize(const Snapshot *s, unsigned char *bytes) {
    SerialHeader h;
    memset(&h, 0, sizeof h);
    h.magic = SERIAL_MAGIC;
    h.size = (unsigned int)sizeof(Snapshot);
    strncpy(h.token, INSTANTIATION_TOKEN, sizeof h.token - 1);
    memcpy(bytes, &h, sizeof h);
    memcpy(bytes + sizeof h, s, sizeof *s);
}

static int core_deserialize(Core *c, const char *function, const unsigned char *bytes, size_t size,
                            Snapshot *out) {
    SerialHeader h;
    char token[48];
    memset(token, 0, sizeof token);
    strncpy(token, INSTANTIATION_TOKEN, sizeof token - 1);
    if (bytes == NULL || size != core_serialized_size())
        return core_fail(c, "%s: %u bytes given, a state of this FMU has %u", function,
                         (unsigned int)size, (unsigned int)core_serialized_size());
    memcpy(&h, bytes, sizeof h);
    if (h.magic != SERIAL_MAGIC || h.size != sizeof(Snapshot) || memcmp(h.token, token, sizeof token) != 0)
        return core_fail(c, "%s: the bytes are not a serialised state of this FMU", function);
    memcpy(out, bytes + sizeof h, sizeof *out);
    return S_OK;
}

#if HAS_MODEL_EXCHANGE
#include "fmu_me.h"
#endif

#endif

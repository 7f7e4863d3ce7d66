/* FMI 3.0 co-simulation glue for the test models (compiled with -DMODEL_SOURCE="x.c").
 *
 * The same instance and variable table as the FMI 2 glue; arrays are got and set as flat
 * row-major element runs; doStep reports a model's request to end with terminateSimulation
 * and lastSuccessfulTime, a refused step with fmi3Discard, an early return (if allowed) with
 * earlyReturn and lastSuccessfulTime. Event mode is offered to models that define
 * MODEL_HAS_EVENTS (model_event(m, env) runs in fmi3UpdateDiscreteStates with the clocks
 * the importer activated by fmi3SetClock); without it their clocks tick inside doStep. Importers
 * bind every FMI 3.0 function at load, so the model exchange, scheduled execution,
 * configuration mode and derivative functions exist and return fmi3Error with a reason.
 */
#include <stdarg.h>
#include <stdlib.h>

#include "fmi3Functions.h"
#include "model.h"
#include MODEL_SOURCE
#include "vars.h"
#include "glue.h"

typedef struct {
    ModelData d;
    Phase phase;
    int terminated;
    int event_mode;
    int logging;
    char name[128];
    char resources[4096];
    fmi3InstanceEnvironment envp;
    fmi3LogMessageCallback logger;
    Env env;
} Instance;

#define I(c) ((Instance *)(c))
static const char MAGIC[8] = "TFMU3st";

static void glue_log(void *inst, int status, const char *category, const char *message) {
    Instance *i = inst;
    if (!i->logging && status < fmi3Warning) return;
    if (i->logger) i->logger(i->envp, (fmi3Status)status, category, message);
}

static fmi3Status fail(Instance *i, const char *fmt, ...) {
    char text[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (i && i->logger) i->logger(i->envp, fmi3Error, "logStatusError", text);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)n, (void)cats;
    I(c)->logging = on;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
                                          fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name, (void)token, (void)res, (void)visible, (void)loggingOn;
    if (log) log(env, fmi3Error, "logStatusError", "only co-simulation is supported");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String res,
                                               fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback cu,
                                               fmi3LockPreemptionCallback lp,
                                               fmi3UnlockPreemptionCallback up) {
    (void)name, (void)token, (void)res, (void)visible, (void)loggingOn, (void)cu, (void)lp, (void)up;
    if (log) log(env, fmi3Error, "logStatusError", "only co-simulation is supported");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
                                         fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference req[], size_t nreq,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback iu) {
    (void)visible, (void)req, (void)nreq, (void)iu;
    Instance *i = calloc(1, sizeof *i);
    if (!i) return NULL;
    i->envp = env;
    i->logger = log;
    i->logging = loggingOn;
    snprintf(i->name, sizeof i->name, "%s", name ? name : "");
#ifndef MODEL_HAS_EVENTS
    if (eventModeUsed) { fail(i, "event mode is not supported"); free(i); return NULL; }
#endif
    i->event_mode = eventModeUsed;
    i->env.early_allowed = earlyReturnAllowed;
    i->env.event_mode = eventModeUsed;
    if (!token || strcmp(token, MODEL_GUID) != 0) {
        fail(i, "instantiationToken mismatch: expected %s, got %s", MODEL_GUID, token ? token : "(null)");
        free(i);
        return NULL;
    }
    resources_folder(i->resources, sizeof i->resources, res);
    i->env.log = glue_log;
    i->env.inst = i;
    i->env.resources = i->resources;
    if (glue_reset(&i->d, &i->env)) { free(i); return NULL; }
    i->phase = PH_INSTANTIATED;
    return i;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined, fmi3Float64 stop) {
    (void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
    I(c)->d.time = start;
    I(c)->phase = PH_INIT;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Instance *i = I(c);
    if (model_init(&i->d, &i->env)) return fail(i, "initialisation failed");
    i->phase = i->event_mode ? PH_EVENT : PH_STEP;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) { I(c)->phase = PH_TERMINATED; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c) {
    Instance *i = I(c);
    if (glue_reset(&i->d, &i->env)) return fail(i, "reset failed");
    i->phase = PH_INSTANTIATED;
    i->terminated = 0;
    return fmi3OK;
}

static fmi3Status check_set(Instance *i, const VarInfo *v, unsigned vr, const char *fn) {
    if (!v) return fail(i, "%s: unknown value reference %u", fn, vr);
    if (!(v->settable & phase_bit(i->phase)))
        return fail(i, "%s: variable %s cannot be set in this phase", fn, v->name);
    return fmi3OK;
}

/* typed get/set of flat element runs; Enumeration shares Int64, Clock shares Boolean storage */
#define GETSET(Name, CType, Tag, Alt)                                                             \
    fmi3Status fmi3Get##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,             \
                             CType values[], size_t nValues) {                                      \
        Instance *i = I(c);                                                                         \
        size_t k = 0;                                                                               \
        model_calc(&i->d);                                                                          \
        for (size_t j = 0; j < nvr; j++) {                                                          \
            const VarInfo *v = find(vr[j]);                                                         \
            if (!v || (v->type != Tag && v->type != Alt))                                           \
                return fail(i, "fmi3Get" #Name ": no " #Name " with value reference %u", vr[j]);    \
            if (k + v->count > nValues) return fail(i, "fmi3Get" #Name ": nValues too small");     \
            memcpy(values + k, FIELD(i, v), v->count * sizeof(CType));                              \
            k += v->count;                                                                          \
        }                                                                                           \
        return k == nValues ? fmi3OK : fail(i, "fmi3Get" #Name ": nValues %zu, variables hold %zu", \
                                            nValues, k);                                            \
    }                                                                                               \
    fmi3Status fmi3Set##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,             \
                             const CType values[], size_t nValues) {                                \
        Instance *i = I(c);                                                                         \
        size_t k = 0;                                                                               \
        for (size_t j = 0; j < nvr; j++) {                                                          \
            const VarInfo *v = find(vr[j]);                                                         \
            if (check_set(i, v, vr[j], "fmi3Set" #Name)) return fmi3Error;                         \
            if (v->type != Tag && v->type != Alt)                                                   \
                return fail(i, "fmi3Set" #Name ": %s is not a " #Name, v->name);                    \
            if (k + v->count > nValues) return fail(i, "fmi3Set" #Name ": nValues too small");     \
            memcpy(FIELD(i, v), values + k, v->count * sizeof(CType));                              \
            k += v->count;                                                                          \
        }                                                                                           \
        return k == nValues ? fmi3OK : fail(i, "fmi3Set" #Name ": nValues %zu, variables hold %zu", \
                                            nValues, k);                                            \
    }

GETSET(Float64, fmi3Float64, T_F64, T_F64)
GETSET(Float32, fmi3Float32, T_F32, T_F32)
GETSET(Int8, fmi3Int8, T_I8, T_I8)
GETSET(UInt8, fmi3UInt8, T_U8, T_U8)
GETSET(Int16, fmi3Int16, T_I16, T_I16)
GETSET(UInt16, fmi3UInt16, T_U16, T_U16)
GETSET(Int32, fmi3Int32, T_I32, T_I32)
GETSET(UInt32, fmi3UInt32, T_U32, T_U32)
GETSET(Int64, fmi3Int64, T_I64, T_ENUM)
GETSET(UInt64, fmi3UInt64, T_U64, T_U64)
GETSET(Boolean, fmi3Boolean, T_BOOL, T_BOOL)

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    Instance *i = I(c);
    size_t k = 0;
    model_calc(&i->d);
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (!v || v->type != T_STR) return fail(i, "fmi3GetString: no String with value reference %u", vr[j]);
        for (size_t e = 0; e < v->count && k < nValues; e++) values[k++] = FIELD(i, v) + e * sizeof(Str);
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    Instance *i = I(c);
    size_t k = 0;
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (check_set(i, v, vr[j], "fmi3SetString")) return fmi3Error;
        if (v->type != T_STR) return fail(i, "fmi3SetString: %s is not a String", v->name);
        for (size_t e = 0; e < v->count && k < nValues; e++, k++)
            snprintf(FIELD(i, v) + e * sizeof(Str), sizeof(Str), "%s", values[k] ? values[k] : "");
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
    Instance *i = I(c);
    size_t k = 0;
    model_calc(&i->d);
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (!v || v->type != T_BIN) return fail(i, "fmi3GetBinary: no Binary with value reference %u", vr[j]);
        for (size_t e = 0; e < v->count && k < nValues; e++, k++) {
            Bin *b = (Bin *)(FIELD(i, v) + e * sizeof(Bin));
            sizes[k] = b->size;
            values[k] = b->data;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    Instance *i = I(c);
    size_t k = 0;
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (check_set(i, v, vr[j], "fmi3SetBinary")) return fmi3Error;
        if (v->type != T_BIN) return fail(i, "fmi3SetBinary: %s is not a Binary", v->name);
        for (size_t e = 0; e < v->count && k < nValues; e++, k++) {
            Bin *b = (Bin *)(FIELD(i, v) + e * sizeof(Bin));
            if (sizes[k] > sizeof b->data) return fail(i, "fmi3SetBinary: %s: more than %zu bytes", v->name, sizeof b->data);
            b->size = sizes[k];
            memcpy(b->data, values[k], sizes[k]);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    Instance *i = I(c);
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (!v || v->type != T_CLOCK) return fail(i, "fmi3GetClock: no Clock with value reference %u", vr[j]);
        values[j] = *(bool *)FIELD(i, v);
    }
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    Instance *i = I(c);
    if (i->phase != PH_EVENT) return fail(i, "fmi3SetClock: not in event mode");
    for (size_t j = 0; j < nvr; j++) {
        const VarInfo *v = find(vr[j]);
        if (!v || v->type != T_CLOCK) return fail(i, "fmi3SetClock: no Clock with value reference %u", vr[j]);
        *(bool *)FIELD(i, v) = values[j];
    }
    return fmi3OK;
}

#ifdef MODEL_HAS_EVENTS
static void clear_clocks(Instance *i) {
    for (size_t k = 0; k < N_VARS; k++)
        if (VARS[k].type == T_CLOCK) *(bool *)FIELD(i, &VARS[k]) = false;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    Instance *i = I(c);
    if (!i->event_mode || i->phase != PH_STEP) return fail(i, "fmi3EnterEventMode: not allowed here");
    i->phase = PH_EVENT;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *again, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals, fmi3Boolean *values,
                                    fmi3Boolean *next_defined, fmi3Float64 *next) {
    Instance *i = I(c);
    if (i->phase != PH_EVENT) return fail(i, "fmi3UpdateDiscreteStates: not in event mode");
    model_event(&i->d, &i->env);
    clear_clocks(i);
    *again = fmi3False;
    *terminate = fmi3False;
    *nominals = fmi3False;
    *values = fmi3False;
    *next_defined = fmi3False;
    *next = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    Instance *i = I(c);
    if (i->phase != PH_EVENT) return fail(i, "fmi3EnterStepMode: not in event mode");
    i->phase = PH_STEP;
    return fmi3OK;
}
#endif

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventNeeded, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) {
    (void)noSetPrior;
    Instance *i = I(c);
    *eventNeeded = fmi3False;
    *terminate = fmi3False;
    *early = fmi3False;
    *last = i->d.time;
    if (i->phase != PH_STEP) return fail(i, "fmi3DoStep: not in step mode");
    if (i->terminated) return fail(i, "fmi3DoStep: the model has already terminated");
    char err[256];
    int r = glue_step(&i->d, &i->env, t, h, err, sizeof err);
    if (r == STEP_FAIL) return fail(i, "fmi3DoStep: %s", err);
    if (r == STEP_DISCARD) return fmi3Discard; /* the state is that of t: lastSuccessfulTime = t */
    *last = i->d.time;
    *early = i->env.early ? fmi3True : fmi3False;
    *eventNeeded = i->event_mode && i->env.event_needed ? fmi3True : fmi3False;
    if (i->env.terminate) {
        i->terminated = 1;
        *terminate = fmi3True;
    }
    return fmi3OK;
}

typedef struct {
    char magic[8];
    ModelData d;
    int terminated;
} State;

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    Instance *i = I(c);
    State *s = *state ? *state : malloc(sizeof(State));
    if (!s) return fail(i, "fmi3GetFMUState: out of memory");
    memcpy(s->magic, MAGIC, sizeof MAGIC);
    s->d = i->d;
    s->terminated = i->terminated;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    Instance *i = I(c);
    const State *s = state;
    if (!s || memcmp(s->magic, MAGIC, sizeof MAGIC)) return fail(i, "fmi3SetFMUState: not a state of this FMU");
    i->d = s->d;
    i->terminated = s->terminated;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    (void)c;
    if (state) { free(*state); *state = NULL; }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    (void)c, (void)state;
    *size = sizeof(State);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    if (size < sizeof(State)) return fail(I(c), "fmi3SerializeFMUState: buffer too small");
    memcpy(bytes, state, sizeof(State));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    Instance *i = I(c);
    if (size != sizeof(State) || memcmp(bytes, MAGIC, sizeof MAGIC))
        return fail(i, "fmi3DeserializeFMUState: not a serialized state of this FMU");
    State *s = malloc(sizeof(State));
    if (!s) return fail(i, "fmi3DeserializeFMUState: out of memory");
    memcpy(s, bytes, sizeof(State));
    *state = s;
    return fmi3OK;
}

/* everything this FMU does not offer: a reason and fmi3Error */
#define NOT_SUPPORTED(sig, inst)                                                                  \
    fmi3Status sig {                                                                                \
        return fail(I(inst), "%s is not supported by this FMU", __func__);                          \
    }

#ifndef MODEL_HAS_EVENTS
NOT_SUPPORTED(fmi3EnterEventMode(fmi3Instance c), c)
NOT_SUPPORTED(fmi3EnterStepMode(fmi3Instance c), c)
NOT_SUPPORTED(fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d,
                                       fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g), c)
#endif
NOT_SUPPORTED(fmi3EnterConfigurationMode(fmi3Instance c), c)
NOT_SUPPORTED(fmi3ExitConfigurationMode(fmi3Instance c), c)
NOT_SUPPORTED(fmi3EnterContinuousTimeMode(fmi3Instance c), c)
NOT_SUPPORTED(fmi3EvaluateDiscreteStates(fmi3Instance c), c)
NOT_SUPPORTED(fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n), c)
NOT_SUPPORTED(fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t a[],
                                          fmi3ValueReference b[], size_t e[], fmi3DependencyKind k[],
                                          size_t n), c)
NOT_SUPPORTED(fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference a[], size_t na,
                                           const fmi3ValueReference b[], size_t nb,
                                           const fmi3Float64 s[], size_t ns, fmi3Float64 o[], size_t no), c)
NOT_SUPPORTED(fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference a[], size_t na,
                                       const fmi3ValueReference b[], size_t nb,
                                       const fmi3Float64 s[], size_t ns, fmi3Float64 o[], size_t no), c)
NOT_SUPPORTED(fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                     fmi3Float64 v[], fmi3IntervalQualifier q[]), c)
NOT_SUPPORTED(fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      fmi3UInt64 a[], fmi3UInt64 b[], fmi3IntervalQualifier q[]), c)
NOT_SUPPORTED(fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[]), c)
NOT_SUPPORTED(fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 a[], fmi3UInt64 b[]), c)
NOT_SUPPORTED(fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                     const fmi3Float64 v[]), c)
NOT_SUPPORTED(fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      const fmi3UInt64 a[], const fmi3UInt64 b[]), c)
NOT_SUPPORTED(fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 v[]), c)
NOT_SUPPORTED(fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 a[], const fmi3UInt64 b[]), c)
NOT_SUPPORTED(fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                       const fmi3Int32 o[], fmi3Float64 v[], size_t nv), c)
NOT_SUPPORTED(fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference vr, fmi3Float64 t), c)
NOT_SUPPORTED(fmi3SetTime(fmi3Instance c, fmi3Float64 t), c)
NOT_SUPPORTED(fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n), c)
NOT_SUPPORTED(fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n), c)
NOT_SUPPORTED(fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t n), c)
NOT_SUPPORTED(fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n), c)
NOT_SUPPORTED(fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n), c)
NOT_SUPPORTED(fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n), c)
NOT_SUPPORTED(fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n), c)
NOT_SUPPORTED(fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *d), c)

/* FMI 2.0 co-simulation glue for the test models (compiled with -DMODEL_SOURCE="x.c").
 *
 * Instance = the model's ModelData + the phase; get/set go through the generated variable
 * table (vars.h) and refuse a variable the standard does not allow to be set in the current
 * phase; doStep calls model_step and, when the model asks to end, returns fmi2Discard with
 * fmi2Terminated true and fmi2LastSuccessfulTime where it ended. FMU states are copies of
 * ModelData (serialisable as its bytes behind a magic header).
 */
#include <stdarg.h>
#include <stdlib.h>

#include "fmi2Functions.h"
#include "model.h"
#include MODEL_SOURCE
#include "vars.h"
#include "glue.h"

typedef struct {
    ModelData d;
    Phase phase;
    int terminated;
    double last_time;
    int polls;               /* fmi2GetStatus(fmi2DoStepStatus) polls still answered Pending */
    fmi2Status step_status;  /* the status of the last doStep, once it is no longer pending */
    int logging;
    char name[128];
    char resources[4096];
    fmi2CallbackFunctions cb;
    Env env;
} Instance;

#define I(c) ((Instance *)(c))
static const char MAGIC[8] = "TFMU2st";

/* the logger's message is a printf format: pass the text with every '%' doubled, no arguments */
static void emit(Instance *i, fmi2Status status, const char *category, const char *text) {
    char format[1024];
    size_t k = 0;
    for (const char *p = text; *p && k + 2 < sizeof format; p++) {
        if (*p == '%') format[k++] = '%';
        format[k++] = *p;
    }
    format[k] = 0;
    if (i->cb.logger) i->cb.logger(i->cb.componentEnvironment, i->name, status, category, format);
}

static void glue_log(void *inst, int status, const char *category, const char *message) {
    Instance *i = inst;
    if (!i->logging && status < fmi2Warning) return;
    emit(i, (fmi2Status)status, category, message);
}

static fmi2Status fail(Instance *i, const char *fmt, ...) {
    char text[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    emit(i, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n, (void)cats;
    I(c)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    Instance *i = calloc(1, sizeof *i);
    if (!i) return NULL;
    i->cb = *cb;
    snprintf(i->name, sizeof i->name, "%s", name ? name : "");
    i->logging = loggingOn;
    if (type != fmi2CoSimulation) { fail(i, "only co-simulation is supported"); free(i); return NULL; }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        fail(i, "GUID mismatch: expected %s, got %s", MODEL_GUID, guid ? guid : "(null)");
        free(i);
        return NULL;
    }
    resources_folder(i->resources, sizeof i->resources, location);
    i->env.log = glue_log;
    i->env.inst = i;
    i->env.resources = i->resources;
    if (glue_reset(&i->d, &i->env)) { free(i); return NULL; }
    i->phase = PH_INSTANTIATED;
    return i;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
    I(c)->d.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { I(c)->phase = PH_INIT; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *i = I(c);
    if (model_init(&i->d, &i->env)) return fail(i, "initialisation failed");
    i->phase = PH_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { I(c)->phase = PH_TERMINATED; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *i = I(c);
    if (glue_reset(&i->d, &i->env)) return fail(i, "reset failed");
    i->polls = 0;
    i->phase = PH_INSTANTIATED;
    i->terminated = 0;
    return fmi2OK;
}

static fmi2Status check_set(Instance *i, const VarInfo *v, unsigned vr, const char *fn) {
    if (!v) return fail(i, "%s: unknown value reference %u", fn, vr);
    if (!(v->settable & phase_bit(i->phase)))
        return fail(i, "%s: variable %s cannot be set in this phase", fn, v->name);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *i = I(c);
    model_calc(&i->d);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (!v || v->type != T_F64) return fail(i, "fmi2GetReal: no Real with value reference %u", vr[k]);
        memcpy(&value[k], FIELD(i, v), sizeof(double));
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *i = I(c);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (check_set(i, v, vr[k], "fmi2SetReal")) return fmi2Error;
        if (v->type != T_F64) return fail(i, "fmi2SetReal: %s is not a Real", v->name);
        memcpy(FIELD(i, v), &value[k], sizeof(double));
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Instance *i = I(c);
    model_calc(&i->d);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (v && v->type == T_I32) value[k] = *(int32_t *)FIELD(i, v);
        else if (v && v->type == T_ENUM) value[k] = (fmi2Integer) * (int64_t *)FIELD(i, v);
        else return fail(i, "fmi2GetInteger: no Integer with value reference %u", vr[k]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Instance *i = I(c);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (check_set(i, v, vr[k], "fmi2SetInteger")) return fmi2Error;
        if (v->type == T_I32) *(int32_t *)FIELD(i, v) = value[k];
        else if (v->type == T_ENUM) *(int64_t *)FIELD(i, v) = value[k];
        else return fail(i, "fmi2SetInteger: %s is not an Integer", v->name);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Instance *i = I(c);
    model_calc(&i->d);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (!v || v->type != T_BOOL) return fail(i, "fmi2GetBoolean: no Boolean with value reference %u", vr[k]);
        value[k] = *(bool *)FIELD(i, v) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Instance *i = I(c);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (check_set(i, v, vr[k], "fmi2SetBoolean")) return fmi2Error;
        if (v->type != T_BOOL) return fail(i, "fmi2SetBoolean: %s is not a Boolean", v->name);
        *(bool *)FIELD(i, v) = value[k] != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    Instance *i = I(c);
    model_calc(&i->d);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (!v || v->type != T_STR) return fail(i, "fmi2GetString: no String with value reference %u", vr[k]);
        value[k] = FIELD(i, v);
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    Instance *i = I(c);
    for (size_t k = 0; k < n; k++) {
        const VarInfo *v = find(vr[k]);
        if (check_set(i, v, vr[k], "fmi2SetString")) return fmi2Error;
        if (v->type != T_STR) return fail(i, "fmi2SetString: %s is not a String", v->name);
        snprintf(FIELD(i, v), sizeof(Str), "%s", value[k] ? value[k] : "");
    }
    return fmi2OK;
}

/* A step the model refuses (STEP_DISCARD) returns fmi2Discard with fmi2Terminated false and
 * nothing changed; a model asking to end returns fmi2Discard with fmi2Terminated true. A
 * model that sets env.pending_polls makes the step asynchronous (canRunAsynchronuously):
 * fmi2Pending now, the outcome from fmi2GetStatus(fmi2DoStepStatus) after that many polls. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Instance *i = I(c);
    if (i->phase != PH_STEP) return fail(i, "fmi2DoStep: not in step mode");
    if (i->terminated) return fail(i, "fmi2DoStep: the model has already terminated");
    if (i->polls > 0) return fail(i, "fmi2DoStep: the previous step is still pending");
    char err[256];
    int r = glue_step(&i->d, &i->env, t, h, err, sizeof err);
    if (r == STEP_FAIL) return fail(i, "fmi2DoStep: %s", err);
    fmi2Status status = fmi2OK;
    if (r == STEP_DISCARD) {
        status = fmi2Discard;
    } else {
        i->last_time = i->d.time;
        if (i->env.terminate) {
            i->terminated = 1;
            status = fmi2Discard;
        }
    }
    i->step_status = status;
    if (r == STEP_OK && i->env.pending_polls > 0) {
        i->polls = i->env.pending_polls;
        return fmi2Pending;
    }
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail(I(c), "fmi2CancelStep: not supported"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *i = I(c);
    if (s != fmi2DoStepStatus) return fail(i, "fmi2GetStatus: only fmi2DoStepStatus");
    if (i->polls > 0) {
        i->polls--;
        *value = fmi2Pending;
    } else {
        *value = i->step_status;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return fail(I(c), "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
    *value = I(c)->last_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return fail(I(c), "fmi2GetIntegerStatus: not supported");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (I(c)->polls > 0) return fail(I(c), "fmi2GetBooleanStatus: the step is still pending");
    if (s != fmi2Terminated) return fail(I(c), "fmi2GetBooleanStatus: only fmi2Terminated");
    *value = I(c)->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    if (s != fmi2PendingStatus) return fail(I(c), "fmi2GetStringStatus: only fmi2PendingStatus");
    *value = I(c)->polls > 0 ? "computing the step" : "";
    return fmi2OK;
}

/* FMU state: a copy of the instance's model data, phase and termination flag */
typedef struct {
    char magic[8];
    ModelData d;
    int terminated;
    double last_time;
} State;

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *i = I(c);
    State *s = *state ? *state : i->cb.allocateMemory(1, sizeof(State));
    if (!s) return fail(i, "fmi2GetFMUstate: out of memory");
    memcpy(s->magic, MAGIC, sizeof MAGIC);
    s->d = i->d;
    s->terminated = i->terminated;
    s->last_time = i->last_time;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *i = I(c);
    const State *s = state;
    if (!s || memcmp(s->magic, MAGIC, sizeof MAGIC)) return fail(i, "fmi2SetFMUstate: not a state of this FMU");
    i->d = s->d;
    i->terminated = s->terminated;
    i->last_time = s->last_time;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (state && *state) I(c)->cb.freeMemory(*state);
    if (state) *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c, (void)state;
    *size = sizeof(State);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    if (size < sizeof(State)) return fail(I(c), "fmi2SerializeFMUstate: buffer too small");
    memcpy(bytes, state, sizeof(State));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *i = I(c);
    if (size != sizeof(State) || memcmp(bytes, MAGIC, sizeof MAGIC))
        return fail(i, "fmi2DeSerializeFMUstate: not a serialized state of this FMU");
    State *s = i->cb.allocateMemory(1, sizeof(State));
    if (!s) return fail(i, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(s, bytes, sizeof(State));
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb,
                                        const fmi2Real dv[], fmi2Real out[]) {
    (void)a, (void)na, (void)b, (void)nb, (void)dv, (void)out;
    return fail(I(c), "fmi2GetDirectionalDerivative: not supported");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return fail(I(c), "fmi2SetRealInputDerivatives: not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return fail(I(c), "fmi2GetRealOutputDerivatives: not supported");
}

/* Generic FMI 2.0 co-simulation wrapper around the afp core (model independent).
 *
 * Sampling semantics (see afp_core.h): samples at t_k = k * dt, dt = p[0]; fmi2DoStep(t, h)
 * fires every sample with t <= t_k < t + h from the inputs currently set; outputs hold between
 * samples. A communication point that differs from the FMU time and non-finite outputs return
 * fmi2Error with a logged reason. FMU states are allocated with the allocateMemory callback and
 * overwritten in place when the caller passes an existing one.
 */
#include <string.h>

#include "afp_core.h"
#include "fmi2Functions.h"

typedef struct {
    afp_instance *core;
    fmi2CallbackLogger logger;
    fmi2CallbackFreeMemory free_memory;
    fmi2ComponentEnvironment env;
    double start_time;
} wrapper;

#define W(c) ((wrapper *)(c))
#define CORE(c) (W(c)->core)

/* The FMI 2 logger is printf-like: escape '%' so the message is passed through verbatim. */
static void log_adapter(void *env, const char *instance, afp_status status, const char *category,
                        const char *message) {
    const wrapper *w = env;
    char escaped[2048];
    size_t j = 0;
    for (size_t i = 0; message[i] && j + 2 < sizeof escaped; ++i) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    if (w->logger) w->logger(w->env, instance, (fmi2Status)status, category, escaped);
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    afp_log(CORE(c), AFP_ERROR, "%s is not supported by this FMU", function);
    return fmi2Error;
}

/* Common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    afp_set_logging(CORE(c), loggingOn);
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "only co-simulation is supported");
        return NULL;
    }
    wrapper *w = functions->allocateMemory(1, sizeof *w);
    if (!w) return NULL;
    w->logger = functions->logger;
    w->free_memory = functions->freeMemory;
    w->env = functions->componentEnvironment;
    w->start_time = 0.0;
    w->core = afp_new(instanceName, fmuGUID, functions->allocateMemory, functions->freeMemory,
                      log_adapter, w, loggingOn);
    if (!w->core) {
        functions->freeMemory(w);
        return NULL;
    }
    return w;
}

void fmi2FreeInstance(fmi2Component c) {
    if (!c) return;
    fmi2CallbackFreeMemory free_memory = W(c)->free_memory;
    afp_delete(CORE(c));
    free_memory(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    W(c)->start_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)afp_enter_initialization(CORE(c), W(c)->start_time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)afp_exit_initialization(CORE(c));
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)afp_terminate(CORE(c)); }

fmi2Status fmi2Reset(fmi2Component c) {
    afp_reset(CORE(c));
    W(c)->start_time = 0.0;
    return fmi2OK;
}

/* Values: only Real variables exist. */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    return (fmi2Status)afp_get(CORE(c), vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    return (fmi2Status)afp_set(CORE(c), vr, nvr, value);
}

#define NO_VARIABLES(type)                                                                   \
    fmi2Status fmi2Get##type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,     \
                             fmi2##type value[]) {                                            \
        (void)vr;                                                                             \
        (void)value;                                                                          \
        return nvr == 0 ? fmi2OK : unsupported(c, "fmi2Get" #type);                           \
    }                                                                                         \
    fmi2Status fmi2Set##type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,     \
                             const fmi2##type value[]) {                                      \
        (void)vr;                                                                             \
        (void)value;                                                                          \
        return nvr == 0 ? fmi2OK : unsupported(c, "fmi2Set" #type);                           \
    }

NO_VARIABLES(Integer)
NO_VARIABLES(Boolean)
NO_VARIABLES(String)

/* FMU state: the state object is the serialized blob itself. */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (!FMUstate) return unsupported(c, "fmi2GetFMUstate(NULL)");
    if (!*FMUstate) *FMUstate = afp_alloc(CORE(c), afp_state_size());
    if (!*FMUstate) {
        afp_log(CORE(c), AFP_ERROR, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    afp_state_save(CORE(c), *FMUstate);
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return (fmi2Status)afp_state_load(CORE(c), FMUstate, afp_state_size());
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    if (FMUstate && *FMUstate) {
        afp_free(CORE(c), *FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)c;
    (void)FMUstate;
    *size = afp_state_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    if (size < afp_state_size()) {
        afp_log(CORE(c), AFP_ERROR, "fmi2SerializeFMUstate: buffer of %zu bytes, need %zu",
                size, afp_state_size());
        return fmi2Error;
    }
    fmi2Status status = (fmi2Status)afp_state_check(CORE(c), FMUstate, afp_state_size());
    if (status == fmi2OK) memcpy(serializedState, FMUstate, afp_state_size());
    return status;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    fmi2Status status =
        (fmi2Status)afp_state_check(CORE(c), (const unsigned char *)serializedState, size);
    if (status != fmi2OK) return status;
    if (!*FMUstate) *FMUstate = afp_alloc(CORE(c), afp_state_size());
    if (!*FMUstate) return fmi2Error;
    memcpy(*FMUstate, serializedState, afp_state_size());
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* Co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)afp_do_step(CORE(c), currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}

/* Model-independent core: sampling, values, state (see afp_core.h for the semantics).
 *
 * The only model-specific input is the generated header afp_model.h, which defines the sizes
 * AFP_N_U, AFP_N_Y, AFP_N_P, AFP_N_X, the GUID, the variable names, the start values, the
 * initial state and AFP_STEP, the CasADi-generated C function of the step.
 */
#include "afp_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "afp_model.h"

#define AFP_N_V (AFP_N_U + AFP_N_Y + AFP_N_P)
#define AFP_VR_TIME AFP_N_V
#define AFP_ALLOC_N(n) ((n) > 0 ? (n) : 1)
#define AFP_STATE_MAGIC 0x53504641u /* "AFPS" */
#define AFP_STATE_FORMAT 1u

typedef enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_BROKEN } afp_mode;

struct afp_instance {
    char *name;
    afp_alloc_fn alloc;
    afp_free_fn free_fn;
    afp_log_fn log;
    void *log_env;
    int logging_on;
    afp_mode mode;
    double time;
    long long k;
    double v[AFP_N_V];                /* u | y | p */
    double xi[AFP_ALLOC_N(AFP_N_X)];
    /* work arrays of the generated step function */
    const double *arg[AFP_ALLOC_N(AFP_STEP_SZ_ARG)];
    double *res[AFP_ALLOC_N(AFP_STEP_SZ_RES)];
    long long iw[AFP_ALLOC_N(AFP_STEP_SZ_IW)];
    double w[AFP_ALLOC_N(AFP_STEP_SZ_W)];
    double y_next[AFP_ALLOC_N(AFP_N_Y)];
    double xi_next[AFP_ALLOC_N(AFP_N_X)];
    int mem;
    int outputs_stale; /* initialization mode: inputs or parameters set since outputs computed */
};

/* Serialized layout after the header: time, k, v[AFP_N_V], xi[AFP_N_X]. */
typedef struct {
    uint32_t magic;
    uint32_t format;
    uint64_t guid_hash;
    uint64_t size;
} afp_state_header;

const char *afp_model_identifier(void) { return AFP_MODEL_IDENTIFIER; }
const char *afp_guid(void) { return AFP_GUID; }

static uint64_t guid_hash(void) {
    uint64_t h = 1469598103934665603ull; /* FNV-1a */
    for (const char *c = AFP_GUID; *c; ++c) h = (h ^ (unsigned char)*c) * 1099511628211ull;
    return h;
}

void afp_log(const afp_instance *inst, afp_status status, const char *fmt, ...) {
    if (!inst->log || (status < AFP_WARNING && !inst->logging_on)) return;
    char message[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    const char *category = status >= AFP_ERROR ? "logStatusError"
                           : status == AFP_WARNING ? "logStatusWarning"
                                                   : "logAll";
    inst->log(inst->log_env, inst->name, status, category, message);
}

void *afp_alloc(const afp_instance *inst, size_t size) { return inst->alloc(1, size); }
void afp_free(const afp_instance *inst, void *pointer) { inst->free_fn(pointer); }

afp_instance *afp_new(const char *instance_name, const char *token, afp_alloc_fn alloc,
                      afp_free_fn free_fn, afp_log_fn log, void *log_env, int logging_on) {
    const char *name = instance_name ? instance_name : "";
    if (!alloc || !free_fn) return NULL;
    if (!token || strcmp(token, AFP_GUID) != 0) {
        if (log) {
            char message[512];
            snprintf(message, sizeof message, "GUID mismatch: got '%s', this binary is '%s'",
                     token ? token : "(null)", AFP_GUID);
            log(log_env, name, AFP_ERROR, "logStatusError", message);
        }
        return NULL;
    }
    afp_instance *inst = alloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = alloc(strlen(name) + 1, 1);
    if (!inst->name) {
        free_fn(inst);
        return NULL;
    }
    strcpy(inst->name, name);
    inst->alloc = alloc;
    inst->free_fn = free_fn;
    inst->log = log;
    inst->log_env = log_env;
    inst->logging_on = logging_on;
    AFP_STEP_INCREF();
    inst->mem = AFP_STEP_CHECKOUT();
    afp_reset(inst);
    return inst;
}

void afp_delete(afp_instance *inst) {
    if (!inst) return;
    AFP_STEP_RELEASE(inst->mem);
    AFP_STEP_DECREF();
    inst->free_fn(inst->name);
    inst->free_fn(inst);
}

void afp_set_logging(afp_instance *inst, int logging_on) { inst->logging_on = logging_on; }

void afp_reset(afp_instance *inst) {
    memcpy(inst->v, AFP_START, sizeof inst->v);
    memcpy(inst->xi, AFP_XI0, sizeof inst->xi);
    inst->time = 0.0;
    inst->k = 0;
    inst->mode = MODE_INSTANTIATED;
}

static afp_status evaluate(afp_instance *inst, const char *when);
static afp_status initial_outputs(afp_instance *inst);

afp_status afp_enter_initialization(afp_instance *inst, double start_time) {
    if (inst->mode != MODE_INSTANTIATED) {
        afp_log(inst, AFP_ERROR, "enter initialization mode: only allowed once after instantiate/reset");
        return AFP_ERROR;
    }
    inst->time = start_time;
    inst->mode = MODE_INIT;
    inst->outputs_stale = 1;
    return AFP_OK;
}

afp_status afp_exit_initialization(afp_instance *inst) {
    double dt = inst->v[AFP_N_U + AFP_N_Y];
    if (inst->mode != MODE_INIT) {
        afp_log(inst, AFP_ERROR, "exit initialization mode: not in initialization mode");
        return AFP_ERROR;
    }
    if (!(dt > 0.0) || !isfinite(dt)) {
        afp_log(inst, AFP_ERROR, "parameter dt = %g must be a finite positive sample period", dt);
        inst->mode = MODE_BROKEN;
        return AFP_ERROR;
    }
    if (initial_outputs(inst) != AFP_OK) {
        inst->mode = MODE_BROKEN;
        return AFP_ERROR;
    }
    /* first sample at or after the start time */
    inst->k = (long long)ceil(inst->time / dt - 1e-9);
    inst->mode = MODE_STEP;
    return AFP_OK;
}

afp_status afp_terminate(afp_instance *inst) {
    inst->mode = MODE_TERMINATED;
    return AFP_OK;
}

afp_status afp_get(afp_instance *inst, const unsigned int vr[], size_t n, double values[]) {
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= AFP_N_U && vr[i] < AFP_N_U + AFP_N_Y && initial_outputs(inst) != AFP_OK)
            return AFP_ERROR;
        if (vr[i] < AFP_N_V) {
            values[i] = inst->v[vr[i]];
        } else if (vr[i] == AFP_VR_TIME) {
            values[i] = inst->time;
        } else {
            afp_log(inst, AFP_ERROR, "get: unknown value reference %u", vr[i]);
            return AFP_ERROR;
        }
    }
    return AFP_OK;
}

static int settable(const afp_instance *inst, unsigned int vr) {
    if (vr < AFP_N_U) return 1;                                   /* input */
    if (vr < AFP_N_U + AFP_N_Y) return 0;                         /* output */
    if (vr == AFP_N_U + AFP_N_Y) return inst->mode <= MODE_INIT;  /* dt: fixed */
    return vr < AFP_N_V;                                          /* tunable parameter */
}

afp_status afp_set(afp_instance *inst, const unsigned int vr[], size_t n, const double values[]) {
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= AFP_N_V || !settable(inst, vr[i])) {
            const char *what = vr[i] < AFP_N_V ? AFP_NAMES[vr[i]] : "(unknown)";
            afp_log(inst, AFP_ERROR, "set: variable %u '%s' cannot be set in this state", vr[i],
                    what);
            return AFP_ERROR;
        }
        inst->v[vr[i]] = values[i];
        inst->outputs_stale = 1;
    }
    return AFP_OK;
}

/* (y_next, xi_next) = step(u, xi, p); AFP_OK only if every value is finite. */
static afp_status evaluate(afp_instance *inst, const char *when) {
    inst->arg[0] = inst->v;
    inst->arg[1] = inst->xi;
    inst->arg[2] = inst->v + AFP_N_U + AFP_N_Y;
    inst->res[0] = inst->y_next;
    inst->res[1] = inst->xi_next;
    if (AFP_STEP(inst->arg, inst->res, inst->iw, inst->w, inst->mem) != 0) {
        afp_log(inst, AFP_ERROR, "step function failed %s", when);
        return AFP_ERROR;
    }
    for (int i = 0; i < AFP_N_Y; ++i) {
        if (!isfinite(inst->y_next[i])) {
            afp_log(inst, AFP_ERROR, "non-finite output %s = %g %s (t = %.17g)",
                    AFP_NAMES[AFP_N_U + i], inst->y_next[i], when, inst->time);
            return AFP_ERROR;
        }
    }
    for (int i = 0; i < AFP_N_X; ++i) {
        if (!isfinite(inst->xi_next[i])) {
            afp_log(inst, AFP_ERROR, "non-finite internal state xi[%d] %s", i, when);
            return AFP_ERROR;
        }
    }
    return AFP_OK;
}

/* Initialization mode: the outputs valid at the start time are those of a sample there, from
 * the inputs and parameters set so far and the initial state; the state does not advance (the
 * first doStep fires that sample and commits it). Computed when first read after a change. */
static afp_status initial_outputs(afp_instance *inst) {
    if (inst->mode != MODE_INIT || !inst->outputs_stale) return AFP_OK;
    if (evaluate(inst, "at initialization") != AFP_OK) return AFP_ERROR;
    memcpy(inst->v + AFP_N_U, inst->y_next, AFP_N_Y * sizeof(double));
    inst->outputs_stale = 0;
    return AFP_OK;
}

/* One sample: (y, xi) = step(u, xi, p); commits only if every value is finite. */
static afp_status fire_sample(afp_instance *inst) {
    char when[64];
    snprintf(when, sizeof when, "at sample k = %lld", inst->k);
    if (evaluate(inst, when) != AFP_OK) return AFP_ERROR;
    memcpy(inst->v + AFP_N_U, inst->y_next, AFP_N_Y * sizeof(double));
    memcpy(inst->xi, inst->xi_next, AFP_N_X * sizeof(double));
    return AFP_OK;
}

afp_status afp_do_step(afp_instance *inst, double t, double h) {
    double dt = inst->v[AFP_N_U + AFP_N_Y];
    double tol = 1e-9 * dt;
    if (inst->mode != MODE_STEP) {
        afp_log(inst, AFP_ERROR, "do step: not in step mode (initialization not finished?)");
        return AFP_ERROR;
    }
    if (!(h >= 0.0) || !isfinite(t)) {
        afp_log(inst, AFP_ERROR, "do step: invalid communication step t = %g, h = %g", t, h);
        return AFP_ERROR;
    }
    if (fabs(t - inst->time) > tol + 4.0 * 2.2204460492503131e-16 * fabs(t)) {
        afp_log(inst, AFP_ERROR,
                "communication point t = %.17g does not match the FMU time %.17g", t,
                inst->time);
        return AFP_ERROR;
    }
    inst->time = t; /* adopt the master's rounding of the same instant */
    while ((double)inst->k * dt < t + h - tol) {
        afp_status status = fire_sample(inst);
        if (status != AFP_OK) {
            inst->mode = MODE_BROKEN;
            return status;
        }
        inst->k += 1;
    }
    inst->time = t + h;
    return AFP_OK;
}

size_t afp_state_size(void) {
    return sizeof(afp_state_header) + sizeof(double) + sizeof(long long) +
           (AFP_N_V + AFP_N_X) * sizeof(double);
}

void afp_state_save(const afp_instance *inst, unsigned char *blob) {
    afp_state_header header = {AFP_STATE_MAGIC, AFP_STATE_FORMAT, guid_hash(), afp_state_size()};
    size_t at = 0;
    memcpy(blob + at, &header, sizeof header);
    at += sizeof header;
    memcpy(blob + at, &inst->time, sizeof inst->time);
    at += sizeof inst->time;
    memcpy(blob + at, &inst->k, sizeof inst->k);
    at += sizeof inst->k;
    memcpy(blob + at, inst->v, AFP_N_V * sizeof(double));
    at += AFP_N_V * sizeof(double);
    memcpy(blob + at, inst->xi, AFP_N_X * sizeof(double));
}

afp_status afp_state_check(const afp_instance *inst, const unsigned char *blob, size_t size) {
    afp_state_header header;
    if (!blob || size < sizeof header) {
        afp_log(inst, AFP_ERROR, "FMU state: %zu bytes is too short for a state", size);
        return AFP_ERROR;
    }
    memcpy(&header, blob, sizeof header);
    if (header.magic != AFP_STATE_MAGIC || header.format != AFP_STATE_FORMAT) {
        afp_log(inst, AFP_ERROR, "FMU state: not an afp-cosim state (bad magic or format)");
        return AFP_ERROR;
    }
    if (header.guid_hash != guid_hash()) {
        afp_log(inst, AFP_ERROR, "FMU state: belongs to another model (GUID hash differs)");
        return AFP_ERROR;
    }
    if (header.size != afp_state_size() || size < afp_state_size()) {
        afp_log(inst, AFP_ERROR, "FMU state: size %zu, expected %zu", size, afp_state_size());
        return AFP_ERROR;
    }
    return AFP_OK;
}

afp_status afp_state_load(afp_instance *inst, const unsigned char *blob, size_t size) {
    afp_status status = afp_state_check(inst, blob, size);
    if (status != AFP_OK) return status;
    size_t at = sizeof(afp_state_header);
    memcpy(&inst->time, blob + at, sizeof inst->time);
    at += sizeof inst->time;
    memcpy(&inst->k, blob + at, sizeof inst->k);
    at += sizeof inst->k;
    memcpy(inst->v, blob + at, AFP_N_V * sizeof(double));
    at += AFP_N_V * sizeof(double);
    memcpy(inst->xi, blob + at, AFP_N_X * sizeof(double));
    if (inst->mode == MODE_BROKEN) inst->mode = MODE_STEP;
    return AFP_OK;
}

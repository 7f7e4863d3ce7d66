/* The interface between the test models (one .c file each) and the FMI 2 / FMI 3 glue.
 *
 * A model defines `ModelData` (its variables; the first field is `double time`, kept by the
 * glue), and four functions the glue calls:
 *   model_instantiate(m, env)   once, after the start values are set (resources are readable)
 *   model_calc(m)               computed variables from states, parameters and inputs
 *   model_init(m, env)          at the end of initialisation
 *   model_step(m, t, h, env)    advance from t to t + h; may set env->terminate, env->end_time
 * The generated vars.h holds the variable table (value reference, type, field, count, in
 * which phases it may be set) and the start values, both from the model's Python spec.
 */
#ifndef TFMU_MODEL_H
#define TFMU_MODEL_H
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

typedef enum {
    T_F64, T_F32, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_I64, T_U64, T_BOOL, T_ENUM,
    T_STR, T_BIN, T_CLOCK
} VarType;

typedef char Str[128];
typedef struct {
    size_t size;
    uint8_t data[128];
} Bin;

enum { SET_INSTANTIATED = 1, SET_INIT = 2, SET_STEP = 4 };

typedef struct {
    unsigned vr;
    VarType type;
    size_t offset;
    size_t count;
    int settable; /* SET_* bits: the phases in which the standard allows setting it */
    const char *name;
} VarInfo;

typedef struct {
    void (*log)(void *inst, int status, const char *category, const char *message);
    void *inst;
    const char *resources; /* the resources folder, with a trailing '/' */
    int terminate;         /* set by model_step: the model asks to end the simulation */
    double end_time;       /* set by model_step when it ends before t + h */
    int early_allowed;     /* FMI 3: the importer allows returning early from doStep */
    int event_mode;        /* FMI 3: the importer uses event mode (eventModeUsed) */
    int early;             /* set by model_step: it returned early, at end_time */
    int event_needed;      /* set by model_step: an event to handle at end_time (event mode) */
    int pending_polls;     /* FMI 2: doStep reports fmi2Pending to this many status polls */
} Env;

/* model_step returns STEP_OK, STEP_FAIL (fmiError) or STEP_DISCARD (fmiDiscard, state kept) */
enum { STEP_OK = 0, STEP_FAIL = 1, STEP_DISCARD = 2 };

static inline void env_log(Env *env, int status, const char *category, const char *message) {
    if (env->log) env->log(env->inst, status, category, message);
}

/* The end of a step from t to `end` for a model that asks to end the simulation at t_end:
 * end itself, or t_end (the step cut there, the request set and logged) once it is reached. */
static inline double step_end_or_stop(Env *env, double end, double t_end, const char *message) {
    if (end >= t_end - 1e-9) {
        env->terminate = 1;
        env->end_time = t_end;
        env_log(env, 0, "logEvents", message);
        return t_end;
    }
    return end;
}
#endif

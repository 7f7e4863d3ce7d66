/* What the FMI 2 and FMI 3 glue share: phases, the variable lookup, reset and one step.
 * Included after the model and vars.h. */
#ifndef TFMU_GLUE_H
#define TFMU_GLUE_H
#include <stdlib.h>

typedef enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_EVENT, PH_TERMINATED } Phase;

static const VarInfo *find(unsigned vr) {
    for (size_t k = 0; k < N_VARS; k++)
        if (VARS[k].vr == vr) return &VARS[k];
    return NULL;
}

static int phase_bit(Phase p) {
    return p == PH_INSTANTIATED ? SET_INSTANTIATED : p == PH_INIT ? SET_INIT : SET_STEP;
}

#define FIELD(i, v) ((char *)&(i)->d + (v)->offset)

/* the resources folder as a path with a trailing '/' (a file:// URI loses its scheme) */
static void resources_folder(char *dst, size_t n, const char *location) {
    const char *loc = location ? location : "";
    if (strncmp(loc, "file://", 7) == 0) loc += 7;
    snprintf(dst, n, "%s%s", loc, (*loc && loc[strlen(loc) - 1] != '/') ? "/" : "");
}

/* start values again, then the model's instantiation: 0 on success */
static int glue_reset(ModelData *d, Env *env) {
    memset(d, 0, sizeof *d);
    vars_start(d);
    return model_instantiate(d, env);
}

/* one step from t to t + h: STEP_OK, STEP_DISCARD (the model refused the step, nothing
 * changed; the reason is logged), or STEP_FAIL with the reason in err */
static int glue_step(ModelData *d, Env *env, double t, double h, char *err, size_t n) {
    if (fabs(t - d->time) > 1e-9 * fmax(1.0, fabs(t))) {
        snprintf(err, n, "communication point %.17g is not the FMU's time %.17g", t, d->time);
        return STEP_FAIL;
    }
    env->terminate = 0;
    env->early = 0;
    env->event_needed = 0;
    env->pending_polls = 0;
    env->end_time = t + h;
    ModelData before = *d;
    int r = model_step(d, t, h, env);
    if (r == STEP_DISCARD) {
        *d = before;
        return STEP_DISCARD;
    }
    if (r) {
        snprintf(err, n, "the model failed");
        return STEP_FAIL;
    }
    d->time = env->end_time;
    return STEP_OK;
}
#endif

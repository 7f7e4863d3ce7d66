/* Status handling: x integrates 1 (so x equals the FMU's own time) and `pieces` counts the
 * doStep calls it completed. A step longer than h_max is refused (Discard, nothing changed,
 * fmi2Terminated false); pending_polls > 0 makes every FMI 2 step asynchronous (fmi2Pending,
 * then that many fmi2GetStatus polls answer Pending); early_every > 0 returns early from an
 * FMI 3 doStep at every multiple of it inside the step, if the importer allowed early return
 * (ignore_allowed: also when it did not, a misbehaving FMU). */
typedef struct {
    double time;
    double x;
    int32_t pieces;
    double h_max;
    int32_t pending_polls;
    double early_every;
    bool ignore_allowed;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { (void)m; }
static int model_init(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    if (h > m->h_max * (1 + 1e-12)) {
        env_log(env, 2, "logStatusDiscard", "step size exceeds h_max: discarded");
        return STEP_DISCARD;
    }
    double end = t + h;
    if (m->early_every > 0 && (env->early_allowed || m->ignore_allowed)) {
        double next = (floor(t / m->early_every + 1e-9) + 1) * m->early_every;
        if (next < end - 1e-9) {
            end = next;
            env->early = 1;
            env->end_time = end;
        }
    }
    m->x += end - t;
    m->pieces++;
    env->pending_polls = m->pending_polls;
    return STEP_OK;
}

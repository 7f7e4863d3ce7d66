/* A time-based periodic input clock `tick` (constant interval 0.5 s, FMI 3 only) and the
 * clocked Int32 `ticks` counting its activations. In event mode (eventModeUsed) the importer
 * activates the clock (fmi3SetClock) and `ticks` counts in fmi3UpdateDiscreteStates; without
 * event mode the FMU ticks its own clock inside doStep: ticks at 0.5, 1.0, ... in (0, t]. */
#define MODEL_HAS_EVENTS 1
typedef struct {
    double time;
    bool tick;
    int32_t ticks;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { (void)m; }
static int model_init(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_event(ModelData *m, Env *env) {
    (void)env;
    if (m->tick) m->ticks++;
}
static int model_step(ModelData *m, double t, double h, Env *env) {
    if (!env->event_mode) m->ticks = (int32_t)floor((t + h) / 0.5 + 1e-9);
    return 0;
}

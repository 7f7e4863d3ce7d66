/* A time-based periodic clock `tick` (interval 0.5 s, FMI 3 only) and the clocked Int32
 * `ticks` it counts. Without event mode the FMU ticks its own clock inside doStep. */
typedef struct {
    double time;
    bool tick;
    int32_t ticks;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { (void)m; }
static int model_init(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)env;
    /* ticks at 0.5, 1.0, ... within (t, t + h] */
    m->ticks = (int32_t)floor((t + h) / 0.5 + 1e-9);
    return 0;
}

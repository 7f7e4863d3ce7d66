/* A stair: the Int32 counter rises by one at every full second; at t_end (a parameter, 9 s)
 * the model asks to end the simulation (FMI 2: fmi2Discard with fmi2Terminated; FMI 3:
 * terminateSimulation), having completed the step that reached t_end. */
typedef struct {
    double time;
    int32_t counter;
    double t_end;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { (void)m; }
static int model_init(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    double end = step_end_or_stop(env, t + h, m->t_end, "t_end reached: requesting to terminate");
    m->counter = (int32_t)floor(end + 1e-9) + 1;
    return 0;
}

/* A ramp: the Float64 output `level` is the time its step ended at; at t_end (a parameter)
 * the model asks to end the simulation (FMI 2: fmi2Discard with fmi2Terminated; FMI 3:
 * terminateSimulation), its last step cut short when t_end falls inside it. Float64 ports
 * only: an FMU's stop request through the native stepping kernel. */
typedef struct {
    double time;
    double level;
    double t_end;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { (void)m; }
static int model_init(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    double end = step_end_or_stop(env, t + h, m->t_end, "ramp at t_end: requesting to terminate");
    m->level = end;
    return 0;
}

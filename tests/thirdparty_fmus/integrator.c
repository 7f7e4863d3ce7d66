/* der(x) = gain * u with the gain read from resources/gain.txt at instantiation (explicit
 * Euler with the communication step). Output x depends on the state only; du = gain u and
 * sum = x + u depend on the input (direct feedthrough, sum with state): both timings. */
typedef struct {
    double time;
    double u;
    double x;
    double du;
    double sum;
    double gain;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) {
    char path[4096];
    snprintf(path, sizeof path, "%sgain.txt", env->resources);
    FILE *f = fopen(path, "r");
    if (!f || fscanf(f, "%lf", &m->gain) != 1) {
        char text[4200];
        snprintf(text, sizeof text, "cannot read the gain from %s", path);
        env_log(env, 3, "logStatusError", text);
        if (f) fclose(f);
        return 1;
    }
    fclose(f);
    return 0;
}
static void model_calc(ModelData *m) {
    m->du = m->gain * m->u;
    m->sum = m->x + m->u;
}
static int model_init(ModelData *m, Env *env) { (void)env; model_calc(m); return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)t, (void)env;
    m->x += h * m->gain * m->u;
    model_calc(m);
    return 0;
}

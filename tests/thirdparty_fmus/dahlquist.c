/* Dahlquist's test equation der(x) = -k x, explicit Euler with the communication step
 * (the Reference-FMUs model): x_{n+1} = x_n + h (-k x_n). No inputs: x depends on the state. */
typedef struct {
    double time;
    double x;
    double der_x;
    double k;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { m->der_x = -m->k * m->x; }
static int model_init(ModelData *m, Env *env) { (void)env; model_calc(m); return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)t, (void)env;
    model_calc(m);
    m->x += h * m->der_x;
    return 0;
}

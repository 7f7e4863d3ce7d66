/* A bouncing ball: der(h) = v, der(v) = -g; at contact (h <= 0 while falling) v := -e v,
 * h := 0 (an event, logged under logEvents). Fixed internal Euler steps of at most 1 ms so
 * the result does not depend on the communication step's multiple of it. */
typedef struct {
    double time;
    double h;
    double v;
    double g;
    double e;
    double v_min;
    double der_v;
    int32_t bounces;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) { m->der_v = -m->g; }
static int model_init(ModelData *m, Env *env) { (void)env; model_calc(m); return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    int n = (int)ceil(h / 1e-3 - 1e-9);
    double dt = h / n;
    for (int i = 0; i < n; i++) {
        if (m->h <= 0 && m->v == 0) break; /* at rest on the ground */
        m->h += dt * m->v;
        m->v -= dt * m->g;
        if (m->h <= 0 && m->v < 0) {
            m->h = 0;
            m->v = -m->e * m->v;
            if (m->v < m->v_min) m->v = 0; /* comes to rest */
            m->bounces += 1;
            char text[80];
            snprintf(text, sizeof text, "bounce %d at t = %.3f s", (int)m->bounces, t + (i + 1) * dt);
            env_log(env, 0, "logEvents", text);
        }
    }
    model_calc(m);
    return 0;
}

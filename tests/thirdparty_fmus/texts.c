/* String and Binary ports: str_out = str_in followed by str_par (direct feedthrough); label
 * = "step <n>" after n steps (a state: depends on no input); FMI 3 also bin_out = bin_in
 * reversed, then one byte holding its length (direct feedthrough). */
typedef struct {
    double time;
    Str str_in, str_par, str_out, label;
    Bin bin_in, bin_out;
    int32_t steps;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) {
    size_t a = strlen(m->str_in);
    size_t b = strnlen(m->str_par, sizeof(Str) - 1 - (a < sizeof(Str) - 1 ? a : sizeof(Str) - 1));
    memcpy(m->str_out, m->str_in, a);
    memcpy(m->str_out + a, m->str_par, b);
    m->str_out[a + b] = 0;
    size_t n = m->bin_in.size < sizeof m->bin_out.data - 1 ? m->bin_in.size : sizeof m->bin_out.data - 1;
    for (size_t k = 0; k < n; k++) m->bin_out.data[k] = m->bin_in.data[n - 1 - k];
    m->bin_out.data[n] = (uint8_t)n;
    m->bin_out.size = n + 1;
}
static int model_init(ModelData *m, Env *env) {
    (void)env;
    snprintf(m->label, sizeof m->label, "step %d", (int)m->steps);
    return 0;
}
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)t, (void)h, (void)env;
    m->steps++;
    snprintf(m->label, sizeof m->label, "step %d", (int)m->steps);
    return 0;
}

/* A linear state-space model with array variables: der(x) = A x + B u, y = C x (explicit
 * Euler with the communication step). n (states) is a structural parameter fixed at 3. */
#define NX 3
#define NU 2
#define NY 2
typedef struct {
    double time;
    uint64_t n;
    double A[NX * NX];
    double B[NX * NU];
    double C[NY * NX];
    double x0[NX];
    double u[NU];
    double x[NX];
    double y[NY];
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) {
    for (int i = 0; i < NY; i++) {
        double s = 0;
        for (int j = 0; j < NX; j++) s += m->C[i * NX + j] * m->x[j];
        m->y[i] = s;
    }
}
static int model_init(ModelData *m, Env *env) {
    (void)env;
    memcpy(m->x, m->x0, sizeof m->x);
    model_calc(m);
    return 0;
}
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)t, (void)env;
    double dx[NX];
    for (int i = 0; i < NX; i++) {
        double s = 0;
        for (int j = 0; j < NX; j++) s += m->A[i * NX + j] * m->x[j];
        for (int j = 0; j < NU; j++) s += m->B[i * NU + j] * m->u[j];
        dx[i] = s;
    }
    for (int i = 0; i < NX; i++) m->x[i] += h * dx[i];
    model_calc(m);
    return 0;
}

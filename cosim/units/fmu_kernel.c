/* One instant of a run of FMU units in C: for each unit, in the scheduler's order, the
 * connected inputs copied from the other units' output buffers, fmiSet, the direct outputs
 * got before the step, fmiDoStep, the other outputs got after it. The same calls in the same
 * order, on the same input and direct-output arrays, as cosim/units/fmu.py makes from Python
 * (see fmu_kernel.py).
 *
 * Every unit has two output buffers: `cur` holds the outputs of its last step, the other its
 * outputs before that (the scheduler's prev_outputs). A step writes into the other one and
 * then flips `cur`. A copy reads the source's `cur` buffer or the previous one, as the
 * scheduler's read rule decided for that connection (which: 0 current, 1 previous).
 *
 * The first call that does not return OK or Warning (or an FMI 3 doStep asking to end the
 * simulation or returning early) stops the loop: the unit's index is returned, with the phase and the status,
 * and Python finishes that instant as the Python path would (errors with the FMU's log,
 * a requested stop). Built with the system C compiler on first use (cosim.native).
 */
#include <stdbool.h>
#include <stddef.h>

typedef unsigned int vr_t;

typedef int (*set2_t)(void *, const vr_t *, size_t, const double *);
typedef int (*get2_t)(void *, const vr_t *, size_t, double *);
typedef int (*step2_t)(void *, double, double, int);
typedef int (*set3_t)(void *, const vr_t *, size_t, const double *, size_t);
typedef int (*get3_t)(void *, const vr_t *, size_t, double *, size_t);
typedef int (*step3_t)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    long src;     /* index of the source unit in this run */
    long which;   /* 0: its current buffer, 1: its previous one */
    long src_off; /* first element in the source's output buffer */
    long dst_off; /* first element in the destination's input array */
    long len;
} copy_t;

typedef struct {
    void *c;
    long version; /* 2 or 3 */
    void *set, *get, *step;
    const vr_t *in_vr;
    long n_in, nv_in; /* value references, values (an FMI 3 array has several per reference) */
    double *in_val;
    long do_set; /* the unit has connected inputs: the Python path calls set_inputs */
    const vr_t *d_vr;
    long n_d, nv_d; /* outputs got before the step (direct feedthrough) into d_val */
    double *d_val;
    const vr_t *a_vr;
    long n_a, nv_a; /* outputs got after the step, stored after the direct ones */
    double *buf[2];
    long cur;
    const copy_t *copies;
    long n_copies;
    bool event, terminate, early; /* FMI 3 doStep results */
    double last;
} unit_t;

enum { PHASE_SET = 1, PHASE_GET_DIRECT = 2, PHASE_STEP = 3, PHASE_GET_AFTER = 4 };

static int set_in(unit_t *x) {
    if (x->version == 2) return ((set2_t)x->set)(x->c, x->in_vr, (size_t)x->n_in, x->in_val);
    return ((set3_t)x->set)(x->c, x->in_vr, (size_t)x->n_in, x->in_val, (size_t)x->nv_in);
}

static int get_out(unit_t *x, const vr_t *vr, long n, long nv, double *out) {
    if (x->version == 2) return ((get2_t)x->get)(x->c, vr, (size_t)n, out);
    return ((get3_t)x->get)(x->c, vr, (size_t)n, out, (size_t)nv);
}

static int do_step(unit_t *x, double t, double h) {
    if (x->version == 2) return ((step2_t)x->step)(x->c, t, h, 1);
    return ((step3_t)x->step)(x->c, t, h, false, &x->event, &x->terminate, &x->early, &x->last);
}

/* Step units[0..n) at t by h. Returns -1 when all stepped, else the index of the unit whose
 * call failed (or asked to stop), with *phase and *status set; units before it stepped. */
long step_units(unit_t *units, long n, double t, double h, long *phase, long *status) {
    for (long i = 0; i < n; i++) {
        unit_t *x = &units[i];
        for (long k = 0; k < x->n_copies; k++) {
            const copy_t *cp = &x->copies[k];
            const unit_t *s = &units[cp->src];
            const double *from = s->buf[cp->which ? 1 - s->cur : s->cur] + cp->src_off;
            double *to = x->in_val + cp->dst_off;
            for (long j = 0; j < cp->len; j++) to[j] = from[j];
        }
        int st;
        if (x->do_set && (st = set_in(x)) > 1) {
            *phase = PHASE_SET, *status = st;
            return i;
        }
        double *out = x->buf[1 - x->cur];
        if (x->n_d) {
            if ((st = get_out(x, x->d_vr, x->n_d, x->nv_d, x->d_val)) > 1) {
                *phase = PHASE_GET_DIRECT, *status = st;
                return i;
            }
            for (long j = 0; j < x->nv_d; j++) out[j] = x->d_val[j];
        }
        st = do_step(x, t, h);
        if (st > 1 || (x->version == 3 && (x->terminate || x->early))) {
            *phase = PHASE_STEP, *status = st;
            return i;
        }
        if (x->n_a && (st = get_out(x, x->a_vr, x->n_a, x->nv_a, out + x->nv_d)) > 1) {
            *phase = PHASE_GET_AFTER, *status = st;
            return i;
        }
        x->cur = 1 - x->cur;
    }
    return -1;
}

/* The same with its arguments in one struct (one ctypes argument per call: cheaper). */
typedef struct {
    unit_t *units;
    long n;
    double t, h;
    long phase, status;
} run_t;

long step_run(run_t *r) { return step_units(r->units, r->n, r->t, r->h, &r->phase, &r->status); }

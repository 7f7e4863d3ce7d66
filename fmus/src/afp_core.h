/* Model-independent core of the afp-cosim FMUs: one sampled step function and its state.
 *
 * The model (a CasADi step function y, xi_next = step(u, xi, p)) is known only to afp_core.c,
 * through the generated header afp_model.h. The FMI 2.0 and FMI 3.0 co-simulation wrappers
 * (fmi2_cs.c, fmi3_cs.c) see an opaque instance and the functions below, nothing else.
 *
 * Variables and value references (all float64):
 *   [0, n_u)                 inputs u           (causality input)
 *   [n_u, n_u + n_y)         outputs y          (causality output, hold between samples)
 *   [n_u + n_y, n_v)         parameters p       (p[0] = dt, the sample period, fixed)
 *   n_v                      time               (causality independent, read only)
 * The internal state xi and the sample counter k are not variables; they are part of the
 * FMU state (get/set/serialize) together with u, y, p and time.
 *
 * Sampling semantics: samples fire at t_k = k * dt, k = 0, 1, 2, ...  do_step(t, h) fires
 * every sample with t <= t_k < t + h (compared with a tolerance of 1e-9 * dt, so rounding of
 * k * dt neither skips nor repeats a sample); each sample evaluates
 * (y, xi) = step(u, xi, p) with the inputs currently set. With h == dt every do_step fires
 * exactly one sample, computed from the inputs at t.
 *
 * Initialization: outputs are valid from initialization mode on. Read in initialization mode
 * (after inputs or parameters were set) and at exit of initialization mode, they are computed
 * as by a sample at the start time from the inputs set and the initial state, which does not
 * advance; the first doStep fires that sample (the same values for the same inputs) and
 * commits the state.
 *
 * Status values are those of fmi2Status and fmi3Status (OK, Warning, Discard, Error, Fatal).
 */
#ifndef AFP_CORE_H
#define AFP_CORE_H

#include <stddef.h>

typedef enum { AFP_OK = 0, AFP_WARNING = 1, AFP_DISCARD = 2, AFP_ERROR = 3, AFP_FATAL = 4 } afp_status;

typedef void *(*afp_alloc_fn)(size_t count, size_t size);
typedef void (*afp_free_fn)(void *pointer);
/* Receives a complete message (already formatted). */
typedef void (*afp_log_fn)(void *env, const char *instance, afp_status status,
                           const char *category, const char *message);

typedef struct afp_instance afp_instance;

#if defined(__GNUC__)
#define AFP_PRINTF_LIKE __attribute__((format(printf, 3, 4)))
#else
#define AFP_PRINTF_LIKE
#endif

const char *afp_model_identifier(void);
const char *afp_guid(void);

/* NULL if the token does not match the GUID or memory is exhausted (reason logged). */
afp_instance *afp_new(const char *instance_name, const char *token, afp_alloc_fn alloc,
                      afp_free_fn free_fn, afp_log_fn log, void *log_env, int logging_on);
void afp_delete(afp_instance *inst);
void afp_set_logging(afp_instance *inst, int logging_on);
void afp_log(const afp_instance *inst, afp_status status, const char *fmt, ...) AFP_PRINTF_LIKE;
void *afp_alloc(const afp_instance *inst, size_t size);
void afp_free(const afp_instance *inst, void *pointer);

/* Lifecycle. */
afp_status afp_enter_initialization(afp_instance *inst, double start_time);
afp_status afp_exit_initialization(afp_instance *inst);
afp_status afp_terminate(afp_instance *inst);
void afp_reset(afp_instance *inst);

/* Values (float64 only). */
afp_status afp_get(afp_instance *inst, const unsigned int vr[], size_t n, double values[]);
afp_status afp_set(afp_instance *inst, const unsigned int vr[], size_t n, const double values[]);

/* Advance from t to t + h, firing the samples in [t, t + h). */
afp_status afp_do_step(afp_instance *inst, double t, double h);

/* FMU state: a self-describing byte blob (magic, format, GUID hash, size, then the values).
 * The in-memory FMU state and its serialized form are the same bytes. */
size_t afp_state_size(void);
void afp_state_save(const afp_instance *inst, unsigned char *blob);
afp_status afp_state_check(const afp_instance *inst, const unsigned char *blob, size_t size);
afp_status afp_state_load(afp_instance *inst, const unsigned char *blob, size_t size);

#endif

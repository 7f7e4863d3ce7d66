/* Every variable type: out = in + par for the numeric types (wrapping as C does for the
 * integer types), out = in xor par for Boolean, out = in for Enumeration; the lengths of the
 * String and Binary parameters are Int32 outputs. Outputs depend on the inputs only. */
typedef struct {
    double time;
    double f64_in, f64_par, f64_out;
    float f32_in, f32_par, f32_out;
    int8_t i8_in, i8_par, i8_out;
    uint8_t u8_in, u8_par, u8_out;
    int16_t i16_in, i16_par, i16_out;
    uint16_t u16_in, u16_par, u16_out;
    int32_t i32_in, i32_par, i32_out;
    uint32_t u32_in, u32_par, u32_out;
    int64_t i64_in, i64_par, i64_out;
    uint64_t u64_in, u64_par, u64_out;
    bool bool_in, bool_par, bool_out;
    int64_t enum_in, enum_out;
    Str str_par;
    Bin bin_par;
    int32_t str_len, bin_len;
} ModelData;

static int model_instantiate(ModelData *m, Env *env) { (void)m, (void)env; return 0; }
static void model_calc(ModelData *m) {
#define ADD(a) m->a##_out = m->a##_in + m->a##_par
    ADD(f64); ADD(f32); ADD(i8); ADD(u8); ADD(i16); ADD(u16); ADD(i32); ADD(u32); ADD(i64); ADD(u64);
#undef ADD
    m->bool_out = m->bool_in != m->bool_par;
    m->enum_out = m->enum_in;
    m->str_len = (int32_t)strlen(m->str_par);
    m->bin_len = (int32_t)m->bin_par.size;
}
static int model_init(ModelData *m, Env *env) { (void)env; model_calc(m); return 0; }
static int model_step(ModelData *m, double t, double h, Env *env) {
    (void)t, (void)h, (void)env;
    model_calc(m);
    return 0;
}

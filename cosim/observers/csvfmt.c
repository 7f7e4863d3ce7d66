/* Text of the recorder's CSV rows, byte for byte what Python writes (see csvtext.py).
 *
 * Every value is written into a fixed slot of SLOT bytes (its length beside it); join_rows()
 * then puts the slots of a block together as lines. A float64 is written as Python's repr():
 * the shortest decimal that reads back to the same double, the nearest one to it if several
 * are that short. It is found exactly with 128-bit integers for 1e-14 <= |x| < 2^53; a value
 * outside that range, or one this code cannot decide alone (an exact tie between two
 * candidates, a candidate on the rounding interval's bound), gets length 0 and Python's own
 * repr() fills the slot: every slot is either proven here or written by Python.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#define SLOT 32

typedef unsigned __int128 u128;

enum { KIND_FLOAT = 0, KIND_INT = 1, KIND_UINT = 2, KIND_BOOL = 3, KIND_TIME = 4 };

static int put_uint(uint64_t v, char *out)
{
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    for (int i = 0; i < n; i++)
        out[i] = tmp[n - 1 - i];
    return n;
}

static int put_int(int64_t v, char *out)
{
    if (v < 0) {
        out[0] = '-';
        return 1 + put_uint((uint64_t)0 - (uint64_t)v, out + 1);
    }
    return put_uint((uint64_t)v, out);
}

/* Exact decimal seconds of integer nanoseconds, as cosim.observers.recorder.format_time. */
static int put_time(int64_t t_ns, char *out)
{
    int n = 0;
    uint64_t a = t_ns < 0 ? (uint64_t)0 - (uint64_t)t_ns : (uint64_t)t_ns;
    if (t_ns < 0)
        out[n++] = '-';
    n += put_uint(a / 1000000000u, out + n);
    uint64_t frac = a % 1000000000u;
    if (frac) {
        char d[9];
        for (int i = 8; i >= 0; i--) {
            d[i] = (char)('0' + frac % 10);
            frac /= 10;
        }
        int last = 8;
        while (d[last] == '0')
            last--;
        out[n++] = '.';
        memcpy(out + n, d, (size_t)last + 1);
        n += last + 1;
    }
    return n;
}

/* Python's repr layout of digits (no trailing zeros) and decpt (value = 0.DIGITS x 10^decpt). */
static int layout(int neg, const char *dig, int nd, int decpt, char *out)
{
    int n = 0;
    if (neg)
        out[n++] = '-';
    if (decpt <= -4 || decpt > 16) {
        out[n++] = dig[0];
        if (nd > 1) {
            out[n++] = '.';
            memcpy(out + n, dig + 1, (size_t)nd - 1);
            n += nd - 1;
        }
        int e = decpt - 1;
        out[n++] = 'e';
        out[n++] = e < 0 ? '-' : '+';
        if (e < 0)
            e = -e;
        if (e < 10)
            out[n++] = '0';
        n += put_uint((uint64_t)e, out + n);
    } else if (decpt <= 0) {
        out[n++] = '0';
        out[n++] = '.';
        for (int i = 0; i < -decpt; i++)
            out[n++] = '0';
        memcpy(out + n, dig, (size_t)nd);
        n += nd;
    } else if (decpt < nd) {
        memcpy(out + n, dig, (size_t)decpt);
        n += decpt;
        out[n++] = '.';
        memcpy(out + n, dig + decpt, (size_t)(nd - decpt));
        n += nd - decpt;
    } else {
        memcpy(out + n, dig, (size_t)nd);
        n += nd;
        for (int i = 0; i < decpt - nd; i++)
            out[n++] = '0';
        out[n++] = '.';
        out[n++] = '0';
    }
    return n;
}

static u128 POW5[32];

static void init_pow5(void)
{
    if (POW5[0])
        return;
    u128 p = 1;
    for (int j = 0; j < 32; j++, p *= 5)
        POW5[j] = p;
}

/* repr(x) into out; 0 if Python must decide (see the file comment). */
static int put_double(double x, char *out)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int neg = (int)(bits >> 63);
    int biased = (int)((bits >> 52) & 0x7ff);
    uint64_t frac = bits & ((1ull << 52) - 1);
    if (biased == 0x7ff) {
        if (frac) {
            memcpy(out, "nan", 3);
            return 3;
        }
        memcpy(out, neg ? "-inf" : "inf", (size_t)(3 + neg));
        return 3 + neg;
    }
    if (biased == 0 && frac == 0) {
        memcpy(out, neg ? "-0.0" : "0.0", (size_t)(3 + neg));
        return 3 + neg;
    }
    if (biased == 0)
        return 0; /* subnormal */
    int e = biased - 1075; /* x = m 2^e */
    if (e > 0)
        return 0;
    if (fabs(x) < 1e-14)
        return 0;
    uint64_t m = frac | (1ull << 52);
    /* j: 17 or 18 significant digits at the scale 10^-j. 2^e2 <= |x| < 2^(e2+1), so
     * e10 = floor(e2 log10 2) is floor(log10 |x|) or one less; (n 78913) >> 18 is
     * floor(n log10 2) exactly for 0 <= n <= 1650, and floor(-y) = -floor(y) - 1 here. */
    int e2 = biased - 1023;
    int e10 = e2 >= 0 ? (e2 * 78913) >> 18 : -(((-e2) * 78913) >> 18) - 1;
    int j = 17 - e10;
    if (j < 0 || j > 31)
        return 0;
    int asym = frac == 0 && biased > 1; /* a power of two: the interval below is half as wide */
    u128 p5 = POW5[j];
    u128 lo_num = (u128)(4 * m - (asym ? 1 : 2)) * p5;
    u128 hi_num = (u128)(4 * m + 2) * p5;
    u128 x_num = (u128)(4 * m) * p5;
    int t = (2 - e) - j; /* the numbers are x 10^j 2^t */
    uint64_t lo, hi, q;
    int lo_exact = 1, hi_exact = 1, x_exact = 1, x_half = 0, x_above_half = 0;
    if (t <= 0) {
        lo = (uint64_t)(lo_num << -t);
        hi = (uint64_t)(hi_num << -t);
        q = (uint64_t)(x_num << -t);
    } else {
        u128 mask = ((u128)1 << t) - 1;
        u128 half = (u128)1 << (t - 1);
        lo = (uint64_t)(lo_num >> t);
        lo_exact = (lo_num & mask) == 0;
        lo += !lo_exact; /* ceiling */
        hi = (uint64_t)(hi_num >> t);
        hi_exact = (hi_num & mask) == 0;
        q = (uint64_t)(x_num >> t);
        u128 rem = x_num & mask;
        x_exact = rem == 0;
        x_half = rem == half;
        x_above_half = rem > half;
    }
    if (lo > hi)
        return 0;
    /* the coarsest unit P = 10^r with a multiple in [lo, hi] */
    uint64_t P = 1, lc = lo, hf = hi; /* ceil(lo / P), floor(hi / P): nested roundings compose */
    int r = 0;
    while (r < 18) {
        uint64_t lc10 = lc / 10 + (lc % 10 != 0), hf10 = hf / 10;
        if (lc10 > hf10)
            break;
        lc = lc10;
        hf = hf10;
        P *= 10;
        r++;
    }
    /* the multiple of P nearest to x = (q + rem / 2^t) */
    uint64_t down = q / P, a = q % P;
    int up_nearer, tie = 0;
    if (a == 0 && x_exact) {
        up_nearer = 0;
    } else if (2 * a + 2 <= P) {
        up_nearer = 0;
    } else if (2 * a >= P + 1) {
        up_nearer = 1;
    } else if (2 * a == P) {
        up_nearer = !x_exact;
        tie = x_exact;
    } else { /* 2a == P - 1: the fraction of x decides */
        up_nearer = x_above_half;
        tie = x_half;
    }
    if (tie)
        return 0;
    uint64_t c = down + (uint64_t)up_nearer;
    if (c * P < lo || c * P > hi) {
        c = up_nearer ? down : down + 1;
        if (c * P < lo || c * P > hi)
            return 0;
    }
    if ((c * P == lo && lo_exact) || (c * P == hi && hi_exact))
        return 0; /* on the bound: whether it reads back depends on round-half-even */
    while (c % 10 == 0) {
        c /= 10;
        r++;
    }
    char dig[24];
    int nd = put_uint(c, dig);
    return layout(neg, dig, nd, nd + r - j, out);
}

/* Format a (rows, width) block of one kind (row stride in bytes) into the slots of columns
 * col .. col + width - 1 of a (rows, ncols) slot table. */
void format_block(int kind, const char *base, long row_stride, long rows, long width,
                  char *slots, unsigned char *lens, long ncols, long col)
{
    init_pow5();
    for (long i = 0; i < rows; i++) {
        const char *row = base + i * row_stride;
        for (long k = 0; k < width; k++) {
            long cell = i * ncols + col + k;
            char *out = slots + cell * SLOT;
            int n = 0;
            switch (kind) {
            case KIND_FLOAT: n = put_double(((const double *)row)[k], out); break;
            case KIND_INT: n = put_int(((const int64_t *)row)[k], out); break;
            case KIND_UINT: n = put_uint(((const uint64_t *)row)[k], out); break;
            case KIND_BOOL: out[0] = ((const uint8_t *)row)[k] ? '1' : '0'; n = 1; break;
            case KIND_TIME: n = put_time(((const int64_t *)row)[k], out); break;
            default: n = 0;
            }
            lens[cell] = (unsigned char)n;
        }
    }
}

/* The lines of a (rows, ncols) slot table: fields joined by ',', each row ended by '\n'.
 * Returns the number of bytes written; out must hold rows * ncols * (SLOT + 1) + SLOT bytes
 * (each slot is copied whole, then the end moves by its length). */
long join_rows(long rows, long ncols, const char *slots, const unsigned char *lens, char *out)
{
    char *p = out;
    for (long i = 0; i < rows; i++) {
        for (long k = 0; k < ncols; k++) {
            long cell = i * ncols + k;
            if (k)
                *p++ = ',';
            memcpy(p, slots + cell * SLOT, SLOT);
            p += lens[cell];
        }
        *p++ = '\n';
    }
    return (long)(p - out);
}

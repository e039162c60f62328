/*
 * CSV text of a table of doubles, formatted by several threads, each value as
 * Python's repr writes it: the fewest significant digits that read back as the
 * same double and, of those, the closest to it (0.1, not 0.10000000000000001),
 * with a '.' for the decimal point whatever the process's locale.
 *
 * The digits come from Schubfach (R. Giulietti, "The Schubfach way to render
 * doubles", 2020), which finds them with three 64 x 128-bit products and no
 * trial parse: a few tens of nanoseconds a value, several times faster than
 * printf's "%.17g" (which `STYLE_PRINTF` still writes, for the benchmark's
 * comparison).  Its table of powers of ten, _powers_of_ten.h, is generated from
 * exact integers by generate_powers_of_ten.py.
 *
 * Formatting the digits is most of the cost of writing a result,
 * so `Result.write_csv` hands blocks of rows to `quadcosim_format_csv`, which
 * splits each block between threads.  It is loaded with ctypes; the Python
 * module it also forms carries no functions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <locale.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "_powers_of_ten.h"

/* The longest field and its separator: "-2.2250738585072014e-308," (repr and "%.17g" alike). */
#define MAX_FIELD 26

/* What `quadcosim_format_csv` writes: repr's digits, or printf's "%.17g" (the benchmark's yardstick). */
enum { STYLE_REPR, STYLE_PRINTF };

typedef struct {
    const double *data;
    int64_t rows, columns;
    char *text;
    int64_t length;
    int style;
    char decimal_point; /* the locale's, which snprintf uses */
} Part;

/* -- the shortest digits (Schubfach) ---------------------------------------------------------------- */

#define MASK_63 ((UINT64_C(1) << 63) - 1)
#define SIGNIFICAND_BITS 52
#define Q_MIN (-1074) /* the exponent of the subnormals: v = c 2^q */

/* floor(log10 2^q), floor(log10 (3/4) 2^q) and floor(log2 10^e), exact over the doubles' range
   (generate_powers_of_ten.py checks each against exact integers) */
static int floor_log10_pow2(int q) { return (int)((int64_t)q * INT64_C(661971961083) >> 41); }
static int floor_log10_three_quarters_pow2(int q) {
    return (int)(((int64_t)q * INT64_C(661971961083) - INT64_C(274743187321)) >> 41);
}
static int floor_log2_pow10(int e) { return (int)((int64_t)e * INT64_C(913124641741) >> 38); }

/* The high 64 bits of a b. */
static uint64_t multiply_high(uint64_t a, uint64_t b) {
#ifdef __SIZEOF_INT128__
    return (uint64_t)(((unsigned __int128)a * b) >> 64);
#else
    const uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    const uint64_t low = a0 * b0, cross1 = a0 * b1, cross2 = a1 * b0;
    const uint64_t middle = (low >> 32) + (cross1 & 0xffffffffu) + (cross2 & 0xffffffffu);
    return a1 * b1 + (cross1 >> 32) + (cross2 >> 32) + (middle >> 32);
#endif
}

/* g cp / 2^127 rounded to odd, for g = g1 2^63 + g0: its floor, made odd where it is not an integer, so that it
   compares with an even integer as the exact quotient does.  (The bits of g0 cp below 2^64 are never needed, which
   the paper proves for its g.) */
static uint64_t round_to_odd(uint64_t g1, uint64_t g0, uint64_t cp) {
    const uint64_t x1 = multiply_high(g0, cp), y0 = g1 * cp, y1 = multiply_high(g1, cp);
    const uint64_t z = (y0 >> 1) + x1;
    return (y1 + (z >> 63)) | (((z & MASK_63) + MASK_63) >> 63);
}

/* f without its trailing zeros, each one added to *e. */
static uint64_t strip_zeros(uint64_t f, int *e) {
    while (f % 10 == 0) { /* at most 16 times: f < 2^54 */
        f /= 10;
        ++*e;
    }
    return f;
}

/*
 * The digits f and exponent e of the shortest decimal f 10^e that rounds to the positive finite v and, of those,
 * the closest to v (ties to an even f).  v = c 2^q rounds from the interval between the midpoints to its
 * neighbours, ends included for an even c; scaled by 4 / 2^q that is [cbl, cbr] around cb = 4c.  With
 * k = floor(log10 2^q) the interval, 2^q wide, holds at least one multiple of 10^k and at most one of 10^(k+1):
 * the one multiple of 10^(k+1) if there is one, else the closer of s 10^k and (s+1) 10^k, s = floor(v / 10^k).
 */
static uint64_t shortest(double v, int *e) {
    uint64_t bits, c, cbl;
    int q, k;
    memcpy(&bits, &v, sizeof bits);
    const int biased = (int)(bits >> SIGNIFICAND_BITS);
    const uint64_t fraction = bits & ((UINT64_C(1) << SIGNIFICAND_BITS) - 1);
    if (biased) {
        c = fraction | UINT64_C(1) << SIGNIFICAND_BITS;
        q = biased - 1075;
    } else {
        c = fraction;
        q = Q_MIN;
    }
    if (-SIGNIFICAND_BITS <= q && q < 0 && (c >> -q) << -q == c) { /* an integer below 2^53: its own digits */
        *e = 0;
        return strip_zeros(c >> -q, e);
    }
    const uint64_t out = c & 1; /* an odd c excludes the interval's ends */
    const uint64_t cb = c << 2, cbr = cb + 2;
    if (fraction != 0 || biased <= 1) {
        cbl = cb - 2;
        k = floor_log10_pow2(q);
    } else { /* a power of two: the gap below it is half the gap above */
        cbl = cb - 1;
        k = floor_log10_three_quarters_pow2(q);
    }
    const int h = q + floor_log2_pow10(-k) + 2;
    const uint64_t g1 = POWERS_OF_TEN[k - K_MIN][0], g0 = POWERS_OF_TEN[k - K_MIN][1];
    const uint64_t vb = round_to_odd(g1, g0, cb << h), vbl = round_to_odd(g1, g0, cbl << h),
                   vbr = round_to_odd(g1, g0, cbr << h);
    const uint64_t s = vb >> 2;
    *e = k;
    if (s >= 10) { /* the multiples of 10^(k+1) on either side (for s < 10, the lower one is 0) */
        const uint64_t sp10 = 10 * (s / 10), tp10 = sp10 + 10;
        const int upin = vbl + out <= sp10 << 2, wpin = (tp10 << 2) + out <= vbr;
        if (upin != wpin) return strip_zeros(upin ? sp10 : tp10, e);
    }
    const uint64_t t = s + 1;
    const int uin = vbl + out <= s << 2, win = (t << 2) + out <= vbr;
    if (uin != win) return strip_zeros(uin ? s : t, e);
    const int64_t cmp = (int64_t)(vb - ((s + t) << 1)); /* 4v against the midpoint of s and t, scaled alike */
    return strip_zeros(cmp < 0 || (cmp == 0 && (s & 1) == 0) ? s : t, e);
}

/* The decimal digits of 0 .. 99, two by two. */
static const char DIGIT_PAIRS[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* The n digits of f (f < 10^n), into the n bytes that end at `end`. */
static void write_digits(char *end, uint64_t f, int n) {
    for (; n >= 2; n -= 2, f /= 100) memcpy(end -= 2, DIGIT_PAIRS + 2 * (f % 100), 2);
    if (n) *--end = (char)('0' + f);
}

static int count_digits(uint64_t f) {
    int n = 1;
    for (; f >= 10; f /= 10) n++; /* at most 17 */
    return n;
}

/* `value` as repr writes it, into p; its length. */
static int write_repr(char *p, double value) {
    char *start = p;
    int e;
    if (isnan(value)) { /* repr drops a NaN's sign */
        memcpy(p, "nan", 3);
        return 3;
    }
    if (signbit(value)) {
        *p++ = '-';
        value = -value;
    }
    if (isinf(value) || value == 0) {
        memcpy(p, value == 0 ? "0.0" : "inf", 3);
        return (int)(p - start) + 3;
    }
    const uint64_t f = shortest(value, &e);
    const int n = count_digits(f), decpt = n + e; /* value = 0.d1 d2 ... dn 10^decpt */
    if (-4 < decpt && decpt <= 16) { /* repr's fixed notation */
        if (decpt <= 0) { /* 0.000ddd */
            memcpy(p, "0.0000", (size_t)(2 - decpt));
            p += 2 - decpt;
            write_digits(p += n, f, n);
        } else if (decpt >= n) { /* ddd000.0 */
            write_digits(p += n, f, n);
            memset(p, '0', (size_t)(decpt - n));
            p += decpt - n;
            memcpy(p, ".0", 2);
            p += 2;
        } else { /* ddd.ddd: the digits, then the first decpt moved left of the point */
            write_digits(p + n + 1, f, n);
            memmove(p, p + 1, (size_t)decpt);
            p[decpt] = '.';
            p += n + 1;
        }
    } else { /* d.ddde+XX: at least two digits of exponent */
        const int exponent = decpt - 1, magnitude = exponent < 0 ? -exponent : exponent;
        write_digits(p + n + 1, f, n);
        p[0] = p[1];
        p[1] = '.';
        p += n > 1 ? n + 1 : 1;
        *p++ = 'e';
        *p++ = exponent < 0 ? '-' : '+';
        if (magnitude >= 100) *p++ = (char)('0' + magnitude / 100);
        memcpy(p, DIGIT_PAIRS + 2 * (magnitude % 100), 2);
        p += 2;
    }
    return (int)(p - start);
}

/* -- the table -------------------------------------------------------------------------------------- */

/* `value` as printf's "%.17g" with a '.' whatever the locale's decimal point; its length. */
static int write_printf(char *p, double value, char decimal_point) {
    const int n = snprintf(p, MAX_FIELD, "%.17g", value);
    if (decimal_point != '.') {
        for (int i = 0; i < n; i++) {
            if (p[i] == decimal_point) p[i] = '.';
        }
    }
    return n;
}

static void *format_part(void *argument) {
    Part *part = argument;
    char *p = part->text;
    for (int64_t r = 0; r < part->rows; r++) {
        for (int64_t c = 0; c < part->columns; c++) {
            const double value = part->data[r * part->columns + c];
            if (part->style == STYLE_REPR) {
                p += write_repr(p, value);
            } else if (isnan(value)) { /* C prints NaN's sign bit; Python's "%g" does not */
                memcpy(p, "nan", 3);
                p += 3;
            } else {
                p += write_printf(p, value, part->decimal_point);
            }
            *p++ = c + 1 < part->columns ? ',' : '\n';
        }
    }
    part->length = p - part->text;
    return NULL;
}

/* The bytes per value that the text buffer of `quadcosim_format_csv` must allow. */
__attribute__((visibility("default"))) int64_t quadcosim_csv_field_width(void) { return MAX_FIELD; }

/*
 * Format `rows` rows of `columns` values from `data` (row-major) into `text`,
 * which holds at least rows * columns * MAX_FIELD bytes, with up to `threads`
 * threads, in `style` (STYLE_*).  Returns the length of the text, or -1 if
 * memory ran out.
 */
__attribute__((visibility("default"))) int64_t quadcosim_format_csv(const double *data, int64_t rows,
                                                                    int64_t columns, int64_t style,
                                                                    int64_t threads, char *text) {
    Part *parts;
    pthread_t *ids;
    char *running;
    int64_t length = 0, per;
    const char *decimal = localeconv()->decimal_point;
    if (threads > rows) threads = rows;
    if (threads < 1) threads = 1;
    per = (rows + threads - 1) / threads;
    parts = calloc((size_t)threads, sizeof *parts);
    ids = calloc((size_t)threads, sizeof *ids);
    running = calloc((size_t)threads, 1);
    if (!parts || !ids || !running) {
        free(parts);
        free(ids);
        free(running);
        return -1;
    }
    for (int64_t i = 0; i < threads; i++) {
        int64_t first = i * per < rows ? i * per : rows, last = first + per < rows ? first + per : rows;
        parts[i] = (Part){data + first * columns, last - first, columns, text + first * columns * MAX_FIELD, 0,
                          (int)style, decimal[0] && !decimal[1] ? decimal[0] : '.'};
        /* part 0 is formatted by this thread, as is any part no thread could be started for */
        running[i] = i > 0 && pthread_create(&ids[i], NULL, format_part, &parts[i]) == 0;
    }
    for (int64_t i = 0; i < threads; i++) {
        if (!running[i]) format_part(&parts[i]);
    }
    for (int64_t i = 0; i < threads; i++) {
        if (running[i]) pthread_join(ids[i], NULL);
    }
    /* each part starts no earlier than the text before it ends */
    for (int64_t i = 0; i < threads; i++) {
        memmove(text + length, parts[i].text, (size_t)parts[i].length);
        length += parts[i].length;
    }
    free(parts);
    free(ids);
    free(running);
    return length;
}

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_csv_writer",
    "CSV formatting of a result table in C; loaded with ctypes by orchestrator.result (see _csv_writer.c).", -1, NULL,
};

PyMODINIT_FUNC PyInit__csv_writer(void) { return PyModule_Create(&module); }

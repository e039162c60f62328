/*
 * CSV text of a table of doubles, formatted by several threads with a '.' for
 * the decimal point whatever the process's locale: each value of the first
 * `shortest` columns (the time) in the fewest significant digits that read
 * back as the same double (0.1, not 0.10000000000000001), each other value as
 * printf's "%.17g", which reads back exactly too.  The fewest digits cost a
 * parse of each candidate (strtod): three times the time of "%.17g", for a
 * noisy signal that needs 16 or 17 digits anyway.
 *
 * Formatting the digits is most of the cost of writing a result,
 * so `Result.write_csv` hands blocks of rows to `quadcosim_format_csv`, which
 * splits each block between threads.  It is loaded with ctypes; the Python
 * module it also forms carries no functions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <float.h>
#include <locale.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The longest "%.17g" of a double ("-2.2250738585072014e-308") and a separator. */
#define MAX_FIELD 26

typedef struct {
    const double *data;
    int64_t rows, columns;
    char *text;
    int64_t length;
    int64_t shortest;   /* the leading columns written in their fewest digits */
    char decimal_point; /* the locale's, which snprintf and strtod use */
} Part;

/* The locale's decimal point in p[0 .. n) made a '.'. */
static void point(char *p, int n, char decimal_point) {
    if (decimal_point == '.') return;
    for (int i = 0; i < n; i++) {
        if (p[i] == decimal_point) p[i] = '.';
    }
}

/* `value` into p in the fewest digits that read back as it; its length.
 * A normal double needs 15 at most where fewer would do ("%g" drops the zeros), so 16 is tried first:
 * a simulated value needs 16 or 17 about equally often.  A subnormal one may need any number. */
static int write_shortest(char *p, double value, char decimal_point) {
    int n = 0;
    if (value != 0 && fabs(value) < DBL_MIN) {
        for (int digits = 1; digits <= 17; digits++) {
            n = snprintf(p, MAX_FIELD, "%.*g", digits, value);
            if (strtod(p, NULL) == value) break;
        }
    } else {
        n = snprintf(p, MAX_FIELD, "%.16g", value);
        if (strtod(p, NULL) != value) {
            n = snprintf(p, MAX_FIELD, "%.17g", value);
        } else {
            char fewer[MAX_FIELD];
            int m = snprintf(fewer, MAX_FIELD, "%.15g", value);
            if (strtod(fewer, NULL) == value) {
                memcpy(p, fewer, (size_t)m);
                n = m;
            }
        }
    }
    point(p, n, decimal_point);
    return n;
}

static void *format_part(void *argument) {
    Part *part = argument;
    char *p = part->text;
    for (int64_t r = 0; r < part->rows; r++) {
        for (int64_t c = 0; c < part->columns; c++) {
            double value = part->data[r * part->columns + c];
            if (isnan(value)) { /* C prints NaN's sign bit; Python's "%g" does not */
                memcpy(p, "nan", 3);
                p += 3;
            } else if (c < part->shortest) {
                p += write_shortest(p, value, part->decimal_point);
            } else {
                int n = snprintf(p, MAX_FIELD, "%.17g", value);
                point(p, n, part->decimal_point);
                p += n;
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
 * threads, the first `shortest` columns in their fewest digits.  Returns the
 * length of the text, or -1 if memory ran out.
 */
__attribute__((visibility("default"))) int64_t quadcosim_format_csv(const double *data, int64_t rows,
                                                                    int64_t columns, int64_t shortest,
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
                          shortest, decimal[0] && !decimal[1] ? decimal[0] : '.'};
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

/*
 * CSV text of a table of doubles, each value as printf's "%.17g" (enough
 * digits to read back the same double), formatted by several threads.
 *
 * Formatting 17 significant digits is most of the cost of writing a result,
 * so `Result.write_csv` hands blocks of rows to `quadcosim_format_csv`, which
 * splits each block between threads.  It is loaded with ctypes; the Python
 * module it also forms carries no functions.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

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
} Part;

static void *format_part(void *argument) {
    Part *part = argument;
    char *p = part->text;
    for (int64_t r = 0; r < part->rows; r++) {
        for (int64_t c = 0; c < part->columns; c++) {
            double value = part->data[r * part->columns + c];
            if (isnan(value)) { /* C prints NaN's sign bit; Python's "%.17g" does not */
                memcpy(p, "nan", 3);
                p += 3;
            } else {
                p += snprintf(p, MAX_FIELD, "%.17g", value);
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
 * threads.  Returns the length of the text, or -1 if memory ran out.
 */
__attribute__((visibility("default"))) int64_t quadcosim_format_csv(const double *data, int64_t rows,
                                                                    int64_t columns, int64_t threads, char *text) {
    Part *parts;
    pthread_t *ids;
    char *running;
    int64_t length = 0, per;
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
        parts[i] = (Part){data + first * columns, last - first, columns, text + first * columns * MAX_FIELD, 0};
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

/*
 * The pythonfmu FMUs' binary: the fast path (see status_shim.c).  Once initialisation has ended, the value of
 * every variable lives in buffers that the Python instance shares (`QuadcosimSlave._shim_*` in fmus/slave.py),
 * so that a step costs one or two calls into Python.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shim.h"

void fast_detach(Fast *f) {
    if (f->slave) {
        PythonCall call = python_enter();
        if (f->exchange) py.decref(f->exchange);
        py.decref(f->slave);
        python_leave(call);
    }
    free(f->slot);
    free(f->reals);
    free(f->integers);
    free(f->booleans);
    memset(f, 0, sizeof *f);
}

/* The instance last created in this thread, removed from NEW_SLAVES; a new reference or NULL. */
static PyObject *take_new_slave(void) {
    PyObject *slaves = py.sys_get(NEW_SLAVES), *slave;
    if (!slaves) return NULL;
    slave = py.call_method(slaves, "pop", "(kO)", py.thread_ident(), py.none);
    if (slave == py.none) {
        py.decref(slave);
        return NULL;
    }
    return slave;
}

/* Before pythonfmu creates an instance: no earlier one may be taken for it. */
void fast_expect(void) {
    PyObject *stale;
    PythonCall call = python_enter();
    stale = take_new_slave();
    if (stale) py.decref(stale);
    python_leave(call);
}

/* Lay out the buffers as `QuadcosimSlave._shim_layout` says; 0 if it says nonsense or memory is short. */
static int fast_lay_out(Fast *f, const unsigned int *refs, size_t n_refs) {
    size_t size[GROUPS], offset[GROUPS] = {0}, total = 0, g, i, k = GROUPS;
    if (n_refs < GROUPS) return 0;
    for (g = 0; g < GROUPS; g++) total += size[g] = refs[g];
    if (n_refs != GROUPS + total + size[1]) return 0;
    f->eager = 1;
    for (i = GROUPS; i < GROUPS + total; i++)
        if (refs[i] + 1 > f->n_slots) f->n_slots = refs[i] + 1;
    offset[1] = size[0];
    offset[2] = size[0] + size[1]; /* the Real groups share one buffer */
    f->slot = calloc(f->n_slots ? f->n_slots : 1, sizeof *f->slot);
    f->reals = calloc(offset[2] + size[2] + 1, sizeof *f->reals);
    f->integers = calloc(size[3] + 1, sizeof *f->integers);
    f->booleans = calloc(size[4] + 1, sizeof *f->booleans);
    if (!f->slot || !f->reals || !f->integers || !f->booleans) return 0;
    f->n_inputs = size[0];
    for (g = 0; g < GROUPS; g++)
        for (i = 0; i < size[g]; i++, k++) {
            Slot *slot = &f->slot[refs[k]];
            slot->group = (unsigned char)(g + 1);
            slot->index = (unsigned int)(offset[g] + i);
            if (g == 1) slot->feedthrough = refs[GROUPS + total + i] != 0;
        }
    return 1;
}

/* Take the instance pythonfmu just created and share the value buffers with it. */
void fast_attach(Fast *f) {
    PyObject *slave, *layout = NULL, *reals = NULL, *integers = NULL, *booleans = NULL, *done = NULL;
    long bytes;
    size_t n_reals, n_integers, n_booleans;
    const unsigned int *refs;
    PythonCall call = python_enter();
    int failed = 0;
    slave = take_new_slave();
    if (!slave) goto out;
    f->slave = slave;
    python_take_turns();
    layout = py.call_method(slave, "_shim_layout", NULL);
    if (!layout) goto fail;
    refs = (const unsigned int *)py.bytes_data(layout);
    bytes = py.bytes_size(layout);
    if (!refs || bytes < 0 || !fast_lay_out(f, refs, (size_t)bytes / sizeof *refs)) goto fail;
    n_reals = (size_t)refs[0] + refs[1] + refs[2];
    n_integers = refs[3];
    n_booleans = refs[4];
    reals = py.memory_view((char *)f->reals, (long)(n_reals * sizeof *f->reals), PYBUF_WRITE);
    integers = py.memory_view((char *)f->integers, (long)(n_integers * sizeof *f->integers), PYBUF_WRITE);
    booleans = py.memory_view((char *)f->booleans, (long)(n_booleans * sizeof *f->booleans), PYBUF_WRITE);
    if (!reals || !integers || !booleans) goto fail;
    done = py.call_method(slave, "_shim_attach", "(OOO)", reals, integers, booleans);
    if (!done) goto fail;
    f->exchange = py.get_attribute(slave, "_shim_exchange");
    if (!f->exchange) goto fail;
    goto out;
fail:
    py.print_error();
    failed = 1;
out:
    if (done) py.decref(done);
    if (reals) py.decref(reals);
    if (integers) py.decref(integers);
    if (booleans) py.decref(booleans);
    if (layout) py.decref(layout);
    python_leave(call);
    if (failed) fast_detach(f);
}

/* One call of _shim_exchange; its answer bits, or -1 after a Python exception. */
int fast_exchange(Shim *s, int what, double t, double h) {
    Fast *f = &s->fast;
    PyObject *answer;
    long bits;
    PythonCall call;
    int flags = 0;
    size_t i;
    if (what & EXCHANGE_STEP) { /* only a step checks its inputs */
        for (i = 0; i < f->n_inputs && isfinite(f->reals[i]); i++) continue;
        if (i == f->n_inputs) flags |= FLAG_INPUTS_FINITE;
    }
    call = python_enter();
    answer = py.call_function(f->exchange, "(iddi)", what, t, h, flags);
    if (!answer) {
        py.print_error();
        python_leave(call);
        return -1;
    }
    bits = py.as_long(answer);
    py.decref(answer);
    python_leave(call);
    if (bits & ANSWER_LOGGED) pass_on_messages(s->component);
    return (int)bits;
}

/* Before a call that is forwarded: it may change any value. */
void fast_leave(Shim *s) {
    s->fast.direct_valid = s->fast.through_valid = s->fast.parameters_valid = 0;
}

void fast_follow_state(Shim *s) {
    int bits;
    s->fast.stepping = 0;
    if (!s->fast.slave) return;
    bits = fast_exchange(s, 0, 0.0, 0.0);
    fast_leave(s);
    if (bits < 0) return;
    s->fast.stepping = (bits & ANSWER_INITIALIZED) != 0;
    s->state = (bits & ANSWER_TERMINATED) ? TERMINATED : (bits & ANSWER_INITIALIZED) ? STEP_MODE
               : (bits & ANSWER_INITIALIZING) ? INITIALIZATION_MODE : INSTANTIATED;
}

/* A bit of what fast_needs finds besides: an output is among the references. */
#define NAMES_OUTPUT 8

/* What must be refreshed before the buffers can serve these references (EXCHANGE_OUTPUTS, EXCHANGE_PARAMETERS;
   and NAMES_OUTPUT), or -1 if they cannot: a reference is not of a group in `groups` (bits 1 << SERVED_*). */
int fast_needs(const Fast *f, const fmi2ValueReference vr[], size_t n, unsigned int groups) {
    int needs = 0;
    size_t i;
    if (!f->stepping) return -1;
    for (i = 0; i < n; i++) {
        const Slot *slot;
        if (vr[i] >= f->n_slots) return -1;
        slot = &f->slot[vr[i]];
        if (!(groups & (1u << slot->group))) return -1;
        if (slot->group == SERVED_OUTPUT)
            needs |= NAMES_OUTPUT | ((slot->feedthrough ? f->through_valid : f->direct_valid) ? 0 : EXCHANGE_OUTPUTS);
        else if (slot->group >= SERVED_REAL_PARAMETER && !f->parameters_valid)
            needs |= EXCHANGE_PARAMETERS;
    }
    return needs;
}

/* Serve a read of `size`-byte values from `buffer`: 1 and *status, or 0 if the call must be forwarded. */
int fast_read(Shim *s, const fmi2ValueReference vr[], size_t n, unsigned int groups, const void *buffer,
                     size_t size, void *values, fmi2Status *status) {
    Fast *f = &s->fast;
    int needs = fast_needs(f, vr, n, groups);
    size_t i;
    if (needs < 0) return 0;
    s->error_logged = 0;
    if (f->after_step && (needs & NAMES_OUTPUT)) {
        f->eager = 1;
        f->after_step = 0;
    }
    needs &= ~NAMES_OUTPUT;
    if (needs) {
        if (fast_exchange(s, needs, 0.0, 0.0) < 0) {
            *status = fmi2Fatal;
            return 1;
        }
        if (needs & EXCHANGE_OUTPUTS) f->direct_valid = f->through_valid = 1;
        if (needs & EXCHANGE_PARAMETERS) f->parameters_valid = 1;
    }
    for (i = 0; i < n; i++)
        memcpy((char *)values + i * size, (const char *)buffer + f->slot[vr[i]].index * size, size);
    *status = fmi2OK;
    return 1;
}


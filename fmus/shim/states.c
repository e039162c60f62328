/*
 * The pythonfmu FMUs' binary: the FMU states.  Each instance keeps the states pythonfmu made for it
 * (saved_states.h, as the native FMUs do), and refuses any other; the bytes of a serialised state are checked
 * by Python before pythonfmu decodes them.
 */
#include "shim.h"

/* States are checked against the instance's own (saved_states.h): pythonfmu would take any pointer for a
   Python object. */
static fmi2Status refuse_state(Shim *s, const char *call) {
    return refuse(s, "%s is refused: the FMU state was not made by this instance (or was freed)", call);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    fmi2FMUstate given;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (!state) return refuse(s, "fmi2GetFMUstate is refused: its argument FMUstate is NULL");
    given = *state;
    if (given && !saved_has(&s->saved, given)) return refuse_state(s, "fmi2GetFMUstate");
    status = forward_fmi2GetFMUstate(c, state);
    if (status > fmi2Warning || *state == given) return status;
    if (given) { /* pythonfmu made a new state rather than fill the one given: the old one is freed */
        saved_remove(&s->saved, given);
        inner.fmi2FreeFMUstate(s->component, &given);
    }
    if (!saved_add(&s->saved, *state)) return fmi2Error;
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    if (!s) return fmi2Error;
    if (!*state) return fmi2OK;
    if (!saved_has(&s->saved, *state)) return refuse_state(s, "fmi2FreeFMUstate");
    saved_remove(&s->saved, *state);
    return forward_fmi2FreeFMUstate(c, state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    if (!c) return fmi2Error;
    if (!saved_has(&((Shim *)c)->saved, state)) return refuse_state((Shim *)c, "fmi2SerializedFMUstateSize");
    return forward_fmi2SerializedFMUstateSize(c, state, size);
}

/* pythonfmu copies `size` bytes whatever the state's length: it is given the length alone, once the buffer is
   known to hold it. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Shim *s = (Shim *)c;
    size_t needed = 0;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (!saved_has(&s->saved, state)) return refuse_state(s, "fmi2SerializeFMUstate");
    if (!bytes) return refuse(s, "fmi2SerializeFMUstate is refused: its argument serializedState is NULL");
    status = forward_fmi2SerializedFMUstateSize(c, state, &needed);
    if (status > fmi2Warning) return status;
    if (size < needed)
        return refuse(s, "fmi2SerializeFMUstate is refused: the buffer holds %zu bytes, and the state needs %zu "
                      "(fmi2SerializedFMUstateSize)", size, needed);
    return forward_fmi2SerializeFMUstate(c, state, bytes, needed);
}

/* Python checks the bytes first (`QuadcosimSlave._shim_check_state`): an exception while pythonfmu decodes
   them would be fmi2Fatal. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Shim *s = (Shim *)c;
    fmi2Status status;
    if (!s) return fmi2Error;
    if (s->fast.slave) {
        PyObject *view, *answer = NULL;
        long refused = 1;
        PythonCall call = python_enter();
        view = py.memory_view((char *)bytes, (long)size, PYBUF_READ);
        if (view) answer = py.call_method(s->fast.slave, "_shim_check_state", "(O)", view);
        if (answer) {
            refused = py.as_long(answer);
            py.decref(answer);
        } else {
            py.print_error();
        }
        if (view) py.decref(view);
        python_leave(call);
        pass_on_messages(s->component);
        if (refused) {
            s->state = TERMINATED;
            return fmi2Error;
        }
    }
    status = forward_fmi2DeSerializeFMUstate(c, bytes, size, state);
    if (status <= fmi2Warning && !saved_add(&s->saved, *state)) return fmi2Error;
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    fmi2Status status;
    if (!c) return fmi2Error;
    if (!saved_has(&((Shim *)c)->saved, state)) return refuse_state((Shim *)c, "fmi2SetFMUstate");
    status = forward_fmi2SetFMUstate(c, state);
    if (status <= fmi2Warning) fast_follow_state((Shim *)c); /* the state machine's state too */
    return status;
}


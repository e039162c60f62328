/*
 * The admittance controller (fmus/admittance.py): eq. (16), or eq. (15) with
 * track_desired_motion, as the system of model.admittance_system
 * (model_equations.h) with state (X_r, v_r) and input
 * z = (X_d, Xd', Xd'', F~), integrated exactly for z held over each step
 * (co-simulation) or as it comes (Model Exchange).  F~ is the estimated force
 * after the switch of model.switch_force, with model.DwellSwitch for switch
 * rule 2.  For Model Exchange the switch's thresholds are event indicators, and
 * the end of a dwell a time event.
 */
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "model_equations.h"

#define NX 6           /* (X_r, v_r) */
#define NZ 12          /* (X_d, Xd', Xd'', F~) */
#define NOUT 9         /* (X_r, v_r, a_r) */

struct Derived {
    double A[NX * NX], B[NX * NZ], C[NOUT * NX], D[NOUT * NZ];
    double step[NX * (NX + NZ)];  /* [Phi Gamma] for the current step */
    SPARSE_STORAGE(sparse_A, NX, NX);
    SPARSE_STORAGE(sparse_B, NX, NZ);
    SPARSE_STORAGE(sparse_out, NOUT, NX + NZ);
};
const size_t DERIVED_SIZE = sizeof(Derived);

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    double out[NOUT * (NX + NZ)]; /* [C D] */
    int i, j;
    (void)message; (void)size;
    memset(d, 0, sizeof *d);
    admittance_system(s, d->A, d->B, d->C, d->D);
    for (i = 0; i < NOUT; i++) {
        for (j = 0; j < NX; j++) out[i * (NX + NZ) + j] = d->C[i * NX + j];
        for (j = 0; j < NZ; j++) out[i * (NX + NZ) + NX + j] = d->D[i * NZ + j];
    }
    SPARSE_OF(d, sparse_A, NX, NX, d->A);
    SPARSE_OF(d, sparse_B, NX, NZ, d->B);
    SPARSE_OF(d, sparse_out, NOUT, NX + NZ, out);
    return 1;
}

int model_discretize(const State *s, Derived *d, double h) {
    (void)s;
    return zoh(NX, NZ, d->A, d->B, h, d->step);
}

/* The estimated force F^, the last three inputs. */
static double estimated(const State *s, int axis) { return s->v[INPUTS_U_AD[9 + axis]]; }

/* |F^|, which model.DwellSwitch holds against the threshold */
static double force_norm(const State *s) {
    const double F[3] = {estimated(s, 0), estimated(s, 1), estimated(s, 2)};
    return sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]);
}

/* model.switch_force */
/* Whether the switch passes axis i now. */
static int passes(const State *s, int i) {
    const double F = estimated(s, i), threshold = V(threshold);
    const int mode = (int)V(switch_mode);
    return mode == SWITCH_POSITIVE ? F > threshold : mode == SWITCH_ABSOLUTE ? fabs(F) > threshold : s->m.switch_on;
}

/* Model Exchange holds the switch between events (where co-simulation tests it at each step): it is tested
   again at each event.  The absolute rule with threshold 0 passes every F^, 0 included, which it turns into the
   same 0 as a closed switch: that switch never jumps, and makes no event. */
static int passes_at_events(const State *s, int i) {
    return passes(s, i) || ((int)V(switch_mode) == SWITCH_ABSOLUTE && V(threshold) == 0.0);
}

static void applied_force(const State *s, double a[3]) {
    int i;
    for (i = 0; i < 3; i++) a[i] = (s->model_exchange ? s->m.passing[i] : passes(s, i)) ? estimated(s, i) : 0.0;
}

/* (X_r, v_r, X_d, Xd', Xd'', F~): what the maps act on */
static void operand(const State *s, double z[NX + NZ], double a[3]) {
    int i;
    applied_force(s, a);
    for (i = 0; i < NX; i++) z[i] = s->x[i];
    for (i = 0; i < 9; i++) z[NX + i] = s->v[INPUTS_U_AD[i]];
    for (i = 0; i < 3; i++) z[NX + 9 + i] = a[i];
}

/* model.initial_reference */
void model_start(State *s, const Derived *d) {
    int i;
    (void)d;
    if (V(track_desired_motion) != 0.0) {
        for (i = 0; i < NX; i++) s->x[i] = s->v[INPUTS_U_AD[i]];
    } else {
        s->x[0] = V(xr0);
        s->x[1] = V(yr0);
        s->x[2] = V(zr0);
        s->x[3] = s->x[4] = s->x[5] = 0.0;
    }
    s->m.switch_on = 0;
    s->m.elapsed = 0.0;
    s->m.dwell_since = NAN;
    for (i = 0; i < 3; i++) s->m.passing[i] = passes_at_events(s, i);
}

/* The switch held as it is, as Model Exchange holds it between events. */
void model_seed(State *seed, const State *s) {
    int i;
    for (i = 0; i < 3; i++) seed->m.passing[i] = s->model_exchange ? s->m.passing[i] : passes(s, i);
    seed->model_exchange = 1;
}

void model_outputs(State *s, const Derived *d, double *out) {
    double z[NX + NZ], a[3];
    int i;
    if (V(bypass) != 0.0) { /* the desired trajectory passes straight through */
        for (i = 0; i < NOUT; i++) out[i] = s->v[INPUTS_U_AD[i]];
        for (i = 0; i < 3; i++) out[NOUT + i] = 0.0;
        return;
    }
    operand(s, z, a);
    sparse_product(&d->sparse_out, z, out);
    for (i = 0; i < 3; i++) out[NOUT + i] = a[i];
}

void model_advance(State *s, const Derived *d, double h) {
    double z[NX + NZ], a[3], next[NX];
    if (V(bypass) != 0.0) return;
    operand(s, z, a);
    matvec(NX, NX + NZ, d->step, z, next);
    memcpy(s->x, next, sizeof next);
    if ((int)V(switch_mode) == SWITCH_DWELL) { /* model.DwellSwitch.advance */
        const int above = force_norm(s) > V(threshold);
        if (above == s->m.switch_on) {
            s->m.elapsed = 0.0;
        } else {
            s->m.elapsed += h;
            if (s->m.elapsed > V(dwell)) {
                s->m.switch_on = above;
                s->m.elapsed = 0.0;
            }
        }
    }
}

void model_derivatives(State *s, const Derived *d, double *dx) {
    double z[NX + NZ], a[3];
    int i;
    if (V(bypass) != 0.0) { /* the state rests */
        for (i = 0; i < NX; i++) dx[i] = 0.0;
        return;
    }
    operand(s, z, a);
    linear_derivative(s, &d->sparse_A, &d->sparse_B, z + NX, dx);
}

/* Where the switch turns: F^i - threshold per axis (switch rules 0 and 1: F^i, |F^i|), |F^| - threshold (rule 2). */
void model_event_indicators(State *s, const Derived *d, double *z) {
    const int mode = (int)V(switch_mode);
    int i;
    (void)d;
    for (i = 0; i < 3; i++) {
        const double F = estimated(s, i);
        if (mode == SWITCH_ABSOLUTE) z[i] = V(threshold) == 0.0 ? 1.0 : fabs(F) - V(threshold); /* no jump at 0 */
        else z[i] = F - V(threshold);
    }
    if (mode == SWITCH_DWELL) {
        z[0] = force_norm(s) - V(threshold);
        z[1] = z[2] = 1.0;
    }
}

/* The switch, tested again at an event and held until the next.  Rule 2, model.DwellSwitch in continuous time:
   the switch follows |F^| > threshold once that has held for `dwell` seconds since it last changed; the time
   event is that moment. */
double model_event(State *s, const Derived *d) {
    int above, i;
    (void)d;
    if ((int)V(switch_mode) == SWITCH_DWELL) {
        above = force_norm(s) > V(threshold);
        if (above == s->m.switch_on) s->m.dwell_since = NAN;
        else if (isnan(s->m.dwell_since)) s->m.dwell_since = s->time;
        if (!isnan(s->m.dwell_since) && s->time >= s->m.dwell_since + V(dwell)) {
            s->m.switch_on = above;
            s->m.dwell_since = NAN;
        }
    }
    for (i = 0; i < 3; i++) s->m.passing[i] = passes_at_events(s, i);
    return isnan(s->m.dwell_since) ? INFINITY : s->m.dwell_since + V(dwell);
}

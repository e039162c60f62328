/*
 * The Kalman filter with the force-augmented state (fmus/estimator.py):
 * d xi_k/dt = (Ak - L Ck) xi_k + Bk u + L y, eq. (23), integrated exactly for
 * (u, y) held over each step (co-simulation) or as they come (Model Exchange).  Ak, Bk, Ck (model.augmented_model) and W, V
 * (model.covariances) come from model_equations.h; the gain
 * L = P Ck' V^-1 (model.kalman_gain) is computed here when initialisation
 * ends, P solving Ak P + P Ak' - P Ck' V^-1 Ck P + W = 0.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "linalg.h"
#include "model_equations.h"

#define NA N_STATES       /* the augmented state: 15 vehicle states, then 3 forces */
#define NU 4              /* u = (T, p_cmd, q_cmd, r_cmd) */
#define NY N_MEASURED     /* y: position and attitude */
#define NI N_INPUTS_UY    /* the inputs (u, y) */

struct Derived {
    double A[NA * NA], B[NA * NI]; /* the filter as a system with inputs (u, y) */
    double step[NA * (NA + NI)];
    SPARSE_STORAGE(sparse_A, NA, NA);
    SPARSE_STORAGE(sparse_B, NA, NI);
};
const size_t DERIVED_SIZE = sizeof(Derived);

/* The refusal of the covariances, as model.kalman_filter words it, with why (if known) in brackets; 0. */
static int refuse_covariances(const State *s, const char *why, char *message, size_t size) {
    char values[4][64];
    int k;
    for (k = 0; k < 4; k++) format_real(s->v[COVARIANCES[k]], values[k], sizeof values[k]);
    snprintf(message, size, "parameter %s = (%s, %s, %s, %s) is refused: the filter's Riccati equation has no "
             "finite stabilising solution for them%s%s%s", COVARIANCE_NAMES, values[0], values[1], values[2],
             values[3], why ? " (" : "", why ? why : "", why ? ")" : "");
    return 0;
}

int model_prepare(const State *s, Derived *d, char *message, size_t size) {
    double Ak[NA * NA], Bk[NA * NU], Ck[NY * NA], W[NA * NA], Vy[NY * NY];
    double a[NA * NA], G[NA * NA], P[NA * NA], VinvC[NY * NA], L[NA * NY];
    const char *why = NULL;
    double smallest = HUGE_VAL, norm = 0.0;
    int i, j, k;
    augmented_system(s, Ak, Bk, Ck);
    filter_covariances(s, W, Vy);
    /* scipy's test of R: its least singular value against eps times its 1-norm; V is diagonal, so that value is
       its least |diagonal| and the norm its largest */
    for (k = 0; k < NY; k++) {
        smallest = fmin(smallest, fabs(Vy[k * NY + k]));
        norm = fmax(norm, fabs(Vy[k * NY + k]));
    }
    if (smallest == 0.0 || smallest < DBL_EPSILON * norm) why = "Matrix r is numerically singular.";
    memcpy(VinvC, Ck, sizeof VinvC);
    if (!why && !solve(NY, Vy, VinvC, NA)) why = "V is singular";
    for (i = 0; i < NA; i++)
        for (j = 0; j < NA; j++) {
            double sum = 0.0;
            for (k = 0; k < NY; k++) sum += Ck[k * NA + i] * VinvC[k * NA + j];
            G[i * NA + j] = sum; /* Ck' V^-1 Ck */
            a[i * NA + j] = Ak[j * NA + i];
        }
    if (!why) why = care(NA, a, G, W, P);
    if (why) return refuse_covariances(s, why, message, size);
    for (i = 0; i < NA; i++)
        for (j = 0; j < NY; j++) {
            double sum = 0.0;
            for (k = 0; k < NA; k++) sum += P[i * NA + k] * VinvC[j * NA + k];
            L[i * NY + j] = sum; /* P Ck' V^-1, V symmetric */
            if (!isfinite(sum)) return refuse_covariances(s, NULL, message, size);
        }
    /* model.estimator_system: A = Ak - L Ck, B = [Bk L] */
    mat_mul(NA, NY, NA, L, Ck, d->A);
    for (i = 0; i < NA * NA; i++) d->A[i] = Ak[i] - d->A[i];
    for (i = 0; i < NA; i++) {
        for (j = 0; j < NU; j++) d->B[i * NI + j] = Bk[i * NU + j];
        for (j = 0; j < NY; j++) d->B[i * NI + NU + j] = L[i * NY + j];
    }
    SPARSE_OF(d, sparse_A, NA, NA, d->A);
    SPARSE_OF(d, sparse_B, NA, NI, d->B);
    return 1;
}

int model_discretize(const State *s, Derived *d, double h) {
    (void)s;
    return zoh(NA, NI, d->A, d->B, h, d->step);
}

void model_start(State *s, const Derived *d) {
    (void)d;
    memset(s->x, 0, sizeof s->x);
}

void model_outputs(State *s, const Derived *d, double *out) {
    (void)d;
    memcpy(out, s->x, sizeof(double) * NA);
}

void model_advance(State *s, const Derived *d, double h) {
    (void)h;
    advance_linear(s, NA, d->step, INPUTS_UY, N_INPUTS_UY);
}

void model_derivatives(State *s, const Derived *d, double *dx) {
    linear_derivative_of(s, &d->sparse_A, &d->sparse_B, INPUTS_UY, N_INPUTS_UY, dx);
}

void model_seed(State *seed, const State *s) { (void)seed; (void)s; } /* no discrete state */

/*
 * quadcosim native FMUs: dense linear algebra (see linalg.h).
 *
 * expm follows Al-Mohy and Higham, "A new scaling and squaring algorithm for
 * the matrix exponential" (SIAM J. Matrix Anal. Appl. 31, 2009), Algorithm
 * 3.1 with exact 1-norms: the degree m of the [m/m] Pade approximant and the
 * number s of squarings are chosen from ||A^k||^(1/k), not ||A||, so that a
 * stiff, badly scaled block (the torque lag puts 1/(T1 T2) beside 1) is not
 * over-scaled.  scipy.linalg.expm implements the same algorithm.
 *
 * care computes the matrix sign function of the Hamiltonian by Newton's
 * iteration with determinant scaling (Roberts 1971; Byers 1987), reads the
 * stabilising solution off its stable invariant subspace by least squares,
 * then refines it with Newton (Kleinman) steps whose Lyapunov equations are
 * solved by the sign iteration too.  Every iteration is bounded.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "linalg.h"

#define MAX_SIGN_ITERATIONS 100
#define NEWTON_STEPS 2 /* as model.NEWTON_STEPS */
#define SIGN_TOLERANCE 1e-12
#define ROUNDING_FLOOR 1e-8

void mat_mul(int rows, int inner, int cols, const double *A, const double *B, double *C) {
    int i, j, k;
    for (i = 0; i < rows; i++) {
        double *c = C + i * cols;
        for (j = 0; j < cols; j++) c[j] = 0.0;
        for (k = 0; k < inner; k++) {
            const double a = A[i * inner + k], *b = B + k * cols;
            if (a == 0.0) continue;
            for (j = 0; j < cols; j++) c[j] += a * b[j];
        }
    }
}

static double norm1(int n, const double *A) {
    double norm = 0.0;
    int i, j;
    for (j = 0; j < n; j++) {
        double sum = 0.0;
        for (i = 0; i < n; i++) sum += fabs(A[i * n + j]);
        if (sum > norm) norm = sum;
    }
    return norm;
}

static void identity(int n, double *A) {
    int i;
    memset(A, 0, sizeof *A * n * n);
    for (i = 0; i < n; i++) A[i * n + i] = 1.0;
}

/* LU factorisation with partial pivoting, in place; 0 if A is singular. */
static int lu_factor(int n, double *A, int *pivot) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        for (i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        pivot[k] = p;
        if (A[p * n + k] == 0.0) return 0;
        if (p != k)
            for (j = 0; j < n; j++) {
                double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        for (i = k + 1; i < n; i++) {
            double f = A[i * n + k] /= A[k * n + k];
            for (j = k + 1; j < n; j++) A[i * n + j] -= f * A[k * n + j];
        }
    }
    return 1;
}

/* Solve A X = B in place of B (n x cols) with the factors of lu_factor. */
static void lu_solve(int n, const double *LU, const int *pivot, double *B, int cols) {
    int i, j, k;
    for (k = 0; k < n; k++)
        if (pivot[k] != k)
            for (j = 0; j < cols; j++) {
                double t = B[k * cols + j];
                B[k * cols + j] = B[pivot[k] * cols + j];
                B[pivot[k] * cols + j] = t;
            }
    for (i = 0; i < n; i++)
        for (k = 0; k < i; k++)
            for (j = 0; j < cols; j++) B[i * cols + j] -= LU[i * n + k] * B[k * cols + j];
    for (i = n - 1; i >= 0; i--) {
        for (k = i + 1; k < n; k++)
            for (j = 0; j < cols; j++) B[i * cols + j] -= LU[i * n + k] * B[k * cols + j];
        for (j = 0; j < cols; j++) B[i * cols + j] /= LU[i * n + i];
    }
}

int solve(int n, const double *A, double *B, int cols) {
    double *LU = malloc(sizeof *LU * n * n);
    int *pivot = malloc(sizeof *pivot * n), ok = 0;
    if (LU && pivot) {
        memcpy(LU, A, sizeof *LU * n * n);
        ok = lu_factor(n, LU, pivot);
        if (ok) lu_solve(n, LU, pivot, B, cols);
    }
    free(LU);
    free(pivot);
    return ok;
}

/* ---- expm ---------------------------------------------------------------------------- */

/* Coefficients b_0 .. b_m of the [m/m] Pade approximant of exp. */
static const double PADE3[] = {120.0, 60.0, 12.0, 1.0};
static const double PADE5[] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
static const double PADE7[] = {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0};
static const double PADE9[] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0,
                               2162160.0, 110880.0, 3960.0, 90.0, 1.0};
static const double PADE13[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
                                33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
static const double *const PADE[] = {PADE3, PADE5, PADE7, PADE9}; /* degrees 3, 5, 7, 9 */
/* theta_m: the largest ||A|| for which the degree-m approximant is accurate to the unit roundoff
   (Al-Mohy and Higham 2009, Table 3.1; theta_13 as scipy takes it). */
static const double THETA[] = {1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1,
                               2.097847961257068};
static const double THETA13 = 4.25;

/* v = v |A|, a row vector times the elementwise absolute value of A, `times` times. */
static void spin(int n, const double *A, double *v, double *work, int times) {
    int t, i, j;
    for (t = 0; t < times; t++) {
        for (j = 0; j < n; j++) {
            double sum = 0.0;
            for (i = 0; i < n; i++) sum += v[i] * fabs(A[i * n + j]);
            work[j] = sum;
        }
        memcpy(v, work, sizeof *v * n);
    }
}

static double max_of(int n, const double *v) {
    double m = 0.0;
    int i;
    for (i = 0; i < n; i++)
        if (v[i] > m) m = v[i];
    return m;
}

/*
 * ell(A, m) of Al-Mohy and Higham: the extra squarings that keep the backward error of the degree-m
 * approximant below the unit roundoff u = 2^-53, from ||A^(2m+1)||_1 bounded by ||(|A|)^(2m+1)||_1.
 * `power` = ||(|A|)^(2m+1)||_1 and `norm` = ||A||_1.
 */
static int ell(int m, double power, double norm) {
    double c = 1.0, ratio; /* c = (m!)^2 / ((2m)! (2m+1)!), the leading coefficient of the backward error */
    int k, extra;
    for (k = 1; k <= m; k++) c *= (double)k * k;
    for (k = 1; k <= 2 * m + 1; k++) c /= (double)k;
    for (k = 1; k <= 2 * m; k++) c /= (double)k;
    ratio = c * power / norm / ldexp(1.0, -53);
    if (!(ratio > 1.0)) return 0;
    extra = (int)ceil(log2(ratio) / (2 * m));
    return extra > 0 ? extra : 0;
}

/* U = A * sum b[2k+1] P_k and V = sum b[2k] P_k over the even powers P_k = A^(2k), k < count. */
static void pade_odd_even(int n, const double *A, const double *const *P, int count, const double *b,
                          double *U, double *V, double *work) {
    int k, i;
    memset(work, 0, sizeof *work * n * n);
    memset(V, 0, sizeof *V * n * n);
    for (k = 0; k < count; k++)
        for (i = 0; i < n * n; i++) {
            work[i] += b[2 * k + 1] * P[k][i];
            V[i] += b[2 * k] * P[k][i];
        }
    mat_mul(n, n, n, A, work, U);
}

int expm(int n, const double *A, double *E) {
    const int nn = n * n;
    double *block = malloc(sizeof *block * (12 * nn + 3 * n));
    double *I, *A1, *A2, *A4, *A6, *A8, *U, *V, *T1, *T2, *T3, *T4, *v, *w;
    double norm, d6, d8 = 0.0, eta;
    int *pivot, m = 0, s = 0, i, k;
    const double *P[5];
    if (!block) return 0;
    pivot = malloc(sizeof *pivot * n);
    if (!pivot) {
        free(block);
        return 0;
    }
    I = block; A1 = I + nn; A2 = A1 + nn; A4 = A2 + nn; A6 = A4 + nn; A8 = A6 + nn;
    U = A8 + nn; V = U + nn; T1 = V + nn; T2 = T1 + nn; T3 = T2 + nn; T4 = T3 + nn;
    v = T4 + nn; w = v + n;
    identity(n, I);
    memcpy(A1, A, sizeof *A1 * nn);
    norm = norm1(n, A1);
    if (norm == 0.0 || !isfinite(norm)) { /* exp(0) = I; a non-finite A gives a non-finite E */
        for (i = 0; i < nn; i++) E[i] = I[i] + (norm == 0.0 ? 0.0 : A1[i] * NAN);
        free(block);
        free(pivot);
        return 1;
    }
    mat_mul(n, n, n, A1, A1, A2);
    mat_mul(n, n, n, A2, A2, A4);
    mat_mul(n, n, n, A4, A2, A6);
    d6 = pow(norm1(n, A6), 1.0 / 6.0);
    eta = fmax(pow(norm1(n, A4), 0.25), d6);
    P[0] = I; P[1] = A2; P[2] = A4; P[3] = A6; P[4] = A8;
    for (i = 0; i < n; i++) v[i] = 1.0;
    spin(n, A1, v, w, 1); /* v = 1' |A| */
    for (k = 0; k < 4 && !m; k++) { /* the lowest degree 3, 5, 7, 9 that is accurate */
        const int degree = 3 + 2 * k;
        spin(n, A1, v, w, k == 0 ? 6 : 4); /* v = 1' |A|^(2 degree + 1) */
        if (k == 2) { /* degrees 7 and 9 go by ||A^6||^(1/6) and ||A^8||^(1/8) */
            mat_mul(n, n, n, A4, A4, A8);
            d8 = pow(norm1(n, A8), 0.125);
            eta = fmax(d6, d8);
        }
        if (eta < THETA[k] && ell(degree, max_of(n, v), norm) == 0) {
            m = degree;
            pade_odd_even(n, A1, P, k + 2, PADE[k], U, V, T1);
        }
    }
    if (!m) { /* degree 13 for 2^-s A */
        const double *b = PADE13;
        double s1, s2, s4, s6;
        mat_mul(n, n, n, A6, A4, T1);
        s = (int)ceil(log2(fmin(eta, fmax(d8, pow(norm1(n, T1), 0.1))) / THETA13));
        if (s < 0) s = 0;
        /* ell(2^-s A, 13), from ||(|A|)^27||_1 scaled by 2^(-27 s) */
        spin(n, A1, v, w, 8);
        s += ell(13, ldexp(max_of(n, v), -27 * s), ldexp(norm, -s));
        s1 = ldexp(1.0, -s); s2 = s1 * s1; s4 = s2 * s2; s6 = s4 * s2;
        for (i = 0; i < nn; i++) {
            A1[i] *= s1;
            A2[i] *= s2;
            A4[i] *= s4;
            A6[i] *= s6;
        }
        /* U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I],
           V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
        for (i = 0; i < nn; i++) {
            T1[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
            T2[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
        }
        mat_mul(n, n, n, A6, T1, T3);
        mat_mul(n, n, n, A6, T2, T4);
        for (i = 0; i < nn; i++) {
            T3[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i] + b[1] * I[i];
            V[i] = T4[i] + b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i] + b[0] * I[i];
        }
        mat_mul(n, n, n, A1, T3, U);
    }
    /* r_m = (V - U)^-1 (V + U), then squared s times */
    for (i = 0; i < nn; i++) {
        T1[i] = V[i] - U[i];
        E[i] = V[i] + U[i];
    }
    if (!lu_factor(n, T1, pivot)) { /* cannot happen for the theta_m bounds; kept finite-or-NaN honest */
        for (i = 0; i < nn; i++) E[i] = NAN;
    } else {
        lu_solve(n, T1, pivot, E, n);
    }
    for (k = 0; k < s; k++) {
        mat_mul(n, n, n, E, E, T1);
        memcpy(E, T1, sizeof *E * nn);
    }
    free(block);
    free(pivot);
    return 1;
}

int zoh(int n, int k, const double *A, const double *B, double h, double *step) {
    const int size = n + k;
    double *M = calloc((size_t)2 * size * size, sizeof *M), *E;
    int i, j, ok;
    if (!M) return 0;
    E = M + size * size;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) M[i * size + j] = A[i * n + j] * h;
        for (j = 0; j < k; j++) M[i * size + n + j] = B[i * k + j] * h;
    }
    ok = expm(size, M, E);
    for (i = 0; ok && i < n; i++)
        for (j = 0; j < size; j++) step[i * size + j] = E[i * size + j];
    free(M);
    return ok;
}

/* ---- care ---------------------------------------------------------------------------- */

/*
 * sign(Z) in place, with the Lyapunov-type companion Q <- (c Q + Z^-T Q Z^-1 / c) / 2 when Q is not
 * NULL (Roberts' iteration for F' E + E F + R = 0: Z = F, Q = R give Z -> sign(F), Q -> 2 E when F is
 * stable).  Scaled by c = |det Z|^(-1/n).  Returns NULL, or why the iteration failed.
 */
static const char *sign_iteration(int n, double *Z, double *Q, double *work, int *pivot) {
    const int nn = n * n;
    double *LU = work, *inverse = LU + nn, *T = inverse + nn;
    double previous = INFINITY;
    int iteration, i;
    for (iteration = 0; iteration < MAX_SIGN_ITERATIONS; iteration++) {
        double log_det = 0.0, c, change = 0.0, size = 0.0;
        memcpy(LU, Z, sizeof *LU * nn);
        if (!lu_factor(n, LU, pivot)) return "a matrix of the sign iteration is singular: eigenvalues on the "
                                              "imaginary axis";
        for (i = 0; i < n; i++) log_det += log(fabs(LU[i * n + i]));
        c = exp(-log_det / n);
        identity(n, inverse);
        lu_solve(n, LU, pivot, inverse, n);
        if (Q) { /* Q <- (c Q + Z^-T Q Z^-1 / c) / 2 */
            int r, k;
            mat_mul(n, n, n, Q, inverse, T);
            for (r = 0; r < n; r++)
                for (k = 0; k < n; k++) {
                    double sum = 0.0;
                    int j;
                    for (j = 0; j < n; j++) sum += inverse[j * n + r] * T[j * n + k];
                    LU[r * n + k] = 0.5 * (c * Q[r * n + k] + sum / c);
                }
            memcpy(Q, LU, sizeof *Q * nn);
        }
        for (i = 0; i < nn; i++) {
            double next = 0.5 * (c * Z[i] + inverse[i] / c);
            change += fabs(next - Z[i]);
            size += fabs(next);
            Z[i] = next;
        }
        if (!isfinite(change)) return "the sign iteration overflowed";
        change /= size;
        /* converged; or at the floor that rounding sets, where the change stops falling */
        if (change <= SIGN_TOLERANCE || (change < ROUNDING_FLOOR && change >= previous)) return NULL;
        previous = change;
    }
    return "the sign iteration did not converge";
}

/* Householder least squares: X (n x n) minimising ||M X - R|| for M, R (rows x n), rows >= n; destroys M, R. */
static int least_squares(int rows, int n, double *M, double *R, double *X) {
    int j, k, i;
    for (k = 0; k < n; k++) {
        double alpha = 0.0, vnorm2, beta;
        for (i = k; i < rows; i++) alpha += M[i * n + k] * M[i * n + k];
        alpha = sqrt(alpha);
        if (alpha == 0.0) return 0;
        if (M[k * n + k] > 0) alpha = -alpha;
        M[k * n + k] -= alpha; /* v = x - alpha e_k, stored in column k from row k */
        vnorm2 = 0.0;
        for (i = k; i < rows; i++) vnorm2 += M[i * n + k] * M[i * n + k];
        for (j = k + 1; j < n; j++) { /* M <- (I - 2 v v' / v'v) M */
            double dot = 0.0;
            for (i = k; i < rows; i++) dot += M[i * n + k] * M[i * n + j];
            beta = 2.0 * dot / vnorm2;
            for (i = k; i < rows; i++) M[i * n + j] -= beta * M[i * n + k];
        }
        for (j = 0; j < n; j++) {
            double dot = 0.0;
            for (i = k; i < rows; i++) dot += M[i * n + k] * R[i * n + j];
            beta = 2.0 * dot / vnorm2;
            for (i = k; i < rows; i++) R[i * n + j] -= beta * M[i * n + k];
        }
        M[k * n + k] = alpha; /* the diagonal of the triangular factor */
    }
    for (j = 0; j < n; j++)
        for (i = n - 1; i >= 0; i--) {
            double sum = R[i * n + j];
            for (k = i + 1; k < n; k++) sum -= M[i * n + k] * X[k * n + j];
            X[i * n + j] = sum / M[i * n + i];
        }
    return 1;
}

/* R = a' X + X a - X G X + Q */
static void residual(int n, const double *a, const double *G, const double *Q, const double *X, double *R,
                     double *T1, double *T2) {
    int i, j;
    mat_mul(n, n, n, X, a, T1);
    mat_mul(n, n, n, G, X, T2);
    mat_mul(n, n, n, X, T2, R);
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) R[i * n + j] = T1[j * n + i] + T1[i * n + j] - R[i * n + j] + Q[i * n + j];
}

const char *care(int n, const double *a, const double *G, const double *Q, double *X) {
    const int n2 = 2 * n, nn = n * n;
    double *work = malloc(sizeof *work * (n2 * n2 * 4 + 7 * nn));
    double *H, *scratch, *M, *R, *F, *T1, *T2;
    int *pivot = malloc(sizeof *pivot * n2);
    int i, j, step;
    const char *why = NULL;
    if (!work || !pivot) {
        free(work);
        free(pivot);
        return "out of memory";
    }
    H = work; scratch = H + n2 * n2; M = scratch + 3 * n2 * n2; R = M + 2 * nn;
    F = R + 2 * nn; T1 = F + nn; T2 = T1 + nn;
    /* H = [[a, -G], [-Q, -a']], whose stable invariant subspace is spanned by [I; X] */
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            H[i * n2 + j] = a[i * n + j];
            H[i * n2 + n + j] = -G[i * n + j];
            H[(n + i) * n2 + j] = -Q[i * n + j];
            H[(n + i) * n2 + n + j] = -a[j * n + i];
        }
    why = sign_iteration(n2, H, NULL, scratch, pivot);
    if (!why) {
        /* (S + I) [I; X] = 0: [S12; S22 + I] X = -[S11 + I; S21] */
        for (i = 0; i < n2; i++)
            for (j = 0; j < n; j++) {
                M[i * n + j] = H[i * n2 + n + j] + (i == n + j);
                R[i * n + j] = -(H[i * n2 + j] + (i == j));
            }
        if (!least_squares(n2, n, M, R, X)) why = "the stable invariant subspace is not a graph [I; X]";
    }
    for (step = 0; !why && step <= NEWTON_STEPS; step++) {
        for (i = 0; i < n; i++) /* X is symmetric up to rounding: make it so */
            for (j = 0; j < i; j++) X[i * n + j] = X[j * n + i] = 0.5 * (X[i * n + j] + X[j * n + i]);
        if (step == NEWTON_STEPS) break;
        /* (a - G X)' E + E (a - G X) = -R(X), by the sign iteration; a - G X must be stable */
        residual(n, a, G, Q, X, R, T1, T2);
        mat_mul(n, n, n, G, X, T1);
        for (i = 0; i < nn; i++) F[i] = a[i] - T1[i];
        why = sign_iteration(n, F, R, scratch, pivot);
        for (i = 0; !why && i < n; i++)
            for (j = 0; j < n; j++)
                if (fabs(F[i * n + j] + (i == j)) > 1e-6) why = "a - G X is not stable";
        for (i = 0; !why && i < nn; i++) X[i] += 0.5 * R[i];
    }
    for (i = 0; !why && i < nn; i++)
        if (!isfinite(X[i])) why = "the solution is not finite";
    free(work);
    free(pivot);
    return why;
}

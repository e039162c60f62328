/*
 * quadcosim native FMUs: the dense linear algebra they compute their
 * discretisation and Kalman gain with, in C99 with libc and libm only.
 * Matrices are row-major arrays of doubles.  Each routine is held to
 * scipy's result in tests/test_linalg.py.
 */
#ifndef QUADCOSIM_LINALG_H
#define QUADCOSIM_LINALG_H

/* C = A B, with A rows x inner and B inner x cols. */
void mat_mul(int rows, int inner, int cols, const double *A, const double *B, double *C);

/* Solve A X = B (A n x n, B n x cols) in place of B, by LU with partial pivoting; 0 if A is singular. */
int solve(int n, const double *A, double *B, int cols);

/* E = exp(A) for A n x n: scaling and squaring with a Pade approximant (see linalg.c). 0 if memory ran out. */
int expm(int n, const double *A, double *E);

/*
 * The zero-order-hold discretisation of x' = A x + B u over a step h, as model.zoh computes it:
 * expm([[A, B], [0, 0]] h) = [[Phi, Gamma], [0, I]], and step = [Phi Gamma] (n x (n + k)).
 * 0 if memory ran out.
 */
int zoh(int n, int k, const double *A, const double *B, double h, double *step);

/*
 * The stabilising solution X of the continuous algebraic Riccati equation
 * a' X + X a - X G X + Q = 0 (n x n; G and Q symmetric), that is the X for
 * which a - G X is stable.  Returns NULL on success, else why it has none.
 */
const char *care(int n, const double *a, const double *G, const double *Q, double *X);

#endif

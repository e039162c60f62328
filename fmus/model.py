"""The mathematics of the study, in one place.

Every matrix, gain and formula of the study (``docs/model.md``) that the FMUs, the monolithic
reference simulation and the tests need is built here, from plain parameters,
as plain numpy arrays (the python-control convention).  Only numpy and scipy
are imported, so this module can travel inside a pythonfmu FMU.

Conventions fixed here
----------------------
* State order (Section II): ξ = (x, y, z, ẋ, ẏ, ż, φ, θ, ψ, p, q, r, τφ, τθ, τψ).
* Control input (Section II): u = (T, ṗ_cmd... ) = (T, p_cmd, q_cmd, r_cmd) where
  T = T̃ − mg is the thrust deviation from hover and acts with a minus sign on z̈,
  eq. (7): m z̈ = −T.  The z axis therefore points down, as in eq. (1).
* External force F = (Fx, Fy, Fz) in newtons enters the accelerations as F/m.
  The report's f = F/m (eq. 17) differs only by this scaling; like the authors'
  code the filter keeps the force states in newtons.
* Admittance sign: the reference yields in the direction of the push, i.e.
  eq. (16) with +M⁻¹F.  The "= −F" of eq. (15) is a sign slip (``docs/model.md``).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from .interface import ParameterError

STATE_NAMES = (
    "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi",
    "p", "q", "r", "tau_phi", "tau_theta", "tau_psi",
)
STATE_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("rad",) * 3 + ("rad/s",) * 3 + ("N.m",) * 3
INPUT_NAMES = ("T", "p_cmd", "q_cmd", "r_cmd")
INPUT_UNITS = ("N", "rad/s", "rad/s", "rad/s")
FORCE_NAMES = ("Fx", "Fy", "Fz")
MEASUREMENT_NAMES = tuple(f"meas_{n}" for n in ("x", "y", "z", "phi", "theta", "psi"))
MEASUREMENT_UNITS = ("m",) * 3 + ("rad",) * 3
DESIRED_NAMES = ("xd", "yd", "zd", "vxd", "vyd", "vzd", "axd", "ayd", "azd")
REFERENCE_NAMES = ("xr", "yr", "zr", "vxr", "vyr", "vzr", "axr", "ayr", "azr")
TRAJECTORY_UNITS = ("m",) * 3 + ("m/s",) * 3 + ("m/s2",) * 3

N_STATES = 15
N_AUGMENTED = 18
#: Parameters of the vehicle model, in the order `plant_matrices` takes them.
VEHICLE_PARAMETERS = ("m", "Ix", "Iy", "Iz", "T1", "T2", "g")
#: The vehicle of the report's experiments (``docs/model.md``), shared by the plant, the filter's model and the
#: controller: kg, kg m², s, m/s².
VEHICLE = dict(m=2.0, Ix=0.5, Iy=0.5, Iz=0.9, T1=0.001, T2=0.001, g=9.81)
#: The filter's diagonal covariances, in the order `kalman_filter` takes them after the vehicle's.
COVARIANCE_PARAMETERS = ("W_state", "W_force", "V_position", "V_attitude")
#: The controller's gains, in the order `controller_gains` takes them.
GAIN_NAMES = ("kxp", "kyp", "kzp", "kxd", "kyd", "kzd", "kphi", "ktheta", "kpsi")
#: The gains of the report's experiments (1/s² for the position gains, 1/s for the others).
CONTROLLER_GAINS = dict(kxp=20.0, kyp=20.0, kzp=20.0, kxd=10.0, kyd=10.0, kzd=10.0, kphi=20.0, ktheta=20.0, kpsi=1.0)
#: Rows of ξ that y = Cξ measures: position and attitude (Section II).
MEASURED_STATES = (0, 1, 2, 6, 7, 8)

#: Switch modes of the admittance controller (Section V-C, ``docs/model.md``).
SWITCH_POSITIVE = 0  # per axis, F̂i > threshold (the authors' code)
SWITCH_ABSOLUTE = 1  # per axis, |F̂i| > threshold
SWITCH_DWELL = 2  # ECC 2013: ‖F̂‖ > threshold for longer than the dwell time
SWITCH_MODES = (SWITCH_POSITIVE, SWITCH_ABSOLUTE, SWITCH_DWELL)

#: Time instants this close (in seconds) to a push edge or a noise sample's start
#: count as that instant, so that rounding of t = t0 + k·h in different programs
#: (or a host that adds h to t at every step) cannot move it by a step.
EDGE_TOLERANCE = 1e-9
#: Far from 0 a time's own rounding exceeds that: t = t0 + k·h, or h added at every step, is exact to a few
#: units in the last place of t (2.4e-7 s at a Unix-epoch start, 1.7e9 s).  An instant within this many of them
#: counts as it too (`time_tolerance`).
TIME_ULPS = 8
#: The coarsest rounding of time (`time_tolerance`) a noise sample time may meet: a run whose times are exact to
#: less than this fraction of `noise_sample_time` is refused.
NOISE_CLOCK_RESOLUTION = 1e-2


def time_tolerance(t: float | np.ndarray, floor: float, origin: float = 0.0) -> float | np.ndarray:
    """How close to an instant near time t, counted from ``origin``, another counts as it: ``floor``, or
    `TIME_ULPS` units in the last place of t or of the origin, whichever is further from 0, where that is
    more."""
    if isinstance(t, float):  # one time, at every step: math's ulp costs a seventh of numpy's
        return max(floor, TIME_ULPS * math.ulp(max(abs(t), abs(origin))))
    return np.maximum(floor, TIME_ULPS * np.spacing(np.maximum(np.abs(t), abs(origin))))


def _dtype(*values: object) -> type:
    """float for numbers; object for sympy symbols, whose expressions the native build prints."""
    return float if all(isinstance(v, (int, float, np.number)) for v in values) else object


class StateSpace(NamedTuple):
    """Continuous-time system ẋ = A x + B u, y = C x + D u, as plain arrays."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


# --------------------------------------------------------------------------
# Vehicle, eqs. (1)-(6) and (18)
# --------------------------------------------------------------------------

def plant_matrices(m: float, Ix: float, Iy: float, Iz: float,
                   T1: float, T2: float, g: float) -> StateSpace:
    """Linear near-hover quadrotor, eqs. (1)-(6) and (18).

    Returns the system with inputs ``(T, p_cmd, q_cmd, r_cmd, Fx, Fy, Fz)``
    and outputs y = (x, y, z, φ, θ, ψ) (measurement noise excluded).

    The matrices follow the authors' files (``docs/model.md``): ẍ = −gθ and ÿ = +gφ (eq. 1 with
    R ≈ I + S(Θ)), Θ̇ = ω (eq. 2), ω̇ = I⁻¹τ (eq. 3), and the torque lag of
    eq. (6), τ̇ = I/(T1·T2)(ω_cmd − ω) − τ/T1.  Thrust acts as m z̈ = −T
    (eq. 7) and the external force as F/m on the accelerations.
    Symbolic parameters (sympy) give the expressions that the native build compiles.
    """
    dtype = _dtype(m, Ix, Iy, Iz, T1, T2, g)
    inertia = np.array([Ix, Iy, Iz], dtype=dtype)
    A = np.zeros((N_STATES, N_STATES), dtype=dtype)
    A[0:3, 3:6] = np.eye(3)
    A[3, 7] = -g
    A[4, 6] = g
    A[6:9, 9:12] = np.eye(3)
    A[9:12, 12:15] = np.diag(1.0 / inertia)
    A[12:15, 9:12] = -np.diag(inertia) / (T1 * T2)
    A[12:15, 12:15] = -np.eye(3) / T1
    B = np.zeros((N_STATES, 7), dtype=dtype)
    B[5, 0] = -1.0 / m
    B[12:15, 1:4] = np.diag(inertia) / (T1 * T2)
    B[3:6, 4:7] = np.eye(3) / m
    C = np.zeros((6, N_STATES))
    C[np.arange(6), MEASURED_STATES] = 1.0
    return StateSpace(A, B, C, np.zeros((6, 7)))


# --------------------------------------------------------------------------
# Kalman filter with force-augmented state, eqs. (17), (19)-(23)
# --------------------------------------------------------------------------

def augmented_model(m: float, Ix: float, Iy: float, Iz: float,
                    T1: float, T2: float, g: float) -> StateSpace:
    """The filter's model, eqs. (19)-(22): ξk = (ξ, F), Ḟ = w (eq. 17).

    A_k1 of eq. (20) is the force column of the plant, F/m on the
    accelerations; the force states are in newtons.  Inputs are u (4), outputs
    y = C_k ξk (6).
    """
    plant = plant_matrices(m, Ix, Iy, Iz, T1, T2, g)
    Ak = np.zeros((N_AUGMENTED, N_AUGMENTED), dtype=plant.A.dtype)
    Ak[:N_STATES, :N_STATES] = plant.A
    Ak[:N_STATES, N_STATES:] = plant.B[:, 4:7]
    Bk = np.zeros((N_AUGMENTED, 4), dtype=plant.A.dtype)
    Bk[:N_STATES] = plant.B[:, 0:4]
    Ck = np.zeros((6, N_AUGMENTED))
    Ck[:, :N_STATES] = plant.C
    return StateSpace(Ak, Bk, Ck, np.zeros((6, 4)))


def kalman_gain(Ak: np.ndarray, Ck: np.ndarray, W: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Steady-state continuous-time Kalman gain L of eq. (23).

    Solves the filter Riccati equation Ak P + P Akᵀ − P Ckᵀ V⁻¹ Ck P + W = 0
    (process noise input G = I) and returns L = P Ckᵀ V⁻¹.  This is MATLAB's
    and python-control's ``lqe(Ak, I, Ck, W, V)``.

    P comes from `scipy.linalg.solve_continuous_are`, refined by `NEWTON_STEPS`
    Newton (Kleinman) steps: with a = Akᵀ, G = Ckᵀ V⁻¹ Ck and the residual
    R(P) = aᵀP + P a − P G P + W, each step adds the E that solves the Lyapunov
    equation (a − G P)ᵀ E + E (a − G P) = −R(P) (`scipy.linalg.solve_continuous_lyapunov`).
    Where the equation is ill-conditioned (a stiff torque lag, covariances
    decades apart) this takes the residual from up to 1e-9 of ‖P‖ to about
    1e-15, so that any accurate solver, the native FMUs' own included, agrees.
    """
    import scipy.linalg  # here: a run of the native FMUs computes none of this, and loads no scipy

    a, G = Ak.T, Ck.T @ np.linalg.solve(V, Ck)
    P = scipy.linalg.solve_continuous_are(a, Ck.T, W, V)
    for _ in range(NEWTON_STEPS):
        residual = a.T @ P + P @ a - P @ G @ P + W
        correction = scipy.linalg.solve_continuous_lyapunov((a - G @ P).T, -residual)
        P = P + (correction + correction.T) / 2
    return P @ Ck.T @ np.linalg.inv(V)


#: Newton steps that refine the Riccati solution of `kalman_gain`.
NEWTON_STEPS = 2


def covariances(W_state: float, W_force: float, V_position: float, V_attitude: float) -> tuple[np.ndarray, np.ndarray]:
    """The filter's W = diag(W_state on the 15 vehicle states, W_force on the 3 force states) and
    V = diag(V_position on x, y, z, V_attitude on φ, θ, ψ)."""
    dtype = _dtype(W_state, W_force, V_position, V_attitude)
    W = np.diag(np.array([W_state] * N_STATES + [W_force] * 3, dtype=dtype))
    V = np.diag(np.array([V_position] * 3 + [V_attitude] * 3, dtype=dtype))
    return W, V


def estimator_system(model: StateSpace, L: np.ndarray) -> StateSpace:
    """The filter of eq. (23) as a system with inputs (u, y) and output ξ̂k.

    d ξ̂k/dt = (Ak − L Ck) ξ̂k + Bk u + L y.
    """
    A = model.A - L @ model.C
    B = np.hstack([model.B, L])
    return StateSpace(A, B, np.eye(N_AUGMENTED), np.zeros((N_AUGMENTED, B.shape[1])))


def kalman_filter(m: float, Ix: float, Iy: float, Iz: float, T1: float, T2: float, g: float,
                  W_state: float, W_force: float, V_position: float, V_attitude: float) -> StateSpace:
    """The filter of eq. (23) for the vehicle parameters and diagonal covariances.

    W and V are `covariances`; the gain is `kalman_gain`.
    """
    augmented = augmented_model(m, Ix, Iy, Iz, T1, T2, g)
    W, V = covariances(W_state, W_force, V_position, V_attitude)
    values = (W_state, W_force, V_position, V_attitude)
    unsolvable = "the filter's Riccati equation has no finite stabilising solution for them"
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            L = kalman_gain(augmented.A, augmented.C, W, V)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as error:
        raise ParameterError(", ".join(COVARIANCE_PARAMETERS), values, f"{unsolvable} ({error})") from None
    if not np.all(np.isfinite(L)):
        raise ParameterError(", ".join(COVARIANCE_PARAMETERS), values, unsolvable)
    return estimator_system(augmented, L)


# --------------------------------------------------------------------------
# Nonlinear vehicle: the rigid body whose linearisation is eqs. (1)-(6)
# --------------------------------------------------------------------------

#: Variants of `nonlinear_derivative`.
NONLINEAR_RIGID_BODY = 0  # a rigid body whose Jacobian at hover is `plant_matrices`
NONLINEAR_AUTHORS = 1  # the authors' "full model", quirks included
NONLINEAR_VARIANTS = (NONLINEAR_RIGID_BODY, NONLINEAR_AUTHORS)
#: Parameters of the nonlinear vehicle beyond `VEHICLE_PARAMETERS`, in the order `nonlinear_derivative` takes them.
NONLINEAR_PARAMETERS = ("Ir", "Omega_r", "l")


def nonlinear_derivative(xi: list, u: list, m: float, Ix: float, Iy: float, Iz: float, T1: float, T2: float,
                         g: float, Ir: float, Omega_r: float, l: float, variant: int,
                         trig: object = math) -> list:
    """ξ̇ = f(ξ, u) of the nonlinear vehicle, as a list of 15.

    ξ and u are ordered as in `plant_matrices` (u = (T, p_cmd, q_cmd, r_cmd,
    Fx, Fy, Fz)); ``trig`` is `math` for floats or `sympy` for symbols (the
    native build prints the expressions).  z points down; the thrust
    m g + T acts along the body's −z axis, and R = R_z(ψ) R_y(θ) R_x(φ)
    (ZYX Euler angles) turns it into the world frame:

        m Ẍ = m g e_z − (m g + T) R e_z + F.

    ``NONLINEAR_RIGID_BODY``: (p, q, r) are the body rates ω, the Euler angles
    follow Θ̇ = W(Θ)⁻¹ ω, Euler's equations I ω̇ = τ − ω × I ω + Ir Ω_r (q, −p, 0)
    hold with the rotor's gyroscopic term, and the torque lag of eq. (6) is the
    linear plant's, τ̇ = I/(T1·T2)(ω_cmd − ω) − τ/T1.  At hover (ξ = 0, u = 0)
    with Ir·Ω_r = 0 its Jacobian is exactly (A, B) of `plant_matrices`.

    ``NONLINEAR_AUTHORS``: the authors' full model.  (p, q, r) hold the
    Euler-angle rates Θ̇ themselves, the torque is algebraic,
    τ = (I/T2)(ω_cmd − Θ̇) (T1 unused), the arm l scales the roll and pitch
    torques, and Euler's equations act on Θ̇.  The τ slots of ξ are not states
    here: their derivative is 0 (see `authors_torque`).
    """
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, tau_phi, tau_theta, tau_psi = xi
    T, p_cmd, q_cmd, r_cmd, Fx, Fy, Fz = u
    sf, cf = trig.sin(phi), trig.cos(phi)
    st, ct = trig.sin(theta), trig.cos(theta)
    sp, cp = trig.sin(psi), trig.cos(psi)
    thrust = g + T / m  # per unit mass
    accelerations = [-thrust * (cf * st * cp + sf * sp) + Fx / m,
                     -thrust * (cf * st * sp - sf * cp) + Fy / m,
                     g - thrust * cf * ct + Fz / m]
    gyro = Ir * Omega_r
    if variant == NONLINEAR_AUTHORS:
        tau_phi, tau_theta, tau_psi = authors_torque(xi, u, Ix, Iy, Iz, T2)
        euler_rates = [p, q, r]
        rates = [((Iy - Iz) * q * r + gyro * q + l * tau_phi) / Ix,
                 ((Iz - Ix) * p * r - gyro * p + l * tau_theta) / Iy,
                 ((Ix - Iy) * p * q + tau_psi) / Iz]
        torques = [0 * p] * 3
    else:
        turn = sf * q + cf * r
        euler_rates = [p + turn * st / ct, cf * q - sf * r, turn / ct]
        rates = [((Iy - Iz) * q * r + gyro * q + tau_phi) / Ix,
                 ((Iz - Ix) * p * r - gyro * p + tau_theta) / Iy,
                 ((Ix - Iy) * p * q + tau_psi) / Iz]
        lag = 1.0 / (T1 * T2)
        torques = [Ix * lag * (p_cmd - p) - tau_phi / T1,
                   Iy * lag * (q_cmd - q) - tau_theta / T1,
                   Iz * lag * (r_cmd - r) - tau_psi / T1]
    return [vx, vy, vz, *accelerations, *euler_rates, *rates, *torques]


def authors_torque(xi: list, u: list, Ix: float, Iy: float, Iz: float, T2: float) -> list:
    """The authors' algebraic torque τ = (I/T2)(ω_cmd − Θ̇) (``full-model``).

    The nonlinear FMU reports it in the τ slots at the end of each step, with
    the rate commands held over that step.
    """
    return [Ix / T2 * (u[1] - xi[9]), Iy / T2 * (u[2] - xi[10]), Iz / T2 * (u[3] - xi[11])]


def rk4(derivative: Callable[[list], list], x: list, h: float, substeps: int) -> list:
    """x(t + h) by ``substeps`` classical Runge-Kutta steps of ẋ = derivative(x), on lists of floats."""
    dt = h / substeps
    for _ in range(substeps):
        k1 = derivative(x)
        k2 = derivative([a + 0.5 * dt * b for a, b in zip(x, k1)])
        k3 = derivative([a + 0.5 * dt * b for a, b in zip(x, k2)])
        k4 = derivative([a + dt * b for a, b in zip(x, k3)])
        x = [a + dt / 6.0 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
    return x


#: The most substeps `substeps_for` gives a communication step, so that every step ends.
MAX_SUBSTEPS = 1000


def substeps_for(h: float, max_substep: float) -> int:
    """The number of equal substeps of at most ``max_substep`` that cover a step h, capped at `MAX_SUBSTEPS`."""
    ratio = h / max_substep - 1e-9
    return MAX_SUBSTEPS if ratio >= MAX_SUBSTEPS else max(1, math.ceil(ratio))


# --------------------------------------------------------------------------
# Admittance controller, eqs. (15), (16), (25)-(28)
# --------------------------------------------------------------------------

def admittance_system(M: np.ndarray, D: np.ndarray, K: np.ndarray,
                      track_desired_motion: bool = False) -> StateSpace:
    """Admittance controller, eqs. (15), (16) and (25)-(28).

    State ξ_ad = (X_r, v_r); input u_ad = (X_d, Ẋ_d, Ẍ_d, F); output
    (X_r, v_r, a_r) with a_r = v̇_r a direct feed-through.  ``M``, ``D``, ``K``
    are the diagonals (3,) of the apparent inertia, damping and stiffness.
    The sign is that of the authors' files (``docs/model.md``): the reference yields in the
    direction of F.  Symbolic diagonals (sympy) give the expressions that the native build compiles.

    By default this is eq. (16) as the authors ran it, with Ẋ_d = Ẍ_d = 0
    (Sec. III-B): X_d enters only through the stiffness,

        Ẍ_r = M⁻¹ [ F − D Ẋ_r + K (X_d − X_r) ],

    i.e. A_ad of eq. (26) and B_ad of eq. (27) with +M⁻¹.  A moving X_d is then
    followed through the spring alone, lagging and shrunk (Fig. 8).  With
    ``track_desired_motion``, eq. (15) keeps the derivatives of X_d,

        Ẍ_r = Ẍ_d + M⁻¹ [ D (Ẋ_d − Ẋ_r) + K (X_d − X_r) + F ],

    so that X_d is followed exactly when no force acts.
    """
    dtype = _dtype(*M, *D, *K)
    Minv = np.diag(1.0 / np.asarray(M, dtype=dtype))
    Dm = np.diag(np.asarray(D, dtype=dtype))
    Km = np.diag(np.asarray(K, dtype=dtype))
    I3, Z3 = np.eye(3), np.zeros((3, 3))
    A = np.block([[Z3, I3], [-Minv @ Km, -Minv @ Dm]])
    if track_desired_motion:
        B = np.block([[Z3, Z3, Z3, Z3], [Minv @ Km, Minv @ Dm, I3, Minv]])
    else:
        B = np.block([[Z3, Z3, Z3, Z3], [Minv @ Km, Z3, Z3, Minv]])
    C = np.vstack([np.eye(6), A[3:6]])
    Dfeed = np.vstack([np.zeros((6, 12)), B[3:6]])
    return StateSpace(A, B, C, Dfeed)


def initial_reference(desired: np.ndarray, start: np.ndarray, track_desired_motion: bool) -> np.ndarray:
    """ξ_ad(t0) = (X_r, v_r) at the start: on the desired trajectory (X_d, Ẋ_d) with
    ``track_desired_motion``, else at rest at ``start`` (the vehicle's initial position)."""
    if track_desired_motion:
        return np.array(desired[0:6], dtype=float)
    return np.concatenate([np.asarray(start, dtype=float), np.zeros(3)])


def switch_force(F_hat: np.ndarray, threshold: float, mode: int, on: bool) -> np.ndarray:
    """The force the admittance controller sees, after the switch (Sec. V-C).

    ``SWITCH_POSITIVE``: each component passes where F̂i > threshold, else 0
    (the authors' code).  ``SWITCH_ABSOLUTE``: where |F̂i| > threshold.
    ``SWITCH_DWELL``: the whole vector passes while ``on`` (see `DwellSwitch`).
    """
    # Python floats: three elements cost less than one numpy operation on them
    F = F_hat.tolist()
    if mode == SWITCH_POSITIVE:
        return np.array([f if f > threshold else 0.0 for f in F])
    if mode == SWITCH_ABSOLUTE:
        return np.array([f if abs(f) > threshold else 0.0 for f in F])
    return np.array(F) if on else np.zeros(3)


class DwellSwitch:
    """The ECC 2013 switch of reference [1] (``docs/model.md``).

    It turns on once ‖F̂‖ > threshold has held for more than ``dwell`` seconds,
    and off once ‖F̂‖ ≤ threshold has held for more than ``dwell`` seconds.
    `advance` is called once per communication step with the F̂ held over it.
    """

    def __init__(self) -> None:
        self.on = False
        self.elapsed = 0.0

    def advance(self, F_hat: np.ndarray, threshold: float, dwell: float, h: float) -> None:
        """Account for F̂ held over a step of length ``h``."""
        above = float(np.linalg.norm(F_hat)) > threshold
        if above == self.on:
            self.elapsed = 0.0
            return
        self.elapsed += h
        if self.elapsed > dwell:
            self.on, self.elapsed = above, 0.0


# --------------------------------------------------------------------------
# Position and attitude controller, eqs. (9), (10), (13), (14) and (24)
# --------------------------------------------------------------------------

#: The controller's reference input r = (X_r, v_r, a_r, ψ_r).
CONTROLLER_REFERENCE_NAMES = REFERENCE_NAMES + ("psir",)


def controller_gains(kxp: float, kyp: float, kzp: float, kxd: float, kyd: float,
                     kzd: float, kphi: float, ktheta: float, kpsi: float,
                     m: float, g: float, acc_feedforward: bool,
                     reference_rate: bool) -> tuple[np.ndarray, np.ndarray]:
    """Gain matrices of eq. (24), u = K_ξ ξ̂ + K_r r, with r = (X_r, v_r, a_r, ψ_r).

    The laws, with e_x = x_r − x and e_ẋ = ρ ẋ_r − ẋ etc.:

    * eq. (9):  T = −m [kzp e_z + kzd e_ż + f z̈_r]
    * eq. (10): r_cmd = kψ (ψ_r − ψ)
    * eq. (13): θ_r = −(1/g)[kxp e_x + kxd e_ẋ + f ẍ_r]
    * eq. (14): q_cmd = kθ (θ_r − θ) + f θ̇_r
    * roll (the authors' files, ``docs/model.md``): φ_r = +(1/g)[kyp e_y + kyd e_ẏ + f ÿ_r] and
      p_cmd = kφ (φ_r − φ) + f φ̇_r, because ÿ = +gφ.

    ρ = 1 with ``reference_rate``: the velocity errors take the reference's
    rate v_r, eq. (13) as printed (the controller tested alone, Figs. 3 and 4).
    ρ = 0 without: the controller is fed X_r alone, u = K_ξ ξ̂ + K_r X_r of
    eq. (24) with y_ad = X_r, so it damps the vehicle's absolute velocity
    (e_ẋ = −ẋ), as the authors ran the interaction loop (Figs. 6–8).
    f = 1 with ``acc_feedforward`` (the equations as printed), 0 without (the
    authors' code, which reproduces the figures).  With feed-forward, θ̇_r and
    φ̇_r are differentiated along the model (ẍ = −gθ, ÿ = +gφ, eq. 11) with
    zero reference jerk, the reference's rate entering as ρ v_r and ρ a_r;
    ψ̇_r, absent from the inputs, is taken as zero (the φ̇_r printed in eq. 10
    is read as ψ̇_r).
    """
    f = 1.0 if acc_feedforward else 0.0
    rho = 1.0 if reference_rate else 0.0
    # Symbolic gains (sympy) give the expressions that the native build compiles.
    dtype = float if isinstance(kxp, (int, float)) else object
    K_xi = np.zeros((4, N_STATES), dtype=dtype)
    K_r = np.zeros((4, len(CONTROLLER_REFERENCE_NAMES)), dtype=dtype)
    x, y, z, vx, vy, vz, phi, theta, psi = range(9)
    xr, yr, zr, vxr, vyr, vzr, axr, ayr, azr, psir = range(10)
    # eq. (9)
    K_xi[0, z], K_xi[0, vz] = m * kzp, m * kzd
    K_r[0, zr], K_r[0, vzr], K_r[0, azr] = -m * kzp, -rho * m * kzd, -m * f
    # eq. (10)
    K_xi[3, psi], K_r[3, psir] = -kpsi, kpsi
    # eqs. (13), (14): q_cmd = kθ θ_r − kθ θ + f θ̇_r
    K_xi[2, x], K_xi[2, vx] = ktheta * kxp / g, ktheta * kxd / g
    K_r[2, xr], K_r[2, vxr], K_r[2, axr] = -ktheta * kxp / g, -rho * ktheta * kxd / g, -ktheta * f / g
    K_xi[2, theta] = -ktheta
    # θ̇_r = −(1/g)[kxp (ρ ẋ_r − ẋ) + kxd (ρ ẍ_r + gθ)]
    K_r[2, vxr] += -f * rho * kxp / g
    K_xi[2, vx] += f * kxp / g
    K_r[2, axr] += -f * rho * kxd / g
    K_xi[2, theta] += -f * kxd
    # roll channel: p_cmd = kφ φ_r − kφ φ + f φ̇_r
    K_xi[1, y], K_xi[1, vy] = -kphi * kyp / g, -kphi * kyd / g
    K_r[1, yr], K_r[1, vyr], K_r[1, ayr] = kphi * kyp / g, rho * kphi * kyd / g, kphi * f / g
    K_xi[1, phi] = -kphi
    # φ̇_r = (1/g)[kyp (ρ ẏ_r − ẏ) + kyd (ρ ÿ_r − gφ)]
    K_r[1, vyr] += f * rho * kyp / g
    K_xi[1, vy] += -f * kyp / g
    K_r[1, ayr] += f * rho * kyd / g
    K_xi[1, phi] += -f * kyd
    return K_xi, K_r


# --------------------------------------------------------------------------
# Sources: desired trajectory and the human's push (Section V)
# --------------------------------------------------------------------------

TRAJECTORY_POINT = 0
TRAJECTORY_CIRCLE = 1


def desired_trajectory(t: float | np.ndarray, mode: int, point: np.ndarray, centre: np.ndarray,
                       radius: float, omega: float, climb: float) -> np.ndarray:
    """X_d, Ẋ_d, Ẍ_d at time t, stacked as (9,), or (9, n) for n times.

    ``TRAJECTORY_POINT``: X_d = point.  ``TRAJECTORY_CIRCLE``:
    X_d = centre + (R cos ωt, R sin ωt, c t); with c ≠ 0 a spiral (Fig. 4).
    A sympy symbol t gives the expressions that the native build compiles.
    """
    many = isinstance(t, np.ndarray)
    zero = np.zeros(t.shape) if many else 0.0
    if mode == TRAJECTORY_POINT:
        return np.array([point[0] + zero, point[1] + zero, point[2] + zero] + [zero] * 6)
    trig = np if many else math if isinstance(t, (int, float)) else importlib.import_module("sympy")
    c, s = trig.cos(omega * t), trig.sin(omega * t)
    R, w = radius, omega
    return np.array([
        centre[0] + R * c, centre[1] + R * s, centre[2] + climb * t,
        -R * w * s, R * w * c, climb + zero,
        -R * w * w * c, -R * w * w * s, zero,
    ])


def push(t: float | np.ndarray, amplitude: Sequence[float], t_start: float, t_end: float) -> np.ndarray:
    """The human's push: ``amplitude`` for t_start ≤ t < t_end, else zero; (3,) or (3, n).

    Times within `EDGE_TOLERANCE` of an edge (`time_tolerance`: more far from t = 0) count as that edge.
    """
    tolerance = time_tolerance(t, EDGE_TOLERANCE)
    on = (t >= t_start - tolerance) & (t < t_end - tolerance)
    if isinstance(on, bool):  # one time: a numpy product with a bool costs more than the choice
        return np.array(amplitude, dtype=float) if on else np.zeros(3)
    return np.multiply.outer(np.asarray(amplitude, dtype=float), on)


#: The most noise samples one communication step may draw; a step that needs more is refused.
MAX_NOISE_SAMPLES_PER_STEP = 1_000_000
#: Beyond any count of noise samples a run can draw (`MAX_NOISE_SAMPLES_PER_STEP` bounds each step).
_MOST_SAMPLES = 2.0**62
#: Noise samples drawn from the generator at once: a draw of 32 costs little more than a draw of one.
NOISE_BLOCK = 32


class MeasurementNoise:
    """Gaussian measurement noise v of eq. (18), held over each sample period.

    Sample k covers [k·Ts, (k+1)·Ts) from the start time, with the instants
    just before its start: within `EDGE_TOLERANCE` seconds, or a millionth of
    Ts where that is less, or the rounding of the times far from t = 0
    (`time_tolerance`), which `clock_problem` refuses once it is too coarse
    for Ts.  The samples come
    from one seeded numpy generator in order, so a run is reproducible for a
    given seed whatever the communication step.  They are drawn `NOISE_BLOCK`
    at a time, which gives the same samples: numpy fills an array as it draws
    one sample after another.

    ``position_variance`` [m²] is the variance on the x, y and z channels, ``attitude_variance`` [rad²]
    on φ, θ and ψ (the order of `MEASURED_STATES`).
    """

    def __init__(self, position_variance: float, attitude_variance: float, sample_time: float, seed: int,
                 start_time: float) -> None:
        self.std = np.sqrt(np.repeat([position_variance, attitude_variance], 3))
        self.sample_time = sample_time
        self.tolerance = min(EDGE_TOLERANCE, 1e-6 * sample_time)
        self.start_time = start_time
        self.rng = np.random.default_rng(seed)
        self.drawn = np.zeros((0, 6))  # samples drawn from rng and not used yet, times std
        self.index = 0
        self.value = self._draw()

    def clock_problem(self, t: float) -> str | None:
        """Why the samples cannot be told apart at times near t, if they cannot (None if they can)."""
        rounding = time_tolerance(t, self.tolerance, self.start_time)
        if rounding > NOISE_CLOCK_RESOLUTION * self.sample_time and self.std.any():
            return (f"t = {t!r} s is refused: times there are exact to {rounding:.3g} s, too coarse for "
                    f"noise_sample_time = {self.sample_time!r} s (at most {NOISE_CLOCK_RESOLUTION!r} of it)")
        return None

    def _index(self, t: float) -> int:
        samples = (t - self.start_time + time_tolerance(t, self.tolerance, self.start_time)) / self.sample_time
        # a subnormal sample time makes the count overflow: clamped, it is refused as too many samples
        return math.floor(samples) if abs(samples) < _MOST_SAMPLES else int(math.copysign(_MOST_SAMPLES, samples))

    def _draw(self, n: int = 1) -> np.ndarray:
        """The last of the next ``n`` samples."""
        if not self.std.any():
            return np.zeros(6)
        if n > len(self.drawn):
            n -= len(self.drawn)
            self.drawn = self.std * self.rng.standard_normal((max(n, NOISE_BLOCK), 6))
        value, self.drawn = self.drawn[n - 1], self.drawn[n:]
        return value

    def samples_until(self, t: float) -> int:
        """How many new samples `at` (t) would draw."""
        return max(0, self._index(t) - self.index)

    def at(self, t: float) -> np.ndarray:
        """The noise sample for time t (t must not decrease between calls)."""
        n = self.samples_until(t)
        if n:
            self.index += n
            self.value = self._draw(n)
        return self.value

    def samples(self, times: np.ndarray) -> np.ndarray:
        """The samples for non-decreasing ``times`` from a fresh generator, (n, 6).

        Equal to calling `at` for each time in turn: the generator fills an
        array in the same order as it draws one sample after another.
        """
        tolerance = time_tolerance(np.asarray(times, dtype=float), self.tolerance, self.start_time)
        k = np.floor((times - self.start_time + tolerance) / self.sample_time).astype(int)
        if not self.std.any():
            return np.zeros((len(k), 6))
        n = int(k[-1]) - self.index
        later = self.std * self.rng.standard_normal((max(n - len(self.drawn), 0), 6))
        return np.vstack([self.value[None, :], self.drawn[:n], later])[k - self.index]


# --------------------------------------------------------------------------
# Exact discretisation
# --------------------------------------------------------------------------

def zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation over a step h, with `scipy.linalg.expm`.

    Returns (Φ, Γ) with x(t+h) = Φ x(t) + Γ u for u held over the step:
    expm([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]].
    """
    import scipy.linalg  # here, as in kalman_gain

    n, k = B.shape
    block = np.zeros((n + k, n + k))
    block[:n, :n] = A * h
    block[:n, n:] = B * h
    E = scipy.linalg.expm(block)
    return E[:n, :n], E[:n, n:]


class ZohCache:
    """`zoh` of one system, kept for the `ZOH_CACHE_SIZE` step sizes last used.

    Calling it with h returns [Φ Γ], so that x(t+h) = [Φ Γ] (x, u).  A host that
    varies its step at every call costs one expm a step, and no more memory.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray) -> None:
        self.A, self.B = A, B
        self._by_step: dict[float, np.ndarray] = {}

    def __call__(self, h: float) -> np.ndarray:
        matrix = self._by_step.get(h)
        if matrix is None:
            if len(self._by_step) >= ZOH_CACHE_SIZE:
                del self._by_step[next(iter(self._by_step))]  # the oldest
            matrix = self._by_step[h] = np.hstack(zoh(self.A, self.B, h))
        return matrix


#: How many step sizes a `ZohCache` keeps.
ZOH_CACHE_SIZE = 8

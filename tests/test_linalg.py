"""The native FMUs' linear algebra (fmus/native/linalg.c), held to scipy.

``expm`` against `scipy.linalg.expm`, ``zoh`` against `quadcosim.fmus.model.zoh`,
and ``care`` against `quadcosim.fmus.model.kalman_gain`'s Riccati solution
(`scipy.linalg.solve_continuous_are`, refined by Newton steps with
`scipy.linalg.solve_continuous_lyapunov`).  Errors are relative in the max
norm: max |C - scipy| / max |scipy|.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest
import scipy.linalg

from quadcosim.fmus import model
from quadcosim.fmus.native.build import HERE

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
MATRIX = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def linalg(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    library = tmp_path_factory.mktemp("linalg") / "liblinalg.so"
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    str(HERE / "linalg.c"), "-o", str(library), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    lib.expm.argtypes = [ctypes.c_int, MATRIX, MATRIX]
    lib.zoh.argtypes = [ctypes.c_int, ctypes.c_int, MATRIX, MATRIX, ctypes.c_double, MATRIX]
    lib.care.argtypes = [ctypes.c_int, MATRIX, MATRIX, MATRIX, MATRIX]
    lib.care.restype = ctypes.c_char_p
    return lib


def expm(lib: ctypes.CDLL, A: np.ndarray) -> np.ndarray:
    A = np.ascontiguousarray(A, dtype=float)
    E = np.empty_like(A)
    assert lib.expm(A.shape[0], A, E) == 1
    return E


def care(lib: ctypes.CDLL, a: np.ndarray, G: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, bytes | None]:
    a, G, Q = (np.ascontiguousarray(m, dtype=float) for m in (a, G, Q))
    X = np.empty_like(a)
    return X, lib.care(a.shape[0], a, G, Q, X)


def relative(got: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(got - expected).max() / np.abs(expected).max())


def random_vehicle(rng: np.random.Generator) -> tuple[float, ...]:
    """m, Ix, Iy, Iz, T1, T2, g, each log-uniform over a range wider than any quadrotor's."""
    def log_uniform(low: float, high: float, size: int | None = None) -> np.ndarray:
        return np.exp(rng.uniform(np.log(low), np.log(high), size))
    return (log_uniform(0.2, 20), *log_uniform(0.01, 5, 3), *log_uniform(1e-3, 0.1, 2), rng.uniform(1, 20))


def random_covariances(rng: np.random.Generator) -> tuple[float, ...]:
    """W_state, W_force, V_position, V_attitude, each log-uniform over 1e-2 .. 1e4."""
    return tuple(np.exp(rng.uniform(np.log(1e-2), np.log(1e4), 4)))


DEFAULT_VEHICLE = tuple(model.VEHICLE[name] for name in model.VEHICLE_PARAMETERS)
DEFAULT_COVARIANCES = (1000.0, 1000.0, 10.0, 10.0)


def systems(vehicle: tuple[float, ...], covariances: tuple[float, ...],
            admittance: tuple[np.ndarray, ...]) -> dict[str, model.StateSpace]:
    """The three systems the native FMUs discretise."""
    return {"plant": model.plant_matrices(*vehicle), "estimator": model.kalman_filter(*vehicle, *covariances),
            "admittance": model.admittance_system(*admittance)}


def zoh_block(system: model.StateSpace, h: float) -> np.ndarray:
    n, k = system.B.shape
    block = np.zeros((n + k, n + k))
    block[:n, :n], block[:n, n:] = system.A * h, system.B * h
    return block


STEPS = np.geomspace(1e-5, 1.0, 21)


def test_expm_equals_scipy_for_the_models_at_their_defaults(linalg):
    defaults = systems(DEFAULT_VEHICLE, DEFAULT_COVARIANCES, ([2.0] * 3, [0.9] * 3, [0.9] * 3))
    for name, system in defaults.items():
        for h in STEPS:
            block = zoh_block(system, h)
            assert relative(expm(linalg, block), scipy.linalg.expm(block)) < TOLERANCE, (name, h)


def test_expm_equals_scipy_for_the_models_with_random_parameters(linalg):
    rng = np.random.default_rng(11)
    for _ in range(40):
        admittance = tuple(np.exp(rng.uniform(np.log(0.1), np.log(10), 3)) for _ in range(3))
        for name, system in systems(random_vehicle(rng), random_covariances(rng), admittance).items():
            h = float(np.exp(rng.uniform(np.log(1e-5), np.log(0.1))))
            block = zoh_block(system, h)
            assert relative(expm(linalg, block), scipy.linalg.expm(block)) < TOLERANCE, (name, h)


def test_expm_equals_scipy_for_random_matrices_of_every_pade_degree(linalg):
    rng = np.random.default_rng(12)
    for n in range(1, 31):
        for scale in (1e-4, 1e-2, 0.1, 0.5, 1.0, 3.0, 10.0):  # from degree 3 to 13 with squarings
            A = scale * rng.normal(size=(n, n)) / np.sqrt(n)
            assert relative(expm(linalg, A), scipy.linalg.expm(A)) < TOLERANCE, (n, scale)
    assert np.array_equal(expm(linalg, np.zeros((4, 4))), np.eye(4))


def test_zoh_equals_the_models_zoh(linalg):
    system = model.plant_matrices(*DEFAULT_VEHICLE)
    n, k = system.B.shape
    for h in (1e-4, 1e-3, 0.02):
        step = np.empty((n, n + k))
        assert linalg.zoh(n, k, np.ascontiguousarray(system.A), np.ascontiguousarray(system.B), h, step) == 1
        assert relative(step, np.hstack(model.zoh(system.A, system.B, h))) < TOLERANCE


def riccati(vehicle: tuple[float, ...], covariances: tuple[float, ...]) -> tuple[np.ndarray, ...]:
    """The filter's a = Akᵀ, G = Ckᵀ V⁻¹ Ck and W, as `model.kalman_gain` poses them."""
    augmented = model.augmented_model(*vehicle)
    W, V = model.covariances(*covariances)
    return augmented.A.T, augmented.C.T @ np.linalg.solve(V, augmented.C), W, augmented.C, V


@pytest.mark.parametrize("seed", [None, *range(200)])
def test_care_equals_the_kalman_gains_riccati_solution(linalg, seed):
    """For the default parameters (seed None) and randomised ones: X, and the gain L = X Ckᵀ V⁻¹."""
    rng = np.random.default_rng(seed)
    vehicle, covariances = ((DEFAULT_VEHICLE, DEFAULT_COVARIANCES) if seed is None
                            else (random_vehicle(rng), random_covariances(rng)))
    a, G, W, C, V = riccati(vehicle, covariances)
    X, why = care(linalg, a, G, W)
    assert why is None
    L = model.kalman_gain(a.T, C, W, V)
    assert relative(X @ C.T @ np.linalg.inv(V), L) < TOLERANCE
    assert np.all(np.linalg.eigvals(a - G @ X).real < 0)  # the stabilising solution
    if seed is None:  # scipy's solver alone, unrefined, agrees here too
        assert relative(X, scipy.linalg.solve_continuous_are(a, C.T, W, V)) < TOLERANCE


@pytest.mark.parametrize("a, Q, reason", [
    # an undamped oscillator: the Hamiltonian has eigenvalues ±i
    ([[0.0, 1.0], [-1.0, 0.0]], np.zeros((2, 2)), b"eigenvalues on the imaginary axis"),
    # unstable modes that G = 0 cannot move: no X makes a - G X stable
    ([[1.0, 0.0], [0.0, 2.0]], np.eye(2), b"the stable invariant subspace is not a graph [I; X]"),
])
def test_care_refuses_an_equation_without_a_stabilising_solution(linalg, a, Q, reason):
    _, why = care(linalg, np.array(a), np.zeros((2, 2)), Q)
    assert why is not None and reason in why, why

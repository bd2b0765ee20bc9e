"""Soundness on random small PWA systems, through the whole public pipeline.

Each seed builds a 2-mode PWA system that admits a matching by
construction (A_i P + B_i Q_i = P F with a common injective P), a linear
abstraction, default LQR interface gains, then certifies, re-checks the
certificate independently and simulates under a sign-switching disturbance
of the stated size.  Every returned certificate must satisfy (L1)-(L3) and
every bound kind must hold at every sample.
"""

import numpy as np
import pytest
import control as ct

import ctrl_pwa as cp
from checks import independent_check

SEEDS = range(8)
KINDS = ("trajectory", "corrected", "paper")
#: Independent eigenvalue check of an LMI X >= 0: lambda_min(X) >= -tol.
INDEPENDENT_RTOL = 1e-8


def random_matched_system(seed, affine):
    rng = np.random.default_rng(seed)
    n, m = 3, 1
    P = rng.normal(size=(n, m))
    P /= np.linalg.norm(P)
    F = np.array([[rng.uniform(-1.0, 1.0)]])
    # Mode 1 is mode 0 with its input scaled (as in the paper's cases) and
    # its dynamics perturbed; both are then corrected to match P and F.
    A0, B0 = rng.normal(size=(n, n)), rng.normal(size=(n, 1))
    C0 = rng.normal(size=(1, n))
    modes = []
    for i in range(2):
        A = A0 + (0.3 * rng.normal(size=(n, n)) if i else 0.0)
        B = B0 * (rng.uniform(0.5, 2.0) if i else 1.0)
        Q = rng.normal(size=(1, m))
        # Enforce A P + B Q = P F (P has full column rank, pinv(P) P = I).
        A = A + (P @ F - A @ P - B @ Q) @ np.linalg.pinv(P)
        C = C0 + (0.3 * rng.normal(size=(1, n)) if i else 0.0)
        C = C + (1.0 - C @ P) @ np.linalg.pinv(P)     # C P = H = 1
        modes.append(ct.ss(A, B, C, 0))
    a = rng.normal(size=n)
    # the affine boundary a.x = b is crossed where x_1 ~ P x_2 has x_2 = 0.3
    b = 0.3 * float(a @ P[:, 0]) if affine else 0.0
    regions = [cp.Polyhedron([a], [b]), cp.Polyhedron([-a], [-b])]
    bound = 0.2
    concrete = cp.PWASystem(modes, regions, disturbance_bound=bound)
    abstraction = ct.ss(F, [[1.0]], [[1.0]], 0)
    L = -(1.0 + F)                                    # F + G L = -1
    return concrete, abstraction, L, P, bound, rng


@pytest.mark.parametrize("affine", [False, True])
def test_random_systems_are_sound(affine):
    certified = switched = 0
    for seed in SEEDS:
        concrete, abstraction, L, P, bound, rng = random_matched_system(
            seed, affine)
        try:
            asim = cp.ApproximateSimulation(concrete, abstraction, L=L)
        except cp.GainError:
            continue                  # an LQR gain can miss by a margin
        assert np.allclose(asim.P @ np.linalg.pinv(asim.P) @ P, P)
        try:
            cert = asim.certify(lam=0.3)
        except cp.CertificateError as err:
            assert err.pair in asim.pairs
            continue
        independent_check(cert, [asim.joint(*p) for p in asim.pairs],
                          tol=INDEPENDENT_RTOL, scale="M")
        certified += 1
        x2_0 = np.array([rng.uniform(-1, 1)])
        x1_0 = P @ x2_0 + 0.1 * rng.normal(size=3)
        times = np.arange(0.0, 5.0, 0.4)
        signs = rng.choice([-1.0, 1.0], size=(times.size, 3))
        w = (times, signs * bound / np.sqrt(3))
        resp = asim.simulate(5.0, x1_0, x2_0,
                             lambda t: np.array([3.0 * np.sin(t)]),
                             disturbance=w, max_switches=400)
        assert resp.status in ("completed", "max_switches")
        assert resp.disturbance_ok
        for kind in KINDS:
            assert np.all(resp.error_norm <= resp.bound(kind)), (seed, kind)
        switched += len(set(resp.active_pairs[:, 0].tolist())) > 1
    # the test must have exercised the pipeline, not skipped every seed,
    # and some runs must have switched modes
    assert certified >= 5
    assert switched >= 2

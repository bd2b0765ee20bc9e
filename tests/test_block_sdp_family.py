"""The family of instances of bench_scale --family (tests/family_modes.py,
issue 23 item 2) at a size for the suite: the generator's claim of
feasibility by construction checked in numpy, and the constraint-
generation loop with the block_sdp master certifying each layout without
a Clarabel fallback, proven, and at the optimum the Clarabel master finds
(an independent solver)."""

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.certification.constraint_generation import \
    certify_constraint_generation
from checks import certify_objective as objective
from family_modes import common_lyapunov_margin, family_instance
from test_constraint_generation import OBJECTIVE_RTOL

LAM = 0.1


@pytest.mark.parametrize("layout, cond", [("strips", 1e3),
                                          ("arrangement", 30.0)])
def test_family_instance_certifies_without_fallback(layout, cond):
    con, absys, P0 = family_instance(layout, 24, 5, seed=3, cond=cond)
    asim = cp.ApproximateSimulation(con, absys)       # P solved
    # the matching found a P with the constructed one's range
    Q, _ = np.linalg.qr(P0)
    assert np.linalg.norm(asim.P - Q @ (Q.T @ asim.P)) \
        < 1e-8 * np.linalg.norm(asim.P)
    joints = [asim.joint(*p) for p in asim.pairs]
    # feasible by construction: one M_0 satisfies every pair's (L3)
    # strictly (the sufficient condition of family_modes, in numpy)
    _, top = common_lyapunov_margin(joints, LAM)
    assert top < 0
    cert, info = certify_constraint_generation(joints, LAM,
                                               return_info=True)
    assert info["fallbacks"] == 0 and "block_sdp" in cert.status
    assert cert.prove().ok
    ref = certify_constraint_generation(joints, LAM, master="clarabel")
    assert objective(cert) == pytest.approx(objective(ref),
                                            rel=OBJECTIVE_RTOL)

"""The balancing T of constraint generation given by the caller (the
lambda search computes it once, issue 23): the same certificate bit for
bit as the loop's own, and a malformed T refused with a typed error."""

import numpy as np
import pytest

from ctrl_pwa.certification.constraint_generation import \
    certify_constraint_generation
from ctrl_pwa.certification.lmi import balance_scales
from ctrl_pwa.errors import ModelError
from family_modes import family_instance
import ctrl_pwa as cp


def _joints():
    con, absys, _ = family_instance("strips", 12, 4, 0, 30.0)
    asim = cp.ApproximateSimulation(con, absys)
    return {p: asim.joint(*p) for p in asim.pairs}


def test_given_balance_is_the_loops_own_bit_for_bit():
    joints = _joints()
    T = balance_scales(joints)
    a = certify_constraint_generation(joints, 0.5)
    b = certify_constraint_generation(joints, 0.5, balance=T)
    assert T is not None and not np.all(T == 1.0)    # balancing is used
    assert np.array_equal(a.balance, b.balance)
    assert a.bound == b.bound
    for p in a.pairs:
        assert np.array_equal(a.M[p], b.M[p])
        assert np.array_equal(a.W[p], b.W[p])


def test_malformed_balance_refused():
    joints = _joints()
    N = next(iter(joints.values())).N
    with pytest.raises(ModelError, match="balance must be"):
        certify_constraint_generation(joints, 0.5, balance=np.ones(N + 1))
    with pytest.raises(ModelError, match="balance must be"):
        certify_constraint_generation(joints, 0.5, balance=-np.ones(N))

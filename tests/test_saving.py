"""save/load: round trip bit for bit, re-verification, tampering refused."""

import json
import math

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.io import saving


@pytest.fixture(scope="module")
def case1_asim():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    return case, asim


def _same_cert(a, b):
    assert a.lam == b.lam and a.pairs == b.pairs
    assert a.structure == b.structure and a.solver == b.solver
    for p in a.pairs:
        assert np.array_equal(a.M[p], b.M[p])
        assert a.m[p] == b.m[p]
        assert a.lifted[p] == b.lifted[p]
        for X, Y in ((a.U, b.U), (a.W, b.W)):
            if p in X:
                assert np.array_equal(X[p], Y[p])
        for f in ("A_prime", "B1", "B2", "C_prime", "Ebar", "Delta"):
            assert np.array_equal(getattr(a.joints[p], f),
                                  getattr(b.joints[p], f))
        assert a.gains(p) == b.gains(p)


def test_pwasystem_round_trip(tmp_path):
    sys = cp.cases.case2().concrete
    back = cp.load(cp.save(sys, tmp_path / "sys.json"))
    assert isinstance(back, cp.PWASystem) and back.nmodes == sys.nmodes
    for i in range(sys.nmodes):
        for get in (sys.A, sys.B, sys.C):
            assert np.array_equal(get(i), getattr(back, get.__name__)(i))
        assert np.array_equal(sys.regions[i].E, back.regions[i].E)
        assert np.array_equal(sys.regions[i].f, back.regions[i].f)
        assert np.array_equal(sys.offsets[i], back.offsets[i])
    assert np.array_equal(sys.disturbance_bound, back.disturbance_bound)
    assert back.state_labels == sys.state_labels


def test_asim_save_load_verify_identical(case1_asim, tmp_path):
    case, asim = case1_asim
    path = tmp_path / "asim.json"
    cp.save(asim, path)
    doc = json.loads(path.read_text())
    vers = doc["content"]["versions"]
    assert vers["ctrl_pwa"] == cp.__version__
    assert vers["solver"]["name"] == asim.certificate.solver
    # the default path's master is ctrl_pwa's own block_sdp: its version is
    # the package's (a solver from a distribution gives that one's)
    assert asim.certificate.solver == "block_sdp"
    assert vers["solver"]["version"] == cp.__version__
    back = cp.load(path)
    assert isinstance(back, cp.ApproximateSimulation)
    assert back.pairs == asim.pairs
    assert np.array_equal(back.P, asim.P)
    for a, b in zip(back.K + back.L, asim.K + asim.L):
        assert np.array_equal(a, b)
    _same_cert(asim.certificate, back.certificate)
    assert back.certificate.verify().ok
    for kind in ("corrected", "paper"):
        assert back.precision(case.x1_0, case.x2_0, 1.0, 1.0, kind=kind,
                              kappa=case.kappa) == \
            asim.precision(case.x1_0, case.x2_0, 1.0, 1.0, kind=kind,
                           kappa=case.kappa)
    # the same run gives the same bounds, sample for sample
    r0 = asim.simulate(1.0, case.x1_0, case.x2_0, case.ubar)
    r1 = back.simulate(1.0, case.x1_0, case.x2_0, case.ubar)
    np.testing.assert_array_equal(r0.time, r1.time)
    for kind in ("trajectory", "corrected", "paper"):
        np.testing.assert_array_equal(r0.bound(kind, kappa=case.kappa),
                                      r1.bound(kind, kappa=case.kappa))


def test_certificate_round_trip(case1_asim, tmp_path):
    _, asim = case1_asim
    cert = asim.certificate
    back = cp.load(cp.save(cert, tmp_path / "cert.json"))
    _same_cert(cert, back)
    assert back.precision() == cert.precision() == cert.bound
    assert back.verify().ok


def _first_M_entry(node):
    """Path to the first number of the first M array in the JSON tree."""
    M = node["content"]["data"]["certificate"]["M"]["__dict__"][0][1]
    return M["__ndarray__"][0]


@pytest.mark.parametrize("what", ["M", "lam"])
def test_changed_number_is_refused(case1_asim, tmp_path, what):
    _, asim = case1_asim
    path = tmp_path / "asim.json"
    cp.save(asim, path)
    doc = json.loads(path.read_text())
    if what == "M":
        row = _first_M_entry(doc)
        row[0] = row[0] * (1 + 1e-9)          # a tiny change
    else:
        doc["content"]["data"]["certificate"]["lam"] = 1.0000001
    path.write_text(json.dumps(doc))
    with pytest.raises(cp.CertificateError, match="changed after it was"):
        cp.load(path)


def test_recomputed_checksum_still_needs_a_valid_certificate(case1_asim,
                                                             tmp_path):
    # someone edits lambda and recomputes the checksum: the LMIs of the
    # loaded set-up no longer hold, so verification refuses the file
    _, asim = case1_asim
    path = tmp_path / "asim.json"
    cp.save(asim, path)
    doc = json.loads(path.read_text())
    doc["content"]["data"]["certificate"]["lam"] = 50.0
    doc["sha256"] = saving._checksum(doc["content"])
    path.write_text(json.dumps(doc))
    with pytest.raises(cp.CertificateError, match="does not verify"):
        cp.load(path)


def test_set_up_changed_after_certify_is_refused(case1_asim, tmp_path):
    # a gain changed (checksum recomputed): the rebuilt joint systems are
    # not the certified ones
    _, asim = case1_asim
    path = tmp_path / "asim.json"
    cp.save(asim, path)
    doc = json.loads(path.read_text())
    K0 = doc["content"]["data"]["K"][0]["__ndarray__"]
    K0[0][0] = K0[0][0] * 1.01
    doc["sha256"] = saving._checksum(doc["content"])
    path.write_text(json.dumps(doc))
    with pytest.raises(cp.CertificateError, match="differs from the one"):
        cp.load(path)


def test_not_a_ctrl_pwa_file(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"a": 1}')
    with pytest.raises(cp.CertificateError, match="not a file written"):
        cp.load(p)
    p.write_text("not json")
    with pytest.raises(cp.CertificateError, match="not JSON"):
        cp.load(p)
    with pytest.raises(cp.ModelError, match="save\\(\\) takes"):
        cp.save(42, tmp_path / "y.json")


def test_non_finite_values_round_trip():
    data = {"a": math.inf, "b": [np.nan], (0, 1): np.arange(3.0)}
    back = saving._dec(json.loads(json.dumps(saving._enc(data))))
    assert back["a"] == math.inf and np.isnan(back["b"][0])
    assert np.array_equal(back[(0, 1)], np.arange(3.0))


def test_balance_and_offset_compensation_round_trip(tmp_path):
    """What issues 9 and 12 added to a set-up survives save/load: the
    balancing T of a badly scaled certificate (verify checks through it)
    and compensate_offsets=False (without it the loaded joint systems
    differ from the saved ones and load refuses the file)."""
    import control as ct
    from paper_cases import case1_in_units
    from test_scaling import SCALE
    asim = case1_in_units(SCALE)
    cert = asim.certify(lam=1.0)
    assert cert.balance is not None
    back = cp.load(cp.save(asim, tmp_path / "scaled.json"))
    np.testing.assert_array_equal(back.certificate.balance, cert.balance)
    _same_cert(cert, back.certificate)

    modes = [ct.ss([[0.0, 1.0], [0.0, -d]], [[0.0], [b]], [[1.0, 0.0]], 0)
             for d, b in ((0.5, 1.0), (0.2, 0.5))]
    sys = cp.PWASystem(modes, [([[-1.0, 0.0]], [0.0]),
                               ([[1.0, 0.0]], [0.0])],
                       offsets=[[0.0, -0.8], [0.0, 0.5]],
                       disturbance_bound=0.05)
    off = cp.ApproximateSimulation(sys, ct.ss([[0.0]], [[1.0]], [[1.0]], 0),
                                   K=[[[-4.0, -3.0]], [[-8.0, -6.0]]],
                                   L=[[-1.0]], compensate_offsets=False)
    off.certify(lam=1.0)
    back = cp.load(cp.save(off, tmp_path / "offsets.json"))
    assert back.compensate_offsets is False
    _same_cert(off.certificate, back.certificate)
    for p in off.pairs:
        assert back.joint(*p).c_bound == off.joint(*p).c_bound

"""cp.load against malformed and forged files (issue 19, items 3 and 10).

Every test edits a file that `save` wrote and, like an attacker would,
recomputes its SHA-256 checksum (`saving._checksum`), so that only the
validation of `load` stands between the file and a "verified" object.

Which error: the identity of the file (``format``, ``format_version``,
``content.kind``, the checksum) and everything about the certificate's
meaning (pairs, joint systems, the set-up it belongs to, the LMIs) raise
`CertificateError`; a content that does not have the layout `save`
writes (keys, JSON types, shapes, finiteness, depth) raises `ModelError`.
Both messages name the JSON path of the field.
"""

import copy
import json

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.io import saving
from checks import forged_M


@pytest.fixture(scope="module")
def case1():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.9)
    return case, asim


@pytest.fixture(scope="module")
def case2():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=2.0)
    return case, asim


@pytest.fixture(scope="module")
def saved(case1, tmp_path_factory):
    """The JSON documents of Case 1's set-up and of its certificate."""
    _, asim = case1
    d = tmp_path_factory.mktemp("saved")
    out = {}
    for name, obj in (("asim", asim), ("cert", asim.certificate),
                      ("pwa", asim.concrete)):
        out[name] = json.loads(cp.save(obj, d / f"{name}.json") and
                               (d / f"{name}.json").read_text())
    return out


def _write(doc, tmp_path, name="forged.json", checksum=True):
    doc = copy.deepcopy(doc) if not isinstance(doc, str) else doc
    path = tmp_path / name
    if isinstance(doc, str):
        path.write_text(doc)
        return path
    if checksum and isinstance(doc.get("content"), (dict, list)):
        doc["sha256"] = saving._checksum(doc["content"])
    path.write_text(json.dumps(doc))
    return path


def _cert(doc):
    data = doc["content"]["data"]
    return data["certificate"] if "certificate" in data else data


def _rows(pairdict):
    return pairdict["__dict__"]


# ---------------------------------------------------------------------------
# reproducer of item 3: a certificate that covers none of the pairs
# ---------------------------------------------------------------------------
def test_empty_pairs_with_recomputed_checksum_does_not_load(case2, tmp_path):
    """Issue 19 item 3: Case 2 with ``"pairs": []`` (and no multipliers)
    loaded as verified with precision 0.153 instead of 33.8, and simulate
    then raised a raw KeyError."""
    _, asim = case2
    doc = json.loads(cp.save(asim, tmp_path / "c2.json") and
                     (tmp_path / "c2.json").read_text())
    cert = _cert(doc)
    for f in ("M", "m", "U", "W", "lifted", "joints"):
        cert[f] = {"__dict__": []}
    cert["pairs"] = []
    with pytest.raises(cp.CertificateError, match=r"certificate\.pairs"):
        cp.load(_write(doc, tmp_path))


def test_pairs_list_emptied_alone_does_not_load(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    _cert(doc)["pairs"] = []
    with pytest.raises(cp.CertificateError, match="pairs"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("kind", ["asim", "cert"])
def test_one_pair_removed_from_the_list(saved, tmp_path, kind):
    """The pair stays in M, U, W, ...: the mappings no longer match the
    list."""
    doc = copy.deepcopy(saved[kind])
    _cert(doc)["pairs"]= _cert(doc)["pairs"][1:]
    with pytest.raises(cp.CertificateError, match="pair"):
        cp.load(_write(doc, tmp_path))


def test_one_pair_removed_everywhere_from_a_set_up(saved, tmp_path):
    """Removed consistently from every mapping, the certificate is a
    certificate of fewer pairs: not of this set-up."""
    doc = copy.deepcopy(saved["asim"])
    cert = _cert(doc)
    gone = cert["pairs"].pop(1)
    for f in ("M", "m", "U", "W", "lifted", "joints"):
        cert[f]["__dict__"] = [r for r in _rows(cert[f]) if r[0] != gone]
    with pytest.raises(cp.CertificateError, match=r"lacks pair\(s\) \[\(1, 0\)\]") \
            as err:
        cp.load(_write(doc, tmp_path))
    assert err.value.pair == (1, 0)


def test_pairs_permuted_in_the_list(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    cert = _cert(doc)
    cert["pairs"] = cert["pairs"][::-1]
    with pytest.raises(cp.CertificateError, match="another order"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("kind", ["asim", "cert"])
def test_joint_systems_permuted_between_pairs(saved, tmp_path, kind):
    """The joint systems of pairs (0, 0) and (1, 0) swapped under their
    keys: the stored pair labels give it away."""
    doc = copy.deepcopy(saved[kind])
    rows = _rows(_cert(doc)["joints"])
    rows[0][1], rows[1][1] = rows[1][1], rows[0][1]
    with pytest.raises(cp.CertificateError, match=r"joints\[\(0, 0\)\]\.pair"):
        cp.load(_write(doc, tmp_path))


def test_joint_systems_permuted_with_their_labels(saved, tmp_path):
    """Swapped with their labels in a set-up file: the rebuilt joint
    systems differ from the saved ones."""
    doc = copy.deepcopy(saved["asim"])
    rows = _rows(_cert(doc)["joints"])
    a, b = rows[0][1], rows[1][1]
    rows[0][1], rows[1][1] = (dict(b, pair=a["pair"]),
                              dict(a, pair=b["pair"]))
    with pytest.raises(cp.CertificateError, match="differs from the one"):
        cp.load(_write(doc, tmp_path))


# ---------------------------------------------------------------------------
# edited numbers, checksum recomputed
# ---------------------------------------------------------------------------
def _scale_ndarray(obj, factor):
    obj["__ndarray__"] = (np.array(obj["__ndarray__"]) * factor).tolist()


@pytest.mark.parametrize("kind", ["asim", "cert"])
def test_M_halved_breaks_L1(saved, tmp_path, kind):
    doc = copy.deepcopy(saved[kind])
    for _, M in _rows(_cert(doc)["M"]):
        _scale_ndarray(M, 0.5)
    with pytest.raises(cp.CertificateError, match="L1") as err:
        cp.load(_write(doc, tmp_path))
    assert err.value.pair is not None and err.value.margin < 0


def test_one_entry_of_M_edited_breaks_common_structure(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    M = _rows(_cert(doc)["M"])[0][1]
    M["__ndarray__"][0][0] *= 1.0 + 1e-6
    with pytest.raises(cp.CertificateError, match="does not verify"):
        cp.load(_write(doc, tmp_path))


def test_lam_raised_breaks_L3(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    _cert(doc)["lam"] = 50.0
    with pytest.raises(cp.CertificateError, match="L3"):
        cp.load(_write(doc, tmp_path))


def test_negative_multiplier_is_refused(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    U = _rows(_cert(doc)["U"])[0][1]
    U["__ndarray__"] = (-np.abs(np.array(U["__ndarray__"])) - 1.0).tolist()
    with pytest.raises(cp.CertificateError, match="U>=0"):
        cp.load(_write(doc, tmp_path))


def test_joint_matrix_of_a_certificate_file_edited(saved, tmp_path):
    """A standalone certificate is verified against its own stored joint
    systems: make one pair's A' much less stable."""
    doc = copy.deepcopy(saved["cert"])
    A = _rows(_cert(doc)["joints"])[0][1]["A_prime"]
    A["__ndarray__"] = (np.array(A["__ndarray__"])
                        + 10.0 * np.eye(len(A["__ndarray__"]))).tolist()
    with pytest.raises(cp.CertificateError, match="L3"):
        cp.load(_write(doc, tmp_path))


# ---------------------------------------------------------------------------
# a certificate moved to another set-up
# ---------------------------------------------------------------------------
def test_case1_certificate_in_a_case2_file(saved, case2, tmp_path):
    _, asim2 = case2
    doc = json.loads(cp.save(asim2, tmp_path / "c2.json") and
                     (tmp_path / "c2.json").read_text())
    doc["content"]["data"]["certificate"] = copy.deepcopy(_cert(saved["asim"]))
    with pytest.raises(cp.CertificateError, match="pairs"):
        cp.load(_write(doc, tmp_path))


def test_certificate_moved_to_a_set_up_with_other_gains(case1, tmp_path):
    """Same pairs, other gains K: the joint systems differ."""
    case, asim = case1
    other = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                     K=[1.5 * np.asarray(k) for k in case.K],
                                     L=case.L)
    other.certificate = None
    doc = json.loads(cp.save(other, tmp_path / "o.json") and
                     (tmp_path / "o.json").read_text())
    a = json.loads(cp.save(asim, tmp_path / "a.json") and
                   (tmp_path / "a.json").read_text())
    doc["content"]["data"]["certificate"] = _cert(a)
    with pytest.raises(cp.CertificateError, match="differs from the one") \
            as err:
        cp.load(_write(doc, tmp_path))
    assert err.value.pair == (0, 0)


def test_disturbance_bound_changed_in_the_set_up(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    db = doc["content"]["data"]["concrete"]["disturbance_bound"]
    _scale_ndarray(db, 0.5)
    with pytest.raises(cp.CertificateError, match="c_bound"):
        cp.load(_write(doc, tmp_path))


# ---------------------------------------------------------------------------
# balance
# ---------------------------------------------------------------------------
def test_balance_that_spreads_the_data_is_refused(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    N = len(_rows(_cert(doc)["M"])[0][1]["__ndarray__"])
    T = np.ones(N)
    T[0] = 2.0 ** 20
    _cert(doc)["balance"] = saving._enc(T)
    with pytest.raises(cp.CertificateError, match="balance"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("balance", [
    [1.0, 1.0],                       # wrong length
    "neg",                            # a negative entry
    {"__float__": "nan"},             # not an array
])
def test_malformed_balance_is_a_schema_error(saved, tmp_path, balance):
    doc = copy.deepcopy(saved["cert"])
    N = len(_rows(_cert(doc)["M"])[0][1]["__ndarray__"])
    if balance == "neg":
        T = np.ones(N)
        T[1] = -1.0
        balance = saving._enc(T)
    elif isinstance(balance, list):
        balance = saving._enc(np.array(balance))
    _cert(doc)["balance"] = balance
    with pytest.raises(cp.ModelError, match=r"content\.data\.balance"):
        cp.load(_write(doc, tmp_path))


# ---------------------------------------------------------------------------
# version, kind and other read-loosely fields (issue 19 item 10)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("version", [True, 1.0, 2, "1", None, 0])
def test_format_version_must_be_the_integer(saved, tmp_path, version):
    doc = copy.deepcopy(saved["asim"])
    doc["format_version"] = version
    with pytest.raises(cp.CertificateError, match="format_version"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("kind", ["Foo", None, 1, ["PWASystem"]])
def test_unknown_kind(saved, tmp_path, kind):
    doc = copy.deepcopy(saved["pwa"])
    doc["content"]["kind"] = kind
    with pytest.raises(cp.CertificateError, match="content.kind"):
        cp.load(_write(doc, tmp_path))


def test_certificate_file_relabelled_as_a_set_up(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    doc["content"]["kind"] = "ApproximateSimulation"
    with pytest.raises(cp.ModelError, match="content.data: missing key"):
        cp.load(_write(doc, tmp_path))


def test_structure_must_be_known(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    _cert(doc)["structure"] = "xyz"
    with pytest.raises(cp.ModelError,
                       match=r"certificate\.structure: expected one of "
                             r"\['common', 'per_pair'\]"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("value", ["no", 0, 1, None])
def test_compensate_offsets_must_be_a_json_boolean(saved, tmp_path, value):
    doc = copy.deepcopy(saved["asim"])
    doc["content"]["data"]["compensate_offsets"] = value
    with pytest.raises(cp.ModelError, match="compensate_offsets: expected a "
                                            "JSON boolean"):
        cp.load(_write(doc, tmp_path))


def test_lifted_must_be_a_json_boolean(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    _rows(_cert(doc)["lifted"])[0][1] = 0
    with pytest.raises(cp.ModelError, match=r"lifted\[\(0, 0\)\]"):
        cp.load(_write(doc, tmp_path))


def test_unknown_key_is_refused(saved, tmp_path):
    doc = copy.deepcopy(saved["asim"])
    _cert(doc)["trusted"] = True
    with pytest.raises(cp.ModelError, match=r"unknown key\(s\) \['trusted'\]"):
        cp.load(_write(doc, tmp_path))


def test_unknown_top_level_key_is_refused(saved, tmp_path):
    doc = copy.deepcopy(saved["pwa"])
    doc["note"] = "hi"
    with pytest.raises(cp.ModelError, match="unknown key"):
        cp.load(_write(doc, tmp_path))


# ---------------------------------------------------------------------------
# the malformed files of item 10: each typed, naming the field
# ---------------------------------------------------------------------------
def test_nan_literal(saved, tmp_path):
    """Raised ValueError from the checksum."""
    text = json.dumps(saved["cert"]).replace('"lam": 1.9', '"lam": NaN')
    assert "NaN" in text
    with pytest.raises(cp.CertificateError, match="literal NaN"):
        cp.load(_write(text, tmp_path))


@pytest.mark.parametrize("depth", [40, 100_000])
def test_deep_nesting(saved, tmp_path, depth):
    """Raised RecursionError."""
    doc = copy.deepcopy(saved["pwa"])
    text = json.dumps(doc)[:-1] + ', "x": ' + "[" * depth + "]" * depth + "}"
    with pytest.raises(cp.ModelError, match="nested deeper"):
        cp.load(_write(text, tmp_path))


def test_list_as_content(saved, tmp_path):
    """Raised AttributeError."""
    doc = copy.deepcopy(saved["pwa"])
    doc["content"] = [doc["content"]]
    with pytest.raises(cp.CertificateError, match="content.kind"):
        cp.load(_write(doc, tmp_path))


def test_list_as_data(saved, tmp_path):
    doc = copy.deepcopy(saved["pwa"])
    doc["content"]["data"] = [doc["content"]["data"]]
    with pytest.raises(cp.ModelError, match="content.data: expected an "
                                            "object"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("where, key", [
    ("top", "sha256"), ("content", "versions"), ("data", "modes"),
    ("cert", "lam"), ("cert", "joints"), ("joint", "Ebar")])
def test_missing_keys(saved, tmp_path, where, key):
    """Raised KeyError."""
    doc = copy.deepcopy(saved["cert"] if where in ("cert", "joint")
                        else saved["pwa"])
    obj = {"top": doc, "content": doc["content"],
           "data": doc["content"]["data"], "cert": _cert(doc),
           "joint": None}[where]
    if where == "joint":
        obj = _rows(_cert(doc)["joints"])[0][1]
    del obj[key]
    with pytest.raises((cp.ModelError, cp.CertificateError),
                       match=key if where != "top" else "sha256") as err:
        cp.load(_write(doc, tmp_path, checksum=where != "top"))
    assert "missing" in str(err.value) or "sha256" in str(err.value)


def test_ragged_array(saved, tmp_path):
    doc = copy.deepcopy(saved["pwa"])
    A = doc["content"]["data"]["modes"][1]["A"]
    A["__ndarray__"][2] = A["__ndarray__"][2][:-1]
    with pytest.raises(cp.ModelError, match=r"modes\[1\]\.A\.__ndarray__"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("dtype, entry", [
    ("<f8", "1.5"), ("<f8", True), ("<f8", None), ("<U3", 1.0),
    ("object", 1.0)])
def test_wrong_dtype_array(saved, tmp_path, dtype, entry):
    doc = copy.deepcopy(saved["pwa"])
    B = doc["content"]["data"]["modes"][0]["B"]
    B["dtype"] = dtype
    B["__ndarray__"][0][0] = entry
    with pytest.raises(cp.ModelError, match=r"modes\[0\]\.B"):
        cp.load(_write(doc, tmp_path))


def test_A_of_the_wrong_size(saved, tmp_path):
    """Raised control's ControlDimension."""
    doc = copy.deepcopy(saved["pwa"])
    doc["content"]["data"]["modes"][2]["A"] = saving._enc(np.eye(5))
    with pytest.raises(cp.ModelError,
                       match=r"modes\[2\]\.A.*shape \[6, 6\]"):
        cp.load(_write(doc, tmp_path))


def test_declared_shape_differs_from_the_data(saved, tmp_path):
    doc = copy.deepcopy(saved["pwa"])
    doc["content"]["data"]["offsets"][0]["shape"] = [3, 2]
    with pytest.raises(cp.ModelError, match=r"offsets\[0\]"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("kind", ["asim", "cert"])
def test_lam_nan(saved, tmp_path, kind):
    """Raised LinAlgError from verify."""
    doc = copy.deepcopy(saved[kind])
    _cert(doc)["lam"] = {"__float__": "nan"}
    with pytest.raises(cp.ModelError,
                       match=r"\.lam: expected a finite number > 0"):
        cp.load(_write(doc, tmp_path))


@pytest.mark.parametrize("value", ["1.9", True, -1.0, 0.0, [1.9]])
def test_lam_of_the_wrong_type(saved, tmp_path, value):
    doc = copy.deepcopy(saved["cert"])
    _cert(doc)["lam"] = value
    with pytest.raises(cp.ModelError, match=r"content\.data\.lam"):
        cp.load(_write(doc, tmp_path))


def test_overflowing_number(saved, tmp_path):
    """1e400 is valid JSON and reads as inf: the checksum (allow_nan=False)
    raised a raw ValueError."""
    text = json.dumps(saved["cert"]).replace('"lam": 1.9', '"lam": 1e400')
    with pytest.raises(cp.ModelError, match=r"content\.data\.lam.*not "
                                            r"finite"):
        cp.load(_write(text, tmp_path))


def test_pair_of_the_wrong_type(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    _cert(doc)["pairs"][0] = {"__tuple__": [0, "0"]}
    with pytest.raises(cp.ModelError, match=r"pairs\[0\]\.__tuple__\[1\]"):
        cp.load(_write(doc, tmp_path))


def test_duplicate_pair_in_a_mapping(saved, tmp_path):
    doc = copy.deepcopy(saved["cert"])
    rows = _rows(_cert(doc)["M"])
    rows.append(copy.deepcopy(rows[0]))
    with pytest.raises(cp.ModelError, match="appears twice"):
        cp.load(_write(doc, tmp_path))


def test_genuine_files_still_load(saved, tmp_path, case1):
    """The validation refuses nothing that save writes."""
    case, asim = case1
    back = cp.load(_write(saved["asim"], tmp_path, checksum=False))
    assert back.pairs == asim.pairs
    assert back.certificate.precision() == asim.certificate.precision()
    assert list(cp.load(_write(saved["cert"], tmp_path)).pairs) == asim.pairs
    assert cp.load(_write(saved["pwa"], tmp_path)).nmodes == 3


# ---------------------------------------------------------------------------
# issue 19, item 2: the forged certificate verifies in floats, but load
# proves, so it does not load (checksum recomputed as an attacker would)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["asim", "cert"])
def test_forged_certificate_with_recomputed_checksum_does_not_load(
        case1, saved, tmp_path, kind):
    _, asim = case1
    cert = asim.certificate
    p0 = cert.pairs[0]
    forged = forged_M(np.asarray(cert.M[p0]), cert.joints[p0].n)
    doc = copy.deepcopy(saved[kind])
    c = _cert(doc)
    for _, M in _rows(c["M"]):
        M["__ndarray__"] = forged.tolist()
    for _, U in _rows(c["U"]):
        U["__ndarray__"] = np.zeros_like(np.array(U["__ndarray__"])).tolist()
    with pytest.raises(cp.CertificateError, match="not proven") as err:
        cp.load(_write(doc, tmp_path))
    assert err.value.pair is not None

"""Save and load PWA systems, approximate-simulation set-ups and
certificates in one portable JSON file.

`save` writes a `~ctrl_pwa.systems.pwa.PWASystem` (paper eq. (1)), an
`~ctrl_pwa.hierarchy.approx.ApproximateSimulation` set-up (concrete system,
abstraction, P, K_i, L_j, R_ij of paper eqs. (10), (21), and its certificate
if it has one) or a `~ctrl_pwa.certification.certificate.Certificate` (Mbar, U_p, W_p,
lambda of paper eqs. (14)-(26) with the joint systems it was
computed for).  This is an extension beyond the paper; the file format is
described on the docs page "Coming from python-control".

The file is JSON: the structure as objects, each array as
``{"__ndarray__": nested lists, "dtype": ..., "shape": ...}`` (floats are
written with Python's shortest round-trip representation, so every number
is read back bit for bit).  It records the versions of ctrl_pwa,
python-control, numpy and the solver that produced the certificate, and a
SHA-256 checksum of its content.

`load` validates the file strictly before it builds anything, and every
refusal names the field by its JSON path:

* `CertificateError` for the file's identity: not a ctrl_pwa file, a
  ``format_version`` that is not exactly the integer `FORMAT_VERSION`
  (``true`` and ``1.0`` are refused), an unknown ``content.kind``, NaN or
  Infinity literals, a content that no longer matches its checksum;
* `ModelError` for the layout: exact keys (unknown keys refused; only
  ``balance``, ``pair_lam``, ``compensate_offsets``, the label lists and
  a system's optional ``disturbance_matrix``, ``disturbance_remainder``,
  ``error_box`` and ``linearization_method`` may be absent, as in older
  files), JSON types (numbers not bools or strings, booleans JSON
  booleans, ``structure`` in
  `~ctrl_pwa.certification.certificate.STRUCTURES`, ``linearization_method``
  ``"rigorous"`` or ``"sampled"``, an ``error_box`` of one
  ``(lower, upper)`` per mode with lower <= upper and no NaN), rectangular finite float64 arrays
  of the declared and expected shapes, nesting at most `MAX_DEPTH`;
* `CertificateError` for the certificate's meaning: its pairs (at least
  one, each once) are the keys of every per-pair mapping; in an
  `~ctrl_pwa.hierarchy.approx.ApproximateSimulation` file they are the rebuilt
  set-up's pairs in its order, every joint system equals the rebuilt one
  (to ``defaults["saving.rebuild_rtol"]``), and the certificate verifies
  (`Certificate.verify`, in numpy) against the *rebuilt* joint systems.

The checksum catches accidents, not an adversary (who could recompute
it); what makes a loaded certificate trustworthy is the re-verification,
which does not depend on who wrote the file.
"""

import hashlib
import json
import logging
import math
import os
from importlib import metadata

import numpy as np
import control as ct

from .._version import __version__
from ..hierarchy.approx import ApproximateSimulation
from ..certification.certificate import STRUCTURES, Certificate
from ..config import get_default
from ..errors import CertificateError, ModelError, PWAError
from ..relation.joint import JointSystem
from ..systems.pwa import PWASystem
from ..systems.pwa_checks import LINEARIZATION_METHODS

__all__ = ["save", "load", "FORMAT_VERSION"]

_log = logging.getLogger(__name__)

#: Version of the file layout written by `save`.
FORMAT_VERSION = 1

_MAGIC = "ctrl_pwa"


# ---------------------------------------------------------------------------
# plain-JSON encoding of arrays, tuples and dicts with tuple keys
# ---------------------------------------------------------------------------
def _enc(x):
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "fiub":
            raise ModelError(f"cannot save an array of dtype {x.dtype}.")
        return {"__ndarray__": x.tolist(), "dtype": x.dtype.str,
                "shape": list(x.shape)}
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, tuple):
        return {"__tuple__": [_enc(v) for v in x]}
    if isinstance(x, list):
        return [_enc(v) for v in x]
    if isinstance(x, dict):
        if all(isinstance(k, str) and not k.startswith("__") for k in x):
            return {k: _enc(v) for k, v in x.items()}
        return {"__dict__": [[_enc(k), _enc(v)] for k, v in x.items()]}
    if x is None or isinstance(x, (bool, int, float, str)):
        if isinstance(x, float) and not np.isfinite(x):
            return {"__float__": repr(x)}
        return x
    raise ModelError(f"cannot save a value of type {type(x).__name__}.")


def _dec(x):
    if isinstance(x, list):
        return [_dec(v) for v in x]
    if isinstance(x, dict):
        if "__ndarray__" in x:
            arr = np.array(x["__ndarray__"], dtype=np.dtype(x["dtype"]))
            return arr.reshape(x["shape"])
        if "__tuple__" in x:
            return tuple(_dec(v) for v in x["__tuple__"])
        if "__dict__" in x:
            return {_dec(k): _dec(v) for k, v in x["__dict__"]}
        if "__float__" in x:
            return float(x["__float__"])
        return {k: _dec(v) for k, v in x.items()}
    return x


def _canonical(content):
    return json.dumps(content, sort_keys=True, separators=(",", ":"),
                      allow_nan=False)


def _checksum(content):
    return hashlib.sha256(_canonical(content).encode()).hexdigest()


def _version(dist):
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _versions(cert=None):
    out = {"ctrl_pwa": __version__, "control": ct.__version__,
           "numpy": np.__version__}
    if cert is not None:
        solver = str(cert.solver)
        out["backend"] = {"name": cert.backend,
                          "version": _version(cert.backend)}
        out["solver"] = {"name": solver, "version": _version(solver.lower())}
    return out


# ---------------------------------------------------------------------------
# strict reading of a file's content (issue 19: 14 of 14 malformed files
# raised raw exceptions, and loosely read fields loaded as something else)
# ---------------------------------------------------------------------------
#: Deepest nesting of objects and lists a file written by `save` may have
#: (the deepest written is about 12: content.data.certificate.joints
#: .__dict__[k][1].A_prime.__ndarray__[i][j]); anything deeper is refused
#: before it is checksummed or decoded (no RecursionError).
MAX_DEPTH = 32

_FLOAT64 = ("<f8", ">f8")
_KINDS = ("PWASystem", "ApproximateSimulation", "Certificate")


class _SchemaError(ModelError):
    """Internal: a schema violation at a JSON path; re-raised by `load` as
    `ModelError` with the file's name."""


def _fail(path, expected, got):
    text = repr(got)
    if len(text) > 60:
        text = text[:57] + "..."
    raise _SchemaError(f"{path}: expected {expected}, got {text}")


def _depth_ok(doc):
    """Iterative depth check (a recursive walk would itself overflow)."""
    stack = [(doc, 1, "")]
    while stack:
        x, d, path = stack.pop()
        if d > MAX_DEPTH:
            raise _SchemaError(
                f"{path or 'the file'}: nested deeper than {MAX_DEPTH} "
                "levels; a file written by ctrl_pwa.save() is not")
        if isinstance(x, dict):
            stack.extend((v, d + 1, f"{path}.{k}") for k, v in x.items())
        elif isinstance(x, list):
            stack.extend((v, d + 1, f"{path}[{i}]") for i, v in enumerate(x))


def _first_nonfinite(doc):
    """JSON path of the first float that is not finite (``1e400`` is valid
    JSON and reads as inf), or None."""
    stack = [(doc, "")]
    while stack:
        x, path = stack.pop()
        if isinstance(x, float) and not math.isfinite(x):
            return path.lstrip(".")
        if isinstance(x, dict):
            stack.extend((v, f"{path}.{k}") for k, v in x.items())
        elif isinstance(x, list):
            stack.extend((v, f"{path}[{i}]") for i, v in enumerate(x))
    return None


def _keys(x, path, required, optional=()):
    """``x`` is a JSON object with every key of ``required``, no key
    outside ``required`` and ``optional``."""
    if not isinstance(x, dict):
        _fail(path, f"an object with keys {sorted(required)}", x)
    missing = [k for k in required if k not in x]
    if missing:
        raise _SchemaError(f"{path}: missing key(s) {missing}")
    unknown = sorted(k for k in x if k not in required and k not in optional)
    if unknown:
        raise _SchemaError(
            f"{path}: unknown key(s) {unknown}; the keys of this format "
            f"version are {sorted(set(required) | set(optional))}")
    return x


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _float(x, path, low=None, strict=False, allow_nonfinite=False,
           none=False):
    """A JSON number (not a bool, not a string); non-finite only as
    ``{"__float__": ...}`` where ``allow_nonfinite``; ``low`` is a lower
    bound (exclusive with ``strict``)."""
    if none and x is None:
        return None
    what = "a finite number" + ("" if low is None else
                                f" {'>' if strict else '>='} {low:g}")
    if allow_nonfinite and isinstance(x, dict) and set(x) == {"__float__"}:
        if x["__float__"] in ("nan", "inf", "-inf"):
            return float(x["__float__"])
        _fail(path + ".__float__", "'nan', 'inf' or '-inf'", x["__float__"])
    if not _is_number(x) or not math.isfinite(float(x)):
        _fail(path, what, x)
    v = float(x)
    if low is not None and (v < low or (strict and v == low)):
        _fail(path, what, x)
    return v


def _int(x, path, low=0):
    if not isinstance(x, int) or isinstance(x, bool) or x < low:
        _fail(path, f"an integer >= {low}", x)
    return x


def _bool(x, path):
    if not isinstance(x, bool):
        _fail(path, "a JSON boolean (true or false)", x)
    return x


def _str(x, path, none=False, choices=None):
    if none and x is None:
        return None
    if not isinstance(x, str):
        _fail(path, "a string" + (" or null" if none else ""), x)
    if choices is not None and x not in choices:
        _fail(path, f"one of {list(choices)}", x)
    return x


def _list(x, path, item, length=None):
    if not isinstance(x, list):
        _fail(path, "a list", x)
    if length is not None and len(x) != length:
        _fail(path, f"a list of {length} entries", f"{len(x)} entries")
    return [item(v, f"{path}[{k}]") for k, v in enumerate(x)]


def _tuple(x, path, length, item):
    _keys(x, path, ("__tuple__",))
    return tuple(_list(x["__tuple__"], path + ".__tuple__", item, length))


def _pair(x, path):
    return _tuple(x, path, 2, lambda v, q: _int(v, q))


def _pairdict(x, path, item):
    """``{"__dict__": [[pair, value], ...]}`` with distinct pairs; the
    value reader gets the pair."""
    _keys(x, path, ("__dict__",))
    rows = x["__dict__"]
    if not isinstance(rows, list):
        _fail(path + ".__dict__", "a list of [pair, value]", rows)
    out = {}
    for k, row in enumerate(rows):
        q = f"{path}.__dict__[{k}]"
        if not isinstance(row, list) or len(row) != 2:
            _fail(q, "a [pair, value] list", row)
        p = _pair(row[0], q + "[0]")
        if p in out:
            raise _SchemaError(f"{q}: pair {p} appears twice")
        out[p] = item(row[1], f"{path}[{p}]", p)
    return out


def _leaves_ok(data, path, ndim):
    """Nested lists of depth ``ndim`` whose leaves are JSON numbers."""
    stack = [(data, 0, path)]
    while stack:
        x, d, q = stack.pop()
        if d == ndim:
            if not _is_number(x):
                _fail(q, "a number", x)
        elif not isinstance(x, list):
            _fail(q, f"a list (nesting depth {ndim})", x)
        else:
            stack.extend((v, d + 1, f"{q}[{i}]") for i, v in enumerate(x))


def _array(x, path, shape=None, ndim=None, low=None, strict=False):
    """An ``{"__ndarray__", "dtype", "shape"}`` object holding a float64
    array: the declared shape is that of the data (rectangular), equal
    to ``shape`` (None entries are free) or of ``ndim`` dimensions, every
    entry a finite number (>= or > ``low`` if given)."""
    _keys(x, path, ("__ndarray__", "dtype", "shape"))
    _str(x["dtype"], path + ".dtype", choices=_FLOAT64)
    dims = _list(x["shape"], path + ".shape", lambda v, q: _int(v, q))
    ndim = len(shape) if shape is not None else ndim
    if ndim is not None and len(dims) != ndim:
        _fail(path + ".shape", f"{ndim} dimensions", dims)
    _leaves_ok(x["__ndarray__"], path + ".__ndarray__", len(dims))
    try:
        arr = np.array(x["__ndarray__"], dtype=float)
    except (TypeError, ValueError):
        _fail(path + ".__ndarray__", f"a rectangular array of shape {dims}",
              "ragged rows")
    if arr.size == 0 and math.prod(dims) == 0:
        arr = arr.reshape(dims)         # tolist() of a (0, n) array is []
    if list(arr.shape) != dims:
        _fail(path + ".__ndarray__", f"data of the declared shape {dims}",
              f"shape {list(arr.shape)}")
    if shape is not None and any(w is not None and w != d
                                 for w, d in zip(shape, dims)):
        want = ["any" if w is None else w for w in shape]
        _fail(path + ".shape", f"shape {want}", dims)
    if not np.all(np.isfinite(arr)):
        _fail(path, "finite entries", "NaN or inf")
    if low is not None and arr.size and (
            np.min(arr) < low or (strict and np.min(arr) == low)):
        _fail(path, f"entries {'>' if strict else '>='} {low:g}",
              float(np.min(arr)))
    return arr


def _r_ss(x, path, n=None, p=None, q=None):
    """A StateSpace's {A, B, C, D, name}, sizes consistent (and equal to
    n states, p inputs, q outputs where given)."""
    _keys(x, path, ("A", "B", "C", "D", "name"))
    A = _array(x["A"], path + ".A", (n, n))
    n = A.shape[0]
    if A.shape[1] != n or n < 1:
        _fail(path + ".A", "a square matrix with at least one state",
              f"shape {list(A.shape)}")
    B = _array(x["B"], path + ".B", (n, p))
    C = _array(x["C"], path + ".C", (q, n))
    D = _array(x["D"], path + ".D", (C.shape[0], B.shape[1]))
    return {"A": A, "B": B, "C": C, "D": D,
            "name": _str(x["name"], path + ".name", none=True)}


def _r_pwa(x, path):
    _keys(x, path, ("modes", "regions", "offsets", "disturbance_bound",
                    "name"),
          ("state_labels", "input_labels", "output_labels",
           "disturbance_matrix", "disturbance_remainder", "error_box",
           "linearization_method"))
    if not isinstance(x["modes"], list) or not x["modes"]:
        _fail(path + ".modes", "a non-empty list of modes", x["modes"])
    first = _r_ss(x["modes"][0], path + ".modes[0]")
    n, p = first["B"].shape
    q = first["C"].shape[0]
    modes = [first] + [_r_ss(m, f"{path}.modes[{k + 1}]", n, p, q)
                       for k, m in enumerate(x["modes"][1:])]
    nm = len(modes)

    def region(v, qpath):
        E, f = _tuple(v, qpath, 2, lambda a, r: a)
        E = _array(E, qpath + ".__tuple__[0]", (None, n))
        f = _array(f, qpath + ".__tuple__[1]", (E.shape[0],))
        return (E, f)

    out = {"modes": modes,
           "regions": _list(x["regions"], path + ".regions", region, nm),
           "offsets": _list(x["offsets"], path + ".offsets",
                            lambda v, r: _array(v, r, (n,)), nm),
           "disturbance_bound": _array(x["disturbance_bound"],
                                       path + ".disturbance_bound", (nm,),
                                       low=0.0),
           "name": _str(x["name"], path + ".name", none=True)}
    if "disturbance_matrix" in x:       # structured disturbances (D_i)
        out["disturbance_matrix"] = _list(
            x["disturbance_matrix"], path + ".disturbance_matrix",
            lambda v, r: _array(v, r, (n, None)), nm)
    if "disturbance_remainder" in x:
        out["disturbance_remainder"] = _array(
            x["disturbance_remainder"], path + ".disturbance_remainder",
            (nm,), low=0.0)
    if "error_box" in x:                # where the bound holds (issue 21)
        out["error_box"] = _list(x["error_box"], path + ".error_box",
                                 lambda v, r: _box(v, r, n + p), nm)
    if "linearization_method" in x:
        out["linearization_method"] = _str(
            x["linearization_method"], path + ".linearization_method",
            choices=LINEARIZATION_METHODS)
    for attr, size in (("state_labels", n), ("input_labels", p),
                       ("output_labels", q)):
        if attr in x:
            out[attr] = _list(x[attr], f"{path}.{attr}",
                              lambda v, r: _str(v, r), size)
    return out


def _box(x, path, size):
    """One mode's error box ``(lower, upper)``: two lists of ``size``
    numbers, infinite entries as ``{"__float__": "-inf"/"inf"}`` (not
    NaN), lower <= upper entrywise."""
    lo, hi = _tuple(x, path, 2, lambda v, q: _list(
        v, q, lambda a, r: _float(a, r, allow_nonfinite=True), size))
    for k, (a, b) in enumerate(zip(lo, hi)):
        if math.isnan(a) or math.isnan(b):
            _fail(f"{path}.__tuple__[{0 if math.isnan(a) else 1}][{k}]",
                  "a number or -inf/inf (not NaN)", "nan")
        if a > b:
            _fail(f"{path}.__tuple__[0][{k}]",
                  f"a lower bound <= the upper bound {b!r}", a)
    return (np.array(lo), np.array(hi))


def _r_joint(x, path, pair):
    _keys(x, path, ("pair",) + ("n", "m", "c_bound") + _JOINT_FIELDS,
          ("L", "D", "c_perp"))
    own = _pair(x["pair"], path + ".pair")
    if own != pair:
        raise CertificateError(
            f"{path}.pair: the joint system stored under pair {pair} says it "
            f"is pair {own}; the file was edited (pairs permuted?).")
    n = _int(x["n"], path + ".n", 1)
    m = _int(x["m"], path + ".m", 1)
    N = n + m
    out = {"pair": own, "n": n, "m": m,
           "c_bound": _float(x["c_bound"], path + ".c_bound", 0.0)}
    out["A_prime"] = _array(x["A_prime"], path + ".A_prime", (N, N))
    out["B1"] = _array(x["B1"], path + ".B1", (N, None))
    out["B2"] = _array(x["B2"], path + ".B2", (N, None))
    out["C_prime"] = _array(x["C_prime"], path + ".C_prime", (None, N))
    out["Ebar"] = _array(x["Ebar"], path + ".Ebar", (None, N + 1))
    out["Delta"] = _array(x["Delta"], path + ".Delta", (n, None))
    if "L" in x:                         # the abstraction's gain L_j
        out["L"] = _array(x["L"], path + ".L", (None, m))
    if "D" in x:                         # structured disturbances
        out["D"] = _array(x["D"], path + ".D", (n, None))
        out["c_perp"] = _float(x.get("c_perp", 0.0), path + ".c_perp", 0.0)
    return out


def _r_cert(x, path):
    _keys(x, path, _CERT_FIELDS + ("joints",), ("balance", "pair_lam"))
    pairs = _list(x["pairs"], path + ".pairs", _pair)
    if not pairs:
        raise CertificateError(f"{path}.pairs: a certificate must cover at "
                               "least one pair, got [].")
    if len(set(pairs)) != len(pairs):
        raise CertificateError(f"{path}.pairs: a pair appears twice in "
                               f"{pairs}.")
    joints = _pairdict(x["joints"], path + ".joints", _r_joint)
    _same_pairs(pairs, joints, path + ".joints")
    sizes = {p: (J["n"] + J["m"], J["Ebar"].shape[0])
             for p, J in joints.items()}
    out = {"pairs": pairs, "joints": joints}
    out["M"] = _pairdict(x["M"], path + ".M", lambda v, q, p: _array(
        v, q, (sizes[p][0],) * 2) if p in sizes else _no_pair(q, p))
    out["U"] = _pairdict(x["U"], path + ".U", lambda v, q, p: _array(
        v, q, (sizes[p][1],) * 2) if p in sizes else _no_pair(q, p))
    out["W"] = _pairdict(x["W"], path + ".W", lambda v, q, p: _array(
        v, q, (sizes[p][1],) * 2) if p in sizes else _no_pair(q, p))
    out["m"] = _pairdict(x["m"], path + ".m",
                         lambda v, q, p: _float(v, q, 0.0))
    out["lifted"] = _pairdict(x["lifted"], path + ".lifted",
                              lambda v, q, p: _bool(v, q))
    for f in ("M", "U", "W", "m", "lifted"):
        _same_pairs(pairs, out[f], f"{path}.{f}")
    out["lam"] = _float(x["lam"], path + ".lam", 0.0, strict=True)
    out["structure"] = _str(x["structure"], path + ".structure",
                            choices=STRUCTURES)
    for f in ("solver", "status", "backend"):
        out[f] = _str(x[f], f"{path}.{f}")
    out["solve_time"] = _float(x["solve_time"], path + ".solve_time", 0.0)
    out["ubar_sup"] = _float(x["ubar_sup"], path + ".ubar_sup", 0.0)
    out["x2_sup"] = _float(x["x2_sup"], path + ".x2_sup", 0.0)
    out["margin"] = _float(x["margin"], path + ".margin", 0.0)
    out["search"] = _list(x["search"], path + ".search", lambda v, q: _tuple(
        v, q, 2, lambda a, r: _float(a, r, allow_nonfinite=True, none=True)))
    out["lam_max"] = _float(x["lam_max"], path + ".lam_max", 0.0,
                            strict=True, none=True)
    out["bound"] = _float(x["bound"], path + ".bound", 0.0,
                          allow_nonfinite=True)
    N = next(iter(sizes.values()))[0]
    bal = x.get("balance")
    out["balance"] = (None if bal is None else
                      _array(bal, path + ".balance", (N,), low=0.0,
                             strict=True))
    pl = x.get("pair_lam")
    if pl is not None:
        pl = _pairdict(pl, path + ".pair_lam",
                       lambda v, q, p: _float(v, q, 0.0, strict=True))
        _same_pairs(pairs, pl, path + ".pair_lam")
    out["pair_lam"] = pl
    return out


def _no_pair(path, pair):
    raise CertificateError(f"{path}: pair {pair} is not among the "
                           "certificate's pairs.")


def _same_pairs(pairs, mapping, path):
    missing = [p for p in pairs if p not in mapping]
    extra = [p for p in mapping if p not in pairs]
    if missing or extra:
        raise CertificateError(
            f"{path}: must hold exactly the certificate's pairs; missing "
            f"{missing}, not certified {extra}.")


def _r_asim(x, path):
    _keys(x, path, ("concrete", "abstraction_kind", "abstraction", "P", "K",
                    "L", "R", "abstraction_switching", "certificate"),
          ("compensate_offsets",))
    conc = _r_pwa(x["concrete"], path + ".concrete")
    kind = _str(x["abstraction_kind"], path + ".abstraction_kind",
                choices=("PWASystem", "StateSpace"))
    if kind == "PWASystem":
        abst = _r_pwa(x["abstraction"], path + ".abstraction")
        amodes = abst["modes"]
    else:
        abst = _r_ss(x["abstraction"], path + ".abstraction")
        amodes = [abst]
    n1, p1 = conc["modes"][0]["B"].shape
    n2, p2 = amodes[0]["B"].shape
    out = {"concrete": conc, "abstraction_kind": kind, "abstraction": abst,
           "P": _array(x["P"], path + ".P", (n1, n2))}
    out["K"] = _list(x["K"], path + ".K", lambda v, q: _array(v, q, (p1, n1)),
                     len(conc["modes"]))
    out["L"] = _list(x["L"], path + ".L", lambda v, q: _array(v, q, (p2, n2)),
                     len(amodes))
    out["R"] = _pairdict(x["R"], path + ".R",
                         lambda v, q, p: _array(v, q, (p1, p2)))
    out["abstraction_switching"] = _str(
        x["abstraction_switching"], path + ".abstraction_switching",
        choices=("projected", "own"))
    if "compensate_offsets" in x:
        out["compensate_offsets"] = _bool(x["compensate_offsets"],
                                          path + ".compensate_offsets")
    c = x["certificate"]
    out["certificate"] = None if c is None else _r_cert(
        c, path + ".certificate")
    return out


def _r_versions(x, path):
    def name_version(v, q):
        _keys(v, q, ("name", "version"))
        return {k: _str(v[k], f"{q}.{k}", none=True) for k in v}
    _keys(x, path, ("ctrl_pwa", "control", "numpy"), ("backend", "solver"))
    return {k: (name_version(v, f"{path}.{k}") if k in ("backend", "solver")
                else _str(v, f"{path}.{k}", none=True))
            for k, v in x.items()}


def _read(doc):
    """The checked file: (kind, versions, data) with data decoded, or
    _SchemaError / CertificateError naming the JSON path."""
    _keys(doc, "(top level)", ("format", "format_version", "sha256",
                               "content"))
    content = _keys(doc["content"], "content", ("kind", "versions", "data"))
    kind = _str(content["kind"], "content.kind", choices=_KINDS)
    vers = _r_versions(content["versions"], "content.versions")
    reader = {"PWASystem": _r_pwa, "ApproximateSimulation": _r_asim,
              "Certificate": _r_cert}[kind]
    return kind, vers, reader(content["data"], "content.data")


# ---------------------------------------------------------------------------
# object <-> plain data
# ---------------------------------------------------------------------------
def _ss_data(sys):
    return {"A": np.asarray(sys.A, float), "B": np.asarray(sys.B, float),
            "C": np.asarray(sys.C, float), "D": np.asarray(sys.D, float),
            "name": sys.name}


def _ss_build(d):
    return ct.ss(d["A"], d["B"], d["C"], d["D"], name=d["name"])


def _pwa_data(sys):
    out = _pwa_plain(sys)
    # optional fields (a structured disturbance, docs/theory/structured.md);
    # absent for the paper's model, so files without them load unchanged
    Ds = getattr(sys, "disturbance_matrix", None)
    if Ds is not None:
        out["disturbance_matrix"] = [np.asarray(D, float) for D in Ds]
        out["disturbance_remainder"] = np.asarray(sys.disturbance_remainder,
                                                  float)
    # optional: where the disturbance bound holds and how it was obtained
    # (issue 21); absent for a model given as such
    if sys.error_box is not None:
        out["error_box"] = [([float(v) for v in lo], [float(v) for v in hi])
                            for lo, hi in sys.error_box]
    if sys.linearization_method is not None:
        out["linearization_method"] = sys.linearization_method
    return out


def _pwa_plain(sys):
    return {"modes": [_ss_data(m) for m in sys.modes],
            "regions": [(np.asarray(R.E, float), np.asarray(R.f, float))
                        for R in sys.regions],
            "offsets": [np.asarray(c, float) for c in sys.offsets],
            "disturbance_bound": np.asarray(sys.disturbance_bound, float),
            "name": sys.name,
            "state_labels": list(sys.state_labels),
            "input_labels": list(sys.input_labels),
            "output_labels": list(sys.output_labels)}


def _pwa_build(d):
    sys = PWASystem([_ss_build(m) for m in d["modes"]],
                    [tuple(r) for r in d["regions"]], offsets=d["offsets"],
                    disturbance_bound=d["disturbance_bound"], name=d["name"],
                    disturbance_matrix=d.get("disturbance_matrix"),
                    disturbance_remainder=d.get("disturbance_remainder"),
                    error_box=d.get("error_box"),
                    linearization_method=d.get("linearization_method"))
    for attr in ("state_labels", "input_labels", "output_labels"):
        labels = d.get(attr)
        if labels is not None and len(labels) == len(getattr(sys, attr)):
            # python-control keeps labels in a name -> index map
            setattr(sys, attr[:-7] + "_index",
                    {lab: k for k, lab in enumerate(labels)})
    return sys


_JOINT_FIELDS = ("A_prime", "B1", "B2", "C_prime", "Ebar", "Delta")


def _joint_data(J):
    out = {"pair": tuple(int(k) for k in J.pair), "n": int(J.n),
           "m": int(J.m), "c_bound": float(J.c_bound)}
    for f in _JOINT_FIELDS:
        out[f] = np.asarray(getattr(J, f), float)
    L = (getattr(J, "meta", None) or {}).get("L")
    if L is not None:                          # optional (u2_sup form)
        out["L"] = np.asarray(L, float)
    if getattr(J, "D", None) is not None:      # optional (structured)
        out["D"] = np.asarray(J.D, float)
        out["c_perp"] = float(J.c_perp)
    return out


def _joint_build(d):
    return JointSystem(d["pair"], d["n"], d["m"],
                       *[d[f] for f in _JOINT_FIELDS], d["c_bound"],
                       meta={} if d.get("L") is None else {"L": d["L"]},
                       D=d.get("D"), c_perp=float(d.get("c_perp", 0.0)))


_CERT_FIELDS = ("lam", "pairs", "M", "m", "U", "W", "lifted", "structure",
                "solver", "status", "solve_time", "ubar_sup", "x2_sup",
                "margin", "search", "lam_max", "bound", "backend")


def _cert_data(cert):
    out = {f: getattr(cert, f) for f in _CERT_FIELDS}
    # the balancing T of a badly scaled problem: verify checks through it
    out["balance"] = (None if cert.balance is None
                      else np.asarray(cert.balance, float))
    # per-pair decay rates (None: one lambda): verify checks each (L3)
    out["pair_lam"] = (None if cert.pair_lam is None else
                       {p: float(v) for p, v in cert.pair_lam.items()})
    out["pairs"] = [tuple(int(k) for k in p) for p in cert.pairs]
    out["search"] = [tuple(s) for s in cert.search]
    out["joints"] = {p: _joint_data(J) for p, J in cert.joints.items()}
    return out


def _cert_build(d, joints):
    kw = {f: d[f] for f in _CERT_FIELDS}
    kw["pairs"] = [tuple(p) for p in kw["pairs"]]
    kw["search"] = [tuple(s) for s in kw["search"]]
    kw["balance"] = d.get("balance")           # absent in older files
    kw["pair_lam"] = d.get("pair_lam")         # absent in older files
    return Certificate(joints=joints, **kw)


def _asim_data(asim):
    abst = asim.abstraction
    out = {"concrete": _pwa_data(asim.concrete),
           "abstraction_kind": ("PWASystem" if isinstance(abst, PWASystem)
                                else "StateSpace"),
           "abstraction": (_pwa_data(abst) if isinstance(abst, PWASystem)
                           else _ss_data(abst)),
           "P": np.asarray(asim.P, float),
           "K": [np.asarray(k, float) for k in asim.K],
           "L": [np.asarray(v, float) for v in asim.L],
           "R": {p: np.asarray(v, float) for p, v in asim.R.items()},
           "abstraction_switching": asim.abstraction_switching,
           "compensate_offsets": bool(asim.compensate_offsets),
           "certificate": (None if asim.certificate is None
                           else _cert_data(asim.certificate))}
    return out


def _asim_build(d, rtol):
    abst = (_pwa_build(d["abstraction"])
            if d["abstraction_kind"] == "PWASystem"
            else _ss_build(d["abstraction"]))
    # the stored gains are in the paper's sign (u = K x)
    asim = ApproximateSimulation(
        _pwa_build(d["concrete"]), abst, P=d["P"], K=list(d["K"]),
        L=list(d["L"]), R=dict(d["R"]),
        abstraction_switching=d["abstraction_switching"],
        compensate_offsets=d.get("compensate_offsets", True))
    if d["certificate"] is not None:
        c = d["certificate"]
        # the certificate must be for exactly this set-up: its pairs are
        # the set-up's admissible pairs, in the set-up's order (save writes
        # them so), and each joint system is the rebuilt one (below)
        saved, own = list(c["pairs"]), list(asim.pairs)
        if saved != own:
            missing = [p for p in own if p not in saved]
            extra = [p for p in saved if p not in own]
            what = (f"lacks pair(s) {missing}" if missing else
                    f"covers pair(s) {extra} the set-up does not admit"
                    if extra else "lists the pairs in another order")
            raise CertificateError(
                f"content.data.certificate.pairs: the certificate {what}; "
                f"the loaded set-up's pairs are {own}, the certificate's "
                f"{saved}.  A certificate covers every admissible pair of "
                "its own set-up; certify the loaded set-up again "
                "(asim.certify()).",
                pair=(missing or extra or [None])[0])
        rebuilt = {}
        for p, jd in c["joints"].items():
            try:
                J = asim.joint(*p)
            except Exception as exc:
                raise CertificateError(
                    f"the saved certificate covers pair {p}, which the "
                    f"loaded set-up does not admit ({exc}).") from None
            _same_joint(J, jd, rtol)
            rebuilt[p] = J
        cert = _cert_build(c, rebuilt)
        _verify(cert, "the loaded set-up")
        asim.certificate = cert
    return asim


def _same_joint(J, saved, rtol):
    """The rebuilt joint system must be the one that was certified.

    Every matrix is compared entrywise to ``rtol * max(1, largest entry)``
    (`~ctrl_pwa.tolerances.REBUILD_RTOL`, 1e-9: rebuilding from the saved
    P and gains is bit-exact with the same library versions, the slack is
    for other BLAS/LAPACK builds).  The tolerance does not weaken the
    check of the LMIs: the certificate is verified against the *rebuilt*
    joint systems J, never against the saved ones, so a saved joint
    system within the tolerance only records what was certified."""
    p = tuple(J.pair)
    where = f"content.data.certificate.joints[{p}]"
    for f in ("n", "m"):
        if int(getattr(J, f)) != int(saved[f]):
            raise CertificateError(
                f"{where}.{f}: the loaded set-up has {f} = {getattr(J, f)}, "
                f"the certificate was computed for {saved[f]}; it belongs "
                "to another set-up.  Certify the loaded set-up again "
                "(asim.certify()).", pair=p)
    for f in _JOINT_FIELDS:
        a, b = np.asarray(getattr(J, f), float), saved[f]
        scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
        diff = (float(np.max(np.abs(a - b), initial=0.0))
                if a.shape == b.shape else np.inf)
        if diff > rtol * scale:
            raise CertificateError(
                f"{where}.{f}: pair {p}: the loaded set-up rebuilds a joint "
                f"system whose {f} differs from the one the certificate was "
                f"computed for ("
                + (f"shape {list(a.shape)} against {list(b.shape)}"
                   if a.shape != b.shape else
                   f"by {diff:.3g}, more than {rtol:g} x {scale:.3g}")
                + "): the certificate belongs to another set-up, or the "
                "file was made by another version of ctrl_pwa.  Certify the "
                "loaded set-up again (asim.certify()).", pair=p)
    Ds = saved.get("D")
    same_D = (Ds is None) == (J.D is None) and (
        Ds is None or (np.shape(J.D) == np.shape(Ds) and float(np.max(
            np.abs(np.asarray(J.D, float) - Ds), initial=0.0)) <= rtol))
    cp_s = float(saved.get("c_perp", 0.0))
    if not same_D or abs(float(J.c_perp) - cp_s) > rtol * max(1.0, cp_s) \
            or abs(float(J.c_bound) - float(saved["c_bound"])) > \
            rtol * max(1.0, abs(float(saved["c_bound"]))):
        raise CertificateError(
            f"{where}.c_bound: pair {p}: the disturbance bound of the loaded "
            f"set-up ({float(J.c_bound):.6g}) differs from the certified one "
            f"({float(saved['c_bound']):.6g}); certify again.", pair=p)


def _verify(cert, what):
    rep = cert.verify(raise_on_failure=False)
    if not rep.ok:
        p, lmi, mg = rep.worst
        raise CertificateError(
            f"the saved certificate does not verify against {what}: pair "
            f"{p}, check {lmi}, margin {mg:.3e}.  The file was changed or "
            "belongs to another set-up; certify again.", pair=p, margin=mg)
    proof = cert.prove(raise_on_failure=False, bounds=False)
    if not proof.ok:
        bad = proof.failures[0]
        raise CertificateError(
            f"the saved certificate is not proven against {what}: pair "
            f"{bad.pair}, {bad.lmi} ({bad.detail}).  Its floats verify only "
            "within the float tolerance; the file was changed, or it was "
            "saved from an unproven certificate: certify again.",
            pair=bad.pair)
    _log.info("certificate re-verified and proven on load (worst margin "
              "%.3e at pair %s, %s)", rep.worst[2], rep.worst[0],
              rep.worst[1])


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def save(obj, path):
    """Save a PWASystem, an ApproximateSimulation set-up or a Certificate
    to one portable JSON file.

    An extension beyond the paper (see the docs page "Coming from
    python-control").  For an `~ctrl_pwa.hierarchy.approx.ApproximateSimulation` the
    file holds the concrete system (paper eq. (1)), the abstraction,
    P, the gains K_i, L_j, R_ij of paper eq. (21) (paper sign) and the
    certificate if one was computed; a
    `~ctrl_pwa.certification.certificate.Certificate` is saved with its joint systems
    (paper eq. (22)).

    Parameters
    ----------
    obj : PWASystem, ApproximateSimulation or Certificate
    path : str or os.PathLike
        The file to write (conventionally ``*.json``).

    Returns
    -------
    str
        The path written.

    Raises
    ------
    ModelError
        For an object of another type.

    Examples
    --------
    >>> import os, tempfile, ctrl_pwa as cp
    >>> sys = cp.cases.case1().concrete
    >>> path = os.path.join(tempfile.mkdtemp(), "case1.json")
    >>> _ = cp.save(sys, path)
    >>> back = cp.load(path)
    >>> back.nmodes, bool((back.A(1) == sys.A(1)).all())
    (3, True)
    """
    cert = None
    if isinstance(obj, PWASystem):
        kind, data = "PWASystem", _pwa_data(obj)
    elif isinstance(obj, ApproximateSimulation):
        kind, data = "ApproximateSimulation", _asim_data(obj)
        cert = obj.certificate
    elif isinstance(obj, Certificate):
        kind, data = "Certificate", _cert_data(obj)
        cert = obj
    else:
        raise ModelError(
            "save() takes a PWASystem, an ApproximateSimulation or a "
            f"Certificate, got {type(obj).__name__}.")
    content = {"kind": kind, "versions": _versions(cert),
               "data": _enc(data)}
    doc = {"format": _MAGIC, "format_version": FORMAT_VERSION,
           "sha256": _checksum(content), "content": content}
    path = os.fspath(path)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")
    _log.info("saved %s to %s", kind, path)
    return path


def load(path, rtol=None):
    """Load what `save` wrote; a certificate is verified again.

    An extension beyond the paper.  A certificate (alone, or inside an
    `~ctrl_pwa.hierarchy.approx.ApproximateSimulation` set-up) is re-verified in
    numpy (`Certificate.verify`, paper eqs. (14)-(26))
    against the joint systems it is loaded with; for a set-up those are
    rebuilt from the loaded systems and gains and must equal the ones the
    certificate was computed for.

    Parameters
    ----------
    path : str or os.PathLike
    rtol : float, optional
        Largest accepted difference between a rebuilt and the saved joint
        system, relative to max(1, largest entry); default
        ``defaults["saving.rebuild_rtol"]``
        (`~ctrl_pwa.tolerances.REBUILD_RTOL`).

    Returns
    -------
    PWASystem, ApproximateSimulation or Certificate

    Raises
    ------
    CertificateError
        The file is not a ctrl_pwa file (or holds NaN literals), its
        ``format_version`` is not exactly the integer `FORMAT_VERSION`,
        its kind is unknown, its content does not match its checksum (a
        number was changed), the certificate's pairs are not those of its
        mappings or of the loaded set-up (removed, added, permuted, or a
        certificate of another set-up), the set-up does not rebuild to the
        certified joint systems, or the certificate does not verify.
    ModelError
        The content does not have the layout `save` writes: a missing or
        unknown key, a value of the wrong JSON type (a string or bool for
        a number, ``"no"`` for a boolean, an unknown ``structure``), an
        array that is ragged, not float64, of the wrong shape or not
        finite, or nesting deeper than `MAX_DEPTH`.  The message names the
        JSON path (e.g. ``content.data.certificate.lam``) and what is
        expected.

    Examples
    --------
    >>> import json, os, tempfile, ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> path = os.path.join(tempfile.mkdtemp(), "asim.json")
    >>> _ = cp.save(asim, path)
    >>> back = cp.load(path)
    >>> back.certificate.precision() == cert.precision()
    True
    >>> import pathlib
    >>> text = pathlib.Path(path).read_text().replace('"lam": 1.0',
    ...                                               '"lam": 1.5')
    >>> _ = pathlib.Path(path).write_text(text)
    >>> cp.load(path)
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.CertificateError: ... was changed after it was saved ...

    Recomputing the checksum, as an attacker would, does not help: the
    checks do not depend on who wrote the file.

    >>> doc = json.loads(pathlib.Path(path).read_text())
    >>> doc["content"]["data"]["certificate"]["pairs"] = []
    >>> doc["sha256"] = cp.io.saving._checksum(doc["content"])
    >>> _ = pathlib.Path(path).write_text(json.dumps(doc))
    >>> cp.load(path)
    Traceback (most recent call last):
    ...
    ctrl_pwa.errors.CertificateError: content.data.certificate.pairs: a certificate must cover at least one pair, got []. ...
    """
    rtol = get_default("saving.rebuild_rtol", rtol)
    path = os.fspath(path)

    def nan_literal(name):
        raise CertificateError(
            f"{path} is not a ctrl_pwa file: it contains the literal "
            f"{name}, which JSON does not allow (ctrl_pwa.save() writes "
            'non-finite numbers as {"__float__": "nan"}).')

    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh, parse_constant=nan_literal)
    except json.JSONDecodeError as exc:
        raise CertificateError(f"{path} is not a ctrl_pwa file (not JSON: "
                               f"{exc}).") from None
    except RecursionError:
        raise ModelError(f"{path}: nested deeper than Python's JSON reader "
                         "allows; a file written by ctrl_pwa.save() is "
                         f"nested at most {MAX_DEPTH} levels.") from None
    except UnicodeDecodeError as exc:
        raise CertificateError(f"{path} is not a ctrl_pwa file (not UTF-8 "
                               f"text: {exc}).") from None
    if not isinstance(doc, dict) or doc.get("format") != _MAGIC or \
            "content" not in doc:
        raise CertificateError(f"{path} is not a file written by "
                               'ctrl_pwa.save() (no "format": "ctrl_pwa" '
                               'and "content" at the top level).')
    version = doc.get("format_version")
    # exactly the integer: true and 1.0 compare equal to 1 in Python
    if type(version) is not int or version != FORMAT_VERSION:
        raise CertificateError(
            f"{path}: format_version must be the integer {FORMAT_VERSION} "
            f"(this ctrl_pwa reads version {FORMAT_VERSION}), got "
            f"{version!r}.")
    if not isinstance(doc.get("sha256"), str):
        raise ModelError(f"{path}: sha256: expected the content's SHA-256 "
                         f"as a hex string, got {doc.get('sha256')!r}.")
    try:
        _depth_ok(doc)
    except _SchemaError as err:
        raise ModelError(f"{path}: {err}.") from None
    content = doc["content"]
    bad = _first_nonfinite(doc)
    if bad is not None:
        raise ModelError(f"{path}: {bad}: expected a finite number, got a "
                         "number that is not finite (a literal such as 1e400 "
                         "overflows to inf).")
    if _checksum(content) != doc["sha256"]:
        raise CertificateError(
            f"{path} was changed after it was saved (its content no longer "
            "matches the SHA-256 checksum written with it); save the object "
            "again from the session that computed it, or recompute it.")
    kind = content.get("kind") if isinstance(content, dict) else None
    if kind not in _KINDS:
        raise CertificateError(
            f"{path}: content.kind must be one of {list(_KINDS)}, got "
            f"{kind!r}; this is not a file that ctrl_pwa.save() wrote.")
    try:
        kind, vers, data = _read(doc)
    except _SchemaError as err:
        raise ModelError(f"{path} does not have the layout of a ctrl_pwa "
                         f"file: {err}.") from None
    _log.info("loading %s saved by ctrl_pwa %s (control %s)", kind,
              vers.get("ctrl_pwa"), vers.get("control"))
    try:
        if kind == "PWASystem":
            return _pwa_build(data)
        if kind == "ApproximateSimulation":
            return _asim_build(data, rtol)
        joints = {p: _joint_build(jd) for p, jd in data["joints"].items()}
        cert = _cert_build(data, joints)
        _verify(cert, "its joint systems")
        return cert
    except PWAError:
        raise
    except Exception as exc:     # the schema should leave none; typed anyway
        raise ModelError(f"{path}: the stored data do not build a {kind} "
                         f"({type(exc).__name__}: {exc}).") from None

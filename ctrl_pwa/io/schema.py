"""The strict reading of a saved file's content (what `ctrl_pwa.load`
checks before it builds anything; an extension beyond the paper): exact
keys, JSON types, rectangular finite float64 arrays of the expected
shapes, the nesting depth and the certificate's pairs, each refusal naming
the field by its JSON path.  The file format is described in
`ctrl_pwa.io.saving`.

Internal to `ctrl_pwa.io`: `read_content` is the reader `load` calls,
`SchemaError` the violation it re-raises as `ModelError`.
"""

import math

import numpy as np

from ..certification.certificate import STRUCTURES
from ..errors import CertificateError, ModelError
from ..systems.pwa_checks import LINEARIZATION_METHODS

__all__ = []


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
CONTENT_KINDS = ("PWASystem", "ApproximateSimulation", "Certificate")

#: The fields of a saved joint system and of a saved certificate (the
#: layout `ctrl_pwa.io.records` writes).
JOINT_FIELDS = ("A_prime", "B1", "B2", "C_prime", "Ebar", "Delta")
CERT_FIELDS = ("lam", "pairs", "M", "m", "U", "W", "lifted", "structure",
               "solver", "status", "solve_time", "ubar_sup", "x2_sup",
               "margin", "search", "lam_max", "bound", "backend")


class SchemaError(ModelError):
    """Internal: a schema violation at a JSON path; re-raised by `load` as
    `ModelError` with the file's name."""


def _fail(path, expected, got):
    text = repr(got)
    if len(text) > 60:
        text = text[:57] + "..."
    raise SchemaError(f"{path}: expected {expected}, got {text}")


def depth_ok(doc):
    """Iterative depth check (a recursive walk would itself overflow)."""
    stack = [(doc, 1, "")]
    while stack:
        x, d, path = stack.pop()
        if d > MAX_DEPTH:
            raise SchemaError(
                f"{path or 'the file'}: nested deeper than {MAX_DEPTH} "
                "levels; a file written by ctrl_pwa.save() is not")
        if isinstance(x, dict):
            stack.extend((v, d + 1, f"{path}.{k}") for k, v in x.items())
        elif isinstance(x, list):
            stack.extend((v, d + 1, f"{path}[{i}]") for i, v in enumerate(x))


def first_nonfinite(doc):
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
        raise SchemaError(f"{path}: missing key(s) {missing}")
    unknown = sorted(k for k in x if k not in required and k not in optional)
    if unknown:
        raise SchemaError(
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
            raise SchemaError(f"{q}: pair {p} appears twice")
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
    _keys(x, path, ("pair",) + ("n", "m", "c_bound") + JOINT_FIELDS,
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
    _keys(x, path, CERT_FIELDS + ("joints",), ("balance", "pair_lam"))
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


def read_content(doc):
    """The checked file: (kind, versions, data) with data decoded, or
    SchemaError / CertificateError naming the JSON path."""
    _keys(doc, "(top level)", ("format", "format_version", "sha256",
                               "content"))
    content = _keys(doc["content"], "content", ("kind", "versions", "data"))
    kind = _str(content["kind"], "content.kind", choices=CONTENT_KINDS)
    vers = _r_versions(content["versions"], "content.versions")
    reader = {"PWASystem": _r_pwa, "ApproximateSimulation": _r_asim,
              "Certificate": _r_cert}[kind]
    return kind, vers, reader(content["data"], "content.data")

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

This module holds the encoding, the checksum, `save` and `load`; the
strict reading is `ctrl_pwa.io.schema`, the plain data of each object and
the rebuilding (with the re-verification) `ctrl_pwa.io.records`.
"""

import hashlib
import json
import logging
import os
from importlib import metadata

import numpy as np
import control as ct

from .._version import __version__
from ..hierarchy.approx import ApproximateSimulation
from ..certification.certificate import Certificate
from ..config import get_default
from ..errors import CertificateError, ModelError, PWAError
from ..systems.pwa import PWASystem
from .records import (asim_build, asim_data, cert_build, cert_data,
                      joint_build, pwa_build, pwa_data, verify_loaded)
from .schema import (CONTENT_KINDS, MAX_DEPTH, SchemaError, depth_ok,
                     first_nonfinite, read_content)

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
        # block_sdp is ctrl_pwa's own interior-point master
        out["solver"] = {"name": solver,
                         "version": (__version__ if solver == "block_sdp"
                                     else _version(solver.lower()))}
    return out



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
        kind, data = "PWASystem", pwa_data(obj)
    elif isinstance(obj, ApproximateSimulation):
        kind, data = "ApproximateSimulation", asim_data(obj)
        cert = obj.certificate
    elif isinstance(obj, Certificate):
        kind, data = "Certificate", cert_data(obj)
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


def load(path, *, rtol=None):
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
        depth_ok(doc)
    except SchemaError as err:
        raise ModelError(f"{path}: {err}.") from None
    content = doc["content"]
    bad = first_nonfinite(doc)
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
    if kind not in CONTENT_KINDS:
        raise CertificateError(
            f"{path}: content.kind must be one of {list(CONTENT_KINDS)}, got "
            f"{kind!r}; this is not a file that ctrl_pwa.save() wrote.")
    try:
        kind, vers, data = read_content(doc)
    except SchemaError as err:
        raise ModelError(f"{path} does not have the layout of a ctrl_pwa "
                         f"file: {err}.") from None
    _log.info("loading %s saved by ctrl_pwa %s (control %s)", kind,
              vers.get("ctrl_pwa"), vers.get("control"))
    try:
        if kind == "PWASystem":
            return pwa_build(data)
        if kind == "ApproximateSimulation":
            return asim_build(data, rtol)
        joints = {p: joint_build(jd) for p, jd in data["joints"].items()}
        cert = cert_build(data, joints)
        verify_loaded(cert, "its joint systems")
        return cert
    except PWAError:
        raise
    except Exception as exc:     # the schema should leave none; typed anyway
        raise ModelError(f"{path}: the stored data do not build a {kind} "
                         f"({type(exc).__name__}: {exc}).") from None

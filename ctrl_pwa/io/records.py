"""The plain data of each object `ctrl_pwa.save` writes (a `PWASystem`,
an `ApproximateSimulation` set-up, a `Certificate` with its joint systems;
paper eqs. (1), (21), (22)) and the object `ctrl_pwa.load` rebuilds from
it, with the checks that the rebuilt set-up is the certified one and the
re-verification and proof of a loaded certificate (an extension beyond the
paper).  The file format is described in `ctrl_pwa.io.saving`.

Internal to `ctrl_pwa.io`.
"""

import logging

import numpy as np
import control as ct

from ..hierarchy.approx import ApproximateSimulation
from ..certification.certificate import Certificate
from ..errors import CertificateError
from ..relation.joint import JointSystem
from ..systems.pwa import PWASystem
from .schema import CERT_FIELDS, JOINT_FIELDS

__all__ = []

#: The logger of saving and loading (`ctrl_pwa.io.saving`'s): one name
#: for what `load` reports, wherever the step lives.
_log = logging.getLogger("ctrl_pwa.io.saving")


# ---------------------------------------------------------------------------
# object <-> plain data
# ---------------------------------------------------------------------------
def _ss_data(sys):
    return {"A": np.asarray(sys.A, float), "B": np.asarray(sys.B, float),
            "C": np.asarray(sys.C, float), "D": np.asarray(sys.D, float),
            "name": sys.name}


def _ss_build(d):
    return ct.ss(d["A"], d["B"], d["C"], d["D"], name=d["name"])


def pwa_data(sys):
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


def pwa_build(d):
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


def _joint_data(J):
    out = {"pair": tuple(int(k) for k in J.pair), "n": int(J.n),
           "m": int(J.m), "c_bound": float(J.c_bound)}
    for f in JOINT_FIELDS:
        out[f] = np.asarray(getattr(J, f), float)
    L = (getattr(J, "meta", None) or {}).get("L")
    if L is not None:                          # optional (u2_sup form)
        out["L"] = np.asarray(L, float)
    if getattr(J, "D", None) is not None:      # optional (structured)
        out["D"] = np.asarray(J.D, float)
        out["c_perp"] = float(J.c_perp)
    return out


def joint_build(d):
    return JointSystem(d["pair"], d["n"], d["m"],
                       *[d[f] for f in JOINT_FIELDS], d["c_bound"],
                       meta={} if d.get("L") is None else {"L": d["L"]},
                       D=d.get("D"), c_perp=float(d.get("c_perp", 0.0)))


def cert_data(cert):
    out = {f: getattr(cert, f) for f in CERT_FIELDS}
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


def cert_build(d, joints):
    kw = {f: d[f] for f in CERT_FIELDS}
    kw["pairs"] = [tuple(p) for p in kw["pairs"]]
    kw["search"] = [tuple(s) for s in kw["search"]]
    kw["balance"] = d.get("balance")           # absent in older files
    kw["pair_lam"] = d.get("pair_lam")         # absent in older files
    return Certificate(joints=joints, **kw)


def asim_data(asim):
    abst = asim.abstraction
    out = {"concrete": pwa_data(asim.concrete),
           "abstraction_kind": ("PWASystem" if isinstance(abst, PWASystem)
                                else "StateSpace"),
           "abstraction": (pwa_data(abst) if isinstance(abst, PWASystem)
                           else _ss_data(abst)),
           "P": np.asarray(asim.P, float),
           "K": [np.asarray(k, float) for k in asim.K],
           "L": [np.asarray(v, float) for v in asim.L],
           "R": {p: np.asarray(v, float) for p, v in asim.R.items()},
           "abstraction_switching": asim.abstraction_switching,
           "compensate_offsets": bool(asim.compensate_offsets),
           "certificate": (None if asim.certificate is None
                           else cert_data(asim.certificate))}
    return out


def asim_build(d, rtol):
    abst = (pwa_build(d["abstraction"])
            if d["abstraction_kind"] == "PWASystem"
            else _ss_build(d["abstraction"]))
    # the stored gains are in the paper's sign (u = K x)
    asim = ApproximateSimulation(
        pwa_build(d["concrete"]), abst, P=d["P"], K=list(d["K"]),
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
        cert = cert_build(c, rebuilt)
        verify_loaded(cert, "the loaded set-up")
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
    for f in JOINT_FIELDS:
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


def verify_loaded(cert, what):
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


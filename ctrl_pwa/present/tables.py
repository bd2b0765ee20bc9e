"""Results as pandas tables, like `control.TimeResponseData.to_pandas`.

`to_pandas` turns the responses of the hybrid simulator (paper eq.
(1)) and of the hierarchical closed loop (paper Fig. 1, paper eqs.
(11), (22)) into one row per output sample,
and the reports of the partition check, the pair pruning (D4) and the
certificate verification (paper eqs. (14)-(26)) into one row per
item.  Each class's ``to_pandas()`` method calls its own table function
here (`hybrid_table`, `approx_table`, `partition_table`,
`pairs_table`, `explanation_table`; the trusted `VerificationReport` makes its own table, as
the trusted module imports only ``config`` and ``errors``), which reads attributes only: this module imports
no ctrl_pwa class.  `to_pandas(obj)` calls ``obj.to_pandas()``.  This is an extension
beyond the paper (docs page "Coming from python-control").

pandas is optional (``pip install "ctrl-pwa[pandas]"``); it is imported
only when a table is made.

Column conventions
------------------
* Responses start with python-control's columns: ``time``, the inputs,
  the outputs and the states, named by their labels.  For an approximate
  simulation they are ``ubar[k]`` (the plan u~_2), ``y1[k]``, ``y2[k]``,
  ``x1[k]``, ``x2[k]``.
* Then the discrete state: ``mode`` (hybrid response) or ``mode_i``,
  ``mode_j`` and ``pair`` (approximate simulation: the concrete and the
  abstraction mode and the index into ``resp.pairs``), all 0-based like
  the code, and ``sliding``.
* An approximate simulation adds ``error_norm`` (||y_1 - y_2||), ``S``
  (the simulation function with kappa = 1), one column per bound kind,
  ``bound_trajectory``, ``bound_corrected``, ``bound_paper`` (with the
  given kappa), and ``disturbance_norm`` (||c_i + w(t)||).
"""

import inspect

import numpy as np
import control as ct

from ..errors import PWATypeError, import_pandas as _pandas

__all__ = ["to_pandas"]




def hybrid_table(resp):
    """The table of a `HybridResponse` (see the module documentation)."""
    _pandas()
    df = ct.TimeResponseData.to_pandas(resp)
    df["mode"] = np.asarray(resp.active_modes, dtype=int)
    df["sliding"] = np.asarray(resp.sliding, dtype=bool)
    return df


def approx_table(resp, kappa=1.0):
    """The table of an `ApproximateSimulationResponse`; ``kappa`` is the
    paper's kappa of the ``bound_paper`` column."""
    pd = _pandas()
    data = {"time": resp.time}
    for name, arr in (("ubar", resp.inputs), ("y1", resp.y1),
                      ("y2", resp.y2), ("x1", resp.x1), ("x2", resp.x2)):
        arr = np.asarray(arr, dtype=float).reshape(-1, resp.time.size)
        for k in range(arr.shape[0]):
            data[f"{name}[{k}]"] = arr[k]
    pairs = np.asarray(resp.active_pairs, dtype=int).reshape(-1, 2)
    data["mode_i"] = pairs[:, 0]
    data["mode_j"] = pairs[:, 1]
    data["pair"] = np.asarray(resp.trajectory.modes, dtype=int)
    data["sliding"] = np.asarray(resp.sliding, dtype=bool)
    data["error_norm"] = resp.error_norm
    data["S"] = resp.S
    for kind in ("trajectory", "corrected", "paper"):
        data[f"bound_{kind}"] = resp.bound(kind, kappa=kappa)
    data["disturbance_norm"] = resp.disturbance_norm
    return pd.DataFrame(data)


def partition_table(rep):
    """The table of a `PartitionReport`: one row per problem found."""
    pd = _pandas()
    rows = []
    for k in rep.empty:
        rows.append(("empty", int(k), None, None))
    for i, j, w in rep.overlaps:
        rows.append(("overlap", int(i), int(j),
                     np.asarray(w, dtype=float).tolist()))
    for w in rep.gaps:
        rows.append(("gap", None, None, np.asarray(w, dtype=float).tolist()))
    df = pd.DataFrame(rows, columns=["problem", "region", "other_region",
                                     "witness"])
    return df.astype({"region": "Int64", "other_region": "Int64"})


def pairs_table(rep):
    """The table of a `PairReport`: one row per pair (i, j) considered."""
    pd = _pandas()
    reasons = {tuple(p): why for p, why in rep.pruned}
    rows = []
    for p in sorted(set(map(tuple, rep.pairs)) | set(reasons)):
        rows.append((int(p[0]), int(p[1]), p not in reasons,
                     reasons.get(p, "")))
    return pd.DataFrame(rows, columns=["mode_i", "mode_j", "admissible",
                                       "reason"])


def explanation_table(expl, per_pair=False):
    """The table of a `BoundExplanation` (`ctrl_pwa.explain`): one row per
    term, ``key``, ``term``, ``formula``, ``value``, ``share``, ``binding``,
    ``knob``, ``pair``; with ``per_pair`` one row per term and pair."""
    pd = _pandas()
    rows = [(t.key, t.name, t.formula, float(t.value), float(t.share),
             bool(t.binding), t.knob,
             None if t.pair is None else tuple(int(k) for k in t.pair))
            for t in (expl.per_pair if per_pair else expl.terms)]
    return pd.DataFrame(rows, columns=["key", "term", "formula", "value",
                                       "share",
                                       "binding", "knob", "pair"])


def explanation_text(expl):
    """The text of a `BoundExplanation`: a head line with the bound, then
    per term a line with its value and share (non-binding terms in
    brackets) and a line with its knob."""
    if expl.kind == "corrected":
        head = (f"corrected a-priori precision {expl.bound:.4g} "
                f"(lambda = {expl.lam:.4g}; worst pair {expl.pair})")
    else:
        head = (f"trajectory bound {expl.bound:.4g} at t = {expl.time:.4g} "
                f"(lambda = {expl.lam:.4g}; active pair {expl.pair}")
        if expl.reference is not None:
            head += f"; integrated with the run: {expl.reference:.4g}"
        head += ")"
    width = max(len(t.name) for t in expl.terms)
    lines = [head]
    for t in expl.terms:
        name = t.name if t.binding else f"({t.name})"
        lines.append(f"  {name:<{width + 2}} {t.value:>10.4g} "
                     f"{100 * t.share:>6.1f} %")
        lines.append(f"      knob: {t.knob}")
    return "\n".join(lines)


def to_pandas(obj, *, kappa=1.0):
    """One pandas DataFrame for a response or a report.

    An extension beyond the paper; the columns are listed in the module
    documentation (`ctrl_pwa.present.tables`).  Responses of the hybrid simulator
    (paper eq. (1)) and of the approximate simulation (Theorems 1
    and 2: error, simulation function, the three bounds of D9) give one
    row per sample; `PartitionReport` one row per problem found,
    `PairReport` one row per pair (i, j) considered (D4),
    `VerificationReport` one row per LMI check of each pair,
    `BoundExplanation` (`ctrl_pwa.explain`) one row per term of a bound.

    Parameters
    ----------
    obj : HybridResponse, ApproximateSimulationResponse, PartitionReport,
        PairReport, VerificationReport or BoundExplanation
    kappa : float
        For an approximate simulation: the kappa of the ``bound_paper``
        column (see `ApproximateSimulationResponse.bound`).

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ImportError
        pandas is not installed.
    TypeError
        ``obj`` is none of the types above.

    Examples
    --------
    >>> import control as ct, ctrl_pwa as cp
    >>> m0 = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> m1 = ct.ss([[0.0]], [[2.0]], [[1.0]], [[0.0]])
    >>> sys = cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
    >>> df = cp.to_pandas(sys.simulate([0.0, 0.5, 1.5], [-1.0], inputs=1.0))
    >>> df.columns.tolist()
    ['time', 'u[0]', 'y[0]', 'x[0]', 'mode', 'sliding']
    >>> df["mode"].tolist()          # the switch at t = 1 is sampled twice
    [0, 0, 0, 1, 1]
    """
    method = getattr(obj, "to_pandas", None)
    if method is None or not any(
            c.__module__.startswith("ctrl_pwa.") and c.__qualname__ in _TYPES
            for c in type(obj).__mro__):
        raise PWATypeError(
            "to_pandas() takes a HybridResponse, an "
            "ApproximateSimulationResponse, a PartitionReport, a PairReport, "
            f"a VerificationReport or a BoundExplanation, got "
            f"{type(obj).__name__}.")
    if "kappa" in inspect.signature(method).parameters:
        return method(kappa=kappa)
    return method()


# The classes whose ``to_pandas()`` `to_pandas` calls, by name: this module
# reads attributes and imports no ctrl_pwa class (docs/architecture.md).
_TYPES = ("HybridResponse", "ApproximateSimulationResponse",
          "PartitionReport", "PairReport", "VerificationReport",
          "BoundExplanation")

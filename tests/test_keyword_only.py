"""Keyword-only options beyond the data arguments (issue 20 item 7).

Every public callable of ctrl_pwa (the functions and classes of
``cp.__all__`` and the public methods of those classes) takes its options
(tolerances, solver choices, flags, counts, names) after ``*``: a
parameter with a default value must be KEYWORD_ONLY.  The exceptions are
data arguments that have a default (the state, the inputs, a matrix, the
bound's inputs; what python-control keeps positional) and the calls the
SPEC (/work/shared/SPEC.md section 3) or the docs show positionally; each
is listed in `ALLOWED` with its reason.  Records (dataclasses with the
generated ``__init__``) and exceptions are exempt as a kind: their
parameters are their fields, i.e. data.
"""

import dataclasses
import inspect

import pytest

import ctrl_pwa as cp

#: The bound's inputs: the initial value S0 (or the states it comes from)
#: and the sup norms of the signals, data of a bound, positional as in
#: ``asim.precision(x1_0, x2_0, ubar_sup, x2_sup, kind=...)`` (SPEC 3).
_BOUND_INPUTS = "data: the bound's inputs (S0 and the signal sup norms)"
#: python-control keeps the time, state and inputs of a simulation
#: positional (``input_output_response(sys, T, U, X0)``), and SPEC 3 shows
#: ``sys.simulate(T, x0, inputs=None, disturbance=None, ...)`` and
#: ``asim.simulate(T, x1_0, x2_0, ubar, disturbance=None)``.
_SIM_DATA = "data: simulation time, state and inputs (python-control, SPEC 3)"
#: ``ax`` first and positional in every plot method, as ``Plan.plot(ax)``
#: and matplotlib's own ``ax.plot``-style helpers (SPEC 3 shows
#: ``X.plot(ax=...)``, which keeps working).
_AX = "the axes a plot method draws into, first as in Plan.plot(ax)"

#: qualified name -> {parameter: reason it may stay positional}.
ALLOWED = {
    # -- foundation ---------------------------------------------------------
    "ctrl_pwa.config.get_default": {
        "value": "data: the caller's value, None meaning the default"},
    "ctrl_pwa.progress.set_progress": {
        "enabled": "data: the setting itself (its only argument)"},
    # -- present ------------------------------------------------------------
    "ctrl_pwa.present.plotting.plot_outputs": {"ax": _AX},
    "ctrl_pwa.present.plotting.plot_hybrid_response": {"ax": _AX},
    # -- geometry -----------------------------------------------------------
    "ctrl_pwa.geometry.polyhedron.Polyhedron.plot": {"ax": _AX},
    # -- simulation ---------------------------------------------------------
    # as_signal(value, size, name): the value, the dimension it must have
    # and the name its messages use, passed positionally by every caller.
    "ctrl_pwa.simulation.signals.Signal": {
        "value": "data: the signal itself",
        "size": "data: the dimension, as as_signal(value, size, name)",
        "name": "as as_signal(value, size, name): the label of messages"},
    "ctrl_pwa.simulation.signals.Signal.sup_norm": {
        "states": "data: the states a state-dependent signal reads"},
    "ctrl_pwa.simulation.results.HybridResponse.plot": {"ax": _AX},
    # -- systems ------------------------------------------------------------
    "ctrl_pwa.systems.pwa_simulation.simulate_pwa": {
        "inputs": _SIM_DATA, "disturbance": _SIM_DATA},
    # SPEC 3: ``cp.PWASystem(modes, regions, offsets=None,
    # disturbance_bound=None, name=None)``; offsets c_i and the bound c
    # are the system's data.
    "ctrl_pwa.systems.pwa.PWASystem": {
        "offsets": "data: the affine terms c_i (SPEC 3 signature)",
        "disturbance_bound": "data: the bound c (SPEC 3 signature)",
        "name": "SPEC 3 shows it in the positional signature"},
    "ctrl_pwa.systems.pwa.PWASystem.with_disturbance_matrix": {
        "disturbance_remainder": "data: the remainder bound paired with "
                                 "the matrix"},
    "ctrl_pwa.systems.pwa.PWASystem.check": {
        "domain": "data: the domain to check (SPEC 3: sys.check(domain))"},
    "ctrl_pwa.systems.pwa.PWASystem.plot_partition": {"ax": _AX},
    "ctrl_pwa.systems.pwa.PWASystem.simulate": {
        p: _SIM_DATA for p in ("T", "x0", "inputs", "disturbance")},
    "ctrl_pwa.systems.gridded.GriddedPWASystem.simulate": {
        p: _SIM_DATA for p in ("T", "x0", "inputs", "disturbance")},
    # -- relation -----------------------------------------------------------
    "ctrl_pwa.relation.matching.solve_matching": {
        "P": "data: the given map P (solved for when None)",
        "pairs": "data: the given pairs (all when None)"},
    "ctrl_pwa.relation.matching_search.match_and_pair": {
        "P": "data: the given map P (searched for when None)"},
    # -- certification ------------------------------------------------------
    "ctrl_pwa.certification.solve.certify": {
        "lam": "data: the decay rate, as asim.certify(lam) (SPEC 3)"},
    "ctrl_pwa.certification.backend_check.cross_check": {
        "lam": "data: the decay rate, as certify(joints, lam)"},
    "ctrl_pwa.certification.certificate.Certificate.corrected_bound": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup")},
    "ctrl_pwa.certification.certificate.Certificate.precision": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup", "u2_sup")},
    "ctrl_pwa.certification.certificate.Certificate.precision_estimate": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup")},
    "ctrl_pwa.certification.certificate.Certificate.proven_precision": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup")},
    "ctrl_pwa.certification.proof_bounds.proven_precision": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup")},
    "ctrl_pwa.certification.explain.explain_precision": {
        p: _BOUND_INPUTS for p in ("S0", "ubar_sup", "x2_sup", "u2_sup")},
    "ctrl_pwa.certification.proof_psd.prove_psd": {
        "R": "data: the entrywise error bound of X"},
    "ctrl_pwa.certification.block_sdp.CongruenceSDP.add_lyap": {
        "idx": "data: the block's local variables",
        "F": "data: their coefficient matrices"},
    "ctrl_pwa.certification.block_sdp.CongruenceSDP.add_cong": {
        "idx": "data: the block's local variables",
        "F": "data: their coefficient matrices"},
    "ctrl_pwa.certification.block_sdp.CongruenceSDP.trace_objective": {
        "weight": "data: the objective's coefficient (its only argument)"},
    # A record with a hand-written __init__: its parameters are its fields.
    "ctrl_pwa.certification.constraint_generation.loop."
    "ConstraintGenerationInfo": {
        p: "data: a record's fields" for p in (
            "rounds", "working_set", "history", "form", "groups",
            "multiplier_sdps", "fallbacks", "seconds")},
    "ctrl_pwa.certification.pair_decay.optimise_pair_rates": {
        "run": "data: the simulation the rates are scored on"},
    # -- hierarchy ----------------------------------------------------------
    "ctrl_pwa.hierarchy.falsification.figure.plot_falsification": {
        "random": "data: the random-search result drawn beside result"},
    "ctrl_pwa.hierarchy.planning.result.Plan.plot": {"ax": _AX},
    "ctrl_pwa.hierarchy.reach_tube.covering_directions": {
        "n_dirs": "data: how many directions in R^k to make (the doctest "
                  "and tests call covering_directions(k, n))"},
    "ctrl_pwa.hierarchy.reach_result.ReachWindow": {
        p: "data: a record's fields" for p in ("cover", "max_bound", "reason")},
    "ctrl_pwa.hierarchy.reach.reach_margins": {
        "times": "data: the sample times (the step grid when None)"},
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.joint": {
        "j": "data: the abstraction mode of the pair (i, j); SPEC 3 "
             "shows asim.joint(i, j)"},
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.certify": {
        "lam": "data: the decay rate (SPEC 3: asim.certify(lam=None))"},
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation."
    "resolve_certificate": {
        "certificate": "data: the certificate to use (asim's when None)"},
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.explain": {
        p: _BOUND_INPUTS for p in ("x1_0", "x2_0", "ubar_sup", "x2_sup")},
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.simulate": {
        p: _SIM_DATA for p in ("T", "x1_0", "x2_0", "ubar", "disturbance")},
    "ctrl_pwa.hierarchy.approx.response.ApproximateSimulationResponse."
    "bound": {"kind": "SPEC 3 and the docs call resp.bound(kind) "
                      "positionally (resp.bound('trajectory'))"},
    "ctrl_pwa.hierarchy.approx.response.ApproximateSimulationResponse."
    "explain": {"kind": "as resp.bound(kind): which bound to take apart"},
}


def _public_callables():
    """(qualified name, callable) of every public function, class and
    method of ctrl_pwa, as tests/test_api_conventions.py finds them."""
    seen = set()
    for name in cp.__all__:
        obj = getattr(cp, name)
        mod = getattr(obj, "__module__", "") or ""
        if not mod.startswith("ctrl_pwa") or id(obj) in seen:
            continue
        seen.add(id(obj))
        if inspect.isfunction(obj):
            yield f"{mod}.{name}", obj
        elif inspect.isclass(obj):
            if issubclass(obj, (BaseException, Warning)):
                continue        # an error's parameters are its fields
            if not _generated_init(obj):
                yield f"{mod}.{name}", obj
            for mname, meth in vars(obj).items():
                if mname.startswith("_"):
                    continue
                if isinstance(meth, (staticmethod, classmethod)):
                    meth = meth.__func__
                if inspect.isfunction(meth):
                    yield f"{mod}.{name}.{mname}", meth


def _generated_init(cls):
    """A record: a dataclass whose ``__init__`` is the generated one
    (its parameters are its fields)."""
    return (dataclasses.is_dataclass(cls)
            and cls.__init__.__code__.co_filename == "<string>")


API = sorted(_public_callables(), key=lambda qo: qo[0])


def positional_options(obj, allowed):
    """The parameters of ``obj`` with a default that can be passed
    positionally and are not in ``allowed``."""
    sig = inspect.signature(obj)
    return [p.name for p in sig.parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
            and p.default is not p.empty and p.name not in allowed]


def test_the_scan_finds_the_api():
    names = {q for q, _ in API}
    assert "ctrl_pwa.certification.solve.certify" in names
    assert "ctrl_pwa.geometry.polyhedron.Polyhedron.contains" in names
    assert "ctrl_pwa.geometry.adjacency.RegionAdjacency.from_grid" in names
    assert len(names) > 150


@pytest.mark.parametrize("qual, obj", API, ids=[q for q, _ in API])
def test_options_are_keyword_only(qual, obj):
    bad = positional_options(obj, ALLOWED.get(qual, {}))
    assert not bad, (
        f"{qual}: the options {bad} can be passed positionally; put them "
        "after '*' (or, for a data argument, add it to ALLOWED in "
        "tests/test_keyword_only.py with the reason)")


def test_the_allow_list_names_real_parameters():
    """Every entry of ALLOWED is a public callable's positional parameter
    with a default (a stale entry would hide nothing, but it misleads)."""
    api = dict(API)
    for qual, params in ALLOWED.items():
        assert qual in api, f"ALLOWED names {qual}, not a public callable"
        sig = inspect.signature(api[qual]).parameters
        for p in params:
            assert p in sig, f"ALLOWED: {qual} has no parameter {p}"
            kind = sig[p].kind
            assert kind == sig[p].POSITIONAL_OR_KEYWORD, (
                f"ALLOWED: {qual}({p}) is already keyword-only; drop it")
            assert sig[p].default is not sig[p].empty, (
                f"ALLOWED: {qual}({p}) has no default; drop it")


def test_the_check_catches_a_positional_option():
    """The scan itself can fail: a function with a positional option is
    reported, its keyword-only twin is not."""
    def bad(x, tol=None):
        """x, tol."""

    def good(x, *, tol=None):
        """x, tol."""

    assert positional_options(bad, {}) == ["tol"]
    assert positional_options(good, {}) == []
    assert positional_options(bad, {"tol": "data"}) == []

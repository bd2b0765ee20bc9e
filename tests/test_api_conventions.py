"""Meta-tests of the API conventions, in the style of python-control's
``docstrings_test.py`` and ``kwargs_test.py``:

* every public function, method and class documents each of its
  parameters (numpydoc ``Parameters``/``Attributes``) and cites the paper
  (an equation, theorem or section) or says it is an extension;
* every function that takes ``**kwargs`` has a test here that an unknown
  keyword raises, and `certify` raises a `PWAError` (issue 8, defect 8);
* every ``raise`` in the package raises a `PWAError` subclass;
* error messages name the mode, pair or region (a representative set).
"""

import ast
import builtins
import importlib
import inspect
import pathlib
import re

import control as ct
import numpy as np
import numpydoc.docscrape as npd
import pytest

import ctrl_pwa as cp
from ctrl_pwa.relation.joint import JointSystem

PKG = pathlib.Path(cp.__file__).parent


#: A citation of the paper: an equation ("paper eq. (14)", numbered as
#: in docs/glossary.md), a theorem / lemma /
#: section / figure, a design decision (D1-D9, docs/decisions.md), or the
#: statement that this is an extension beyond the paper.
CITATION = re.compile(
    r"\beqs?\.|\(eq|Theorem|Lemma|Section|Fig|\bD[1-9]\b|extension|"
    r"paper", re.IGNORECASE)


def _public_api():
    """(qualified name, object) of every public function, class and method
    of ctrl_pwa (``__all__`` of every module, methods defined in the
    package, properties excluded)."""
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
            yield f"{mod}.{name}", obj
            for mname, meth in vars(obj).items():
                if mname.startswith("_"):
                    continue
                if isinstance(meth, (staticmethod, classmethod)):
                    meth = meth.__func__
                if inspect.isfunction(meth):
                    yield f"{mod}.{name}.{mname}", meth


API = sorted(_public_api(), key=lambda qo: qo[0])


def _is_exception(obj):
    return inspect.isclass(obj) and issubclass(obj, (BaseException, Warning))


#: The functions, methods and (non-exception) classes; exception types are
#: documented together in ctrl_pwa.errors and take only a message.
FUNCS = [(q, o) for q, o in API if not _is_exception(o)]


def test_the_api_is_found():
    names = {q for q, _ in API}
    assert "ctrl_pwa.certification.solve.certify" in names
    assert "ctrl_pwa.certification.certificate.Certificate.verify" in names
    assert len(names) > 100


@pytest.mark.parametrize("qual, obj", FUNCS, ids=[q for q, _ in FUNCS])
def test_parameters_are_documented(qual, obj):
    doc = npd.NumpyDocString(inspect.getdoc(obj) or "")
    documented = set()
    sections = ["Parameters", "Other Parameters"]
    if inspect.isclass(obj):
        sections.append("Attributes")        # dataclass fields
    for sec in sections:
        for par in doc[sec]:
            documented.update(n.strip().lstrip("*")
                              for n in par.name.split(","))
    sig = inspect.signature(obj)
    missing = [n for n in sig.parameters if n not in ("self", "cls")
               and n not in documented]
    assert not missing, f"{qual}: parameters {missing} not documented"


@pytest.mark.parametrize("qual, obj", FUNCS, ids=[q for q, _ in FUNCS])
def test_docstring_cites_the_paper(qual, obj):
    assert CITATION.search(inspect.getdoc(obj) or ""), (
        f"{qual}: cite the paper's equation or say it is an extension")


# ---------------------------------------------------------------------------
# unknown keywords
# ---------------------------------------------------------------------------
def _joint():
    return JointSystem((0, 0), 1, 1, np.diag([-2.0, -1.0]),
                       np.array([[1.0], [0.0]]), np.array([[-1.0], [1.0]]),
                       np.array([[1.0, 0.0]]), np.array([[1.0, 1, 0]]),
                       np.zeros((1, 1)), 0.1)


def _pwa():
    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    return cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])


def _asim():
    case = cp.cases.case1()
    return cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)


def _asim_cert():
    asim = _asim()
    asim.certify(lam=1.0)
    return asim


def _plot(f):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    try:
        f(ax)
    finally:
        plt.close(fig)


#: qualified name -> (call with an unknown keyword, expected exception).
#: Plot functions pass **kwargs to matplotlib, which raises AttributeError.
KWARG_TESTS = {
    "ctrl_pwa.config.set_defaults": (
        lambda: cp.set_defaults("polyhedron", bogus=1.0), cp.DefaultsError),
    "ctrl_pwa.geometry.polyhedron.Polyhedron.plot": (
        lambda: _plot(lambda ax: cp.Polyhedron.box([0, 0], [1, 1]).plot(
            ax=ax, bogus=1)), AttributeError),
    "ctrl_pwa.systems.pwa.PWASystem.plot_partition": (
        lambda: _plot(lambda ax: _pwa().plot_partition(
            ax=ax, bounds=((-1, 1), (-1, 1)), bogus=1)),
        (AttributeError, cp.PWAError)),
    "ctrl_pwa.systems.pwa.PWASystem.simulate": (
        lambda: _pwa().simulate(1.0, [0.5], bogus=1), cp.PWAError),
    "ctrl_pwa.systems.pwa_simulation.simulate_pwa": (
        lambda: cp.simulate_pwa(_pwa(), 1.0, [0.5], bogus=1), cp.PWAError),
    "ctrl_pwa.simulation.hybrid.simulate_hybrid": (
        lambda: cp.simulate_hybrid([lambda t, x: -x],
                                   [cp.Polyhedron.universe(1)], 1.0, [1.0],
                                   bogus=1), cp.PWAError),
    "ctrl_pwa.simulation.results.HybridResponse": (
        lambda: cp.HybridResponse([0.0], [[0.0]], [[0.0]], [[0.0]],
                                  modes=[0], bogus=1), TypeError),
    "ctrl_pwa.certification.backend_check.cross_check": (
        lambda: cp.cross_check([_joint()], lam=1.0, bogus=1),
        cp.PWATypeError),
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.certify": (
        lambda: _asim().certify(lam=1.0, bogus=1), cp.PWATypeError),
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.plan": (
        lambda: _asim().plan(np.zeros(2), ([3.0, 0.5], 1.0), 20.0,
                             bogus=1), cp.PWATypeError),
    "ctrl_pwa.simulation.results.HybridResponse.plot": (
        lambda: _plot(lambda ax: _pwa().simulate(1.0, [0.5]).plot(
            ax=ax, bogus=1)), cp.PWATypeError),
    "ctrl_pwa.systems.gridded.GriddedPWASystem.simulate": (
        lambda: cp.GriddedPWASystem(
            [ct.ss(0, 1, 1, 0)] * 2, [[0.0, 1.0, 2.0]], coords=(0,),
            bounded=True).simulate(1.0, [0.5], bogus=1), cp.PWAError),
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.simulate": (
        lambda: _asim().simulate(0.1, np.zeros(6), np.zeros(2),
                                 lambda t: np.zeros(2), bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.falsification.search.falsify": (
        lambda: cp.falsify(_asim(), 0.1, np.zeros(6), np.zeros(2),
                           lambda t: np.zeros(2), n_starts=1, max_iter=1,
                           bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.reach.reach_bound": (
        lambda: cp.reach_bound(_asim_cert(), 0.1, np.zeros(6), np.zeros(2),
                               lambda t: np.zeros(2), bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.reach.reach_margins": (
        lambda: cp.reach_margins(_asim_cert(), 0.1, np.zeros(6), np.zeros(2),
                                 lambda t: np.zeros(2), 1, bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.reach_bound": (
        lambda: _asim_cert().reach_bound(0.1, np.zeros(6), np.zeros(2),
                                         lambda t: np.zeros(2), bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.approx.response.ApproximateSimulationResponse.reach_bound": (
        lambda: _asim_cert().simulate(0.1, np.zeros(6), np.zeros(2),
                                      lambda t: np.zeros(2)).reach_bound(
            bogus=1),
        cp.PWAError),
    "ctrl_pwa.hierarchy.approx.facade.ApproximateSimulation.falsify": (
        lambda: _asim().falsify(0.1, np.zeros(6), np.zeros(2),
                                lambda t: np.zeros(2), n_starts=1,
                                max_iter=1, bogus=1),
        cp.PWAError),
    "ctrl_pwa.certification.certificate.Certificate.annotated": (
        lambda: cp.certify([_joint()], lam=1.0).annotated(bogus=1),
        cp.CertificateError),
}


def test_every_kwargs_function_has_an_unknown_keyword_test():
    for qual, obj in FUNCS:
        sig = inspect.signature(obj)
        if any(p.kind == p.VAR_KEYWORD for p in sig.parameters.values()):
            assert qual in KWARG_TESTS, f"no unknown-keyword test for {qual}"


@pytest.mark.parametrize("qual", sorted(KWARG_TESTS))
def test_unknown_keyword_raises(qual):
    call, exc = KWARG_TESTS[qual]
    with pytest.raises(exc) as err:
        call()
    assert "bogus" in str(err.value)


def test_certify_unknown_keyword_is_a_library_error():
    """Issue 8, defect 8: a misspelt keyword of certify raises a PWAError
    that is also a TypeError, and names the valid keywords."""
    with pytest.raises(cp.PWATypeError) as err:
        cp.certify([_joint()], lamda=1.0)
    assert isinstance(err.value, cp.PWAError)
    assert isinstance(err.value, TypeError)
    assert "lamda" in str(err.value) and "lam_range" in str(err.value)
    with pytest.raises(cp.PWATypeError, match="certify"):
        cp.certify()                                   # missing joints
    assert list(inspect.signature(cp.certify).parameters)[:2] == \
        ["joints", "lam"]


def test_certify_refuses_complex_data():
    """Issue 8, defect 8: complex data lose their imaginary part silently
    in numpy; certify names the pair and the matrix instead."""
    J = _joint()
    Jc = JointSystem(J.pair, J.n, J.m, J.A_prime + 1e-3j, J.B1, J.B2,
                     J.C_prime, J.Ebar, J.Delta, J.c_bound)
    with pytest.raises(cp.ModelError, match=r"pair \(0, 0\): A_prime has "
                                            "complex"):
        cp.certify([Jc], lam=1.0)
    with pytest.raises(cp.ModelError, match="E has complex"):
        cp.Polyhedron([[1j]], [0.0])


def test_complex_data_with_zero_imaginary_part_are_real():
    """One real-array check everywhere (errors.real_array): an exactly
    real complex array is accepted as its real part, by the regions and
    by the simulator alike."""
    R = cp.Polyhedron([[1.0 + 0j]], [0.0 + 0j])
    assert R.E.dtype == float and R.E.tolist() == [[1.0]]
    r0 = _pwa().simulate(1.0, [0.5])
    r1 = _pwa().simulate(1.0 + 0j, [0.5 + 0j])
    np.testing.assert_array_equal(r0.states, r1.states)
    with pytest.raises(cp.DimensionError, match="ragged"):
        cp.Polyhedron([[1.0, 2.0], [1.0]], [0.0, 0.0])


# ---------------------------------------------------------------------------
# every raise is a PWAError
# ---------------------------------------------------------------------------
def _raised_names(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) \
                else node.exc
            if isinstance(exc, ast.Name):
                yield node.lineno, exc.id


#: raises that are not errors on bad input: a ``__getattr__`` must raise
#: AttributeError (Python's protocol; ``hasattr`` and ``getattr(obj, name,
#: default)`` rely on it): certificate.py's module ``__getattr__`` and
#: plotting.py's ``_ControlPlot.__getattr__`` (the deprecated Axes shim;
#: these are its only raises).
RAISE_EXEMPT = {("certificate.py", "AttributeError"),
                ("plotting.py", "AttributeError")}

#: ... and hybrid.py's module ``__getattr__`` (the old import path of
#: simulate_pwa, which moved to pwa_simulation.py).
RAISE_EXEMPT |= {("hybrid.py", "AttributeError")}


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")),
                         ids=lambda p: p.name)
def test_every_raise_is_a_library_error(path):
    bad = []
    for line, name in _raised_names(path):
        if (path.name, name) in RAISE_EXEMPT:
            continue
        module = importlib.import_module(
            ".".join(path.relative_to(PKG.parent).with_suffix("").parts))
        cls = getattr(cp.errors, name, None) or getattr(cp, name, None) \
            or getattr(module, name, None) or getattr(builtins, name, None)
        if not (inspect.isclass(cls) and issubclass(cls, cp.PWAError)):
            bad.append(f"{path.name}:{line} raises {name}")
    assert not bad, bad


# ---------------------------------------------------------------------------
# messages name the mode, pair or region
# ---------------------------------------------------------------------------

def _case1_parts():
    case = cp.cases.case1()
    return case.concrete, case.abstraction


def _bad_gain():
    conc, absys = _case1_parts()
    sol = cp.solve_matching(conc, absys)
    K = [np.zeros((2, 6))] * 3                    # A_i is not Hurwitz
    cp.design_interface(conc, absys, sol, K=K, L=-np.eye(2))


def _bad_matching():
    conc = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    cp.solve_matching(conc, conc, P=[[2.0]])


def _infeasible():
    cp.certify([_joint()], lam=2.5)


def _uncertified_pair():
    cp.certify([_joint()], lam=1.0).Mbar((3, 1))


def _bad_region():
    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    cp.PWASystem([m, m], [([[-1.0]], [0.0]), "x >= 0"])


def _outside_point():
    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    sys = cp.PWASystem([m, m], [([[1.0], [-1.0]], [-1.0, 0.0]),
                                ([[1.0], [-1.0]], [0.0, -1.0])])
    sys.mode([3.0])


@pytest.mark.parametrize("call, exc, pattern", [
    (_bad_gain, cp.GainError, r"concrete mode i = 0"),
    (_bad_matching, cp.MatchingError, r"pair \(i, j\) = \(0, 0\)"),
    (_infeasible, cp.CertificateError, r"pair \(0, 0\)"),
    (_uncertified_pair, cp.CertificateError, r"pair \(3, 1\)"),
    (_bad_region, cp.ModelError, r"region 1"),
    (_outside_point, cp.OutsideDomainError, r"nearest is region 1"),
], ids=["gain", "matching", "certify", "pair", "region", "outside"])
def test_error_messages_name_mode_pair_or_region(call, exc, pattern):
    with pytest.raises(exc, match=pattern) as err:
        call()
    assert isinstance(err.value, cp.PWAError)

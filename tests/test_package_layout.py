"""The package's layout (issue 20): its face, its floors and its import
rules.

* ``cp.__all__`` is the list of 24c8ca2 (before the move into
  subpackages), apart from ``METHODS``: ``cp.METHODS`` was
  falsification's ``("adjoint", "random")`` only because of the order of
  two star imports, while constraint_generation exported a ``METHODS`` of
  its own.  Both now have distinct public names, `CERTIFY_METHODS` and
  `FALSIFY_METHODS`, and ``cp.METHODS`` is gone (0.1.0 was never
  published; a silent switch to the other tuple would be worse than an
  AttributeError).  docs/decisions.md, "Package layout".
* ``cp.defaults`` keys are byte-for-byte those of 24c8ca2.
* No public name is exported by two modules; every face (a subpackage's
  ``__init__``) imports explicitly and its ``__all__`` is exactly the
  names of its modules' ``__all__``.
* No ctrl_pwa module imports a ctrl_pwa module inside a function, and
  lazy imports are only for the optional or heavy dependencies below.
* No underscore name crosses a module boundary.
"""

import ast
import importlib
import pathlib
import pkgutil

import ctrl_pwa as cp

PKG = pathlib.Path(cp.__file__).parent

#: sorted(cp.__all__) at 24c8ca2.
ALL_BEFORE = [
    'AUTO_MIN_PAIRS', 'ApproximateSimulation',
    'ApproximateSimulationResponse', 'BACKENDS', 'CODESIGN_ROUTES',
    'CellLinearization', 'Certificate', 'CertificateError',
    'ChatteringWarning', 'CodesignResult', 'CongruenceSDP',
    'ConstraintGenerationInfo', 'CrossCheckReport', 'DefaultsError',
    'DimensionError', 'FORMAT_VERSION', 'FalsificationError',
    'FalsificationResult', 'GAIN_CONVENTIONS', 'GainError', 'GridDisturbance',
    'GriddedPWASystem', 'HOLDS', 'HybridResponse', 'HybridTrajectory',
    'Interface', 'JointSystem', 'KINDS', 'LMICheck', 'LMIMatrices',
    'Linearization', 'LinearizationError', 'MASTERS', 'MAX_SEARCH_CHECKS',
    'MAX_SEARCH_PAIRINGS', 'METHODS', 'METHODS', 'MatchingCandidate',
    'MatchingError', 'MatchingSearch', 'MatchingSolution', 'ModelError',
    'OutsideDomainError', 'PWAError', 'PWAImportError', 'PWASystem',
    'PWATypeError', 'PWAWarning', 'PairDecay', 'PairKeyError',
    'PairRateSearch', 'PairReport', 'PairTrajectoryBound', 'PartitionReport',
    'Plan', 'PlanningError', 'Polyhedron', 'RegionAdjacency', 'RegionError',
    'SAMPLED_SAFETY', 'SAMPLES_PER_CELL', 'SDPResult', 'STRUCTURES',
    'S_value', 'Signal', 'SignalError', 'SimulationError', 'SlidingWarning',
    'StiffnessWarning', 'Switch', 'SwitchingLimitWarning', 'TrajectoryBound',
    'VerificationReport', 'abstraction_cells', 'adjoint_disturbance',
    'admissible_pairs', 'as_signal', 'cases', 'certify',
    'certify_constraint_generation', 'corrected_bound', 'cross_check',
    'defaults', 'design_interface', 'falsify', 'find_matching', 'get_default',
    'is_hurwitz', 'joint_system', 'lmi_matrices', 'load', 'match_and_pair',
    'matching_residual', 'mode_colors', 'one_sided', 'optimise_pair_rates',
    'pair_decay_rates', 'pair_region', 'paper_b', 'paper_bound', 'plan',
    'plot_bounds', 'plot_falsification', 'plot_hybrid_response',
    'plot_outputs', 'plot_simulation_function', 'precision',
    'progress_enabled', 'pwa_from_nonlinear', 'region_adjacency',
    'reset_defaults', 'save', 'set_defaults', 'set_progress',
    'simulate_hybrid', 'simulate_pwa', 'simulation_function',
    'solve_matching', 'storage', 'support_value', 'switch_times',
    'synthesize_gains', 'to_pandas', 'tolerances', 'trajectory_bound_samples',
    'trajectory_rate',
]

#: sorted(cp.defaults) at 24c8ca2.
DEFAULTS_BEFORE = [
    'approx.disturbance_bound_rtol', 'approx.joint_group_rtol',
    'block_sdp.accept', 'block_sdp.max_iter', 'block_sdp.tol',
    'certificate.balance_min_spread', 'certificate.balance_zero_rtol',
    'certificate.cross_check_rtol', 'certificate.lam_search_floor',
    'certificate.lam_search_rtol', 'certificate.lmi_margin',
    'certificate.scaling_spread', 'certificate.verify_rtol',
    'constraint_generation.objective_rtol', 'falsification.settle_rtol',
    'hybrid.atol', 'hybrid.direction_rtol', 'hybrid.event_margin_rtol',
    'hybrid.event_tol', 'hybrid.facet_nudge_rtol', 'hybrid.parallel_rtol',
    'hybrid.rtol', 'interface.hurwitz_margin', 'matching.injective_rtol',
    'matching.rtol', 'nonlinear.output_rtol', 'pair_decay.fraction',
    'pair_decay.margin', 'pair_decay.max_iter', 'planning.check_rtol',
    'planning.margin_growth', 'polyhedron.contains_rtol',
    'polyhedron.interior_rtol', 'polyhedron.radius_cap_rtol',
    'polyhedron.recession_tol', 'polyhedron.vertex_dedup_rtol',
    'polyhedron.vertex_rank_rtol', 'saving.rebuild_rtol',
]

#: Names added since the move, by the issue that added them (the move
#: itself added none).
ADDED = {
    # issue 19 (trust): the floating-point proof of a certificate
    "ProofRow", "ProofReport", "prove_certificate", "prove_psd",
    "proven_gains", "proven_precision", "repair_certificate", "RepairInfo",
    "REPAIR_LADDER",
    # issue 22 (reach): the reachable tube of the error
    "ReachBound", "ReachWindow", "reach_bound", "covering_directions",
    "COVERS", "ReachError",
    # issue 22 (reach2): the reach bound as planning margins
    "ReachMargins", "reach_margins", "reach_guarantee", "reach_starts",
    # issue 19 (trust): the range of every settable default
    "default_range",
    # issue 21 (real plants): a violated hypothesis in a plant run
    "HypothesisWarning",
    # issue 24 (the first hour): which term of a bound dominates
    "BoundTerm", "BoundExplanation", "explain", "explain_precision",
    "explain_trajectory", "EXPLAIN_KINDS",
    # issue 19 (trust): immutable certificates, proven bounds
    "rated_certificate",
    # issue 19 (trust): a too tight co-design gain bound names a feasible one
    "GAIN_FACTORS", "smallest_feasible_factor",
    # issue 23 (scale): the joint systems of many pairs at once
    "joint_systems",
    # issue 23 (scale): the pair regions of many pairs at once
    "pair_regions",
    # issue 22 (reach): the window covers reach_bound uses unasked (the
    # polytope cover is asked for by name)
    "DEFAULT_COVERS",
}

#: The METHODS decision (module docstring).
ALL_NOW = sorted((set(ALL_BEFORE) - {"METHODS"})
                 | {"CERTIFY_METHODS", "FALSIFY_METHODS"} | ADDED)

#: The subpackages, their floors top to bottom (docs/architecture.md).
SUBPACKAGES = ("io", "hierarchy", "synthesis", "systems", "relation",
               "certification", "simulation", "geometry", "present")
#: The foundation modules whose names the package shows (``tolerances``
#: is shown as a module, ``cp.tolerances``; ``cases`` too).
FOUNDATION = ("config", "errors", "progress")

#: Third-party imports that may stay inside a function: optional
#: dependencies, the solvers, and the heavy parts of matplotlib and scipy
#: that ctrl_pwa imported lazily before issue 20 (import time).
LAZY_OK = ("pandas", "tqdm", "joblib", "dask", "distributed", "mosek",
           "matplotlib.pyplot", "matplotlib.patches", "picos", "cvxpy",
           "clarabel", "scipy.sparse", "scipy.spatial", "scipy.stats",
           "scipy.differentiate")


def _modules():
    """(dotted name, path) of every module of ctrl_pwa."""
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        yield ".".join(parts), path


MODULES = list(_modules())


def _is_ctrl_pwa(node):
    return node.level > 0 or (node.module or "").split(".")[0] == "ctrl_pwa"


def test_all_is_unchanged_but_for_methods():
    assert sorted(cp.__all__) == ALL_NOW
    assert len(cp.__all__) == len(set(cp.__all__))
    assert not hasattr(cp, "METHODS")
    assert cp.CERTIFY_METHODS == ("auto", "monolithic",
                                  "constraint_generation")
    assert cp.FALSIFY_METHODS == ("adjoint", "random")


#: Keys added since, by the issue that added them.
DEFAULTS_ADDED = [
    # issue 23 (scale): the batched default LQR gains
    "interface.lqr_batch_min", "interface.lqr_residual_rtol",
    # issue 21 item 6: the early stop of the lambda search
    "certificate.lam_search_stop_rtol",
    # issue 23 (scale): implied rows of the cells left out of the
    # S-procedure of constraint generation
    "polyhedron.redundancy_rtol", "constraint_generation.reduce_rows",
]


def test_defaults_keys_are_unchanged():
    assert sorted(cp.defaults) == sorted(DEFAULTS_BEFORE + DEFAULTS_ADDED)


def test_no_public_name_is_exported_by_two_modules():
    owner = {}
    clashes = []
    for name, path in MODULES:
        if path.name == "__init__.py":
            continue
        mod = importlib.import_module(name)
        for n in getattr(mod, "__all__", ()):
            if n in owner and owner[n] != name:
                clashes.append((n, owner[n], name))
            owner.setdefault(n, name)
    assert not clashes
    # and the package shows each of them once, from the module that owns it
    for n in cp.__all__:
        if n in owner:
            assert getattr(cp, n) is getattr(
                importlib.import_module(owner[n]), n), n


def test_faces_import_explicitly_and_show_their_modules():
    shown = {"tolerances", "cases"}
    for sub in SUBPACKAGES:
        face = importlib.import_module(f"ctrl_pwa.{sub}")
        tree = ast.parse((PKG / sub / "__init__.py").read_text())
        stars = [n.lineno for n in ast.walk(tree)
                 if isinstance(n, ast.ImportFrom)
                 and any(a.name == "*" for a in n.names)]
        assert not stars, (sub, stars)
        names = []
        for info in pkgutil.iter_modules(face.__path__):
            mod = importlib.import_module(f"ctrl_pwa.{sub}.{info.name}")
            names += list(getattr(mod, "__all__", ()))
        assert sorted(face.__all__) == sorted(names), sub
        shown |= set(face.__all__)
    for name in FOUNDATION:
        shown |= set(getattr(importlib.import_module(f"ctrl_pwa.{name}"),
                             "__all__", ()))
    tree = ast.parse((PKG / "__init__.py").read_text())
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                and any(a.name == "*" for a in n.names)]
    assert sorted(shown) == sorted(cp.__all__)


def test_no_subpackage_shadows_an_exported_function():
    for sub in SUBPACKAGES:
        assert sub not in cp.__all__, sub
    for name in ("certify", "plan", "falsify"):
        assert callable(getattr(cp, name))


def _function_imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    yield sub


def test_no_function_level_import_of_a_ctrl_pwa_module():
    bad = []
    for name, path in MODULES:
        for node in _function_imports(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and _is_ctrl_pwa(node):
                bad.append((name, node.lineno))
            elif isinstance(node, ast.Import) and any(
                    a.name.split(".")[0] == "ctrl_pwa" for a in node.names):
                bad.append((name, node.lineno))
    assert not bad


def test_lazy_imports_are_optional_dependencies_only():
    bad = []
    for name, path in MODULES:
        for node in _function_imports(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if _is_ctrl_pwa(node):
                    continue            # the test above
                targets = [node.module]
            else:
                targets = [a.name for a in node.names]
            for t in targets:
                if not any(t == ok or t.startswith(ok + ".")
                           for ok in LAZY_OK):
                    bad.append((name, node.lineno, t))
    assert not bad


def test_no_underscore_name_crosses_a_module_boundary():
    bad = []
    for name, path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and _is_ctrl_pwa(node):
                for a in node.names:
                    dunder = a.name.startswith("__") and a.name.endswith("__")
                    if a.name.startswith("_") and not dunder:
                        bad.append((name, node.lineno, a.name))
    assert not bad

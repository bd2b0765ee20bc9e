"""ctrl_pwa: hierarchical control of continuous-time piecewise-affine (PWA)
systems by robust approximate simulation, on top of python-control.

The method is Song, Kurtz, Welikala, Antsaklis and Lin, "Robust
Approximate Simulation for Hierarchical Control of Piecewise Affine
Systems under Bounded Disturbances".  Equation labels in docstrings refer
to that paper.

The package is in floors (docs/architecture.md): the foundation
(``errors``, ``tolerances``, ``config``, ``progress``), then ``present``,
``geometry``, ``simulation``, the three siblings ``systems``,
``relation`` and ``certification``, then ``synthesis``, ``hierarchy``,
and at the top ``io`` and ``cases``.  Every name of ``__all__`` is
imported here explicitly from the face of its subpackage.
"""

from . import tolerances
from .config import (defaults, set_defaults, reset_defaults, get_default,
                     default_range)
from .errors import (DefaultsError, FalsificationError, PWAError, PWATypeError, PWAImportError, ModelError,
                     DimensionError, RegionError, OutsideDomainError,
                     MatchingError, GainError, CertificateError,
                     SimulationError, SignalError, PlanningError, ReachError,
                     PWAWarning,
                     SwitchingLimitWarning, SlidingWarning, ChatteringWarning,
                     StiffnessWarning, LinearizationError, PairKeyError,
                     HypothesisWarning)
from .progress import set_progress, progress_enabled
from .present import (to_pandas, plot_outputs, plot_simulation_function,
                      plot_bounds, plot_hybrid_response, switch_times,
                      mode_colors)
from .geometry import Polyhedron, RegionAdjacency, region_adjacency
from .simulation import (Signal, as_signal, HOLDS, one_sided, Switch,
                         HybridTrajectory, HybridResponse, simulate_hybrid)
from .systems import (simulate_pwa, PWASystem, PartitionReport,
                      pwa_from_nonlinear, GriddedPWASystem, Linearization,
                      CellLinearization, SAMPLED_SAFETY, SAMPLES_PER_CELL)
from .relation import (MatchingSolution, solve_matching, matching_residual,
                       Interface, pair_region, pair_regions, abstraction_cells,
                       PairReport,
                       admissible_pairs, JointSystem, joint_system,
                       joint_systems, match_and_pair, MatchingCandidate, MatchingSearch,
                       find_matching, MAX_SEARCH_PAIRINGS, MAX_SEARCH_CHECKS)
from .certification import (Certificate, VerificationReport, LMICheck,
                            LMIMatrices, lmi_matrices, STRUCTURES, ProofRow,
                            ProofReport, prove_certificate, prove_psd,
                            proven_gains, proven_precision,
                            repair_certificate, RepairInfo, REPAIR_LADDER,
                            BACKENDS,
                            CongruenceSDP, SDPResult,
                            certify_constraint_generation,
                            ConstraintGenerationInfo, AUTO_MIN_PAIRS,
                            CERTIFY_METHODS, MASTERS, certify,
                            CrossCheckReport, cross_check, KINDS, storage,
                            S_value, simulation_function, precision, paper_b,
                            paper_bound, corrected_bound, TrajectoryBound,
                            trajectory_rate, trajectory_bound_samples,
                            PairDecay, pair_decay_rates, PairTrajectoryBound,
                            PairRateSearch, optimise_pair_rates, BoundTerm,
                            BoundExplanation, explain, explain_precision,
                            explain_trajectory, EXPLAIN_KINDS,
                            rated_certificate)
from .synthesis import (CodesignResult, synthesize_gains, CODESIGN_ROUTES,
                        GAIN_FACTORS, smallest_feasible_factor,
                        design_interface, is_hurwitz, GAIN_CONVENTIONS)
from .hierarchy import (FalsificationResult, falsify,
                        adjoint_disturbance, support_value, GridDisturbance,
                        plot_falsification, FALSIFY_METHODS, reach_starts,
                        Plan, plan,
                        ReachBound, ReachWindow, reach_bound,
                        covering_directions, COVERS, DEFAULT_COVERS,
                        ReachMargins,
                        reach_margins, reach_guarantee,
                        ApproximateSimulation, ApproximateSimulationResponse)
from .io import save, load, FORMAT_VERSION
from . import cases
from ._version import __version__

__all__ = ["tolerances", "cases"]
__all__ += ["defaults", "set_defaults", "reset_defaults", "get_default",
             "default_range",
             "DefaultsError", "PWAError", "PWATypeError", "PWAImportError",
             "ModelError", "DimensionError", "RegionError",
             "OutsideDomainError", "MatchingError", "GainError",
             "CertificateError", "SimulationError", "SignalError",
             "PlanningError", "ReachError", "PWAWarning",
             "SwitchingLimitWarning",
             "SlidingWarning", "ChatteringWarning", "StiffnessWarning",
             "LinearizationError", "PairKeyError", "HypothesisWarning",
             "set_progress",
             "progress_enabled", "to_pandas", "plot_outputs",
             "plot_simulation_function", "plot_bounds", "plot_hybrid_response",
             "switch_times", "mode_colors", "Polyhedron", "RegionAdjacency",
             "region_adjacency", "Signal", "as_signal", "HOLDS", "one_sided",
             "Switch", "HybridTrajectory", "HybridResponse", "simulate_hybrid",
             "simulate_pwa", "PWASystem", "PartitionReport",
             "pwa_from_nonlinear", "GriddedPWASystem", "Linearization",
             "CellLinearization", "SAMPLED_SAFETY", "SAMPLES_PER_CELL",
             "MatchingSolution", "solve_matching", "matching_residual",
             "Interface", "pair_region", "pair_regions", "abstraction_cells",
             "PairReport",
             "admissible_pairs", "JointSystem", "joint_system",
             "joint_systems", "match_and_pair", "MatchingCandidate", "MatchingSearch",
             "find_matching", "MAX_SEARCH_PAIRINGS", "MAX_SEARCH_CHECKS",
             "Certificate", "VerificationReport", "LMICheck", "LMIMatrices",
             "lmi_matrices", "STRUCTURES", "ProofRow", "ProofReport",
             "prove_certificate", "prove_psd", "proven_gains",
             "proven_precision", "repair_certificate", "RepairInfo",
             "REPAIR_LADDER", "BACKENDS", "CongruenceSDP",
             "SDPResult", "certify_constraint_generation",
             "ConstraintGenerationInfo", "AUTO_MIN_PAIRS", "CERTIFY_METHODS",
             "MASTERS", "certify", "CrossCheckReport", "cross_check", "KINDS",
             "storage", "S_value", "simulation_function", "precision",
             "paper_b", "paper_bound", "corrected_bound", "TrajectoryBound",
             "trajectory_rate", "trajectory_bound_samples", "PairDecay",
             "pair_decay_rates", "PairTrajectoryBound", "PairRateSearch",
             "optimise_pair_rates", "BoundTerm", "BoundExplanation",
             "explain", "explain_precision", "explain_trajectory",
             "EXPLAIN_KINDS", "rated_certificate",
             "CodesignResult", "synthesize_gains",
             "CODESIGN_ROUTES", "GAIN_FACTORS", "smallest_feasible_factor",
             "design_interface", "is_hurwitz",
             "GAIN_CONVENTIONS", "FalsificationResult", "FalsificationError",
             "falsify", "adjoint_disturbance", "support_value",
             "GridDisturbance", "plot_falsification", "FALSIFY_METHODS",
             "reach_starts",
             "Plan", "plan", "ReachBound", "ReachWindow", "reach_bound",
             "covering_directions", "COVERS", "DEFAULT_COVERS",
             "ReachMargins",
             "reach_margins", "reach_guarantee", "ApproximateSimulation",
             "ApproximateSimulationResponse", "save", "load", "FORMAT_VERSION"]

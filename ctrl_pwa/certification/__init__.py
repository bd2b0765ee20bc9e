"""Certification: the TRUSTED numpy verifier (``certificate``) and the
untrusted solvers that produce its input (the LMIs, the lambda search,
`certify`, constraint generation and its interior-point master), the
backend cross-check, and the bounds that a verified certificate gives.
"""

from .certificate import Certificate, STRUCTURES
from .certificate_verify import VerificationReport, LMICheck
from .certificate_lmis import LMIMatrices, lmi_matrices
from .proof_report import ProofRow, ProofReport
from .proof import prove_certificate
from .proof_psd import prove_psd
from .proof_bounds import proven_gains, proven_precision
from .proof_repair import repair_certificate, RepairInfo, REPAIR_LADDER
from .lmi import BACKENDS
from .block_sdp import CongruenceSDP, SDPResult
from .constraint_generation import (certify_constraint_generation,
                                    ConstraintGenerationInfo, AUTO_MIN_PAIRS,
                                    CERTIFY_METHODS, MASTERS)
from .solve import certify
from .backend_check import CrossCheckReport, cross_check
from .bounds import (KINDS, storage, S_value, simulation_function, precision,
                     paper_b, paper_bound, corrected_bound, TrajectoryBound,
                     trajectory_rate, trajectory_bound_samples)
from .explain import (BoundTerm, BoundExplanation, explain,
                      explain_precision, explain_trajectory, EXPLAIN_KINDS)
from .pair_decay import (PairDecay, pair_decay_rates, PairTrajectoryBound,
                         PairRateSearch, optimise_pair_rates,
                         rated_certificate)

__all__ = ["Certificate", "VerificationReport", "LMICheck", "LMIMatrices",
           "lmi_matrices", "STRUCTURES", "ProofRow", "ProofReport",
           "prove_certificate", "prove_psd", "proven_gains",
           "proven_precision", "repair_certificate", "RepairInfo",
           "REPAIR_LADDER", "BACKENDS", "CongruenceSDP",
           "SDPResult", "certify_constraint_generation",
           "ConstraintGenerationInfo", "AUTO_MIN_PAIRS", "CERTIFY_METHODS",
           "MASTERS", "certify", "CrossCheckReport", "cross_check", "KINDS",
           "storage", "S_value", "simulation_function", "precision", "paper_b",
           "paper_bound", "corrected_bound", "TrajectoryBound",
           "trajectory_rate", "trajectory_bound_samples", "PairDecay",
           "pair_decay_rates", "PairTrajectoryBound", "PairRateSearch",
           "optimise_pair_rates", "BoundTerm", "BoundExplanation",
           "explain", "explain_precision", "explain_trajectory",
           "EXPLAIN_KINDS", "rated_certificate"]

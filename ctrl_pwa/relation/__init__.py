"""The relation between a concrete system and its abstraction, as data:
the matching P, Q (paper eq. (9)), the
`Interface` gains, the admissible pairs and cells (D4, D5) and the
joint systems of the pairs (paper eq. (22)).
"""

from .matching import MatchingSolution, solve_matching, matching_residual
from .interface import Interface
from .pairs import (pair_region, pair_regions, abstraction_cells, PairReport,
                    admissible_pairs)
from .joint import JointSystem, joint_system, joint_systems
from .matching_search import (match_and_pair, MatchingCandidate,
                              MatchingSearch, find_matching,
                              MAX_SEARCH_PAIRINGS, MAX_SEARCH_CHECKS)

__all__ = ["MatchingSolution", "solve_matching", "matching_residual",
           "Interface", "pair_region", "pair_regions", "abstraction_cells",
           "PairReport",
           "admissible_pairs", "JointSystem", "joint_system", "joint_systems",
           "match_and_pair",
           "MatchingCandidate", "MatchingSearch", "find_matching",
           "MAX_SEARCH_PAIRINGS", "MAX_SEARCH_CHECKS"]

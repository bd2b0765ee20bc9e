"""Certificates for many pairs by constraint generation (an extension
beyond the paper; see ``docs/scale.md``): the face of the subpackage.

The modules, by concept:

* `~ctrl_pwa.certification.constraint_generation.loop`: the round loop,
  `certify_constraint_generation`, the hook of `certify` and its lambda
  search;
* `~ctrl_pwa.certification.constraint_generation.masters`: the master
  problem on the working set (cvxpy, Clarabel, or the interior-point
  `~ctrl_pwa.certification.block_sdp.CongruenceSDP`);
* `~ctrl_pwa.certification.constraint_generation.multipliers`: the checks
  with M fixed and the per-pair multiplier SDPs;
* `~ctrl_pwa.certification.constraint_generation.packing`: the numpy data
  of one pair's LMIs, its hash (pairs with identical data are stated
  once) and the form of the LMIs.
"""

from .loop import (AUTO_MIN_PAIRS, CERTIFY_METHODS,
                   ConstraintGenerationInfo, certify_constraint_generation)
from .masters import MASTERS

__all__ = ["certify_constraint_generation", "ConstraintGenerationInfo",
           "AUTO_MIN_PAIRS", "CERTIFY_METHODS", "MASTERS"]

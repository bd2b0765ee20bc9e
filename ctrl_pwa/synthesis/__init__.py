"""Synthesis: the design of the interface gains K, L, R
(`design_interface`, with ``control.lqr`` / ``control.place``
defaults) and the gain co-design of ``K="lmi"``.
"""

from .codesign import (CodesignResult, synthesize_gains, CODESIGN_ROUTES,
                       GAIN_FACTORS, smallest_feasible_factor)
from .interface_design import design_interface, is_hurwitz, GAIN_CONVENTIONS

__all__ = ["CodesignResult", "synthesize_gains", "CODESIGN_ROUTES",
           "GAIN_FACTORS", "smallest_feasible_factor",
           "design_interface", "is_hurwitz", "GAIN_CONVENTIONS"]

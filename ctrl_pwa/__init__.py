"""ctrl_pwa: hierarchical control of continuous-time piecewise-affine (PWA)
systems by robust approximate simulation, on top of python-control.

The method is Song, Kurtz, Welikala, Antsaklis and Lin, "Robust
Approximate Simulation for Hierarchical Control of Piecewise Affine
Systems under Bounded Disturbances".  Equation labels in docstrings refer
to that paper.
"""

from . import tolerances
from .config import *  # noqa: F401,F403
from .errors import *  # noqa: F401,F403
from .polyhedron import *  # noqa: F401,F403
from .adjacency import *  # noqa: F401,F403
from .signals import *  # noqa: F401,F403
from .hybrid import *  # noqa: F401,F403
from .pwa import *  # noqa: F401,F403
from .matching import *  # noqa: F401,F403
from .interface import *  # noqa: F401,F403
from .joint import *  # noqa: F401,F403
from .certificate import *  # noqa: F401,F403
from .constraint_generation import *  # noqa: F401,F403
from .bounds import *  # noqa: F401,F403
from .approx import *  # noqa: F401,F403
from .plotting import *  # noqa: F401,F403
from . import cases  # noqa: F401

from . import config as _cfg, errors as _errors, polyhedron as _poly, adjacency as _adj, signals as _sig, \
    hybrid as _hyb, pwa as _pwa, matching as _mat, interface as _itf, \
    joint as _jnt, certificate as _cert, constraint_generation as _cgen, \
    bounds as _bnd, approx as _apx, \
    plotting as _plt

__all__ = ["tolerances", "cases"]
for _m in (_cfg, _errors, _poly, _adj, _sig, _hyb, _pwa, _mat, _itf, _jnt, _cert, _cgen, _bnd,
           _apx, _plt):
    __all__ += list(_m.__all__)
del _m

__version__ = "0.1.0"

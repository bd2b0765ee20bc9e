"""Saving and loading: one JSON file, certificates re-verified on load
(``saving``: the encoding, `save` and `load`; ``schema``: the strict
reading of a file; ``records``: each object's plain data and its
rebuilding).
"""

from .saving import save, load, FORMAT_VERSION

__all__ = ["save", "load", "FORMAT_VERSION"]

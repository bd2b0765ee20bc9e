"""The read-only containers that make a `Certificate` and the data it is
proven for immutable (issue 19, item 3): a dict that refuses changes,
read-only array copies that cannot be made writeable again.  Trusted:
part of the kernel of `ctrl_pwa.certification.certificate` (the import
rules hold it to numpy and `ctrl_pwa.errors`).  On the foundation floor so
that `ctrl_pwa.relation.joint.JointSystem`, a sibling of the kernel, can
freeze its ``meta`` with the same containers.
"""

import numpy as np

from .errors import CertificateError

__all__ = []


class FrozenDict(dict):
    """A dict that refuses every change after construction: the mappings
    of a `Certificate` (M, m, U, W, lifted, joints, pair_lam).  A `dict`
    subclass, so reading, ``dict(d)``, ``{**d}`` and JSON encoding work as
    before.  An extension beyond the paper (issue 19).

    Examples
    --------
    >>> from ctrl_pwa.frozen import FrozenDict
    >>> d = FrozenDict({"a": 1})
    >>> try:
    ...     d["a"] = 2
    ... except Exception as err:
    ...     print(type(err).__name__)
    CertificateError
    >>> {**d, "a": 2}["a"], d["a"]
    (2, 1)
    """

    __slots__ = ()

    #: The message of the error a change raises (subclasses name their
    #: own mapping and what to do instead).
    refusal = ("a certificate's mappings (M, m, U, W, lifted, joints, "
               "pair_lam) cannot be changed: build a new dict and a new "
               "certificate, e.g. dataclasses.replace(cert, W={**cert.W, "
               "pair: W_new}); it is proven again on first use.")

    def _refuse(self, *args, **kwargs):
        raise CertificateError(self.refusal)

    __setitem__ = __delitem__ = __ior__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse

    def __reduce__(self):
        return (type(self), (dict(self),))

    def copy(self):
        """A plain (mutable) dict with the same items."""
        return dict(self)


def frozen_array(a):
    """A read-only copy of the array ``a``: its memory is an immutable
    bytes object, so not even ``setflags(write=True)`` makes it writeable
    (an extension beyond the paper, issue 19).

    Parameters
    ----------
    a : array_like

    Returns
    -------
    ndarray

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.frozen import frozen_array
    >>> X = frozen_array(np.eye(2))
    >>> X.flags.writeable
    False
    >>> try:
    ...     X.setflags(write=True)
    ... except ValueError:
    ...     print("read-only")
    read-only
    """
    a = np.asarray(a)
    if not a.flags.writeable and isinstance(a.base, bytes):
        return a
    out = np.frombuffer(np.ascontiguousarray(a).tobytes(), dtype=a.dtype)
    return out.reshape(a.shape)


def frozen_value(v, memo=None, mapping=FrozenDict):
    """``v`` as stored in a `Certificate`: numeric arrays (and nested lists
    of numbers) become `frozen_array` copies, dicts ``mapping`` (default
    `FrozenDict`), anything else (numbers, joint systems, or malformed
    data that `verify` and `prove` then report) is kept.  ``memo`` maps
    id(v) to the frozen value, so an array shared by several pairs stays
    one array."""
    key = id(v)
    if memo is not None and key in memo:
        return memo[key][1]
    out = v
    if isinstance(v, np.ndarray) or (isinstance(v, (list, tuple))
                                     and not isinstance(v, str)):
        try:
            a = np.array(v)
        except (ValueError, TypeError):
            a = None
        if a is not None and a.dtype.kind in "biuf":
            out = frozen_array(a)
    elif isinstance(v, dict):
        out = mapping({k: frozen_value(x, memo, mapping)
                       for k, x in v.items()})
    if memo is not None:
        memo[key] = (v, out)                 # keep v alive: ids stay unique
    return out

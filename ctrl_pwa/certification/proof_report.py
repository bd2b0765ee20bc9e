"""The result of the floating-point proof of a certificate: one
`ProofRow` per check and the `ProofReport` of all of them (an extension
beyond the paper, issue 19; `ctrl_pwa.certification.proof`).  Trusted:
part of the proof kernel.
"""

from dataclasses import dataclass, field

__all__ = ["ProofRow", "ProofReport"]


@dataclass(frozen=True)
class ProofRow:
    """One row of a `ProofReport`: one check of one pair.

    Attributes
    ----------
    pair : tuple or None
        The pair, or None for a global check.
    lmi : str
        "L1", "L2", "L3" (the Cholesky proofs of paper eqs. (14),
        (15)); "exact" (all exact side conditions of the pair
        hold); or the exact check that failed: "lam", "pair lam",
        "balance", "pairs", "shape", "finite", "M sym", "U sym", "W sym",
        "U>=0", "W>=0", "m", "affine rows", "common".
    ok : bool
        Proven (an LMI) or exactly satisfied (an exact check).
    lower : float
        For L1-L3: a proven lower bound of lambda_min of the LMI's
        matrix (of -(...) for L3) in the coordinates `verify` uses (after
        the balance T), with the ``removed`` exactly-zero rows and
        columns deleted (the full matrix then has lambda_min = 0);
        lambda_min > lower holds strictly.  0.0 when only "> 0" was
        proven (``bounds=False``, or the second test failed); NaN if not
        proven or an exact check.
    margin : float
        ``lower`` relative to max(1, ||Tb Mbar Tb||_F) (comparable with
        `VerificationReport` margins, which use spectral norms).
    shift : float
        The shift s of the deciding Cholesky test (scaled coordinates,
        diagonal in [1/4, 1)); NaN for exact checks.
    removed : int
        Exactly-zero rows and columns removed before the test.
    detail : str
        What an exact check found, or why a proof failed.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof_report import ProofRow
    >>> ProofRow((0, 0), "L1", True, 0.0, 0.0, 1e-15, 0, "").ok
    True
    """

    pair: object
    lmi: str
    ok: bool
    lower: float
    margin: float
    shift: float
    removed: int
    detail: str


PROOF_LMIS = ("L1", "L2", "L3")


@dataclass(frozen=True)
class ProofReport:
    """Outcome of `Certificate.prove`: a floating-point proof of every LMI
    of every pair (paper eqs. (14), (15), (25),
    (26); an extension beyond the paper, see
    `ctrl_pwa.certification.proof`).

    Attributes
    ----------
    rows : tuple of ProofRow
    ok : bool
        True when every LMI is proven and every exact check holds.
    worst : tuple
        ``(pair, lmi, margin)``: the first failed row (margin NaN), or,
        when everything is proven, the LMI row with the smallest proven
        margin.
    seconds : float
        Wall time of the proof.

    Examples
    --------
    >>> from ctrl_pwa.certification.proof_report import ProofReport, ProofRow
    >>> rep = ProofReport((ProofRow((0, 0), "L1", True, 0.1, 0.1, 1e-15, 0,
    ...                             ""),))
    >>> rep.ok, rep.worst
    (True, ((0, 0), 'L1', 0.1))
    """

    rows: tuple
    seconds: float = 0.0
    ok: bool = field(init=False)
    worst: tuple = field(init=False)

    def __post_init__(self):
        rows = tuple(self.rows)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "ok", bool(rows) and all(r.ok for r in rows))
        bad = [r for r in rows if not r.ok]
        if bad:
            r = bad[0]
            worst = (r.pair, r.lmi, float("nan"))
        else:
            pool = [r for r in rows if r.lmi in PROOF_LMIS]
            if pool:
                r = min(pool, key=lambda r: r.margin)
                worst = (r.pair, r.lmi, r.margin)
            else:
                worst = (None, None, float("nan"))
        object.__setattr__(self, "worst", worst)

    @property
    def failures(self):
        """The rows that failed."""
        return [r for r in self.rows if not r.ok]

    def lower_bounds(self, lmi):
        """Dict pair -> proven lower bound of one LMI, e.g. ``"L3"``
        (paper eqs. (14), (15)).

        Parameters
        ----------
        lmi : str
            "L1", "L2" or "L3".
        """
        return {r.pair: r.lower for r in self.rows if r.lmi == lmi}

    def __bool__(self):
        return self.ok

    def __str__(self):
        head = (f"{'pair':<10} {'check':<11} {'lower':>11} {'margin':>11} "
                f"{'shift':>10} {'rm':>3}  ok")
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(
                f"{str(r.pair):<10} {r.lmi:<11} {r.lower:>11.3e} "
                f"{r.margin:>11.3e} {r.shift:>10.3e} {r.removed:>3}  "
                f"{'yes' if r.ok else 'NO'}"
                + (f"  {r.detail}" if r.detail and not r.ok else ""))
        p, lmi, mg = self.worst
        lines.append(f"{'proven' if self.ok else 'NOT PROVEN'} in "
                     f"{self.seconds:.3g} s; worst: pair {p}, {lmi}, "
                     f"margin {mg:.3e}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per check: ``pair``, ``check``, ``ok``, ``lower``,
        ``margin``, ``shift``, ``removed``, ``detail``.

        Returns
        -------
        pandas.DataFrame

        Notes
        -----
        The rows are the proofs of (L1)-(L3) of Theorems 1 and 2 and the
        exact side conditions.

        Examples
        --------
        >>> from ctrl_pwa.certification.proof_report import ProofReport, ProofRow
        >>> ProofReport((ProofRow((0, 0), "L1", True, 0.1, 0.1, 1e-15, 0,
        ...                       ""),)).to_pandas()["lower"].tolist()
        [0.1]
        """
        import pandas as pd            # presentation only, not the proof

        return pd.DataFrame(
            [dict(pair=r.pair, check=r.lmi, ok=r.ok, lower=r.lower,
                  margin=r.margin, shift=r.shift, removed=r.removed,
                  detail=r.detail) for r in self.rows])

"""Search for a common P and a consistent pairing (PWA abstractions).

With a PWA abstraction and the projected switching of design decision D5
(abstraction mode j is active where pinv(P) x_1 lies in its region) the
admissible pairs depend on P, and P depends on the pairs through the
matching equations (paper eq. (9), label (approximate_relation_ij))::

    H_j = C_i P,        P F_j = A_i P + B_i Q_ij.

A *pairing* ``sigma`` gives every concrete mode i one abstraction mode
``sigma(i)``.  A solution is *consistent* when its pairs are exactly the
admissible pairs of its own P (`~ctrl_pwa.admissible_pairs`) and every
one of them satisfies the matching equations with that P.

`find_matching` searches the pairings depth first (branch and bound):

1. Q is eliminated: ``A_i P - P F_j`` must lie in range(B_i), i.e.
   ``N_i^T (A_i P - P F_j) = 0`` with N_i an orthonormal basis of
   range(B_i)^perp.  Every pair then gives linear rows in vec(P) only.
2. Concrete modes are assigned one after the other; for each, the
   abstraction modes are ranked by the relative residual of the stacked
   least-squares problem of the partial pairing (as in
   `~ctrl_pwa.solve_matching`).  A partial pairing whose residual exceeds
   ``rtol`` is discarded: exact solvability is inherited by every
   sub-pairing, so no solution is lost (up to the tolerance).
3. Once the partial equations determine P uniquely (their matrix has full
   column rank), the D5 geometry is checked too: the concrete region X_i
   must meet the cell {E_aj pinv(P) x_1 >= f_aj} of its partner with
   non-empty interior, or the pair could never be admissible.
4. A complete pairing is solved with one common P
   (`~ctrl_pwa.solve_matching`), its P handed to
   `~ctrl_pwa.admissible_pairs`, and the two are alternated until the pairs
   stop changing.  Consistent results are kept (deduplicated by pairs).

The design is described in the docs, decisions page, "D5a".
"""

from dataclasses import dataclass, field

import numpy as np

from ..config import get_default
from ..errors import MatchingError, PWAError
from .pairs import admissible_pairs, as_P, check_switching
from .matching import MatchingSolution, solve_matching
from .modes import check_compatible, mode_data
from ..geometry.polyhedron import Polyhedron

__all__ = ["match_and_pair", "MatchingCandidate", "MatchingSearch",
           "find_matching", "MAX_SEARCH_PAIRINGS", "MAX_SEARCH_CHECKS"]

#: Budget of `find_matching`: the largest number of (partial) pairings
#: whose matching equations are solved before the search stops.  It keeps
#: the search bounded in time; a search that hits it is reported as
#: incomplete (``MatchingSearch.complete is False``).
MAX_SEARCH_PAIRINGS = 10000

#: Second budget of `find_matching`: at most this many complete pairings
#: with distinct P are checked against the D5 geometry (each check costs
#: one interior LP per pair (i, j) and round).  A search that hits it is
#: reported as incomplete.
MAX_SEARCH_CHECKS = 200

#: At most this many alternations admissible_pairs(P) <-> P(pairs) are run
#: from one complete pairing.
_ROUNDS = 5


@dataclass(frozen=True, eq=False)
class MatchingCandidate:
    """One P with its pairs, as found by `find_matching`.

    Attributes
    ----------
    P : ndarray (n, m)
        The common map x_1 ~ P x_2.
    pairs : list of tuple
        Pairs ``(i, j)`` (0-based) the residuals refer to.  For a
        consistent candidate these are the admissible pairs of P (D5).
    residuals : dict
        ``(i, j) -> float``, relative residual of the matching equations
        (paper eq. (9)) for each pair, as in `~ctrl_pwa.solve_matching`.
    consistent : bool
        True when every residual is <= rtol, P is injective and ``pairs``
        equals ``admissible_pairs(P).pairs``.
    solution : MatchingSolution or None
        The exact matching (P, Q_ij) on ``pairs`` for a consistent
        candidate, else None.
    note : str
        Why an inconsistent candidate was rejected.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> c = cp.cases.case2()
    >>> cand = cp.find_matching(c.concrete, c.abstraction).solutions[0]
    >>> cand.consistent, cand.max_residual < 1e-12
    (True, True)
    """

    P: np.ndarray
    pairs: list
    residuals: dict
    consistent: bool
    solution: object = None
    note: str = ""

    @property
    def max_residual(self):
        """Largest relative residual over the pairs (inf when none).

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> c = cp.MatchingCandidate(P=np.eye(1), pairs=[(0, 0), (1, 0)],
        ...                          residuals={(0, 0): 0.0, (1, 0): 0.5},
        ...                          consistent=False)
        >>> c.max_residual, c.worst_pair
        (0.5, (1, 0))
        """
        return max(self.residuals.values()) if self.residuals else np.inf

    @property
    def worst_pair(self):
        """The pair with the largest residual (None when no pairs).

        Examples
        --------
        >>> import numpy as np, ctrl_pwa as cp
        >>> cp.MatchingCandidate(P=np.eye(1), pairs=[], residuals={},
        ...                      consistent=False).worst_pair is None
        True
        """
        if not self.residuals:
            return None
        return max(self.residuals, key=self.residuals.get)


@dataclass(frozen=True, eq=False)
class MatchingSearch:
    """Result of `find_matching`.

    Attributes
    ----------
    solutions : list of MatchingCandidate
        Every consistent (P, pairs) found, best (smallest largest
        residual) first, one per distinct set of pairs.
    closest : MatchingCandidate or None
        When no solution was found: the candidate that came closest (the
        complete pairing with the smallest residual, or a pairing whose
        P solved the equations but whose admissible pairs differ).
    tried : int
        Number of (partial) pairings whose equations were solved
        (including, when no solution was found, the search for
        ``closest``).
    pairings : int
        Number of complete pairings whose equations had a solution and
        whose P (distinct from the P of earlier ones) was checked against
        the geometry of D5.
    complete : bool
        True when every pairing was either examined or discarded by a
        sound test (residual above rtol, or a unique P whose cell misses
        the concrete region).  False when the budget ``max_pairings`` (or
        `MAX_SEARCH_CHECKS`) was hit, when ``max_solutions`` stopped the
        search early, or when a pairing left P undetermined (then only the
        minimum-norm P of that pairing was tried).
    rtol : float
        The residual tolerance used.
    meta : dict
        Free-form extra information for reports (empty from
        `find_matching`).

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> c = cp.cases.case2()
    >>> res = cp.find_matching(c.concrete, c.abstraction)
    >>> res.solutions[0].pairs, res.complete
    ([(0, 0), (1, 0), (2, 1), (3, 2), (4, 2)], True)
    """

    solutions: list
    closest: object
    tried: int
    pairings: int
    complete: bool
    rtol: float
    meta: dict = field(default_factory=dict)

    @property
    def best(self):
        """The first (best) solution, or None.

        Examples
        --------
        >>> import ctrl_pwa as cp
        >>> c = cp.cases.case1()
        >>> cp.find_matching(c.concrete, c.abstraction).best.pairs
        [(0, 0), (1, 0), (2, 0)]
        """
        return self.solutions[0] if self.solutions else None

    def __str__(self):
        head = (f"MatchingSearch: {len(self.solutions)} consistent "
                f"solution(s); {self.tried} partial pairing(s) solved, "
                f"{self.pairings} complete pairing(s) checked against D5; "
                f"search {'complete' if self.complete else 'INCOMPLETE'}")
        lines = [head]
        for k, c in enumerate(self.solutions):
            lines.append(f"  [{k}] pairs {c.pairs}, max residual "
                         f"{c.max_residual:.3g}")
        if not self.solutions and self.closest is not None:
            lines.append(f"  closest: pairs {self.closest.pairs}, max "
                         f"residual {self.closest.max_residual:.3g}; "
                         f"{self.closest.note}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------
# rows of the matching equations with Q eliminated
# ---------------------------------------------------------------------------
def _range_complement(B):
    """Orthonormal basis of range(B)^perp (numpy's default rank rule)."""
    U, s, _ = np.linalg.svd(B)
    r = int(np.sum(s > s.max() * max(B.shape) * np.finfo(float).eps)) \
        if s.size else 0
    return U[:, r:]


def _pair_rows(con, abs_, i, j, N):
    """Rows (M, h) in vec(P) of the pair (i, j), scaled to unit size."""
    n, m = con.nstates, abs_.nstates
    A, C = con.As[i], con.Cs[i]
    F, H = abs_.As[j], abs_.Cs[j]
    Im = np.eye(m)
    M_out = np.kron(Im, C)
    h_out = H.reshape(-1, order="F")
    M_dyn = np.kron(Im, N.T) @ (np.kron(Im, A) - np.kron(F.T, np.eye(n)))
    M = np.vstack([M_out, M_dyn])
    h = np.concatenate([h_out, np.zeros(M_dyn.shape[0])])
    s = max(1.0, np.linalg.norm(M, 2), np.linalg.norm(h))
    return M / s, h / s


class _Search:
    """State of one depth-first search (see the module docstring)."""

    def __init__(self, con, abs_, rtol, tol, injective_rtol, max_pairings,
                 max_solutions):
        self.con, self.abs = con, abs_
        self.rtol, self.tol = rtol, tol
        self.injective_rtol = injective_rtol
        self.max_pairings = max_pairings
        self.max_solutions = max_solutions
        self.n, self.m = con.nstates, abs_.nstates
        Ns = [_range_complement(B) for B in con.Bs]
        self.rows = {(i, j): _pair_rows(con, abs_, i, j, Ns[i])
                     for i in range(con.nmodes) for j in range(abs_.nmodes)}
        # abstraction modes with identical equations (same F_j and H_j)
        self.groups, self.group_of = [], {}
        for j in range(abs_.nmodes):
            for g, grp in enumerate(self.groups):
                k = grp[0]
                if (np.array_equal(abs_.As[j], abs_.As[k])
                        and np.array_equal(abs_.Cs[j], abs_.Cs[k])):
                    grp.append(j)
                    self.group_of[j] = g
                    break
            else:
                self.group_of[j] = len(self.groups)
                self.groups.append([j])
        # data of the relative residual of solve_matching, computed once
        self.Bpinv = [np.linalg.pinv(B) for B in con.Bs]
        self.nA = [np.linalg.norm(A, 2) for A in con.As]
        self.nB = [np.linalg.norm(B, 2) for B in con.Bs]
        self.nF = [np.linalg.norm(F, 2) for F in abs_.As]
        self.nH = [np.linalg.norm(H) for H in abs_.Cs]
        self.tried = 0
        self.pairings = 0
        self.complete = True
        self.stopped = False
        self.solutions = {}          # tuple(pairs) -> MatchingCandidate
        self.rejected = []           # inconsistent complete candidates
        self.seen_P = []

    # -- small helpers ------------------------------------------------------
    def _solve(self, pairs):
        M = np.vstack([self.rows[pr][0] for pr in pairs])
        h = np.concatenate([self.rows[pr][1] for pr in pairs])
        x, _, rank, _ = np.linalg.lstsq(M, h, rcond=None)
        P = x.reshape((self.n, self.m), order="F")
        return P, rank == M.shape[1]

    def _residuals(self, P, pairs):
        """Relative residual of each pair at P, with the least-squares
        Q = pinv(B_i) (P F_j - A_i P): the measure of `solve_matching`
        (`matching._pair_residual`), with the norms of the data cached."""
        out = {}
        nP = np.sqrt(np.sum(P * P))
        for pr in pairs:
            i, j = pr
            A, B, C = self.con.As[i], self.con.Bs[i], self.con.Cs[i]
            F, H = self.abs.As[j], self.abs.Cs[j]
            PF = P @ F
            AP = A @ P
            Q = self.Bpinv[i] @ (PF - AP)
            D = AP + B @ Q - PF
            Eo = C @ P - H
            res = np.sqrt(np.sum(D * D) + np.sum(Eo * Eo))
            scale = max(1.0, self.nH[j], self.nA[i] * nP,
                        self.nB[i] * np.sqrt(np.sum(Q * Q)), nP * self.nF[j])
            out[pr] = float(res / scale)
        return out

    def _meets(self, P, pair):
        """D5: X_i meets the cell of abstraction mode j with interior."""
        i, j = pair
        Xj = self.abs.regions[j]
        cell = Polyhedron(Xj.E @ np.linalg.pinv(P), Xj.f, dim=self.n)
        return self.con.regions[i].intersect(cell).has_interior(tol=self.tol)

    # -- the search -----------------------------------------------------------
    def run(self):
        self._dfs([], False)
        return self

    def _extend(self, chosen, i, unique):
        """Abstraction modes j for concrete mode i that keep the partial
        pairing ``chosen + [(i, j)]`` solvable, ranked by residual; None
        when the budget is exhausted.

        Abstraction modes with the same (F_j, H_j) give the same equations,
        hence the same P and the same admissible pairs at the leaves: only
        one of them (the first that passes the D5 test) is explored.
        """
        ranked = []
        for group in self.groups:
            if self.tried >= self.max_pairings:
                self.complete = False
                self.stopped = True
                return None
            self.tried += 1
            j = group[0]
            pairs = chosen + [(i, j)]
            P, uniq = self._solve(pairs)
            res = self._residuals(P, pairs)
            r = max(res.values())
            if not r <= self.rtol:
                continue
            if uniq:
                # P is fixed for every extension: check the D5 geometry of
                # the pairs not yet checked with a unique P (a pair passes
                # when a mode with the same equations passes)
                todo = chosen if not unique else []
                if not all(self._meets_any(P, i2, j2) for i2, j2 in todo):
                    continue
                j = next((jj for jj in group if self._meets(P, (i, jj))),
                         None)
                if j is None:
                    continue
            ranked.append((r, j, uniq))
        ranked.sort(key=lambda t: (t[0], t[1]))
        return ranked

    def _meets_any(self, P, i, j):
        return any(self._meets(P, (i, jj)) for jj in self.groups[
            self.group_of[j]])

    def _dfs(self, chosen, unique):
        depth = len(chosen)
        if depth == self.con.nmodes:
            self._leaf(chosen, unique)
            return
        ranked = self._extend(chosen, depth, unique)
        for r, j, uniq in ranked or ():
            if self.stopped:
                return
            self._dfs(chosen + [(depth, j)], uniq)

    def _largest(self, i, chosen, unique, best):
        """Largest partial pairing with a common P, modes may be left out
        (branch and bound on the number of paired modes)."""
        if self.stopped or len(chosen) + self.con.nmodes - i <= len(best[0]):
            return
        if i == self.con.nmodes:
            best[0] = list(chosen)
            return
        for r, j, uniq in self._extend(chosen, i, unique) or ():
            self._largest(i + 1, chosen + [(i, j)], uniq, best)
        self._largest(i + 1, chosen, unique, best)

    def _leaf(self, sigma, unique):
        P, _ = self._solve(sigma)
        if not unique:
            # P is not determined by the equations of sigma: only the
            # minimum-norm P is tried, which proves nothing about the rest
            self.complete = False
        for Pk in self.seen_P:
            if np.allclose(Pk, P, rtol=self.rtol, atol=self.rtol):
                return               # same P, same admissible pairs
        if self.pairings >= MAX_SEARCH_CHECKS:
            self.complete = False
            self.stopped = True
            return
        self.seen_P.append(P)
        self.pairings += 1
        pairs = list(sigma)
        src = P                      # the P whose admissible pairs these are
        for _ in range(_ROUNDS):
            try:
                sol = solve_matching(self.con, self.abs, pairs=pairs,
                                     rtol=self.rtol,
                                     injective_rtol=self.injective_rtol)
            except MatchingError as exc:
                Pl = self._solve(pairs)[0]
                why = ("P is not injective" if "injective" in str(exc) else
                       "least-squares residual "
                       f"{max(self._residuals(Pl, pairs).values()):.3g}")
                note = (f"the equations of pairing {sigma} have a solution "
                        f"P (shown), but its admissible pairs {pairs} have no "
                        f"common P ({why})") if pairs != sigma else why
                self.rejected.append(MatchingCandidate(
                    P=src, pairs=pairs, residuals=self._residuals(src, pairs),
                    consistent=False, note=note))
                return
            P = sol.P
            rep = admissible_pairs(self.con, self.abs, P,
                                   switching="projected", tol=self.tol)
            if list(rep.pairs) == pairs:
                break
            if not rep.pairs:
                self.rejected.append(MatchingCandidate(
                    P=P, pairs=pairs, residuals=dict(sol.residuals),
                    consistent=False, note="no admissible pair for this P"))
                return
            pairs, src = list(rep.pairs), P
        else:
            self.rejected.append(MatchingCandidate(
                P=P, pairs=pairs, residuals=self._residuals(P, pairs),
                consistent=False,
                note=f"the admissible pairs did not settle in {_ROUNDS} "
                     "rounds"))
            return
        last = pairs
        key = tuple(last)
        if key not in self.solutions:
            self.solutions[key] = MatchingCandidate(
                P=sol.P, pairs=list(last), residuals=dict(sol.residuals),
                consistent=True, solution=sol)
            if (self.max_solutions is not None
                    and len(self.solutions) >= self.max_solutions):
                self.stopped = True
                self.complete = False

    def closest(self):
        """Closest candidate when no solution was found."""
        if self.rejected:
            return min(self.rejected, key=lambda c: c.max_residual)
        # the largest set of concrete modes with a common P; every other
        # mode gets the abstraction mode that fits that P best
        self.stopped = False
        budget, self.max_pairings = self.max_pairings, self.tried + \
            self.max_pairings
        best = [[]]
        self._largest(0, [], False, best)
        self.max_pairings = budget
        matched = best[0]
        done = {i for i, _ in matched}
        if matched:
            P, _ = self._solve(matched)
        else:
            P = self._solve([(0, min(
                range(self.abs.nmodes),
                key=lambda j: max(self._residuals(
                    self._solve([(0, j)])[0], [(0, j)]).values())))])[0]
        pairs = list(matched)
        for i in range(self.con.nmodes):
            if i not in done:
                j = min(range(self.abs.nmodes), key=lambda j: self._residuals(
                    P, [(i, j)])[(i, j)])
                pairs.append((i, j))
        pairs.sort()
        left = sorted(set(range(self.con.nmodes)) - done)
        return MatchingCandidate(
            P=P, pairs=pairs, residuals=self._residuals(P, pairs),
            consistent=False,
            note=(f"no complete pairing passed the residual and D5 tests; "
                  f"the P shown matches concrete modes {sorted(done)} "
                  f"exactly (their regions meet their partners' cells), and "
                  f"concrete mode(s) {left} fit no abstraction mode with it "
                  "(each is listed with its best-fitting one)"))


def find_matching(concrete, abstraction, *, rtol=None, tol=None,
                  injective_rtol=None, max_solutions=None,
                  max_pairings=None):
    """Every common P and consistent pairing of a PWA abstraction (D5).

    Searches the pairings ``sigma`` (one abstraction mode per concrete
    mode) for a common injective P that satisfies the matching equations
    of paper eq. (9), label (approximate_relation_ij) (eq. (6),
    paper eq. (6), for a linear abstraction)::

        H_j = C_i P,        P F_j = A_i P + B_i Q_ij,

    and whose admissible pairs (D4, D5: abstraction mode j is active where
    pinv(P) x_1 lies in its region) are the pairs it was solved on.  This
    is an extension beyond the paper, which leaves the choice of the pairs
    to the user; the method (branch and bound over the pairings, ranked by
    residual, pruned by residual and by the D5 geometry) is described in
    the docs, decisions page, "D5a".

    Parameters
    ----------
    concrete : PWASystem
        Concrete system, modes (A_i, B_i, C_i) on regions X_1^i.
    abstraction : PWASystem or control.StateSpace
        Abstraction, modes (F_j, G_j, H_j) on regions X_2^j.
    rtol : float, optional
        Largest accepted relative residual of a pair (default
        ``defaults['matching.rtol']``), as in `~ctrl_pwa.solve_matching`.
    tol : float, optional
        Interior tolerance of the admissible-pair test (default
        ``defaults['polyhedron.interior_rtol']``).
    injective_rtol : float, optional
        P is injective when sigma_min > injective_rtol * sigma_max
        (default ``defaults['matching.injective_rtol']``).
    max_solutions : int, optional
        Stop after this many consistent solutions (default: all).
    max_pairings : int, optional
        Budget: the largest number of partial pairings whose equations are
        solved (default `MAX_SEARCH_PAIRINGS`).  It bounds the run time.

    Returns
    -------
    MatchingSearch
        ``solutions`` (every consistent P and pairs found, with residuals
        and the `~ctrl_pwa.MatchingSolution`), ``closest`` (when none was
        found), the counts ``tried`` and ``pairings`` and whether the
        search was ``complete``.

    Raises
    ------
    DimensionError
        The systems do not fit together.

    See Also
    --------
    match_and_pair : uses this search when its alternation fails.

    Examples
    --------
    Two strips x <= 0 and x >= 0 of a 2-state system whose output is its
    first state, against a 1-state abstraction on the same strips.  The
    output equation alone leaves the second row of P free; the dynamics
    fix it, and the pairs follow the strips:

    >>> import numpy as np, control as ct, ctrl_pwa as cp
    >>> B = [[0.0], [1.0]]
    >>> m0 = ct.ss([[-1.0, 0.0], [0.0, -2.0]], B, [[1.0, 0.0]], 0)
    >>> m1 = ct.ss([[-3.0, 1.0], [0.0, -2.0]], B, [[1.0, 0.0]], 0)
    >>> left, right = ([[-1.0, 0.0]], [0.0]), ([[1.0, 0.0]], [0.0])
    >>> conc = cp.PWASystem([m0, m1], [left, right])
    >>> a0, a1 = ct.ss(-1.0, 1.0, 1.0, 0), ct.ss(-3.0, 1.0, 1.0, 0)
    >>> absys = cp.PWASystem([a0, a1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
    >>> res = cp.find_matching(conc, absys)
    >>> [c.pairs for c in res.solutions], res.complete
    ([[(0, 0), (1, 1)]], True)
    >>> (np.round(res.best.P.ravel(), 12) + 0.0).tolist()
    [1.0, 0.0]
    """
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    check_compatible(con, abs_)
    rtol = float(get_default("matching.rtol", rtol))
    tol = float(get_default("polyhedron.interior_rtol", tol))
    injective_rtol = float(get_default("matching.injective_rtol",
                                       injective_rtol))
    budget = MAX_SEARCH_PAIRINGS if max_pairings is None else max_pairings
    if int(budget) < 1:
        raise PWAError(f"max_pairings must be >= 1, got {max_pairings!r}.")
    if max_solutions is not None and int(max_solutions) < 1:
        raise PWAError(
            f"max_solutions must be >= 1 or None, got {max_solutions!r}.")
    s = _Search(con, abs_, rtol, tol, injective_rtol, int(budget),
                None if max_solutions is None else int(max_solutions)).run()
    sols = sorted(s.solutions.values(),
                  key=lambda c: (c.max_residual, c.pairs))
    complete = s.complete            # before the search for the closest
    closest = None if sols else s.closest()
    return MatchingSearch(solutions=sols, closest=closest, tried=s.tried,
                          pairings=s.pairings, complete=complete, rtol=rtol)


def _match_by_search(con, abs_, rtol, tol, max_pairings, first_error,
                     max_iter):
    """`match_and_pair` after its alternation failed: search the pairings.

    Returns ``(MatchingSolution, PairReport)`` of the best consistent
    solution, or raises `MatchingError` saying what was tried and which
    P and pairing came closest.
    """
    rtol = float(get_default("matching.rtol", rtol))
    tol = float(get_default("polyhedron.interior_rtol", tol))
    res = find_matching(con, abs_, rtol=rtol, tol=tol, max_solutions=1,
                        max_pairings=max_pairings)
    if res.solutions:
        best = res.best
        rep = admissible_pairs(con, abs_, best.P, switching="projected",
                               tol=tol)
        sol = best.solution
        meta = dict(sol.meta)
        meta.update(method="search", tried=res.tried,
                    pairings=res.pairings)
        sol = MatchingSolution(P=sol.P, Q=sol.Q, residuals=sol.residuals,
                               pairs=sol.pairs, exact=sol.exact, meta=meta)
        return sol, rep
    c = res.closest
    budget = MAX_SEARCH_PAIRINGS if max_pairings is None else max_pairings
    wp = c.worst_pair
    if abs_.linear:
        # one abstraction mode: every concrete mode pairs with it, so the
        # search solved the same equations; the first error says it all
        msg = (f"no common P found for the linear abstraction (Theorem 1, "
               f"D3): {first_error} A search over the pairings found no P "
               f"either ({res.tried} solved); the closest P is err.P.")
        raise MatchingError(msg, pair=wp, residual=c.max_residual, P=c.P,
                            pairs=list(c.pairs), search=res,
                            entries=getattr(first_error, "entries", None))
    if res.complete:
        verdict = ("no pairing that gives every concrete mode a partner "
                   "has a common P (every one was solved or discarded by a "
                   "sound test)")
    else:
        verdict = (f"the search was NOT exhaustive (its budget of {budget} "
                   f"pairings or {MAX_SEARCH_CHECKS} checks was used up, or "
                   "a pairing left P undetermined), so a common P may still "
                   "exist")
    msg = (
        f"no common P found for the PWA abstraction (D3, D5). (1) "
        f"Alternating admissible pairs and the matching on them (up to "
        f"{max_iter} rounds) failed: {first_error} (2) A branch-and-bound "
        f"search over pairings (D5a) solved {res.tried} partial and checked "
        f"{res.pairings} complete pairing(s); {verdict}. Closest: pairs "
        f"{c.pairs}, largest relative residual {c.max_residual:.3g} at pair "
        f"{wp} > rtol = {rtol:.3g}; {c.note}. That P is err.P (pairs in "
        f"err.pairs): pass P= to check it, change F_j/H_j so the pairs "
        f"match, or call find_matching() to see every candidate.")
    raise MatchingError(msg, pair=wp, residual=c.max_residual, P=c.P,
                        pairs=list(c.pairs), search=res,
                        entries=getattr(first_error, "entries", None))


def match_and_pair(concrete, abstraction, P=None, *, switching="projected",
                   rtol=None, max_iter=5, tol=None, max_pairings=None):
    """Find P, the admissible pairs and the matching together.

    With D5 the admissible pairs depend on P (through E_cj = E_aj pinv(P))
    and P depends on the pairs (paper eq. (9) is
    solved on the admissible pairs only).  This helper resolves the loop:

    1. With P given: pairs = `admissible_pairs` (P); Q on those pairs.
    2. Without P: start from the minimum-norm solution P_0 of the output
       equations C_i P = H_j of all pairs, then alternate
       pairs_k = admissible_pairs(P_k), P_{k+1} = solve_matching(pairs_k)
       until the pairs stop changing (at most ``max_iter`` rounds).
    3. When that fails (with n > m the output equations leave P free, and
       the start can lead to wrong pairs), `~ctrl_pwa.find_matching`
       searches the pairings by branch and bound (decisions page, D5a)
       and the first consistent solution is used (``sol.meta["method"]``
       is then ``"search"``).  If none exists, the `MatchingError` says
       what was tried, whether the search was exhaustive, and which P and
       pairs came closest (also as ``err.P``, ``err.pairs``,
       ``err.search``).

    For ``switching="own"`` P (and exact Q) come from the projected
    partition as above; Q on the extra "own" pairs is then the
    least-squares solution (``exact=False``), so their residual Delta_ij
    enters the joint B1.

    Parameters
    ----------
    concrete : PWASystem or control.StateSpace
        The concrete system.
    abstraction : control.StateSpace or PWASystem
        The abstraction.
    P : array_like (n, m), optional
        Fix the common map; None solves for it.
    switching : {'projected', 'own'}
        How the abstraction switches (D5).
    rtol : float, optional
        Matching tolerance; default ``defaults['matching.rtol']``.
    max_iter : int
        Most rounds of the pairs/P alternation.
    tol : float, optional
        Interior tolerance of the cells; default
        ``defaults['polyhedron.interior_rtol']``.
    max_pairings : int, keyword-only, optional
        Budget of the search in step 3 (default
        `~ctrl_pwa.relation.matching_search.MAX_SEARCH_PAIRINGS`).

    Returns
    -------
    (MatchingSolution, PairReport)

    Raises
    ------
    MatchingError
        No consistent P was found.

    Examples
    --------
    >>> import control as ct, ctrl_pwa as cp
    >>> m = ct.ss(-1.0, 1.0, 1.0, 0)
    >>> halves = [([[-1.0]], [0.0]), ([[1.0]], [0.0])]
    >>> conc = cp.PWASystem([m, m], halves)
    >>> sol, rep = cp.match_and_pair(conc, cp.PWASystem([m, m], halves))
    >>> sol.pairs, round(float(sol.P[0, 0]), 12)
    ([(0, 0), (1, 1)], 1.0)
    """
    check_switching(switching)
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    check_compatible(con, abs_)
    n, m = con.nstates, abs_.nstates
    if P is not None:
        P = as_P(P, n, m)
        rep = admissible_pairs(con, abs_, P, switching="projected", tol=tol)
        sol = solve_matching(con, abs_, P=P, pairs=rep.pairs, rtol=rtol)
    else:
        try:
            sol, rep = _alternate(con, abs_, rtol, max_iter, tol)
        except MatchingError as err:
            # the alternation can lock onto wrong pairs when C_i P = H_j
            # leaves P free (n > m): search the pairings (D5a)
            sol, rep = _match_by_search(con, abs_, rtol, tol, max_pairings,
                                        err, max_iter)
    if switching == "own":
        rep = admissible_pairs(con, abs_, sol.P, switching="own", tol=tol)
        extra = [pr for pr in rep.pairs if pr not in sol.pairs]
        if extra:
            ls = solve_matching(con, abs_, P=sol.P, pairs=extra, rtol=rtol,
                                exact=False)
            Q = {**sol.Q, **ls.Q}
            res = {**sol.residuals, **ls.residuals}
            sol = MatchingSolution(P=sol.P, Q=Q, residuals=res,
                                   pairs=list(rep.pairs), exact=False,
                                   meta={"exact_pairs": list(sol.pairs)})
    return sol, rep


def _alternate(con, abs_, rtol, max_iter, tol):
    """Alternate pairs_k = admissible_pairs(P_k), P_{k+1} = P(pairs_k) from
    the minimum-norm solution of the output equations of all pairs."""
    n, m = con.nstates, abs_.nstates
    Cs = np.vstack([np.kron(np.eye(m), con.Cs[i])
                    for i in range(con.nmodes) for _ in abs_.Cs])
    hs = np.concatenate([abs_.Cs[j].reshape(-1, order="F")
                         for _ in range(con.nmodes)
                         for j in range(abs_.nmodes)])
    Pk = np.linalg.lstsq(Cs, hs, rcond=None)[0].reshape(
        (n, m), order="F")
    seen = None
    sol = rep = None
    for _ in range(max(1, int(max_iter))):
        rep = admissible_pairs(con, abs_, Pk, switching="projected", tol=tol)
        if not rep.pairs:
            raise MatchingError(
                "no admissible pair for the current P; give P or "
                "check the regions.")
        if rep.pairs == seen:
            break
        sol = solve_matching(con, abs_, pairs=rep.pairs, rtol=rtol)
        seen, Pk = rep.pairs, sol.P
    else:
        rep = admissible_pairs(con, abs_, Pk, switching="projected", tol=tol)
        if rep.pairs != seen:
            raise MatchingError(
                f"the admissible pairs did not settle after {max_iter} "
                "rounds of matching; pass P explicitly.")
    return sol, rep

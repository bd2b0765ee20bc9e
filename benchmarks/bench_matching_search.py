"""Benchmark: finding a common P on random refined partitions (issue 15).

Not a test.  Run with ``python benchmarks/bench_matching_search.py`` from
the repository root (``--count N`` instances, default 50, seeds 0..N-1;
``--profile`` adds a cProfile listing of ``match_and_pair`` over them;
``--hypothesis`` also replays the instances of the property test
``tests/test_matching_search.py::test_refined_partitions_always_matched``).

The instances are built by ``tests/refined_partitions.py`` exactly as
issue 15 describes: n in 2..5, m in 1..2, 2-4 abstraction strips, each
split into 1-2 concrete strips, matched by construction with one common
P.  On every instance it runs, in the same process:

* ``alternation``: the method before issue 15 (``matching_search._alternate``: the
  minimum-norm solution of C_i P = H_j over all pairs, then
  admissible_pairs <-> solve_matching for up to 5 rounds) -- the baseline;
* ``dyn-start``: the same alternation started from the joint
  least-squares solution of ALL matching equations (output and dynamics)
  of all pairs (i, j), one of the ingredients suggested in the issue;
* ``search``: ``find_matching(max_solutions=1)`` alone (D5a);
* ``match_and_pair``: the library (alternation, then the search when it
  fails);
* ``find_matching``: the full search (every solution), to count how many
  consistent solutions exist and what an exhaustive search costs.

A run counts as a success when it returns a P whose pairs equal
``admissible_pairs(P)`` and whose matching residuals (recomputed here in
numpy) are below ``matching.rtol``.  It prints the success rates, the
time per instance (mean and max, ``time.perf_counter``) and, for the
search, the number of partial pairings solved and of complete pairings
checked against D5.
"""

import argparse
import cProfile
import io
import os
import pstats
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
sys.path.insert(0, os.path.join(HERE, ".."))

import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.relation.matching_search import _alternate  # noqa: E402
from ctrl_pwa.relation.pairs import admissible_pairs  # noqa: E402
from ctrl_pwa.relation.matching import _lstsq_joint, solve_matching  # noqa: E402
from ctrl_pwa.relation.modes import mode_data  # noqa: E402
from refined_partitions import (matching_residuals,  # noqa: E402
                                refined_partition)


def _dyn_start(con, abs_, rtol, rounds=5, tol=None):
    tol = cp.get_default("polyhedron.interior_rtol", tol)
    pairs = [(i, j) for i in range(con.nmodes) for j in range(abs_.nmodes)]
    Pk = _lstsq_joint(con, abs_, pairs)[0]
    seen = sol = None
    for _ in range(rounds):
        rep = admissible_pairs(con, abs_, Pk, switching="projected", tol=tol)
        if not rep.pairs:
            raise cp.MatchingError("no admissible pair")
        if rep.pairs == seen:
            return sol
        sol = solve_matching(con, abs_, pairs=rep.pairs, rtol=rtol)
        seen, Pk = rep.pairs, sol.P
    raise cp.MatchingError("did not settle")


def _ok(inst, P, pairs, rtol):
    con, ab = inst["concrete"], inst["abstraction"]
    rep = admissible_pairs(con, ab, P)
    if rep.pairs != list(pairs):
        return False
    res = matching_residuals(con, ab, P, pairs)
    return max(max(v) for v in res.values()) <= rtol


def run(instances, label):
    rtol = cp.get_default("matching.rtol")
    methods = ["alternation", "dyn-start", "search", "match_and_pair",
               "find_matching"]
    stats = {k: dict(ok=0, t=[]) for k in methods}
    tried, pairings, nsol, complete = [], [], [], 0
    for inst in instances:
        con, ab = inst["concrete"], inst["abstraction"]
        cm, am = mode_data(con), mode_data(ab)
        for k in methods:
            t0 = time.perf_counter()
            try:
                if k == "alternation":
                    sol, _ = _alternate(
                        cm, am, rtol, 5,
                        cp.get_default("polyhedron.interior_rtol"))
                    P, pairs = sol.P, sol.pairs
                elif k == "dyn-start":
                    sol = _dyn_start(cm, am, rtol)
                    P, pairs = sol.P, sol.pairs
                elif k == "search":
                    res = cp.find_matching(con, ab, max_solutions=1)
                    if not res.solutions:
                        raise cp.MatchingError("none")
                    P, pairs = res.best.P, res.best.pairs
                elif k == "match_and_pair":
                    sol, _ = cp.match_and_pair(con, ab)
                    P, pairs = sol.P, sol.pairs
                else:
                    res = cp.find_matching(con, ab)
                    tried.append(res.tried)
                    pairings.append(res.pairings)
                    nsol.append(len(res.solutions))
                    complete += res.complete
                    if not res.solutions:
                        raise cp.MatchingError("none")
                    P, pairs = res.best.P, res.best.pairs
                good = True
            except cp.MatchingError:
                good = False
            stats[k]["t"].append(time.perf_counter() - t0)
            if good:
                stats[k]["ok"] += bool(_ok(inst, P, pairs, rtol))
    N = len(instances)
    print(f"\n== {label}: {N} instances "
          f"(n in {sorted({i['n'] for i in instances})}, m in "
          f"{sorted({i['m'] for i in instances})}, concrete modes "
          f"{min(len(i['pairs']) for i in instances)}-"
          f"{max(len(i['pairs']) for i in instances)})")
    base = np.mean(stats["alternation"]["t"])
    for k in methods:
        t = np.array(stats[k]["t"])
        print(f"{k:15s} success {stats[k]['ok']:3d}/{N} "
              f"({100 * stats[k]['ok'] / N:5.1f} %)   time/instance mean "
              f"{1e3 * t.mean():7.1f} ms  max {1e3 * t.max():7.1f} ms  "
              f"ratio to alternation {t.mean() / base:5.2f}")
    print(f"find_matching (exhaustive): partial pairings solved mean "
          f"{np.mean(tried):.1f} max {max(tried)}; complete pairings checked "
          f"mean {np.mean(pairings):.2f} max {max(pairings)}; consistent "
          f"solutions per instance {sorted(set(nsol))}; complete searches "
          f"{complete}/{N}")


def hypothesis_instances():
    """The instances drawn by the property test (same function, so the
    derandomized "ci" profile draws the same seeds)."""
    import conftest  # noqa: F401  (registers and loads the "ci" profile)
    import test_matching_search as tms
    seen = []
    orig = tms.refined_partition

    def record(seed, **kw):
        inst = orig(seed, **kw)
        seen.append(inst)
        return inst
    tms.refined_partition = record
    try:
        tms.test_refined_partitions_always_matched()
    finally:
        tms.refined_partition = orig
    return seen


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=50)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--hypothesis", action="store_true")
    args = ap.parse_args()
    instances = [refined_partition(s) for s in range(args.count)]
    run(instances, f"seeds 0..{args.count - 1}")
    if args.hypothesis:
        run(hypothesis_instances(), "property-test instances")
    if args.profile:
        pr = cProfile.Profile()
        pr.enable()
        for inst in instances:
            cp.match_and_pair(inst["concrete"], inst["abstraction"])
        pr.disable()
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats("cumulative").print_stats(15)
        print(s.getvalue())


if __name__ == "__main__":
    main()

"""The independent certificate check shared by the tests.

`independent_check` re-derives the LMIs (L1)-(L3) of paper eqs. (14),
(15), (25), (26) from the raw joint matrices
(A', C', Ebar, not ctrl_pwa's `lmi_matrices`) and checks the
certificate's numbers with eigenvalues computed here, not by
`Certificate.verify`.

A certificate of a badly scaled problem (issue 8, defect 7) has an M whose
entries span many orders of magnitude; there a strict inequality X > 0 can
be below the resolution of the eigenvalues of X itself.  Each LMI then
passes if it holds for X or for the congruent D X D with the Jacobi
scaling D = diag(X_kk)^(-1/2) (same inertia, Sylvester's law; computed
here, independently of the certificate's own balancing).

U, W >= 0 is not asserted: certify projects them onto the nonnegative
orthant, so it cannot fail for its certificates; that `verify` rejects a
negative entry is tested by tampering (test_certificate.py).
"""

import numpy as np


def _jacobi(X):
    d = np.diag(X)
    if np.any(d <= 0):
        return None
    s = 1.0 / np.sqrt(d)
    return X * s[:, None] * s[None, :]


def _eig_min(X, scaled):
    X = 0.5 * (X + X.T)
    if scaled:
        X = _jacobi(X)
        if X is None:
            return -np.inf
    return float(np.linalg.eigvalsh(X).min())


def _holds(X, tol, scale, strict=False):
    """X >= -tol * scale (or X > 0 when strict), for X or D X D."""
    for scaled in (False, True):
        e = _eig_min(X, scaled)
        sc = 1.0 if scaled else scale(X)
        if (e > 0) if strict else (e >= -tol * sc):
            return True
    return False


#: How the tolerance of (L1), (L3) is scaled: by the term itself
#: (max(1, max|X|)), by M (max(1, max|M|)) or not at all.
SCALES = ("term", "M", "none")


def independent_check(cert, joints, tol=1e-9, scale="term"):
    """Assert (L1)-(L3) and the structure (symmetry, m, common M) of
    ``cert`` for ``joints`` (a list or dict of JointSystem)."""
    joints = list(joints.values()) if isinstance(joints, dict) \
        else list(joints)
    jd = {J.pair: J for J in joints}
    assert set(cert.pairs) == set(jd)
    lifted_any = any(not J.is_cone for J in joints)
    pair_lam = getattr(cert, "pair_lam", None)
    if pair_lam is not None:           # per-pair rates: lam is their min
        assert set(pair_lam) == set(cert.pairs)
        assert all(v > 0 for v in pair_lam.values())
        assert cert.lam <= min(pair_lam.values())
    for p in cert.pairs:
        J = jd[p]
        N = J.N
        lam_p = cert.lam if pair_lam is None else pair_lam[p]
        M = np.asarray(cert.M[p])
        assert np.array_equal(M, M.T)
        # the form the LMIs take: lifted on every pair when one cell is
        # affine (the monolithic convention), or the reduced form, which
        # is sound on an affine cell only when no multiplier touches a row
        # with an affine part (checked below; constraint generation, which
        # certify falls back on, may state a cell that way)
        lifted = (lifted_any if cert.structure == "common"
                  else not J.is_cone)
        if lifted and not cert.lifted[p]:
            lifted = False
            aff = np.asarray(J.Ebar, float)[:, N] != 0.0
            for X in (np.asarray(cert.U[p]), np.asarray(cert.W[p])):
                assert not np.any(X[aff, :]) and not np.any(X[:, aff]), (
                    p, "multiplier on an affine row of a reduced pair")
        if lifted:
            Mb = np.zeros((N + 1, N + 1))
            Mb[:N, :N] = M
            Mb[N, N] = cert.m[p]
            A = np.zeros((N + 1, N + 1))
            A[:N, :N] = J.A_prime
            C = np.hstack([J.C_prime, np.zeros((J.C_prime.shape[0], 1))])
            E = J.Ebar
            lamb = np.diag([lam_p] * N + [0.0])
            assert cert.m[p] > 0
        else:
            Mb, A, C, E = M, J.A_prime, J.C_prime, J.Ebar[:, :N]
            lamb = lam_p * np.eye(N)
            assert cert.m[p] == 0.0
        assert np.array_equal(cert.Mbar(p), Mb)
        U, W = np.asarray(cert.U[p]), np.asarray(cert.W[p])
        assert U.shape == W.shape == (E.shape[0], E.shape[0])
        assert np.array_equal(U, U.T) and np.array_equal(W, W.T)
        sc = {"term": lambda X: max(1.0, np.abs(X).max()),
              "M": lambda X: max(1.0, np.abs(Mb).max()),
              "none": lambda X: 1.0}[scale]
        X1 = Mb - C.T @ C
        X2 = Mb - E.T @ U @ E
        X3 = A.T @ Mb + Mb @ A + E.T @ W @ E + lamb @ Mb
        assert _holds(X1, tol, sc), (p, "L1")
        assert _holds(X2, tol, sc, strict=True), (p, "L2")
        assert _holds(-X3, tol, sc), (p, "L3")
    if cert.structure == "common":
        Ms = [np.asarray(cert.M[p]) for p in cert.pairs]
        assert all(np.array_equal(Ms[0], X) for X in Ms)
        assert len({cert.m[p] for p in cert.pairs}) == 1


def certify_objective(cert):
    """The certify objective recomputed here from the joint matrices:
    (tau + 1e-6 wscale tr(M)/N) / wscale, tau = max_p sum_k w_k^2
    lambda_max(B_k' M B_k) + (lam/2)^2 m (shared by the
    constraint-generation tests and benchmarks/bench_scale.py)."""
    taus, ws = [], []
    for p in cert.pairs:
        J = cert.joints[p]
        M = cert.M[p]
        tp = 0.0
        for B, w in ((J.B2, cert.ubar_sup), (J.C_c, J.c_bound),
                     (J.B1, cert.x2_sup)):
            B = np.asarray(B, float)
            if w > 0 and np.abs(B).max() > 0:
                tp += w ** 2 * np.linalg.eigvalsh(B.T @ M @ B).max()
                ws.append(w ** 2 * np.linalg.norm(B, 2) ** 2)
        tp += (cert.lam / 2) ** 2 * cert.m[p] if cert.lifted[p] else 0.0
        taus.append(tp)
    M = cert.M[cert.pairs[0]]
    return (max(taus) + 1e-6 * max(ws) * np.trace(M) / M.shape[0]) / max(ws)


def forged_M(M0, n):
    """The forged M of issue 19, item 2: M = M0 - (1 - 1e-4) M0 u u' M0 /
    (u' M0 u) + 1e12 w w' (u the first x~ coordinate, w the first x_2
    coordinate, n = dim x~): lambda_min(M - C'C) = -1, yet inside verify's
    float tolerance 1e-9 ||M||.  Exactly symmetric (upper triangle
    mirrored)."""
    N = M0.shape[0]
    u, w = np.zeros(N), np.zeros(N)
    u[0], w[n] = 1.0, 1.0
    M = (M0 - (1 - 1e-4) * np.outer(M0 @ u, M0 @ u) / (u @ M0 @ u)
         + 1e12 * np.outer(w, w))
    return np.triu(M) + np.triu(M, 1).T

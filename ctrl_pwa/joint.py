"""The joint system of a pair (i, j): the error state omega = [x~; x_2].

Paper eqs. (entire_system), (entire_under_In) and (entire_under_In_ij),
with the cell bounding of eqs. (entire_system_partition_1) and
(partition_ij).  The matrices are derived, not copied from the typeset
blocks (design decision D2): with the interface (In_ij),

    x~'  = (A_i + B_i K_i) x~ + (B_i R_ij - P G_j)(L_j x_2 + u~_2)
           + Delta_ij x_2 + c_i
    x_2' = (F_j + G_j L_j) x_2 + G_j u~_2

where Delta_ij = A_i P + B_i Q_ij - P F_j is the matching residual (zero
when the matching equations (approximate_relation_ij) hold exactly).
"""

from dataclasses import dataclass, field

import numpy as np

from .polyhedron import Polyhedron

__all__ = ["JointSystem"]


@dataclass(frozen=True, eq=False)
class JointSystem:
    """Joint system of the pair ``(i, j)`` (paper eq. (entire_under_In_ij)).

    With N = n + m and omega_bar = [omega; 1]:

        omega'  = A' omega + B'_1 x_2 + B'_2 u~_2 + C_c c
        e       = C' omega
        cell    : Ebar @ omega_bar >= 0          (D4)

    Attributes
    ----------
    pair : tuple of int
        ``(i, j)``, 0-based concrete and abstraction mode.
    n, m : int
        Concrete and abstraction state dimensions.
    A_prime : ndarray (N, N)
        blkdiag(A_i + B_i K_i, F_j + G_j L_j).
    B1 : ndarray (N, m)
        B'_1 = [(B_i R_ij - P G_j) L_j + Delta_ij; 0].
    B2 : ndarray (N, q)
        B'_2 = [B_i R_ij - P G_j; G_j].
    C_prime : ndarray (k, N)
        [C_i, 0].
    Ebar : ndarray (b, N + 1)
        Cell bounding acting on omega_bar (rows >= 0 inside the cell).
    Delta : ndarray (n, m)
        Matching residual A_i P + B_i Q_ij - P F_j.
    c_bound : float
        Bound on ||c_i(t)|| = ||offset_i + w(t)|| (Euclidean, D8).
    """

    pair: tuple
    n: int
    m: int
    A_prime: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C_prime: np.ndarray
    Ebar: np.ndarray
    Delta: np.ndarray
    c_bound: float
    meta: dict = field(default_factory=dict)

    @property
    def N(self):
        """Dimension of omega, n + m."""
        return self.n + self.m

    @property
    def is_cone(self):
        """True when the cell is a cone (the paper's I_0): no affine row
        and column is needed (D7)."""
        return bool(np.all(self.Ebar[:, -1] == 0))

    @property
    def C_c(self):
        """How c enters omega': [I_n; 0], shape (N, n)."""
        return np.vstack([np.eye(self.n), np.zeros((self.m, self.n))])

    @property
    def cell(self):
        """The cell Omega_ij as a `Polyhedron` in omega-space."""
        return Polyhedron(self.Ebar[:, :-1], -self.Ebar[:, -1], dim=self.N)

    def _bar(self, X, rows_extra=1):
        return np.vstack([X, np.zeros((1, X.shape[1]))])

    @property
    def Abar(self):
        """Abar = blkdiag(A', 0), shape (N+1, N+1)."""
        out = np.zeros((self.N + 1, self.N + 1))
        out[:self.N, :self.N] = self.A_prime
        return out

    @property
    def B1bar(self):
        """B1bar = [B'_1; 0], shape (N+1, m)."""
        return self._bar(self.B1)

    @property
    def B2bar(self):
        """B2bar = [B'_2; 0], shape (N+1, q)."""
        return self._bar(self.B2)

    @property
    def C_c_bar(self):
        """[C_c; 0], shape (N+1, n)."""
        return self._bar(self.C_c)

    @property
    def Cbar(self):
        """Cbar = [C', 0], shape (k, N+1)."""
        return np.hstack([self.C_prime, np.zeros((self.C_prime.shape[0], 1))])

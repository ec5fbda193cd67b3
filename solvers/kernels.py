"""The paper GA's and PSO's per-generation arithmetic as compiled numba kernels.

Both solvers spend most of their own time (outside the objective) in a few dozen small
numpy operations per generation on a 30 x d population. These kernels do the same
arithmetic in one scalar loop, operation for operation and in numpy's order, so that a
run gives the same records bit for bit as the numpy code of `paper_ga` and `paper_pso`,
which stays as the fallback (numba missing, ``PKMBENCH_NO_NUMBA=1``) and as the test
oracle. The random numbers are drawn by the solvers, from the run's Generator, in the
same stream order as their numpy code; powers (``delta``) are taken by numpy too.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ga_offspring", "pso_move", "warm"]


@njit(cache=True)
def ga_offspring(pop, order, cum, u, var, up, delta, lb, ub, p_cross, p_mut, kids):  # pragma: no cover
    """One GA generation's children into ``kids`` (see `paper_ga.PaperGA` for the operators).

    ``u`` holds 3n uniforms: selection (n), crossover weights r (n/2), crossover draws
    (n/2), mutation draws (n). ``var``, ``up`` and ``delta`` (n each) are the mutated
    variable, the direction draw and the step factor of each child.
    """
    n, d = pop.shape
    h = n // 2
    for k in range(h):
        i1 = order[np.searchsorted(cum, u[2 * k])]  # normalized geometric ranking selection
        i2 = order[np.searchsorted(cum, u[2 * k + 1])]
        r = u[n + k]
        cross = u[n + h + k] < p_cross
        for j in range(d):
            a = pop[i1, j]
            b = pop[i2, j]
            if cross:  # arithmetic crossover
                kids[2 * k, j] = r * a + (1.0 - r) * b
                kids[2 * k + 1, j] = (1.0 - r) * a + r * b
            else:
                kids[2 * k, j] = a
                kids[2 * k + 1, j] = b
    for i in range(n):
        if u[2 * n + i] < p_mut:  # non-uniform mutation of one variable
            j = var[i]
            x = kids[i, j]
            if up[i] < 0.5:
                kids[i, j] = x + (ub[j] - x) * delta[i]
            else:
                kids[i, j] = x - (x - lb[j]) * delta[i]
        for j in range(d):  # np.clip(kids, lb, ub)
            kids[i, j] = min(max(kids[i, j], lb[j]), ub[j])


@njit(cache=True)
def pso_move(X, V, P, g, r, w, c1, c2, span, lb, ub):  # pragma: no cover
    """One PSO step in place: velocities (eq. 1, clamped to +-span), positions (eq. 2, clamped).

    ``r`` holds the 2 n d uniforms of r1 and r2 (row-major, as ``rng.random((n, d))``
    twice); ``g`` is the global best's row of ``P``. A coordinate that left the box
    is put on the bound and its velocity set to zero.
    """
    n, d = X.shape
    nd = n * d
    for i in range(n):
        for j in range(d):
            x = X[i, j]
            vel = w * V[i, j] + c1 * r[i * d + j] * (P[i, j] - x) + c2 * r[nd + i * d + j] * (P[g, j] - x)
            vel = min(max(vel, -span[j]), span[j])
            x = x + vel
            if x < lb[j] or x > ub[j]:
                vel = 0.0
            X[i, j] = min(max(x, lb[j]), ub[j])
            V[i, j] = vel


def warm() -> None:
    """Compile (or load from numba's cache) both kernels on a two-design input."""
    lb, ub = np.zeros(2), np.ones(2)
    lb.flags.writeable = ub.flags.writeable = False  # as a problem's bounds: numba types them apart
    pop, kids = np.full((2, 2), 0.5), np.empty((2, 2))
    ga_offspring(pop, np.arange(2), np.array([0.5, 1.0]), np.full(6, 0.25), np.zeros(2, dtype=np.int64),
                 np.full(2, 0.25), np.full(2, 0.1), lb, ub, 0.8, 0.08, kids)
    pso_move(pop, np.zeros((2, 2)), kids, 0, np.full(8, 0.5), 0.9, 2.0, 2.0, ub - lb, lb, ub)

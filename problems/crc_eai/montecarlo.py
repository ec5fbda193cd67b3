"""Monte Carlo pose-error simulation of the paper's section 5.4 (Fig. 8)."""

from __future__ import annotations

import numpy as np

from .model import PHI, Errors, home_z

__all__ = ["pose_error_matrices", "simulate"]


def _ball(rng: np.random.Generator, n: int, k: int, radius: float) -> np.ndarray:
    """n x k points uniform in the ball of ``radius`` in R^3, shape (n, 3k)."""
    v = rng.standard_normal((n, k, 3))
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    r = radius * rng.random((n, k, 1)) ** (1.0 / 3.0)
    return (v * r).reshape(n, 3 * k)


def pose_error_matrices(x, offsets: np.ndarray, S: float) -> np.ndarray:
    """E = pinv(J) [I | J1 | J2 | J2 | J3 | J3] at every point, shape (P, 6, 42); lengths x S."""
    alpha, a, b, l = float(x[0]), x[1] * S, x[2] * S, x[3] * S
    z0 = float(home_z(np.array(a), np.array(b), np.array(l)))
    P = len(offsets)
    p = np.column_stack([offsets[:, 0] * S, offsets[:, 1] * S, z0 + offsets[:, 2] * S])
    u = np.stack([np.cos(PHI), np.sin(PHI), np.zeros(3)], axis=1)        # (3 limbs, 3)
    c = np.stack([-np.sin(PHI), np.cos(PHI), np.zeros(3)], axis=1)
    t = -(np.cos(alpha) * u + np.sin(alpha) * np.array([0.0, 0.0, 1.0]))
    s = -(p @ c.T)                                                          # (P, 3)
    B = p[:, None, :] + b * u[None] + s[..., None] * c[None]               # (P, 3, 3)
    w = B - a * u[None]
    wt = np.einsum("pij,ij->pi", w, t)
    disc = wt ** 2 - np.einsum("pij,pij->pi", w, w) + l * l
    if np.any(disc <= 0):
        raise ValueError("design is not reachable at every evaluation point")
    sq = np.sqrt(disc)
    d = np.where(np.abs(wt - sq) <= np.abs(wt + sq), wt - sq, wt + sq)
    k = (w - d[..., None] * t[None]) / l
    kt = np.einsum("pij,ij->pi", k, t)
    bi = b * u[None] + s[..., None] * c[None]
    J = np.concatenate([k, np.cross(bi, k)], axis=2) / kt[..., None]       # (P, 3, 6)
    J1 = np.zeros((P, 3, 3))
    J2 = np.zeros((P, 3, 9))
    for i in range(3):  # the three limbs' blocks (not a loop over points)
        J1[:, i, i] = 1.0 / kt[:, i]
        J2[:, i, 3 * i:3 * i + 3] = k[:, i] / kt[:, i, None]
    G = np.concatenate([np.broadcast_to(np.eye(3), (P, 3, 3)), J1, J2, J2, -J2, -J2], axis=2)
    return np.linalg.pinv(J) @ G


def simulate(x, offsets: np.ndarray, S: float = 100.0, n: int = 10_000,
             rng: np.random.Generator | None = None, errors: Errors = Errors()) -> dict[str, float]:
    """Mean over ``n`` error sets of the maximum (over points) position and orientation error.

    dq_i and dl_i are uniform in +-max, the 3-vectors da_i, dd_i, db'_i, ds_i uniform in
    balls of their max radius; lengths in mm with S in mm.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    E = pose_error_matrices(x, offsets, S)                                  # (P, 6, 42)
    de = np.hstack([
        rng.uniform(-errors.dq, errors.dq, (n, 3)), rng.uniform(-errors.dl, errors.dl, (n, 3)),
        _ball(rng, n, 3, errors.da), _ball(rng, n, 3, errors.dd),
        _ball(rng, n, 3, errors.db), _ball(rng, n, 3, errors.ds),
    ])                                                                      # (n, 42)
    dX = np.einsum("pij,nj->npi", E, de)                                    # (n, P, 6)
    dp = np.linalg.norm(dX[..., :3], axis=2).max(axis=1)
    dth = np.linalg.norm(dX[..., 3:], axis=2).max(axis=1)
    return {"mean_max_dp_mm": float(dp.mean()), "mean_max_dtheta_rad": float(dth.mean()),
            "std_max_dp_mm": float(dp.std(ddof=1)), "std_max_dtheta_rad": float(dth.std(ddof=1)),
            "n": n, "dp": dp, "dtheta": dth}

"""The 3-CRC error model of ``crc-eai-spec.md``, vectorized over designs and points.

Everything is in units of the stroke S (= d_max) except the error maxima (mm),
which only enter through ``q`` and ``E2``, so the objective is invariant to S.

Two reductions keep this fast and free of per-point SVDs:

* Limb i at platform position p is limb 0 at ``R(-phi_i) p``. In limb 0's frame
  u = x, c = y, and the leg vector k has no y component, so each limb needs a
  handful of scalar arrays.
* The nonzero singular values of the 6x42 matrix Ebar are ``1/sqrt(lambda)`` for
  the eigenvalues lambda of the symmetric 3x3 ``B = D G D``, where ``G`` is the Gram
  matrix of the homogenised Jacobian rows ``h_i = [k_i, (b_i x k_i)/b]`` (before the
  1/kt_i scaling) and ``D = diag(1/sqrt(q^2 kt_i^2 + E2))``. (This is the spec's
  ``M^(1/2) (J_h J_h^T)^(-1) M^(1/2)``, inverted, with the kt_i factors cancelled.)
  Its eigenvalues come in closed form (the trigonometric method), elementwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PHI", "Errors", "PointResult", "evaluate_points", "eigvals_sym3", "home_z",
           "TAU", "SINGULAR_RATIO"]

PHI = np.deg2rad([0.0, 120.0, 240.0])
_C = np.cos(PHI)[:, None, None]
_S = np.sin(PHI)[:, None, None]
_C120 = -0.5
_S120 = np.sqrt(3.0) / 2.0
#: margin (in S^2 or S) by which a strict inequality must hold: the boundary is infeasible
TAU = 1e-12
#: lambda_min / lambda_max below this is a singular J_h J_h^T (condition number > 1e6)
SINGULAR_RATIO = 1e-12


@dataclass(frozen=True)
class Errors:
    """Maximum error values of the paper's Table I (mm)."""

    dq: float = 0.2
    dl: float = 0.5
    da: float = 0.5
    dd: float = 0.5
    db: float = 0.5
    ds: float = 0.5

    @property
    def E2(self) -> float:
        return self.dl ** 2 + self.da ** 2 + self.dd ** 2 + self.db ** 2 + self.ds ** 2


@dataclass
class PointResult:
    """Per design and point (arrays of shape (n, P), per-limb ones (3, n, P))."""

    lam: np.ndarray        # (3, n, P) eigenvalues of B, descending (sigma = 1/sqrt(lam), ascending)
    violation: np.ndarray  # (n, P) >= 0, 0 exactly when the point is feasible
    d: np.ndarray          # (3, n, P) actuator displacements (S units)
    s: np.ndarray          # (3, n, P) C-joint strokes (S units)

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    @property
    def eta1(self) -> np.ndarray:
        """Largest singular value of Ebar (mm)."""
        return 1.0 / np.sqrt(self.lam[2])

    @property
    def eta2(self) -> np.ndarray:
        """Condition number of Ebar."""
        return np.sqrt(self.lam[0] / self.lam[2])

    def sigma(self) -> np.ndarray:
        """All three singular values, descending, (3, n, P)."""
        return 1.0 / np.sqrt(self.lam[::-1])


def home_z(a: np.ndarray, b: np.ndarray, l: np.ndarray) -> np.ndarray:
    """Home height z0 = -sqrt(l^2 - (a-b)^2), clamped at 0 where there is no home."""
    return -np.sqrt(np.maximum(l * l - (a - b) ** 2, 0.0))


def eigvals_sym3(b00, b11, b22, b01, b02, b12):
    """Eigenvalues (descending) of symmetric 3x3 matrices given elementwise, closed form."""
    q = (b00 + b11 + b22) / 3.0
    a00, a11, a22 = b00 - q, b11 - q, b22 - q
    p1 = b01 * b01 + b02 * b02 + b12 * b12
    p = np.sqrt((a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * p1) / 6.0)
    det = (a00 * (a11 * a22 - b12 * b12) - b01 * (b01 * a22 - b12 * b02)
           + b02 * (b01 * b12 - a11 * b02))
    p_safe = np.where(p > 0.0, p, 1.0)
    r = np.clip(det / (2.0 * p_safe ** 3), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    lmax = q + 2.0 * p * np.cos(phi)
    lmin = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    lmid = 3.0 * q - lmax - lmin
    return lmax, lmid, lmin


def evaluate_points(alpha, a, b, l, px, py, pz, s_max, errors: Errors = Errors()) -> PointResult:
    """The EAI ingredients for designs (shape (n, 1)) at points (shape (n, P) or (1, P)).

    Lengths in S units; ``s_max`` (n, 1) in S units. No Python loop over designs,
    points or limbs; no NaN and no floating-point warnings, whatever the input.
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    # the point in each limb's frame: (3, n, P)
    xr = _C * px + _S * py
    s = -(_C * py - _S * px)            # s_i = -c_i . p
    wx = xr + (b - a)                   # w = B_i - A_i = (wx, 0, wz) in the limb frame
    wz = pz
    wt = -(ca * wx + sa * wz)           # w . t
    ww = wx * wx + wz * wz
    l2 = l * l
    disc = wt * wt - ww + l2
    sq = np.sqrt(np.maximum(disc, 0.0))
    sg = np.where(wt >= 0.0, 1.0, -1.0)
    den = wt + sg * sq                  # root of smaller |d|, without cancellation
    d = np.where(den != 0.0, (ww - l2) / np.where(den != 0.0, den, 1.0), 0.0)
    kx = (wx + d * ca) / l
    kz = (wz + d * sa) / l
    kt = sg * sq / l                    # k . t
    # h = [k, m], m = (b_i x k_i) / b in the limb frame; k_y = 0
    sb = s / b
    mx, my, mz = sb * kz, -kz, -sb * kx
    # Gram matrix of the world-frame h_i: rotations by +-120 deg between limbs
    def cross_term(i: int, j: int, sin_d: float) -> np.ndarray:
        kk = _C120 * kx[i] * kx[j] + kz[i] * kz[j]
        mm = (_C120 * (mx[i] * mx[j] + my[i] * my[j]) + sin_d * (my[i] * mx[j] - mx[i] * my[j])
              + mz[i] * mz[j])
        return kk + mm
    g_diag = kx * kx + kz * kz + mx * mx + my * my + mz * mz
    g01 = cross_term(0, 1, _S120)
    g02 = cross_term(0, 2, -_S120)
    g12 = cross_term(1, 2, _S120)
    dd = 1.0 / np.sqrt(errors.dq ** 2 * kt * kt + errors.E2)
    lam = np.stack(eigvals_sym3(g_diag[0] * dd[0] ** 2, g_diag[1] * dd[1] ** 2,
                                g_diag[2] * dd[2] ** 2, g01 * dd[0] * dd[1],
                                g02 * dd[0] * dd[2], g12 * dd[1] * dd[2]))
    # violations, summed over limbs: reachability (also kt != 0), strokes, singularity
    viol = (np.maximum(TAU - disc, 0.0) + np.maximum(np.abs(d) - 1.0, 0.0)
            + np.maximum(np.abs(s) - s_max, 0.0)).sum(axis=0)
    lam_max_safe = np.where(lam[0] > 0.0, lam[0], 1.0)
    viol = viol + np.maximum(SINGULAR_RATIO - lam[2] / lam_max_safe, 0.0)
    return PointResult(lam=lam, violation=viol, d=d, s=np.broadcast_to(s, d.shape))

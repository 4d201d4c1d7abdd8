"""
Stick-slip friction that really sticks, integrable at 1 ms: a set-valued law solved each step.

Plain numpy (no ROS, no PyBullet). A drive with breakaway torque ``F_s``, sliding Coulomb
friction ``F_c <= F_s`` and Stribeck velocity ``v_s`` resists with the torque ``lam``::

    lam = F(v) sgn(v)            while the joint moves (v != 0),
    |lam| <= F_s                 while it sticks (v = 0),
    F(v) = F_c + (F_s - F_c) exp(-(v / v_s)**2)

(plus the viscous term, which :mod:`exo_sim.plant` keeps in its linear part). A smooth law
such as ``F_c tanh(v / v_eps)`` cannot hold a joint: under a constant load below ``F_c`` it
creeps at ``v_eps atanh(load / F_c)``. This one holds it exactly.

Per step the plant solves, for the accelerations ``x`` (backward Euler: the friction acts at
the end-of-step velocity ``v = v0 + dt x``)::

    H x + lam = r,   H = M + diag(J_r) + dt diag(b)   (symmetric positive definite),

with ``lam`` in the set above for the stick-slip joints and 0 for the others. The friction
level ``F`` is taken at the start-of-step velocity ``v0`` (explicit in the Stribeck curve,
implicit in the direction and the sticking), which makes the step a convex problem with a
unique solution: minimise ``0.5 x.H.x - r.x + sum F_i |v0_i + dt x_i| / dt``.

:func:`solve_stick_slip` finds it with an active set (which joints stick, which way the others
slide), warm-started from the previous step's, so a step usually costs one linear solve; when
the active set does not settle, projected Gauss-Seidel on the friction torques finishes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ['stribeck_level', 'StickSlipSolution', 'solve_stick_slip']

#: Active-set iterations before projected Gauss-Seidel takes over.
ACTIVE_SET_ITERATIONS = 12
#: Projected Gauss-Seidel: sweeps and the velocity tolerance (rad/s) of its stopping test.
PGS_SWEEPS = 500
PGS_TOLERANCE = 1e-12


def stribeck_level(v, breakaway, sliding, stribeck_velocity) -> np.ndarray:
    """
    Friction level ``F(v) = F_c + (F_s - F_c) exp(-(v / v_s)**2)`` (N m), >= 0.

    Parameters
    ----------
    v : array_like
        Joint velocities (rad/s).
    breakaway, sliding, stribeck_velocity : array_like
        ``F_s`` and ``F_c`` (N m, ``F_s >= F_c >= 0``) and ``v_s`` (rad/s, > 0).

    """
    v = np.asarray(v, dtype=float)
    x = v / stribeck_velocity
    return sliding + (np.asarray(breakaway) - sliding) * np.exp(-x * x)


class StickSlipSolution(NamedTuple):
    """One step's solution: accelerations, friction torques, which joints stick, how found."""

    x: np.ndarray        # accelerations, all joints
    lam: np.ndarray      # friction torques of the stick-slip joints (their order)
    stuck: np.ndarray    # bool, per stick-slip joint
    sign: np.ndarray     # sliding direction per stick-slip joint (0 where stuck)
    iterations: int      # active-set iterations (PGS sweeps added when it was needed)


def _solve_active(h, r, v0, dt, idx, level, stuck, sign):
    """Accelerations for a given active set: stuck joints at v = 0, the others sliding."""
    n = len(r)
    lam_full = np.zeros(n)
    sliding = ~stuck
    lam_full[idx[sliding]] = level[sliding] * sign[sliding]
    x = np.empty(n)
    fixed = idx[stuck]
    if fixed.size == 0:
        x[:] = np.linalg.solve(h, r - lam_full)
        return x
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    x[fixed] = -v0[fixed] / dt
    rhs = r[free] - lam_full[free] - h[np.ix_(free, fixed)] @ x[fixed]
    x[free] = np.linalg.solve(h[np.ix_(free, free)], rhs)
    return x


def _pgs(h, r, v0, dt, idx, level, lam):
    """Projected Gauss-Seidel on the friction torques ``lam`` (box ``[-level, level]``)."""
    w = np.linalg.inv(h)
    w_cc = w[np.ix_(idx, idx)]
    free_v = v0[idx] + dt * (w[idx] @ r)        # end velocities without friction
    sweeps = 0
    for sweeps in range(1, PGS_SWEEPS + 1):
        worst = 0.0
        for i in range(len(idx)):
            v_i = free_v[i] - dt * (w_cc[i] @ lam)
            new = lam[i] + v_i / (dt * w_cc[i, i])
            new = min(max(new, -level[i]), level[i])
            worst = max(worst, abs(new - lam[i]) * dt * w_cc[i, i])
            lam[i] = new
        if worst <= PGS_TOLERANCE:
            break
    lam_full = np.zeros(len(r))
    lam_full[idx] = lam
    return np.linalg.solve(h, r - lam_full), lam, sweeps


def solve_stick_slip(h, r, v0, dt, idx, level, stuck=None, sign=None) -> StickSlipSolution:
    """
    Solve one backward-Euler step with stick-slip friction on the joints ``idx``.

    Parameters
    ----------
    h : ndarray, shape (n, n)
        ``M + diag(J_r) + dt diag(b)``, symmetric positive definite.
    r : ndarray, shape (n,)
        Right-hand side: torques minus bias, springs and ``b v0``.
    v0 : ndarray, shape (n,)
        Start-of-step velocities (rad/s).
    dt : float
        Step (s).
    idx : ndarray of int
        The stick-slip joints (indices into the n joints).
    level : ndarray
        Their friction levels ``F`` (N m, :func:`stribeck_level` at ``v0``).
    stuck, sign : ndarray, optional
        The previous step's active set (warm start): which stick, which way the others slide.
        Default: those at rest stick, the others slide the way they move.

    Returns
    -------
    StickSlipSolution
        Satisfies ``h x + lam = r`` (``lam`` placed at ``idx``); a stuck joint ends the step at
        rest with ``|lam| <= F``; a sliding one moves in the direction of ``lam`` with
        ``|lam| = F``.

    """
    idx = np.asarray(idx, dtype=int)
    v0c = v0[idx]
    if stuck is None:
        stuck = v0c == 0.0
    stuck = np.array(stuck, dtype=bool)
    if sign is None:
        sign = np.sign(v0c)
    sign = np.where(stuck, 0.0, np.asarray(sign, dtype=float))
    # a sliding joint needs a direction: that of its velocity, else forwards (fixed below)
    sign = np.where(~stuck & (sign == 0.0), np.where(v0c < 0.0, -1.0, 1.0), sign)
    tol = 1e-12 * (1.0 + np.abs(level))
    x = None
    for iteration in range(1, ACTIVE_SET_ITERATIONS + 1):
        x = _solve_active(h, r, v0, dt, idx, level, stuck, sign)
        v = v0c + dt * x[idx]
        hold = r[idx] - h[idx] @ x          # friction torques (sliding: level * sign)
        release = stuck & (np.abs(hold) > level + tol)
        reverse = ~stuck & (sign * v < 0.0) & (level > 0.0)
        if not release.any() and not reverse.any():
            lam = np.where(stuck, hold, level * sign)
            return StickSlipSolution(x, lam, stuck, sign, iteration)
        sign = np.where(release, np.sign(hold), sign)
        stuck = (stuck & ~release) | reverse
        sign = np.where(stuck, 0.0, sign)
    lam0 = np.zeros(idx.size) if x is None else np.clip(r[idx] - h[idx] @ x, -level, level)
    x, lam, sweeps = _pgs(h, r, v0, dt, idx, level, lam0)
    v = v0c + dt * x[idx]
    stuck = np.abs(lam) < level - tol
    sign = np.where(stuck, 0.0, np.sign(lam))
    return StickSlipSolution(x, lam, stuck, sign, ACTIVE_SET_ITERATIONS + sweeps)

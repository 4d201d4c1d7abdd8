"""
Forward and closed-form inverse kinematics of one exoskeleton leg (modified D-H, numpy/math only).

Conventions are those of ``config/dh.yaml`` (see :mod:`exo_description.model`): Craig's modified
D-H ``T(i-1 -> i) = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)``, anatomical
angles ``q`` with ``theta_i = sign_i * q_i + theta_offset_i``, and every position expressed in the
D-H base frame ``dh_base`` (x0 left, y0 up, z0 forward; origin between the hips). The end effector
is the ankle (origin of D-H frame 5); the passive ankle A/A joint is not part of this chain.

Inverse kinematics (the structure of the paper's eq. (1), re-derived for Table 2's geometry)
---------------------------------------------------------------------------------------------
The closed form relies on the leg's structure: ``alpha = (0, -pi/2, -pi/2, 0, 0)``, ``a2 = 0`` and
``d1 = d3 = d4 = d5 = 0`` (checked; a :class:`ValueError` otherwise). With the thigh length
``L = a3``, the shank length ``S = a4`` and the sagittal coordinates of the ankle in frame 2,
``X = c3 u - s3 v`` and ``Z = -(s3 u + c3 v)`` where ``u = L + S c4`` and ``v = S s4``, the
ankle position is::

    p_z = -s2 X
    (p_x - a0, p_y) = Rot(theta1) (a1 + c2 X, Z + d2)

Under the straight-walking constraints (hip E/I held at a given constant, i.e. theta2 known;
``theta3 + theta4 + theta5 = 0``, the sole parallel to the ground):

1. ``X = -p_z / s2`` (with theta2 at neutral, ``X = p_z``);
2. ``A = a1 + c2 X`` and ``B = -sqrt((p_x - a0)^2 + p_y^2 - A^2)`` (the ankle below the hip:
   the ``-`` branch of eq. (1)'s ``+-``), ``theta1 = atan2(p_y, p_x - a0) - atan2(B, A)``;
3. ``Z = B - d2``, ``cos(theta4) = (X^2 + Z^2 - L^2 - S^2) / (2 L S)`` (law of cosines; the knee
   branch is chosen by ``knee``);
4. ``theta3 = atan2(-Z, X) - atan2(v, u)``;
5. ``theta5 = -theta3 - theta4``.

The printed eq. (1) has this structure (its ``(a2 s2 - p_z c2) / s2`` is ``A`` above, indices
shifted by one); the project implements the derivation above and tests ``FK(IK(p)) == p``.
"""

from __future__ import annotations

import math
from typing import List, Sequence

import numpy as np

from .model import LegDH

_HALF_PI = 0.5 * math.pi
_STRUCT_TOL = 1e-12
# Round-off allowances before a target is called unreachable.
_REACH_TOL_M2 = 1e-12   # on (p_x - a0)^2 + p_y^2 - A^2, in m^2
_COS_TOL = 1e-12        # on |cos(theta4)| - 1
_KNEE_BRANCHES = ('flexed', 'extended')


def dh_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """
    Return the modified (Craig) D-H transform ``RotX(alpha) TransX(a) RotZ(theta) TransZ(d)``.

    Parameters
    ----------
    alpha, a, theta, d : float
        ``alpha_{i-1}`` (rad), ``a_{i-1}`` (m), ``theta_i`` (rad), ``d_i`` (m).

    Returns
    -------
    numpy.ndarray
        4x4 homogeneous transform from frame i to frame i-1.

    """
    ca, sa = math.cos(alpha), math.sin(alpha)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def _q5(q, what: str = 'q') -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (5,):
        raise ValueError(f'{what}: expected 5 joint angles (hip_aa, hip_ei, hip_fe, knee_fe, '
                         f'ankle_fe), got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{what}: joint angles must be finite, got {arr.tolist()}')
    return arr


def joint_to_theta(leg: LegDH, q) -> np.ndarray:
    """
    D-H angles ``theta = sign * q + theta_offset`` for anatomical angles ``q``.

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    q : array_like, shape (5,) or (N, 5)
        Anatomical angles (rad).

    Returns
    -------
    numpy.ndarray, same shape as ``q``

    """
    q = np.asarray(q, dtype=float)
    return q * np.asarray(leg.sign) + np.asarray(leg.theta_offset)


def theta_to_joint(leg: LegDH, theta) -> np.ndarray:
    """
    Anatomical angles for D-H angles ``theta``, wrapped to [-pi, pi).

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    theta : array_like, shape (5,) or (N, 5)
        D-H angles (rad).

    Returns
    -------
    numpy.ndarray, same shape as ``theta``

    """
    theta = np.asarray(theta, dtype=float)
    q = (theta - np.asarray(leg.theta_offset)) * np.asarray(leg.sign)
    return _wrap(q)


def _wrap(x):
    return (np.asarray(x) + math.pi) % (2.0 * math.pi) - math.pi


def forward_kinematics(leg: LegDH, q) -> List[np.ndarray]:
    """
    Poses of D-H frames 1..5 of one leg in ``dh_base``.

    Parameters
    ----------
    leg : LegDH
        One side's geometry (``load_dh().left`` or ``.right``).
    q : array_like, shape (5,)
        Anatomical angles of hip_aa, hip_ei, hip_fe, knee_fe, ankle_fe (rad).

    Returns
    -------
    list of numpy.ndarray
        Five 4x4 transforms ``T_0i`` (frame i -> dh_base), i = 1..5. Frame 5's origin is the ankle.

    """
    q = _q5(q)
    frames = []
    t = np.eye(4)
    for row, qi in zip(leg.rows, q):
        t = t @ dh_transform(row.alpha, row.a, row.theta(float(qi)), row.d)
        frames.append(t)
    return frames


def ankle_position(leg: LegDH, q) -> np.ndarray:
    """
    Ankle position (origin of D-H frame 5) in ``dh_base``.

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    q : array_like, shape (5,)
        Anatomical angles (rad).

    Returns
    -------
    numpy.ndarray, shape (3,)

    """
    return forward_kinematics(leg, q)[-1][:3, 3].copy()


def ankle_positions(leg: LegDH, q) -> np.ndarray:
    """
    Vectorised ankle positions for many configurations (closed form, same result as FK).

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    q : array_like, shape (N, 5)
        Anatomical angles (rad), one configuration per row.

    Returns
    -------
    numpy.ndarray, shape (N, 3)

    """
    g = _structure(leg)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != 5:
        raise ValueError(f'q: expected shape (N, 5), got {q.shape}')
    th = joint_to_theta(leg, q)
    c1, s1 = np.cos(th[:, 0]), np.sin(th[:, 0])
    c2, s2 = np.cos(th[:, 1]), np.sin(th[:, 1])
    c3, s3 = np.cos(th[:, 2]), np.sin(th[:, 2])
    c4, s4 = np.cos(th[:, 3]), np.sin(th[:, 3])
    u = g['L'] + g['S'] * c4
    v = g['S'] * s4
    x = c3 * u - s3 * v
    z = -(s3 * u + c3 * v)
    p1x = g['a1'] + c2 * x
    p1y = z + g['d2']
    out = np.empty((q.shape[0], 3))
    out[:, 0] = g['a0'] + c1 * p1x - s1 * p1y
    out[:, 1] = s1 * p1x + c1 * p1y
    out[:, 2] = -s2 * x
    return out


def _structure(leg: LegDH) -> dict:
    """Check the leg has the structure the closed form needs; return its parameters."""
    r = leg.rows
    expected_alpha = (0.0, -_HALF_PI, -_HALF_PI, 0.0, 0.0)
    bad = [f'alpha{i}' for i, (row, al) in enumerate(zip(r, expected_alpha))
           if abs(row.alpha - al) > _STRUCT_TOL]
    if abs(r[2].a) > _STRUCT_TOL:
        bad.append('a2')
    bad += [f'd{i + 1}' for i in (0, 2, 3, 4) if abs(r[i].d) > _STRUCT_TOL]
    if r[3].a <= 0 or r[4].a <= 0:
        bad.append('a3/a4 (segment lengths must be positive)')
    if bad:
        raise ValueError(f'leg {leg.side}: the closed-form IK needs '
                         'alpha = (0, -pi/2, -pi/2, 0, 0), '
                         f'a2 = 0 and d1 = d3 = d4 = d5 = 0; these differ: {", ".join(bad)}')
    return {'a0': r[0].a, 'a1': r[1].a, 'd2': r[1].d, 'L': r[3].a, 'S': r[4].a}


def _knee(knee: str) -> str:
    if knee not in _KNEE_BRANCHES:
        raise ValueError(f"knee: expected 'flexed' or 'extended', got {knee!r}")
    return knee


def inverse_kinematics(leg: LegDH, p, q_hip_ei: float = 0.0, knee: str = 'flexed') -> np.ndarray:
    """
    Closed-form IK of one leg under the straight-walking constraints.

    Hip E/I is held at ``q_hip_ei``; hip A/A, hip F/E and knee place the ankle at ``p``; the
    ankle F/E keeps the sole parallel to the ground (``theta3 + theta4 + theta5 = 0``).

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    p : array_like, shape (3,)
        Ankle target in ``dh_base`` (m).
    q_hip_ei : float, optional
        Anatomical hip E/I angle held constant (rad); default neutral (0).
    knee : {'flexed', 'extended'}, optional
        Knee branch: ``'flexed'`` gives knee_fe >= 0 (the human knee), ``'extended'`` its mirror.

    Returns
    -------
    numpy.ndarray, shape (5,)
        Anatomical angles hip_aa, hip_ei, hip_fe, knee_fe, ankle_fe (rad), wrapped to [-pi, pi).

    Raises
    ------
    ValueError
        If ``p`` is not 3 finite numbers, ``knee`` is unknown, or the target is out of reach.

    """
    g = _structure(leg)
    _knee(knee)
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f'p: expected 3 finite coordinates (m), got {np.asarray(p).tolist()}')
    px, py, pz = (float(v) for v in p)
    return np.array(LegIK(leg, q_hip_ei, knee, structure=g)(px, py, pz))


class LegIK:
    """
    :func:`inverse_kinematics` of one leg with its constraints fixed, as a callable.

    The structure checks and everything that depends on ``q_hip_ei`` and ``knee`` only are done
    once, here; a call is then scalar ``math`` only (a gait evaluates the IK of both legs five
    times per reference sample). A call returns, bit for bit, what
    ``inverse_kinematics(leg, (px, py, pz), q_hip_ei, knee)`` returns, as a tuple of floats.

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    q_hip_ei : float, optional
        Anatomical hip E/I angle held constant (rad); default neutral (0).
    knee : {'flexed', 'extended'}, optional
        Knee branch.

    Raises
    ------
    ValueError
        As :func:`inverse_kinematics` for the leg's structure, ``q_hip_ei`` and ``knee``; a call
        raises it for a target that is not finite or out of reach.

    """

    __slots__ = ('side', 'q_hip_ei', '_a0', '_a1', '_d2', '_L', '_S', '_s2', '_c2', '_th2',
                 '_flexed', '_knee_sign', '_knee_offset', '_offsets', '_signs')

    def __init__(self, leg: LegDH, q_hip_ei: float = 0.0, knee: str = 'flexed', *,
                 structure: dict = None):
        g = structure if structure is not None else _structure(leg)
        _knee(knee)
        if not math.isfinite(q_hip_ei):
            raise ValueError(f'q_hip_ei: expected a finite angle, got {q_hip_ei!r}')
        rows = leg.rows
        th2 = rows[1].theta(q_hip_ei)
        s2, c2 = math.sin(th2), math.cos(th2)
        if abs(s2) < 1e-9:
            raise ValueError(f'q_hip_ei: {q_hip_ei!r} rad turns the leg plane edge-on to z0; '
                             'the closed form needs |hip E/I| < 90 deg')
        self.side = leg.side
        self.q_hip_ei = float(q_hip_ei)
        self._a0, self._a1, self._d2, self._L, self._S = g['a0'], g['a1'], g['d2'], g['L'], g['S']
        self._s2, self._c2, self._th2 = s2, c2, th2
        self._flexed = knee == 'flexed'
        self._knee_sign, self._knee_offset = rows[3].sign, rows[3].theta_offset
        self._offsets = tuple(r.theta_offset for r in rows)
        self._signs = tuple(r.sign for r in rows)

    def __call__(self, px: float, py: float, pz: float) -> tuple:
        """Return the anatomical angles (5 floats, wrapped to [-pi, pi)) placing the ankle."""
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            raise ValueError(f'p: expected 3 finite coordinates (m), got {[px, py, pz]}')
        x = -pz / self._s2
        a_ = self._a1 + self._c2 * x
        dx = px - self._a0
        disc = dx * dx + py * py - a_ * a_
        if disc < -_REACH_TOL_M2:
            raise ValueError(f'p: ankle target {[px, py, pz]} is out of reach of the {self.side} '
                             f'leg: its distance from the hip A/A axis ({math.hypot(dx, py):.4f} '
                             f'm) is below the lateral offset {abs(a_):.4f} m the hip needs')
        b = -math.sqrt(max(disc, 0.0))
        th1 = math.atan2(py, dx) - math.atan2(b, a_)
        z = b - self._d2
        big_l, s = self._L, self._S
        c4 = (x * x + z * z - big_l * big_l - s * s) / (2.0 * big_l * s)
        if abs(c4) > 1.0 + _COS_TOL:
            dist = math.hypot(x, z)
            raise ValueError(f'p: ankle target {[px, py, pz]} is out of reach of the {self.side} '
                             f'leg: hip F/E centre to ankle distance {dist:.4f} m is outside '
                             f'[{abs(big_l - s):.4f}, {big_l + s:.4f}] m')
        c4 = min(1.0, max(-1.0, c4))
        th4_abs = math.acos(c4)
        sign, offset = self._knee_sign, self._knee_offset
        q_plus = sign * (th4_abs - offset)
        q_minus = sign * (-th4_abs - offset)
        # the first of the two when they tie, as numpy's argmax / argmin
        th4 = -th4_abs if (q_minus > q_plus if self._flexed else q_minus < q_plus) else th4_abs
        s4 = math.sin(th4)
        u = big_l + s * c4
        v = s * s4
        th3 = math.atan2(-z, x) - math.atan2(v, u)
        th5 = -th3 - th4
        off, sg = self._offsets, self._signs
        pi, two_pi = math.pi, 2.0 * math.pi
        return (((th1 - off[0]) * sg[0] + pi) % two_pi - pi, self.q_hip_ei,
                ((th3 - off[2]) * sg[2] + pi) % two_pi - pi,
                ((th4 - off[3]) * sg[3] + pi) % two_pi - pi,
                ((th5 - off[4]) * sg[4] + pi) % two_pi - pi)


def inverse_kinematics_batch(leg: LegDH, p, q_hip_ei=0.0, knee: str = 'flexed') -> np.ndarray:
    """
    Vectorised :func:`inverse_kinematics` for many ankle targets.

    Parameters
    ----------
    leg : LegDH
        One side's geometry.
    p : array_like, shape (N, 3)
        Ankle targets in ``dh_base`` (m).
    q_hip_ei : float or array_like of shape (N,), optional
        Anatomical hip E/I angle(s) held (rad); default 0.
    knee : {'flexed', 'extended'}, optional
        Knee branch, as in :func:`inverse_kinematics`.

    Returns
    -------
    numpy.ndarray, shape (N, 5)
        Anatomical angles (rad), wrapped to [-pi, pi).

    Raises
    ------
    ValueError
        As :func:`inverse_kinematics`; the message names the first unreachable row.

    """
    g = _structure(leg)
    _knee(knee)
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f'p: expected shape (N, 3), got {p.shape}')
    if not np.all(np.isfinite(p)):
        raise ValueError(f'p: row {int(np.argmin(np.all(np.isfinite(p), axis=1)))} is not finite')
    n = p.shape[0]
    q_ei = np.broadcast_to(np.asarray(q_hip_ei, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(q_ei)):
        raise ValueError('q_hip_ei: expected finite angles')
    rows = leg.rows
    th2 = rows[1].sign * q_ei + rows[1].theta_offset
    s2, c2 = np.sin(th2), np.cos(th2)
    if np.any(np.abs(s2) < 1e-9):
        raise ValueError('q_hip_ei: an angle turns the leg plane edge-on to z0; the closed form '
                         'needs |hip E/I| < 90 deg')
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    x = -pz / s2
    a_ = g['a1'] + c2 * x
    dx = px - g['a0']
    disc = dx * dx + py * py - a_ * a_
    bad = np.nonzero(disc < -_REACH_TOL_M2)[0]
    if bad.size:
        k = int(bad[0])
        raise ValueError(f'p: row {k} ({p[k].tolist()}) is out of reach of the {leg.side} leg: '
                         'closer to the hip A/A axis than the lateral offset the hip needs '
                         f'({bad.size} unreachable rows)')
    b = -np.sqrt(np.maximum(disc, 0.0))
    th1 = np.arctan2(py, dx) - np.arctan2(b, a_)
    z = b - g['d2']
    big_l, s = g['L'], g['S']
    c4 = (x * x + z * z - big_l * big_l - s * s) / (2.0 * big_l * s)
    bad = np.nonzero(np.abs(c4) > 1.0 + _COS_TOL)[0]
    if bad.size:
        k = int(bad[0])
        raise ValueError(f'p: row {k} ({p[k].tolist()}) is out of reach of the {leg.side} leg: '
                         f'hip F/E centre to ankle distance {math.hypot(x[k], z[k]):.4f} m is '
                         f'outside [{abs(big_l - s):.4f}, {big_l + s:.4f}] m '
                         f'({bad.size} unreachable rows)')
    c4 = np.clip(c4, -1.0, 1.0)
    th4_abs = np.arccos(c4)
    knee_row = rows[3]
    # anatomical knee = sign*(theta - offset): pick the branch with the larger (flexed) or smaller
    # (extended) anatomical value.
    q_pos = knee_row.sign * (th4_abs - knee_row.theta_offset)
    q_neg = knee_row.sign * (-th4_abs - knee_row.theta_offset)
    take_pos = q_pos >= q_neg if knee == 'flexed' else q_pos <= q_neg
    th4 = np.where(take_pos, th4_abs, -th4_abs)
    u = big_l + s * c4
    v = s * np.sin(th4)
    th3 = np.arctan2(-z, x) - np.arctan2(v, u)
    th5 = -th3 - th4
    theta = np.stack([th1, th2, th3, th4, th5], axis=1)
    q = theta_to_joint(leg, theta)
    q[:, 1] = q_ei
    return q


def sagittal_constraint(leg: LegDH, q: Sequence[float]) -> float:
    """``theta3 + theta4 + theta5`` (rad): zero when the sole is parallel to the ground."""
    th = joint_to_theta(leg, q)
    return float(th[2] + th[3] + th[4])

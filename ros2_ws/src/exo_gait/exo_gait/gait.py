"""
Joint references for straight treadmill walking, with the paper's slow-to-fast mode switch.

Plain Python (no ROS). Two layers:

* :class:`BaseGait` -- the basic periodic gait ``q_r(t)``. The paper takes it from earlier work
  that it does not give, so we plan our own ankle path relative to the hip joint centre, in the
  sagittal plane of the leg (PAPER_NOTES section 3): during stance the ankle moves backwards at
  the walking speed along a shallow arc; during swing it comes forwards with ground clearance.
  The path is C2 (position, velocity and acceleration continuous) and is mapped to joint angles
  by the closed-form inverse kinematics of eq. (1) (sole parallel to the ground, hip A/A and
  hip E/I held at their set-points, anatomical neutral by default). The legs are half a cycle
  apart.
* :class:`GaitReference` -- ``q_d(t)``: the base gait, optionally switched to the fast mode by
  eqs. (25)-(26) at a switch time ``Ts`` with transient ``T0``, amplitude ``A`` and time scale
  ``S``. ``A`` scales each joint's excursion about its neutral angle (the errata of
  PAPER_NOTES section 3: set-points stay where they are); in anatomical angles the neutral of
  the sagittal joints is 0 rad, so this is the paper's ``A * q_r`` for them.

Times are floats in seconds; :func:`stamp_to_time` is the one conversion from an integer
nanosecond stamp, used by every caller so that the in-process experiment and the ROS graph
evaluate the reference at bit-identical instants.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple, Optional, Tuple

from exo_description import kinematics
from exo_description.model import ACTUATED_JOINTS, load_dh, read_yaml_mapping, SIDES
from exo_graph.contract import MODES

#: The three gait modes, as published on ``/gait/mode``.
#: Transient blends: as printed in eq. (25), or velocity-continuous.
BLENDS = ('printed', 'smooth')

# Step of the central differences that give joint velocities and accelerations from the IK
# of the analytic ankle path (the path is C2 everywhere; truncation errors ~1e-7 rad/s and
# ~1e-4 rad/s^2, far below what the controllers resolve).
_H_VEL = 1e-5
_H_ACC = 1e-4


def stamp_to_time(stamp_ns: int) -> float:
    """Seconds of an integer nanosecond stamp (the one conversion every caller uses)."""
    return stamp_ns / 1e9


class Reference(NamedTuple):
    """Joint references at one instant, each a tuple in ``ACTUATED_JOINTS`` order."""

    position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    acceleration: Tuple[float, ...]


def _check(name: str, value: float, low: float = -math.inf, high: float = math.inf,
           *, open_low: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{name}: expected a finite number, got {value!r}')
    if (value <= low if open_low else value < low) or value > high:
        bound = f'> {low}' if open_low else f'>= {low}'
        raise ValueError(f'{name}: {value!r} out of range (must be {bound} and <= {high})')


@dataclass(frozen=True)
class GaitParameters:
    """
    Parameters of the base periodic gait (defaults: the project's slow mode).

    The defaults were chosen so that every joint stays inside Table 1's *walking range* in
    slow mode with the sole-parallel constraint of eq. (1) (which ties the ankle to
    ``knee - hip``), and inside the joint limits after the fast-mode amplitude ``A = 1.2``.
    That constraint forces a short, quick stride at ~1 m/s (cadence 200 steps/min); the
    README states it.

    Attributes
    ----------
    speed : float
        Treadmill (walking) speed, m/s: the ankle's backward speed in stance.
    period : float
        Gait cycle, s.
    duty : float
        Stance fraction of the cycle.
    step_front : float
        How far the ankle is ahead of the hip joint centre at heel strike, m.
    stance_depth : float
        Ankle below the hip joint centre at mid-stance, m.
    stance_curvature : float
        Curvature of the stance arc, 1/m (the ankle is ``curvature * dz**2`` higher at the
        ends of stance than at mid-stance).
    clearance : float
        Swing clearance above the stance arc, m.
    clearance_peak : float
        Fraction of the swing at which the clearance peaks.
    hip_aa, hip_ei : float
        Hip abduction and external-rotation set-points held while walking straight, rad.
    phase_offset : tuple of float
        Phase of the (left, right) leg at t = 0, in cycles.

    """

    speed: float = 0.95
    period: float = 0.6
    duty: float = 0.55
    step_front: float = 0.16
    stance_depth: float = 0.83
    stance_curvature: float = 0.6
    clearance: float = 0.03
    clearance_peak: float = 0.7
    hip_aa: float = 0.0
    hip_ei: float = 0.0
    phase_offset: Tuple[float, float] = (0.0, 0.5)

    def __post_init__(self):
        _check('speed', self.speed, 0.0, 5.0, open_low=True)
        _check('period', self.period, 0.0, 10.0, open_low=True)
        _check('duty', self.duty, 0.0, 1.0, open_low=True)
        if self.duty >= 1.0:
            raise ValueError(f'duty: {self.duty!r} out of range (must be < 1)')
        _check('step_front', self.step_front, -1.0, 1.0)
        _check('stance_depth', self.stance_depth, 0.0, 2.0, open_low=True)
        _check('stance_curvature', self.stance_curvature, 0.0, 10.0)
        _check('clearance', self.clearance, 0.0, 0.5)
        _check('clearance_peak', self.clearance_peak, 0.0, 1.0, open_low=True)
        if self.clearance_peak >= 1.0:
            raise ValueError(f'clearance_peak: {self.clearance_peak!r} out of range (must be < 1)')
        _check('hip_aa', self.hip_aa, -math.pi, math.pi)
        _check('hip_ei', self.hip_ei, -math.pi, math.pi)
        if len(self.phase_offset) != 2:
            raise ValueError(f'phase_offset: expected (left, right), got {self.phase_offset!r}')
        for side, value in zip(SIDES, self.phase_offset):
            _check(f'phase_offset[{side}]', value)

    @property
    def stride(self) -> float:
        """Ankle travel during stance, m (speed x stance time)."""
        return self.speed * self.duty * self.period

    @classmethod
    def from_mapping(cls, data) -> 'GaitParameters':
        """Build from a mapping (e.g. ``config/gait.yaml``'s ``gait`` section)."""
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f'gait parameters: unknown key(s) {unknown}; known: {sorted(known)}')
        values = dict(data)
        if 'phase_offset' in values:
            values['phase_offset'] = tuple(float(v) for v in values['phase_offset'])
        return cls(**values)


def _quintic(s: float, p0: float, v0: float, p1: float, v1: float) -> float:
    """Quintic Hermite segment on s in [0, 1] with zero second derivative at both ends."""
    s2 = s * s
    s3 = s2 * s
    s4 = s3 * s
    s5 = s4 * s
    h00 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5
    h10 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5
    h01 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5
    h11 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5
    return h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1


class BaseGait:
    """
    The basic periodic gait ``q_r(t)`` for the 10 actuated joints.

    Parameters
    ----------
    params : GaitParameters, optional
        Gait shape; defaults to the slow mode.
    dh : mapping, optional
        Leg geometry per side as returned by :func:`exo_description.model.load_dh`
        (default: the package's ``dh.yaml``).

    """

    def __init__(self, params: Optional[GaitParameters] = None, *, dh=None):
        self.params = params if params is not None else GaitParameters()
        legs = dh if dh is not None else load_dh()
        self._legs = tuple(legs[side] for side in SIDES)
        self._hips = []
        for leg in self._legs:
            q0 = (self.params.hip_aa, self.params.hip_ei, 0.0, 0.0, 0.0)
            frames = kinematics.forward_kinematics(leg, q0)
            hip = frames[2][:3, 3]  # D-H frame 3: the hip flexion axis through the hip centre
            self._hips.append((float(hip[0]), float(hip[1]), float(hip[2])))
        self._exp_peak = math.log(0.5) / math.log(self.params.clearance_peak)
        self._ik = tuple(kinematics.LegIK(leg, q_hip_ei=self.params.hip_ei) for leg in self._legs)

    @property
    def period(self) -> float:
        """Gait cycle, s."""
        return self.params.period

    def neutral(self) -> Tuple[float, ...]:
        """Neutral angles (about which the fast mode scales the excursion), ACTUATED order."""
        per_leg = (self.params.hip_aa, self.params.hip_ei, 0.0, 0.0, 0.0)
        return per_leg * len(SIDES)

    def ankle_offset(self, phase: float) -> Tuple[float, float]:
        """
        Ankle position relative to the hip centre at a gait phase (cycles).

        Returns
        -------
        (forward, up) : tuple of float
            Along D-H ``z0`` (forward) and ``y0`` (up), m. Lateral offset is zero.

        """
        p = self.params
        phase = phase - math.floor(phase)
        z_front = p.step_front
        z_back = z_front - p.stride
        z_mid = 0.5 * (z_front + z_back)
        if phase < p.duty:
            forward = z_front - p.speed * phase * p.period
            bump = 0.0
        else:
            s = (phase - p.duty) / (1.0 - p.duty)
            t_swing = (1.0 - p.duty) * p.period
            forward = _quintic(s, z_back, -p.speed * t_swing, z_front, -p.speed * t_swing)
            u = s ** self._exp_peak
            bump = p.clearance * 64.0 * (u * (1.0 - u)) ** 3
        up = -p.stance_depth + p.stance_curvature * (forward - z_mid) ** 2 + bump
        return forward, up

    def _leg_angles(self, index: int, t: float) -> Tuple[float, ...]:
        p = self.params
        forward, up = self.ankle_offset(t / p.period + p.phase_offset[index])
        hx, hy, hz = self._hips[index]
        return self._ik[index](hx, hy + up, hz + forward)

    def position(self, t: float) -> Tuple[float, ...]:
        """``q_r(t)``: joint angles (rad), ACTUATED_JOINTS order."""
        return tuple(v for i in range(len(SIDES)) for v in self._leg_angles(i, t))

    def evaluate(self, t: float) -> Reference:
        """``q_r``, its velocity and acceleration at time ``t`` (s)."""
        q0 = self.position(t)
        qp = self.position(t + _H_VEL)
        qm = self.position(t - _H_VEL)
        qp2 = self.position(t + _H_ACC)
        qm2 = self.position(t - _H_ACC)
        vel = tuple((a - b) / (2.0 * _H_VEL) for a, b in zip(qp, qm))
        acc = tuple((a - 2.0 * c + b) / (_H_ACC * _H_ACC) for a, b, c in zip(qp2, qm2, q0))
        return Reference(q0, vel, acc)


def transient(t0: float, t: float) -> Tuple[float, float, float]:
    """
    Return the transient function of eq. (26) and its first two time derivatives.

    ``trns(T0, t) = (1/2)(1 + sin(pi (t/T0 - 1/2)))`` for ``t <= T0``, else 1.

    Returns
    -------
    (value, first derivative, second derivative) : tuple of float

    """
    if t >= t0:
        return 1.0, 0.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    arg = math.pi * (t / t0 - 0.5)
    w = math.pi / t0
    return 0.5 * (1.0 + math.sin(arg)), 0.5 * w * math.cos(arg), -0.5 * w * w * math.sin(arg)


@dataclass(frozen=True)
class ModeSwitch:
    """
    The slow-to-fast switch of eqs. (25)-(26).

    Attributes
    ----------
    switch_time : float
        ``Ts``, s (paper: 4 s).
    transient : float
        ``T0``, s (paper: 1 s).
    amplitude : float
        ``A`` (paper: 1.2), applied to each joint's excursion about its neutral.
    time_scale : float
        ``S`` (paper: 1.5): the fast gait's period is ``1/S`` of the slow one's.
    blend : str
        ``'printed'`` (default): eq. (25) as printed (the gait freezes at ``Ts`` and position
        alone is blended, so the reference velocity jumps at ``Ts`` and ``Ts + T0``);
        ``'smooth'``: blend the running slow gait into the running fast one, velocity-continuous.

    """

    switch_time: float
    transient: float = 1.0
    amplitude: float = 1.2
    time_scale: float = 1.5
    blend: str = 'printed'

    def __post_init__(self):
        _check('switch_time', self.switch_time, 0.0)
        _check('transient', self.transient, 0.0, 60.0, open_low=True)
        _check('amplitude', self.amplitude, 0.0, 10.0, open_low=True)
        _check('time_scale', self.time_scale, 0.0, 10.0, open_low=True)
        if self.blend not in BLENDS:
            raise ValueError(f'blend: {self.blend!r} is not one of {BLENDS}')

    @property
    def end_time(self) -> float:
        """``Ts + T0``: when the fast mode starts."""
        return self.switch_time + self.transient


class GaitReference:
    """
    ``q_d(t)`` of eq. (25): the base gait, with an optional mode switch.

    Parameters
    ----------
    base : BaseGait
        The basic periodic gait ``q_r``.
    switch : ModeSwitch, optional
        The slow-to-fast switch; ``None`` walks in slow mode for ever.

    """

    def __init__(self, base: BaseGait, switch: Optional[ModeSwitch] = None):
        self.base = base
        self.switch = switch
        self._neutral = base.neutral()
        self._frozen = None
        if switch is not None:
            # q_r(Ts) and A-scaled q_r(Ts + T0): the two ends of the printed blend.
            ts, te = switch.switch_time, switch.end_time
            start = base.position(ts)
            end = self._scaled(base.position(te))
            self._frozen = (start, tuple(e - s for e, s in zip(end, start)))

    def with_switch(self, switch: Optional[ModeSwitch]) -> 'GaitReference':
        """Return a new reference with the same base gait and another switch."""
        return GaitReference(self.base, switch)

    def _scaled(self, q: Tuple[float, ...]) -> Tuple[float, ...]:
        a = self.switch.amplitude
        return tuple(n + a * (v - n) for v, n in zip(q, self._neutral))

    def _fast(self, t: float) -> Reference:
        sw = self.switch
        tau = sw.end_time + sw.time_scale * (t - sw.end_time)
        q, v, acc = self.base.evaluate(tau)
        a, s = sw.amplitude, sw.time_scale
        return Reference(self._scaled(q), tuple(a * s * x for x in v),
                         tuple(a * s * s * x for x in acc))

    def mode(self, t: float) -> str:
        """``'slow'``, ``'transition'`` or ``'fast'`` at time ``t``."""
        if self.switch is None or t <= self.switch.switch_time:
            return 'slow'
        if t <= self.switch.end_time:
            return 'transition'
        return 'fast'

    def evaluate(self, t: float) -> Reference:
        """``q_d``, ``qdot_d`` and ``qddot_d`` at time ``t`` (s), ACTUATED_JOINTS order."""
        mode = self.mode(t)
        if mode == 'slow':
            return self.base.evaluate(t)
        if mode == 'fast':
            return self._fast(t)
        sw = self.switch
        w, dw, ddw = transient(sw.transient, t - sw.switch_time)
        if sw.blend == 'printed':
            start, delta = self._frozen
            return Reference(tuple(s + w * d for s, d in zip(start, delta)),
                             tuple(dw * d for d in delta),
                             tuple(ddw * d for d in delta))
        slow = self.base.evaluate(t)
        fast = self._fast(t)
        pos = tuple((1.0 - w) * a + w * b for a, b in zip(slow.position, fast.position))
        vel = tuple((1.0 - w) * va + w * vb + dw * (b - a)
                    for a, b, va, vb in zip(slow.position, fast.position,
                                            slow.velocity, fast.velocity))
        acc = tuple((1.0 - w) * aa + w * ab + 2.0 * dw * (vb - va) + ddw * (b - a)
                    for a, b, va, vb, aa, ab in zip(slow.position, fast.position,
                                                    slow.velocity, fast.velocity,
                                                    slow.acceleration, fast.acceleration))
        return Reference(pos, vel, acc)


def load_gait_config(path=None):
    """
    Read ``config/gait.yaml`` (default: the installed one).

    Returns
    -------
    (GaitParameters, dict)
        The base gait's parameters and the switch defaults (``transient``, ``amplitude``,
        ``time_scale``, ``blend``) to pass to :class:`ModeSwitch` with a switch time.

    """
    if path is None:
        import os
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('exo_gait'), 'config', 'gait.yaml')
    data = read_yaml_mapping(path)
    unknown = sorted(set(data) - {'gait', 'switch'})
    if unknown:
        raise ValueError(f'{path}: unknown section(s) {unknown}; known: gait, switch')
    params = GaitParameters.from_mapping(data.get('gait') or {})
    switch = dict(data.get('switch') or {})
    bad = sorted(set(switch) - {'transient', 'amplitude', 'time_scale', 'blend'})
    if bad:
        raise ValueError(f'{path}: switch: unknown key(s) {bad}')
    ModeSwitch(switch_time=0.0, **switch)  # validate now, with a clear message
    return params, switch


def joint_index(name: str) -> int:
    """Index of an actuated joint in the reference tuples."""
    try:
        return ACTUATED_JOINTS.index(name)
    except ValueError:
        raise ValueError(f'joint: {name!r} is not an actuated joint; known: '
                         f'{", ".join(ACTUATED_JOINTS)}') from None


__all__ = ['MODES', 'BLENDS', 'Reference', 'GaitParameters', 'BaseGait', 'ModeSwitch',
           'GaitReference', 'transient', 'stamp_to_time', 'joint_index', 'load_gait_config']

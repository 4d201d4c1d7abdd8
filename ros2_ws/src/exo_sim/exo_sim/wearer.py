"""
The wearer of the exoskeleton: passive joint moments and a spastic ankle stretch reflex.

Plain Python + numpy (no ROS, no PyBullet). :class:`Wearer` gives, once per simulator step, the
joint torques (N m) the wearer's legs exert on the joints, in the canonical order of
:data:`exo_description.model.ALL_JOINTS`, anatomical convention (hip and knee flexion and ankle
dorsiflexion positive; a positive torque drives the angle up). Two parts:

* **passive moments** of hip F/E, knee F/E and ankle F/E of both legs: the double-exponential
  model of Riener & Edrich (1999, J Biomech 32:539-544), :func:`riener_edrich_moments`, times a
  per-joint-type ``passive_scale``; hip A/A, hip E/I and ankle A/A get none;
* a **spastic stretch reflex** of the ankle plantarflexors of the legs listed in
  ``spastic_legs`` (Lance 1980: a velocity-dependent increase of the tonic stretch reflex;
  structure after Kim, Eom & Hase 2011: a velocity threshold and a loop delay). With ``v`` the
  ankle's dorsiflexion velocity (rad/s, the calf being stretched), the reflex drive is
  ``r(t) = gain * max(0, v(t - delay) - threshold)`` (N m), the muscle torque follows ``r``
  through a first-order activation, and the joint gets minus that torque (plantarflexing). The
  threshold is redrawn at the start of every stride of the leg from a seeded generator; the
  gain is calibrated on Chung et al. (2004, Arch Phys Med Rehabil 85:1638), see
  :func:`calibrate_reflex_gain`.

Parameters live in ``config/wearer_spastic.yaml`` (installed to ``share/exo_sim/config``);
:func:`load_wearer_config` reads and checks them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from pathlib import Path
from types import MappingProxyType
from typing import Dict, Mapping, NamedTuple, Sequence, Tuple, Union

import numpy as np

from exo_description.model import ALL_JOINTS, finite_number, SIDES
from exo_sim.config_source import config_file, mapping_fields, read_mapping

__all__ = ['DEFAULT_CONFIG_NAME', 'PASSIVE_JOINT_TYPES', 'WEARER_JOINTS', 'CalibrationParameters',
           'ReflexCalibration', 'ReflexParameters', 'Wearer', 'WearerConfig',
           'calibrate_reflex_gain', 'default_config_path', 'load_wearer_config',
           'riener_edrich_moments']

#: File name of the default wearer configuration in ``share/exo_sim/config``.
DEFAULT_CONFIG_NAME = 'wearer_spastic.yaml'
#: Joint types that get a passive moment (per leg, in canonical order).
PASSIVE_JOINT_TYPES: Tuple[str, ...] = ('hip_fe', 'knee_fe', 'ankle_fe')
#: The six joints that get wearer torques, canonical order.
WEARER_JOINTS: Tuple[str, ...] = tuple(
    n for n in ALL_JOINTS if n.split('_', 1)[1] in PASSIVE_JOINT_TYPES)
#: Knee range (deg) inside which the calibration's knee angle must fall (Table 1's limitation).
KNEE_RANGE_DEG: Tuple[float, float] = (0.0, 135.0)

PathLike = Union[str, Path]

_DEG = math.pi / 180.0
_R2D = 180.0 / math.pi
_TOP_REQUIRED = ('spastic_legs', 'reflex', 'calibration')
_TOP_OPTIONAL = ('passive_scale',)
_REFLEX_REQUIRED = ('delay', 'activation_time_constant', 'threshold_mean_deg_s',
                    'threshold_std_deg_s', 'threshold_min_deg_s', 'stride_hysteresis')
_REFLEX_OPTIONAL = ('gain_scale',)
_CALIBRATION_FIELDS = ('dorsiflexion_deg', 'target_nm', 'control_nm', 'stretch_velocity_deg_s')


# ----------------------------------------------------------------------------------------------
# Passive moments
# ----------------------------------------------------------------------------------------------

def riener_edrich_moments(hip_deg, knee_deg, ankle_deg):
    """
    Passive elastic joint moments of hip, knee and ankle (Riener & Edrich 1999), our convention.

    The published model (J Biomech 32:539-544), angles in degrees, moments in N m, in the
    paper's convention: hip flexion ``phi_H``, knee flexion ``phi_K`` and ankle
    *plantar*flexion ``phi_A`` positive, each moment positive in the direction of its joint's
    positive angle::

        M_H = exp(1.4655 - 0.0034 phi_K - 0.0750 phi_H) - exp(1.3403 - 0.0226 phi_K + 0.0305 phi_H)
              + 8.072
        M_K = exp(1.800 - 0.0460 phi_A - 0.0352 phi_K + 0.0217 phi_H)
              - exp(-3.971 - 0.0004 phi_A + 0.0495 phi_K - 0.0128 phi_H) - 4.820
              + exp(2.220 - 0.150 phi_K)
        M_A = exp(2.1016 - 0.0843 phi_A - 0.0176 phi_K)
              - exp(-7.9763 + 0.1949 phi_A + 0.0008 phi_K) - 1.792

    Conversion to this project's convention (ankle *dorsi*flexion positive): hip and knee are
    unchanged (``phi_H = hip_deg``, ``phi_K = knee_deg``, ``M_hip = M_H``, ``M_knee = M_K``); the
    ankle angle changes sign, ``phi_A = -ankle_deg``, and so does the ankle moment,
    ``M_ankle = -M_A`` (positive = dorsiflexing). So a dorsiflexed ankle (``ankle_deg > 0``,
    calf stretched) gets a negative, plantarflexing moment, an extended hip a flexing one and a
    deeply flexed knee an extending one.

    Parameters
    ----------
    hip_deg, knee_deg, ankle_deg : array_like
        Hip flexion, knee flexion and ankle dorsiflexion (deg), broadcastable.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Hip, knee and ankle moments (N m), our convention, of the broadcast shape (0-d arrays
        for scalar inputs).

    """
    phi_h, phi_k, ankle = np.broadcast_arrays(np.asarray(hip_deg, dtype=float),
                                              np.asarray(knee_deg, dtype=float),
                                              np.asarray(ankle_deg, dtype=float))
    phi_a = -ankle
    m_hip = (np.exp(1.4655 - 0.0034 * phi_k - 0.0750 * phi_h)
             - np.exp(1.3403 - 0.0226 * phi_k + 0.0305 * phi_h) + 8.072)
    m_knee = (np.exp(1.800 - 0.0460 * phi_a - 0.0352 * phi_k + 0.0217 * phi_h)
              - np.exp(-3.971 - 0.0004 * phi_a + 0.0495 * phi_k - 0.0128 * phi_h) - 4.820
              + np.exp(2.220 - 0.150 * phi_k))
    m_ankle = -(np.exp(2.1016 - 0.0843 * phi_a - 0.0176 * phi_k)
                - np.exp(-7.9763 + 0.1949 * phi_a + 0.0008 * phi_k) - 1.792)
    return m_hip, m_knee, m_ankle


def _ankle_resistance(knee_deg: float, dorsiflexion_deg: float) -> Tuple[float, float]:
    """Resistance ``-M_ankle`` (N m, the paper's ``M_A``) and its derivative by the knee (/deg)."""
    phi_a = -dorsiflexion_deg
    e1 = math.exp(2.1016 - 0.0843 * phi_a - 0.0176 * knee_deg)
    e2 = math.exp(-7.9763 + 0.1949 * phi_a + 0.0008 * knee_deg)
    return e1 - e2 - 1.792, -0.0176 * e1 - 0.0008 * e2


# ----------------------------------------------------------------------------------------------
# Configuration
# ----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ReflexParameters:
    """
    The spastic stretch reflex, as in the YAML file (units in the field names where not SI).

    Attributes
    ----------
    gain_scale : float
        Multiplier of the calibrated gain, >= 0.
    delay : float
        Loop delay (s), >= 0; a whole number of simulator steps.
    activation_time_constant : float
        Time constant of the first-order activation (s), >= 0 (0 = none).
    threshold_mean_deg_s, threshold_std_deg_s : float
        Mean and standard deviation (>= 0) of the per-stride velocity threshold (deg/s).
    threshold_min_deg_s : float
        Lower clip of the drawn threshold (deg/s), > 0.
    stride_hysteresis : float
        ``h`` (rad/s), >= 0: a stride starts when the hip F/E velocity rises above ``+h`` after
        having been below ``-h``.

    """

    gain_scale: float
    delay: float
    activation_time_constant: float
    threshold_mean_deg_s: float
    threshold_std_deg_s: float
    threshold_min_deg_s: float
    stride_hysteresis: float


@dataclass(frozen=True)
class CalibrationParameters:
    """
    Inputs of the reflex gain's calibration (:func:`calibrate_reflex_gain`).

    Attributes
    ----------
    dorsiflexion_deg : float
        Ankle angle of the measurement (deg dorsiflexion).
    target_nm : float
        Resistance of the spastic ankles there (N m), >= ``control_nm``.
    control_nm : float
        Resistance of the controls there (N m), > 0: the passive part.
    stretch_velocity_deg_s : float
        Constant stretch velocity of the calibration (deg/s), > ``threshold_mean_deg_s``.

    """

    dorsiflexion_deg: float
    target_nm: float
    control_nm: float
    stretch_velocity_deg_s: float


@dataclass(frozen=True)
class WearerConfig:
    """
    Parameters of the wearer model.

    Attributes
    ----------
    spastic_legs : tuple of str
        Legs with the reflex, canonical order (a subset of ``('left', 'right')``).
    passive_scale : Mapping[str, float]
        Read-only mapping ``hip_fe``, ``knee_fe``, ``ankle_fe`` -> multiplier (>= 0) of the
        Riener-Edrich moment, both legs.
    reflex : ReflexParameters
    calibration : CalibrationParameters
    source : str
        Where the values came from (a file path, or ``'<dict>'``), for messages.

    """

    spastic_legs: Tuple[str, ...]
    passive_scale: Mapping[str, float]
    reflex: ReflexParameters
    calibration: CalibrationParameters
    source: str = '<dict>'


class ReflexCalibration(NamedTuple):
    """Result of :func:`calibrate_reflex_gain`."""

    #: Calibrated reflex gain (N m s/rad), before ``gain_scale``.
    gain: float
    #: Knee flexion (deg) where the passive resistance at the calibration angle is ``control_nm``.
    knee_deg: float


def default_config_path() -> Path:
    """
    Path of the installed default wearer configuration.

    Returns
    -------
    pathlib.Path
        ``<share>/exo_sim/config/wearer_spastic.yaml`` located with the ament index; when the
        ament index does not know ``exo_sim`` (a bare source checkout), the source tree's
        ``config/wearer_spastic.yaml`` next to this package.

    """
    return config_file(DEFAULT_CONFIG_NAME)


def _numbers(entry: Mapping, where: str) -> dict:
    return {f: finite_number(v, f'{where}.{f}') for f, v in entry.items()}


def _at_least(values: Mapping[str, float], names: Sequence[str], where: str,
              strict: bool = False) -> None:
    for f in names:
        if values[f] < 0.0 or (strict and values[f] == 0.0):
            raise ValueError(f'{where}.{f}: must be {">" if strict else ">="} 0, '
                             f'got {values[f]!r}')


def _spastic_legs(value, where: str) -> Tuple[str, ...]:
    if not isinstance(value, (list, tuple)):
        raise ValueError(f'{where}: expected a list of legs (left, right), got {value!r}')
    for i, leg in enumerate(value):
        if leg not in SIDES:
            raise ValueError(f'{where}: unknown leg {leg!r} (expected left or right)')
        if leg in value[:i]:
            raise ValueError(f'{where}: {leg!r} listed twice')
    return tuple(s for s in SIDES if s in value)


def load_wearer_config(source: Union[None, PathLike, Mapping] = None) -> WearerConfig:
    """
    Read and check a wearer configuration.

    Parameters
    ----------
    source : None, str, pathlib.Path or Mapping, optional
        ``None``: the installed default (:func:`default_config_path`); a path: a YAML file; a
        mapping: the same structure as the YAML file, already parsed. Top-level fields:
        ``spastic_legs`` (a list of ``left``/``right``, may be empty), ``reflex`` (the fields of
        :class:`ReflexParameters`; ``gain_scale`` optional, default 1.0), ``calibration`` (the
        fields of :class:`CalibrationParameters`) and, optional, ``passive_scale`` (a mapping
        with any of ``hip_fe``, ``knee_fe``, ``ankle_fe``; default 1.0 each).

    Returns
    -------
    WearerConfig

    Raises
    ------
    ValueError
        One line, starting ``wearer_config: <file>: ``: the file cannot be read or is not valid
        YAML, a field is unknown, missing, not a finite number or out of range, a leg is
        unknown, or the calibration has no solution (see :func:`calibrate_reflex_gain`).

    """
    label, data = read_mapping(source, parameter='wearer_config',
                               default=default_config_path())
    where = f'wearer_config: {label}'
    top = mapping_fields(data, _TOP_REQUIRED, _TOP_OPTIONAL, where=where)
    legs = _spastic_legs(top['spastic_legs'], f'{where}: spastic_legs')

    scale_in = mapping_fields(top.get('passive_scale', {}), (), PASSIVE_JOINT_TYPES,
                              where=f'{where}: passive_scale')
    scale = dict.fromkeys(PASSIVE_JOINT_TYPES, 1.0)
    scale.update(_numbers(scale_in, f'{where}: passive_scale'))
    _at_least(scale, PASSIVE_JOINT_TYPES, f'{where}: passive_scale')

    reflex = _numbers(mapping_fields(top['reflex'], _REFLEX_REQUIRED, _REFLEX_OPTIONAL,
                                     where=f'{where}: reflex'), f'{where}: reflex')
    reflex.setdefault('gain_scale', 1.0)
    _at_least(reflex, ('gain_scale', 'delay', 'activation_time_constant', 'threshold_std_deg_s',
                       'stride_hysteresis'), f'{where}: reflex')
    _at_least(reflex, ('threshold_min_deg_s',), f'{where}: reflex', strict=True)

    cal = _numbers(mapping_fields(top['calibration'], _CALIBRATION_FIELDS,
                                  where=f'{where}: calibration'), f'{where}: calibration')
    config = WearerConfig(spastic_legs=legs, passive_scale=MappingProxyType(scale),
                          reflex=ReflexParameters(**reflex),
                          calibration=CalibrationParameters(**cal), source=label)
    calibrate_reflex_gain(config)  # raises when the calibration has no solution
    return config


def calibrate_reflex_gain(config: WearerConfig) -> ReflexCalibration:
    """
    Calibrate the reflex gain on the resistance of spastic and control ankles (Chung et al. 2004).

    Chung et al. (2004, Arch Phys Med Rehabil 85:1638) measured the ankle's resistance torque at
    10 deg dorsiflexion: 9.51 N m in spastic ankles, 6.21 N m in controls (means). Two steps,
    with the values of ``config.calibration``:

    1. the knee angle: the knee flexion ``k`` at which the Riener-Edrich passive resistance
       (minus our ankle moment, unscaled) at ``dorsiflexion_deg`` equals ``control_nm``. The
       ankle moment does not depend on the hip and falls strictly with knee flexion, so the
       root is unique; it is found with Newton's method on the full expression, started from
       the closed form that neglects the small exponential (``exp(-7.9763 + ...)``, ~5e-5 N m
       here): ``k0 = (2.1016 + 0.0843 dorsiflexion_deg - ln(control_nm + 1.792)) / 0.0176``.
       The resistance is convex and decreasing in ``k`` and ``k0`` lies right of the root, so
       the iterates converge (to 1e-12 deg, in two or three steps);
    2. the gain: what makes the reflex add ``target_nm - control_nm`` in a stretch at the
       constant dorsiflexion velocity ``stretch_velocity_deg_s`` with the threshold at its mean
       (and the delay and the activation settled, so the reflex torque equals its drive):
       ``gain = (target_nm - control_nm) / (v_cal - threshold_mean)``, both velocities converted
       from deg/s to rad/s, so the gain is in N m s/rad.

    Parameters
    ----------
    config : WearerConfig
        The configuration; its ``calibration`` and ``reflex.threshold_mean_deg_s`` are used.

    Returns
    -------
    ReflexCalibration
        ``(gain, knee_deg)``: the gain in N m s/rad, *before* ``reflex.gain_scale``, and the
        knee angle in deg.

    Raises
    ------
    ValueError
        ``wearer_config: <file>: calibration...`` when ``control_nm <= 0``, ``target_nm <
        control_nm``, ``stretch_velocity_deg_s <= threshold_mean_deg_s`` or the knee angle falls
        outside 0..135 deg.

    """
    cal, where = config.calibration, f'wearer_config: {config.source}: calibration'
    if cal.control_nm <= 0.0:
        raise ValueError(f'{where}.control_nm: must be > 0, got {cal.control_nm!r}')
    if cal.target_nm < cal.control_nm:
        raise ValueError(f'{where}.target_nm: must be >= calibration.control_nm '
                         f'({cal.control_nm!r}), got {cal.target_nm!r}')
    mean = config.reflex.threshold_mean_deg_s
    if cal.stretch_velocity_deg_s <= mean:
        raise ValueError(f'{where}.stretch_velocity_deg_s: must be > reflex.threshold_mean_deg_s'
                         f' ({mean!r}), got {cal.stretch_velocity_deg_s!r}')
    knee = (2.1016 + 0.0843 * cal.dorsiflexion_deg - math.log(cal.control_nm + 1.792)) / 0.0176
    for _ in range(50):
        value, slope = _ankle_resistance(knee, cal.dorsiflexion_deg)
        step = (value - cal.control_nm) / slope
        knee -= step
        if abs(step) <= 1e-12 * (1.0 + abs(knee)):
            break
    lo, hi = KNEE_RANGE_DEG
    if not lo <= knee <= hi:  # also catches a NaN
        raise ValueError(f'{where}: the knee angle where the passive resistance at '
                         f'{cal.dorsiflexion_deg!r} deg dorsiflexion is {cal.control_nm!r} N m, '
                         f'{knee:.1f} deg, is outside {lo:g}..{hi:g} deg')
    gain = (cal.target_nm - cal.control_nm) / ((cal.stretch_velocity_deg_s - mean) * _DEG)
    return ReflexCalibration(gain=gain, knee_deg=knee)


# ----------------------------------------------------------------------------------------------
# The model
# ----------------------------------------------------------------------------------------------

class _Leg:
    """State of one leg (plain attributes, for a cheap :meth:`Wearer.torque`)."""

    __slots__ = ('side', 'hip', 'knee', 'ankle', 'spastic', 'armed', 'strides', 'threshold',
                 'line', 'activation')

    def __init__(self, side: str, spastic: bool, delay_steps: int):
        self.side = side
        self.hip = ALL_JOINTS.index(f'{side}_hip_fe')
        self.knee = ALL_JOINTS.index(f'{side}_knee_fe')
        self.ankle = ALL_JOINTS.index(f'{side}_ankle_fe')
        self.spastic = spastic
        self.armed = False
        self.strides = 0
        self.threshold = 0.0
        # the ankle velocities of the last delay_steps + 1 calls, oldest first; at rest before
        self.line = deque([0.0] * (delay_steps + 1), maxlen=delay_steps + 1)
        self.activation = 0.0


class Wearer:
    """
    The wearer's joint torques, stepped once per simulator step.

    Parameters
    ----------
    config : WearerConfig, or anything :func:`load_wearer_config` takes
    dt : float
        Simulator step (s), > 0; ``reflex.delay`` must be a whole number of steps (to 1e-9).
    seed : int, optional
        Seed (>= 0) of the generator of the stride thresholds, ``np.random.default_rng(seed)``.

    Attributes
    ----------
    config : WearerConfig
    dt : float
    calibration : ReflexCalibration
        The calibrated gain (before ``gain_scale``) and knee angle.
    gain : float
        Reflex gain in use (N m s/rad): the calibrated gain times ``reflex.gain_scale``.
    delay_steps : int
        The loop delay in steps.
    alpha : float
        Activation update per step, ``1 - exp(-dt / T)`` (1 with no activation, ``T = 0``).

    Raises
    ------
    ValueError
        On a bad ``dt`` or ``seed``, or a delay that is not a whole number of steps.

    Notes
    -----
    **Once per step.** :meth:`torque` takes the *true* state at the start of the step and
    advances the model by one step (stride detection, delay line, activation); the plant holds
    the result over the step.

    **Reflex, per spastic leg, at call n** (``v_n`` the ankle F/E velocity given, rad/s,
    positive = dorsiflexion = stretching the calf; ``d = delay_steps``)::

        r_n = gain * max(0, v_(n-d) - threshold)        (v before the first call: 0)
        a_n = a_(n-1) + alpha * (r_n - a_(n-1))          (a_n = r_n when T = 0), a_(-1) = 0
        ankle torque = -a_n                              (plantarflexing)

    ``a_n`` is the activation at the end of the step under the drive ``r_n`` held over it: the
    exact discretisation of ``T a' = r - a`` for a zero-order-held input. So a velocity change
    at call n shows at call ``n + d`` (with no activation fully, with activation as the first
    ``alpha`` of a first-order rise). The delay line holds velocities; the threshold applied is
    the one current at call n.

    **Strides and thresholds.** At each call, left leg first, then right: a leg whose hip F/E
    velocity is below ``-h`` is armed; an armed leg whose hip F/E velocity is above ``+h``
    starts a stride (``strides`` + 1, disarmed) and, if spastic, draws a new threshold
    ``max(threshold_min, mean + std * z)``, ``z`` standard normal from the one generator. Each
    spastic leg draws its first threshold at construction (left, then right). A run is thus
    deterministic given the seed; the draws of one leg depend on those of the other (one
    generator, drawn in time order).

    **Explicit evaluation is stable at 1 ms.** The passive moments are stiff near the range
    limits, yet evaluating them at the start of a step (explicitly, held over the step) is
    stable while ``dt * sqrt(k / J) << 2`` (semi-implicit Euler of a spring is stable for
    ``dt * omega < 2``). The largest ``|dM/dq|`` (own joint) on Table 1's walking ranges (hip
    -10..40, knee 0..67, ankle -20..20 deg, any combination): hip 44 N m/rad (hip extended,
    knee straight), knee 152 N m/rad (knee straight, hip flexed, ankle dorsiflexed), ankle
    213 N m/rad (20 deg dorsiflexion, knee straight); with ``J`` ~ 5, 1.2 and 0.1 kg m^2 (the
    ankle including its rotor) ``dt * sqrt(k / J)`` is 0.003, 0.011 and 0.046. Over the full
    joint limits (hip -10..140, knee 0..135, ankle -60..27 deg) the worst cases are 477, 961 and
    512 N m/rad, still 0.010, 0.028 and 0.072. The coupling terms (``dM_knee/dq_ankle``, ...)
    are of the same order or smaller. The reflex is a delayed one-sided damper on the ankle
    (``gain`` ~ 19 N m s/rad calibrated): ``dt * gain / J`` ~ 0.2, no issue for the explicit
    step; its loop delay can, like the physiology it models, sustain clonus-like oscillation
    of an ankle that nothing else holds.

    """

    def __init__(self, config, *, dt: float, seed: int = 0) -> None:
        if not isinstance(config, WearerConfig):
            config = load_wearer_config(config)
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or \
                not math.isfinite(float(dt)) or float(dt) <= 0.0:
            raise ValueError(f'wearer: dt: expected a finite number > 0, got {dt!r}')
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f'wearer: seed: expected an integer >= 0, got {seed!r}')
        dt = float(dt)
        rx = config.reflex
        steps = rx.delay / dt
        if abs(steps - round(steps)) > 1e-9:
            raise ValueError(f'wearer_config: {config.source}: reflex.delay: {rx.delay!r} s is '
                             f'not a whole number of steps of dt = {dt!r} s')
        self.config = config
        self.dt = dt
        self.delay_steps = int(round(steps))
        self.calibration = calibrate_reflex_gain(config)
        self.gain = self.calibration.gain * rx.gain_scale
        tc = rx.activation_time_constant
        self.alpha = 1.0 if tc == 0.0 else -math.expm1(-dt / tc)
        self._mean = rx.threshold_mean_deg_s * _DEG
        self._std = rx.threshold_std_deg_s * _DEG
        self._min = rx.threshold_min_deg_s * _DEG
        self._h = rx.stride_hysteresis
        self._scale = tuple(config.passive_scale[j] for j in PASSIVE_JOINT_TYPES)
        self._rng = np.random.default_rng(int(seed))
        self._legs = tuple(_Leg(s, s in config.spastic_legs, self.delay_steps) for s in SIDES)
        for leg in self._legs:
            if leg.spastic:
                leg.threshold = self._draw()

    def _draw(self) -> float:
        return max(self._min, self._mean + self._std * float(self._rng.standard_normal()))

    # ------------------------------------------------------------------------------------------
    # read-only views
    # ------------------------------------------------------------------------------------------

    @property
    def joints(self) -> Tuple[str, ...]:
        """Return the six joints that get torques: hip, knee and ankle F/E of both legs."""
        return WEARER_JOINTS

    @property
    def spastic_legs(self) -> Tuple[str, ...]:
        """Return the legs with the reflex, canonical order."""
        return self.config.spastic_legs

    @property
    def thresholds(self) -> Dict[str, float]:
        """Return the current velocity threshold (rad/s) per spastic leg (a new dict)."""
        return {leg.side: leg.threshold for leg in self._legs if leg.spastic}

    @property
    def strides(self) -> Dict[str, int]:
        """Return the stride starts detected so far, per leg (both legs; a new dict)."""
        return {leg.side: leg.strides for leg in self._legs}

    # ------------------------------------------------------------------------------------------
    # torques
    # ------------------------------------------------------------------------------------------

    def passive_torque(self, q: Sequence[float]) -> np.ndarray:
        """
        Passive moments (N m, scaled) at the positions ``q``; no state is touched.

        Parameters
        ----------
        q : sequence of 12 floats
            Joint angles (rad), :data:`ALL_JOINTS` order.

        Returns
        -------
        numpy.ndarray, shape (12,)
            :func:`riener_edrich_moments` times ``passive_scale`` on hip, knee and ankle F/E,
            0 elsewhere.

        """
        q = np.asarray(q, dtype=float)
        if q.shape != (len(ALL_JOINTS),):
            raise ValueError(f'q: expected {len(ALL_JOINTS)} values, got shape {q.shape}')
        out = np.zeros(len(ALL_JOINTS))
        for leg in self._legs:
            moments = riener_edrich_moments(q[leg.hip] * _R2D, q[leg.knee] * _R2D,
                                            q[leg.ankle] * _R2D)
            for index, scale, m in zip((leg.hip, leg.knee, leg.ankle), self._scale, moments):
                out[index] = scale * float(m)
        return out

    def reflex_torque(self) -> np.ndarray:
        """Return the reflex torques (N m, 12, ALL_JOINTS order) of the last :meth:`torque`."""
        out = np.zeros(len(ALL_JOINTS))
        for leg in self._legs:
            out[leg.ankle] = -leg.activation
        return out

    def torque(self, q: Sequence[float], qdot: Sequence[float]) -> np.ndarray:
        """
        Advance the model by one step and return the wearer's joint torques for it.

        Call once per simulator step, with the true state at the start of the step.

        Parameters
        ----------
        q, qdot : sequence of 12 floats
            Joint angles (rad) and velocities (rad/s), :data:`ALL_JOINTS` order.

        Returns
        -------
        numpy.ndarray, shape (12,)
            Passive moments plus reflex torques (N m); 0 on hip A/A, hip E/I and ankle A/A.

        """
        if len(q) != 12 or len(qdot) != 12:
            raise ValueError(f'q, qdot: expected 12 values each, got {len(q)} and {len(qdot)}')
        if isinstance(q, np.ndarray):
            q = q.tolist()
        if isinstance(qdot, np.ndarray):
            qdot = qdot.tolist()
        exp, h, alpha = math.exp, self._h, self.alpha
        s_hip, s_knee, s_ankle = self._scale
        out = [0.0] * 12
        for leg in self._legs:
            v_hip = qdot[leg.hip]
            if v_hip < -h:
                leg.armed = True
            elif leg.armed and v_hip > h:
                leg.armed = False
                leg.strides += 1
                if leg.spastic:
                    leg.threshold = self._draw()
            if leg.spastic:
                line = leg.line
                line.append(qdot[leg.ankle])
                excess = line[0] - leg.threshold
                drive = self.gain * excess if excess > 0.0 else 0.0
                if alpha == 1.0:
                    leg.activation = drive
                else:
                    leg.activation += alpha * (drive - leg.activation)
            ph = q[leg.hip] * _R2D
            pk = q[leg.knee] * _R2D
            pa = -q[leg.ankle] * _R2D  # the paper's phi_A: plantarflexion positive
            out[leg.hip] = s_hip * (exp(1.4655 - 0.0034 * pk - 0.0750 * ph)
                                    - exp(1.3403 - 0.0226 * pk + 0.0305 * ph) + 8.072)
            out[leg.knee] = s_knee * (exp(1.800 - 0.0460 * pa - 0.0352 * pk + 0.0217 * ph)
                                      - exp(-3.971 - 0.0004 * pa + 0.0495 * pk - 0.0128 * ph)
                                      - 4.820 + exp(2.220 - 0.150 * pk))
            out[leg.ankle] = -s_ankle * (exp(2.1016 - 0.0843 * pa - 0.0176 * pk)
                                         - exp(-7.9763 + 0.1949 * pa + 0.0008 * pk)
                                         - 1.792) - leg.activation
        return np.array(out)

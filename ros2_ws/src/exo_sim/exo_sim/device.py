"""
The emulated device between the control law and the leg: what real drives add (no ROS).

Per actuated joint, four imperfections of a geared electric drive on a fieldbus, each a value
of ``config/device_*.yaml`` (:func:`load_device_config`):

* **encoder quantization**: the drive reads the joint angle in counts of ``2 pi / 2**bits``
  (nearest count);
* **drive-reported velocity**: the finite difference of the quantized angle over one cycle,
  optionally through the drive's first-order low-pass filter (``velocity_filter_hz``);
* **measure-to-actuate delay** ``delay_cycles`` (whole 1 ms cycles, 0 = the ideal loop, where
  the state of step k drives the torque from step k on): as on EtherCAT, where the value read
  in cycle i was latched at SYNC i-2 and the command computed in cycle i is applied at SYNC
  i+1, one cycle of it is on the command side and the rest on the measurement side;
* **current-loop lag**: the joint torque follows the (saturated) command through a first-order
  lag of bandwidth ``current_bandwidth_hz`` (0 = ideal);

and the gearbox's **stick-slip friction** (breakaway, sliding Coulomb friction, Stribeck
velocity), which :class:`exo_sim.plant.ExoPlant` integrates (``stick_slip=``).

:class:`DriveSensing` turns the plant's true state into what the controllers read;
:class:`DriveActuation` turns their commands into the torque the joints get. Both keep state
(one call per step, in step order), so a run is as deterministic as the plant.
:class:`CommandDelay` is a pure delay line of whole steps on the commands, no device
(the in-process experiment's ``--command-delay``: the transport delay of a realtime loop).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Sequence, Tuple, Union

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS, finite_number
from exo_sim.config_source import config_file, joint_section, mapping_fields, read_mapping

__all__ = ['DriveDevice', 'DeviceConfig', 'load_device_config', 'DriveSensing',
           'DriveActuation', 'CommandDelay', 'stick_slip_arrays', 'ENCODER_BITS_RANGE']

PathLike = Union[str, Path]

#: File name of the default device configuration in ``share/exo_sim/config``.
DEFAULT_DEVICE_NAME = 'device_rehab.yaml'
#: Allowed encoder resolutions, bits per output turn (inclusive).
ENCODER_BITS_RANGE = (8, 32)
_FIELDS = ('rated_torque', 'encoder_bits', 'velocity_filter_hz', 'delay_cycles',
           'current_bandwidth_hz', 'breakaway', 'sliding', 'stribeck_velocity')
_INTEGER_FIELDS = ('encoder_bits', 'delay_cycles')


@dataclass(frozen=True)
class DriveDevice:
    """
    The device of one actuated joint, referred to the joint (gearbox output).

    Attributes
    ----------
    rated_torque : float
        Rated (continuous) torque of the drive, N m, > 0: the scale of the breakaway torque.
    encoder_bits : int
        Encoder resolution at the output, bits per turn (8-32).
    velocity_filter_hz : float
        Cut-off of the drive's first-order velocity filter, Hz (0: the raw difference).
    delay_cycles : int
        Measure-to-actuate delay, whole cycles, >= 0.
    current_bandwidth_hz : float
        Bandwidth of the current (torque) loop, Hz (0: the torque equals the command).
    breakaway : float
        Static friction, N m: the torque a joint at rest must exceed to move, >= sliding.
    sliding : float
        Coulomb friction while sliding, N m, >= 0.
    stribeck_velocity : float
        Velocity over which the friction falls from breakaway to sliding, rad/s, > 0.

    """

    rated_torque: float
    encoder_bits: int
    velocity_filter_hz: float
    delay_cycles: int
    current_bandwidth_hz: float
    breakaway: float
    sliding: float
    stribeck_velocity: float

    @property
    def resolution(self) -> float:
        """One encoder count, rad."""
        return 2.0 * math.pi / 2.0 ** self.encoder_bits

    @property
    def actuation_delay(self) -> int:
        """Cycles of the delay on the command side (1 when there is any delay)."""
        return min(self.delay_cycles, 1)

    @property
    def sensing_delay(self) -> int:
        """Cycles of the delay on the measurement side (the rest)."""
        return self.delay_cycles - self.actuation_delay


@dataclass(frozen=True)
class DeviceConfig:
    """
    The devices of the ten actuated joints.

    Attributes
    ----------
    drives : Mapping[str, DriveDevice]
        Read-only mapping actuated joint -> device, canonical order.
    source : str
        Where the values came from (a path or ``'<dict>'``), for messages.

    """

    drives: Mapping[str, DriveDevice]
    source: str = '<dict>'


def _integer(value, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f'{where}: expected a whole number, got {value!r}')
    return int(value)


def _drive(entry, where: str) -> DriveDevice:
    entry = mapping_fields(entry, _FIELDS, where=where, list_known=True)
    v = {f: _integer(entry[f], f'{where}.{f}') if f in _INTEGER_FIELDS
         else finite_number(entry[f], f'{where}.{f}') for f in _FIELDS}
    low, high = ENCODER_BITS_RANGE
    if not low <= v['encoder_bits'] <= high:
        raise ValueError(f'{where}.encoder_bits: must be {low}-{high} bits per turn, got '
                         f'{v["encoder_bits"]}')
    if v['delay_cycles'] < 0:
        raise ValueError(f'{where}.delay_cycles: must be >= 0 cycles, got {v["delay_cycles"]}')
    for f in ('rated_torque', 'stribeck_velocity'):
        if v[f] <= 0.0:
            raise ValueError(f'{where}.{f}: must be > 0, got {v[f]!r}')
    for f in ('velocity_filter_hz', 'current_bandwidth_hz', 'breakaway', 'sliding'):
        if v[f] < 0.0:
            raise ValueError(f'{where}.{f}: must be >= 0, got {v[f]!r}')
    if v['breakaway'] < v['sliding']:
        raise ValueError(f'{where}.breakaway: {v["breakaway"]!r} N m is below the sliding '
                         f'friction {v["sliding"]!r} N m (a joint breaks away at no less than '
                         'it slides)')
    return DriveDevice(**v)


def default_device_path() -> Path:
    """Path of the installed ``config/device_rehab.yaml`` (the source tree's when bare)."""
    return config_file(DEFAULT_DEVICE_NAME)


def load_device_config(source: Union[None, PathLike, Mapping] = None) -> DeviceConfig:
    """
    Read and check a device configuration.

    Parameters
    ----------
    source : None, str, pathlib.Path or Mapping
        ``None``: the installed ``device_rehab.yaml``; a path to a YAML file; or the parsed
        mapping. One top-level key, ``drives``, with exactly the ten actuated joints, each with
        every field of :class:`DriveDevice`.

    Raises
    ------
    ValueError
        One line naming the source, the joint and the field: unreadable or malformed file, a
        missing, unknown, non-numeric or out-of-range field (encoder bits outside 8-32, a
        negative delay, a breakaway below the sliding friction, ...).

    """
    label, data = read_mapping(source, parameter='device_config',
                               default=default_device_path())
    where = f'device_config: {label}'
    unknown = sorted(set(map(str, data)) - {'drives'})
    if unknown:
        raise ValueError(f'{where}: unknown top-level key(s) {", ".join(unknown)} (known: '
                         'drives)')
    drives_in = joint_section(data, 'drives', ACTUATED_JOINTS, where, 'actuated joint name')
    drives = {n: _drive(drives_in[n], f'{where}: drives.{n}') for n in ACTUATED_JOINTS}
    return DeviceConfig(drives=MappingProxyType(drives), source=label)


def stick_slip_arrays(config: DeviceConfig, names: Sequence[str] = ACTUATED_JOINTS
                      ) -> Tuple[Tuple[float, ...], Tuple[float, ...], Tuple[float, ...]]:
    """Breakaway, sliding friction and Stribeck velocity of ``names``, for the plant."""
    drives = [config.drives[n] for n in names]
    return (tuple(d.breakaway for d in drives), tuple(d.sliding for d in drives),
            tuple(d.stribeck_velocity for d in drives))


def _lowpass_gain(cutoff_hz: float, dt: float) -> float:
    """Gain ``1 - exp(-2 pi f dt)`` of a first-order filter sampled at ``dt`` (1: none)."""
    return 1.0 if cutoff_hz <= 0.0 else 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


class DriveSensing:
    """
    What the drives report of the true joint state: quantized, differentiated, filtered, late.

    Per actuated joint and step k, from the true angle ``q_k``:

    * ``c_k = round(q_k / r) * r`` (``r`` one encoder count);
    * ``w_k = (c_k - c_{k-1}) / dt``, and with the drive's filter ``v_k = v_{k-1} +
      g (w_k - v_{k-1})``, ``g = 1 - exp(-2 pi f dt)`` (no filter: ``v_k = w_k``);
    * published at step k: ``(c, v)`` of step ``k - s``, ``s`` the sensing delay
      (:attr:`DriveDevice.sensing_delay`); before step ``s``, step 0's.

    The drive was running before step 0: ``c_{-1}`` is the count of ``q_0 - dt qdot_0`` and
    ``v_{-1} = qdot_0``. The passive joints (no drive) pass through unchanged.

    Parameters
    ----------
    config : DeviceConfig
    dt : float
        The cycle, s.
    joints : sequence of str
        The state vector's entries (default all 12, canonical order).

    """

    def __init__(self, config: DeviceConfig, *, dt: float,
                 joints: Sequence[str] = ALL_JOINTS) -> None:
        self._joints = tuple(joints)
        self._index = [self._joints.index(n) for n in ACTUATED_JOINTS]
        drives = [config.drives[n] for n in ACTUATED_JOINTS]
        self._res = [d.resolution for d in drives]
        self._gain = [_lowpass_gain(d.velocity_filter_hz, dt) for d in drives]
        self._delay = [d.sensing_delay for d in drives]
        self._dt = float(dt)
        self._count = None   # previous counts (rad), per actuated joint
        self._vel = None     # previous filtered velocities
        self._lines = [deque(maxlen=s + 1) for s in self._delay]

    @staticmethod
    def _quantize(q: float, res: float) -> float:
        return math.floor(q / res + 0.5) * res

    def apply(self, q: Sequence[float], qdot: Sequence[float]
              ) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
        """
        Return step k's reported ``(q, qdot)`` from the true ones (call once per step).

        Parameters
        ----------
        q, qdot : sequence of float
            The true state, one value per entry of ``joints``.

        """
        q_out = list(q)
        v_out = list(qdot)
        if self._count is None:
            self._count = [self._quantize(q[j] - self._dt * qdot[j], r)
                           for j, r in zip(self._index, self._res)]
            self._vel = [qdot[j] for j in self._index]
        dt = self._dt
        for i, j in enumerate(self._index):
            count = self._quantize(q[j], self._res[i])
            raw = (count - self._count[i]) / dt
            vel = self._vel[i] + self._gain[i] * (raw - self._vel[i])
            self._count[i] = count
            self._vel[i] = vel
            line = self._lines[i]
            line.append((count, vel))
            q_out[j], v_out[j] = line[0]
        return tuple(q_out), tuple(v_out)


class DriveActuation:
    """
    The torque the joints get from the commands: the command-side delay and the current loop.

    Per actuated joint and step k, from the saturated command ``u_k``:

    * the command applied over step k is ``u_{k-a}`` (``a`` the actuation delay, 0 or 1
      cycle; 0 torque before the first command arrives);
    * the torque follows it through the current loop's first-order lag, ``omega = 2 pi f``:
      ``tau(t) = u + (tau_k - u) exp(-omega t)`` over the step, so the plant gets the step's
      mean ``u + (tau_k - u) (1 - exp(-omega dt)) / (omega dt)`` and the next step starts at
      ``tau_{k+1} = u + (tau_k - u) exp(-omega dt)`` (the drive starts at 0 N m). With
      ``f = 0`` the torque is the command.

    Parameters
    ----------
    config : DeviceConfig
    dt : float
    limits : sequence of float
        The drives' torque limits (N m, canonical actuated order): the command is saturated
        first, as the drive clips its current reference.

    """

    def __init__(self, config: DeviceConfig, *, dt: float, limits: Sequence[float]) -> None:
        drives = [config.drives[n] for n in ACTUATED_JOINTS]
        self._limits = [float(v) for v in limits]
        self._lines = [deque([0.0] * d.actuation_delay, maxlen=d.actuation_delay + 1)
                       for d in drives]
        self._decay = []
        self._mean = []
        for d in drives:
            if d.current_bandwidth_hz > 0.0:
                a = 2.0 * math.pi * d.current_bandwidth_hz * dt
                self._decay.append(math.exp(-a))
                self._mean.append(-math.expm1(-a) / a)
            else:
                self._decay.append(0.0)
                self._mean.append(0.0)
        self._torque = [0.0] * len(drives)

    def apply(self, commands: Sequence[float]) -> list:
        """
        Return the mean joint torques of this step for the commands of this step (call once).

        Parameters
        ----------
        commands : sequence of 10 float
            The controllers' commands, N m, canonical actuated order.

        """
        out = []
        for i, u in enumerate(commands):
            limit = self._limits[i]
            u = limit if u > limit else -limit if u < -limit else float(u)
            line = self._lines[i]
            line.append(u)
            u = line[0]
            start = self._torque[i]
            out.append(u + (start - u) * self._mean[i])
            self._torque[i] = u + (start - u) * self._decay[i]
        return out


class CommandDelay:
    """
    A pure delay line on the commands: the command of step k is applied at step k + N.

    Per step k, ``apply(u_k)`` returns ``u_{k-N}``; before step N, when no command has
    arrived yet, zero torque (what :class:`DriveActuation` gives before its first command, and
    what the realtime simulator applies to a joint without a command: safe torque off). Nothing
    else: no saturation, no lag. With ``steps`` 0 the commands pass through unchanged.

    Parameters
    ----------
    steps : int
        The delay N, whole steps (cycles), >= 0.
    size : int
        Commands per step (> 0), e.g. the 10 actuated joints.

    Raises
    ------
    ValueError
        ``steps`` or ``size`` not a whole number in range.

    """

    def __init__(self, *, steps: int, size: int = len(ACTUATED_JOINTS)) -> None:
        self.steps = _integer(steps, 'command delay steps')
        if self.steps < 0:
            raise ValueError(f'command delay steps: must be >= 0, got {self.steps}')
        self.size = _integer(size, 'command delay size')
        if self.size < 1:
            raise ValueError(f'command delay size: must be > 0, got {self.size}')
        zero = (0.0,) * self.size
        self._line = deque([zero] * self.steps, maxlen=self.steps + 1)

    def apply(self, commands: Sequence[float]) -> list:
        """
        Return the commands to apply at this step for the commands of this step (call once).

        Parameters
        ----------
        commands : sequence of float
            This step's commands, ``size`` values.

        Raises
        ------
        ValueError
            Not ``size`` values.

        """
        if len(commands) != self.size:
            raise ValueError(f'command delay: expected {self.size} commands, got '
                             f'{len(commands)}')
        if self.steps == 0:
            return list(commands)
        line = self._line
        line.append(tuple(float(u) for u in commands))
        return list(line[0])

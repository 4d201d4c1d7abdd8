"""
Geared-drive model of the exoskeleton's actuated joints, and the passive ankle A/A spring-damper.

Plain Python + numpy (no ROS, no PyBullet). Every actuated joint is driven by an electric motor
behind a high-ratio gearbox (harmonic-drive type). Seen from the joint (the gearbox output), such a
drive adds three things to the rigid-body dynamics of the leg:

* a **torque limit** ``tau_max``: the command is saturated to ``[-tau_max, tau_max]``;
* **friction** ``f(qdot) = b * qdot + F_c * tanh(qdot / v_eps)``: viscous friction ``b`` (gearbox
  viscous losses plus the back-EMF damping of the motor, both reflected through the gear ratio) and
  Coulomb friction ``F_c`` smoothed with ``tanh`` over the velocity scale ``v_eps``. The smooth
  ``tanh`` law is chosen instead of PyBullet's joint friction (a velocity motor with a force
  budget, i.e. a constraint solved inside ``stepSimulation``) because it is a smooth monotone
  function of the velocity that the plant can integrate implicitly in its own solve together
  with the reflected inertia (backward Euler, see :mod:`exo_sim.plant`: stable at 1 ms however
  steep), and because it leaves the PyBullet velocity motors disabled, as torque control
  requires. Below ``|qdot| ~ v_eps`` it acts as a steep viscous
  damper (slope ``F_c / v_eps``), not as true stiction: a joint under a constant load smaller
  than ``F_c`` creeps at ``~ v_eps * atanh(load / F_c)`` instead of sticking;
* a **reflected rotor inertia** ``J_r = N**2 * J_rotor`` (rotor plus wave generator inertia
  ``J_rotor`` on the motor side, gear ratio ``N``): the rotor spins ``N`` times faster than the
  joint, so its kinetic energy is that of an inertia ``N**2 * J_rotor`` on the joint. This is the
  "armature" of MuJoCo/Drake; PyBullet has none, and :class:`exo_sim.plant.ExoPlant` adds it
  exactly to the diagonal of the joint-space mass matrix.

The passive ankle A/A has no drive: a spring-damper ``tau = -k (q - q_rest) - c qdot`` returns the
foot towards level.

Parameters live in ``config/actuators.yaml`` (installed to ``share/exo_sim/config``), keyed by the
ten actuated joint names (section ``drives``) and the two passive joints (section ``passive``);
:func:`load_actuator_config` reads and checks them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS, finite_number
from exo_sim.config_source import config_file, joint_section, mapping_fields, read_mapping

PACKAGE = 'exo_sim'
#: File name of the default actuator configuration in ``share/exo_sim/config``.
DEFAULT_CONFIG_NAME = 'actuators.yaml'
#: The passive joints (canonical order): the two ankle A/A joints.
PASSIVE_JOINTS: Tuple[str, ...] = tuple(n for n in ALL_JOINTS if n not in ACTUATED_JOINTS)

PathLike = Union[str, Path]

_DRIVE_FIELDS = ('torque_limit', 'gear_ratio', 'rotor_inertia', 'viscous', 'coulomb',
                 'coulomb_velocity')
_PASSIVE_FIELDS = ('stiffness', 'damping', 'rest_angle')


@dataclass(frozen=True)
class DriveParameters:
    """
    Parameters of one geared drive, referred to the joint (gearbox output) unless noted.

    Attributes
    ----------
    torque_limit : float
        Saturation of the joint torque (N m), > 0.
    gear_ratio : float
        Gear ratio ``N`` (motor turns per joint turn), > 0.
    rotor_inertia : float
        Motor-side inertia ``J_rotor`` (rotor plus wave generator, kg m^2), >= 0.
    viscous : float
        Viscous friction ``b`` (N m s/rad), >= 0.
    coulomb : float
        Coulomb friction ``F_c`` (N m), >= 0.
    coulomb_velocity : float
        Velocity scale ``v_eps`` (rad/s) of the ``tanh`` smoothing of the Coulomb term, > 0.

    """

    torque_limit: float
    gear_ratio: float
    rotor_inertia: float
    viscous: float
    coulomb: float
    coulomb_velocity: float

    @property
    def reflected_inertia(self) -> float:
        """Reflected rotor inertia ``J_r = N**2 * J_rotor`` (kg m^2) seen by the joint."""
        return self.gear_ratio ** 2 * self.rotor_inertia


@dataclass(frozen=True)
class PassiveParameters:
    """
    Spring-damper of a passive joint.

    Attributes
    ----------
    stiffness : float
        ``k`` (N m/rad), >= 0.
    damping : float
        ``c`` (N m s/rad), >= 0.
    rest_angle : float
        Angle (rad) where the spring is relaxed.

    """

    stiffness: float
    damping: float
    rest_angle: float


@dataclass(frozen=True)
class ActuatorConfig:
    """
    Drives of the actuated joints and spring-dampers of the passive joints.

    Attributes
    ----------
    drives : Mapping[str, DriveParameters]
        Read-only mapping, actuated joint name -> drive, in canonical order.
    passive : Mapping[str, PassiveParameters]
        Read-only mapping, passive joint name -> spring-damper, in canonical order.
    source : str
        Where the values came from (a file path, or ``'<dict>'``), for messages.

    """

    drives: Mapping[str, DriveParameters]
    passive: Mapping[str, PassiveParameters]
    source: str = '<dict>'

    def drive(self, joint: str) -> DriveParameters:
        """Return the drive of actuated joint ``joint``; ValueError if there is none."""
        try:
            return self.drives[joint]
        except KeyError:
            raise ValueError(f'joint: {joint!r} is not an actuated joint') from None


def default_config_path() -> Path:
    """
    Path of the installed default actuator configuration.

    Returns
    -------
    pathlib.Path
        ``<share>/exo_sim/config/actuators.yaml`` located with the ament index; when the ament
        index does not know ``exo_sim`` (a bare source checkout), the source tree's
        ``config/actuators.yaml`` next to this package.

    """
    return config_file(DEFAULT_CONFIG_NAME)


def _fields(entry, fields: Sequence[str], where: str) -> dict:
    return {f: finite_number(v, f'{where}.{f}')
            for f, v in mapping_fields(entry, fields, where=where).items()}


def _drive(entry, where: str) -> DriveParameters:
    v = _fields(entry, _DRIVE_FIELDS, where)
    for f in ('torque_limit', 'gear_ratio', 'coulomb_velocity'):
        if v[f] <= 0.0:
            raise ValueError(f'{where}.{f}: must be > 0, got {v[f]!r}')
    for f in ('rotor_inertia', 'viscous', 'coulomb'):
        if v[f] < 0.0:
            raise ValueError(f'{where}.{f}: must be >= 0, got {v[f]!r}')
    return DriveParameters(**v)


def _passive(entry, where: str) -> PassiveParameters:
    v = _fields(entry, _PASSIVE_FIELDS, where)
    for f in ('stiffness', 'damping'):
        if v[f] < 0.0:
            raise ValueError(f'{where}.{f}: must be >= 0, got {v[f]!r}')
    return PassiveParameters(**v)


def load_actuator_config(source: Union[None, PathLike, Mapping] = None) -> ActuatorConfig:
    """
    Read and check an actuator configuration.

    Parameters
    ----------
    source : None, str, pathlib.Path or Mapping, optional
        ``None``: the installed default (:func:`default_config_path`); a path: a YAML file; a
        mapping: the same structure as the YAML file, already parsed. The structure is two
        sections, ``drives`` (exactly the ten actuated joints, each with ``torque_limit``,
        ``gear_ratio``, ``rotor_inertia``, ``viscous``, ``coulomb``, ``coulomb_velocity``) and
        ``passive`` (exactly the two ankle A/A joints, each with ``stiffness``, ``damping``,
        ``rest_angle``). Other top-level keys are not allowed.

    Returns
    -------
    ActuatorConfig

    Raises
    ------
    ValueError
        If the file cannot be read or any joint or field is missing, unknown, not a finite number
        or out of range; the message names the source, the joint and the field.

    """
    label, data = read_mapping(source, parameter='actuator_config',
                               default=default_config_path())
    where = f'actuator_config: {label}'
    unknown = sorted(set(map(str, data)) - {'drives', 'passive'})
    if unknown:
        raise ValueError(f'{where}: unknown top-level key(s) {", ".join(unknown)}')
    drives_in = joint_section(data, 'drives', ACTUATED_JOINTS, where)
    passive_in = joint_section(data, 'passive', PASSIVE_JOINTS, where)
    drives = {n: _drive(drives_in[n], f'{where}: drives.{n}') for n in ACTUATED_JOINTS}
    passive = {n: _passive(passive_in[n], f'{where}: passive.{n}') for n in PASSIVE_JOINTS}
    return ActuatorConfig(drives=MappingProxyType(drives), passive=MappingProxyType(passive),
                          source=label)


# ----------------------------------------------------------------------------------------------
# The model, vectorised (one array entry per joint)
# ----------------------------------------------------------------------------------------------

def saturate(torque, limit) -> np.ndarray:
    """
    Saturate torques: ``clip(torque, -limit, limit)`` element-wise.

    Parameters
    ----------
    torque, limit : array_like
        Commanded torques (N m) and their positive limits (N m), broadcastable.

    Returns
    -------
    numpy.ndarray

    """
    limit = np.asarray(limit, dtype=float)
    return np.clip(np.asarray(torque, dtype=float), -limit, limit)


def friction_torque(qdot, viscous, coulomb, coulomb_velocity) -> np.ndarray:
    """
    Drive friction ``b * qdot + F_c * tanh(qdot / v_eps)`` (N m), opposing the motion.

    Parameters
    ----------
    qdot : array_like
        Joint velocities (rad/s).
    viscous, coulomb, coulomb_velocity : array_like
        ``b`` (N m s/rad), ``F_c`` (N m) and ``v_eps`` (rad/s, > 0), broadcastable to ``qdot``.

    Returns
    -------
    numpy.ndarray
        The friction torque; the torque it exerts on the joint is its negative.

    """
    qdot = np.asarray(qdot, dtype=float)
    return viscous * qdot + coulomb * np.tanh(qdot / coulomb_velocity)


def friction_slope(qdot, viscous, coulomb, coulomb_velocity) -> np.ndarray:
    """
    Return the derivative of :func:`friction_torque` with respect to ``qdot`` (N m s/rad), >= 0.

    ``b + (F_c / v_eps) * (1 - tanh(qdot / v_eps)**2)``: the Jacobian of the friction in the
    plant's Newton solve of its backward-Euler step.
    """
    th = np.tanh(np.asarray(qdot, dtype=float) / coulomb_velocity)
    return viscous + (coulomb / coulomb_velocity) * (1.0 - th * th)


def passive_torque(q, qdot, stiffness, damping, rest_angle) -> np.ndarray:
    """Spring-damper torque ``-k (q - q_rest) - c qdot`` (N m) on a passive joint."""
    return (-np.asarray(stiffness, dtype=float) * (np.asarray(q, dtype=float) - rest_angle)
            - np.asarray(damping, dtype=float) * np.asarray(qdot, dtype=float))


class DriveBank:
    """
    The drives of a list of actuated joints, as read-only arrays (one entry per joint).

    Parameters
    ----------
    config : ActuatorConfig
    names : sequence of str, optional
        Actuated joints, in the order of the arrays; default all ten in canonical order.

    Attributes
    ----------
    names : tuple of str
    torque_limit, viscous, coulomb, coulomb_velocity, reflected_inertia : numpy.ndarray
        Per-joint values (N m, N m s/rad, N m, rad/s, kg m^2).

    """

    def __init__(self, config: ActuatorConfig, names: Optional[Sequence[str]] = None):
        names = tuple(ACTUATED_JOINTS if names is None else names)
        drives = [config.drive(n) for n in names]
        self.names = names

        def arr(values):
            a = np.array(values, dtype=float)
            a.setflags(write=False)
            return a

        self.torque_limit = arr([d.torque_limit for d in drives])
        self.viscous = arr([d.viscous for d in drives])
        self.coulomb = arr([d.coulomb for d in drives])
        self.coulomb_velocity = arr([d.coulomb_velocity for d in drives])
        self.reflected_inertia = arr([d.reflected_inertia for d in drives])

    def saturate(self, torque) -> np.ndarray:
        """Commanded torques (N m, in :attr:`names` order) clipped to the limits."""
        return saturate(torque, self.torque_limit)

    def friction(self, qdot) -> np.ndarray:
        """Friction torques (N m) at velocities ``qdot`` (rad/s, :attr:`names` order)."""
        return friction_torque(qdot, self.viscous, self.coulomb, self.coulomb_velocity)

    def friction_slope(self, qdot) -> np.ndarray:
        """``d friction / d qdot`` (N m s/rad) at ``qdot``."""
        return friction_slope(qdot, self.viscous, self.coulomb, self.coulomb_velocity)

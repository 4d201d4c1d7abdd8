"""
The effective joint inertia J of the exoskeleton model, without a physics engine.

Plain Python + numpy (no ROS, no PyBullet). What a joint "feels" when it accelerates alone is the
diagonal element ``M_ii(q)`` of the joint-space mass matrix plus the reflected rotor inertia of
its drive ``J_r = N**2 * J_rotor``; that is the J of the second-order TDE law's stability
condition ``M_bar < 2*J`` (:mod:`exo_control.laws`) and what
:meth:`exo_sim.plant.ExoPlant.effective_inertia` returns from PyBullet's
``calculateMassMatrix`` (the tests compare the two at several poses and wearers).

Rigid part, by the composite-rigid-body method restricted to the diagonal: with ``a_i`` the unit
axis of joint ``i`` and ``p_i`` a point on it (the joint frame's origin), both in the pelvis frame
at pose ``q``,

    M_ii = sum over the links b distal to joint i of
           a_i . I_b . a_i + m_b * |a_i x (c_b - p_i)|**2

(``m_b``, ``c_b``, ``I_b``: mass, centre of mass and inertia about it, in the pelvis frame): the
composite inertia of the subtree about the joint axis. The links' masses and inertias are read
from the URDF (the text :func:`exo_description.generate_urdf.build_urdf` generates for the wearer,
i.e. exactly what the plant loads; ``<origin rpy>`` is ``Rz(yaw) Ry(pitch) Rx(roll)``, a revolute
joint rotates its child about ``<axis>`` in the joint frame).

Drive part: ``gear_ratio`` and ``rotor_inertia`` per actuated joint from an actuator YAML in
exo_sim's format (``drives: {<joint>: {gear_ratio: N, rotor_inertia: J_rotor, ...}}``, e.g.
``exo_sim/config/actuators_rehab.yaml``), read here directly so that a controller needs neither
exo_sim nor PyBullet; the passive ankle A/A has no drive (``J_r = 0``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Mapping, Optional, Union
import xml.etree.ElementTree as ET

import numpy as np

from .model import ACTUATED_JOINTS, ALL_JOINTS, finite_number, read_yaml_mapping

__all__ = ['rigid_joint_inertia', 'reflected_inertia', 'effective_inertia']

PathLike = Union[str, Path]


def _floats(text: Optional[str], n: int, where: str) -> np.ndarray:
    values = (text or ' '.join(['0'] * n)).split()
    if len(values) != n:
        raise ValueError(f'urdf: {where}: expected {n} numbers, got {text!r}')
    try:
        return np.array([float(v) for v in values])
    except ValueError:
        raise ValueError(f'urdf: {where}: expected {n} numbers, got {text!r}') from None


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _origin(elem, where: str):
    org = elem.find('origin') if elem is not None else None
    if org is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(org.get('xyz'), 3, f'{where} origin xyz')
    rpy = _floats(org.get('rpy'), 3, f'{where} origin rpy')
    return xyz, _rpy(*rpy)


def rigid_joint_inertia(urdf_text: Optional[str] = None, *, body_mass: float = 75.0,
                        body_height: float = 1.75,
                        positions: Optional[Mapping[str, float]] = None) -> Dict[str, float]:
    """
    Diagonal of the rigid-body joint-space mass matrix, ``M_ii(q)`` (kg m^2), per joint.

    Parameters
    ----------
    urdf_text : str, optional
        The URDF; default ``build_urdf(body_mass, body_height)`` (what the plant loads).
    body_mass, body_height : float, keyword-only
        The wearer of the generated URDF (kg, m); ignored when ``urdf_text`` is given.
    positions : mapping, optional
        Joint angles (rad) of the pose; joints left out are at 0 (the neutral pose).

    Returns
    -------
    dict
        Every movable (revolute/continuous) joint of the URDF -> ``M_ii``; for the project's
        URDF the 12 joints of :data:`exo_description.model.ALL_JOINTS`.

    Raises
    ------
    ValueError
        For a malformed URDF, an unknown joint in ``positions`` or a non-finite angle.

    """
    if urdf_text is None:
        from .generate_urdf import build_urdf
        urdf_text = build_urdf(body_mass=body_mass, body_height=body_height)
    try:
        robot = ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ValueError(f'urdf: not valid XML ({exc})') from None
    links = {}
    for link in robot.findall('link'):
        inertial = link.find('inertial')
        if inertial is None:
            links[link.get('name')] = None
            continue
        name = link.get('name')
        xyz, rot = _origin(inertial, f'link {name} inertial')
        mass_el, inertia_el = inertial.find('mass'), inertial.find('inertia')
        if mass_el is None or inertia_el is None:
            raise ValueError(f'urdf: link {name}: inertial without mass or inertia')
        mass = finite_number(float(mass_el.get('value', 'nan')), f'urdf: link {name} mass')
        i = {k: float(inertia_el.get(k, '0')) for k in ('ixx', 'ixy', 'ixz', 'iyy', 'iyz',
                                                        'izz')}
        tensor = np.array([[i['ixx'], i['ixy'], i['ixz']], [i['ixy'], i['iyy'], i['iyz']],
                           [i['ixz'], i['iyz'], i['izz']]])
        links[name] = (mass, xyz, rot @ tensor @ rot.T)   # COM and inertia in the link frame
    joints = {}
    children = {}
    for joint in robot.findall('joint'):
        name = joint.get('name')
        parent, child = joint.find('parent').get('link'), joint.find('child').get('link')
        xyz, rot = _origin(joint, f'joint {name}')
        axis = _floats(joint.find('axis').get('xyz') if joint.find('axis') is not None
                       else '1 0 0', 3, f'joint {name} axis')
        norm = float(np.linalg.norm(axis))
        movable = joint.get('type') in ('revolute', 'continuous')
        if movable and not norm > 0.0:
            raise ValueError(f'urdf: joint {name}: zero axis')
        joints[name] = (parent, child, xyz, rot, axis / norm if norm else axis, movable)
        children.setdefault(parent, []).append(name)
    q = {}
    for name, value in (positions or {}).items():
        if name not in joints or not joints[name][5]:
            raise ValueError(f'positions: unknown joint {name!r}')
        q[name] = finite_number(value, f'positions: {name}')
    child_links = {j[1] for j in joints.values()}
    roots = [n for n in links if n not in child_links]
    if len(roots) != 1:
        raise ValueError(f'urdf: expected one root link, got {roots}')

    # forward kinematics: each link's frame (R, p) in the root frame; each joint's axis and origin
    frames = {roots[0]: (np.eye(3), np.zeros(3))}
    axes = {}
    order = []
    stack = [roots[0]]
    while stack:
        link = stack.pop()
        order.append(link)
        r_parent, p_parent = frames[link]
        for jname in children.get(link, ()):
            _, child, xyz, rot, axis, movable = joints[jname]
            r_joint = r_parent @ rot
            p_joint = p_parent + r_parent @ xyz
            r_child = r_joint @ _axis_rotation(axis, q.get(jname, 0.0)) if movable else r_joint
            frames[child] = (r_child, p_joint)
            if movable:
                axes[jname] = (r_joint @ axis, p_joint)
            stack.append(child)

    def distal(link):
        out = [link]
        for jname in children.get(link, ()):
            out += distal(joints[jname][1])
        return out

    bodies = {}
    for link in order:
        data = links.get(link)
        if data is None:
            continue
        mass, com, inertia = data
        r, p = frames[link]
        bodies[link] = (mass, p + r @ com, r @ inertia @ r.T)
    out = {}
    for jname, (axis, point) in axes.items():
        total = 0.0
        for link in distal(joints[jname][1]):
            if link not in bodies:
                continue
            mass, com, inertia = bodies[link]
            arm = np.cross(axis, com - point)
            total += float(axis @ inertia @ axis) + mass * float(arm @ arm)
        out[jname] = total
    ordered = [n for n in ALL_JOINTS if n in out] + [n for n in out if n not in ALL_JOINTS]
    return {n: out[n] for n in ordered}


def reflected_inertia(actuator_config: Union[PathLike, Mapping]) -> Dict[str, float]:
    """
    Reflected rotor inertia ``N**2 * J_rotor`` (kg m^2) of every actuated joint's drive.

    Parameters
    ----------
    actuator_config : path or mapping
        An actuator YAML in exo_sim's format (or its parsed mapping); only each drive's
        ``gear_ratio`` (> 0) and ``rotor_inertia`` (>= 0) are read (exo_sim's loader checks
        the rest when the plant loads the file).

    Returns
    -------
    dict
        The 10 actuated joints (canonical order) -> J_r.

    Raises
    ------
    ValueError
        If the file cannot be read, or a drive or one of the two fields is missing or bad.

    """
    if isinstance(actuator_config, Mapping):
        data, label = actuator_config, '<dict>'
    else:
        data, label = read_yaml_mapping(actuator_config), str(actuator_config)
    drives = data.get('drives')
    if not isinstance(drives, Mapping):
        raise ValueError(f'actuator_config: {label}: drives: expected a mapping keyed by joint')
    out = {}
    for joint in ACTUATED_JOINTS:
        drive = drives.get(joint)
        where = f'actuator_config: {label}: drives.{joint}'
        if not isinstance(drive, Mapping):
            raise ValueError(f'{where}: missing')
        ratio = finite_number(drive.get('gear_ratio'), f'{where}.gear_ratio')
        rotor = finite_number(drive.get('rotor_inertia'), f'{where}.rotor_inertia')
        if ratio <= 0.0 or rotor < 0.0:
            raise ValueError(f'{where}: gear_ratio must be > 0 and rotor_inertia >= 0')
        out[joint] = ratio ** 2 * rotor
    return out


def effective_inertia(actuator_config: Union[PathLike, Mapping], *, body_mass: float = 75.0,
                      body_height: float = 1.75, positions: Optional[Mapping[str, float]] = None,
                      urdf_text: Optional[str] = None) -> Dict[str, float]:
    """
    Effective inertia J (kg m^2) per joint: ``M_ii(q) + N**2 J_rotor``.

    The same quantity as :meth:`exo_sim.plant.ExoPlant.effective_inertia` of a plant built with
    the same wearer, actuator configuration and initial pose.

    Parameters
    ----------
    actuator_config : path or mapping
        The drives (:func:`reflected_inertia`), e.g. a scenario's ``actuators_path``.
    body_mass, body_height, positions, urdf_text
        As for :func:`rigid_joint_inertia`.

    Returns
    -------
    dict
        All 12 joints (canonical order) -> J; the passive ankle A/A joints have no drive.

    """
    rigid = rigid_joint_inertia(urdf_text, body_mass=body_mass, body_height=body_height,
                                positions=positions)
    rotor = reflected_inertia(actuator_config)
    return {name: value + rotor.get(name, 0.0) for name, value in rigid.items()}

"""
Generate the exoskeleton's URDF (12 DOF) from the D-H geometry, Table 1 and the mass model.

Structure::

    pelvis (root; the simulator fixes it to the world)
     └─ fixed pelvis_to_dh_base ─ dh_base (the D-H base frame: x0 left, y0 up, z0 forward)
         ├─ left_hip_aa ─ left_hip_aa_link ─ left_hip_ei ─ ... ─ left_ankle_fe ─ left_ankle_fe_link
         │                                                        └─ left_ankle_aa ─ left_foot_link
         └─ right_... (same)

Each revolute joint ``<side>_<joint>`` (D-H joint i) has the child link ``<side>_<joint>_link``
whose frame *is* D-H frame i: the modified D-H transform factors as
``RotX(alpha) TransX(a) RotZ(theta_offset) TransZ(d) * RotZ(sign * q)``, so the joint's fixed
``<origin>`` is the first factor and its ``<axis>`` is ``(0, 0, sign)``; the URDF joint position
is therefore exactly the anatomical angle q. The passive ``<side>_ankle_aa`` rotates
``<side>_foot_link`` about ``sign * x5`` (the foot's anterior-posterior axis) through the ankle.

Limits are Table 1's "limitation" column; effort and velocity limits are documentation only (the
plant's actuator configuration owns the applied torque limits). Inertials combine the
exoskeleton's segment masses (``config/body.yaml``) with the wearer's (Winter's table, see
:mod:`exo_description.anthropometry`). No collision geometry (the legs swing freely).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import List, Optional, Sequence, Tuple

import numpy as np

from . import anthropometry
from .kinematics import dh_transform
from .model import (ACTUATED_LEG_JOINTS, DHModel, JointLimits, LegDH, load_dh, load_joint_limits,
                    SIDES)

ROBOT_NAME = 'exo12'
#: Radius (m) of the exoskeleton's thigh and shank bars (solid-cylinder inertia, visuals).
BAR_RADIUS = 0.04
#: Edge (m) of the cube-like hip E/I module and ankle A/A yoke.
HIP_EI_MODULE_SIZE = 0.10
ANKLE_YOKE_SIZE = 0.08
#: Depth/thickness (m) of the hip A/A bracket (box from hip A/A axis to the hip E/I axis).
BRACKET_THICKNESS = 0.06
#: Foot plate: thickness and width (m); its length is the wearer's foot length.
FOOT_PLATE_THICKNESS = 0.01
FOOT_PLATE_WIDTH = 0.10
#: The ankle lies this fraction of the foot length forward of the heel.
ANKLE_FROM_HEEL_FRACTION = 0.2
#: Pelvis frame box (m): forward, lateral, vertical extent (pelvis frame = world axes).
PELVIS_BOX = (0.15, 0.40, 0.15)
#: Hip A/A drive cross-bar box (m) in dh_base axes: lateral (x0), vertical (y0), forward (z0).
HIP_AA_DRIVES_BOX = (0.30, 0.08, 0.10)


# ----------------------------------------------------------------------------------------------
# small geometry helpers
# ----------------------------------------------------------------------------------------------

def rotation_to_rpy(rot) -> Tuple[float, float, float]:
    """
    URDF roll, pitch, yaw of a rotation matrix ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    rot : array_like, shape (3, 3)
        The rotation matrix ``R``.

    Returns
    -------
    tuple of float
        (roll, pitch, yaw), rad. At gimbal lock (pitch = +-pi/2) yaw is 0.

    """
    r = np.asarray(rot, dtype=float)
    cp = math.hypot(r[0, 0], r[1, 0])
    pitch = math.atan2(-r[2, 0], cp)
    if cp > 1e-9:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:
        yaw = 0.0
        if r[2, 0] < 0:  # pitch = +pi/2: R = [[0, s, c], [0, c, -s], [-1, 0, 0]]
            roll = math.atan2(r[0, 1], r[1, 1])
        else:            # pitch = -pi/2: R = [[0, -s, -c], [0, c, -s], [1, 0, 0]]
            roll = math.atan2(-r[0, 1], r[1, 1])
    return roll, pitch, yaw


def rpy_to_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)`` (the URDF convention)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _fmt(x: float) -> str:
    x = float(x)
    if abs(x) < 1e-12:
        return '0'
    return f'{x:.12g}'


def _vec(values) -> str:
    return ' '.join(_fmt(v) for v in values)


def _origin(xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'


def _origin_of(transform) -> str:
    t = np.asarray(transform)
    return _origin(t[:3, 3], rotation_to_rpy(t[:3, :3]))


# ----------------------------------------------------------------------------------------------
# mass model
# ----------------------------------------------------------------------------------------------

class Body:
    """
    A rigid mass in its link frame.

    ``mass`` (kg), ``com`` (3,) and ``inertia`` (3x3 about the COM), link frame.
    """

    __slots__ = ('name', 'mass', 'com', 'inertia')

    def __init__(self, name: str, mass: float, com, inertia):
        self.name = name
        self.mass = float(mass)
        self.com = np.asarray(com, dtype=float)
        self.inertia = np.asarray(inertia, dtype=float)


def box_inertia(mass: float, size) -> np.ndarray:
    """Inertia (3x3, about the COM) of a solid box with edges ``size`` along x, y, z."""
    x, y, z = size
    return mass / 12.0 * np.diag([y * y + z * z, x * x + z * z, x * x + y * y])


def rod_x_inertia(mass: float, length: float, radius: float) -> np.ndarray:
    """Inertia of a solid cylinder of axis x (about its COM)."""
    trans = mass * (3.0 * radius * radius + length * length) / 12.0
    return np.diag([0.5 * mass * radius * radius, trans, trans])


def segment_inertia(seg: anthropometry.Segment, axis) -> np.ndarray:
    """
    Return the inertia (3x3) of a wearer segment.

    The segment's long axis is the unit vector ``axis`` (x-y plane).
    """
    e = np.asarray(axis, dtype=float)
    e = e / np.linalg.norm(e)
    e_perp = np.array([-e[1], e[0], 0.0])
    basis = np.column_stack([e, e_perp, [0.0, 0.0, 1.0]])
    diag = np.diag([seg.inertia_longitudinal, seg.inertia_transverse, seg.inertia_transverse])
    return basis @ diag @ basis.T


def combine(bodies: Sequence[Body]) -> Body:
    """Combine mass, COM and inertia about the combined COM (parallel-axis theorem)."""
    mass = sum(b.mass for b in bodies)
    com = sum(b.mass * b.com for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        d = b.com - com
        inertia += b.inertia + b.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return Body('+'.join(b.name for b in bodies), mass, com, inertia)


def _inertial_xml(body: Body, indent: str) -> List[str]:
    inertia = 0.5 * (body.inertia + body.inertia.T)
    off = max(abs(inertia[0, 1]), abs(inertia[0, 2]), abs(inertia[1, 2]))
    rpy = (0.0, 0.0, 0.0)
    if off > 1e-12 * float(np.trace(inertia)):
        vals, vecs = np.linalg.eigh(inertia)
        # principal axes as close as possible to the link axes: reorder and orient them
        order = [int(np.argmax(np.abs(vecs[k, :]))) for k in range(3)]
        if sorted(order) == [0, 1, 2]:
            vals, vecs = vals[order], vecs[:, order]
            vecs = vecs * np.sign(np.diag(vecs))
        if np.linalg.det(vecs) < 0:
            vecs[:, 2] = -vecs[:, 2]
        rpy = rotation_to_rpy(vecs)
        inertia = np.diag(vals)
    i = inertia
    return [
        f'{indent}<inertial>',
        f'{indent}  {_origin(body.com, rpy)}',
        f'{indent}  <mass value="{_fmt(body.mass)}"/>',
        f'{indent}  <inertia ixx="{_fmt(i[0, 0])}" ixy="{_fmt(i[0, 1])}" ixz="{_fmt(i[0, 2])}" '
        f'iyy="{_fmt(i[1, 1])}" iyz="{_fmt(i[1, 2])}" izz="{_fmt(i[2, 2])}"/>',
        f'{indent}</inertial>',
    ]


def leg_link_bodies(leg: LegDH, body: anthropometry.BodyConfig, body_mass: float,
                    body_height: float) -> dict:
    """
    Mass bodies of one leg's links, in the link frames.

    Returns
    -------
    dict
        ``{link suffix: [Body, ...]}`` for ``hip_aa``, ``hip_ei``, ``hip_fe``, ``knee_fe``,
        ``ankle_fe`` and ``foot``.

    """
    rows = leg.rows
    thigh_len, shank_len = rows[3].a, rows[4].a
    wearer = anthropometry.wearer_segments(body_mass, body_height, thigh_length=thigh_len,
                                           shank_length=shank_len)
    foot = anthropometry.foot_geometry(body_height)
    # hip A/A bracket: from frame 1's origin to frame 2's origin (fixed in frame 1).
    p12 = dh_transform(rows[1].alpha, rows[1].a, rows[1].theta_offset, rows[1].d)[:3, 3]
    bracket_size = [max(abs(p12[0]), BRACKET_THICKNESS), max(abs(p12[1]), BRACKET_THICKNESS),
                    BRACKET_THICKNESS]
    m = body.exo_mass('hip_aa_bracket')
    bodies = {'hip_aa': [Body('exo_hip_aa_bracket', m, 0.5 * p12, box_inertia(m, bracket_size))]}
    m = body.exo_mass('hip_ei_module')
    bodies['hip_ei'] = [Body('exo_hip_ei_module', m, np.zeros(3),
                             box_inertia(m, [HIP_EI_MODULE_SIZE] * 3))]
    for key, exo_name, seg_name, length in (('hip_fe', 'thigh_frame', 'thigh', thigh_len),
                                            ('knee_fe', 'shank_frame', 'shank', shank_len)):
        m = body.exo_mass(exo_name)
        seg = wearer[seg_name]
        bodies[key] = [
            Body(f'exo_{exo_name}', m, [0.5 * length, 0.0, 0.0],
                 rod_x_inertia(m, length, BAR_RADIUS)),
            Body(f'wearer_{seg_name}', seg.mass, [seg.com_distance, 0.0, 0.0],
                 segment_inertia(seg, [1.0, 0.0, 0.0])),
        ]
    m = body.exo_mass('ankle_aa_yoke')
    bodies['ankle_fe'] = [Body('exo_ankle_aa_yoke', m, np.zeros(3),
                               box_inertia(m, [ANKLE_YOKE_SIZE] * 3))]
    # foot frame: x forward, y down, z left (frame 5 at neutral).
    seg = wearer['foot']
    axis = np.array([foot.forward, foot.down, 0.0])
    m = body.exo_mass('foot_plate')
    plate_com = [foot.foot_length * (0.5 - ANKLE_FROM_HEEL_FRACTION),
                 foot.down + 0.5 * FOOT_PLATE_THICKNESS, 0.0]
    bodies['foot'] = [
        Body('wearer_foot', seg.mass, axis / np.linalg.norm(axis) * seg.com_distance,
             segment_inertia(seg, axis)),
        Body('exo_foot_plate', m, plate_com,
             box_inertia(m, [foot.foot_length, FOOT_PLATE_THICKNESS, FOOT_PLATE_WIDTH])),
    ]
    return bodies


# ----------------------------------------------------------------------------------------------
# URDF
# ----------------------------------------------------------------------------------------------

def _visual_box(indent: str, xyz, size, material: str, rpy=(0.0, 0.0, 0.0)) -> List[str]:
    return [f'{indent}<visual>', f'{indent}  {_origin(xyz, rpy)}',
            f'{indent}  <geometry><box size="{_vec(size)}"/></geometry>',
            f'{indent}  <material name="{material}"/>', f'{indent}</visual>']


def _visual_bar_x(indent: str, length: float, radius: float, material: str) -> List[str]:
    return [f'{indent}<visual>',
            f'{indent}  {_origin([0.5 * length, 0, 0], [0, 0.5 * math.pi, 0])}',
            f'{indent}  <geometry><cylinder radius="{_fmt(radius)}" '
            f'length="{_fmt(length)}"/></geometry>',
            f'{indent}  <material name="{material}"/>', f'{indent}</visual>']


def build_urdf(body_mass: Optional[float] = None, body_height: Optional[float] = None,
               dh: Optional[DHModel] = None, limits: Optional[JointLimits] = None,
               body: Optional[anthropometry.BodyConfig] = None) -> str:
    """
    Build the URDF text.

    Parameters
    ----------
    body_mass : float, optional
        Wearer mass (kg); default ``config/body.yaml`` (75 kg).
    body_height : float, optional
        Wearer height (m); default ``config/body.yaml`` (1.75 m).
    dh : DHModel, optional
        Geometry; default :func:`exo_description.model.load_dh`.
    limits : JointLimits, optional
        Default :func:`exo_description.model.load_joint_limits`.
    body : anthropometry.BodyConfig, optional
        Exoskeleton masses and default wearer; default :func:`anthropometry.load_body`.

    Returns
    -------
    str
        The URDF document.

    Raises
    ------
    ValueError
        On a bad body mass or height, or a malformed configuration file.

    """
    dh = load_dh() if dh is None else dh
    limits = load_joint_limits() if limits is None else limits
    body = anthropometry.load_body() if body is None else body
    body_mass = body.body_mass if body_mass is None else body_mass
    body_height = body.body_height if body_height is None else body_height
    body_mass, body_height = anthropometry.check_body(body_mass, body_height)

    ind1, ind2 = '  ', '    '
    out = [
        '<?xml version="1.0"?>',
        '<!-- Generated by `generate_urdf` (exo_description/generate_urdf.py) from '
        'config/dh.yaml,',
        '     config/joint_limits.yaml and config/body.yaml: do not edit by hand.',
        f'     Wearer: body mass {_fmt(body_mass)} kg, height {_fmt(body_height)} m.',
        '     Link <side>_<joint>_link is modified D-H frame i; joint positions are anatomical '
        'angles',
        '     (0 = upright neutral; flexion, abduction, external rotation, dorsiflexion '
        'positive).',
        '     Effort and velocity limits are documentation only. -->',
        f'<robot name="{ROBOT_NAME}">',
        f'{ind1}<material name="exo_frame"><color rgba="0.55 0.57 0.6 1"/></material>',
        f'{ind1}<material name="exo_drive"><color rgba="0.15 0.3 0.6 1"/></material>',
        f'{ind1}<material name="exo_foot"><color rgba="0.2 0.2 0.2 1"/></material>',
    ]
    base = dh.base
    base_t = np.eye(4)
    base_t[:3, :3] = np.asarray(base.rotation)
    base_t[:3, 3] = base.xyz
    m = body.exo_mass('pelvis_frame')
    pelvis = Body('exo_pelvis_frame', m, base.xyz, box_inertia(m, PELVIS_BOX))
    out += [f'{ind1}<link name="{base.parent}">', *_inertial_xml(pelvis, ind2),
            *_visual_box(ind2, base.xyz, PELVIS_BOX, 'exo_frame'), f'{ind1}</link>']
    out += [f'{ind1}<joint name="{base.parent}_to_{base.link}" type="fixed">',
            f'{ind2}<parent link="{base.parent}"/>', f'{ind2}<child link="{base.link}"/>',
            f'{ind2}{_origin_of(base_t)}', f'{ind1}</joint>',
            f'{ind1}<link name="{base.link}">']
    m = body.exo_mass('hip_aa_drives')
    drives = Body('exo_hip_aa_drives', m, np.zeros(3), box_inertia(m, HIP_AA_DRIVES_BOX))
    out += [*_inertial_xml(drives, ind2),
            *_visual_box(ind2, [0, 0, 0], HIP_AA_DRIVES_BOX, 'exo_drive'), f'{ind1}</link>']

    foot = anthropometry.foot_geometry(body_height)
    for side in SIDES:
        leg = dh.leg(side)
        bodies = leg_link_bodies(leg, body, body_mass, body_height)
        parent = base.link
        for row, name in zip(leg.rows, ACTUATED_LEG_JOINTS):
            joint = f'{side}_{name}'
            link = f'{joint}_link'
            lim = limits.get(name)
            fixed = dh_transform(row.alpha, row.a, row.theta_offset, row.d)
            out += [f'{ind1}<joint name="{joint}" type="revolute">',
                    f'{ind2}<parent link="{parent}"/>', f'{ind2}<child link="{link}"/>',
                    f'{ind2}{_origin_of(fixed)}',
                    f'{ind2}<axis xyz="{_vec([0.0, 0.0, row.sign])}"/>',
                    f'{ind2}<limit lower="{_fmt(lim.lower)}" upper="{_fmt(lim.upper)}" '
                    f'effort="{_fmt(lim.effort)}" velocity="{_fmt(lim.velocity)}"/>',
                    f'{ind1}</joint>']
            out += [f'{ind1}<link name="{link}">', *_inertial_xml(combine(bodies[name]), ind2)]
            if name == 'hip_aa':
                p12 = dh_transform(leg.rows[1].alpha, leg.rows[1].a, leg.rows[1].theta_offset,
                                   leg.rows[1].d)[:3, 3]
                size = [max(abs(p12[0]), BRACKET_THICKNESS), max(abs(p12[1]), BRACKET_THICKNESS),
                        BRACKET_THICKNESS]
                out += _visual_box(ind2, 0.5 * p12, size, 'exo_frame')
            elif name == 'hip_ei':
                out += _visual_box(ind2, [0, 0, 0], [HIP_EI_MODULE_SIZE] * 3, 'exo_drive')
            elif name == 'hip_fe':
                out += _visual_bar_x(ind2, leg.rows[3].a, BAR_RADIUS, 'exo_frame')
            elif name == 'knee_fe':
                out += _visual_bar_x(ind2, leg.rows[4].a, 0.8 * BAR_RADIUS, 'exo_frame')
            else:
                out += _visual_box(ind2, [0, 0, 0], [ANKLE_YOKE_SIZE] * 3, 'exo_drive')
            out += [f'{ind1}</link>']
            parent = link
        lim = limits.get('ankle_aa')
        joint = f'{side}_ankle_aa'
        link = f'{side}_foot_link'
        out += [f'{ind1}<joint name="{joint}" type="revolute">',
                f'{ind2}<parent link="{parent}"/>', f'{ind2}<child link="{link}"/>',
                f'{ind2}{_origin([0, 0, 0])}',
                f'{ind2}<axis xyz="{_vec([leg.ankle_aa_sign, 0.0, 0.0])}"/>',
                f'{ind2}<limit lower="{_fmt(lim.lower)}" upper="{_fmt(lim.upper)}" '
                f'effort="{_fmt(lim.effort)}" velocity="{_fmt(lim.velocity)}"/>',
                f'{ind1}</joint>',
                f'{ind1}<link name="{link}">', *_inertial_xml(combine(bodies['foot']), ind2),
                *_visual_box(ind2, [foot.foot_length * (0.5 - ANKLE_FROM_HEEL_FRACTION),
                                    foot.down + 0.5 * FOOT_PLATE_THICKNESS, 0.0],
                             [foot.foot_length, FOOT_PLATE_THICKNESS, FOOT_PLATE_WIDTH],
                             'exo_foot'),
                f'{ind1}</link>']
    out.append('</robot>')
    return '\n'.join(out) + '\n'


def leg_mass_summary(body_mass: Optional[float] = None, body_height: Optional[float] = None,
                     dh: Optional[DHModel] = None,
                     body: Optional[anthropometry.BodyConfig] = None) -> dict:
    """
    Masses (kg) of one leg's URDF links and their total, for reports.

    Returns
    -------
    dict
        ``{'links': {suffix: kg}, 'leg_total': kg, 'wearer_leg': kg, 'exo_leg': kg}`` (left leg).

    """
    dh = load_dh() if dh is None else dh
    body = anthropometry.load_body() if body is None else body
    body_mass = body.body_mass if body_mass is None else body_mass
    body_height = body.body_height if body_height is None else body_height
    bodies = leg_link_bodies(dh.left, body, body_mass, body_height)
    links = {k: sum(b.mass for b in v) for k, v in bodies.items()}
    wearer = sum(b.mass for v in bodies.values() for b in v if b.name.startswith('wearer_'))
    return {'links': links, 'leg_total': sum(links.values()), 'wearer_leg': wearer,
            'exo_leg': sum(links.values()) - wearer}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit code 2)."""

    def error(self, message):  # noqa: D102 (argparse API)
        self.exit(2, f'{self.prog}: error: {message}\n')


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Command line: ``generate_urdf [--mass KG] [--height M] [--out PATH]``.

    Writes the URDF to ``--out`` (default: standard output). Usage errors exit with code 2 and
    one line on standard error; an unreadable configuration or unwritable output exits with 1.
    """
    parser = _Parser(prog='generate_urdf',
                     description='Generate the 12-DOF exoskeleton URDF from the D-H geometry, '
                                 'Table 1 and the mass model (config/*.yaml).')
    parser.add_argument('--mass', type=float, default=None, metavar='KG',
                        help='wearer body mass in kg (default from config/body.yaml)')
    parser.add_argument('--height', type=float, default=None, metavar='M',
                        help='wearer body height in m (default from config/body.yaml)')
    parser.add_argument('--out', default=None, metavar='PATH',
                        help='output file (default: standard output)')
    ns = parser.parse_args(args)
    try:
        body = anthropometry.load_body()
    except ValueError as exc:
        print(f'generate_urdf: error: {exc}', file=sys.stderr)
        return 1
    mass = body.body_mass if ns.mass is None else ns.mass
    height = body.body_height if ns.height is None else ns.height
    try:
        anthropometry.check_body(mass, height)
    except ValueError as exc:
        option = '--mass' if str(exc).startswith('body_mass') else '--height'
        parser.error(f'{option}: {str(exc).split(": ", 1)[1]}')
    try:
        text = build_urdf(mass, height, body=body)
    except ValueError as exc:
        print(f'generate_urdf: error: {exc}', file=sys.stderr)
        return 1
    if ns.out is None:
        try:
            sys.stdout.write(text)
            sys.stdout.flush()
        except BrokenPipeError:  # `generate_urdf | head`: the reader went away, end quietly
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
            return 141
        return 0
    try:
        with open(ns.out, 'w', encoding='utf-8') as stream:
            stream.write(text)
    except OSError as exc:
        print(f'generate_urdf: error: --out: cannot write {ns.out}: {exc.strerror}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())

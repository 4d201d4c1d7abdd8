"""
The exoskeleton plant: both legs in PyBullet, pelvis fixed, geared drives on the actuated joints.

Plain Python (PyBullet + numpy, no ROS): :class:`ExoPlant` owns one PyBullet physics client in
``DIRECT`` mode, so several plants can coexist in one process without sharing state.

Set-up
------
* The URDF (``exo_description.generate_urdf.build_urdf`` unless ``urdf_text`` is given) is loaded
  with ``useFixedBase=True``: the pelvis is fixed to the world (treadmill walking with body-weight
  support); the world frame is the pelvis link frame. Inertias are taken from the file
  (``URDF_USE_INERTIA_FROM_FILE``), fixed links (``dh_base``) are kept.
* No ground, no collision at all (self-collision off and every link's collision filter cleared):
  the legs swing freely. The URDF's joint limits stay active as PyBullet hard stops.
* Gravity ``-gravity`` along world z; one fixed time step ``dt`` per :meth:`ExoPlant.step`
  (``numSubSteps=0``) with deterministic pair ordering: equal inputs give bit-identical runs.
* PyBullet's default velocity motors are disabled (``VELOCITY_CONTROL`` with force 0 on every
  joint; otherwise they would hold the joints and torque control would silently do nothing);
  joint damping and the links' linear/angular damping are 0: the actuator model owns all friction.

Drive dynamics and how they are integrated
------------------------------------------
With ``M(q)`` the rigid-body joint-space mass matrix and ``h(q, qdot)`` the gravity, Coriolis and
centrifugal torques, the plant integrates (actuated joint ``i``; the passive ankle A/A has no
drive, ``J_r = 0``, and a spring-damper instead of friction)::

    (M(q) + diag(J_r)) qddot + h(q, qdot) = sat(tau_cmd) - f(qdot) + tau_spring(q)

``J_r = N**2 J_rotor`` is the reflected rotor inertia (an "armature"), ``f`` the drive friction of
:mod:`exo_sim.actuators` (for the passive joint its damper ``c qdot``), ``tau_spring`` the passive
spring ``-k (q - q_rest)`` (0 on the actuated joints).

PyBullet has no armature. Adding ``J_r`` to the child link's inertia would be wrong in a way that
matters here: that inertia rides on the link, so every upstream joint whose axis is parallel (the
hip F/E sees the knee's and the ankle's rotors) would also feel it, about 0.5 kg m^2 too much at
the hip. Instead, every step the plant

1. reads ``q, qdot`` (one ``getJointStates``), evaluates ``M(q)`` (``calculateMassMatrix``) and
   ``h(q, qdot)`` (``calculateInverseDynamics`` with zero acceleration);
2. solves ``(M + diag(J_r)) qddot + f(qdot + dt qddot) = sat(tau_cmd) + tau_spring(q) - h`` for
   ``qddot``: the reflected inertia exactly, and the friction (and the passive damper) by
   backward Euler, i.e. at the end-of-step velocity, so that steep smoothed Coulomb friction and
   large ``b`` stay stable at any ``dt``. ``f`` is monotone, so this is a strictly convex problem;
   Newton's method, warm-started from the previous step's acceleration, solves it to 1e-7 N m
   (usually in one iteration, a few when a velocity crosses zero), with a line search as a
   safeguard (at most 30 iterations, then the last iterate is used; 18 was the most seen, with
   ``v_eps`` = 1e-5 rad/s);
3. applies the rigid-body torque ``tau_pb = M qddot + h`` (one ``setJointMotorControlArray``
   ``TORQUE_CONTROL``) and steps once (``stepSimulation``); PyBullet's semi-implicit Euler then
   produces exactly that ``qddot`` (``qdot += dt * qddot``, ``q += dt * qdot``).

Error of this scheme: the armature is exact (it is the textbook armature term: the diagonal
``N**2 J_rotor``; the rotor's gyroscopic coupling with the parent link's rotation, of order
``N J_rotor`` ~ 1e-2 kg m^2, is neglected as in MuJoCo and Drake); the friction carries the
first-order time-discretisation error of backward Euler, ``O(dt)``, and the passive spring is
explicit (evaluated at the start of the step; its frequency, ~56 rad/s, is far below ``2/dt``).
A hard stop (URDF joint limit, a PyBullet constraint solved after step 2) stops the link without
the rotor inertia being part of that impact; the rotor stops with the joint.

Timing: the hot path is one ``getJointStates``, one ``calculateMassMatrix``, one
``calculateInverseDynamics``, one or a few 12x12 solves, one ``setJointMotorControlArray`` and one
``stepSimulation`` (about 75 us per step on an idle core of the development machine); the two
extra PyBullet calls are the cost of the exact armature.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import tempfile
from typing import Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import pybullet as pb

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_sim.actuators import ActuatorConfig, DriveBank, load_actuator_config, PASSIVE_JOINTS

#: Link fixed to the world.
ROOT_LINK = 'pelvis'
_MAX_DT = 0.01
_LOG2 = math.log(2.0)
# Newton solve of the backward-Euler friction: residual tolerance (N m) and iteration cap.
_NEWTON_TOL = 1e-7
_NEWTON_MAX_ITER = 30


class _Prepared(NamedTuple):
    """What a step needs of the state it starts from (:meth:`ExoPlant.prepare`)."""

    m: np.ndarray        # M(q), 12x12
    h: np.ndarray        # h(q, qdot), 12
    spring: np.ndarray   # passive spring torques k (q - rest), 12
    a_mat: np.ndarray    # M(q) + the reflected rotor inertias on the diagonal
    af: np.ndarray       # a_mat @ qdd0 + f(qdot + dt qdd0): the first residual without torques
    f: np.ndarray        # f(qdot + dt qdd0)
    hess: np.ndarray     # the Newton Hessian at qdd0


@dataclass(frozen=True)
class PlantState:
    """
    Joint state of the plant, all 12 joints in canonical order (:data:`ALL_JOINTS`).

    Attributes
    ----------
    q : tuple of float
        Anatomical joint angles (rad).
    qdot : tuple of float
        Joint velocities (rad/s).
    effort : tuple of float
        Torque (N m) applied to each joint during the last step: for an actuated joint the
        saturated command net of the drive friction, ``sat(tau) - f(qdot)`` with ``qdot`` this
        state's (end-of-step) velocity; the reaction of the reflected rotor inertia
        ``J_r * qddot`` is not subtracted (it is internal to the drive). For the passive ankle
        A/A, the spring-damper torque ``-k (q_prev - q_rest) - c qdot``, ``q_prev`` the angle at
        the start of the step. Before the first step: 0 for the actuated joints, the spring
        torque at the initial angle for the passive ones.

    """

    q: Tuple[float, ...]
    qdot: Tuple[float, ...]
    effort: Tuple[float, ...]


def _positive(value, name: str, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'{name}: expected a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = '>= 0' if allow_zero else '> 0'
        raise ValueError(f'{name}: expected a finite number {bound}, got {value!r}')
    return value


class ExoPlant:
    """
    Both legs of the exoskeleton as a torque-controlled PyBullet plant with geared drives.

    Parameters (keyword-only)
    -------------------------
    body_mass : float
        Wearer's body mass (kg), > 0; passed to ``build_urdf`` (ignored when ``urdf_text`` is set).
    body_height : float
        Wearer's height (m), > 0; passed to ``build_urdf`` (ignored when ``urdf_text`` is set).
    actuator_config : None, str, pathlib.Path or Mapping
        Drive and passive-joint parameters (:func:`exo_sim.actuators.load_actuator_config`);
        default the installed ``share/exo_sim/config/actuators.yaml``.
    dt : float
        Time step (s), 0 < dt <= 0.01; the project runs at 1e-3.
    gravity : float
        Gravitational acceleration (m/s^2) along -z of the world (pelvis) frame, >= 0.
    initial_positions : Mapping[str, float], optional
        Initial anatomical angles (rad) by joint name (any of the 12); missing joints start at 0.
        Must lie within the URDF joint limits.
    initial_velocities : Mapping[str, float], optional
        Initial joint velocities (rad/s) by joint name; missing joints start at rest.
    urdf_text : str, optional
        URDF to load instead of ``build_urdf(body_mass, body_height)``. It must contain the 12
        revolute joints of :data:`ALL_JOINTS` and no other movable joint, rooted at ``pelvis``.
    stick_slip : (breakaway, sliding, stribeck_velocity), optional
        Stick-slip friction of the ten drives (three sequences of 10, N m, N m, rad/s;
        :func:`exo_sim.device.stick_slip_arrays`) instead of the actuator configuration's
        smooth Coulomb term, whose ``coulomb`` is then not used (the viscous term stays).
        Solved each step by :func:`exo_sim.friction.solve_stick_slip`: a joint whose load
        stays below its breakaway torque does not move.

    Raises
    ------
    ValueError
        On any bad argument (the message names it), including a URDF PyBullet cannot load.
    RuntimeError
        If PyBullet cannot open a physics client.

    """

    def __init__(self, *, body_mass: float = 75.0, body_height: float = 1.75,
                 actuator_config: Union[None, str, Path, Mapping] = None, dt: float = 1e-3,
                 gravity: float = 9.81, initial_positions: Optional[Mapping[str, float]] = None,
                 initial_velocities: Optional[Mapping[str, float]] = None,
                 urdf_text: Optional[str] = None,
                 stick_slip: Optional[Sequence[Sequence[float]]] = None) -> None:
        self._cid: Optional[int] = None
        self._stick_slip = self._check_stick_slip(stick_slip)
        body_mass = _positive(body_mass, 'body_mass')
        body_height = _positive(body_height, 'body_height')
        self._dt = _positive(dt, 'dt')
        if self._dt > _MAX_DT:
            raise ValueError(f'dt: expected at most {_MAX_DT} s, got {dt!r}')
        gravity = _positive(gravity, 'gravity', allow_zero=True)
        initial = self._check_initial(initial_positions, 'initial_positions', 'angle (rad)')
        initial_v = self._check_initial(initial_velocities, 'initial_velocities',
                                        'velocity (rad/s)')
        if urdf_text is None:
            from exo_description.generate_urdf import build_urdf
            urdf_text = build_urdf(body_mass=body_mass, body_height=body_height)
        elif not isinstance(urdf_text, str) or not urdf_text.strip():
            raise ValueError('urdf_text: expected the URDF as a non-empty string')
        self._config: ActuatorConfig = load_actuator_config(actuator_config)
        self._drives = DriveBank(self._config, ACTUATED_JOINTS)

        cid = pb.connect(pb.DIRECT)
        if cid < 0:
            raise RuntimeError('ExoPlant: PyBullet could not open a DIRECT physics client')
        self._cid = cid
        try:
            self._setup(urdf_text, gravity, initial, initial_v)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------------------------------
    # construction
    # ------------------------------------------------------------------------------------------

    @staticmethod
    def _check_stick_slip(values):
        if values is None:
            return None
        try:
            arrays = [np.array(v, dtype=float) for v in values]
        except (TypeError, ValueError):
            raise ValueError('stick_slip: expected (breakaway, sliding, stribeck_velocity), '
                             'three sequences of 10 numbers') from None
        if len(arrays) != 3 or any(a.shape != (10,) for a in arrays):
            raise ValueError('stick_slip: expected (breakaway, sliding, stribeck_velocity), '
                             'three sequences of 10 numbers')
        breakaway, sliding, velocity = arrays
        if not all(np.isfinite(a).all() for a in arrays) or (sliding < 0).any() \
                or (breakaway < sliding).any() or (velocity <= 0).any():
            raise ValueError('stick_slip: expected finite values with breakaway >= sliding >= '
                             '0 and stribeck_velocity > 0')
        return breakaway, sliding, velocity

    @staticmethod
    def _check_initial(values, what: str, unit: str) -> dict:
        if values is None:
            return {}
        if not isinstance(values, Mapping):
            raise ValueError(f'{what}: expected a mapping joint name -> {unit}, '
                             f'got {type(values).__name__}')
        out = {}
        for name, value in values.items():
            if name not in ALL_JOINTS:
                raise ValueError(f'{what}: unknown joint {name!r}')
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(float(value)):
                raise ValueError(f'{what}: {name}: expected a finite {unit}, got {value!r}')
            out[name] = float(value)
        return out

    def _setup(self, urdf_text: str, gravity: float, initial: dict, initial_v: dict) -> None:
        cid = self._cid
        pb.resetSimulation(physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -gravity, physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=self._dt, numSubSteps=0,
                                     deterministicOverlappingPairs=1, physicsClientId=cid)
        with tempfile.TemporaryDirectory(prefix='exo_plant_') as tmp:
            path = os.path.join(tmp, 'exo.urdf')
            with open(path, 'w', encoding='utf-8') as stream:
                stream.write(urdf_text)
            try:
                body = pb.loadURDF(path, basePosition=(0.0, 0.0, 0.0),
                                   baseOrientation=(0.0, 0.0, 0.0, 1.0), useFixedBase=True,
                                   flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
            except pb.error as exc:
                raise ValueError(f'urdf_text: PyBullet could not load the URDF ({exc})') from None
        if body < 0:
            raise ValueError('urdf_text: PyBullet could not load the URDF')
        self._body = body
        root = pb.getBodyInfo(body, physicsClientId=cid)[0].decode()
        if root != ROOT_LINK:
            raise ValueError(f'urdf_text: root link is {root!r}, expected {ROOT_LINK!r}')

        n_joints = pb.getNumJoints(body, physicsClientId=cid)
        index_of = {}
        self._link_index = {ROOT_LINK: -1}
        self._limits = {}
        movable = []
        for j in range(n_joints):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            name, jtype = info[1].decode(), info[2]
            self._link_index[info[12].decode()] = j
            if jtype == pb.JOINT_FIXED:
                continue
            if name not in ALL_JOINTS:
                raise ValueError(f'urdf_text: unexpected movable joint {name!r}')
            if jtype != pb.JOINT_REVOLUTE:
                raise ValueError(f'urdf_text: joint {name!r} is not revolute')
            index_of[name] = j
            movable.append(j)
            if info[8] <= info[9]:
                self._limits[name] = (info[8], info[9])
        missing = [n for n in ALL_JOINTS if n not in index_of]
        if missing:
            raise ValueError(f'urdf_text: missing joint(s) {", ".join(missing)}')

        # PyBullet joint indices in canonical order, and the permutation to PyBullet's DOF order
        # (movable joints by increasing index), used by calculateMassMatrix/InverseDynamics.
        self._jidx = [index_of[n] for n in ALL_JOINTS]
        order = np.argsort(self._jidx)
        self._to_dof = None if np.array_equal(order, np.arange(12)) else order
        self._from_dof = None if self._to_dof is None else np.argsort(order)

        # Dynamics: no damping anywhere but in the actuator model, no collisions.
        pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        for link in range(-1, n_joints):
            if link >= 0:
                pb.changeDynamics(body, link, jointDamping=0.0, linearDamping=0.0,
                                  angularDamping=0.0, physicsClientId=cid)
            pb.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=cid)
        # Disable the default velocity motors of every movable joint.
        pb.setJointMotorControlArray(body, movable, pb.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * len(movable),
                                     forces=[0.0] * len(movable), physicsClientId=cid)

        for name, value in initial.items():
            lim = self._limits.get(name)
            if lim is not None and not lim[0] <= value <= lim[1]:
                raise ValueError(f'initial_positions: {name}: {value!r} rad is outside the joint '
                                 f'limits [{lim[0]:.4g}, {lim[1]:.4g}] rad')
        for name in (n for n in ALL_JOINTS if n in initial or n in initial_v):
            pb.resetJointState(body, index_of[name], initial.get(name, 0.0),
                               initial_v.get(name, 0.0), physicsClientId=cid)

        # Per-joint arrays over all 12 joints (canonical order).
        act = np.array([ALL_JOINTS.index(n) for n in ACTUATED_JOINTS])
        pas = np.array([ALL_JOINTS.index(n) for n in PASSIVE_JOINTS])
        self._act = act
        self._act_pos = {n: i for i, n in enumerate(ACTUATED_JOINTS)}
        d = self._drives

        def full(act_values, pas_values):
            a = np.zeros(12)
            a[act] = act_values
            a[pas] = pas_values
            a.setflags(write=False)
            return a

        passive = [self._config.passive[n] for n in PASSIVE_JOINTS]
        self._armature = full(d.reflected_inertia, 0.0)
        # friction f = b qdot + fc tanh(qdot / v_eps); the passive damper is its b.
        self._b = full(d.viscous, [p.damping for p in passive])
        self._fc = full(d.coulomb, 0.0)
        self._veps = full(d.coulomb_velocity, 1.0)
        self._inv_veps = full(1.0 / d.coulomb_velocity, 0.0)
        if self._stick_slip is not None:
            # the drives' Coulomb friction is the stick-slip law; the smooth part is linear
            self._fc = full(0.0, 0.0)
            self._ss_idx = act
            self._ss_breakaway, self._ss_sliding, self._ss_velocity = self._stick_slip
            self._ss_stuck = None
            self._ss_sign = None
        self._k = full(0.0, [p.stiffness for p in passive])
        self._rest = full(0.0, [p.rest_angle for p in passive])
        self._limit = d.torque_limit
        self._neg_limit = -self._limit
        self._zeros12 = [0.0] * 12
        self._diag = np.diag_indices(12)

        self._step_count = 0
        self._qdd_guess = np.zeros(12)
        self._prepared: Optional[_Prepared] = None
        self._read_state()
        self._effort = -self._k * (self._q - self._rest)

    # ------------------------------------------------------------------------------------------
    # properties
    # ------------------------------------------------------------------------------------------

    @property
    def joint_names(self) -> Tuple[str, ...]:
        """All 12 joints, canonical order (the order of :class:`PlantState`)."""
        return ALL_JOINTS

    @property
    def actuated_names(self) -> Tuple[str, ...]:
        """Return the 10 actuated joints, canonical order (the order of :meth:`step`'s torques)."""
        return ACTUATED_JOINTS

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return self._dt

    @property
    def step_count(self) -> int:
        """Return the number of :meth:`step` calls so far."""
        return self._step_count

    @property
    def time(self) -> float:
        """Return the simulated time in s: ``step_count * dt``."""
        return self._step_count * self._dt

    @property
    def actuators(self) -> ActuatorConfig:
        """Return the actuator configuration in use."""
        return self._config

    @property
    def torque_limits(self) -> Tuple[float, ...]:
        """Torque limits (N m) of the actuated joints, canonical order."""
        return tuple(self._limit.tolist())

    @property
    def joint_limits(self) -> Mapping[str, Tuple[float, float]]:
        """URDF joint limits (rad) enforced by PyBullet, by joint name (a new dict)."""
        return dict(self._limits)

    @property
    def client_id(self) -> int:
        """
        Return the PyBullet physics client of this plant.

        For inspection; do not step it directly.
        """
        self._require_open()
        return self._cid

    @property
    def body_id(self) -> int:
        """Return the PyBullet body id of the exoskeleton in :attr:`client_id`."""
        self._require_open()
        return self._body

    # ------------------------------------------------------------------------------------------
    # simulation
    # ------------------------------------------------------------------------------------------

    def _require_open(self) -> None:
        if self._cid is None:
            raise RuntimeError('ExoPlant: the plant is closed')

    def _read_state(self) -> None:
        states = pb.getJointStates(self._body, self._jidx, physicsClientId=self._cid)
        self._q = np.array([s[0] for s in states])
        self._qd = np.array([s[1] for s in states])
        self._state: Optional[PlantState] = None  # built by state() once per step

    def _rigid_terms(self, q: np.ndarray, qd: Optional[np.ndarray]):
        """``M(q)`` (12x12) and, if ``qd`` is given, ``h(q, qd)`` (12), canonical order."""
        to_dof, cid, body = self._to_dof, self._cid, self._body
        qq = (q if to_dof is None else q[to_dof]).tolist()
        m = np.array(pb.calculateMassMatrix(body, qq, physicsClientId=cid))
        h = None
        if qd is not None:
            qv = (qd if to_dof is None else qd[to_dof]).tolist()
            h = np.array(pb.calculateInverseDynamics(body, qq, qv, self._zeros12,
                                                     physicsClientId=cid))
        if to_dof is not None:
            back = self._from_dof
            m = m[np.ix_(back, back)]
            h = None if h is None else h[back]
        return m, h

    def _parse_torques(self, torques) -> np.ndarray:
        if type(torques) is list and len(torques) == 10:  # the steppers' form: the fast path
            tau = np.array(torques)
            if tau.dtype == np.float64 and tau.shape == (10,) and math.isfinite(tau.sum()):
                return tau
            # anything else (ints, a non-number, a non-finite value): the checks below
        if isinstance(torques, Mapping):
            tau = np.zeros(10)
            for name, value in torques.items():
                i = self._act_pos.get(name)
                if i is None:
                    if name in PASSIVE_JOINTS:
                        raise ValueError(f'torques: {name!r} is a passive joint (no actuator)')
                    raise ValueError(f'torques: unknown joint {name!r}')
                if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                     np.integer)):
                    raise ValueError(f'torques: {name}: expected a number, got {value!r}')
                tau[i] = value
        else:
            if isinstance(torques, (str, bytes)):
                raise ValueError('torques: expected 10 numbers or a mapping, got a string')
            arr = np.asarray(torques)
            if arr.dtype.kind not in 'iuf':
                raise ValueError('torques: expected 10 numbers (N m) in ACTUATED_JOINTS order '
                                 'or a mapping joint -> N m')
            if arr.shape != (10,):
                raise ValueError(f'torques: expected 10 values in ACTUATED_JOINTS order, got '
                                 f'shape {arr.shape}')
            tau = arr.astype(float)
        finite = np.isfinite(tau)
        if not finite.all():
            bad = [ACTUATED_JOINTS[i] for i in np.flatnonzero(~finite)]
            raise ValueError(f'torques: non-finite value for {", ".join(bad)}')
        return tau

    def step(self, torques: Union[Sequence[float], Mapping[str, float]],
             external: Optional[Sequence[float]] = None) -> Tuple[float, ...]:
        """
        Apply joint torques for one time step and advance the simulation by ``dt``.

        Parameters
        ----------
        torques : sequence of 10 floats or Mapping[str, float]
            Commanded joint torques (N m): a sequence in :data:`ACTUATED_JOINTS` order, or a
            mapping by actuated joint name (joints left out get 0). Positive torque drives the
            anatomical angle up.
        external : sequence of 12 floats, optional
            Torques (N m, :data:`ALL_JOINTS` order) from outside the drives, constant over the
            step: the wearer's (:mod:`exo_sim.wearer`). Not saturated and not part of the
            drives' ``effort``.

        Returns
        -------
        tuple of 10 floats
            The commands actually applied by the drives: the input saturated to the torque
            limits (before friction), :data:`ACTUATED_JOINTS` order.

        Raises
        ------
        ValueError
            If a torque is not a finite number, the sequence has the wrong length, or a name is
            unknown or passive.
        RuntimeError
            If the plant is closed.

        """
        self._require_open()
        sat = np.minimum(np.maximum(self._parse_torques(torques), self._neg_limit), self._limit)
        pre = self._prepared if self._prepared is not None else self._prepare()
        self._prepared = None
        cmd = np.zeros(12)
        cmd[self._act] = sat
        # everything but the friction, which is evaluated at the end-of-step velocity
        rhs = cmd - pre.spring - pre.h
        if external is not None:
            rhs += self._parse_external(external)
        if self._stick_slip is not None:
            qdd, friction = self._solve_stick_slip(pre, rhs, self._qd)
        else:
            qdd, friction = self._solve_backward_euler(pre, rhs, self._qd)
        self._qdd_guess = qdd
        tau_pb = pre.m @ qdd + pre.h
        pb.setJointMotorControlArray(self._body, self._jidx, pb.TORQUE_CONTROL,
                                     forces=tau_pb.tolist(), physicsClientId=self._cid)
        pb.stepSimulation(physicsClientId=self._cid)
        self._read_state()
        self._effort = cmd - pre.spring - friction
        self._step_count += 1
        return tuple(sat.tolist())

    def prepare(self) -> None:
        """
        Compute now what the next :meth:`step` needs of the current state, before its torques.

        The rigid-body terms ``M(q)`` and ``h(q, qdot)``, the spring torques, and the first
        Newton iterate of the friction solve (its residual without the torques, its Hessian)
        depend on the state only. A caller that must wait for the torques (the simulator node,
        waiting for the controllers' commands) calls this first, so that the step itself does
        only what depends on the torques. The step computes the same values, bit for bit,
        whether or not this was called (and calls it itself when not); calling it twice is
        harmless.
        """
        self._require_open()
        if self._prepared is None:
            self._prepare()

    def _prepare(self) -> '_Prepared':
        q, qd = self._q, self._qd
        m, h = self._rigid_terms(q, qd)
        a_mat = m.copy()
        a_mat.reshape(144)[::13] += self._armature
        if self._stick_slip is not None:
            # the linear part of the step: H = A + dt diag(b) (friction.solve_stick_slip)
            lin = a_mat.copy()
            lin.reshape(144)[::13] += self._dt * self._b
            self._prepared = _Prepared(m, h, self._k * (q - self._rest), a_mat, None, None,
                                       lin)
            return self._prepared
        qdd = self._qdd_guess
        v = qd + self._dt * qdd
        f = self._friction(v)
        hess = a_mat.copy()
        hess.reshape(144)[::13] += self._dt * self._friction_slope(v)
        self._prepared = _Prepared(m, h, self._k * (q - self._rest), a_mat, a_mat @ qdd + f, f,
                                   hess)
        return self._prepared

    def _friction(self, v: np.ndarray) -> np.ndarray:
        """Drive friction (and passive damping) at velocities ``v``, all 12 joints."""
        return self._b * v + self._fc * np.tanh(v * self._inv_veps)

    def _friction_slope(self, v: np.ndarray) -> np.ndarray:
        th = np.tanh(v * self._inv_veps)
        return self._b + self._fc * self._inv_veps * (1.0 - th * th)

    def _friction_potential(self, v: np.ndarray) -> float:
        """Sum over joints of the friction's antiderivative (``d/dv`` of it is the friction)."""
        x = np.abs(v * self._inv_veps)
        logcosh = x + np.log1p(np.exp(-2.0 * x)) - _LOG2
        return float(np.sum(0.5 * self._b * v * v + self._fc * self._veps * logcosh))

    def _parse_external(self, external) -> np.ndarray:
        ext = np.asarray(external, dtype=float) if not isinstance(external, np.ndarray) \
            else external.astype(float, copy=False)
        if ext.shape != (12,):
            raise ValueError(f'external: expected 12 torques in ALL_JOINTS order, got shape '
                             f'{ext.shape}')
        if not np.isfinite(ext).all():
            raise ValueError('external: non-finite torque')
        return ext

    def _solve_stick_slip(self, pre: '_Prepared', rhs: np.ndarray, v0: np.ndarray):
        """
        Solve ``a_mat qdd + b (v0 + dt qdd) + lam = rhs`` with stick-slip ``lam`` on the drives.

        The friction level is the Stribeck curve at the start-of-step velocity; the active
        set (stuck joints, sliding directions) is warm-started from the previous step
        (:func:`exo_sim.friction.solve_stick_slip`). Returns ``qdd`` and the friction torques
        ``b v + lam`` at the end-of-step velocity ``v``.
        """
        from exo_sim.friction import solve_stick_slip, stribeck_level
        idx = self._ss_idx
        level = stribeck_level(v0[idx], self._ss_breakaway, self._ss_sliding,
                               self._ss_velocity)
        sol = solve_stick_slip(pre.hess, rhs - self._b * v0, v0, self._dt, idx, level,
                               self._ss_stuck, self._ss_sign)
        self._ss_stuck, self._ss_sign = sol.stuck, sol.sign
        friction = self._b * (v0 + self._dt * sol.x)
        friction[idx] += sol.lam
        return sol.x, friction

    @property
    def stuck_joints(self) -> Tuple[str, ...]:
        """Return the drives held by static friction after the last step (stick-slip only)."""
        if self._stick_slip is None or self._ss_stuck is None:
            return ()
        return tuple(n for n, s in zip(ACTUATED_JOINTS, self._ss_stuck) if s)

    def _solve_backward_euler(self, pre: '_Prepared', rhs: np.ndarray, v0: np.ndarray):
        """
        Solve ``a_mat @ qdd + f(v0 + dt qdd) = rhs`` for the acceleration ``qdd``.

        ``f`` (friction and passive damping) is monotone, so this is the minimisation of the
        strictly convex incremental potential ``0.5 qdd.A.qdd - rhs.qdd + sum F(v0 + dt qdd)/dt``
        (``F' = f``): Newton's method, warm-started from the previous step's acceleration, with
        a backtracking line search on the potential whenever a full step does not reduce the
        residual. ``pre`` holds ``a_mat`` and the first iterate's terms (:meth:`prepare`).
        Returns ``qdd`` and ``f(v0 + dt qdd)``.
        """
        dt = self._dt
        a_mat = pre.a_mat
        qdd = self._qdd_guess
        f = pre.f
        res = pre.af - rhs
        err = np.abs(res).max()
        if err <= _NEWTON_TOL:
            return qdd, f
        hess = pre.hess
        for _ in range(_NEWTON_MAX_ITER):
            step = np.linalg.solve(hess, -res)
            trial = qdd + step
            v = v0 + dt * trial
            f_new = self._friction(v)
            res_new = a_mat @ trial + f_new - rhs
            err_new = np.abs(res_new).max()
            if err_new > err and err_new > _NEWTON_TOL:
                # damped step: Armijo backtracking on the convex potential
                def potential(x, vx):
                    return 0.5 * x @ (a_mat @ x) - rhs @ x + self._friction_potential(vx) / dt
                phi0 = potential(qdd, v0 + dt * qdd)
                slope_dir = res @ step  # < 0: a descent direction
                t = 1.0
                while t > 1e-8:
                    t *= 0.5
                    trial = qdd + t * step
                    v = v0 + dt * trial
                    if potential(trial, v) <= phi0 + 1e-4 * t * slope_dir:
                        break
                f_new = self._friction(v)
                res_new = a_mat @ trial + f_new - rhs
                err_new = np.abs(res_new).max()
            qdd, f, res, err = trial, f_new, res_new, err_new
            if err <= _NEWTON_TOL:
                break
            hess = a_mat.copy()
            hess.reshape(144)[::13] += dt * self._friction_slope(v)
        return qdd, f

    def state(self) -> PlantState:
        """
        Return the current joint state; see :class:`PlantState`.

        All 12 joints, canonical order. Built once per step (the simulator, the device and
        the wearer each ask for it; it is immutable, so they share it).
        """
        self._require_open()
        state = self._state
        if state is None:
            state = self._state = PlantState(q=tuple(self._q.tolist()),
                                             qdot=tuple(self._qd.tolist()),
                                             effort=tuple(self._effort.tolist()))
        return state

    def mass_matrix(self) -> np.ndarray:
        """
        Joint-space mass matrix (12x12, canonical order) at the current configuration.

        Returns
        -------
        numpy.ndarray
            ``M(q) + diag(J_r)``: PyBullet's rigid-body mass matrix plus the reflected rotor
            inertias (0 for the passive joints). The two legs are decoupled (fixed pelvis).

        """
        self._require_open()
        m, _ = self._rigid_terms(self._q, None)
        m[self._diag] += self._armature
        return m

    def effective_inertia(self, joint: str) -> float:
        """
        Inertia (kg m^2) felt by one joint at the current configuration.

        Parameters
        ----------
        joint : str
            Any of the 12 joint names.

        Returns
        -------
        float
            The diagonal element of :meth:`mass_matrix` for ``joint``: the rigid-body inertia of
            everything distal to the joint about its axis (``calculateMassMatrix``) plus the
            reflected rotor inertia ``J_r`` (0 for the passive ankle A/A). For the controllers'
            TDE stability check.

        Raises
        ------
        ValueError
            If ``joint`` is not one of the 12 joints.

        """
        self._require_open()
        if joint not in ALL_JOINTS:
            raise ValueError(f'joint: unknown joint {joint!r}')
        i = ALL_JOINTS.index(joint)
        m, _ = self._rigid_terms(self._q, None)
        return float(m[i, i] + self._armature[i])

    def link_pose(self, link: str) -> Tuple[Tuple[float, float, float],
                                            Tuple[float, float, float, float]]:
        """
        World pose of a URDF link frame at the current configuration.

        Parameters
        ----------
        link : str
            Link name, e.g. ``'dh_base'`` or ``'left_foot_link'``.

        Returns
        -------
        tuple
            ``(position (m), orientation quaternion (x, y, z, w))`` of the link's URDF frame in the
            world frame (which is the pelvis link frame).

        Raises
        ------
        ValueError
            If the URDF has no such link.

        """
        self._require_open()
        idx = self._link_index.get(link)
        if idx is None:
            raise ValueError(f'link: unknown link {link!r}')
        if idx == -1:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
        st = pb.getLinkState(self._body, idx, computeForwardKinematics=True,
                             physicsClientId=self._cid)
        return tuple(st[4]), tuple(st[5])

    # ------------------------------------------------------------------------------------------
    # life cycle
    # ------------------------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the physics client; idempotent. The plant is unusable afterwards."""
        cid, self._cid = self._cid, None
        if cid is not None:
            try:
                pb.disconnect(physicsClientId=cid)
            except pb.error:
                pass

    def __enter__(self) -> 'ExoPlant':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

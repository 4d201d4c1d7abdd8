"""
Tracking metrics of a run: joint space and ankle (task) space.

Plain numpy (no ROS). Computed from the controllers' step records (the ``controller_state``
fields), so that the in-process experiment, the graph and the reports all take the same
numbers from the same data:

* per actuated joint: max and RMS of ``|e|``, max ``|tau|``, the torque's total variation per
  second (a chattering index: ``sum |tau_k - tau_{k-1}| / duration``), and the time spent at the
  torque limit;
* per foot: max and RMS of the ankle position error per D-H axis (x lateral, y vertical,
  z forward), ``FK(q) - FK(q_d)`` of the leg's five actuated joints;
* per joint, when the plant's true state is known: the TDE estimation error
  (:func:`tde_error_metrics`).

When the controllers read something other than the true state (the emulated device's
encoders; noise), the errors are taken from the true state (``true_q``).
"""

from __future__ import annotations

from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from exo_description import kinematics
from exo_description.model import ACTUATED_LEG_JOINTS, load_dh, SIDES

#: Fraction of the torque limit above which a sample counts as "at the limit".
AT_LIMIT_FRACTION = 0.999


def joint_metrics(e: np.ndarray, tau: np.ndarray, dt: float,
                  tau_max: Optional[float] = None,
                  split: Optional[int] = None) -> Dict[str, float]:
    """
    Metrics of one joint's tracking error and torque.

    Parameters
    ----------
    e : array_like, shape (N,)
        Tracking error ``q_d - q`` per step, rad.
    tau : array_like, shape (N,)
        Applied torque per step, N m.
    dt : float
        Sample time, s.
    tau_max : float, optional
        Torque limit; when given, ``time_at_limit_s`` and ``at_limit_fraction`` (of the
        samples) are included.
    split : int, optional
        With ``tau_max``: also ``time_at_limit_before_switch_s``, the time at the limit in the
        first ``split`` samples (those before the gait's switch: slow mode).

    Returns
    -------
    dict
        ``max_abs_e``, ``rms_e`` (rad), ``max_abs_tau`` (N m), ``tau_tv_per_s`` (N m/s) and
        optionally ``time_at_limit_s`` (s), ``at_limit_fraction`` and
        ``time_at_limit_before_switch_s`` (s).

    """
    e = np.asarray(e, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if e.ndim != 1 or e.shape != tau.shape or e.size == 0:
        raise ValueError('e and tau: expected two non-empty 1-D arrays of the same length')
    duration = e.size * dt
    out = {
        'max_abs_e': float(np.max(np.abs(e))),
        'rms_e': float(np.sqrt(np.mean(e * e))),
        'max_abs_tau': float(np.max(np.abs(tau))),
        'tau_tv_per_s': float(np.sum(np.abs(np.diff(tau))) / duration),
    }
    if tau_max is not None:
        at_limit = np.abs(tau) >= AT_LIMIT_FRACTION * tau_max
        out['time_at_limit_s'] = float(np.count_nonzero(at_limit) * dt)
        out['at_limit_fraction'] = float(np.count_nonzero(at_limit) / at_limit.size)
        if split is not None:
            out['time_at_limit_before_switch_s'] = float(
                np.count_nonzero(at_limit[:max(int(split), 0)]) * dt)
    return out


def ankle_errors(q: np.ndarray, q_d: np.ndarray, leg) -> np.ndarray:
    """
    Ankle position error ``FK(q) - FK(q_d)`` per step, in the D-H base frame.

    Parameters
    ----------
    q, q_d : array_like, shape (N, 5)
        Measured and desired angles of the leg's actuated joints (D-H order), rad.
    leg : exo_description.model.LegDH
        The leg's geometry.

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        Error along x (lateral), y (vertical), z (forward), m.

    """
    q = np.asarray(q, dtype=float)
    q_d = np.asarray(q_d, dtype=float)
    return kinematics.ankle_positions(leg, q) - kinematics.ankle_positions(leg, q_d)


def foot_metrics(err: np.ndarray) -> Dict[str, list]:
    """Max and RMS of |error| per axis of an ``(N, 3)`` ankle error array."""
    err = np.asarray(err, dtype=float)
    return {
        'max_abs_m': [float(v) for v in np.max(np.abs(err), axis=0)],
        'rms_m': [float(v) for v in np.sqrt(np.mean(err * err, axis=0))],
    }


def tde_error_metrics(controllers: Mapping[str, object], records: Mapping[str, np.ndarray],
                      true_qdot: Mapping[str, np.ndarray], *,
                      field_names: Sequence[str],
                      retunes: Optional[Mapping[str, Sequence[Tuple[int, object]]]] = None
                      ) -> Dict[str, Optional[Dict[str, float]]]:
    """
    Return the TDE estimation error per joint, as a torque: rms and max over the run.

    For step k, the lumped term the law's model needed (``lumped_term`` of the controller:
    from the true velocities of steps k and k+1 and the torque it chose) minus the estimate
    ``F_hat`` it used, times ``lumped_torque_scale`` (N m per unit). The last step has no next
    state and is left out. A step after a live gain change (``retunes``) is taken with the
    gains the law ran with at that step.

    Parameters
    ----------
    controllers : mapping
        Joint -> the controller that ran (its gains: alpha or M_bar).
    records : mapping
        Joint -> step records (N, len(field_names)).
    true_qdot : mapping
        Joint -> the plant's true velocity per step (N,).
    field_names : sequence of str
        Names of the record columns (``exo_control.laws.FIELDS``).
    retunes : mapping, optional
        Joint -> ``[(step, gains), ...]`` in increasing step order: from that step on, the law
        ran with ``gains`` (an instance of its ``gains_type``; a live gain change).

    Returns
    -------
    dict
        Joint -> ``{"rms_Nm", "max_Nm"}``, or None for a law without an estimate.

    Raises
    ------
    ValueError
        Retunes out of step order, or gains not of the law's ``gains_type``.

    """
    col = {name: i for i, name in enumerate(field_names)}
    out: Dict[str, Optional[Dict[str, float]]] = {}
    for joint, rec in records.items():
        ctrl = controllers[joint]
        rec = np.asarray(rec, dtype=float)
        qdot = np.asarray(true_qdot[joint], dtype=float)[:len(rec)]
        if ctrl.lumped_torque_scale() is None or len(rec) < 2:
            out[joint] = None
            continue
        changes = list((retunes or {}).get(joint, ()))
        steps = [int(step) for step, _ in changes]
        if steps != sorted(steps):
            raise ValueError(f'retunes: {joint}: steps {steps} are not in increasing order')
        bounds = [0] + [min(max(step, 0), len(rec) - 1) for step in steps] + [len(rec) - 1]
        # one model per stretch of steps: the controller's own, then one per change (built, so
        # the controller that ran is not touched)
        models = [ctrl] + [type(ctrl)(gains, dt=ctrl.dt) for _, gains in changes]
        parts = []
        for model, a, b in zip(models, bounds[:-1], bounds[1:]):
            if b > a:  # steps a .. b-1, each with its next state
                needed = model.lumped_term(qdot[a:b], qdot[a + 1:b + 1], rec[a:b, col['tau']])
                parts.append((needed - rec[a:b, col['F_hat']]) * model.lumped_torque_scale())
        err = np.concatenate(parts)
        out[joint] = {'rms_Nm': float(np.sqrt(np.mean(err * err))),
                      'max_Nm': float(np.max(np.abs(err)))}
    return out


def run_metrics(records: Mapping[str, np.ndarray], dt: float, *,
                field_names: Sequence[str],
                tau_max: Optional[Mapping[str, float]] = None, dh=None,
                split: Optional[int] = None,
                true_q: Optional[Mapping[str, np.ndarray]] = None,
                true_qdot: Optional[Mapping[str, np.ndarray]] = None,
                controllers: Optional[Mapping[str, object]] = None,
                retunes: Optional[Mapping[str, Sequence[Tuple[int, object]]]] = None) -> dict:
    """
    Joint and foot metrics of a whole run.

    Parameters
    ----------
    records : mapping
        Actuated joint name -> array of shape (N, len(field_names)): the step records.
    dt : float
        Sample time, s.
    field_names : sequence of str
        Names of the record columns (``exo_control.laws.FIELDS``).
    tau_max : mapping, optional
        Joint -> torque limit, for ``time_at_limit_s``.
    dh : exo_description.model.DHModel, optional
        Geometry (default: the package's ``dh.yaml``).
    split : int, optional
        Samples before the gait's switch (for ``time_at_limit_before_switch_s``).
    true_q : mapping, optional
        Joint -> the plant's true angle per step. When the controllers read something else
        (a device's encoders, delayed; noise), the errors are those of the true state:
        ``q_d - q_true``, and the feet from ``FK(q_true)``. Default: the recorded ``q``.
    true_qdot, controllers, retunes : mapping, optional
        The plant's true velocity per step and the controllers that ran (and their live gain
        changes): given both ``true_qdot`` and ``controllers``, each joint gets its
        ``tde_error`` (:func:`tde_error_metrics`).

    Returns
    -------
    dict
        ``{"joints": {joint: {...}}, "feet": {"left"|"right": {"max_abs_m": [x, y, z],
        "rms_m": [x, y, z]}}}``; a foot is present only when all five of its joints are.

    """
    col = {name: i for i, name in enumerate(field_names)}
    joints = {}

    def angle(joint, n=None):
        rec = np.asarray(records[joint])
        q = rec[:, col['q']] if true_q is None else np.asarray(true_q[joint], dtype=float)
        return q[:len(rec) if n is None else n]

    for joint, rec in records.items():
        rec = np.asarray(rec, dtype=float)
        limit = None if tau_max is None else tau_max.get(joint)
        e = rec[:, col['e']] if true_q is None else rec[:, col['q_d']] - angle(joint)
        joints[joint] = joint_metrics(e, rec[:, col['tau']], dt, limit, split)
    if true_qdot is not None and controllers is not None:
        tde = tde_error_metrics(controllers, records, true_qdot, field_names=field_names,
                                retunes=retunes)
        for joint, value in tde.items():
            joints[joint]['tde_error'] = value
    feet = {}
    dh = dh if dh is not None else load_dh()
    for side in SIDES:
        names = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
        if not all(n in records for n in names):
            continue
        n = min(len(records[name]) for name in names)
        q = np.column_stack([angle(name, n) for name in names])
        q_d = np.column_stack([np.asarray(records[name])[:n, col['q_d']] for name in names])
        feet[side] = foot_metrics(ankle_errors(q, q_d, dh[side]))
    return {'joints': joints, 'feet': feet}

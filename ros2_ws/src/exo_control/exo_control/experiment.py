"""
The paper's experiment in one process: plant + gait + 10 joint controllers at 1 kHz, no DDS.

``experiment --controller {mfc,nftsmc,mfanftsmc,tde2} --scenario {rehab,paper} --duration S
--switch-at S [--command-delay N] --out DIR`` runs the lockstep loop below and writes
``DIR/run.mcap`` (every step's ``/clock``, ``/joint_states``, ``/<joint>/effort_command`` and
``/<joint>/controller_state``, the topics and types of the ROS graph, through :mod:`exo_bag`)
and ``DIR/metrics.json``.

One step k (stamp ``k * dt``), the same sequence as the lockstep graph:

1. read the plant state (the state reached after k steps; effort = torque applied in step k-1);
2. evaluate the gait reference at ``t_k``;
3. each joint controller computes its law from (reference, state) -> torque;
4. apply the torques and advance the plant one step.

``--command-delay N`` (whole steps, default 0) puts a pure delay line between 3 and 4
(:class:`exo_sim.device.CommandDelay`): the torques computed in step k from the state of step k
are applied in step k + N, and in steps 0 .. N-1, before any command has arrived, the plant gets
zero torque (as the realtime simulator applies to a joint without a command). Nothing else
changes: the records, the bag's commands and the metrics are the controllers' own commands at
the step that computed them. N = 0 is the loop above, bit for bit.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import sys
import time
from typing import Callable, Dict, Mapping, Optional

import numpy as np

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_graph.contract import STEP_NS
from exo_graph.runtime import quiet_when_stdout_closed

DEFAULT_DURATION = 8.0
DEFAULT_SWITCH_AT = 4.0


class ExperimentError(Exception):
    """A bad experiment set-up, reported on one line (exit code 2)."""


def build_gait(switch_at: Optional[float], *, gait_config=None, blend: Optional[str] = None):
    """
    Build the gait reference ``q_d`` with the eqs. (25)-(26) switch at ``switch_at``.

    ``switch_at`` None: no switch.
    """
    from exo_gait.gait import BaseGait, GaitReference, ModeSwitch, load_gait_config
    params, switch_defaults = load_gait_config(gait_config)
    if blend is not None:
        switch_defaults = {**switch_defaults, 'blend': blend}
    switch = None
    if switch_at is not None:
        switch = ModeSwitch(switch_time=switch_at, **switch_defaults)
    return GaitReference(BaseGait(params), switch)


def build_controllers(controller: str, *, gains_path=None, joints=ACTUATED_JOINTS,
                      dt: float = STEP_NS / 1e9, overrides=None):
    """
    One controller per joint, from the gains YAML (default: Table 3, controllers.yaml).

    ``overrides`` maps a joint of ``joints`` to its gain overrides (a mapping of YAML keys to
    values, :func:`exo_control.gains.gains_for`); any other key is a ``ValueError`` (a flat
    mapping of gains, keyed by gain instead of by joint, would otherwise be ignored).
    """
    from exo_control.gains import gains_for, load_gains
    from exo_control.laws import make_controller
    if overrides:
        stray = sorted(str(k) for k in overrides if k not in joints)
        if stray:
            raise ValueError(f'gain_overrides: keys must be joints ({", ".join(joints)}); got '
                             f'{", ".join(stray)} (overrides are keyed by joint, then by gain)')
        bad = sorted(str(k) for k, v in overrides.items() if not isinstance(v, Mapping))
        if bad:
            raise ValueError(f'gain_overrides: the value of {", ".join(bad)} must be a mapping '
                             'of gain names to values')
    table = load_gains(gains_path)
    return {j: make_controller(controller, gains_for(controller, j, table,
                                                     (overrides or {}).get(j)), dt=dt)
            for j in joints}


class Experiment:
    """
    The in-process lockstep loop.

    Parameters
    ----------
    controller : str
        Registered controller name (``mfc``, ``nftsmc``, ``mfanftsmc``, ``tde2``).
    scenario : str
        Scenario name (:mod:`exo_description.scenario`; default ``rehab``): the gait, the
        drives and the gains, each replaced by ``gait_config``, ``actuator_config`` or
        ``gains_path`` when given.
    duration : float
        Sim seconds to run (> 0).
    switch_at : float or None
        Switch time ``Ts`` of the gait, s; ``None`` for no switch.
    body_mass, body_height : float
        The wearer (kg, m).
    gains_path, actuator_config, gait_config : path, optional
        Alternative YAML files (defaults: the scenario's).
    blend : str, optional
        Transient blend (``printed`` or ``smooth``); default from the gait YAML.
    gain_overrides : mapping, optional
        Joint -> {gain YAML key: value}, applied over the gains file (what the tuner passes);
        a key that is not an actuated joint is an :class:`ExperimentError`.
    device_config, wearer_config : path or mapping, optional
        The emulated device and the wearer (defaults: the scenario's, if it has them;
        :func:`exo_sim.rig.build_rig`).
    wearer_seed : int
        Seed of the wearer's stride-to-stride variation (the simulator's ``wearer_seed``).
    command_delay : int
        Extra command delay, whole steps (>= 0; default 0, none): the command computed in step
        k is applied in step k + N, zero torque before step N (module docstring).

    """

    def __init__(self, *, controller: str = 'mfanftsmc', scenario: Optional[str] = None,
                 duration: float = DEFAULT_DURATION,
                 switch_at: Optional[float] = DEFAULT_SWITCH_AT, body_mass: float = 75.0,
                 body_height: float = 1.75, gains_path=None, actuator_config=None,
                 gait_config=None, blend: Optional[str] = None, gain_overrides=None,
                 device_config=None, wearer_config=None, wearer_seed: int = 0,
                 command_delay: int = 0):
        from exo_control.laws import controller_names
        if controller not in controller_names():
            raise ExperimentError(f'--controller: unknown controller {controller!r}; '
                                  f'choose from {", ".join(controller_names())}')
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
            raise ExperimentError(f'--duration: must be a positive number of seconds, '
                                  f'got {duration!r}')
        if switch_at is not None and not (math.isfinite(switch_at) and switch_at >= 0):
            raise ExperimentError(f'--switch-at: must be >= 0 seconds, got {switch_at!r}')
        if isinstance(command_delay, bool) or not isinstance(command_delay, int) \
                or command_delay < 0:
            raise ExperimentError(f'--command-delay: expected a whole number of steps >= 0, '
                                  f'got {command_delay!r}')
        from exo_description.scenario import ScenarioError, load_scenario
        try:
            self.scenario = load_scenario(scenario)
            gains_path = gains_path or self.scenario.gains_path(controller)
        except ScenarioError as exc:
            raise ExperimentError(f'--scenario: {exc}') from None
        gait_config = gait_config or self.scenario.gait_path
        actuator_config = actuator_config or self.scenario.actuators_path
        self.gains_path = gains_path
        self.controller = controller
        self.duration = float(duration)
        self.switch_at = switch_at
        self.steps = int(round(self.duration * 1e9 / STEP_NS))
        if command_delay and command_delay >= self.steps:
            raise ExperimentError(f'--command-delay: {command_delay} steps is not shorter than '
                                  f'the run ({self.steps} steps): no command would arrive')
        self.command_delay = int(command_delay)
        self.dt = STEP_NS / 1e9
        try:
            self.gait = build_gait(switch_at, gait_config=gait_config, blend=blend)
            self.controllers = build_controllers(controller, gains_path=gains_path,
                                                 dt=self.dt, overrides=gain_overrides)
        except ValueError as exc:
            raise ExperimentError(str(exc)) from None
        from exo_sim.rig import build_rig
        ref0 = self.gait.evaluate(0.0)
        start = dict(zip(ACTUATED_JOINTS, ref0.position))
        start_v = dict(zip(ACTUATED_JOINTS, ref0.velocity))
        if device_config is None:
            device_config = self.scenario.device_path
        if wearer_config is None:
            wearer_config = self.scenario.wearer_path
        if isinstance(wearer_seed, bool) or not isinstance(wearer_seed, int) or wearer_seed < 0:
            raise ExperimentError(f'--wearer-seed: expected an integer >= 0, got '
                                  f'{wearer_seed!r}')
        try:
            self.rig = build_rig(body_mass=body_mass, body_height=body_height,
                                 actuator_config=actuator_config, device_config=device_config,
                                 wearer_config=wearer_config, wearer_seed=wearer_seed,
                                 dt=self.dt, initial_positions=start, initial_velocities=start_v)
        except ValueError as exc:
            raise ExperimentError(str(exc)) from None
        self.plant = self.rig.plant

    def close(self) -> None:
        """Release the physics engine."""
        self.plant.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def run(self, writer=None, *, progress: Optional[Callable[[int, float], None]] = None,
            progress_every: Optional[int] = None) -> Dict[str, np.ndarray]:
        """
        Run every step; write each step's messages to ``writer`` (a BagWriter) if given.

        ``progress(k, wall_s)`` is called every ``progress_every`` steps (default: every sim
        second); an exception it raises stops the run.

        Returns
        -------
        dict
            Joint -> array (steps, 11) of the step records (``exo_control.laws.FIELDS``).
            The plant's true angles and velocities per step are kept in :attr:`true_q` and
            :attr:`true_qdot` (arrays (steps, 12), ``ALL_JOINTS`` order).

        """
        from exo_gait.gait import stamp_to_time
        from exo_control.laws import FIELDS
        joints = ACTUATED_JOINTS
        ctrls = [self.controllers[j] for j in joints]
        index = [ALL_JOINTS.index(j) for j in joints]
        records = {j: np.empty((self.steps, len(FIELDS))) for j in joints}
        rec_rows = [records[j] for j in joints]
        emit = None
        rig = self.rig
        if writer is not None:
            custom = {'scenario': self.scenario.name, 'controller': self.controller,
                      'gains_file': os.fspath(self.gains_path)}
            if self.command_delay:
                custom['command_delay_steps'] = str(self.command_delay)
            emit = _BagEmitter(writer, custom, truth=rig.emulated, wearer=rig.wearer)
        plant, gait = self.plant, self.gait
        sensing = rig.sensing
        wearer = rig.wearer
        delay = None
        if self.command_delay:
            from exo_sim.device import CommandDelay
            delay = CommandDelay(steps=self.command_delay, size=len(joints))
        self.true_q = true_q = np.empty((self.steps, len(ALL_JOINTS)))
        self.true_qdot = true_qdot = np.empty((self.steps, len(ALL_JOINTS)))
        wall0 = time.perf_counter()
        report_every = progress_every or max(1, int(round(1.0 / self.dt)))
        for k in range(self.steps):
            stamp = k * STEP_NS
            state = plant.state()
            true_q[k] = state.q
            true_qdot[k] = state.qdot
            ref = gait.evaluate(stamp_to_time(stamp))
            if sensing is None:
                q, qdot = state.q, state.qdot
            else:
                q, qdot = sensing.apply(state.q, state.qdot)
            if wearer is not None:
                plant.prepare()   # the wearer's torques of this step, from the true state
            taus = []
            recs = []
            for i, ctrl in enumerate(ctrls):
                j = index[i]
                rec = ctrl.step(ref.position[i], ref.velocity[i], ref.acceleration[i],
                                q[j], qdot[j])
                rec_rows[i][k] = rec
                recs.append(rec)
                taus.append(rec.tau)
            if emit is not None:
                emit.step(stamp, state, q, qdot, joints, recs,
                          plant.wearer_torque if wearer is not None else None)
            plant.step(taus if delay is None else delay.apply(taus))
            if progress is not None and (k + 1) % report_every == 0:
                progress(k + 1, time.perf_counter() - wall0)
        self.wall_s = time.perf_counter() - wall0
        return records


class _BagEmitter:
    """Writes one step's messages, the graph's topics and QoS, through the bag module."""

    def __init__(self, writer, custom_data=None, *, truth: bool = False, wearer=None):
        from exo_bag import qos_profiles_yaml
        from exo_graph import contract
        from exo_graph import qos as graph_qos
        self.writer = writer
        for key, value in (custom_data or {}).items():
            writer.set_custom_data(key, value)
        self._topics = [contract.CLOCK_TOPIC, contract.JOINT_STATES_TOPIC]
        self._truth_topic = contract.TRUE_JOINT_STATES_TOPIC if truth else None
        self._wearer_topic = contract.WEARER_TORQUE_TOPIC if wearer is not None else None
        self._wearer_joints = tuple(wearer.joints) if wearer is not None else ()
        self._wearer_index = [ALL_JOINTS.index(j) for j in self._wearer_joints]
        self._topics += [t for t in (self._truth_topic, self._wearer_topic) if t]
        for j in ACTUATED_JOINTS:
            self._topics += [contract.effort_command_topic(j), contract.controller_state_topic(j)]
        for topic in self._topics:
            type_name, qos = graph_qos.GRAPH_TOPICS[topic]
            writer.add_topic(topic, type_name, qos_yaml=qos_profiles_yaml([qos]))
        import types
        from exo_control.messages import controller_state_msg, effort_command_msg
        from exo_sim.messages import clock_msg, joint_state_msg
        # the message builders the graph's nodes use, bound once (not imported every step)
        self._msgs = types.SimpleNamespace(
            clock_msg=clock_msg, joint_state_msg=joint_state_msg,
            effort_command_msg=effort_command_msg, controller_state_msg=controller_state_msg)
        self._clock_topic = contract.CLOCK_TOPIC
        self._states_topic = contract.JOINT_STATES_TOPIC
        self._commands = [contract.effort_command_topic(j) for j in ACTUATED_JOINTS]
        self._states = [contract.controller_state_topic(j) for j in ACTUATED_JOINTS]

    def step(self, stamp, state, q, qdot, joints, recs, wearer_torque=None):
        """
        Write step ``stamp``'s messages.

        ``state`` is the plant's true state, ``q, qdot`` what the controllers read,
        ``wearer_torque`` the wearer's torques (12, ``ALL_JOINTS`` order).
        """
        w, m = self.writer, self._msgs
        w.write_message(self._clock_topic, m.clock_msg(stamp), stamp, stamp)
        w.write_message(self._states_topic,
                        m.joint_state_msg(stamp, ALL_JOINTS, q, qdot, state.effort),
                        stamp, stamp)
        if self._truth_topic is not None:
            w.write_message(self._truth_topic,
                            m.joint_state_msg(stamp, ALL_JOINTS, state.q, state.qdot,
                                              state.effort), stamp, stamp)
        if self._wearer_topic is not None:
            efforts = [wearer_torque[i] for i in self._wearer_index]
            w.write_message(self._wearer_topic,
                            m.joint_state_msg(stamp, self._wearer_joints, (), (), efforts),
                            stamp, stamp)
        for joint, cmd_topic, st_topic, rec in zip(joints, self._commands, self._states, recs):
            w.write_message(cmd_topic, m.effort_command_msg(stamp, joint, rec.tau), stamp, stamp)
            w.write_message(st_topic, m.controller_state_msg(stamp, joint, rec), stamp, stamp)


def compute_metrics(exp: Experiment, records) -> dict:
    """Compute the run's metrics.json content."""
    from exo_control.laws import FIELDS
    from exo_control.metrics import run_metrics
    tau_max = {j: c.gains.tau_max for j, c in exp.controllers.items()}
    split = exp.steps if exp.switch_at is None else min(
        exp.steps, int(math.ceil(exp.switch_at / exp.dt - 1e-9)))
    column = {j: ALL_JOINTS.index(j) for j in records}
    true_q = {j: exp.true_q[:, i] for j, i in column.items()} if exp.rig.emulated else None
    body = run_metrics(records, exp.dt, field_names=FIELDS, tau_max=tau_max, split=split,
                       true_q=true_q, controllers=exp.controllers,
                       true_qdot={j: exp.true_qdot[:, i] for j, i in column.items()})
    wall = getattr(exp, 'wall_s', float('nan'))
    return {
        'controller': exp.controller,
        'scenario': exp.scenario.name,
        'gains_file': os.fspath(exp.gains_path),
        'device': exp.rig.device.source if exp.rig.device is not None else None,
        'wearer': _wearer_source(exp.rig.wearer),
        'duration_s': exp.duration,
        'switch_at_s': exp.switch_at if exp.switch_at is not None else None,
        'steps': exp.steps,
        'dt_s': exp.dt,
        'command_delay_steps': exp.command_delay,
        'joints': body['joints'],
        'feet': body['feet'],
        'wall_s': wall,
        'rtf': exp.duration / wall if wall and wall > 0 else float('nan'),
    }


def _wearer_source(wearer) -> Optional[str]:
    return None if wearer is None else getattr(wearer.config, 'source', '<wearer>')


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='experiment',
        description='Run the paper experiment (plant + gait + 10 controllers, 1 kHz lockstep) '
                    'in one process and write DIR/run.mcap and DIR/metrics.json.')
    parser.add_argument('--controller', default='mfanftsmc',
                        help='controller law: mfc, nftsmc, mfanftsmc (default) or tde2')
    parser.add_argument('--scenario', default=None,
                        help='scenario: rehab (default), rehab_device, rehab_spastic or paper '
                             '(gait, drives, device, wearer and gains)')
    parser.add_argument('--duration', type=float, default=DEFAULT_DURATION,
                        help='sim seconds (default 8)')
    parser.add_argument('--switch-at', type=float, default=DEFAULT_SWITCH_AT,
                        help='slow-to-fast switch time Ts in sim seconds (default 4); '
                             'negative values are refused; use --no-switch for none')
    parser.add_argument('--no-switch', action='store_true', help='walk in slow mode only')
    parser.add_argument('--out', required=True, help='output directory')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace DIR/run.mcap and DIR/metrics.json if they exist')
    parser.add_argument('--no-bag', action='store_true', help='write metrics.json only')
    parser.add_argument('--mass', type=float, default=75.0, help="wearer's body mass, kg")
    parser.add_argument('--height', type=float, default=1.75, help="wearer's height, m")
    parser.add_argument('--gains', default=None,
                        help="controller gains YAML (default: the scenario's gains of the law)")
    parser.add_argument('--actuators', default=None,
                        help="actuator/plant YAML (default: the scenario's)")
    parser.add_argument('--gait', default=None, help="gait YAML (default: the scenario's)")
    parser.add_argument('--device', default=None,
                        help="emulated device YAML (default: the scenario's, if any)")
    parser.add_argument('--wearer', default=None,
                        help="wearer model YAML (default: the scenario's, if any)")
    parser.add_argument('--wearer-seed', type=int, default=0,
                        help="seed of the wearer's stride-to-stride variation (default 0)")
    parser.add_argument('--blend', choices=('printed', 'smooth'), default=None,
                        help='transient blend of eq. (25) (default: the gait YAML)')
    parser.add_argument('--command-delay', default='0', metavar='N',
                        help='extra command delay, whole 1 ms steps (default 0): the command '
                             'of step k is applied at step k + N, zero torque before step N')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    return parser


def parse_command_delay(text: str) -> int:
    """
    Return the ``--command-delay`` value: a whole number of steps >= 0.

    Raises
    ------
    ExperimentError
        Anything else (one line naming the option).

    """
    word = text.strip() if isinstance(text, str) else ''
    if not (word.isdigit() and word.isascii()):
        raise ExperimentError(f'--command-delay: expected a whole number of steps >= 0, got '
                              f'{text!r}')
    return int(word)


def _prepare_out(out: str, overwrite: bool, want_bag: bool) -> Path:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ExperimentError(f'--out: {out} exists and is not a directory')
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExperimentError(f'--out: cannot create {out}: {exc.strerror}') from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ExperimentError(f'--out: {out} is not writable')
    targets = [path / 'metrics.json'] + ([path / 'run.mcap'] if want_bag else [])
    existing = [str(t) for t in targets if t.exists()]
    if existing and not overwrite:
        raise ExperimentError(f'--out: {existing[0]} exists (use --overwrite to replace it)')
    return path


@quiet_when_stdout_closed
def main(args=None) -> int:
    """Entry point of ``experiment``."""
    parser = _parser()
    ns = parser.parse_args(args)
    try:
        command_delay = parse_command_delay(ns.command_delay)
        out = _prepare_out(ns.out, ns.overwrite, not ns.no_bag)
        exp = Experiment(controller=ns.controller, scenario=ns.scenario, duration=ns.duration,
                         switch_at=None if ns.no_switch else ns.switch_at,
                         body_mass=ns.mass, body_height=ns.height, gains_path=ns.gains,
                         actuator_config=ns.actuators, gait_config=ns.gait, blend=ns.blend,
                         device_config=ns.device, wearer_config=ns.wearer,
                         wearer_seed=ns.wearer_seed, command_delay=command_delay)
    except ExperimentError as exc:
        print(f'experiment: error: {exc}', file=sys.stderr)
        return 2

    def progress(k, wall):
        sim = k * exp.dt
        print(f'experiment: {exp.controller}: sim {sim:5.2f} / {exp.duration:.2f} s, '
              f'real-time factor {sim / wall:.2f}', file=sys.stderr, flush=True)

    from exo_bag import BagError, BagWriter
    try:
        with exp:
            if ns.no_bag:
                records = exp.run(progress=None if ns.quiet else progress)
            else:
                bag_path = out / 'run.mcap'
                with BagWriter(str(bag_path), overwrite=ns.overwrite) as writer:
                    records = exp.run(writer, progress=None if ns.quiet else progress)
            metrics = compute_metrics(exp, records)
    except KeyboardInterrupt:
        print('experiment: interrupted', file=sys.stderr)
        return 130
    except BagError as exc:  # e.g. a full disk: the bag closed with what it has
        print(f'experiment: error: {exc}', file=sys.stderr)
        return 1
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
    print(summary_table(metrics))
    return 0


def summary_table(metrics: dict) -> str:
    """Return a short plain-text summary of a metrics.json."""
    lines = [f"controller {metrics['controller']}, scenario {metrics.get('scenario', '?')}: "
             f"{metrics['duration_s']:.2f} s sim, "
             f"wall {metrics['wall_s']:.2f} s, real-time factor {metrics['rtf']:.2f}"
             + (f", command delay {metrics['command_delay_steps']} step(s)"
                if metrics.get('command_delay_steps') else ''),
             f"{'joint':<16}{'max|e| rad':>12}{'rms e rad':>12}{'max|tau| Nm':>13}"
             f"{'TV(tau)/s':>12}"]
    for joint, m in metrics['joints'].items():
        lines.append(f"{joint:<16}{m['max_abs_e']:>12.4g}{m['rms_e']:>12.4g}"
                     f"{m['max_abs_tau']:>13.4g}{m['tau_tv_per_s']:>12.4g}")
    for side, f in metrics['feet'].items():
        mx = ', '.join(f'{v * 1000:.3g}' for v in f['max_abs_m'])
        rms = ', '.join(f'{v * 1000:.3g}' for v in f['rms_m'])
        lines.append(f'{side} ankle error (x, y, z) mm: max [{mx}], rms [{rms}]')
    return '\n'.join(lines)


if __name__ == '__main__':
    sys.exit(main())

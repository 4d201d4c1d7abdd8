"""
Automatic gain search for one law in one scenario: Optuna (seeded TPE) over trials on Ray.

``tune --controller LAW --scenario S --trials N --seed K --out DIR [--workers W]
[--address ADDR] [--resume] [--duration D] [--switch-at TS] [--start FILE] [--delays N,N,...]``

Each trial is one in-process experiment (:class:`exo_control.experiment.Experiment`: plant,
gait, 10 controllers, no DDS) with the trial's gains, 8 s with the switch at 4 s by default.

Search space
    The law's own declaration (``search_space`` of its class in :mod:`exo_control.laws`), one
    value per joint type (Table 3's columns: hip_aa, hip_ei, hip_fe, knee_fe, ankle_fe; both
    legs share them). Parameters are named ``<joint type>.<key>`` (e.g. ``hip_fe.Kp``).
    Every other gain is the start file's. Trial 0 is the start file's own values (the
    scenario's gains of the law, or Table 3 when it has none yet), so a tune never ends
    worse than where it started.

Objective (the same for every law; lower is better, in millimetre-equivalents)::

    objective = 1000 * max_ankle_error_m + 20 * limit_time_s + 0.002 * tau_tv_per_s
                + 100 * max_joint_error_rad

* ``max_ankle_error_m``: the maximum over both feet and the three D-H axes (x lateral, y
  vertical, z forward) of ``feet.<side>.max_abs_m`` of the experiment's metrics (exactly what
  ``experiment`` writes; of the plant's true state when the scenario has a device). The x axis
  counts too: with y and z alone, a tune left NFTSMC a +-6 mm lateral limit cycle at the hip
  A/A that the objective could not see;
* ``limit_time_s``: seconds at the torque limit, summed over the 10 joints (|tau| >= 99.9 %
  of tau_max): 1 ms at the limit costs 0.02 mm;
* ``tau_tv_per_s``: the torque's total variation per second, averaged over the 10 joints
  (N m/s), a chattering index: 1000 N m/s costs 2 mm;
* ``max_joint_error_rad``: the largest joint tracking error |q_d - q| of the 10 joints: 0.01 rad
  costs 1 mm. Without it the search is free to let the joints that the y/z ankle error does not
  see drift: the hip A/A and E/I (they move the ankle laterally, on x) and the ankle F/E (it
  tilts the sole); a first tune without this term left tde2 with 77 mm of lateral ankle error
  and mfc with 0.075 rad at the ankle F/E.

Delay-robust objective (``--delays 0,1,2,3``; default ``0``, the objective above as it is): each
trial runs once per extra command delay (:class:`exo_control.experiment.Experiment`'s
``command_delay``: the command of step k applied at step k + N, zero torque before step N) and
its objective is the worst of those runs; its terms are the worst run's. trials.csv then ends
with ``worst_delay`` and, per delay N, ``delayN.objective`` and ``delayN.<term>``; the gains
file's header names the delays and the best trial's figures at each.

A trial fails (status ``fail``, no objective) when it is unstable: a non-finite state or
torque, or a joint outside its Table 1 limit ("Limitation" column), checked every 0.1 s of
sim time (the run stops there); or when its gains are refused by the law.

Outputs in DIR: ``journal.log`` (Optuna's journal: ``--resume`` continues from it),
``best.yaml`` (a complete gains file, loadable by ``--gains`` and ``gains_file:=``),
``trials.csv``, ``convergence.png`` and ``tune.json`` (the summary).

Trials run on Ray: by default a local instance with W workers (one CPU each, on the loopback
address, no dashboard, no usage statistics); with ``--address`` (or ``RAY_ADDRESS``) an
existing cluster whose nodes have this workspace installed and sourced. With ``--workers 1``
trials are asked and told one at a time, so the same seed and trial count give the same
``best.yaml``.
"""

from __future__ import annotations

import argparse
import csv
from datetime import datetime, timezone
import json
import math
import os
from pathlib import Path
import socket
import sys
import time
from typing import Dict, List, Mapping, Optional

from exo_graph.runtime import quiet_when_stdout_closed

JOURNAL = 'journal.log'
BEST = 'best.yaml'
TRIALS_CSV = 'trials.csv'
CONVERGENCE = 'convergence.png'
SUMMARY = 'tune.json'
#: Fixed columns of trials.csv (then one column per parameter, then EXTRA_COLUMNS).
CSV_COLUMNS = ('trial', 'status', 'objective', 'max_ankle_error_m', 'limit_time_s',
               'tau_tv_per_s', 'wall_s')
#: Last columns of trials.csv: the objective's further terms.
EXTRA_COLUMNS = ('max_joint_error_rad',)
#: Objective weights: mm per m of ankle error, mm per second at the limit, mm per N m/s, mm per
#: rad of joint error.
W_ERROR, W_LIMIT, W_TV, W_JOINT = 1000.0, 20.0, 0.002, 100.0
#: The objective's terms, in the order of ``objective_value``'s arguments.
TERMS = ('max_ankle_error_m', 'limit_time_s', 'tau_tv_per_s', 'max_joint_error_rad')
#: Extra command delays of a trial (whole steps) by default: none, the lockstep loop as it is.
DEFAULT_DELAYS = (0,)
#: The largest extra command delay a trial may take, steps (1 ms each).
MAX_DELAY = 1000
#: Sim seconds between two stability checks of a trial.
CHECK_EVERY_S = 0.1
#: Seconds to wait for a Ray cluster address to answer.
CONNECT_TIMEOUT_S = 10.0


class TuneError(Exception):
    """A bad tune request (one line, exit code 2)."""


class Unstable(Exception):
    """A trial's run left the stable region (the trial fails)."""


# ------------------------------------------------------------------------------ objective

def objective_value(max_ankle_error_m: float, limit_time_s: float, tau_tv_per_s: float,
                    max_joint_error_rad: float) -> float:
    """Return the tune objective from its four terms (see the module docstring)."""
    return (W_ERROR * max_ankle_error_m + W_LIMIT * limit_time_s + W_TV * tau_tv_per_s
            + W_JOINT * max_joint_error_rad)


def objective_terms(metrics: Mapping) -> Dict[str, float]:
    """Return the objective's terms from an experiment's metrics (``compute_metrics``)."""
    err = max(max(foot['max_abs_m']) for foot in metrics['feet'].values())
    joints = metrics['joints'].values()
    limit = sum(j.get('time_at_limit_s', 0.0) for j in joints)
    tv = sum(j['tau_tv_per_s'] for j in joints) / len(metrics['joints'])
    joint_err = max(j['max_abs_e'] for j in metrics['joints'].values())
    return {'max_ankle_error_m': float(err), 'limit_time_s': float(limit),
            'tau_tv_per_s': float(tv), 'max_joint_error_rad': float(joint_err)}


def parse_delays(text) -> tuple:
    """
    Return the ``--delays`` value: the distinct extra command delays, whole steps, ascending.

    Parameters
    ----------
    text : str or sequence of int
        Comma-separated whole numbers of steps, each 0 to :data:`MAX_DELAY`, e.g.
        ``'0,1,2,3'``.

    Raises
    ------
    TuneError
        An empty list, a value that is not a whole number in range, or a repeated value.

    """
    items = text.split(',') if isinstance(text, str) else list(text)
    values = []
    for item in items:
        if isinstance(item, str):
            value = int(item) if item.strip().isdigit() and item.strip().isascii() else None
        else:
            value = item if isinstance(item, int) and not isinstance(item, bool) else None
        if value is None or not 0 <= value <= MAX_DELAY:
            raise TuneError(f'--delays: expected comma-separated whole numbers of steps, 0 to '
                            f'{MAX_DELAY}, got {text!r}')
        if value in values:
            raise TuneError(f'--delays: {value} is given twice in {text!r}')
        values.append(value)
    if not values:
        raise TuneError('--delays: expected at least one delay')
    return tuple(sorted(values))


# ------------------------------------------------------------------------------ gains files

def joint_types() -> tuple:
    from exo_description.model import ACTUATED_LEG_JOINTS
    return ACTUATED_LEG_JOINTS


def parameter_names(law: str) -> List[str]:
    """``<joint type>.<key>`` of every searched parameter, in a fixed order."""
    from exo_control.laws import search_space
    return [f'{jt}.{key}' for jt in joint_types() for key in search_space(law)]


def read_gains_doc(path) -> dict:
    """Read a gains file as its raw YAML mapping (after checking that it loads)."""
    import yaml
    from exo_control.gains import load_gains
    load_gains(path)
    with open(path, encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def start_values(law: str, table: Mapping) -> Dict[str, float]:
    """
    Return the searched parameters' values in a resolved gains table (trial 0).

    The values are clipped into range.
    """
    from exo_control.gains import gains_for
    from exo_control.laws import search_space
    space = search_space(law)
    out = {}
    for jt in joint_types():
        gains = gains_for(law, f'left_{jt}', table)
        for key, rng in space.items():
            attr = 'lam' if key == 'lambda' else key
            value = float(getattr(gains, attr))
            out[f'{jt}.{key}'] = min(max(value, rng.low), rng.high)
    return out


def overrides_of(params: Mapping[str, float]) -> Dict[str, Dict[str, float]]:
    """Per-joint gain overrides (both legs) from ``<joint type>.<key>`` parameters."""
    from exo_description.model import ACTUATED_JOINTS
    by_type: Dict[str, Dict[str, float]] = {}
    for name, value in params.items():
        jt, key = name.split('.', 1)
        by_type.setdefault(jt, {})[key] = float(value)
    return {j: dict(by_type.get(j.split('_', 1)[1], {})) for j in ACTUATED_JOINTS}


def gains_doc_with(base_doc: Mapping, law: str, params: Mapping[str, float]) -> dict:
    """
    ``base_doc`` with the parameters written into each column's ``<law>:`` section.

    The section of a law wins over the column's shared keys (exo_control.gains), so the
    result gives the law exactly these values and leaves the other laws' values alone.
    """
    import copy
    doc = copy.deepcopy(dict(base_doc))
    columns = doc.setdefault('columns', {})
    for name, value in params.items():
        jt, key = name.split('.', 1)
        column = columns.setdefault(jt, {}) or {}
        columns[jt] = column
        section = column.get(law) or {}
        section[key] = float(value)
        column[law] = section
    return doc


def write_gains_file(path, doc: Mapping, header: str) -> None:
    """Write a gains YAML: ``header`` as comment lines, then the document."""
    import yaml
    lines = ''.join(f'# {line}'.rstrip() + '\n' for line in header.splitlines())
    body = yaml.safe_dump(dict(doc), sort_keys=False, default_flow_style=None, width=100)
    tmp = f'{path}.tmp'
    with open(tmp, 'w', encoding='utf-8') as stream:
        stream.write(lines + body)
    os.replace(tmp, path)


# ------------------------------------------------------------------------------ one trial

def run_trial(spec: Mapping) -> dict:
    """
    Run one trial (in a Ray worker or in-process) and return its result row.

    ``spec``: law, scenario, start_gains (path), params, duration, switch_at, and optionally
    delays (the extra command delays, whole steps, :func:`parse_delays`; default ``(0,)``).

    The trial runs the experiment once per delay (``Experiment(command_delay=N)``), in the
    order given; its objective is the worst (largest) of theirs, and its terms are those of that
    run (the first such delay on a tie), so the row's objective is still
    :func:`objective_value` of its terms. A run that fails fails the trial (the reason names the
    delay). With any delays but the default ``(0,)`` the row also holds ``worst_delay`` and
    ``per_delay`` (``str(delay)`` -> objective and terms of that run).
    """
    from exo_graph.numerics import blas_core
    delays = tuple(spec.get('delays', DEFAULT_DELAYS))
    t0 = time.perf_counter()
    result = {'status': 'fail', 'objective': None, 'max_ankle_error_m': None,
              'limit_time_s': None, 'tau_tv_per_s': None, 'max_joint_error_rad': None,
              'reason': ''}
    runs = {}
    for delay in delays:
        run = _run_once(spec, delay)
        if run['status'] != 'ok':
            result['reason'] = run['reason'] if delays == DEFAULT_DELAYS else \
                f'command delay {delay} step(s): {run["reason"]}'
            if run.get('refused'):   # the law refused the gains: the same at every delay
                result['wall_s'] = time.perf_counter() - t0
                return result
            break
        runs[delay] = run
    else:
        worst = max(delays, key=lambda d: runs[d]['objective'])
        result.update({k: runs[worst][k] for k in ('objective',) + TERMS}, status='ok')
        if delays != DEFAULT_DELAYS:
            result['worst_delay'] = worst
            result['per_delay'] = {str(d): {k: runs[d][k] for k in ('objective',) + TERMS}
                                   for d in delays}
    result['wall_s'] = time.perf_counter() - t0
    result['blas_core'] = blas_core()
    return result


def _run_once(spec: Mapping, delay: int) -> dict:
    """One experiment of a trial with ``delay`` steps of extra command delay."""
    import numpy as np
    from exo_control.experiment import Experiment, ExperimentError, compute_metrics
    from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS, load_joint_limits
    try:
        exp = Experiment(controller=spec['law'], scenario=spec['scenario'],
                         duration=spec['duration'], switch_at=spec['switch_at'],
                         gains_path=spec['start_gains'],
                         gain_overrides=overrides_of(spec['params']), command_delay=delay)
    except ExperimentError as exc:
        return {'status': 'fail', 'reason': str(exc), 'refused': True}
    lo, hi = (np.array(b) for b in load_joint_limits().bounds(ACTUATED_JOINTS))
    act = [ALL_JOINTS.index(j) for j in ACTUATED_JOINTS]
    every = max(1, int(round(CHECK_EVERY_S / exp.dt)))

    def check(k, _wall):
        q = np.asarray(exp.plant.state().q)
        if not np.all(np.isfinite(q)):
            raise Unstable(f'non-finite state at t = {k * exp.dt:.3f} s')
        bad = np.flatnonzero((q[act] < lo) | (q[act] > hi))
        if bad.size:
            raise Unstable(f'{ACTUATED_JOINTS[bad[0]]} outside its joint limits at '
                           f't = {k * exp.dt:.3f} s')

    try:
        with exp:
            records = exp.run(progress=check, progress_every=every)
            metrics = compute_metrics(exp, records)
        taus = np.concatenate([r[:, -1] for r in records.values()])
        if not np.all(np.isfinite(taus)):
            raise Unstable('non-finite torque')
    except Unstable as exc:
        return {'status': 'fail', 'reason': str(exc)}
    terms = objective_terms(metrics)
    return {'status': 'ok', 'objective': objective_value(**terms), **terms}


# ------------------------------------------------------------------------------ Ray

def check_address(address: str) -> None:
    """Fail fast (TuneError) when nobody listens at a ``host:port`` Ray address."""
    target = address.split('://', 1)[-1]
    if target == 'auto' or ':' not in target:
        return
    host, _, port = target.rpartition(':')
    try:
        port_no = int(port)
    except ValueError:
        raise TuneError(f'--address: {address!r} is not host:port') from None
    try:
        with socket.create_connection((host, port_no), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        raise TuneError(f'--address: no Ray cluster answers at {address} '
                        f'({exc.strerror or exc})') from None


def start_ray(workers: int, address: Optional[str]):
    """Initialise Ray: a local instance with ``workers`` CPUs, or join ``address``."""
    os.environ.setdefault('RAY_USAGE_STATS_ENABLED', '0')
    if not address:
        # A local instance on the loopback address only: Ray 2.61 replaces
        # _node_ip_address='127.0.0.1' by the machine's primary address and listens on every
        # interface, unless its "clusters" switch is off (read when ray is first imported).
        os.environ['RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'] = '0'
    import logging
    import ray
    if address:
        check_address(address)
        try:
            ray.init(address=address, logging_level=logging.ERROR, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = ' '.join(str(exc).split())[:200]
            raise TuneError(f'--address: cannot join the Ray cluster at {address} '
                            f'({first})') from None
    else:
        # address='local': always a new instance of our own (never a cluster that happens
        # to run on this machine)
        ray.init(address='local', num_cpus=workers, include_dashboard=False,
                 _node_ip_address='127.0.0.1',
                 logging_level=logging.ERROR, log_to_driver=False,
                 object_store_memory=100 * 1024 * 1024)
    return ray


# ------------------------------------------------------------------------------ the tune

def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='tune', description=__doc__.strip().splitlines()[0])
    p.add_argument('--controller', required=True, metavar='LAW',
                   help='law to tune: mfc, nftsmc, mfanftsmc or tde2')
    p.add_argument('--scenario', default=None, help='scenario (default rehab)')
    p.add_argument('--trials', type=int, required=True, metavar='N',
                   help='trials to finish in all (with --resume: including earlier ones)')
    p.add_argument('--seed', type=int, required=True, metavar='K', help="the sampler's seed")
    p.add_argument('--out', required=True, metavar='DIR', help='output folder')
    p.add_argument('--workers', type=int, default=2, metavar='W',
                   help='trials run at once (default 2); 1 makes the tune deterministic')
    p.add_argument('--address', default=None, metavar='ADDR',
                   help='join this Ray cluster (default: RAY_ADDRESS, else a local instance)')
    p.add_argument('--resume', action='store_true', help="continue DIR's tune")
    p.add_argument('--duration', type=float, default=8.0, metavar='D',
                   help='sim seconds per trial (default 8)')
    p.add_argument('--switch-at', type=float, default=4.0, metavar='TS',
                   help='slow-to-fast switch of each trial, sim s (default 4)')
    p.add_argument('--start', default=None, metavar='FILE',
                   help="gains file of trial 0 and of every gain not searched; 'table3' for "
                        "the paper's Table 3; 'tuned:SCENARIO' for the law's tuned gains of "
                        "another scenario (default: the scenario's gains of the law, or "
                        'Table 3 when it has none)')
    p.add_argument('--delays', default='0', metavar='N,N,...',
                   help='extra command delays, whole 1 ms steps (experiment --command-delay): '
                        "each trial runs once per delay and scores the worst; default '0' "
                        '(none), e.g. 0,1,2,3 for gains with a delay margin')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    return p


def _say(text: str) -> None:
    print(f'tune: {text}', file=sys.stderr, flush=True)


def _resolve(ns) -> dict:
    from exo_control.gains import GainsError, load_gains
    from exo_control.laws import controller_names, search_space
    from exo_description.scenario import (ScenarioError, load_scenario, table3_gains_path,
                                          tuned_gains_path)
    if ns.controller not in controller_names():
        raise TuneError(f'--controller: unknown law {ns.controller!r} (known: '
                        f'{", ".join(controller_names())})')
    if not search_space(ns.controller):
        raise TuneError(f'--controller: law {ns.controller!r} declares no search space')
    try:
        scenario = load_scenario(ns.scenario)
    except ScenarioError as exc:
        raise TuneError(f'--scenario: {exc}') from None
    if ns.trials < 1:
        raise TuneError(f'--trials: must be >= 1, got {ns.trials}')
    if ns.workers < 1:
        raise TuneError(f'--workers: must be >= 1, got {ns.workers}')
    if not (math.isfinite(ns.duration) and ns.duration > 0):
        raise TuneError(f'--duration: must be a positive number of seconds, got {ns.duration}')
    if not (math.isfinite(ns.switch_at) and ns.switch_at >= 0):
        raise TuneError(f'--switch-at: must be >= 0, got {ns.switch_at}')
    delays = parse_delays(ns.delays)
    if ns.start == 'table3':
        start = table3_gains_path()
    elif ns.start is not None and ns.start.startswith('tuned:'):
        other = ns.start.split(':', 1)[1]
        try:
            load_scenario(other)
        except ScenarioError as exc:
            raise TuneError(f'--start: {exc}') from None
        start = tuned_gains_path(other, ns.controller)
        if not start.is_file():
            raise TuneError(f'--start: scenario {other} has no tuned gains of '
                            f'{ns.controller} ({start} is missing)')
    elif ns.start is not None:
        start = Path(ns.start)
        if not start.is_file():
            raise TuneError(f'--start: gains file {ns.start} does not exist')
    else:
        try:
            start = scenario.gains_path(ns.controller)
        except ScenarioError:
            start = table3_gains_path()
    try:
        table = load_gains(start)
        base_doc = read_gains_doc(start)
    except GainsError as exc:
        raise TuneError(f'--start: {exc}') from None
    start = Path(start).resolve()
    label = start.name
    if start.parent.parent.name == 'tuned':   # a tuned file: name its scenario too
        label = f'tuned/{start.parent.name}/{start.name}'
    return {'scenario': scenario, 'start': start, 'start_label': label, 'table': table,
            'base_doc': base_doc, 'delays': delays}


def _prepare_out(out: Path, resume: bool) -> None:
    if out.exists() and not out.is_dir():
        raise TuneError(f'--out: {out} exists and is not a folder')
    journal = out / JOURNAL
    if journal.exists() and not resume:
        raise TuneError(f'--out: {out} already holds a tune ({journal}); use --resume to '
                        f'continue it or another --out')
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise TuneError(f'--out: cannot create {out} ({exc.strerror})') from None


def _study(out: Path, name: str, seed: int, resume: bool):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
    existing = [s.study_name for s in optuna.study.get_all_study_summaries(storage)]
    if resume and existing and name not in existing:
        raise TuneError(f'--resume: {out} holds the tune {existing[0]!r}, not {name!r}')
    done = 0
    if name in existing:
        done = len(optuna.load_study(study_name=name, storage=storage).trials)
    # On resume the sampler is re-seeded past the trials already drawn, so that it does not
    # draw the same random start-up points again.
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(seed=seed + done, multivariate=True,
                                             n_startup_trials=10)
    study = optuna.create_study(study_name=name, storage=storage, sampler=sampler,
                                direction='minimize', load_if_exists=True)
    return study


def _distributions(law: str):
    import optuna
    from exo_control.laws import search_space
    out = {}
    for jt in joint_types():
        for key, rng in search_space(law).items():
            out[f'{jt}.{key}'] = optuna.distributions.FloatDistribution(rng.low, rng.high,
                                                                        log=rng.log)
    return out


def _fmt_eta(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f'{seconds // 60} min {seconds % 60:02d} s' if seconds >= 60 else f'{seconds} s'


def run_tune(ns) -> int:
    import optuna
    resolved = _resolve(ns)
    out = Path(ns.out)
    _prepare_out(out, ns.resume)
    law, scenario = ns.controller, resolved['scenario']
    delays = resolved['delays']
    name = f'{law}@{scenario.name}'
    if delays != DEFAULT_DELAYS:   # a robust tune is another study: --resume cannot mix them
        name += f'@delays={",".join(map(str, delays))}'
    study = _study(out, name, ns.seed, ns.resume)
    dists = _distributions(law)
    # trials of an interrupted run that never finished: failed now, and run again
    for t in study.trials:
        if t.state == optuna.trial.TrialState.RUNNING:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            study.enqueue_trial(t.params)
    if not study.trials:
        study.enqueue_trial(start_values(law, resolved['table']))

    def finished():
        return [t for t in study.trials if t.state in (optuna.trial.TrialState.COMPLETE,
                                                       optuna.trial.TrialState.FAIL)
                and 'status' in t.user_attrs]

    address = ns.address or os.environ.get('RAY_ADDRESS') or None
    spec_base = {'law': law, 'scenario': scenario.name, 'start_gains': str(resolved['start']),
                 'duration': ns.duration, 'switch_at': ns.switch_at, 'delays': delays}
    remaining = ns.trials - len(finished())
    if remaining > 0:
        if not ns.quiet:
            where = f'the Ray cluster at {address}' if address else \
                f'a local Ray instance with {ns.workers} worker(s)'
            _say(f'{name}: {remaining} trial(s) to run on {where}; start gains '
                 f'{resolved["start"]}; journal {out / JOURNAL}')
        ray = start_ray(ns.workers, address)
        try:
            _drive(ray, study, dists, spec_base, ns, remaining, name, finished)
        except KeyboardInterrupt:
            write_outputs(out, study, law, resolved, ns, name)
            raise
        finally:
            ray.shutdown()
    write_outputs(out, study, law, resolved, ns, name)
    best = _best(study)
    if best is None:
        _say(f'{name}: no trial succeeded; see {out / TRIALS_CSV}')
        return 1
    _say(f'{name}: best objective {best.value:.4g} (trial {best.number}); gains in '
         f'{out / BEST}')
    return 0


def _drive(ray, study, dists, spec_base, ns, remaining, name, finished):
    """Ask, run on Ray and tell until ``remaining`` more trials have finished."""
    import optuna
    remote = ray.remote(num_cpus=1, max_retries=0)(run_trial)
    pending = {}
    launched = 0
    done_here = 0
    t0 = time.perf_counter()
    total = len(finished()) + remaining
    width = ns.workers
    try:
        while done_here < remaining:
            while len(pending) < width and launched < remaining:
                trial = study.ask(dists)
                spec = dict(spec_base, params=dict(trial.params))
                pending[remote.remote(spec)] = trial
                launched += 1
            ready, _ = ray.wait(list(pending), num_returns=1)
            ref = ready[0]
            trial = pending.pop(ref)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayError as exc:
                lines = [ln for ln in str(exc).splitlines() if ln.strip()]
                last = ' '.join(lines[-1].split())[:300] if lines else type(exc).__name__
                result = {'status': 'fail', 'objective': None, 'wall_s': float('nan'),
                          'reason': f'worker error: {last}'}
            for key in ('status', 'max_ankle_error_m', 'limit_time_s', 'tau_tv_per_s',
                        'max_joint_error_rad', 'wall_s', 'reason', 'blas_core'):
                trial.set_user_attr(key, result.get(key))
            for key in ('worst_delay', 'per_delay'):   # a delay-robust tune's
                if key in result:
                    trial.set_user_attr(key, result[key])
            if result['status'] == 'ok':
                study.tell(trial, result['objective'])
            else:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
            done_here += 1
            if not ns.quiet:
                k = len(finished())
                best = _best(study)
                elapsed = time.perf_counter() - t0
                eta = elapsed / done_here * (remaining - done_here)
                what = (f'objective {result["objective"]:.4g}' if result['status'] == 'ok'
                        else f'failed ({result.get("reason", "")})')
                if 'worst_delay' in result:
                    what += f' (worst at a delay of {result["worst_delay"]} step(s))'
                best_text = (f'best {best.value:.4g} (trial {best.number})' if best
                             else 'no success yet')
                _say(f'{name}: trial {k}/{total} {what}; {best_text}; ETA {_fmt_eta(eta)}')
    except KeyboardInterrupt:
        for ref, trial in pending.items():
            ray.cancel(ref, force=True)
        raise


def _best(study):
    import optuna
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    return min(done, key=lambda t: (t.value, t.number)) if done else None


# ------------------------------------------------------------------------------ outputs

def command_line(ns) -> str:
    """Return the command that reproduces this tune (for file headers)."""
    parts = ['ros2 run exo_control tune', f'--controller {ns.controller}',
             f'--scenario {ns.scenario or "rehab"}', f'--trials {ns.trials}',
             f'--seed {ns.seed}', f'--workers {ns.workers}']
    if ns.duration != 8.0:
        parts.append(f'--duration {ns.duration:g}')
    if ns.switch_at != 4.0:
        parts.append(f'--switch-at {ns.switch_at:g}')
    if ns.start:
        parts.append(f'--start {ns.start}')
    delays = parse_delays(getattr(ns, 'delays', '0'))
    if delays != DEFAULT_DELAYS:
        parts.append(f'--delays {",".join(map(str, delays))}')
    return ' '.join(parts) + ' --out DIR'


def _numerics(trials) -> str:
    """Describe the BLAS kernels the trials computed with (:mod:`exo_graph.numerics`)."""
    from exo_graph.numerics import describe, PINNED_CORE
    cores = sorted({t.user_attrs['blas_core'] for t in trials if t.user_attrs.get('blas_core')})
    if len(cores) > 1:
        return (f'BLAS: trials ran on different OpenBLAS kernels ({", ".join(cores)}): their '
                f'last digits differ (pin {PINNED_CORE} on every node of the cluster)')
    return describe().rstrip('.') if not cores or cores == [PINNED_CORE] else (
        f'BLAS: OpenBLAS {cores[0]} kernels, not the pinned {PINNED_CORE}')


def delay_columns(delays) -> List[str]:
    """Return the last columns of a delay-robust tune's trials.csv (worst delay, per delay)."""
    return ['worst_delay'] + [f'delay{d}.{k}' for d in delays for k in ('objective',) + TERMS]


def _steps(delays) -> str:
    return f'{", ".join(map(str, delays))} step(s)'


def _figures(figures: Mapping) -> str:
    """Return the objective's terms of one run in words (gains file headers)."""
    return (f'max ankle error {1000 * figures["max_ankle_error_m"]:.3f} mm, '
            f'{figures["limit_time_s"]:.3f} s at the torque limit, '
            f'torque TV {figures["tau_tv_per_s"]:.4g} N m/s per joint, largest joint '
            f'error {figures["max_joint_error_rad"]:.4g} rad')


def _delay_lines(delays, per_delay: Mapping) -> List[str]:
    """Return the header lines of a delay-robust tune: the delays, the best trial at each."""
    lines = [f'Delay-robust objective: the worst over extra command delays of {_steps(delays)} '
             '(experiment --command-delay N: the command of step k applied at step k + N, zero '
             'torque before step N). The best trial at each delay:']
    for d in delays:
        figures = per_delay.get(str(d))
        lines.append(f'  {d} step(s): objective {figures["objective"]:.6g} ({_figures(figures)}).'
                     if figures else f'  {d} step(s): no figures.')
    return lines


def write_outputs(out: Path, study, law: str, resolved: dict, ns, name: str) -> None:
    """trials.csv, best.yaml, convergence.png and tune.json from the study."""
    import optuna
    params = parameter_names(law)
    delays = resolved.get('delays', DEFAULT_DELAYS)
    robust = delays != DEFAULT_DELAYS
    trials = sorted((t for t in study.trials if 'status' in t.user_attrs),
                    key=lambda t: t.number)
    with open(out / TRIALS_CSV, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(list(CSV_COLUMNS) + params + list(EXTRA_COLUMNS)
                        + (delay_columns(delays) if robust else []))
        for t in trials:
            ok = t.state == optuna.trial.TrialState.COMPLETE
            row = [t.number, 'ok' if ok else 'fail', repr(t.value) if ok else '']
            for key in ('max_ankle_error_m', 'limit_time_s', 'tau_tv_per_s', 'wall_s'):
                value = t.user_attrs.get(key)
                row.append('' if value is None else repr(float(value)))
            row += [repr(float(t.params[p])) if p in t.params else '' for p in params]
            for key in EXTRA_COLUMNS:
                value = t.user_attrs.get(key)
                row.append('' if value is None else repr(float(value)))
            if robust:
                worst = t.user_attrs.get('worst_delay')
                row.append('' if worst is None else str(worst))
                per_delay = t.user_attrs.get('per_delay') or {}
                for d in delays:
                    figures = per_delay.get(str(d)) or {}
                    row += ['' if figures.get(k) is None else repr(float(figures[k]))
                            for k in ('objective',) + TERMS]
            writer.writerow(row)
    best = _best(study)
    summary = {'study': name, 'controller': law, 'scenario': resolved['scenario'].name,
               'command': command_line(ns), 'seed': ns.seed, 'trials': len(trials),
               'objective': 'max_ankle_error_mm + 20 mm/s * limit_time_s + '
                            '0.002 mm s/(N m) * tau_tv_per_s + 100 mm/rad * max_joint_error_rad'
                            + (f'; the worst over the command delays {_steps(delays)}'
                               if robust else ''),
               'command_delays': list(delays),
               'start_gains': str(resolved['start']),
               'numerics': _numerics(trials),
               'blas_cores': sorted({t.user_attrs['blas_core'] for t in trials
                                     if t.user_attrs.get('blas_core')}),
               'best': None}
    if best is not None:
        header = '\n'.join([
            f'Gains of {law} for the {resolved["scenario"].name} scenario, found by the gain '
            f'tuner (exo_control.tune).',
            f'Command: {command_line(ns)}',
            f'Seed {ns.seed}, {len(trials)} trials; best trial {best.number}: objective '
            f'{best.value:.6g} ('
            + (f'the worst over the command delays, at {best.user_attrs.get("worst_delay")} '
               'step(s): ' if robust else '')
            + f'{_figures(best.user_attrs)}).',
            'Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds '
            'at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * '
            f'largest joint error (rad); 8 s run with the switch at {ns.switch_at:g} s.'
            if ns.duration == 8.0 else
            f'Objective as above over a {ns.duration:g} s run.',
            *(_delay_lines(delays, best.user_attrs.get('per_delay') or {}) if robust else []),
            f'Start gains (trial 0 and every gain not searched): {resolved["start_label"]}.',
            f'Numerics: {_numerics(trials)}.',
            f'Written {datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}.',
        ])
        doc = gains_doc_with(resolved['base_doc'], law, best.params)
        write_gains_file(out / BEST, doc, header)
        summary['best'] = {'trial': best.number, 'objective': best.value,
                           'params': dict(best.params),
                           **{k: best.user_attrs.get(k) for k in
                              ('max_ankle_error_m', 'limit_time_s', 'tau_tv_per_s',
                               'max_joint_error_rad')}}
        if robust:
            summary['best']['worst_delay'] = best.user_attrs.get('worst_delay')
            summary['best']['per_delay'] = best.user_attrs.get('per_delay')
    (out / SUMMARY).write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    _plot(out / CONVERGENCE, trials, name)


def _plot(path: Path, trials, name: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import optuna
    xs = [t.number for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    ys = [t.value for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    fails = [t.number for t in trials if t.state != optuna.trial.TrialState.COMPLETE]
    fig, ax = plt.subplots(figsize=(7, 4), dpi=100)
    if xs:
        ax.semilogy(xs, ys, 'o', ms=4, color='tab:blue', label='trial objective')
        best, run = [], math.inf
        for x, y in sorted(zip(xs, ys)):
            run = min(run, y)
            best.append(run)
        ax.semilogy(sorted(xs), best, '-', color='tab:red', label='best so far')
    for x in fails:
        ax.axvline(x, color='0.85', lw=0.8, zorder=0)
    ax.set_xlabel('trial (grey lines: failed, unstable trials)')
    ax.set_ylabel('objective (mm-equivalent)')
    ax.set_title(f'tune {name}: {len(xs)} ok, {len(fails)} failed')
    ax.grid(True, which='both', alpha=0.3)
    if xs:
        ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


@quiet_when_stdout_closed
def main(args=None) -> int:
    """Entry point of ``tune``."""
    ns = _parser().parse_args(args)
    try:
        return run_tune(ns)
    except TuneError as exc:
        print(f'tune: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _say('interrupted: finished trials are in the journal; continue with --resume')
        return 130


if __name__ == '__main__':
    sys.exit(main())

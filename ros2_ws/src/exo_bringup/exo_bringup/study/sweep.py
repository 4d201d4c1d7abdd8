"""
The disturbance sweep: when the adaptive sliding term pays off.

Each law runs the ``rehab_spastic`` scenario (in-process lockstep experiments,
:class:`exo_control.experiment.Experiment`, no DDS) with its own tuned gains while one
disturbance at a time moves away from the scenario's value, every other value staying the
scenario's:

* ``breakaway``: the drives' breakaway torque, % of each drive's rated torque (the sliding
  friction kept at the device file's fraction of the breakaway; 0 % is no friction);
* ``delay``: the measure-to-actuate delay of every drive, whole 1 ms cycles;
* ``reflex_gain``: the spastic stretch reflex's gain, times the calibrated gain
  (``reflex.gain_scale`` of the wearer file).

The answer is the max ankle error (max over both feet and the D-H axes x, y, z, tune's
objective term) of each law divided by MFC's at the same disturbance: :func:`ratios`, drawn by
:func:`sweep_figure` and tabulated by :func:`render_markdown`.

:func:`plan_sweep` (the points) -> :func:`run_sweep` (parallel processes; :func:`run_point`
for one) -> a JSON-serialisable result. Runs are deterministic: the same points, gains,
duration and switch give the same numbers (only the wall times differ). No ROS imports, no
global mutable state; bad arguments raise :class:`SweepError` (a ``ValueError``) with a
one-line message.
"""

from __future__ import annotations

import concurrent.futures
import copy
from dataclasses import dataclass, field
import math
import multiprocessing
import os
from pathlib import Path
import time
from types import MappingProxyType
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import yaml

from exo_bringup.study.plan import _sha256
from exo_bringup.study.render import _f2, _g3, _mm, _row

__all__ = ['SCENARIO', 'BASELINE', 'DEFAULT_LAWS', 'SWEEPS', 'Sweep', 'SweepPoint', 'SweepError',
           'scenario_values', 'plan_sweep', 'run_point', 'gains_sha256', 'run_sweep', 'ratios',
           'sweep_figure', 'render_markdown']

PathLike = Union[str, Path]

#: The scenario the sweep starts from (its device, wearer and tuned gains).
SCENARIO = 'rehab_spastic'
#: The law every other law is divided by.
BASELINE = 'mfc'
DEFAULT_LAWS = ('mfc', 'mfanftsmc', 'tde2')
DEFAULT_DURATION, DEFAULT_SWITCH_AT = 8.0, 4.0
#: Multiprocessing start method of :func:`run_sweep`'s worker processes (a fresh interpreter
#: per worker: no PyBullet state copied from the parent).
START_METHOD = 'spawn'
#: Sim seconds between two checks of the plant's state for non-finite values.
CHECK_EVERY_S = 0.1


class SweepError(ValueError):
    """A bad argument of the sweep (one-line message)."""


@dataclass(frozen=True)
class Sweep:
    """
    One disturbance swept.

    Attributes
    ----------
    name : str
        ``breakaway``, ``delay`` or ``reflex_gain``.
    label : str
        What is varied (axis label, table heading).
    unit : str
        Unit of the values.
    values : tuple of float
        The values run, ascending.

    """

    name: str
    label: str
    unit: str
    values: Tuple[float, ...]


#: The three sweeps, name -> :class:`Sweep` (read-only). Each includes the scenario's own
#: value (breakaway 18 %, delay 3 cycles, reflex gain 1x).
SWEEPS: Mapping[str, Sweep] = MappingProxyType({
    'breakaway': Sweep('breakaway', 'breakaway torque (sliding = 0.5 x breakaway)',
                       '% of rated torque', (0, 5, 10, 15, 18, 20, 25)),
    'delay': Sweep('delay', 'measure-to-actuate delay', 'cycles of 1 ms', (1, 2, 3, 4)),
    'reflex_gain': Sweep('reflex_gain', 'stretch reflex gain', 'x calibrated gain',
                         (0.0, 0.5, 1.0, 1.5, 2.0)),
})


@dataclass(frozen=True)
class SweepPoint:
    """
    One run of the sweep: a law at one value of one disturbance.

    Attributes
    ----------
    sweep : str
        Name of the sweep (a key of :data:`SWEEPS`).
    value : float
        The disturbance's value, in the sweep's unit.
    law : str
        The controller.
    nominal : bool
        Whether ``value`` is the scenario's own value (the run is the scenario's).
    device, wearer : dict
        The device and wearer mappings the run uses (the YAML files' structure,
        :func:`exo_sim.device.load_device_config`, :func:`exo_sim.wearer.load_wearer_config`).

    """

    sweep: str
    value: float
    law: str
    nominal: bool
    device: Dict[str, Any] = field(repr=False, compare=False)
    wearer: Dict[str, Any] = field(repr=False, compare=False)

    @property
    def label(self) -> str:
        """``<sweep>=<value>_<law>``."""
        return f'{self.sweep}={self.value:g}_{self.law}'


# ----------------------------------------------------------------------------------------------
# plan
# ----------------------------------------------------------------------------------------------

def _scenario():
    from exo_description.scenario import load_scenario
    scenario = load_scenario(SCENARIO)
    if scenario.device_path is None or scenario.wearer_path is None:
        raise SweepError(f'scenario {SCENARIO}: needs a device and a wearer file')
    return scenario


def _read_yaml(path: Path) -> Dict[str, Any]:
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    if not isinstance(data, dict):
        raise SweepError(f'{path}: expected a mapping at the top level')
    return data


def _base_documents() -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Return the scenario's device and wearer files, parsed (fresh copies)."""
    scenario = _scenario()
    device = _read_yaml(scenario.device_path)
    # one dict per drive: the file's YAML anchors share the hip and ankle entries
    device['drives'] = {j: dict(d) for j, d in device['drives'].items()}
    return device, _read_yaml(scenario.wearer_path)


def scenario_values(device: Optional[Mapping] = None,
                    wearer: Optional[Mapping] = None) -> Dict[str, Optional[float]]:
    """
    Return the scenario's own value of each disturbance, in the sweeps' units.

    Parameters
    ----------
    device, wearer : mapping, optional
        Parsed device and wearer files (default: the scenario's).

    Returns
    -------
    dict
        Sweep name -> value; ``None`` where the drives disagree (breakaway fraction, delay).

    """
    if device is None or wearer is None:
        base_device, base_wearer = _base_documents()
        device = base_device if device is None else device
        wearer = base_wearer if wearer is None else wearer
    drives = list(device['drives'].values())
    pct = {round(100.0 * d['breakaway'] / d['rated_torque'], 6) for d in drives}
    delay = {int(d['delay_cycles']) for d in drives}
    return {'breakaway': pct.pop() if len(pct) == 1 else None,
            'delay': delay.pop() if len(delay) == 1 else None,
            'reflex_gain': float((wearer.get('reflex') or {}).get('gain_scale', 1.0))}


def _check_laws(laws) -> Tuple[str, ...]:
    from exo_control.laws import controller_names
    if isinstance(laws, str) or not isinstance(laws, Sequence) or not laws:
        raise SweepError(f'laws: expected a non-empty sequence of law names, got {laws!r}')
    known = controller_names()
    for law in laws:
        if law not in known:
            raise SweepError(f'laws: unknown law {law!r} (known: {", ".join(known)})')
    dup = [law for law in laws if list(laws).count(law) > 1]
    if dup:
        raise SweepError(f'laws: {dup[0]!r} given twice')
    return tuple(laws)


def _check_value(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise SweepError(f'sweeps: {name}: expected finite numbers, got {value!r}')
    if name == 'breakaway' and not 0 <= value <= 100:
        raise SweepError(f'sweeps: breakaway: {value!r} % is outside 0-100 % of the rated '
                         'torque')
    if name == 'delay' and (value < 0 or value != int(value)):
        raise SweepError(f'sweeps: delay: expected whole cycles >= 0, got {value!r}')
    if name == 'reflex_gain' and value < 0:
        raise SweepError(f'sweeps: reflex_gain: expected a scale >= 0, got {value!r}')
    return int(value) if name == 'delay' else value


def _check_sweeps(sweeps) -> Tuple[Sweep, ...]:
    if not isinstance(sweeps, Mapping) or not sweeps:
        raise SweepError('sweeps: expected a non-empty mapping name -> Sweep or values (names: '
                         f'{", ".join(SWEEPS)})')
    out = []
    for name, entry in sweeps.items():
        if name not in SWEEPS:
            raise SweepError(f'sweeps: unknown sweep {name!r} (known: {", ".join(SWEEPS)})')
        if isinstance(entry, Sweep):
            if entry.name != name:
                raise SweepError(f'sweeps: {name}: the Sweep is named {entry.name!r}')
            values = entry.values
        else:
            values = entry
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
            raise SweepError(f'sweeps: {name}: expected a non-empty sequence of values, got '
                             f'{values!r}')
        checked = tuple(_check_value(name, v) for v in values)
        if len(set(checked)) != len(checked):
            raise SweepError(f'sweeps: {name}: a value is given twice in {list(values)!r}')
        base = SWEEPS[name]
        out.append(Sweep(name, base.label, base.unit, checked))
    return tuple(out)


def _apply(name: str, value, device: Dict[str, Any], wearer: Dict[str, Any]) -> None:
    """Set the disturbance ``name`` to ``value`` in the (copied) device and wearer mappings."""
    if name == 'breakaway':
        for drive in device['drives'].values():
            ratio = drive['sliding'] / drive['breakaway'] if drive['breakaway'] > 0 else 0.0
            # percent x rated / 100: the file's values exactly at its own percentage
            drive['breakaway'] = value * drive['rated_torque'] / 100.0
            drive['sliding'] = drive['breakaway'] * ratio
    elif name == 'delay':
        for drive in device['drives'].values():
            drive['delay_cycles'] = int(value)
    else:
        wearer.setdefault('reflex', {})['gain_scale'] = float(value)


def plan_sweep(*, laws: Sequence[str] = DEFAULT_LAWS,
               sweeps: Mapping[str, Union[Sweep, Sequence[float]]] = SWEEPS
               ) -> List[SweepPoint]:
    """
    Return the sweep's points: every sweep, value and law, in that order.

    Parameters
    ----------
    laws : sequence of str
        Controllers (registered names; the baseline ``mfc`` is needed for the ratios).
    sweeps : mapping
        Sweep name (a key of :data:`SWEEPS`) -> a :class:`Sweep` or the values to run.

    Returns
    -------
    list of SweepPoint
        Each with its own copies of the scenario's device and wearer mappings (read with
        ``yaml.safe_load``), the swept value set, every other value the scenario's.

    Raises
    ------
    SweepError
        An unknown law or sweep, an empty or repeated value list, a value out of range.

    """
    laws = _check_laws(laws)
    checked = _check_sweeps(sweeps)
    device0, wearer0 = _base_documents()
    nominal = scenario_values(device0, wearer0)
    points = []
    for sweep in checked:
        for value in sweep.values:
            for law in laws:
                device, wearer = copy.deepcopy(device0), copy.deepcopy(wearer0)
                _apply(sweep.name, value, device, wearer)
                ref = nominal[sweep.name]
                points.append(SweepPoint(sweep.name, value, law,
                                         ref is not None and abs(value - ref) < 1e-9,
                                         device, wearer))
    return points


# ----------------------------------------------------------------------------------------------
# run
# ----------------------------------------------------------------------------------------------

class _NonFinite(Exception):
    pass


def _check_run_args(duration, switch_at) -> None:
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not (
            math.isfinite(duration) and duration > 0):
        raise SweepError(f'duration: expected a positive number of seconds, got {duration!r}')
    if switch_at is not None and (isinstance(switch_at, bool)
                                  or not isinstance(switch_at, (int, float))
                                  or not (math.isfinite(switch_at) and switch_at >= 0)):
        raise SweepError(f'switch_at: expected None or seconds >= 0, got {switch_at!r}')


def _gains_paths(laws: Sequence[str], gains: Optional[Mapping[str, PathLike]]
                 ) -> Dict[str, Path]:
    """Law -> gains file (``gains`` None: the scenario's tuned gains)."""
    if gains is None:
        from exo_description.scenario import ScenarioError
        scenario = _scenario()
        try:
            return {law: scenario.gains_path(law) for law in laws}
        except ScenarioError as exc:
            raise SweepError(str(exc)) from None
    if not isinstance(gains, Mapping):
        raise SweepError(f'gains: expected None or a mapping law -> gains file, got '
                         f'{type(gains).__name__}')
    out = {}
    for law in laws:
        if law not in gains:
            raise SweepError(f'gains: no gains file for law {law!r}')
        path = Path(gains[law])
        if not path.is_file():
            raise SweepError(f'gains: {law}: {path} does not exist')
        out[law] = path
    return out


def _check_point(point) -> None:
    if not isinstance(point, SweepPoint):
        raise SweepError(f'point: expected a SweepPoint (plan_sweep), got '
                         f'{type(point).__name__}')


def _finite(value) -> bool:
    return value is not None and math.isfinite(value)


def _mean(values: Sequence[float]) -> Optional[float]:
    return float(sum(values) / len(values)) if values else None


def _summarise(metrics: Mapping) -> Dict[str, Any]:
    """run_point's numbers from an experiment's metrics."""
    feet = {side: [float(v) for v in foot['max_abs_m']]
            for side, foot in metrics['feet'].items()}
    joints = metrics['joints'].values()
    tde = [j['tde_error'] for j in joints if j.get('tde_error') is not None]
    return {
        'max_ankle_error_m': max(max(axes) for axes in feet.values()),
        'feet_max_abs_m': feet,
        'limit_slow_s': float(sum(j.get('time_at_limit_before_switch_s', 0.0)
                                  for j in joints)),
        'limit_s': float(sum(j.get('time_at_limit_s', 0.0) for j in joints)),
        'tde_error_rms_Nm': _mean([t['rms_Nm'] for t in tde]),
        'tde_error_max_Nm': _mean([t['max_Nm'] for t in tde]),
    }


#: A point's numbers before (or without) a finished run.
_FAILED: Mapping[str, Any] = MappingProxyType({
    'status': 'fail', 'reason': '', 'max_ankle_error_m': None, 'feet_max_abs_m': None,
    'limit_slow_s': None, 'limit_s': None, 'tde_error_rms_Nm': None, 'tde_error_max_Nm': None})


def _execute(point: SweepPoint, gains_path: Path, duration: float,
             switch_at: Optional[float]) -> Dict[str, Any]:
    """Run one point (no argument checks): its numbers or status fail with the reason."""
    import numpy as np
    from exo_control.experiment import compute_metrics, Experiment
    t0 = time.perf_counter()
    out: Dict[str, Any] = dict(_FAILED)
    try:
        exp = Experiment(controller=point.law, scenario=SCENARIO, duration=duration,
                         switch_at=switch_at, gains_path=gains_path,
                         device_config=point.device, wearer_config=point.wearer,
                         wearer_seed=0)
        every = max(1, int(round(CHECK_EVERY_S / exp.dt)))

        def check(k, _wall):
            if not np.all(np.isfinite(exp.plant.state().q)):
                raise _NonFinite(f'non-finite state at t = {k * exp.dt:.3f} s')

        with exp:
            records = exp.run(progress=check, progress_every=every)
            metrics = compute_metrics(exp, records)
        if not all(np.all(np.isfinite(r)) for r in records.values()):
            raise _NonFinite('non-finite controller records')
        summary = _summarise(metrics)
        if not all(math.isfinite(v) for axes in summary['feet_max_abs_m'].values()
                   for v in axes):  # max() would pass a NaN over or not, by its position
            raise _NonFinite('non-finite ankle error')
        bad = [k for k, v in summary.items() if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            raise _NonFinite(f'non-finite {bad[0]}')
        out.update(summary, status='ok')
    except _NonFinite as exc:
        out['reason'] = str(exc)
    except Exception as exc:  # noqa: B902 - any failure of one run is that point's result
        out['reason'] = ' '.join(f'{type(exc).__name__}: {exc}'.split())
    out['wall_s'] = time.perf_counter() - t0
    return out


def run_point(point: SweepPoint, *, gains: Optional[Mapping[str, PathLike]] = None,
              duration: float = DEFAULT_DURATION,
              switch_at: Optional[float] = DEFAULT_SWITCH_AT) -> Dict[str, Any]:
    """
    Run one point as an in-process experiment.

    Parameters
    ----------
    point : SweepPoint
        From :func:`plan_sweep`.
    gains : mapping, optional
        Law -> gains file; default the scenario's tuned gains of each law.
    duration : float
        Sim seconds (> 0).
    switch_at : float or None
        Slow-to-fast switch time, s (>= 0; None: no switch).

    Returns
    -------
    dict
        ``status`` (``ok`` or ``fail``), ``reason`` (why it failed: the experiment raised or
        went non-finite; ``''`` when ok), ``max_ankle_error_m`` (max over both feet and the
        D-H axes x, y, z, m), ``feet_max_abs_m`` (side -> [x, y, z], m), ``limit_slow_s`` and
        ``limit_s`` (time at the torque limit before the switch and over the run, summed over
        the joints, s), ``tde_error_rms_Nm`` and ``tde_error_max_Nm`` (the joints' mean of
        the lumped-term estimate's error), ``wall_s``. The numbers are None when it failed.

    Raises
    ------
    SweepError
        A bad argument (not a point, no gains file for its law, a bad duration or switch).

    """
    _check_point(point)
    _check_run_args(duration, switch_at)
    path = _gains_paths((point.law,), gains)[point.law]
    return _execute(point, path, float(duration), switch_at)


def _entry(point: SweepPoint, numbers: Mapping[str, Any]) -> Dict[str, Any]:
    return {'sweep': point.sweep, 'value': point.value, 'law': point.law,
            'nominal': point.nominal, **numbers}


def gains_sha256(laws: Sequence[str], gains: Optional[Mapping[str, PathLike]] = None
                 ) -> Dict[str, str]:
    """
    Return law -> SHA-256 of its gains file, as :func:`run_sweep`'s ``meta`` records it.

    Parameters
    ----------
    laws : sequence of str
        The laws.
    gains : mapping, optional
        As :func:`run_sweep` (default: the scenario's tuned gains).

    """
    return {law: _sha256(path) for law, path in _gains_paths(tuple(laws), gains).items()}


def run_sweep(points: Sequence[SweepPoint], *, gains: Optional[Mapping[str, PathLike]] = None,
              workers: int = 2, duration: float = DEFAULT_DURATION,
              switch_at: Optional[float] = DEFAULT_SWITCH_AT,
              progress: Optional[Callable[[int, int, Dict[str, Any]], None]] = None,
              start_method: str = START_METHOD) -> Dict[str, Any]:
    """
    Run the points, ``workers`` at a time, each an in-process experiment in a worker process.

    Parameters
    ----------
    points : sequence of SweepPoint
        From :func:`plan_sweep` (non-empty).
    gains : mapping, optional
        Law -> gains file; default the scenario's tuned gains of each law.
    workers : int
        Worker processes (>= 1; 1 runs the points in this process, one after the other).
    duration, switch_at : float
        As :func:`run_point`.
    progress : callable, optional
        ``progress(done, total, entry)`` after each point, in the order they finish;
        ``entry`` is the point's item of the result's ``points``.
    start_method : str
        Multiprocessing start method of the workers (``spawn``, ``forkserver`` or ``fork``).

    Returns
    -------
    dict
        JSON-serialisable ``{"meta": {...}, "points": [...]}``: ``meta`` holds the scenario,
        laws, sweeps (name, label, unit, values), the scenario's own values, the gains files
        and their SHA-256, duration, switch, workers, start method and total wall time;
        ``points`` (plan order) each ``sweep``, ``value``, ``law``, ``nominal`` and
        :func:`run_point`'s keys.

    Raises
    ------
    SweepError
        A bad argument.

    """
    if isinstance(points, (str, bytes)) or not isinstance(points, Sequence) or not points:
        raise SweepError('points: expected a non-empty sequence of SweepPoint (plan_sweep)')
    for p in points:
        _check_point(p)
    _check_run_args(duration, switch_at)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepError(f'workers: expected an integer >= 1, got {workers!r}')
    if progress is not None and not callable(progress):
        raise SweepError(f'progress: expected a callable or None, got {progress!r}')
    if start_method not in multiprocessing.get_all_start_methods():
        raise SweepError(f'start_method: {start_method!r} is not available here (known: '
                         f'{", ".join(multiprocessing.get_all_start_methods())})')
    laws = tuple(dict.fromkeys(p.law for p in points))
    paths = _gains_paths(laws, gains)
    duration = float(duration)
    results: List[Optional[Dict[str, Any]]] = [None] * len(points)
    total = len(points)
    workers = min(workers, total)
    t0 = time.perf_counter()

    def finished(i: int, numbers: Mapping[str, Any]) -> None:
        results[i] = _entry(points[i], numbers)
        if progress is not None:
            progress(sum(r is not None for r in results), total, results[i])

    if workers == 1:
        for i, p in enumerate(points):
            finished(i, _execute(p, paths[p.law], duration, switch_at))
    else:
        context = multiprocessing.get_context(start_method)
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers,
                                                    mp_context=context) as pool:
            try:
                futures = {pool.submit(_execute, p, paths[p.law], duration, switch_at): i
                           for i, p in enumerate(points)}
                for fut in concurrent.futures.as_completed(futures):
                    try:
                        numbers = fut.result()
                    except Exception as exc:  # noqa: B902 - e.g. a worker process died
                        numbers = dict(_FAILED, reason=' '.join(
                            f'worker: {type(exc).__name__}: {exc}'.split()), wall_s=None)
                    finished(futures[fut], numbers)
            except BaseException:
                pool.shutdown(wait=True, cancel_futures=True)
                raise
    from exo_graph.numerics import blas_core
    scenario = _scenario()
    used = [s for s in SWEEPS if any(p.sweep == s for p in points)]
    meta = {
        'scenario': SCENARIO, 'description': scenario.description, 'baseline': BASELINE,
        'laws': list(laws),
        'sweeps': [{'name': s, 'label': SWEEPS[s].label, 'unit': SWEEPS[s].unit,
                    'values': list(dict.fromkeys(p.value for p in points if p.sweep == s))}
                   for s in used],
        'scenario_values': scenario_values(),
        'gains': {law: os.fspath(path) for law, path in paths.items()},
        'gains_sha256': {law: _sha256(path) for law, path in paths.items()},
        'duration_s': duration, 'switch_at_s': switch_at, 'wearer_seed': 0,
        'workers': workers, 'start_method': start_method if workers > 1 else 'in-process',
        'blas_core': blas_core(), 'wall_s': time.perf_counter() - t0,
    }
    return {'meta': meta, 'points': results}


# ----------------------------------------------------------------------------------------------
# ratios, figure, Markdown
# ----------------------------------------------------------------------------------------------

def _check_result(result) -> None:
    if not (isinstance(result, Mapping) and isinstance(result.get('meta'), Mapping)
            and isinstance(result.get('points'), Sequence)):
        raise SweepError('result: expected run_sweep\'s {"meta": ..., "points": [...]}')


def _index(result: Mapping) -> Dict[Tuple[str, Any, str], Mapping]:
    return {(p['sweep'], p['value'], p['law']): p for p in result['points']}


def _error(entry: Optional[Mapping]) -> Optional[float]:
    if entry is None or entry.get('status') != 'ok':
        return None
    value = entry.get('max_ankle_error_m')
    return float(value) if _finite(value) else None


def _ratio(num: Optional[float], den: Optional[float]) -> Optional[float]:
    if num is None or den is None or den <= 0:
        return None
    return num / den


def _others(result: Mapping) -> List[str]:
    return [law for law in result['meta']['laws'] if law != BASELINE]


def ratios(result: Mapping) -> Dict[str, Dict[Any, Dict[str, Optional[float]]]]:
    """
    Max ankle error of every law divided by MFC's, per sweep and value.

    Parameters
    ----------
    result : mapping
        :func:`run_sweep`'s result (or its JSON, read back).

    Returns
    -------
    dict
        ``{sweep: {value: {"mfanftsmc/mfc": r, "tde2/mfc": r, ...}}}`` (one key per law
        other than MFC, in the result's law order); ``r`` is None when either run failed.

    Raises
    ------
    SweepError
        Not a sweep result, or no MFC among its laws.

    """
    _check_result(result)
    if BASELINE not in result['meta']['laws']:
        raise SweepError(f'result: no {BASELINE} runs, the baseline of the ratios')
    index = _index(result)
    out: Dict[str, Dict[Any, Dict[str, Optional[float]]]] = {}
    for sweep in result['meta']['sweeps']:
        rows = out.setdefault(sweep['name'], {})
        for value in sweep['values']:
            den = _error(index.get((sweep['name'], value, BASELINE)))
            rows[value] = {f'{law}/{BASELINE}': _ratio(
                _error(index.get((sweep['name'], value, law))), den)
                for law in _others(result)}
    return out


def _law_name(law: str) -> str:
    return law.upper()


def sweep_figure(result: Mapping, path: PathLike) -> None:
    """
    Draw the ratios against the disturbance size: one PNG, one panel per sweep.

    Each panel: a line per law other than MFC (its max ankle error / MFC's), a horizontal
    line at 1.0 (below: better than MFC), the scenario's own value marked (dotted vertical
    line, open markers); log y when the panel's ratios span more than 10x. A failed run leaves
    a gap.

    Parameters
    ----------
    result : mapping
        :func:`run_sweep`'s result.
    path : str or pathlib.Path
        The PNG to write.

    """
    import numpy as np
    from exo_bringup.figures import _colour, _new_figure, _save
    rat = ratios(result)
    meta = result['meta']
    sweeps = meta['sweeps']
    others = _others(result)
    nominal = meta.get('scenario_values', {})
    fig = _new_figure(5.2 * len(sweeps), 4.6, left=0.8, top=0.75, bottom=0.65, wspace=0.28)
    axes = fig.subplots(1, len(sweeps), squeeze=False)[0]
    for ax, sweep in zip(axes, sweeps):
        xs = np.array([float(v) for v in sweep['values']])
        ref = nominal.get(sweep['name'])
        shown = []
        for i, law in enumerate(others):
            key = f'{law}/{BASELINE}'
            ys = np.array([np.nan if rat[sweep['name']][v][key] is None
                           else rat[sweep['name']][v][key] for v in sweep['values']])
            shown += [y for y in ys if np.isfinite(y) and y > 0]
            ax.plot(xs, ys, color=_colour(i), marker='o', linewidth=1.5,
                    label=f'{_law_name(law)} / MFC')
            if ref is not None:
                at = np.isclose(xs, ref)
                ax.plot(xs[at], ys[at], linestyle='none', marker='o', markersize=12,
                        markerfacecolor='none', markeredgecolor=_colour(i))
        ax.axhline(1.0, color='0.2', linewidth=1.0, linestyle='--', label='= MFC')
        if ref is not None:
            ax.axvline(ref, color='0.5', linestyle=':', linewidth=1.2,
                       label=f'{meta["scenario"]} ({ref:g})')
        if shown and max(shown) / min(shown) > 10:
            ax.set_yscale('log')
        if not shown:
            ax.text(0.5, 0.5, 'no successful MFC pair', transform=ax.transAxes,
                    ha='center', va='center')
        ax.set_xticks(xs)
        ax.set_xticklabels([f'{v:g}' for v in xs])
        ax.set_xlabel(f'{sweep["label"]}, {sweep["unit"]}', fontsize=9)
        ax.set_title(sweep['label'].split(' (')[0], fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc='best')
    axes[0].set_ylabel("max ankle error / MFC's")
    fig.suptitle(f'{meta["scenario"]}, tuned gains per law: max ankle error (both feet, x, y, '
                 f'z) relative to MFC; {meta["duration_s"]:g} s runs, switch at '
                 f'{meta["switch_at_s"]} s; open circles: the scenario\'s own value',
                 fontsize=10)
    _save(fig, path)


def _where(values: Sequence[Any], unit: str) -> str:
    return ', '.join(f'{v:g}' for v in values) + f' {unit}'


def render_markdown(result: Mapping, *, level: int = 3,
                    figure: Optional[Tuple[str, str]] = None) -> str:
    """
    Render the sweep as a Markdown section (no markers): one table per sweep.

    Columns: the value, each law's max ankle error (mm), each law's ratio to MFC, each law's
    mean TDE error rms (N m, the joints' mean). A failed run shows ``fail`` with a footnote
    giving its reason; the ratios it enters show ``–``.

    Parameters
    ----------
    result : mapping
        :func:`run_sweep`'s result.
    level : int
        Heading level of the section (1-5; its sweeps get one more).
    figure : (str, str), optional
        ``(path, caption)`` of :func:`sweep_figure`'s PNG, linked at the end.

    """
    _check_result(result)
    if isinstance(level, bool) or not isinstance(level, int) or not 1 <= level <= 5:
        raise SweepError(f'level: expected a heading level 1-5, got {level!r}')
    meta = result['meta']
    laws = list(meta['laws'])
    others = _others(result)
    have_base = BASELINE in laws
    rat = ratios(result) if have_base else {}
    index = _index(result)
    nominal = meta.get('scenario_values', {})
    h = '#' * level
    gains = ', '.join(f'`{law}`: `{Path(p).parent.name}/{Path(p).name}`'
                      for law, p in meta['gains'].items())
    out = [f'{h} Disturbance sweep: when does the adaptive sliding term pay off?', '',
           f'Scenario `{meta["scenario"]}` ({meta["description"]}), each law with its own '
           f"gains ({gains}); one disturbance at a time, every other value the scenario's. "
           f'In-process lockstep experiments, {meta["duration_s"]:g} s, switch at '
           f'{meta["switch_at_s"]} s, wearer seed {meta.get("wearer_seed", 0)}. Max ankle error '
           '= max over both feet and the D-H axes x, y, z of |FK(q) - FK(q_d)|; ratio = the '
           "law's / MFC's at the same value (below 1: better than MFC); TDE error = the "
           "lumped-term estimate's error, rms over the run, mean over the 10 joints. "
           "*(scenario)* marks the scenario's own value.", '']
    notes: List[str] = []
    for sweep in meta['sweeps']:
        name, unit = sweep['name'], sweep['unit']
        out += [f'{h}# {sweep["label"][:1].upper()}{sweep["label"][1:]}', '']
        head = [f'{sweep["name"].replace("_", " ")} ({unit})']
        head += [f'{_law_name(law)} max ankle error (mm)' for law in laws]
        head += [f'{_law_name(law)}/MFC' for law in others] if have_base else []
        head += [f'TDE error rms (N m), {_law_name(law)}' for law in laws]
        out += [_row(head), '|' + '---|' * len(head)]
        for value in sweep['values']:
            ref = nominal.get(name)
            cells = [f'{value:g}' + (' *(scenario)*' if ref is not None
                                     and abs(value - ref) < 1e-9 else '')]
            tde = []
            for law in laws:
                entry = index.get((name, value, law))
                if entry is None:
                    cells.append('–')
                    tde.append('–')
                elif entry.get('status') != 'ok':
                    notes.append(f'{_law_name(law)} at {name.replace("_", " ")} {value:g} '
                                 f'{unit}: {entry.get("reason") or "no reason given"}')
                    cells.append(f'fail[^sweep-{len(notes)}]')
                    tde.append('–')
                else:
                    cells.append(_mm(_error(entry)))
                    tde.append(_g3(entry.get('tde_error_rms_Nm')))
            if have_base:
                cells += [_f2(rat[name][value][f'{law}/{BASELINE}']) for law in others]
            out.append(_row(cells + tde))
        out.append('')
        if have_base:
            for law in others:
                r = {v: rat[name][v][f'{law}/{BASELINE}'] for v in sweep['values']}
                known = {v: x for v, x in r.items() if x is not None}
                if not known:
                    continue
                better = [v for v, x in known.items() if round(x, 2) < 1.0]
                lo, hi = min(known.values()), max(known.values())
                out.append(f'- {_law_name(law)}/MFC: {lo:.2f} to {hi:.2f}; below 1.00 at '
                           + (_where(better, unit) if better else 'no value') + '.')
            out.append('')
    if notes:
        out += [f'[^sweep-{i}]: {" ".join(text.split())}' for i, text in enumerate(notes, 1)]
        out.append('')
    if figure is not None:
        fig_path, caption = figure
        out += [f'![disturbance sweep]({fig_path})', '', f'*{caption}*', '']
    return '\n'.join(out).rstrip('\n') + '\n'

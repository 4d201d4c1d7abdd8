"""
The comparison study: every scenario, gain set and law on the lockstep graph, run on Ray.

``study [--out DIR] [--scenarios rehab,paper] [--gain-sets tuned,table3]
[--controllers mfc,nftsmc,mfanftsmc,tde2] [--robustness] [--noise-seeds 5] [--workers 1]
[--address ADDR] [--domain-base D] [--duration 8] [--switch-at 4 | --intention-at T] [--quick]
[--resume] [--sweep] [--sweep-workers 2] [--docs DIR] [--readme FILE]``

``--sweep`` adds the disturbance sweep (:mod:`exo_bringup.study.sweep`): in-process lockstep
experiments of ``rehab_spastic`` with each law's tuned gains, one disturbance at a time, written
to ``DIR/sweep/`` and appended to the results.
"""

from __future__ import annotations

import argparse
from datetime import datetime, timezone
import math
import os
from pathlib import Path
import shutil
import sys
from typing import Optional

from exo_bringup.study import sweep as disturbance
from exo_bringup.study.plan import (_check_gains, _sha256, _split_finished, assign_domains,
                                    DEFAULT_CONTROLLERS, default_domain_base,
                                    DEFAULT_GAIN_SETS, DEFAULT_NOISE_SEEDS, DEFAULT_SCENARIOS,
                                    DOMAIN_MAX, DOMAIN_MIN, parse_controllers, parse_gain_sets,
                                    parse_scenarios, plan_runs, StudyError)
from exo_bringup.study.render import (_command_text, _drop_legacy_figures, _figure_sets,
                                      _marker_positions, _runs_date, figure_groups,
                                      MARKER_BEGIN, MARKER_END, render_results,
                                      replace_section, RESULTS_FILE)
from exo_bringup.study.run import _report, _run_on_ray, _RunFailed, _say, PROG
from exo_graph.runtime import quiet_when_stdout_closed

__all__ = ['main']

QUICK_DURATION, QUICK_INTENTION = 1.0, 0.5


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message):
        raise StudyError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description=__doc__.strip().splitlines()[0])
    p.add_argument('--out', default=None, metavar='DIR',
                   help='output folder (default runs/study_<UTC time>)')
    p.add_argument('--scenarios', default=','.join(DEFAULT_SCENARIOS),
                   help='comma-separated scenarios (default %(default)s); the first one gets '
                        'the robustness runs')
    p.add_argument('--gain-sets', default=','.join(DEFAULT_GAIN_SETS),
                   help='comma-separated gain sets: tuned, table3 (default %(default)s)')
    p.add_argument('--controllers', default=','.join(DEFAULT_CONTROLLERS),
                   help='comma-separated controllers (default %(default)s)')
    p.add_argument('--robustness', action='store_true',
                   help='also run every law of the first scenario (tuned gains if planned) '
                        "with the wearer's mass -30 %% / +30 %% and with sensor noise")
    p.add_argument('--noise-seeds', type=int, default=DEFAULT_NOISE_SEEDS, metavar='N',
                   help='noise seeds 1..N of the robustness runs (default %(default)s)')
    p.add_argument('--workers', type=int, default=1, metavar='W',
                   help='graph runs at once (default 1: each lockstep graph is several '
                        'processes)')
    p.add_argument('--address', default=None, metavar='ADDR',
                   help='join this Ray cluster (default: RAY_ADDRESS, else a local instance)')
    p.add_argument('--domain-base', type=int, default=None, metavar='D',
                   help=f'ROS_DOMAIN_ID of the first run, run k gets D + k wrapped into '
                        f'{DOMAIN_MIN}..{DOMAIN_MAX} (default: $ROS_DOMAIN_ID + 1)')
    p.add_argument('--duration', type=float, default=None,
                   help='sim seconds per run (default 8; 1 with --quick)')
    p.add_argument('--switch-at', type=float, default=None,
                   help="sim time of the slow-to-fast switch, scheduled exactly (the launch's "
                        'switch_at; the Ts the tuner tunes at; default 4; 0.5 with --quick)')
    p.add_argument('--intention-at', type=float, default=None,
                   help='instead of --switch-at: publish a real "fast" message on '
                        '/gait/intention at this sim time (the gait then schedules the switch '
                        'at its next chunk)')
    p.add_argument('--quick', action='store_true',
                   help=f'a smoke run: {QUICK_DURATION:g} s runs, switch at '
                        f'{QUICK_INTENTION:g} s (an explicit --duration/--switch-at wins)')
    p.add_argument('--resume', action='store_true',
                   help='keep the finished runs of an existing DIR, run only the others')
    p.add_argument('--sweep', action='store_true',
                   help='also run the disturbance sweep (rehab_spastic; breakaway, delay, '
                        'reflex gain; MFC, MFANFTSMC, TDE2 with their tuned gains; in-process '
                        'experiments of --duration s switching at --switch-at; with --quick '
                        "only each sweep's ends and the scenario's value)")
    p.add_argument('--sweep-workers', type=int, default=2, metavar='W',
                   help='processes of the sweep (default %(default)s)')
    p.add_argument('--docs', default=None, metavar='DIR',
                   help='also write DIR/results.md with the figures in DIR/figures/')
    p.add_argument('--readme', default=None, metavar='FILE',
                   help=f'replace the part of FILE between {MARKER_BEGIN} and {MARKER_END} '
                        f'(figures copied to docs/figures/ next to FILE)')
    return p


def _number(value: Optional[float], default: float, name: str) -> float:
    value = default if value is None else value
    if not math.isfinite(value):
        raise StudyError(f'--{name} {value}: expected a finite number')
    return float(value)


def _check_args(ns) -> None:
    from exo_graph import dds
    error = dds.profile_error()
    if error:  # every run's graph and observer would refuse it
        raise StudyError(error)
    ns.duration = _number(ns.duration, QUICK_DURATION if ns.quick else 8.0, 'duration')
    if ns.duration <= 0:
        raise StudyError(f'--duration {ns.duration:g}: expected > 0 s')
    if ns.intention_at is not None and ns.switch_at is not None:
        raise StudyError('--switch-at and --intention-at: give one of them')
    if ns.intention_at is not None:
        ns.intention_at = _number(ns.intention_at, 0.0, 'intention-at')
        if not 0 <= ns.intention_at < ns.duration:
            raise StudyError(f'--intention-at {ns.intention_at:g}: expected 0 <= t < '
                             f'--duration ({ns.duration:g} s)')
    else:
        ns.switch_at = _number(ns.switch_at, QUICK_INTENTION if ns.quick else 4.0,
                               'switch-at')
        if not 0 <= ns.switch_at < ns.duration:
            raise StudyError(f'--switch-at {ns.switch_at:g}: expected 0 <= t < --duration '
                             f'({ns.duration:g} s)')
    ns.controllers = parse_controllers(ns.controllers)
    ns.scenarios = parse_scenarios(ns.scenarios)
    ns.gain_sets = parse_gain_sets(ns.gain_sets)
    if ns.noise_seeds < 1:
        raise StudyError(f'--noise-seeds {ns.noise_seeds}: expected >= 1')
    if ns.workers < 1:
        raise StudyError(f'--workers {ns.workers}: expected >= 1')
    if ns.sweep_workers < 1:
        raise StudyError(f'--sweep-workers {ns.sweep_workers}: expected >= 1')
    if ns.domain_base is None:
        ns.domain_base = default_domain_base()
    elif not DOMAIN_MIN <= ns.domain_base <= DOMAIN_MAX:
        raise StudyError(f'--domain-base {ns.domain_base}: expected {DOMAIN_MIN}..{DOMAIN_MAX}')
    ns.address = ns.address or os.environ.get('RAY_ADDRESS') or None
    if ns.address:  # fail fast, before any output
        from exo_control.tune import TuneError, check_address
        try:
            check_address(ns.address)
        except TuneError as exc:
            raise StudyError(str(exc)) from None
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    ns.out = Path(os.path.abspath(ns.out or os.path.join('runs', f'study_{stamp}')))
    if ns.out.exists() and not ns.out.is_dir():
        raise StudyError(f'--out {ns.out}: exists and is not a folder')
    if ns.out.is_dir() and any(ns.out.iterdir()) and not ns.resume:
        raise StudyError(f'--out {ns.out}: exists and is not empty (use --resume to keep its '
                         f'finished runs)')
    if ns.docs is not None:
        ns.docs = Path(ns.docs)
        if ns.docs.exists() and not ns.docs.is_dir():
            raise StudyError(f'--docs {ns.docs}: exists and is not a folder')
    if ns.readme is not None:
        ns.readme = Path(ns.readme)
        try:
            text = ns.readme.read_text(encoding='utf-8')
        except OSError as exc:
            raise StudyError(f'--readme {ns.readme}: cannot read it ({exc.strerror})') from None
        _marker_positions(text, str(ns.readme))
    ns.specs = plan_runs(ns.controllers, ns.robustness, scenarios=ns.scenarios,
                         gain_sets=ns.gain_sets, noise_seeds=ns.noise_seeds)
    ns.domains = dict(zip((s.label for s in ns.specs),
                          assign_domains(len(ns.specs), ns.domain_base)))
    ns.gains = _check_gains(ns.specs)
    ns.gains_sha = {key: _sha256(path) for key, path in ns.gains.items()}
    ns.sweep_points = _plan_sweep(ns.quick) if ns.sweep else None


SWEEP_DIR, SWEEP_FILE, SWEEP_FIGURE = 'sweep', 'sweep.json', 'rehab_spastic_sweep.png'


def _plan_sweep(quick: bool):
    """Return the sweep's points (``quick``: each sweep's ends and the scenario's own value)."""
    try:
        sweeps = dict(disturbance.SWEEPS)
        if quick:
            own = disturbance.scenario_values()
            sweeps = {name: sorted({s.values[0], s.values[-1]} | (
                {own[name]} if own[name] is not None else set()))
                for name, s in sweeps.items()}
        points = disturbance.plan_sweep(sweeps=sweeps)
        disturbance.gains_sha256(disturbance.DEFAULT_LAWS)  # every law's gains file is there
        return points
    except (disturbance.SweepError, OSError) as exc:
        raise StudyError(f'--sweep: {exc}') from None


def _sweep_settings(ns) -> dict:
    switch = ns.switch_at if ns.intention_at is None else ns.intention_at
    return {'duration_s': ns.duration, 'switch_at_s': switch}


def _run_sweep(ns):
    """
    Run the sweep into ``DIR/sweep/`` and draw its figure; return (result, figure path).

    With ``--resume`` a finished sweep of the same points, settings and gains is kept.
    """
    import json
    where = ns.out / SWEEP_DIR
    where.mkdir(parents=True, exist_ok=True)
    path, figure = where / SWEEP_FILE, where / SWEEP_FIGURE
    settings = _sweep_settings(ns)
    planned = [[p.sweep, p.value, p.law] for p in ns.sweep_points]
    result = None
    if ns.resume and path.is_file():
        try:
            old = json.loads(path.read_text(encoding='utf-8'))
            gains = disturbance.gains_sha256(tuple(dict.fromkeys(p.law for p in ns.sweep_points)))
            same = ([[p['sweep'], p['value'], p['law']] for p in old['points']] == planned
                    and all(old['meta'].get(k) == v for k, v in settings.items())
                    and old['meta'].get('gains_sha256') == gains)
        except (OSError, ValueError, KeyError, TypeError):
            same = False
        if same:
            _say(f'disturbance sweep already done in {path}')
            result = old
        else:
            _say(f'{path} holds a sweep of other points, settings or gains: running it again')
    if result is None:
        total = len(ns.sweep_points)
        _say(f'disturbance sweep: {total} in-process run(s), {ns.sweep_workers} process(es)')

        def progress(done, n, entry):
            state = ('ok' if entry['status'] == 'ok'
                     else f'failed: {entry["reason"]}')
            _say(f'sweep {done}/{n} {entry["sweep"]}={entry["value"]:g} {entry["law"]}: '
                 f'{state}')

        try:
            result = disturbance.run_sweep(ns.sweep_points, workers=ns.sweep_workers,
                                           progress=progress, **{
                                               'duration': settings['duration_s'],
                                               'switch_at': settings['switch_at_s']})
        except disturbance.SweepError as exc:
            raise StudyError(f'--sweep: {exc}') from None
        tmp = path.with_suffix('.json.tmp')
        tmp.write_text(json.dumps(result, indent=1) + '\n', encoding='utf-8')
        os.replace(tmp, path)
    disturbance.sweep_figure(result, figure)
    return result, figure


SWEEP_CAPTION = ("Disturbance sweep of rehab_spastic: each law's max ankle error over MFC's "
                 'against the breakaway torque, the delay and the reflex gain; below 1 the law '
                 'beats MFC.')


def _with_sweep(text: str, sweep, fig_link: str, level: int) -> str:
    if sweep is None:
        return text
    section = disturbance.render_markdown(sweep, level=level,
                                          figure=(fig_link, SWEEP_CAPTION))
    return text.rstrip('\n') + '\n\n' + section


def _run(ns, args) -> int:
    """
    Run what is still to do on Ray, then the reports, the results and their copies.

    ``report`` over all bags into ``DIR/report`` (every number of the results is from its
    metrics.json) and over the nominal runs of each of :func:`figure_groups` into
    ``DIR/report_<scenario>_<gain set>`` (the figures); then ``DIR/results.md`` and the
    ``--docs``/``--readme`` copies (figures as ``<scenario>_<gain set>_fig6.png`` etc.). With
    every run finished (``--resume``) Ray is not started.
    """
    from exo_description.scenario import load_scenario
    specs = ns.specs
    ns.out.mkdir(parents=True, exist_ok=True)
    records, todo = _split_finished(ns)
    n = len(specs)
    if records:
        _say(f'{len(records)} of {n} run(s) already done in {ns.out}'
             + (f': {", ".join(records)}' if len(records) <= 8 else ''))
    if todo:
        _run_on_ray(ns, todo, n, records)
    bags = [(ns.out / s.label / 'bag', s.label) for s in specs]
    doc = _report(ns.out / 'report', bags)
    groups = figure_groups(specs)
    for s, g in groups:
        _report(ns.out / f'report_{s}_{g}', [(ns.out / sp.label / 'bag', sp.label)
                                             for sp in specs
                                             if sp.group == (s, g) and sp.variant == 'nominal'])
    meta = {'duration': ns.duration, 'intention_at': ns.intention_at,
            'switch_at': ns.switch_at,
            'command': _command_text(args),
            'date': _runs_date(ns.out, specs),
            'scenarios': {s: load_scenario(s).description for s in ns.scenarios},
            'wall': {lb: (r.get('total_wall_s'), r.get('rtf')) for lb, r in records.items()}}
    figs = _figure_sets(ns.out, groups)
    sweep, sweep_fig = _run_sweep(ns) if ns.sweep_points else (None, None)
    title = 'Comparison study: results'
    text = render_results(doc, specs, meta, level=2, title=title,
                          figures=[(os.path.relpath(src, ns.out), name, cap)
                                   for src, _, name, cap in figs])
    text = _with_sweep(text, sweep, f'{SWEEP_DIR}/{SWEEP_FIGURE}', 2)
    (ns.out / RESULTS_FILE).write_text(text, encoding='utf-8')
    written = [str(ns.out / RESULTS_FILE)]
    if ns.docs is not None:
        fig_dir = ns.docs / 'figures'
        fig_dir.mkdir(parents=True, exist_ok=True)
        for src, dst, _, _ in figs:
            shutil.copyfile(src, fig_dir / dst)
        text = render_results(doc, specs, meta, level=2, title=title,
                              figures=[(f'figures/{dst}', name, cap)
                                       for _, dst, name, cap in figs])
        if sweep is not None:
            shutil.copyfile(sweep_fig, fig_dir / SWEEP_FIGURE)
        text = _with_sweep(text, sweep, f'figures/{SWEEP_FIGURE}', 2)
        (ns.docs / RESULTS_FILE).write_text(text, encoding='utf-8')
        written.append(str(ns.docs / RESULTS_FILE))
        _drop_legacy_figures(fig_dir, [ns.docs / RESULTS_FILE, ns.docs.parent / 'README.md'])
    if ns.readme is not None:
        fig_dir = ns.readme.parent / 'docs' / 'figures'
        fig_dir.mkdir(parents=True, exist_ok=True)
        for src, dst, _, _ in figs:
            shutil.copyfile(src, fig_dir / dst)
        section = render_results(doc, specs, meta, level=3,
                                 figures=[(f'docs/figures/{dst}', name, cap)
                                          for _, dst, name, cap in figs])
        if sweep is not None:
            shutil.copyfile(sweep_fig, fig_dir / SWEEP_FIGURE)
        section = _with_sweep(section, sweep, f'docs/figures/{SWEEP_FIGURE}', 3)
        old = ns.readme.read_text(encoding='utf-8')
        ns.readme.write_text(replace_section(old, section, str(ns.readme)), encoding='utf-8')
        written.append(f'{ns.readme} (section between the results markers)')
        _drop_legacy_figures(fig_dir, [ns.readme, fig_dir.parent / RESULTS_FILE])
    print(f'{PROG}: wrote {", ".join(written)}')
    return 0


@quiet_when_stdout_closed
def main(args=None) -> int:
    """
    Entry point of ``study``; returns the exit code.

    0 done; 1 a run or the report failed (the message names the run and its log); 2 usage
    error (one line); 130 interrupted.
    """
    try:
        ns = _parser().parse_args(args)
        _check_args(ns)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except StudyError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    try:
        return _run(ns, args)
    except StudyError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    except _RunFailed as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())

"""
The comparison study: every scenario, gain set and law on the lockstep graph, run on Ray.

``study [--out DIR] [--scenarios rehab,paper] [--gain-sets tuned,table3]
[--controllers mfc,nftsmc,mfanftsmc,tde2] [--robustness] [--noise-seeds 5] [--workers 1]
[--address ADDR] [--domain-base D] [--duration 8] [--intention-at 4] [--quick] [--resume]
[--docs DIR] [--readme FILE]``

1. Plans the runs (:func:`plan_runs`): for each scenario x gain set x law a nominal run,
   labelled ``<scenario>_<gain set>_<law>`` (e.g. ``rehab_tuned_mfc``). Gain set ``table3``
   is the paper's Table 3 (``exo_control/config/controllers.yaml``) for every law, ``tuned``
   the law's tuned gains of the scenario (``exo_control/config/tuned/<scenario>/<law>.yaml``;
   a missing file is a usage error naming the ``tune`` command that produces it). With
   ``--robustness``, for the first scenario with the tuned gain set (the first gain set when
   tuned is not among them) every law again with the wearer's mass -30 % and +30 % (52.5 /
   97.5 kg instead of 75 kg) and with sensor noise on the published joint states (std 1e-3 rad
   and 1e-2 rad/s) for seeds 1..N (``..._mass-30``, ``..._mass+30``, ``..._noise_s1``, ...),
   with that group's gains (no retuning).
2. Runs each on the lockstep ROS graph (``main_job.run_graph``: a real ``fast`` message on
   ``/gait/intention`` at sim time ``--intention-at``, every topic recorded to
   ``DIR/<run>/bag``) as a Ray task (one CPU), ``--workers`` at once: a local Ray instance
   (:func:`exo_control.tune.start_ray`) or the cluster at ``--address``/``RAY_ADDRESS`` (its
   nodes need this workspace installed and sourced, and DIR on a shared file system). Each
   run gets a ROS domain of its own (:func:`assign_domains`): the task sets
   ``ROS_DOMAIN_ID`` before ``rclpy.init``, so the launch and the observer node share it and
   no two runs ever see each other. A run whose bag lacks steps is run once more. Each
   finished run writes ``DIR/<run>/run.json`` (settings, command, domain, wall time, RTF).
   Progress on stderr: run i/N, the runs' sim time and real-time factor, an ETA. Ctrl-C sets
   a stop flag every task polls: each sends SIGINT to its launch, waits for it, and only then
   is Ray shut down (no ROS process is left behind).
3. Runs ``report`` over all bags (labels = run names) into ``DIR/report``: its
   ``metrics.json`` is where every number of the results comes from; and over the nominal
   runs of the robustness group (``DIR/report_<scenario>_<gain set>``, e.g.
   ``report_rehab_tuned``: the main figures) and of ``paper``/``table3`` when planned
   (``DIR/report_paper_table3``: the paper's own setting), for legible figures.
4. Writes ``DIR/results.md`` (:func:`render_results`).

``--docs DIR`` also writes ``DIR/results.md`` with the figures copied to ``DIR/figures/`` as
``<scenario>_<gain set>_fig6.png`` etc.; ``--readme FILE`` replaces the part of FILE between
``<!-- results:begin -->`` and ``<!-- results:end -->`` by the results (figures copied to
``docs/figures/`` next to FILE). The figure copies of earlier versions of the study
(``fig6.png`` .. ``fig9.png``, ``all_runs_fig7.png``, ``all_runs_fig9.png``) are deleted from
that folder once no results page or README next to it links them. ``--resume`` keeps the
finished runs of an existing DIR (``DIR/<run>/run.json`` with the same settings, gains file
contents and a complete bag) and runs only the others: with every run done, it only
re-renders (report, results, docs, README) and does not start Ray.

ROS domains: run k (0-based, in plan order) gets ``(D + k) mod 233``, inside 0..232 (the
domains Fast DDS maps to valid ports); ``D`` is ``--domain-base`` (default: the
environment's ``ROS_DOMAIN_ID`` + 1, or 1 when unset, so that a test's domain and the
shell's own graph are never used by the study's runs).

Exit codes: 0 done; 1 a run or the report failed (the message names the run and its log);
2 usage error (one line); 130 interrupted.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
import hashlib
import json
import math
import os
from pathlib import Path
import shutil
import signal
import socket
import statistics
import sys
import threading
import time
from types import SimpleNamespace
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from exo_bringup.main_job import (launch_command, recorded_topics, RECORDER_NODE, run_graph,
                                  switch_time_from_log)
from exo_graph.contract import JOINT_STATES_TOPIC
from exo_graph.runtime import quiet_when_stdout_closed

__all__ = ['StudyError', 'RunSpec', 'plan_runs', 'robustness_group', 'assign_domains',
           'default_domain_base', 'parse_controllers', 'parse_scenarios', 'parse_gain_sets',
           'gains_file', 'replace_section', 'render_results', 'claim_verdict', 'bag_gaps',
           'run_task', 'main', 'MARKER_BEGIN', 'MARKER_END']

PROG = 'study'
OBSERVER = 'study'
DEFAULT_CONTROLLERS = ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')
DEFAULT_SCENARIOS = ('rehab', 'paper')
#: Gain sets: each law's tuned gains of the scenario, or the paper's Table 3.
GAIN_SETS = ('tuned', 'table3')
DEFAULT_GAIN_SETS = ('tuned', 'table3')
GAIN_SET_TEXT = {
    'table3': "the paper's Table 3 (`exo_control/config/controllers.yaml`) for every law",
    'tuned': "each law's tuned gains for the scenario "
             '(`exo_control/config/tuned/<scenario>/<law>.yaml`, from `ros2 run exo_control '
             'tune`)',
}
#: The two controllers of the paper's comparison (MFANFTSMC against MFC).
PAPER_PAIR = ('mfanftsmc', 'mfc')
#: The other laws, compared with MFC in the same scenario and gain set.
OTHER_LAWS = ('nftsmc', 'tde2')
NOMINAL_MASS = 75.0
#: (run-name suffix, wearer's mass kg): -30 % and +30 % of the nominal 75 kg.
MASS_VARIANTS = (('mass-30', 52.5), ('mass+30', 97.5))
#: Sensor noise of the robustness runs: std of q (rad), std of qdot (rad/s).
NOISE_STD = (1e-3, 1e-2)
DEFAULT_NOISE_SEEDS = 5
QUICK_DURATION, QUICK_INTENTION = 1.0, 0.5
#: ROS domains of the runs: DOMAIN_MIN..DOMAIN_MAX (Fast DDS's valid range with default ports).
DOMAIN_MIN, DOMAIN_MAX = 0, 232
DOMAIN_SPAN = DOMAIN_MAX - DOMAIN_MIN + 1
MARKER_BEGIN = '<!-- results:begin -->'
MARKER_END = '<!-- results:end -->'
RUN_FILE = 'run.json'
#: What a run folder holds (an unfinished one is removed and run again with --resume).
RUN_ENTRIES = frozenset({'bag', 'launch.log', RUN_FILE})
RESULTS_FILE = 'results.md'
FIGURES = ('fig6', 'fig7', 'fig8', 'fig9')
#: Figure copies of earlier versions of the study (deleted once nothing links them).
LEGACY_FIGURES = ('fig6.png', 'fig7.png', 'fig8.png', 'fig9.png', 'all_runs_fig7.png',
                  'all_runs_fig9.png')
#: The paper's claim (section 5, Fig. 9): max ankle error of MFANFTSMC / MFC per foot, at most.
CLAIM = {'left': 0.5, 'right': 0.3}
CLAIM_TEXT = {'left': 'more than 50 % lower (ratio < 0.50)',
              'right': 'about 70-80 % lower (ratio 0.20-0.30; we count any ratio <= 0.30)'}
LEG = ('hip_aa', 'hip_ei', 'hip_fe', 'knee_fe', 'ankle_fe')
LEG_NAMES = {'hip_aa': 'hip A/A', 'hip_ei': 'hip E/I', 'hip_fe': 'hip F/E', 'knee_fe': 'knee',
             'ankle_fe': 'ankle'}
AXES_YZ = ((1, 'y'), (2, 'z'))
SIDES = ('left', 'right')
FOOT_AXES = tuple((side, a, name) for side in SIDES for a, name in AXES_YZ)
#: Attempts per run when a bag comes out incomplete (e.g. a topic recorded too late).
ATTEMPTS = 2
#: Seconds a task waits between two looks at the stop flag.
STOP_POLL_S = 0.5
#: After SIGINT, seconds until a launch still running gets SIGTERM, then SIGKILL.
STOP_TERM_S, STOP_KILL_S = 45.0, 60.0
#: Seconds the driver waits for the running tasks after Ctrl-C.
STOP_WAIT_S = 75.0


class StudyError(Exception):
    """A usage error; the message is one line (exit code 2)."""


@dataclass(frozen=True)
class RunSpec:
    """
    One run of the study.

    Attributes
    ----------
    label : str
        Run name (folder, report label): ``<scenario>_<gain set>_<law>``, plus ``_mass-30``,
        ``_mass+30`` or ``_noise_s<seed>`` for a robustness run.
    controller : str
    scenario : str
    gain_set : str
        ``tuned`` or ``table3``.
    variant : str
        ``nominal``, ``mass-30``, ``mass+30`` or ``noise``.
    body_mass : float
        Wearer's mass, kg.
    noise_q_std, noise_qdot_std : float
        Sensor noise on the published q (rad) and qdot (rad/s).
    noise_seed : int

    """

    label: str
    controller: str
    scenario: str = 'rehab'
    gain_set: str = 'table3'
    variant: str = 'nominal'
    body_mass: float = NOMINAL_MASS
    noise_q_std: float = 0.0
    noise_qdot_std: float = 0.0
    noise_seed: int = 0

    @property
    def group(self) -> Tuple[str, str]:
        """(scenario, gain set)."""
        return self.scenario, self.gain_set

    @property
    def nominal_label(self) -> str:
        """Label of the nominal run of the same scenario, gain set and law."""
        return f'{self.scenario}_{self.gain_set}_{self.controller}'

    def launch_args(self) -> List[str]:
        """Return the launch arguments beyond the controller, scenario, gains and duration."""
        return [f'body_mass:={self.body_mass}', f'noise_q_std:={self.noise_q_std}',
                f'noise_qdot_std:={self.noise_qdot_std}', f'noise_seed:={self.noise_seed}']

    def describe(self) -> str:
        """Short human description (law, scenario, gains, wearer, noise)."""
        noise = (f'noise {self.noise_q_std:g} rad / {self.noise_qdot_std:g} rad/s seed '
                 f'{self.noise_seed}' if self.noise_q_std or self.noise_qdot_std else 'no noise')
        return (f'{self.controller}, scenario {self.scenario}, {self.gain_set} gains, wearer '
                f'{self.body_mass:g} kg, {noise}')


def _names(text: str, option: str, example: Sequence[str]) -> Tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(','))
    if not text.strip() or any(not n for n in names):
        raise StudyError(f'{option} {text!r}: expected comma-separated names, e.g. '
                         f'{",".join(example)}')
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise StudyError(f'{option}: {dup[0]!r} given twice')
    return names


def parse_controllers(text: str) -> Tuple[str, ...]:
    """``a,b,c`` -> names, each a registered controller, no duplicates."""
    from exo_control.laws import controller_names
    names = _names(text, '--controllers', DEFAULT_CONTROLLERS)
    known = controller_names()
    unknown = [n for n in names if n not in known]
    if unknown:
        raise StudyError(f'--controllers: unknown controller {unknown[0]!r}; choose from '
                         f'{", ".join(known)}')
    return names


def parse_scenarios(text: str) -> Tuple[str, ...]:
    """``rehab,paper`` -> names, each loadable by ``load_scenario``, no duplicates."""
    from exo_description.scenario import ScenarioError, load_scenario
    names = _names(text, '--scenarios', DEFAULT_SCENARIOS)
    for n in names:
        try:
            scenario = load_scenario(n)
        except ScenarioError as exc:
            raise StudyError(f'--scenarios: {exc}') from None
        if scenario.name != n:  # a path: the labels and the launch need the installed name
            raise StudyError(f'--scenarios: {n!r}: give an installed scenario by name')
    return names


def parse_gain_sets(text: str) -> Tuple[str, ...]:
    """``tuned,table3`` -> gain set names (:data:`GAIN_SETS`), no duplicates."""
    names = _names(text, '--gain-sets', DEFAULT_GAIN_SETS)
    unknown = [n for n in names if n not in GAIN_SETS]
    if unknown:
        raise StudyError(f'--gain-sets: unknown gain set {unknown[0]!r}; choose from '
                         f'{", ".join(GAIN_SETS)}')
    return names


def robustness_group(scenarios: Sequence[str], gain_sets: Sequence[str]) -> Tuple[str, str]:
    """
    Return (scenario, gain set) of the robustness runs.

    The first scenario, tuned gains if ``tuned`` is among the gain sets, else the first gain set.
    """
    return scenarios[0], ('tuned' if 'tuned' in gain_sets else gain_sets[0])


def plan_runs(controllers: Sequence[str], robustness: bool, *,
              scenarios: Sequence[str] = DEFAULT_SCENARIOS,
              gain_sets: Sequence[str] = DEFAULT_GAIN_SETS,
              noise_seeds: int = DEFAULT_NOISE_SEEDS) -> List[RunSpec]:
    """
    Return the study's runs, in order.

    The nominal runs (scenario, then gain set, then law), then the robustness runs (law by law:
    mass -30 %, mass +30 %, noise seeds 1..``noise_seeds``) of :func:`robustness_group`.
    """
    if noise_seeds < 1:
        raise StudyError(f'--noise-seeds {noise_seeds}: expected >= 1')
    runs = [RunSpec(label=f'{s}_{g}_{c}', controller=c, scenario=s, gain_set=g)
            for s in scenarios for g in gain_sets for c in controllers]
    if robustness:
        s, g = robustness_group(scenarios, gain_sets)
        for c in controllers:
            base = f'{s}_{g}_{c}'
            for suffix, mass in MASS_VARIANTS:
                runs.append(RunSpec(label=f'{base}_{suffix}', controller=c, scenario=s,
                                    gain_set=g, variant=suffix, body_mass=mass))
            for seed in range(1, noise_seeds + 1):
                runs.append(RunSpec(label=f'{base}_noise_s{seed}', controller=c, scenario=s,
                                    gain_set=g, variant='noise', noise_q_std=NOISE_STD[0],
                                    noise_qdot_std=NOISE_STD[1], noise_seed=seed))
    return runs


def default_domain_base(env: Optional[Mapping[str, str]] = None) -> int:
    """
    Return the first run's ROS domain unless ``--domain-base`` says.

    The environment's ``ROS_DOMAIN_ID`` + 1 (wrapped into 0..232), 1 when it is unset.
    """
    env = os.environ if env is None else env
    text = env.get('ROS_DOMAIN_ID', '').strip()
    if not text:
        return DOMAIN_MIN + 1
    try:
        value = int(text)
    except ValueError:
        raise StudyError(f'ROS_DOMAIN_ID={text!r} is not an integer (set --domain-base or fix '
                         f'the environment)') from None
    return DOMAIN_MIN + (value + 1 - DOMAIN_MIN) % DOMAIN_SPAN


def assign_domains(n: int, base: int) -> List[int]:
    """
    Return the ROS domain of each of ``n`` runs.

    ``base``, ``base + 1``, ... wrapping inside :data:`DOMAIN_MIN`..:data:`DOMAIN_MAX`; all
    distinct.

    Raises
    ------
    StudyError
        If ``base`` is outside the range or there are more runs than domains.

    """
    if not DOMAIN_MIN <= base <= DOMAIN_MAX:
        raise StudyError(f'--domain-base {base}: expected {DOMAIN_MIN}..{DOMAIN_MAX}')
    if n > DOMAIN_SPAN:
        raise StudyError(f'{n} runs need {n} ROS domains, only {DOMAIN_SPAN} exist '
                         f'({DOMAIN_MIN}..{DOMAIN_MAX}); run fewer at once')
    return [DOMAIN_MIN + (base - DOMAIN_MIN + k) % DOMAIN_SPAN for k in range(n)]


def gains_file(scenario: str, gain_set: str, law: str) -> Path:
    """Return the gains file of a run (it may not exist for ``tuned``)."""
    from exo_description.scenario import table3_gains_path, tuned_gains_path
    return table3_gains_path() if gain_set == 'table3' else tuned_gains_path(scenario, law)


def _check_gains(specs: Sequence[RunSpec]) -> Dict[Tuple[str, str, str], Path]:
    """Every run's gains file, checked to exist and to load (else a usage error)."""
    from exo_control.gains import GainsError, load_gains
    out: Dict[Tuple[str, str, str], Path] = {}
    for spec in specs:
        key = (spec.scenario, spec.gain_set, spec.controller)
        if key in out:
            continue
        path = gains_file(*key)
        if not path.is_file():
            raise StudyError(
                f'--gain-sets tuned: no tuned gains of {spec.controller} for scenario '
                f'{spec.scenario} ({path} is missing); produce them with `ros2 run exo_control '
                f'tune --controller {spec.controller} --scenario {spec.scenario} --trials N '
                f'--seed K --out DIR`, copy DIR/best.yaml to ros2_ws/src/exo_control/config/'
                f'tuned/{spec.scenario}/{spec.controller}.yaml and rebuild the workspace, or '
                f'leave tuned out of --gain-sets')
        try:
            load_gains(path)
        except GainsError as exc:
            raise StudyError(f'gains of {spec.label}: {exc}') from None
        out[key] = path
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ----------------------------------------------------------------------------------------------
# README section
# ----------------------------------------------------------------------------------------------

def _marker_positions(text: str, where: str) -> Tuple[int, int]:
    begins, ends = text.count(MARKER_BEGIN), text.count(MARKER_END)
    if begins != 1 or ends != 1:
        raise StudyError(f'--readme {where}: expected the markers {MARKER_BEGIN} and '
                         f'{MARKER_END} once each, found {begins} and {ends}')
    b, e = text.index(MARKER_BEGIN), text.index(MARKER_END)
    if e < b:
        raise StudyError(f'--readme {where}: {MARKER_END} comes before {MARKER_BEGIN}')
    return b, e


def replace_section(text: str, section: str, where: str = 'README') -> str:
    """
    ``text`` with the part between the results markers replaced by ``section``.

    The markers stay; the section sits on its own lines between them.

    Raises
    ------
    StudyError
        Unless each marker occurs exactly once, begin before end.

    """
    b, e = _marker_positions(text, where)
    return (text[:b + len(MARKER_BEGIN)] + '\n' + section.strip('\n') + '\n'
            + text[e:])


# ----------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------

def _mm(value_m: Optional[float]) -> str:
    return '–' if value_m is None else f'{value_m * 1e3:.1f}'


def _g3(value: Optional[float]) -> str:
    return '–' if value is None else f'{value:.3g}'


def _f2(value: Optional[float]) -> str:
    return '–' if value is None else f'{value:.2f}'


def _ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    if a is None or b is None or not b or not math.isfinite(a) or not math.isfinite(b):
        return None
    return a / b


def foot_max(bag: Mapping, side: str, axis: int) -> Optional[float]:
    """Max |ankle error| (m) of one foot and D-H axis from a metrics.json bag entry."""
    foot = bag.get('feet', {}).get(side)
    return None if foot is None else foot['max_abs_m'][axis]


def limit_slow_s(bag: Mapping) -> Optional[float]:
    """Seconds at the torque limit before the switch (slow mode), summed over the joints."""
    values = [j.get('time_at_limit_before_switch_s') for j in bag['joints'].values()]
    return None if not values or any(v is None for v in values) else float(sum(values))


def limit_fraction(bag: Mapping) -> Optional[float]:
    """Fraction of all samples of all joints at the torque limit (the joints' mean)."""
    values = [j.get('at_limit_fraction') for j in bag['joints'].values()]
    return None if not values or any(v is None for v in values) else float(
        sum(values) / len(values))


def mean_std(values: Sequence[float]) -> Tuple[float, Optional[float]]:
    """Mean and sample standard deviation (n - 1; None for a single value)."""
    values = [float(v) for v in values]
    return statistics.fmean(values), (statistics.stdev(values) if len(values) > 1 else None)


def claim_verdict(ratios: Mapping[str, Mapping[str, Optional[float]]]) -> Dict[str, object]:
    """
    Whether MFANFTSMC/MFC ratios meet the paper's claim.

    Parameters
    ----------
    ratios : mapping
        ``{"left": {"y": r, "z": r}, "right": {...}}``: max ankle error of MFANFTSMC divided by
        MFC's, per foot and axis.

    Returns
    -------
    dict
        ``{"left": bool, "right": bool, "overall": "yes" | "partly" | "no"}``: a foot meets the
        claim when its y and z ratios are both within :data:`CLAIM`: below 0.5 on the left
        ("more than 50 % lower"), at most 0.3 on the right ("70-80 % lower").

    """
    out: Dict[str, object] = {}
    for side, limit in CLAIM.items():
        values = [ratios[side][a] for a in ('y', 'z')]
        out[side] = all(v is not None and (v < limit if side == 'left' else v <= limit)
                        for v in values)
    met = [out['left'], out['right']]
    out['overall'] = 'yes' if all(met) else ('partly' if any(met) else 'no')
    return out


def _pair_ratios(bags: Mapping, num: str, den: str) -> Dict[str, Dict[str, Optional[float]]]:
    return {side: {name: _ratio(foot_max(bags[num], side, a), foot_max(bags[den], side, a))
                   for a, name in AXES_YZ} for side in SIDES}


def _change(r: float) -> str:
    """Ratio -> signed whole percent change (``+0 %``, never ``-0 %``)."""
    return f'{int(round((r - 1.0) * 100)):+d} %'


def _pct(r: Optional[float]) -> str:
    return '–' if r is None else _change(r)


def _group_name(group: Tuple[str, str]) -> str:
    return f'{group[0]}, {group[1]} gains'


def _row(cells: Sequence[str]) -> str:
    return '| ' + ' | '.join(cells) + ' |'


def _verdict_sentence(group: Tuple[str, str], v: Mapping, rat: Mapping) -> str:
    word = {'yes': 'Yes.', 'no': 'No.',
            'partly': ('Partly: the left foot meets it, the right foot does not.' if v['left']
                       else 'Partly: the right foot meets it, the left foot does not.')
            }[v['overall']]
    parts = []
    for side in SIDES:
        cells = [f'{_pct(rat[side][a])} ({a}, ratio {_f2(rat[side][a])})' for a in ('y', 'z')]
        parts.append(f'{side} foot {" and ".join(cells)}')
    return (f'**{_group_name(group)}: does MFANFTSMC cut the maximum ankle error by more than '
            f'50 % (left) and 70-80 % (right) against MFC? {word}** MFANFTSMC against MFC: '
            f'{"; ".join(parts)}. ' + _verdict_reason(v, rat))


def _verdict_reason(v: Mapping, rat: Mapping) -> str:
    # "larger" as shown: above 1.00 at the table's two decimals
    worse = [f'{side} {a}' for side in SIDES for a in ('y', 'z')
             if rat[side][a] is not None and round(rat[side][a], 2) > 1.0]
    if v['overall'] == 'yes':
        return 'Both feet are within the claimed bounds.'
    if worse:
        return (f'MFANFTSMC\'s maximum error is larger than MFC\'s on {", ".join(worse)}.')
    missed = [side for side in SIDES if not v[side]]
    return (f'MFANFTSMC is nowhere worse than MFC but misses the claimed margin on the '
            f'{" and ".join(missed)} foot.')


def _limit_summary(group: Tuple[str, str], runs: Sequence[RunSpec], bags: Mapping) -> str:
    slow = [(limit_slow_s(bags[r.label]), r.label) for r in runs]
    frac = [(limit_fraction(bags[r.label]), r.label) for r in runs]
    slow = [(v, lb) for v, lb in slow if v is not None]
    frac = [(v, lb) for v, lb in frac if v is not None]
    if not slow or not frac:
        return f'{_group_name(group)}: the report gives no slow-mode torque-limit figures.'
    touching = [lb for v, lb in slow if v > 0]
    worst_slow = max(slow)
    worst_frac = max(frac)
    head = (f'{_group_name(group)}: in slow mode (before Ts) '
            + ('no run touches a torque limit' if not touching else
               f'{len(touching)} of {len(slow)} runs touch a torque limit (longest '
               f'{worst_slow[0]:.3f} s, {worst_slow[1]})'))
    return (f'{head}; over the whole run at most {worst_frac[0] * 100:.2f} % of the samples are '
            f'at the limit ({worst_frac[1]}), {"all" if worst_frac[0] < 0.01 else "not all"} '
            f'runs below 1 %.')


def render_results(doc: Mapping, runs: Sequence[RunSpec], meta: Mapping, *,
                   figures: Sequence[Tuple[str, str, str]], level: int = 2,
                   title: Optional[str] = None) -> str:
    """
    Render the results as markdown; every number from ``doc``.

    Parameters
    ----------
    doc : mapping
        The report's metrics.json (all runs).
    runs : sequence of RunSpec
        The study's runs (their labels are the report's bag labels).
    meta : mapping
        ``duration``, ``intention_at``, ``command``, ``date``, ``wall`` (label -> (wall s,
        real-time factor)) and optionally ``scenarios`` (name -> description) and
        ``headline`` (the (scenario, gain set) whose claim answer is the headline; default
        ``("rehab", "tuned")`` when planned, else the robustness group).
    figures : sequence of (path, name, caption)
        Image links (paths relative to the markdown file).
    level : int
        Heading level of the sections (2 in a file of its own, 3 inside the README).
    title : str, optional
        A first-level title (for a file of its own).

    """
    h = '#' * level
    bags = doc['bags']
    labels = [r.label for r in runs]
    missing = [lb for lb in labels if lb not in bags]
    if missing:
        raise ValueError(f'metrics.json lacks the run(s) {", ".join(missing)}')
    groups: List[Tuple[str, str]] = []
    for r in runs:
        if r.group not in groups:
            groups.append(r.group)
    nominal = {(r.group, r.controller): r.label for r in runs if r.variant == 'nominal'}
    robust = [r for r in runs if r.variant != 'nominal']
    seeds = sorted({r.noise_seed for r in robust if r.variant == 'noise'})
    ctx = SimpleNamespace(h=h, bags=bags, runs=runs, groups=groups, nominal=nominal,
                          robust=robust, seeds=seeds, meta=meta, figures=figures)
    out: List[str] = [f'# {title}', ''] if title else []
    for section in (_how_section, _runs_section, _joint_error_section, _claim_section,
                    _other_laws_section, _robustness_section, _figures_section):
        out += section(ctx)
    return '\n'.join(out).rstrip('\n') + '\n'


def _how_section(ctx) -> List[str]:
    """How the runs were made: the generator, scenarios, gain sets, robustness cases."""
    out: List[str] = []
    out += [
        f'Generated by `{ctx.meta["command"]}` ({ctx.meta["date"]}). Each run is one law on the '
        'lockstep ROS graph (its own ROS domain, run as a Ray task): '
        f'{ctx.meta["duration"]:g} s of '
        f'sim time, slow gait, a real `fast` message on `/gait/intention` at sim t = '
        f'{ctx.meta["intention_at"]:g} s (Ts below is the switch the gait then scheduled, from '
        f'`/gait/mode`), every topic recorded to an MCAP bag and analysed by `report` (every '
        f'number below is from its `metrics.json`). Ankle errors are FK(q) - FK(q_d) in the D-H '
        f'base frame (y vertical, z forward), joint errors e = q_d - q.', '']
    scen = ctx.meta.get('scenarios') or {}
    for s in dict.fromkeys(g[0] for g in ctx.groups):
        out.append(f'- scenario `{s}`: {scen.get(s, "(no description)")}')
    for g in dict.fromkeys(g[1] for g in ctx.groups):
        out.append(f'- gains `{g}`: {GAIN_SET_TEXT[g]}')
    if ctx.robust:
        rg = ctx.robust[0].group
        out.append(f"- robustness ({_group_name(rg)}, no retuning): the wearer's mass -30 % and "
                   f'+30 % (52.5 / 97.5 kg instead of 75 kg); sensor noise of std '
                   f'{NOISE_STD[0]:g} rad on q and {NOISE_STD[1]:g} rad/s on qdot (the '
                   f'controllers see the noisy q), seeds {ctx.seeds[0]}..{ctx.seeds[-1]}, '
                   'reported as '
                   f'mean ± sample standard deviation over the seeds.' if ctx.seeds else
                   f"- robustness ({_group_name(rg)}, no retuning): the wearer's mass -30 % and "
                   f'+30 % (52.5 / 97.5 kg instead of 75 kg).')
    out.append('')
    return out


def _runs_section(ctx) -> List[str]:
    """Render the runs table per scenario and gain set, with the torque-limit checks."""
    out: List[str] = []
    out += [f'{ctx.h} Runs', '',
            'Max ankle error per foot and axis; time at the torque limit in slow mode (before '
            'Ts), summed over the 10 actuated joints; fraction of all samples of all joints at '
            'the limit (|tau| >= 99.9 % of the limit: hip and knee 120 N m, ankle 80 N m).', '']
    for group in ctx.groups:
        members = [r for r in ctx.runs if r.group == group]
        out += [f'{ctx.h}# {_group_name(group)}', '',
                '| run | law | Ts (s) | left y (mm) | left z (mm) | right y (mm) | right z (mm) '
                '| at limit, slow mode (s) | at limit, all (%) | wall (s) | RTF |',
                '|---|---|---|---|---|---|---|---|---|---|---|']
        for r in members:
            m = ctx.bags[r.label]
            ts = m['switch']['time_s']
            wall, rtf = ctx.meta['wall'].get(r.label, (None, None))
            slow, frac = limit_slow_s(m), limit_fraction(m)
            cells = [r.label, r.controller, '–' if ts is None else f'{ts:.3f}']
            cells += [_mm(foot_max(m, side, a)) for side, a, _ in FOOT_AXES]
            cells += ['–' if slow is None else f'{slow:.3f}',
                      '–' if frac is None else f'{frac * 100:.2f}',
                      '–' if wall is None else f'{wall:.0f}', _f2(rtf)]
            out.append(_row(cells))
        out += ['', _limit_summary(group, members, ctx.bags), '']
    return out


def _joint_error_section(ctx) -> List[str]:
    """Render the left leg's maximum joint errors per run."""
    out: List[str] = []
    out += [f'{ctx.h} Left leg: maximum joint error', '',
            '| run | ' + ' | '.join(f'{LEG_NAMES[j]} (rad)' for j in LEG) + ' |',
            '|---|' + '---|' * len(LEG)]
    for r in ctx.runs:
        joints = ctx.bags[r.label]['joints']
        out.append(_row([r.label] + [_g3(joints.get(f'left_{j}', {}).get('max_abs_e'))
                                     for j in LEG]))
    out.append('')
    return out


def _claim_section(ctx) -> List[str]:
    """Render the MFANFTSMC/MFC ratios against the paper's claim, and the headline answer."""
    out: List[str] = []
    pairs = [(g, ctx.nominal[(g, PAPER_PAIR[0])], ctx.nominal[(g, PAPER_PAIR[1])])
             for g in ctx.groups
             if (g, PAPER_PAIR[0]) in ctx.nominal and (g, PAPER_PAIR[1]) in ctx.nominal]
    out += [f"{ctx.h} MFANFTSMC against MFC: the paper's claim", '']
    if not pairs:
        out += ['No MFANFTSMC/MFC pair among the runs: the claim is not checked.', '']
    else:
        out += ["The paper (section 5, Fig. 9) claims that MFANFTSMC's maximum ankle error is "
                f'{CLAIM_TEXT["left"]} than MFC\'s on the left foot and '
                f'{CLAIM_TEXT["right"]} on the right foot. Ratio = max error of MFANFTSMC / '
                'max error of MFC in the same scenario with the same gain set (below 1: '
                'MFANFTSMC better); a foot meets the claim when its y and z ratios are both '
                'within the bound.', '',
                '| scenario, gains | left y | left z | right y | right z | left foot meets '
                'claim (< 0.50) | right foot meets claim (<= 0.30) |',
                '|---|---|---|---|---|---|---|']
        verdicts = {}
        for g, num, den in pairs:
            rat = _pair_ratios(ctx.bags, num, den)
            v = claim_verdict(rat)
            verdicts[g] = (v, rat)
            cells = [_group_name(g)] + [_f2(rat[side][a]) for side in SIDES for a in ('y', 'z')]
            cells += ['yes' if v['left'] else 'no', 'yes' if v['right'] else 'no']
            out.append(_row(cells))
        out.append('')
        head = tuple(ctx.meta.get('headline') or ())
        if head not in verdicts:
            head = ('rehab', 'tuned') if ('rehab', 'tuned') in verdicts else (
                ctx.robust[0].group if ctx.robust and ctx.robust[0].group in verdicts
                else pairs[0][0])
        out += [_verdict_sentence(head, *verdicts[head]), '']
    return out


def _other_laws_section(ctx) -> List[str]:
    """NFTSMC and TDE2 against MFC."""
    out: List[str] = []
    others = [(g, c, ctx.nominal[(g, c)], ctx.nominal[(g, 'mfc')])
              for g in ctx.groups for c in OTHER_LAWS
              if (g, c) in ctx.nominal and (g, 'mfc') in ctx.nominal]
    if others:
        out += [f'{ctx.h} NFTSMC and TDE2 against MFC', '',
                "Max ankle error of the law / MFC's, same scenario and gain set.", '',
                '| scenario, gains | law | left y | left z | right y | right z |',
                '|---|---|---|---|---|---|']
        for g, c, num, den in others:
            rat = _pair_ratios(ctx.bags, num, den)
            out.append(_row([_group_name(g), c] + [_f2(rat[side][a]) for side in SIDES
                                                   for a in ('y', 'z')]))
        out.append('')
    return out


def _robustness_section(ctx) -> List[str]:
    """Render the robustness runs against their nominal runs (noise: mean ± std over seeds)."""
    out: List[str] = []
    if ctx.robust:
        rg = ctx.robust[0].group
        laws = list(dict.fromkeys(r.controller for r in ctx.robust))
        out += [f'{ctx.h} Robustness ({_group_name(rg)}, no retuning)', '',
                "Change of the maximum ankle error against the same law's nominal run "
                '(ratio - 1).', '']
        mass = [r for r in ctx.robust if r.variant != 'noise']
        spread: Dict[str, Dict[str, List[float]]] = {}
        if mass:
            out += ['| run | left y | left z | right y | right z |', '|---|---|---|---|---|']
            for r in mass:
                if r.nominal_label not in ctx.bags:
                    continue
                rats = [_ratio(foot_max(ctx.bags[r.label], side, a),
                               foot_max(ctx.bags[r.nominal_label], side, a))
                        for side, a, _ in FOOT_AXES]
                spread.setdefault(r.controller, {}).setdefault('mass', []).extend(
                    x for x in rats if x is not None)
                out.append(_row([r.label] + [_pct(x) for x in rats]))
            out.append('')
        if ctx.seeds:
            out += [f'Sensor noise, {len(ctx.seeds)} seed(s): mean ± standard deviation over the '
                    f'seeds of the maximum ankle error (mm), and the change of the mean against '
                    f'the nominal run.', '',
                    '| law | left y (mm) | left z (mm) | right y (mm) | right z (mm) '
                    '| left y | left z | right y | right z |',
                    '|---|---|---|---|---|---|---|---|---|']
            for c in laws:
                noisy = [r for r in ctx.robust if r.controller == c and r.variant == 'noise']
                if not noisy:
                    continue
                base = ctx.bags.get(noisy[0].nominal_label)
                stats, changes = [], []
                for side, a, _ in FOOT_AXES:
                    values = [foot_max(ctx.bags[r.label], side, a) for r in noisy]
                    mean, std = mean_std(values)
                    stats.append(f'{mean * 1e3:.1f} ± ' + ('–' if std is None
                                                           else f'{std * 1e3:.2f}'))
                    rat = _ratio(mean, None if base is None else foot_max(base, side, a))
                    changes.append(_pct(rat))
                    if rat is not None:
                        spread.setdefault(c, {}).setdefault('noise', []).append(rat)
                out.append(_row([c] + stats + changes))
            out.append('')
        for c in laws:
            parts = []
            for kind, text in (('mass', "the wearer's mass -30 %/+30 %"),
                               ('noise', 'the sensor noise (mean over the seeds)')):
                values = spread.get(c, {}).get(kind)
                if values:
                    parts.append(f'{_change(min(values))} to {_change(max(values))} with {text}')
            if parts:
                out.append(f'- {c}: the maximum ankle errors (y, z, both feet) change by '
                           f'{"; ".join(parts)}.')
        out.append('')
    return out


def _figures_section(ctx) -> List[str]:
    """Render the figure links."""
    out: List[str] = []
    if ctx.figures:
        out += [f'{ctx.h} Figures', '']
        for path, name, caption in ctx.figures:
            out += [f'![{name}]({path})', '', f'*{caption}*', '']
    return out


# ----------------------------------------------------------------------------------------------
# One run (a Ray task; also callable in-process)
# ----------------------------------------------------------------------------------------------

class _RunFailed(Exception):
    pass


class _Incomplete(Exception):
    pass


class _Interrupted(Exception):
    pass


def bag_gaps(bag: Path, steps: int) -> List[str]:
    """
    List the topics missing messages in the bag's ``metadata.yaml``.

    Topics of :func:`recorded_topics` (and ``/joint_states``) with fewer than one message per step,
    as ``topic (count)``; empty when complete.
    """
    import yaml
    with open(bag / 'metadata.yaml', encoding='utf-8') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: int(t['message_count'])
              for t in info.get('topics_with_message_count', [])}
    per_step = [t for t in recorded_topics() if t.endswith(('controller_state',
                                                            'effort_command'))]
    return [f'{t} ({counts.get(t, 0)})' for t in [JOINT_STATES_TOPIC] + per_step
            if counts.get(t, 0) < steps]


def _children(pid: int) -> List[int]:
    """Return the PIDs of the live child processes of ``pid`` (from /proc)."""
    out = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat', encoding='utf-8', errors='replace') as stream:
                fields = stream.read().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 1 and fields[0] != 'Z' and int(fields[1]) == pid:
            out.append(int(entry))
    return out


class _Stopper:
    """
    Stop the launch of a task when the driver says so.

    In a task: watches the driver's stop flag; once it is set (or the driver is gone), sends SIGINT
    to this process's children (the launch), SIGTERM after :data:`STOP_TERM_S`, SIGKILL after
    :data:`STOP_KILL_S`, until the task ends.
    """

    def __init__(self, hub) -> None:
        self.stopping = False
        self._hub = hub
        self._done = threading.Event()
        self._thread = None
        if hub is not None:
            self._thread = threading.Thread(target=self._loop, name='study-stop', daemon=True)
            self._thread.start()

    def _flag(self) -> bool:
        import ray
        try:
            return bool(ray.get(self._hub.stopped.remote(), timeout=10))
        except ray.exceptions.GetTimeoutError:
            return False  # a busy machine: look again
        except Exception:  # the driver (the flag's owner) is gone
            return True

    def _loop(self) -> None:
        sent: Dict[int, Tuple[float, int]] = {}  # pid -> (first signal time, signals sent)
        steps = ((0.0, signal.SIGINT), (STOP_TERM_S, signal.SIGTERM),
                 (STOP_KILL_S, signal.SIGKILL))
        while not self._done.wait(STOP_POLL_S):
            if not self.stopping and self._flag():
                self.stopping = True
            if not self.stopping:
                continue
            now = time.monotonic()
            for pid in _children(os.getpid()):
                first, count = sent.get(pid, (now, 0))
                if count < len(steps) and now - first >= steps[count][0]:
                    try:
                        os.kill(pid, steps[count][1])
                    except ProcessLookupError:
                        pass
                    sent[pid] = (first, count + 1)

    def close(self) -> None:
        self._done.set()
        if self._thread is not None:
            self._thread.join(5)


def run_task(payload: Mapping, hub=None) -> dict:
    """
    One run of the study: the graph on its own ROS domain, the bag check, run.json.

    Runs as a Ray task (one CPU); callable in-process too (``hub`` None: progress on stderr,
    no stop flag). It sets ``ROS_DOMAIN_ID`` (for the launch) and initialises rclpy on that
    domain for the observer node (``main_job.run_graph``), once per attempt; a bag that lacks
    steps is run again (:data:`ATTEMPTS` in all).

    Parameters
    ----------
    payload : mapping
        ``label``, ``head`` (progress prefix), ``run_dir``, ``cmd``, ``duration``,
        ``intention_at``, ``domain``, ``settings`` (copied into run.json).
    hub : ray actor handle, optional
        The driver's :class:`_Hub` (progress lines, stop flag).

    Returns
    -------
    dict
        ``{"status": "ok", "record": run.json contents}``, ``{"status": "failed", "error":
        one line}`` or ``{"status": "interrupted"}``.

    """
    domain = int(payload['domain'])
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    head = payload['head']

    def say(text: str) -> None:
        line = f'{head}: {text}'
        if hub is None:
            _say(line)
        else:
            hub.say.remote(line)

    # The launch is stopped with SIGINT and stops its nodes with SIGINT: it must not inherit
    # an ignored SIGINT, nor a blocked one (a Ray worker blocks SIGINT in the thread that runs
    # tasks, and a child inherits the mask: its nodes would ignore the end-of-run SIGINT and
    # be escalated to SIGTERM 5 s later).
    try:
        old_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread
        old_handler = None
    old_mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    stopper = _Stopper(hub)
    try:
        for attempt in range(1, ATTEMPTS + 1):
            if stopper.stopping:
                return {'status': 'interrupted', 'label': payload['label']}
            try:
                record = _attempt(payload, say, stopper, attempt)
                return {'status': 'ok', 'label': payload['label'], 'record': record}
            except _Interrupted:
                return {'status': 'interrupted', 'label': payload['label']}
            except _Incomplete as exc:
                if attempt == ATTEMPTS:
                    return {'status': 'failed', 'label': payload['label'],
                            'error': f'{exc} after {ATTEMPTS} attempts'}
                say(f'warning: {exc}; running it again')
            except _RunFailed as exc:
                return {'status': 'failed', 'label': payload['label'], 'error': str(exc)}
    finally:
        stopper.close()
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        if old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
    raise AssertionError('unreachable')


def _attempt(payload: Mapping, say, stopper: _Stopper, attempt: int) -> dict:
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    head, domain = payload['head'], int(payload['domain'])
    duration, intention_at = payload['duration'], payload['intention_at']
    run_dir = Path(payload['run_dir'])
    if run_dir.exists():  # an unfinished run of an earlier attempt
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    bag = run_dir / 'bag'
    log_path = run_dir / 'launch.log'
    cmd = list(payload['cmd'])
    wall0 = time.monotonic()
    from exo_graph.runtime import DdsProfileError, init_rclpy
    try:
        init_rclpy(domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    except DdsProfileError as exc:
        raise _RunFailed(f'{head}: {exc}') from None
    try:
        used_domain = rclpy.get_default_context().get_domain_id()
        try:
            result = run_graph(cmd, duration=duration, intention_at=intention_at,
                               log_path=log_path, observer=OBSERVER, collect=False,
                               recorder=RECORDER_NODE, say=say)
        except DdsProfileError as exc:
            raise _RunFailed(f'{head}: {exc}') from None
    finally:
        rclpy.try_shutdown()
    if stopper.stopping:
        raise _Interrupted()
    if result.code != 0:
        raise _RunFailed(f'{head}: the graph exited with code {result.code} (see {log_path})')
    if not (bag / 'metadata.yaml').is_file():
        raise _RunFailed(f'{head}: no complete bag in {bag} (see {log_path})')
    if result.intention_sent_at is None:
        raise _RunFailed(f'{head}: the intention was never published (see {log_path})')
    steps = int(round(duration * 1000))
    gaps = bag_gaps(bag, steps)
    if gaps:
        raise _Incomplete(f'{head}: the bag lacks steps of {len(gaps)} topic(s), e.g. '
                          f'{gaps[0]} of {steps} (see {log_path})')
    total = time.monotonic() - wall0
    record = {**payload['settings'], 'label': payload['label'], 'command': cmd,
              'ros_domain_id': used_domain, 'env_ros_domain_id': os.environ['ROS_DOMAIN_ID'],
              'attempt': attempt, 'host': socket.gethostname(), 'pid': os.getpid(),
              'intention_sent_at_s': result.intention_sent_at,
              'switch_logged_s': switch_time_from_log(log_path),
              'sim_wall_s': result.wall_s, 'total_wall_s': total,
              'rtf': duration / result.wall_s if result.wall_s > 0 else None}
    tmp = run_dir / f'{RUN_FILE}.tmp'
    tmp.write_text(json.dumps(record, indent=2) + '\n', encoding='utf-8')
    os.replace(tmp, run_dir / RUN_FILE)
    return record


class _Hub:
    """The driver's actor: progress lines from the tasks, and the stop flag."""

    def __init__(self) -> None:
        self._lines: List[str] = []
        self._stop = False

    def say(self, line: str) -> None:
        self._lines.append(line)

    def drain(self) -> List[str]:
        lines, self._lines = self._lines, []
        return lines

    def stop(self) -> None:
        self._stop = True

    def stopped(self) -> bool:
        return self._stop


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------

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
    p.add_argument('--intention-at', type=float, default=None,
                   help='sim time of the "fast" intention (default 4; 0.5 with --quick)')
    p.add_argument('--quick', action='store_true',
                   help=f'a smoke run: {QUICK_DURATION:g} s runs, intention at '
                        f'{QUICK_INTENTION:g} s (an explicit --duration/--intention-at wins)')
    p.add_argument('--resume', action='store_true',
                   help='keep the finished runs of an existing DIR, run only the others')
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
    ns.intention_at = _number(ns.intention_at, QUICK_INTENTION if ns.quick else 4.0,
                              'intention-at')
    if ns.duration <= 0:
        raise StudyError(f'--duration {ns.duration:g}: expected > 0 s')
    if not 0 <= ns.intention_at < ns.duration:
        raise StudyError(f'--intention-at {ns.intention_at:g}: expected 0 <= t < --duration '
                         f'({ns.duration:g} s)')
    ns.controllers = parse_controllers(ns.controllers)
    ns.scenarios = parse_scenarios(ns.scenarios)
    ns.gain_sets = parse_gain_sets(ns.gain_sets)
    if ns.noise_seeds < 1:
        raise StudyError(f'--noise-seeds {ns.noise_seeds}: expected >= 1')
    if ns.workers < 1:
        raise StudyError(f'--workers {ns.workers}: expected >= 1')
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


def _say(text: str) -> None:
    print(f'{PROG}: {text}', file=sys.stderr, flush=True)


_SETTING_KEYS = ('spec', 'duration', 'intention_at', 'gains_sha256')


def _settings_of(record: Mapping) -> dict:
    return {k: record.get(k) for k in _SETTING_KEYS}


def _wanted(spec: RunSpec, ns) -> dict:
    key = (spec.scenario, spec.gain_set, spec.controller)
    return {'spec': asdict(spec), 'duration': ns.duration, 'intention_at': ns.intention_at,
            'gains_sha256': ns.gains_sha[key], 'gains_file': os.fspath(ns.gains[key])}


def _finished(run_dir: Path, spec: RunSpec, ns) -> Optional[dict]:
    """Return the run record of a finished run with these settings; None if not finished."""
    path = run_dir / RUN_FILE
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    want = _settings_of(_wanted(spec, ns))
    if _settings_of(record) != want:
        differ = [k for k in _SETTING_KEYS if record.get(k) != want[k]]
        raise StudyError(f'--resume: {run_dir} holds a run with other settings ({differ[0]}: '
                         f'{json.dumps(record.get(differ[0]))}); use another --out')
    if not (run_dir / 'bag' / 'metadata.yaml').is_file() or \
            bag_gaps(run_dir / 'bag', int(round(ns.duration * 1000))):
        return None
    return record


def _payload(i: int, n: int, spec: RunSpec, ns) -> dict:
    run_dir = ns.out / spec.label
    key = (spec.scenario, spec.gain_set, spec.controller)
    cmd = launch_command(controller=spec.controller, duration=ns.duration, observer=OBSERVER,
                         bag=run_dir / 'bag', scenario=spec.scenario, gains=ns.gains[key],
                         extra=spec.launch_args())
    return {'label': spec.label, 'head': f'run {i}/{n} {spec.label}', 'run_dir': str(run_dir),
            'cmd': [str(c) for c in cmd], 'duration': ns.duration,
            'intention_at': ns.intention_at, 'domain': ns.domains[spec.label],
            'settings': _wanted(spec, ns)}


def _fmt_eta(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f'{seconds // 60} min {seconds % 60:02d} s' if seconds >= 60 else f'{seconds} s'


def _run_on_ray(ns, todo: Sequence[RunSpec], n: int, records: Dict[str, dict]) -> None:
    """Run ``todo`` as Ray tasks, ``ns.workers`` at once; fills ``records``."""
    from exo_control.tune import TuneError, start_ray
    where = (f'the Ray cluster at {ns.address}' if ns.address else
             f'a local Ray instance with {ns.workers} worker(s)')
    _say(f'{len(todo)} run(s) to do on {where}')
    try:
        ray = start_ray(ns.workers, ns.address)
    except TuneError as exc:
        raise StudyError(str(exc)) from None
    index = {s.label: i for i, s in enumerate(ns.specs, 1)}
    pending: Dict[object, RunSpec] = {}
    hub = None
    try:
        hub = ray.remote(num_cpus=0)(_Hub).remote()
        task = ray.remote(num_cpus=1, max_retries=0)(run_task)
        queue = list(todo)
        failures: List[str] = []
        t0 = time.monotonic()
        done_here = 0

        def drain() -> None:
            for line in ray.get(hub.drain.remote()):
                _say(line)

        while queue or pending:
            while queue and not failures and len(pending) < ns.workers:
                spec = queue.pop(0)
                payload = _payload(index[spec.label], n, spec, ns)
                _say(f'{payload["head"]} ({spec.describe()}; ROS_DOMAIN_ID '
                     f'{payload["domain"]}): {" ".join(payload["cmd"])}')
                pending[task.remote(payload, hub)] = spec
            if failures and not pending:
                break
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            drain()
            for ref in ready:
                spec = pending.pop(ref)
                head = f'run {index[spec.label]}/{n} {spec.label}'
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    result = {'status': 'failed',
                              'error': f'{head}: the task failed: '
                                       f'{" ".join(str(exc).split())[:300]}'}
                if result['status'] != 'ok':
                    failures.append(result.get('error') or f'{head}: {result["status"]}')
                    continue
                record = records[spec.label] = result['record']
                done_here += 1
                rtf = 'n/a' if record['rtf'] is None else f'{record["rtf"]:.2f}'
                left = len(queue) + len(pending)
                eta = (time.monotonic() - t0) / done_here * left
                _say(f'{head}: done: {record["total_wall_s"]:.1f} s wall, real-time factor '
                     f'{rtf}, ROS_DOMAIN_ID {record["ros_domain_id"]}; {len(records)} of {n} '
                     f'run(s) done' + (f', about {_fmt_eta(eta)} left' if left else ''))
        if failures:
            raise _RunFailed(failures[0] + (f' (and {len(failures) - 1} more failed run(s))'
                                            if len(failures) > 1 else ''))
    except KeyboardInterrupt:
        if pending and hub is not None:
            _say(f'interrupted: stopping {len(pending)} running graph(s)')
            try:
                ray.get(hub.stop.remote(), timeout=10)
                ray.wait(list(pending), num_returns=len(pending), timeout=STOP_WAIT_S)
                for line in ray.get(hub.drain.remote(), timeout=10):
                    _say(line)
            except Exception as exc:  # noqa: BLE001 - best effort while stopping
                _say(f'while stopping: {" ".join(str(exc).split())[:200]}')
        raise
    finally:
        ray.shutdown()


def _report(out: Path, bags: Sequence[Tuple[Path, str]]) -> dict:
    from exo_bringup import report
    args = [f'{path}={label}' for path, label in bags] + ['--out', str(out), '--overwrite',
                                                          '--quiet']
    _say(f'report over {len(bags)} bag(s) into {out}')
    code = report.main(args)
    if code != 0:
        raise _RunFailed(f'the report into {out} failed with exit code {code}')
    return json.loads((out / 'metrics.json').read_text(encoding='utf-8'))


_CAPTIONS = {
    'fig6': 'Left ankle path in the sagittal plane and left-leg joint references (Fig. 6 '
            'counterpart).',
    'fig7': 'Left-leg joint tracking errors and torques (Fig. 7 counterpart).',
    'fig8': 'Left-leg errors, torques and switching gain E_hat: adaptive (MFANFTSMC) vs '
            'constant (NFTSMC) (Fig. 8 counterpart).',
    'fig9': 'Ankle position error per D-H axis, both feet, with a zoom around the switch '
            '(Fig. 9 counterpart).',
}


def figure_groups(specs: Sequence[RunSpec]) -> List[Tuple[str, str]]:
    """
    Return the (scenario, gain set) groups whose nominal runs get a figure report.

    The robustness group (the main figures) and ``paper``/``table3`` when planned.
    """
    scenarios = list(dict.fromkeys(s.scenario for s in specs))
    gain_sets = list(dict.fromkeys(s.gain_set for s in specs))
    groups = [robustness_group(scenarios, gain_sets)]
    if ('paper', 'table3') not in groups and any(s.group == ('paper', 'table3') for s in specs):
        groups.append(('paper', 'table3'))
    return groups


def _figure_sets(out: Path, groups: Sequence[Tuple[str, str]]
                 ) -> List[Tuple[Path, str, str, str]]:
    """(source PNG, name in docs/figures, name, caption) of the figures to link."""
    sets = []
    for s, g in groups:
        for f in FIGURES:
            sets.append((out / f'report_{s}_{g}' / f'{f}.png', f'{s}_{g}_{f}.png',
                         f'{s}_{g}_{f}', f'{f}, {s} scenario, {g} gains, nominal runs: '
                                         f'{_CAPTIONS[f]}'))
    return [x for x in sets if x[0].is_file()]


def _links(md: Path) -> List[Path]:
    """Return the resolved targets of the image and link references of a markdown file."""
    import re
    try:
        text = md.read_text(encoding='utf-8')
    except OSError:
        return []
    return [(md.parent / t).resolve() for t in re.findall(r'\]\(([^)\s]+)\)', text)
            if '://' not in t]


def _drop_legacy_figures(fig_dir: Path, pages: Sequence[Path]) -> List[str]:
    """Delete the old study's figure copies in ``fig_dir`` that none of ``pages`` links."""
    linked = {p for page in pages for p in _links(page)}
    dropped = []
    for name in LEGACY_FIGURES:
        path = fig_dir / name
        if path.is_file() and path.resolve() not in linked:
            path.unlink()
            dropped.append(name)
    return dropped


def _command_text(args: Optional[Sequence[str]]) -> str:
    argv = list(sys.argv[1:] if args is None else args)
    keep, skip = [], False
    for a in argv:  # the output locations do not belong in the published command
        if skip:
            skip = False
            continue
        if a in ('--readme', '--docs', '--resume'):
            skip = a != '--resume'
            continue
        if a.startswith(('--readme=', '--docs=')):
            continue
        keep.append(a)
    return ' '.join(['ros2 run exo_bringup study'] + keep)


def _runs_date(out: Path, specs: Sequence[RunSpec]) -> str:
    """When the last run finished (its run.json), UTC: re-rendering keeps the date."""
    last = max((out / s.label / RUN_FILE).stat().st_mtime for s in specs)
    return 'runs finished ' + datetime.fromtimestamp(last, timezone.utc).strftime(
        '%Y-%m-%d %H:%M UTC')


def _run(ns, args) -> int:
    from exo_description.scenario import load_scenario
    specs = ns.specs
    ns.out.mkdir(parents=True, exist_ok=True)
    records: Dict[str, dict] = {}
    todo = []
    for spec in specs:
        record = _finished(ns.out / spec.label, spec, ns) if ns.resume else None
        if record is not None:
            records[spec.label] = record
            continue
        run_dir = ns.out / spec.label
        foreign = sorted(set(os.listdir(run_dir)) - RUN_ENTRIES) if run_dir.is_dir() else []
        if foreign or (run_dir.exists() and not run_dir.is_dir()):
            raise StudyError(f'--out {ns.out}: {run_dir} is not an unfinished run of the study'
                             f'{f" (holds {foreign[0]})" if foreign else ""}; move it away')
        todo.append(spec)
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
            'command': _command_text(args),
            'date': _runs_date(ns.out, specs),
            'scenarios': {s: load_scenario(s).description for s in ns.scenarios},
            'wall': {lb: (r.get('total_wall_s'), r.get('rtf')) for lb, r in records.items()}}
    figs = _figure_sets(ns.out, groups)
    title = 'Comparison study: results'
    text = render_results(doc, specs, meta, level=2, title=title,
                          figures=[(os.path.relpath(src, ns.out), name, cap)
                                   for src, _, name, cap in figs])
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
        old = ns.readme.read_text(encoding='utf-8')
        ns.readme.write_text(replace_section(old, section, str(ns.readme)), encoding='utf-8')
        written.append(f'{ns.readme} (section between the results markers)')
        _drop_legacy_figures(fig_dir, [ns.readme, fig_dir.parent / RESULTS_FILE])
    print(f'{PROG}: wrote {", ".join(written)}')
    return 0


@quiet_when_stdout_closed
def main(args=None) -> int:
    """Entry point of ``study``; returns the exit code."""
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

"""
The study's Markdown and figures: the results from the report's ``metrics.json``.

The results page and README section (:func:`render_results`, :func:`replace_section`), the
figure groups with their captions, and the removal of earlier versions' figure copies.
"""

from __future__ import annotations

from datetime import datetime, timezone
import math
from pathlib import Path
import statistics
import sys
from types import SimpleNamespace
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from exo_bringup.study.plan import (GAIN_SET_TEXT, NOISE_STD, robustness_group, RUN_FILE,
                                    RunSpec, StudyError)

__all__ = ['render_results', 'replace_section', 'claim_verdict', 'figure_groups', 'foot_max',
           'limit_slow_s', 'limit_fraction', 'mean_std', 'MARKER_BEGIN', 'MARKER_END']

#: The two controllers of the paper's comparison (MFANFTSMC against MFC).
PAPER_PAIR = ('mfanftsmc', 'mfc')
#: The other laws, compared with MFC in the same scenario and gain set.
OTHER_LAWS = ('nftsmc', 'tde2')
MARKER_BEGIN = '<!-- results:begin -->'
MARKER_END = '<!-- results:end -->'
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
AXES_XYZ = ((0, 'x'), (1, 'y'), (2, 'z'))
SIDES = ('left', 'right')
FOOT_AXES = tuple((side, a, name) for side in SIDES for a, name in AXES_YZ)
FOOT_AXES_XYZ = tuple((side, a, name) for side in SIDES for a, name in AXES_XYZ)
#: The scenarios of the payoff question, in order of disturbance.
PAYOFF_SCENARIOS = ('rehab', 'rehab_device', 'rehab_spastic')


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


def max_ankle_error(bag: Mapping) -> Optional[float]:
    """Max |ankle error| (m) over both feet and the three D-H axes (the tuner's measure)."""
    values = [v for foot in bag.get('feet', {}).values() for v in foot['max_abs_m']]
    return max(values) if values else None


def tde_error_rms(bag: Mapping) -> Optional[float]:
    """Mean over the joints of the TDE error's rms (N m); None when the report has none."""
    values = [j.get('tde_error') for j in bag['joints'].values()]
    if not values or any(v is None for v in values):
        return None
    return float(sum(v['rms_Nm'] for v in values) / len(values))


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
                    _other_laws_section, _payoff_section, _robustness_section,
                    _figures_section):
        out += section(ctx)
    return '\n'.join(out).rstrip('\n') + '\n'


def _how_section(ctx) -> List[str]:
    """How the runs were made: the generator, scenarios, gain sets, robustness cases."""
    out: List[str] = []
    if ctx.meta.get('intention_at') is not None:
        switch = (f'a real `fast` message on `/gait/intention` at sim t = '
                  f'{ctx.meta["intention_at"]:g} s (Ts below is the switch the gait then '
                  'scheduled, from `/gait/mode`)')
    else:
        switch = (f'the switch scheduled at exactly Ts = {ctx.meta["switch_at"]:g} s (the '
                  "launch's `switch_at`: the Ts the tuner tunes at)")
    out += [
        f'Generated by `{ctx.meta["command"]}` ({ctx.meta["date"]}). Each run is one law on the '
        'lockstep ROS graph (its own ROS domain, run as a Ray task): '
        f'{ctx.meta["duration"]:g} s of sim time, slow gait, {switch}, every topic recorded to '
        'an MCAP bag and analysed by `report` (every number below is from its `metrics.json`). '
        'Ankle errors are FK(q) - FK(q_d) in the D-H base frame (x lateral, y vertical, z '
        "forward), of the plant's true state (with a device, the controllers read its "
        'encoders instead); joint errors e = q_d - q.', '']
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
            'Max ankle error per foot and axis; the TDE estimation error (the lumped term the '
            "law's model needed at each step, from the plant's true next state, minus its "
            'estimate, as a torque: rms, mean over the 10 joints); time at the torque limit in '
            'slow mode (before Ts), summed over the 10 actuated joints; fraction of all samples '
            'of all joints at the limit (|tau| >= 99.9 % of the limit: hip and knee 120 N m, '
            'ankle 80 N m).', '']
    for group in ctx.groups:
        members = [r for r in ctx.runs if r.group == group]
        out += [f'{ctx.h}# {_group_name(group)}', '',
                '| run | law | Ts (s) | left x (mm) | left y (mm) | left z (mm) | right x (mm) '
                '| right y (mm) | right z (mm) | TDE error rms (N m) | at limit, slow mode (s) '
                '| at limit, all (%) | wall (s) | RTF |',
                '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
        for r in members:
            m = ctx.bags[r.label]
            ts = m['switch']['time_s']
            wall, rtf = ctx.meta['wall'].get(r.label, (None, None))
            slow, frac = limit_slow_s(m), limit_fraction(m)
            cells = [r.label, r.controller, '–' if ts is None else f'{ts:.3f}']
            cells += [_mm(foot_max(m, side, a)) for side, a, _ in FOOT_AXES_XYZ]
            cells += [_g3(tde_error_rms(m))]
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


def _payoff_section(ctx) -> List[str]:
    """Every law on rehab and the device scenarios: own gains, rehab's gains, TDE error."""
    rows = [(s, g) for s in PAYOFF_SCENARIOS for g in ('tuned', 'rehab-tuned')
            if (s, g) in ctx.groups]
    if len({s for s, _ in rows}) < 2:
        return []
    laws = [c for c in ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')
            if any(((s, g), c) in ctx.nominal for s, g in rows)]
    out = [f'{ctx.h} When does the adaptive sliding term pay off?', '',
           'Max ankle error (both feet, x, y and z: what the tuner minimises) of every law on '
           'the nominal plant and on the emulated device (`rehab_device`) and the device with a '
           "spastic wearer (`rehab_spastic`), each with its own tuned gains and with rehab's "
           '(no retuning); in brackets the ratio to MFC in the same row; then the mean TDE '
           'error rms (N m) and the seconds at the torque limit in slow mode.', '',
           '| scenario, gains | ' + ' | '.join(f'{c} (mm)' for c in laws) + ' | '
           + ' | '.join(f'{c} TDE error (N m)' for c in laws) + ' | '
           + ' | '.join(f'{c} at limit, slow (s)' for c in laws) + ' |',
           '|---|' + '---|' * (3 * len(laws))]
    for group in rows:
        labels = {c: ctx.nominal.get((group, c)) for c in laws}
        bags = {c: ctx.bags[lb] if lb else None for c, lb in labels.items()}
        mfc = max_ankle_error(bags['mfc']) if bags.get('mfc') else None
        errs = []
        for c in laws:
            err = max_ankle_error(bags[c]) if bags[c] else None
            ratio = _ratio(err, mfc) if c != 'mfc' else None
            errs.append(_mm(err) + ('' if ratio is None else f' ({ratio:.2f})'))
        tde = [_g3(tde_error_rms(bags[c])) if bags[c] else '–' for c in laws]
        slow = [('–' if bags[c] is None or limit_slow_s(bags[c]) is None
                 else f'{limit_slow_s(bags[c]):.3f}') for c in laws]
        out.append(_row([_group_name(group)] + errs + tde + slow))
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
# Figures, links and the published command
# ----------------------------------------------------------------------------------------------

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

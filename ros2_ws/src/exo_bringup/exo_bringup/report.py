"""
``report BAG[=LABEL]... --out DIR``: metrics, figures and an HTML page from the project's bags.

Reads MCAP bags written through :mod:`exo_bag` (the in-process ``experiment`` or the
graph's recorder) and writes into ``DIR``:

* ``metrics.json``: per bag the joint metrics (max and RMS ``|e|``, max ``|tau|``, torque total
  variation per second, time at the torque limit), the ankle position error per D-H axis of both
  feet (``FK(q) - FK(q_d)``), the mode switch, duration and sample count (all through
  :mod:`exo_control.metrics`); with several bags, ratios of each bag's metrics to the first's;
* ``fig6.png`` .. ``fig9.png`` (see :mod:`exo_bringup.figures`);
* ``report.html``: one self-contained page (relative image links, plain CSS).

Where the numbers come from: the rows of ``/<joint>/controller_state`` (the controllers' step
records, :data:`exo_control.laws.FIELDS`), put on the sim-time axis of the state each answers.
In an ``exo_msgs/msg/ControllerState`` that is its ``header.stamp``. A bag written before
exo_msgs has ``std_msgs/msg/Float64MultiArray`` rows without a stamp: it is then taken from the
joint's ``/<joint>/effort_command`` (published just before the controller_state of the same
step: paired by publish time), or, when that pairing is not possible, from the latest
``/joint_states`` received before the row (log time). The samples common to all joints are
kept (needed for the feet). The switch time is read from ``/gait/mode``: an
``exo_msgs/msg/GaitMode`` carries it (``switch_time`` = Ts, ``transient_end`` = Ts + T0); in an
old bag's ``std_msgs/msg/String`` modes, ``transition`` starts at ``Ts`` and ``fast`` at
``Ts + T0``, mapped to sim time through ``/clock`` (to within one clock period). Without that
topic it is reported as unknown (null), never guessed from ``q_d``, unless ``--switch-at``
gives it.

Exit codes: 0 when the metrics were written (a figure whose topics a bag lacks is skipped with a
message); 2 for a usage error, an unreadable bag or a bag of another robot or controller layout
(one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from functools import reduce
import html
import json
import math
import os
from pathlib import Path
import sys
import time
from types import SimpleNamespace
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from exo_bringup import figures
from exo_bringup.figures import AXES, FIGURES, Series, Switch
from exo_description.model import ACTUATED_JOINTS, ACTUATED_LEG_JOINTS, ALL_JOINTS, SIDES
from exo_graph.contract import (CLOCK_TOPIC, CLOCK_TYPE, controller_state_topic,
                                CONTROLLER_STATE_TYPE, effort_command_topic, EFFORT_COMMAND_TYPE,
                                gain_changes_topic, GAIN_CHANGES_TYPE, JOINT_STATES_TOPIC,
                                JOINT_STATES_TYPE,
                                LEGACY_CONTROLLER_STATE_TYPE, LEGACY_MODE_TYPE, MODE_TOPIC,
                                MODE_TYPE, MODES, TRUE_JOINT_STATES_TOPIC, TRUE_JOINT_STATES_TYPE)
from exo_graph.runtime import quiet_when_stdout_closed
from exo_graph.stamps import stamp_ns_of

__all__ = ['ReportError', 'Run', 'main', 'parse_bag_arg', 'default_label', 'parse_zoom',
           'pair_stamps', 'stamps_from_log', 'align', 'switch_from_modes',
           'switch_from_gait_modes', 'ratio',
           'ratios', 'read_run', 'bag_metrics', 'render_html']

PROG = 'report'
METRICS_FILE = 'metrics.json'
HTML_FILE = 'report.html'
#: Every file the report writes (an existing one is only replaced with --overwrite).
REPORT_FILES: Tuple[str, ...] = (METRICS_FILE, HTML_FILE) + tuple(f'{f}.png' for f in FIGURES)

#: Progress lines per bag while reading.
PROGRESS_STEPS = 10

_SWITCH_UNKNOWN = ('no /gait/mode topic in the bag: the switch time is unknown (it is not '
                   'inferred from q_d, which is not reliable); give --switch-at to mark it')


class ReportError(Exception):
    """A usage error or an unusable bag; the message is one line (exit code 2)."""


def _field_names() -> Tuple[str, ...]:
    from exo_control.laws import FIELDS
    return FIELDS


# ----------------------------------------------------------------------------------------------
# Arguments
# ----------------------------------------------------------------------------------------------

def parse_bag_arg(arg: str) -> Tuple[str, Optional[str]]:
    """
    Split ``BAG[=LABEL]`` into (path, label or None).

    An argument that names an existing path is a path even if it contains ``=``.
    """
    if os.path.exists(arg) or '=' not in arg:
        return arg, None
    path, label = arg.rsplit('=', 1)
    if not path:
        raise ReportError(f'bag argument {arg!r}: empty path before "="')
    if not label.strip():
        raise ReportError(f'bag argument {arg!r}: empty label after "="')
    return path, label.strip()


def default_label(path: str) -> str:
    """Return the bag folder's name, a bare file's stem; for ``DIR/run.mcap`` DIR's name."""
    p = Path(os.path.abspath(path))
    if p.is_dir() or p.suffix != '.mcap':
        return p.name
    if p.stem == 'run' and p.parent.name:
        return p.parent.name
    return p.stem


def parse_zoom(text: str) -> Tuple[float, float]:
    """``T0:T1`` (sim seconds, T1 > T0) -> (T0, T1)."""
    parts = text.split(':')
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ReportError(f'--zoom {text!r}: expected T0:T1 in seconds, e.g. 3.8:5.5') from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise ReportError(f'--zoom {text!r}: expected finite T0 < T1')
    return lo, hi


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``report: error: ...``, exit code 2)."""

    def error(self, message):
        raise ReportError(message)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description='Turn exoskeleton MCAP bags into metrics.json, figures (fig6-fig9, '
                    "counterparts of the paper's) and report.html.")
    parser.add_argument('bags', nargs='+', metavar='BAG[=LABEL]',
                        help='bag folder or .mcap file, optionally =LABEL (legend and '
                             'metrics key; default: the folder name, or the stem of the file; '
                             'DIR for DIR/run.mcap). The first bag is the reference of ratios.')
    parser.add_argument('--out', required=True, metavar='DIR', help='output directory')
    parser.add_argument('--label', action='append', default=[], metavar='NAME',
                        help='label of the next bag (repeat, in bag order)')
    parser.add_argument('--zoom', default=None, metavar='T0:T1',
                        help='zoom window of fig9, sim seconds (default: around the switch)')
    parser.add_argument('--switch-at', type=float, default=None, metavar='TS',
                        help='switch time for bags without /gait/mode (sim s)')
    parser.add_argument('--transient', type=float, default=None, metavar='T0',
                        help='transient length with --switch-at (default: the gait YAML)')
    parser.add_argument('--gains', default=None, metavar='FILE',
                        help='controller gains YAML for the torque limits (default: '
                             "exo_control's controllers.yaml)")
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the report files of an existing DIR')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    return parser


def _labelled_bags(bag_args: Sequence[str], labels: Sequence[str]) -> List[Tuple[str, str]]:
    pairs = [parse_bag_arg(a) for a in bag_args]
    if len(labels) > len(pairs):
        raise ReportError(f'--label given {len(labels)} times for {len(pairs)} bag(s)')
    out = []
    for i, (path, label) in enumerate(pairs):
        if i < len(labels):
            if label is not None:
                raise ReportError(f'bag {path}: labelled twice ({label!r} and --label '
                                  f'{labels[i]!r})')
            label = labels[i].strip()
            if not label:
                raise ReportError(f'--label {labels[i]!r}: empty label')
        out.append((path, label if label is not None else default_label(path)))
    seen = {}
    for path, label in out:
        if label in seen:
            raise ReportError(f'bags {seen[label]} and {path} have the same label {label!r}: '
                              f'give BAG=LABEL or --label')
        seen[label] = path
    return out


def _check_out(out: str, overwrite: bool) -> Path:
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ReportError(f'--out {out}: exists and is not a directory')
    if path.is_dir() and not overwrite:
        existing = [name for name in REPORT_FILES if (path / name).exists()]
        if existing:
            raise ReportError(f'--out {out}: already holds {existing[0]} (use --overwrite to '
                              f'replace the report)')
    return path


# ----------------------------------------------------------------------------------------------
# Analysis core (numpy only)
# ----------------------------------------------------------------------------------------------

def pair_stamps(cs_publish: np.ndarray, cmd_publish: np.ndarray,
                cmd_stamp: np.ndarray) -> Optional[np.ndarray]:
    """
    Stamps of controller_state rows from their joint's effort commands, by publish time.

    Each controller_state is published right after the effort command of the same step, so its
    partner is the command with the latest publish time not after its own.

    Parameters
    ----------
    cs_publish : array_like of int, shape (N,)
        Publish times of the controller_state messages, ns.
    cmd_publish, cmd_stamp : array_like of int, shape (M,)
        Publish times and header stamps of the effort_command messages, ns.

    Returns
    -------
    numpy.ndarray of int64, shape (N,), or None
        The stamps; None when the pairing is not one-to-one (no command before a row, or two
        rows on one command: publish times are missing or coarse).

    """
    cs_publish = np.asarray(cs_publish, dtype=np.int64)
    cmd_publish = np.asarray(cmd_publish, dtype=np.int64)
    cmd_stamp = np.asarray(cmd_stamp, dtype=np.int64)
    if cs_publish.size == 0 or cmd_publish.size == 0:
        return None
    order = np.argsort(cmd_publish, kind='stable')
    idx = np.searchsorted(cmd_publish[order], cs_publish, side='right') - 1
    if np.any(idx < 0) or np.unique(idx).size != idx.size:
        return None
    return cmd_stamp[order][idx]


def stamps_from_log(log: np.ndarray, ref_log: np.ndarray, ref_stamp: np.ndarray) -> np.ndarray:
    """
    Stamp of the latest reference message received at or before each log time.

    Parameters
    ----------
    log : array_like of int, shape (N,)
        Log times to map, ns.
    ref_log, ref_stamp : array_like of int, shape (M,)
        Log times and stamps of the reference messages (``/joint_states`` or ``/clock``).

    Returns
    -------
    numpy.ndarray of int64, shape (N,)
        Stamps; -1 where no reference message came before.

    """
    log = np.asarray(log, dtype=np.int64)
    ref_log = np.asarray(ref_log, dtype=np.int64)
    ref_stamp = np.asarray(ref_stamp, dtype=np.int64)
    if ref_log.size == 0:
        return np.full(log.shape, -1, dtype=np.int64)
    order = np.argsort(ref_log, kind='stable')
    idx = np.searchsorted(ref_log[order], log, side='right') - 1
    out = ref_stamp[order][np.clip(idx, 0, None)]
    out[idx < 0] = -1
    return out


def align(stamps: Mapping[str, np.ndarray], rows: Mapping[str, np.ndarray]
          ) -> Tuple[np.ndarray, Dict[str, np.ndarray], Dict[str, int]]:
    """
    Rows of all joints on their common stamps.

    A stamp seen twice for one joint keeps the later row; negative stamps are dropped.

    Parameters
    ----------
    stamps : mapping
        Joint -> stamps (ns) of its rows, shape (N_j,).
    rows : mapping
        Joint -> rows, shape (N_j, F).

    Returns
    -------
    (numpy.ndarray, dict, dict)
        The sorted common stamps (K,), joint -> rows (K, F) and joint -> number of its rows
        left out.

    """
    unique = {}
    for joint, s in stamps.items():
        s = np.asarray(s, dtype=np.int64)
        rev = s[::-1]
        u, first_in_rev = np.unique(rev, return_index=True)
        last = s.size - 1 - first_in_rev
        keep = u >= 0
        unique[joint] = (u[keep], last[keep])
    common = reduce(np.intersect1d, [u for u, _ in unique.values()])
    aligned, dropped = {}, {}
    for joint, (u, last) in unique.items():
        pick = last[np.searchsorted(u, common)]
        aligned[joint] = np.asarray(rows[joint])[pick]
        dropped[joint] = int(len(stamps[joint]) - common.size)
    return common, aligned, dropped


def switch_from_modes(times_s: Sequence[float], modes: Sequence[str]
                      ) -> Tuple[Optional[Switch], str]:
    """
    Return the mode switch from the ``/gait/mode`` messages (in time order).

    ``Ts`` is the time of the first ``transition`` after ``slow``, ``Ts + T0`` the first
    ``fast`` after it (T0 None if the bag ends before). A ``fast`` right after ``slow`` gives
    ``T0 = 0``. A bag that starts after the switch gives None.

    Returns
    -------
    (Switch or None, str)
        The switch and a note saying how it was found or why not.

    """
    seq = [(float(t), m) for t, m in zip(times_s, modes) if m in MODES]
    if not seq:
        return None, '/gait/mode holds no slow/transition/fast message: switch unknown'
    if seq[0][1] != 'slow':
        return None, (f'/gait/mode starts in mode {seq[0][1]!r}: the switch happened before '
                      f'the bag; switch unknown')
    ts = None
    for k, (t, mode) in enumerate(seq):
        if mode == 'transition':
            ts = t
            for t2, mode2 in seq[k + 1:]:
                if mode2 == 'fast':
                    return Switch(ts, t2 - ts, MODE_TOPIC), \
                        ('Ts and Ts+T0 from /gait/mode: sim time of the /clock each mode '
                         'message answered (to within one clock period)')
            return Switch(ts, None, MODE_TOPIC), \
                'Ts from /gait/mode; the bag ends before the fast mode (T0 unknown)'
        if mode == 'fast':
            return Switch(t, 0.0, MODE_TOPIC), \
                '/gait/mode went from slow to fast directly: T0 = 0'
    return None, 'no switch: /gait/mode stayed slow'


def switch_from_gait_modes(switch_times: Sequence[float], transient_ends: Sequence[float]
                           ) -> Tuple[Optional[Switch], str]:
    """
    Return the mode switch from ``exo_msgs/msg/GaitMode`` messages (in time order).

    The newest message with a switch scheduled (``switch_time`` not NaN) gives ``Ts`` and
    ``T0 = transient_end - switch_time``, exactly as the gait node held them (no /clock
    mapping). All NaN: no switch was scheduled during the bag.
    """
    for ts, te in zip(reversed(switch_times), reversed(transient_ends)):
        if math.isfinite(ts):
            t0 = te - ts if math.isfinite(te) else None
            return Switch(float(ts), t0, MODE_TOPIC), \
                'Ts and Ts+T0 from /gait/mode (GaitMode switch_time and transient_end)'
    return None, 'no switch: /gait/mode never had a switch scheduled'


def ratio(value, reference) -> Optional[float]:
    """``value / reference``; None when either is missing or no number, or the reference is 0."""
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool)
               for x in (value, reference)):
        return None
    if reference == 0 or not math.isfinite(reference) or not math.isfinite(value):
        return None
    return float(value) / float(reference)


def ratios(first: Mapping, other: Mapping) -> dict:
    """
    Ratios of one bag's metrics to the reference bag's (joints and feet present in both).

    Returns
    -------
    dict
        ``{"joints": {joint: {metric: ratio}}, "feet": {side: {"max_abs_m": [x, y, z],
        "rms_m": [x, y, z]}}}``.

    """
    joints = {}
    for joint, ref in first.get('joints', {}).items():
        mine = other.get('joints', {}).get(joint)
        if mine is None:
            continue
        row = {}
        for k, v in ref.items():
            if isinstance(v, Mapping):  # a group of metrics (tde_error: rms_Nm, max_Nm)
                theirs = mine.get(k) if isinstance(mine.get(k), Mapping) else {}
                row[k] = {m: ratio(theirs.get(m), x) for m, x in v.items()}
            elif v is None or isinstance(v, (int, float)) and not isinstance(v, bool):
                row[k] = ratio(mine.get(k), v)
        joints[joint] = row
    feet = {}
    for side, ref in first.get('feet', {}).items():
        mine = other.get('feet', {}).get(side)
        if mine is None:
            continue
        feet[side] = {k: [ratio(a, b) for a, b in zip(mine[k], ref[k])] for k in ref}
    return {'joints': joints, 'feet': feet}


# ----------------------------------------------------------------------------------------------
# Reading a bag
# ----------------------------------------------------------------------------------------------

@dataclass
class Run:
    """
    One bag, read and aligned.

    Attributes
    ----------
    label, path : str
    stamps : numpy.ndarray of int64, shape (N,)
        Sim-time stamps of the samples, ns.
    records : dict
        Joint -> rows (N, 11) of its controller_state.
    dt : float
        Sample time, s (median stamp step).
    messages : int
        Messages in the bag.
    switch : Switch or None
    switch_note : str
    missing_topics : list of str
        Controller topics of actuated joints the bag lacks.
    dropped : dict
        Joint -> rows left out by the alignment.
    timing : str
        How rows were put on the time axis.
    notes : list of str
    custom_data : dict
        The bag's rosbag2 ``custom_data`` (``scenario``, ``controller``, ``gains_file`` of the
        run).
    true_q, true_qdot : numpy.ndarray, shape (N, 12), or None
        The plant's true state at each sample (``ALL_JOINTS`` order): from
        ``/sim/true_joint_states`` when the bag has it (the controllers read a device or noise),
        else from ``/joint_states`` (then the truth itself); None when neither covers every
        sample.
    truth_topic : str or None
        Where ``true_q`` came from.
    gain_changes : dict
        Joint -> ``[(sample, {parameter: value}), ...]``: the live gain changes the bag records
        (``/<joint>/gain_changes``), each at the index of the first sample the new gains
        answered, in sample order (parameter names as the node's: ``gain_kp``).

    """

    label: str
    path: str
    stamps: np.ndarray
    records: Dict[str, np.ndarray]
    dt: float
    messages: int
    switch: Optional[Switch]
    switch_note: str
    missing_topics: List[str] = field(default_factory=list)
    dropped: Dict[str, int] = field(default_factory=dict)
    timing: str = ''
    notes: List[str] = field(default_factory=list)
    custom_data: Dict[str, str] = field(default_factory=dict)
    true_q: Optional[np.ndarray] = None
    true_qdot: Optional[np.ndarray] = None
    truth_topic: Optional[str] = None
    gain_changes: Dict[str, List[Tuple[int, Dict[str, float]]]] = field(default_factory=dict)

    @property
    def scenario(self) -> Optional[str]:
        """Return the run's scenario from the bag's metadata (None when the bag does not say)."""
        return self.custom_data.get('scenario')

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self.stamps / 1e9


def _check_names(path: str, names: Tuple[str, ...]) -> None:
    missing = [j for j in ALL_JOINTS if j not in names]
    if missing:
        shown = ', '.join(missing[:3]) + (', ...' if len(missing) > 3 else '')
        raise ReportError(f'{path}: /joint_states has no {shown} (joints {", ".join(names[:4])}'
                          f'{", ..." if len(names) > 4 else ""}): a bag of another robot')


def _check_layout(path: str, topic: str, msg, label: str, width: int) -> None:
    dims = msg.layout.dim
    got = dims[0].label if len(dims) else '(no layout)'
    if got != label:
        raise ReportError(f'{path}: {topic}: layout label {got!r} is not {label!r}: a bag of '
                          f'another robot/controller layout')
    if len(msg.data) != width:
        raise ReportError(f'{path}: {topic}: {len(msg.data)} values instead of {width}: a bag '
                          f'of another robot/controller layout')


class _Progress:

    def __init__(self, path: str, total: int, quiet: bool):
        self.path, self.total, self.quiet = path, total, quiet
        self.step = max(1, total // PROGRESS_STEPS)
        self.next = 0
        self.last = None

    def __call__(self, n: int) -> None:
        if self.quiet or n == self.last or (n < self.next and n != self.total):
            return
        self.next = n + self.step
        self.last = n
        print(f'{PROG}: reading {self.path} ({n}/{self.total} messages)', file=sys.stderr,
              flush=True)


def read_run(path: str, label: str, *, quiet: bool = False, switch_at: Optional[float] = None,
             transient: Optional[float] = None) -> Run:
    """
    Read one bag into a :class:`Run`.

    Parameters
    ----------
    path : str
        Bag folder or ``.mcap`` file.
    label : str
        The run's name in the report.
    quiet : bool
        No progress lines on stderr.
    switch_at, transient : float, optional
        Switch time and transient for a bag without ``/gait/mode``.

    Raises
    ------
    ReportError
        Unreadable bag (missing, not MCAP, truncated, not ros2), a bag of another robot (no
        ``/joint_states`` with this robot's joints) or controller layout, or a bag without any
        actuated joint's controller_state (no metrics).

    """
    from exo_bag import BagError, open_bag
    try:
        bag = open_bag(path)
    except BagError as exc:
        raise ReportError(str(exc)) from None
    try:
        with bag:
            return _read(bag, path, label, quiet, switch_at, transient)
    except BagError as exc:
        raise ReportError(str(exc)) from None


def _read(bag, path, label, quiet, switch_at, transient) -> Run:
    """Read one opened bag: select the topics, check them, collect, align, find the switch."""
    from exo_control.messages import CONTROLLER_STATE_LABEL
    width = len(_field_names())
    notes: List[str] = []
    sel = _select_topics(bag, path, notes)
    decode = _Decoder(bag, path)
    _check_first_messages(bag, path, sel, decode, CONTROLLER_STATE_LABEL, width)

    wall0 = time.perf_counter()
    raw = _collect(bag, path, sel, decode, CONTROLLER_STATE_LABEL, width, quiet, notes)
    common, records, dropped, dt, timing = _time_axis(path, sel, raw)
    true_q, true_qdot, truth_topic = _truth(raw, common, notes)
    gain_changes = _gain_changes(raw.gain_events, common, notes)
    switch, switch_note = _switch_of(sel, raw, common, notes, switch_at, transient)
    if not quiet:
        print(f'{PROG}: {label}: {common.size} samples of {dt * 1e3:.3g} ms, '
              f'{common[0] / 1e9:.3f}-{common[-1] / 1e9:.3f} s, read in '
              f'{time.perf_counter() - wall0:.1f} s', file=sys.stderr, flush=True)
    return Run(label=label, path=path, stamps=common, records=records, dt=dt,
               messages=bag.message_count,
               switch=switch, switch_note=switch_note, missing_topics=sel.missing,
               dropped={j: d for j, d in dropped.items() if d}, timing=timing, notes=notes,
               custom_data=dict(bag.custom_data), true_q=true_q, true_qdot=true_qdot,
               truth_topic=truth_topic, gain_changes=gain_changes)


def _select_topics(bag, path, notes: List[str]) -> SimpleNamespace:
    """Return the topics to read: controller_state (required), effort_command, mode and clock."""
    topics = bag.topics
    js = topics.get(JOINT_STATES_TOPIC)
    if js is None or js.count == 0:
        raise ReportError(f'{path}: no /joint_states messages: not a bag of this exoskeleton')
    if js.type != JOINT_STATES_TYPE:
        raise ReportError(f'{path}: /joint_states has type {js.type}, not {JOINT_STATES_TYPE}: '
                          f'a bag of another robot')
    cs_topic = {}
    typed_cs = set()  # the exo_msgs/msg/ControllerState topics (the others: old bags)
    missing = []
    for joint in ACTUATED_JOINTS:
        topic = controller_state_topic(joint)
        info = topics.get(topic)
        if info is None or info.count == 0:
            missing.append(topic)
            continue
        if info.type not in (CONTROLLER_STATE_TYPE, LEGACY_CONTROLLER_STATE_TYPE):
            raise ReportError(f'{path}: {topic} has type {info.type}, not '
                              f'{CONTROLLER_STATE_TYPE} (or {LEGACY_CONTROLLER_STATE_TYPE} of '
                              f'an old bag): a bag of another robot/controller layout')
        cs_topic[topic] = joint
        if info.type == CONTROLLER_STATE_TYPE:
            typed_cs.add(topic)
    if not cs_topic:
        raise ReportError(f'{path}: no /<joint>/controller_state topic of any actuated joint '
                          f'(e.g. {controller_state_topic(ACTUATED_JOINTS[0])}): no metrics '
                          f'can be computed')
    cmd_topic = {}
    for joint in cs_topic.values():
        topic = effort_command_topic(joint)
        info = topics.get(topic)
        if info is not None and info.count and info.type == EFFORT_COMMAND_TYPE:
            cmd_topic[topic] = joint
    optional = {}
    for topic, type_names in ((MODE_TOPIC, (MODE_TYPE, LEGACY_MODE_TYPE)),
                              (CLOCK_TOPIC, (CLOCK_TYPE,))):
        info = topics.get(topic)
        if info is not None and info.count:
            if info.type in type_names:
                optional[topic] = info
            else:
                notes.append(f'{topic} has type {info.type}, not {type_names[0]}: ignored')
    truth = topics.get(TRUE_JOINT_STATES_TOPIC)
    if truth is not None and truth.count:
        if truth.type == TRUE_JOINT_STATES_TYPE:
            optional[TRUE_JOINT_STATES_TOPIC] = truth
        else:
            notes.append(f'{TRUE_JOINT_STATES_TOPIC} has type {truth.type}, not '
                         f'{TRUE_JOINT_STATES_TYPE}: ignored')
    gain_topic = {}
    for joint in cs_topic.values():
        topic = gain_changes_topic(joint)
        info = topics.get(topic)
        if info is not None and info.count:
            if info.type == GAIN_CHANGES_TYPE:
                gain_topic[topic] = joint
            else:
                notes.append(f'{topic} has type {info.type}, not {GAIN_CHANGES_TYPE}: ignored')
    has_mode = MODE_TOPIC in optional
    wanted = [JOINT_STATES_TOPIC, *cs_topic, *cmd_topic, *gain_topic]
    if TRUE_JOINT_STATES_TOPIC in optional:
        wanted.append(TRUE_JOINT_STATES_TOPIC)
    if has_mode:
        wanted.append(MODE_TOPIC)
        if CLOCK_TOPIC in optional:
            wanted.append(CLOCK_TOPIC)
    typed_mode = has_mode and optional[MODE_TOPIC].type == MODE_TYPE
    return SimpleNamespace(cs_topic=cs_topic, typed_cs=typed_cs, cmd_topic=cmd_topic,
                           gain_topic=gain_topic, missing=missing, has_mode=has_mode,
                           typed_mode=typed_mode, wanted=wanted,
                           counts={t: topics[t].count for t in wanted})


class _Decoder:
    """Deserialise a bag message with its type's class (cached); one-line error on bad CDR."""

    def __init__(self, bag, path):
        from rclpy.serialization import deserialize_message
        self._bag, self._path, self._deserialize = bag, path, deserialize_message
        self._classes = {}

    def __call__(self, m):
        cls = self._classes.get(m.type)
        if cls is None:
            cls = self._classes[m.type] = self._bag.message_class(m.type)
        try:
            return self._deserialize(m.data, cls)
        except Exception as exc:  # rclpy raises several types for bad CDR
            raise ReportError(f'{self._path}: {m.topic}: cannot decode the message logged at '
                              f'{m.log_time_ns} ns ({type(exc).__name__})') from None


def _check_first_messages(bag, path, sel, decode, label: str, width: int) -> None:
    """Robot and layout checks on the first messages, before the long read."""
    seen_js = seen_cs = False
    for m in bag.messages([JOINT_STATES_TOPIC, *sel.cs_topic]):
        if m.topic == JOINT_STATES_TOPIC and not seen_js:
            _check_names(path, tuple(decode(m).name))
            seen_js = True
        elif m.topic in sel.cs_topic and not seen_cs:
            if m.topic in sel.typed_cs:
                _decode_state(path, m, sel.cs_topic[m.topic])
            else:
                _check_layout(path, m.topic, decode(m), label, width)
            seen_cs = True
        if seen_js and seen_cs:
            break


def _decode_state(path, m, joint: str):
    """Decode a controller_state message (a ``ControllerStateView``); ReportError if bad."""
    from exo_graph.codecs import decode_controller_state
    try:
        view = decode_controller_state(m.data)
    except ValueError as exc:
        raise ReportError(f'{path}: {m.topic}: cannot decode the message logged at '
                          f'{m.log_time_ns} ns ({exc})') from None
    if view.joint != joint:
        raise ReportError(f'{path}: {m.topic}: a ControllerState of joint {view.joint!r}, not '
                          f'{joint!r}: a bag of another robot/controller layout')
    return view


def _collect(bag, path, sel, decode, label: str, width: int, quiet: bool,
             notes: List[str]) -> SimpleNamespace:
    """Every wanted message into arrays (rows, log/publish times, stamps, modes, clock)."""
    from rcl_interfaces.msg import ParameterType
    counts = sel.counts
    progress = _Progress(path, sum(counts.values()), quiet)
    raw = SimpleNamespace(
        js_log=np.empty(counts[JOINT_STATES_TOPIC], dtype=np.int64),
        js_stamp=np.empty(counts[JOINT_STATES_TOPIC], dtype=np.int64),
        states={t: (np.empty(counts[t], dtype=np.int64), np.empty((counts[t], len(ALL_JOINTS))),
                    np.empty((counts[t], len(ALL_JOINTS))))
                for t in (JOINT_STATES_TOPIC, TRUE_JOINT_STATES_TOPIC) if t in counts},
        cs_rows={t: np.empty((counts[t], width)) for t in sel.cs_topic},
        cs_log={t: np.empty(counts[t], dtype=np.int64) for t in sel.cs_topic},
        cs_pub={t: np.empty(counts[t], dtype=np.int64) for t in sel.cs_topic},
        cs_stamp={t: np.empty(counts[t], dtype=np.int64) for t in sel.typed_cs},
        cmd_pub={t: np.empty(counts[t], dtype=np.int64) for t in sel.cmd_topic},
        cmd_stamp={t: np.empty(counts[t], dtype=np.int64) for t in sel.cmd_topic},
        fill=dict.fromkeys(sel.wanted, 0), modes=[], mode_times=[], clock_log=[],
        clock_stamp=[], gain_events=[])
    names = None
    order = {}   # joint name order of a state topic -> index into it of each of ALL_JOINTS
    n = 0
    progress(0)
    for m in bag.messages(sel.wanted):
        topic = m.topic
        k = raw.fill[topic]
        if topic in sel.typed_cs:
            view = _decode_state(path, m, sel.cs_topic[topic])
            _check_room(path, topic, k, raw.cs_log[topic])
            raw.cs_rows[topic][k] = view.values
            raw.cs_stamp[topic][k] = view.stamp_ns
            raw.cs_log[topic][k] = m.log_time_ns
            raw.cs_pub[topic][k] = m.publish_time_ns
        elif topic in sel.cs_topic:
            msg = decode(m)
            dims = msg.layout.dim
            if len(dims) == 0 or dims[0].label != label or len(msg.data) != width:
                _check_layout(path, topic, msg, label, width)
            _check_room(path, topic, k, raw.cs_log[topic])
            raw.cs_rows[topic][k] = msg.data
            raw.cs_log[topic][k] = m.log_time_ns
            raw.cs_pub[topic][k] = m.publish_time_ns
        elif topic in sel.cmd_topic:
            msg = decode(m)
            _check_room(path, topic, k, raw.cmd_pub[topic])
            raw.cmd_pub[topic][k] = m.publish_time_ns
            raw.cmd_stamp[topic][k] = stamp_ns_of(msg.header.stamp)
        elif topic == JOINT_STATES_TOPIC:
            msg = decode(m)
            got = tuple(msg.name)
            if got != names:
                _check_names(path, got)
                if names is not None:
                    notes.append('/joint_states changes its joint order during the bag')
                names = got
            _check_room(path, topic, k, raw.js_log)
            raw.js_log[k] = m.log_time_ns
            raw.js_stamp[k] = stamp_ns_of(msg.header.stamp)
            _store_state(raw.states[topic], k, msg, order)
        elif topic == TRUE_JOINT_STATES_TOPIC:
            msg = decode(m)
            _check_room(path, topic, k, raw.states[topic][0])
            _store_state(raw.states[topic], k, msg, order)
        elif topic == MODE_TOPIC and sel.typed_mode:
            msg = decode(m)
            raw.modes.append((m.log_time_ns, msg.mode))
            raw.mode_times.append((msg.switch_time, msg.transient_end))
        elif topic == MODE_TOPIC:
            raw.modes.append((m.log_time_ns, decode(m).data.strip().lower()))
        elif topic == CLOCK_TOPIC:
            raw.clock_log.append(m.log_time_ns)
            raw.clock_stamp.append(stamp_ns_of(decode(m).clock))
        elif topic in sel.gain_topic:
            event = decode(m)
            values = {p.name: p.value.double_value
                      for p in (*event.new_parameters, *event.changed_parameters)
                      if p.value.type == ParameterType.PARAMETER_DOUBLE}
            raw.gain_events.append((sel.gain_topic[topic], stamp_ns_of(event.stamp), values))
        raw.fill[topic] = k + 1
        n += 1
        if n >= progress.next:
            progress(n)
    progress(n)
    k = raw.fill[JOINT_STATES_TOPIC]
    raw.js_log, raw.js_stamp = raw.js_log[:k], raw.js_stamp[:k]
    return raw


def _gain_changes(events, common, notes: List[str]) -> Dict[str, list]:
    """Joint -> ``[(sample, values)]`` of the recorded gain changes at the ``common`` stamps."""
    at = {int(stamp): k for k, stamp in enumerate(common)}
    out: Dict[str, list] = {}
    outside = 0
    for joint, stamp, values in events:
        k = at.get(stamp)
        if k is None:
            outside += 1
            continue
        out.setdefault(joint, []).append((k, values))
    if outside:
        notes.append(f'{outside} recorded gain change(s) stamped at no sample of the run: '
                     'ignored')
    return {joint: sorted(changes, key=lambda c: c[0]) for joint, changes in sorted(out.items())}


def _store_state(arrays, k: int, msg, order: dict) -> None:
    """Row ``k`` of a state topic's (stamps, q, qdot), in ``ALL_JOINTS`` order (NaN: none)."""
    names = tuple(msg.name)
    index = order.get(names)
    if index is None:
        index = order[names] = [names.index(j) if j in names else -1 for j in ALL_JOINTS]
    stamps, q, qdot = arrays
    stamps[k] = stamp_ns_of(msg.header.stamp)
    pos, vel = msg.position, msg.velocity
    q[k] = [pos[i] if 0 <= i < len(pos) else math.nan for i in index]
    qdot[k] = [vel[i] if 0 <= i < len(vel) else math.nan for i in index]


def _truth(raw, common, notes: List[str]):
    """``(true_q, true_qdot, topic)`` at the ``common`` stamps, or ``(None, None, None)``."""
    topic = (TRUE_JOINT_STATES_TOPIC if TRUE_JOINT_STATES_TOPIC in raw.states
             else JOINT_STATES_TOPIC)
    stamps, q, qdot = raw.states[topic]
    k = raw.fill[topic]
    stamps, q, qdot = stamps[:k], q[:k], qdot[:k]
    order = np.argsort(stamps, kind='stable')
    stamps, q, qdot = stamps[order], q[order], qdot[order]
    at = np.searchsorted(stamps, common)
    ok = at < stamps.size
    ok[ok] = stamps[at[ok]] == common[ok]
    if not ok.all():
        notes.append(f'{topic} does not cover every sample ({int(np.count_nonzero(~ok))} '
                     'missing): no true-state metrics')
        return None, None, None
    return q[at], qdot[at], topic


def _check_room(path, topic: str, k: int, array) -> None:
    if k >= len(array):
        raise ReportError(f'{path}: {topic}: more messages than the bag summary counts')


def _time_axis(path, sel, raw):
    """Return ``(common stamps, records, dropped, dt, timing)``: the rows on one sim-time axis."""
    stamps, rows = {}, {}
    paired, by_log, stamped = [], [], []
    for topic, joint in sel.cs_topic.items():
        k = raw.fill[topic]
        st = None
        cmd = effort_command_topic(joint)
        if topic in sel.typed_cs:
            stamps[joint] = raw.cs_stamp[topic][:k]
            rows[joint] = raw.cs_rows[topic][:k]
            stamped.append(joint)
            continue
        if cmd in sel.cmd_topic:
            kc = raw.fill[cmd]
            st = pair_stamps(raw.cs_pub[topic][:k], raw.cmd_pub[cmd][:kc],
                             raw.cmd_stamp[cmd][:kc])
        if st is None:
            st = stamps_from_log(raw.cs_log[topic][:k], raw.js_log, raw.js_stamp)
            by_log.append(joint)
        else:
            paired.append(joint)
        stamps[joint] = st
        rows[joint] = raw.cs_rows[topic][:k]
    if by_log:
        timing = ('log time mapped to the latest /joint_states stamp for '
                  + ', '.join(by_log))
        if paired:
            timing += '; effort_command stamps paired by publish time for the others'
        if stamped:
            timing += '; the ControllerState header stamps for ' + ', '.join(stamped)
    elif paired:
        timing = 'stamps of the effort_command answered (paired by publish time)'
        if stamped:
            timing += '; the ControllerState header stamps for ' + ', '.join(stamped)
    else:
        timing = 'the ControllerState header stamps (the state each step answered)'
    common, records, dropped = align(stamps, rows)
    if common.size < 2:
        raise ReportError(f'{path}: fewer than 2 samples common to the controller_state topics '
                          f'of {", ".join(stamps)}: no metrics can be computed')
    dt = float(np.median(np.diff(common))) / 1e9
    return common, records, dropped, dt, timing


def _switch_of(sel, raw, common, notes: List[str], switch_at, transient):
    """``(Switch or None, note)`` from ``/gait/mode`` (mapped to sim time), else the option."""
    if sel.typed_mode:
        unknown = sorted({m for _, m in raw.modes if m not in MODES})
        if unknown:
            notes.append(f'/gait/mode values {unknown} ignored (known: {", ".join(MODES)})')
        switch, switch_note = switch_from_gait_modes([a for a, _ in raw.mode_times],
                                                     [b for _, b in raw.mode_times])
    elif sel.has_mode:
        mode_log = np.array([t for t, _ in raw.modes], dtype=np.int64)
        if raw.clock_log:
            mode_ns = stamps_from_log(mode_log, raw.clock_log, raw.clock_stamp)
        else:
            mode_ns = stamps_from_log(mode_log, raw.js_log, raw.js_stamp)
            notes.append('no /clock: /gait/mode mapped to sim time through /joint_states')
        mode_ns = np.where(mode_ns < 0, common[0], mode_ns)
        unknown = sorted({m for _, m in raw.modes if m not in MODES})
        if unknown:
            notes.append(f'/gait/mode values {unknown} ignored (known: {", ".join(MODES)})')
        switch, switch_note = switch_from_modes(mode_ns / 1e9, [m for _, m in raw.modes])
    else:
        switch, switch_note = None, _SWITCH_UNKNOWN
    if switch is None and switch_at is not None:
        switch = Switch(float(switch_at), transient, 'command line')
        switch_note = f'Ts = {switch_at:g} s from --switch-at ({switch_note})'
    return switch, switch_note


# ----------------------------------------------------------------------------------------------
# Metrics
# ----------------------------------------------------------------------------------------------

def _series(run: Run, dh) -> Series:
    from exo_description import kinematics
    col = {name: i for i, name in enumerate(_field_names())}
    ankle, ankle_ref = {}, {}
    for side in SIDES:
        names = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
        if not all(j in run.records for j in names):
            continue
        q = np.column_stack([run.records[j][:, col['q']] for j in names])
        q_d = np.column_stack([run.records[j][:, col['q_d']] for j in names])
        ankle[side] = kinematics.ankle_positions(dh[side], q)
        ankle_ref[side] = kinematics.ankle_positions(dh[side], q_d)
    return Series(run.label, run.t, run.records, ankle, ankle_ref)


def _run_gains_path(run: Run, law: str) -> str:
    """Return a bag's run's gains file: its ``gains_file``, else the scenario's of ``law``."""
    path = run.custom_data.get('gains_file') or None
    if path is None:
        from exo_description.scenario import load_scenario
        path = load_scenario(run.scenario).gains_path(law)
    return path


def _no_tde_error(run: Run, notes: Optional[List[str]], exc: Exception) -> None:
    if notes is not None:
        notes.append(f'{run.label}: no TDE error ({" ".join(str(exc).split())[:160]})')


def run_controllers(run: Run, notes: Optional[List[str]] = None):
    """
    Return the controllers of a bag's run (joint -> controller), for its TDE error; or None.

    From the bag's ``custom_data``: ``controller`` and ``gains_file`` (empty: the scenario's
    gains of the law, ``scenario``). None, with a note, when the bag does not say or the file
    is not there.
    """
    from exo_control.experiment import build_controllers
    law = run.custom_data.get('controller')
    if not law:
        return None
    try:
        return build_controllers(law, gains_path=_run_gains_path(run, law),
                                 joints=tuple(run.records))
    except (ValueError, OSError) as exc:
        _no_tde_error(run, notes, exc)
        return None


def run_retunes(run: Run, notes: Optional[List[str]] = None):
    """
    Return the gains of a bag's live gain changes, for its TDE error; or None.

    Joint -> ``[(sample, gains), ...]`` (:func:`exo_control.metrics.tde_error_metrics`'s
    ``retunes``): each change's gains built as the controller node built them, from the run's
    gains file with every value set so far (:func:`exo_control.gains.gains_for`). ``{}`` when
    the run changed no gain; None, with a note, when its gains cannot be rebuilt.
    """
    if not run.gain_changes:
        return {}
    from exo_control.gains import gains_for, load_gains
    from exo_control.laws import CONTROLLERS
    law = run.custom_data.get('controller')
    try:
        if law not in CONTROLLERS:
            raise ValueError(f'the bag names no known controller ({law!r}) for its gain changes')
        keys = CONTROLLERS[law].gain_parameters()
        table = load_gains(_run_gains_path(run, law))
        out = {}
        for joint, changes in run.gain_changes.items():
            values: Dict[str, float] = {}
            out[joint] = []
            for sample, changed in changes:
                unknown = sorted(set(changed) - set(keys))
                if unknown:
                    raise ValueError(f'{gain_changes_topic(joint)} sets {", ".join(unknown)}: '
                                     f'not a gain of {law}')
                values.update({keys[name]: value for name, value in changed.items()})
                out[joint].append((sample, gains_for(law, joint, table, values)))
        return out
    except (ValueError, OSError) as exc:
        _no_tde_error(run, notes, exc)
        return None


def bag_metrics(run: Run, tau_max: Mapping[str, float], dh, controllers=None,
                retunes=None) -> dict:
    """
    Return the metrics.json entry of one bag.

    Computed through :func:`exo_control.metrics.run_metrics`: of the plant's true state when
    the bag has ``/sim/true_joint_states``; with each joint's ``tde_error`` when the run's
    ``controllers`` are given (:func:`run_controllers`) and the true state is known, and, when
    the run changed gains live, the gains of those changes (``retunes``, :func:`run_retunes`).
    """
    from exo_control.metrics import run_metrics
    sw = run.switch
    # samples before the switch (slow mode); the whole run when the switch is unknown
    split = (int(np.count_nonzero(run.t < sw.time_s)) if sw is not None
             else int(run.stamps.size))
    true_q = None
    if run.truth_topic == TRUE_JOINT_STATES_TOPIC:
        true_q = {j: run.true_q[:, ALL_JOINTS.index(j)] for j in run.records}
    true_qdot = None
    if run.true_qdot is not None and (retunes is not None or not run.gain_changes):
        true_qdot = {j: run.true_qdot[:, ALL_JOINTS.index(j)] for j in run.records}
    body = run_metrics(run.records, run.dt, field_names=_field_names(), tau_max=tau_max, dh=dh,
                       split=split, true_q=true_q, true_qdot=true_qdot,
                       controllers=controllers, retunes=retunes)
    return {
        'label': run.label,
        'scenario': run.scenario,
        'controller': run.custom_data.get('controller'),
        'path': os.path.abspath(run.path),
        'messages': run.messages,
        'samples': int(run.stamps.size),
        'dt_s': run.dt,
        'duration_s': run.stamps.size * run.dt,
        't_start_s': float(run.stamps[0]) / 1e9,
        't_end_s': float(run.stamps[-1]) / 1e9,
        'timing': run.timing,
        'truth': run.truth_topic,
        'switch': {
            'time_s': None if sw is None else sw.time_s,
            'transient_s': None if sw is None else sw.transient_s,
            'source': None if sw is None else sw.source,
            'note': run.switch_note,
        },
        'missing_topics': list(run.missing_topics),
        'dropped_samples': dict(run.dropped),
        'notes': list(run.notes),
        'joints': body['joints'],
        'feet': body['feet'],
    }


# ----------------------------------------------------------------------------------------------
# HTML
# ----------------------------------------------------------------------------------------------

_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1500px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.name, th.name { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; } .skipped { color: #a40; }
ul.notes li { font-size: 0.9em; }
"""  # noqa: E501 - one CSS line (h1, h2) of 100 characters, kept byte-identical

_FIGURE_CAPTIONS = {
    'fig6': 'Fig. 6 counterpart: left ankle path in the sagittal plane (D-H y vertical vs z '
            'forward; reference FK(q_d) of the first bag by gait mode, measured FK(q) per bag) '
            'and the left-leg joint references q_d.',
    'fig7': 'Fig. 7 counterpart: tracking error and applied torque of the left-leg joints, one '
            'line per bag.',
    'fig8': 'Fig. 8 counterpart: error, torque and switching gain E_hat of the left-leg joints '
            '(adaptive vs constant switching gain), one line per bag.',
    'fig9': 'Fig. 9 counterpart: ankle position error FK(q) - FK(q_d) per D-H axis (x lateral, '
            'y vertical, z forward), both feet, with a zoomed row per foot.',
}


def _fmt(value, scale: float = 1.0) -> str:
    if value is None:
        return '&ndash;'
    if isinstance(value, float) and not math.isfinite(value):
        return html.escape(str(value))
    return f'{value * scale:.4g}'


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = ''.join(f'<th{" class=name" if i == 0 else ""}>{h}</th>'
                   for i, h in enumerate(header))
    body = ''.join('<tr>' + ''.join(f'<td{" class=name" if i == 0 else ""}>{c}</td>'
                                    for i, c in enumerate(row)) + '</tr>\n' for row in rows)
    return f'<table>\n<tr>{head}</tr>\n{body}</table>\n'


_JOINT_COLUMNS = (('max_abs_e', 'max |e| (rad)'), ('rms_e', 'RMS e (rad)'),
                  ('max_abs_tau', 'max |tau| (N m)'), ('tau_tv_per_s', 'TV(tau) / s (N m/s)'),
                  ('time_at_limit_s', 'time at limit (s)'))


def _bag_section(m: dict) -> str:
    e = html.escape
    sw = m['switch']
    switch = ('unknown' if sw['time_s'] is None else
              f"Ts = {sw['time_s']:.4g} s, T0 = {_fmt(sw['transient_s'])} s ({e(sw['source'])})")
    info = [('bag', e(m['path'])),
            ('scenario', e(m.get('scenario') or 'not recorded in the bag')),
            ('controller', e(m.get('controller') or 'not recorded in the bag')),
            ('messages', str(m['messages'])),
            ('samples', str(m['samples'])), ('sample time', f"{m['dt_s'] * 1e3:.4g} ms"),
            ('duration', f"{m['duration_s']:.4g} s ({m['t_start_s']:.4g}-{m['t_end_s']:.4g} s)"),
            ('switch', switch), ('switch note', e(sw['note'])), ('timing', e(m['timing']))]
    if m['missing_topics']:
        info.append(('missing topics', e(', '.join(m['missing_topics']))))
    if m['dropped_samples']:
        info.append(('rows left out', e(', '.join(f'{j}: {n}' for j, n in
                                                  m['dropped_samples'].items()))))
    for note in m['notes']:
        info.append(('note', e(note)))
    out = [f'<h3>{e(m["label"])}</h3>', _table(('item', 'value'), info)]
    out.append(_table(('joint',) + tuple(h for _, h in _JOINT_COLUMNS),
                      [(e(j),) + tuple(_fmt(jm.get(k)) for k, _ in _JOINT_COLUMNS)
                       for j, jm in m['joints'].items()]))
    rows = []
    for side, fm in m['feet'].items():
        for a, axis in enumerate(AXES):
            rows.append((f'{side} {axis}', _fmt(fm['max_abs_m'][a], 1e3),
                         _fmt(fm['rms_m'][a], 1e3)))
    if rows:
        out.append(_table(('ankle error axis', 'max |err| (mm)', 'RMS err (mm)'), rows))
    else:
        out.append('<p>No foot with all five joints: no ankle error.</p>')
    return '\n'.join(out)


def _ratio_section(doc: dict) -> str:
    e = html.escape
    ref = doc['reference']
    out = [f'<h2>Ratios to the first bag ({e(ref)})</h2>',
           "<p>Each value is this bag's metric divided by the first bag's (below 1: smaller "
           'than the reference). x-axis ankle errors are usually at rounding level, so their '
           'ratios carry no meaning.</p>']
    for label, r in doc['ratios'].items():
        out.append(f'<h3>{e(label)} / {e(ref)}</h3>')
        out.append(_table(('joint',) + tuple(h.split(' (')[0] for _, h in _JOINT_COLUMNS),
                          [(e(j),) + tuple(_fmt(jr.get(k)) for k, _ in _JOINT_COLUMNS)
                           for j, jr in r['joints'].items()]))
        rows = []
        for side, fr in r['feet'].items():
            for a, axis in enumerate(AXES):
                rows.append((f'{side} {axis}', _fmt(fr['max_abs_m'][a]), _fmt(fr['rms_m'][a])))
        if rows:
            out.append(_table(('ankle error axis', 'max |err| ratio', 'RMS err ratio'), rows))
    return '\n'.join(out)


def _scenario_text(doc: Mapping) -> str:
    scenario = doc.get('scenario')
    if not scenario:
        return 'not recorded in the bags'
    return scenario if isinstance(scenario, str) else 'mixed: ' + ', '.join(scenario)


def render_html(doc: dict, made: Mapping[str, str], skipped: Mapping[str, str]) -> str:
    """
    Render the report page.

    Parameters
    ----------
    doc : dict
        The metrics.json content.
    made : mapping
        Figure name -> PNG file name (relative to the page) of the figures written.
    skipped : mapping
        Figure name -> why it was not made.

    """
    e = html.escape
    parts = ['<!DOCTYPE html>', '<html lang="en">', '<head>', '<meta charset="utf-8">',
             '<title>Exoskeleton control report</title>', f'<style>{_CSS}</style>', '</head>',
             '<body>', '<h1>Exoskeleton control report</h1>',
             f'<p>Scenario: <b>{e(_scenario_text(doc))}</b>.</p>',
             '<p>Bags: ' + ', '.join(f'<b>{e(b)}</b>' for b in doc['order'])
             + '. Metrics from the controller_state records; ankle errors FK(q) - FK(q_d) in '
               'the D-H base frame (x lateral, y vertical, z forward). Raw numbers: '
               f'<a href="{METRICS_FILE}">{METRICS_FILE}</a>.</p>']
    if doc['notes']:
        parts.append('<ul class="notes">' + ''.join(f'<li>{e(n)}</li>' for n in doc['notes'])
                     + '</ul>')
    parts.append('<h2>Figures</h2>')
    for name in FIGURES:
        if name in made:
            parts.append(f'<figure><img src="{e(made[name])}" alt="{name}">'
                         f'<figcaption><b>{name}</b>: {e(_FIGURE_CAPTIONS[name])}</figcaption>'
                         '</figure>')
        else:
            parts.append(f'<p class="skipped"><b>{name}</b> not made: '
                         f'{e(skipped.get(name, "unknown reason"))}</p>')
    parts.append('<h2>Metrics per bag</h2>')
    for label in doc['order']:
        parts.append(_bag_section(doc['bags'][label]))
    if doc.get('ratios'):
        parts.append(_ratio_section(doc))
    parts += ['</body>', '</html>', '']
    return '\n'.join(parts)


# ----------------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------------

_FIGURE_JOINTS = {
    'fig6': tuple(f'left_{j}' for j in ACTUATED_LEG_JOINTS),
    'fig7': tuple(f'left_{j}' for j in ACTUATED_LEG_JOINTS),
    'fig8': tuple(f'left_{j}' for j in ACTUATED_LEG_JOINTS),
    'fig9': ACTUATED_JOINTS,
}


def _tau_max(path) -> Dict[str, float]:
    from exo_control.gains import GainsError, load_gains
    try:
        table = load_gains(path)
    except GainsError as exc:
        raise ReportError(str(exc)) from None
    return {j: float(table[j]['tau_max']) for j in ACTUATED_JOINTS if 'tau_max' in table[j]}


def _default_transient() -> float:
    try:
        from exo_gait.gait import load_gait_config
        _, switch = load_gait_config()
    except (ValueError, ImportError, LookupError) as exc:
        raise ReportError(f'--switch-at: cannot read the gait YAML for T0 ({exc}); give '
                          f'--transient') from None
    return float(switch.get('transient', 1.0))


def _say(text: str) -> None:
    print(f'{PROG}: {text}', file=sys.stderr, flush=True)


def _run(ns) -> int:
    wall0 = time.perf_counter()
    bags = _labelled_bags(ns.bags, ns.label)
    zoom = parse_zoom(ns.zoom) if ns.zoom is not None else None
    for name in ('switch_at', 'transient'):
        value = getattr(ns, name)
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise ReportError(f'--{name.replace("_", "-")} {value}: expected a number >= 0')
    transient = ns.transient
    if ns.switch_at is not None and transient is None:
        transient = _default_transient()
    out = _check_out(ns.out, ns.overwrite)
    tau_max = _tau_max(ns.gains)
    from exo_description.model import load_dh
    dh = load_dh()
    runs = [read_run(path, label, quiet=ns.quiet, switch_at=ns.switch_at, transient=transient)
            for path, label in bags]
    t_lo = min(float(r.t[0]) for r in runs)
    t_hi = max(float(r.t[-1]) for r in runs)
    if zoom is not None and (zoom[1] <= t_lo or zoom[0] >= t_hi):
        raise ReportError(f"--zoom {ns.zoom}: outside the bags' time range "
                          f'{t_lo:.3f}-{t_hi:.3f} s')

    notes: List[str] = []
    scenarios = sorted({r.scenario for r in runs if r.scenario})
    doc = {'generator': 'exo_bringup report', 'reference': runs[0].label,
           # the bags' scenario (None if no bag says; a list when they differ)
           'scenario': (scenarios[0] if len(scenarios) == 1 else (scenarios or None)),
           'order': [r.label for r in runs], 'axes': list(AXES), 'units': {
               'e': 'rad', 'tau': 'N m', 'tau_tv_per_s': 'N m/s', 'time': 's',
               'ankle': 'm'},
           'bags': {}, 'notes': notes}
    for run in runs:
        controllers = run_controllers(run, notes)
        retunes = run_retunes(run, notes) if controllers is not None else None
        doc['bags'][run.label] = bag_metrics(run, tau_max, dh, controllers, retunes)
        if run.switch is None:
            notes.append(f'{run.label}: {run.switch_note}')
            _say(f'{run.path}: {run.switch_note}')
        for note in run.notes:
            _say(f'{run.path}: {note}')
        if run.missing_topics:
            notes.append(f'{run.label}: missing {", ".join(run.missing_topics)}')
    if len(runs) > 1:
        ref = doc['bags'][runs[0].label]
        doc['ratios'] = {r.label: {'reference': runs[0].label,
                                   **ratios(ref, doc['bags'][r.label])} for r in runs[1:]}
    switch = next((r.switch for r in runs if r.switch is not None), None)
    if switch is not None:
        owner = next(r for r in runs if r.switch is switch)
        others = {r.switch.time_s for r in runs if r.switch is not None}
        if len(others) > 1:
            notes.append(f'switch times differ between bags; the dotted lines show '
                         f"{owner.label}'s")

    out.mkdir(parents=True, exist_ok=True)
    for name in REPORT_FILES:
        stale = out / name
        if stale.exists():
            stale.unlink()
    series = [_series(r, dh) for r in runs]
    made, skipped = {}, {}
    for name in FIGURES:
        lacking = [(r, controller_state_topic(j)) for r in runs for j in _FIGURE_JOINTS[name]
                   if j not in r.records]
        if lacking:
            run, topic = lacking[0]
            more = f' (and {len(lacking) - 1} more)' if len(lacking) > 1 else ''
            skipped[name] = f'bag {run.label} ({run.path}) has no {topic}{more}'
            _say(f'{name} skipped: {skipped[name]}')
            continue
        target = out / f'{name}.png'
        if not ns.quiet:
            _say(f'drawing {target}')
        if name == 'fig9':
            window = zoom if zoom is not None else figures.default_zoom(series, switch)
            doc['fig9_zoom_s'] = list(window)
            figures.fig9(target, series, switch, window)
        else:
            getattr(figures, name)(target, series, switch)
        made[name] = target.name
    doc['figures'] = {name: made.get(name) for name in FIGURES}
    doc['skipped_figures'] = skipped
    (out / METRICS_FILE).write_text(json.dumps(doc, indent=2) + '\n', encoding='utf-8')
    (out / HTML_FILE).write_text(render_html(doc, made, skipped), encoding='utf-8')
    written = [METRICS_FILE] + list(made.values()) + [HTML_FILE]
    print(f'{PROG}: wrote {", ".join(str(out / w) for w in written)} '
          f'({time.perf_counter() - wall0:.1f} s)')
    return 0


@quiet_when_stdout_closed
def main(args=None) -> int:
    """Entry point of ``report``; returns the exit code."""
    parser = _parser()
    try:
        ns = parser.parse_args(args)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except ReportError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    try:
        return _run(ns)
    except ReportError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())

"""
The report's figures: counterparts of the paper's Figs. 6-9, drawn from plain arrays.

No bag or ROS knowledge here: :mod:`exo_bringup.report` reads the bags and hands each figure a
list of :class:`Series` (one per bag) and the mode switch (:class:`Switch`, or None when the
switch time is unknown). Figures are drawn on :class:`matplotlib.figure.Figure` objects with the
Agg canvas (no pyplot, no global figure state) and saved as PNG.

* :func:`fig6`: left ankle path in the sagittal plane (D-H y vertical against z forward) and the
  left leg's joint references ``q_d`` over time;
* :func:`fig7`: tracking error and torque of the left leg's joints, one line per bag;
* :func:`fig8`: error, torque and switching gain ``E_hat`` of the left leg's joints;
* :func:`fig9`: ankle position error per D-H axis, both feet, each with a zoomed row.

In every time plot the switch is marked with dotted lines at ``Ts`` and ``Ts + T0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence, Tuple

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

from exo_control.laws import FIELDS
from exo_description.model import ACTUATED_LEG_JOINTS

__all__ = ['Series', 'Switch', 'FIGURES', 'AXES', 'fig6', 'fig7', 'fig8', 'fig9',
           'default_zoom']

#: D-H axis names of the ankle error columns.
AXES: Tuple[str, ...] = ('x (lateral)', 'y (vertical)', 'z (forward)')
#: Figure names, in report order.
FIGURES: Tuple[str, ...] = ('fig6', 'fig7', 'fig8', 'fig9')
#: Resolution of the saved PNGs.
DPI = 100
_COL = {name: i for i, name in enumerate(FIELDS)}
_MODE_COLOURS = {'slow': 'black', 'transition': 'tab:red', 'fast': 'tab:purple'}
_JOINT_LABELS = {'hip_aa': 'hip A/A', 'hip_ei': 'hip E/I', 'hip_fe': 'hip E/F',
                 'knee_fe': 'knee E/F', 'ankle_fe': 'ankle E/F'}


@dataclass(frozen=True)
class Switch:
    """
    The slow-to-fast mode switch of a run.

    Attributes
    ----------
    time_s : float
        Switch time ``Ts`` (sim s).
    transient_s : float or None
        Transient length ``T0`` (s); None when the bag ends before the fast mode.
    source : str
        Where the values come from (``/gait/mode`` or ``command line``).

    """

    time_s: float
    transient_s: Optional[float]
    source: str

    @property
    def end_s(self) -> Optional[float]:
        """``Ts + T0`` or None."""
        return None if self.transient_s is None else self.time_s + self.transient_s


@dataclass
class Series:
    """
    One bag's aligned samples.

    Attributes
    ----------
    label : str
        Legend label (the controller name, usually).
    t : numpy.ndarray, shape (N,)
        Sim time of each sample, s.
    records : mapping
        Actuated joint -> array (N, len(FIELDS)) of controller_state rows.
    ankle : mapping
        Side -> (N, 3) ankle position FK(q) in the D-H base frame, m.
    ankle_ref : mapping
        Side -> (N, 3) FK(q_d), m.

    """

    label: str
    t: np.ndarray
    records: Mapping[str, np.ndarray]
    ankle: Mapping[str, np.ndarray] = field(default_factory=dict)
    ankle_ref: Mapping[str, np.ndarray] = field(default_factory=dict)

    def column(self, joint: str, name: str) -> np.ndarray:
        """One field of one joint's rows."""
        return self.records[joint][:, _COL[name]]

    def ankle_error(self, side: str) -> np.ndarray:
        """``FK(q) - FK(q_d)`` of one foot, (N, 3), m."""
        return self.ankle[side] - self.ankle_ref[side]


def _new_figure(width: float, height: float, **margins) -> Figure:
    # fixed margins (inches -> fractions): constrained layout doubles the drawing time
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    left, right = margins.get('left', 0.9), margins.get('right', 0.2)
    bottom, top = margins.get('bottom', 0.55), margins.get('top', 0.6)
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                        top=1 - top / height, wspace=margins.get('wspace', 0.3),
                        hspace=margins.get('hspace', 0.35))
    return fig


def _save(fig: Figure, path) -> None:
    fig.savefig(path, dpi=DPI, format='png')


def _mark_switch(ax, switch: Optional[Switch]) -> None:
    if switch is None:
        return
    ax.axvline(switch.time_s, color='0.3', linestyle=':', linewidth=1.2)
    if switch.end_s is not None:
        ax.axvline(switch.end_s, color='0.3', linestyle=':', linewidth=1.2)


def _colour(i: int) -> str:
    return f'C{i % 10}'


def _switch_text(switch: Optional[Switch]) -> str:
    if switch is None:
        return 'switch time unknown'
    end = f', Ts+T0 = {switch.end_s:.3f} s' if switch.end_s is not None else ''
    return f'dotted: Ts = {switch.time_s:.3f} s{end}'


def _leg_joints(side: str) -> Tuple[str, ...]:
    return tuple(f'{side}_{j}' for j in ACTUATED_LEG_JOINTS)


def fig6(path, runs: Sequence[Series], switch: Optional[Switch]) -> None:
    """
    Left ankle path (sagittal plane) and left-leg joint references over time.

    The reference path FK(q_d) of the first run is coloured by gait mode when the switch is
    known (slow black, transition red, fast purple); every run's measured path FK(q) is drawn
    thin below it in the run's colour.
    """
    fig = _new_figure(14, 6, left=0.8, top=0.45, wspace=0.15)
    ax_path, ax_ref = fig.subplots(1, 2, width_ratios=(1, 1.4))
    ref = runs[0]
    y = ref.ankle_ref['left'][:, 1]
    z = ref.ankle_ref['left'][:, 2]
    t = ref.t
    for i, run in enumerate(runs):  # measured paths below the reference
        ax_path.plot(run.ankle['left'][:, 2], run.ankle['left'][:, 1], color=_colour(i),
                     linewidth=0.6, alpha=0.6, label=f'measured FK(q), {run.label}')
    if switch is None:
        ax_path.plot(z, y, color='k', linewidth=1.0, label=f'reference FK(q_d), {ref.label}')
    else:
        end = switch.end_s if switch.end_s is not None else np.inf
        masks = {'slow': t <= switch.time_s,
                 'transition': (t >= switch.time_s) & (t <= end),
                 'fast': t >= end}
        for mode, mask in masks.items():
            if np.any(mask):
                ax_path.plot(z[mask], y[mask], color=_MODE_COLOURS[mode], linewidth=1.0,
                             label=f'reference FK(q_d), {mode}')
    ax_path.set_xlabel('z (forward), m')
    ax_path.set_ylabel('y (vertical), m')
    ax_path.set_title('Left ankle in the sagittal plane (D-H base frame)')
    ax_path.set_aspect('equal', adjustable='datalim')
    ax_path.grid(True, alpha=0.3)
    ax_path.legend(fontsize=8, loc='best')
    for joint in _leg_joints('left'):
        ax_ref.plot(t, ref.column(joint, 'q_d'), linewidth=1.2,
                    label=_JOINT_LABELS[joint.split('_', 1)[1]])
    _mark_switch(ax_ref, switch)
    ax_ref.set_xlabel('time, s')
    ax_ref.set_ylabel('q_d, rad (anatomical)')
    ax_ref.set_title(f'Left-leg joint references ({ref.label}); {_switch_text(switch)}')
    ax_ref.grid(True, alpha=0.3)
    ax_ref.legend(fontsize=8, loc='best')
    _save(fig, path)


def _joint_grid(path, runs: Sequence[Series], switch: Optional[Switch],
                columns: Sequence[Tuple[str, str]], title: str) -> None:
    joints = _leg_joints('left')
    fig = _new_figure(5.2 * len(columns), 2.3 * len(joints) + 0.8, left=0.9, top=0.75,
                      hspace=0.25, wspace=0.32)
    axes = fig.subplots(len(joints), len(columns), sharex=True, squeeze=False)
    for r, joint in enumerate(joints):
        for c, (name, unit) in enumerate(columns):
            ax = axes[r][c]
            for i, run in enumerate(runs):
                ax.plot(run.t, run.column(joint, name), color=_colour(i), linewidth=0.8,
                        label=run.label)
            _mark_switch(ax, switch)
            ax.grid(True, alpha=0.3)
            unit_text = f', {unit}' if unit else ''
            ax.set_ylabel(f'{_JOINT_LABELS[joint.split("_", 1)[1]]}\n{name}{unit_text}',
                          fontsize=9)
            if r == 0:
                ax.set_title(f'{name} ({unit})' if unit else name)
            if r == len(joints) - 1:
                ax.set_xlabel('time, s')
    axes[0][0].legend(fontsize=8, loc='best')
    fig.suptitle(f'{title}; {_switch_text(switch)}')
    _save(fig, path)


def fig7(path, runs: Sequence[Series], switch: Optional[Switch]) -> None:
    """Tracking error ``e`` and torque ``tau`` of the left leg's joints, one line per run."""
    _joint_grid(path, runs, switch, (('e', 'rad'), ('tau', 'N m')),
                'Left leg: joint tracking error and applied torque')


def fig8(path, runs: Sequence[Series], switch: Optional[Switch]) -> None:
    """Error, torque and switching gain ``E_hat`` of the left leg's joints, one line per run."""
    _joint_grid(path, runs, switch, (('e', 'rad'), ('tau', 'N m'), ('E_hat', '')),
                'Left leg: error, torque and switching gain (adaptive vs constant)')


def default_zoom(runs: Sequence[Series], switch: Optional[Switch]) -> Tuple[float, float]:
    """
    Return the zoom window of :func:`fig9` when none is given.

    Around the switch (``Ts - 0.2 s`` to ``Ts + T0 + 0.5 s``, or ``Ts + 1.5 s`` without T0)
    when known, else +/-0.25 s around the largest ankle error of the first run; clipped to
    the first run's time range.
    """
    t = runs[0].t
    if switch is not None:
        end = switch.end_s if switch.end_s is not None else switch.time_s + 1.0
        lo, hi = switch.time_s - 0.2, end + 0.5
    else:
        peak = 0.0
        t_peak = float(t[0])
        for side in runs[0].ankle:
            err = np.linalg.norm(runs[0].ankle_error(side), axis=1)
            k = int(np.argmax(err))
            if err[k] > peak:
                peak, t_peak = float(err[k]), float(t[k])
        lo, hi = t_peak - 0.25, t_peak + 0.25
    lo, hi = max(lo, float(t[0])), min(hi, float(t[-1]))
    if hi <= lo:
        lo, hi = float(t[0]), float(t[-1])
    return lo, hi


def fig9(path, runs: Sequence[Series], switch: Optional[Switch],
         zoom: Tuple[float, float]) -> None:
    """Ankle position error per D-H axis, both feet: full run and a zoomed row per foot."""
    fig = _new_figure(15, 12, left=0.8, top=0.7, hspace=0.5, wspace=0.22)
    axes = fig.subplots(4, 3, squeeze=False)
    lo, hi = zoom
    for f, side in enumerate(('left', 'right')):
        for a, axis_name in enumerate(AXES):
            ax_full = axes[2 * f][a]
            ax_zoom = axes[2 * f + 1][a]
            for i, run in enumerate(runs):
                err_mm = run.ankle_error(side)[:, a] * 1e3
                ax_full.plot(run.t, err_mm, color=_colour(i), linewidth=0.8, label=run.label)
                inside = (run.t >= lo) & (run.t <= hi)
                ax_zoom.plot(run.t[inside], err_mm[inside], color=_colour(i), linewidth=0.9,
                             label=run.label)
            for ax in (ax_full, ax_zoom):
                _mark_switch(ax, switch)
                ax.grid(True, alpha=0.3)
                ax.ticklabel_format(axis='y', style='sci', scilimits=(-3, 4))
            ax_zoom.set_xlim(lo, hi)
            ax_full.axvspan(lo, hi, color='0.85', alpha=0.5, linewidth=0)
            ax_full.set_title(f'{side} foot, {axis_name}: error, mm')
            ax_zoom.set_title(f'{side} foot, {axis_name}: zoom {lo:.2f}-{hi:.2f} s',
                              fontsize=9)
            ax_zoom.set_xlabel('time, s')
            if a == 0:
                ax_full.set_ylabel('FK(q) - FK(q_d), mm')
                ax_zoom.set_ylabel('zoom, mm')
    axes[0][0].legend(fontsize=8, loc='best')
    fig.suptitle(f'Ankle position error in the D-H base frame; {_switch_text(switch)}; '
                 f'shaded: zoom window')
    _save(fig, path)

"""
The simulator's two steppers, plain Python (no ROS, no clock of their own).

Both drive a plant (:class:`exo_sim.plant.ExoPlant` or anything with its ``state()`` and
``step(torques)``) and apply the measurement noise (:class:`exo_sim.noise.MeasurementNoise`, or
anything with its ``apply(q, qdot)``; ``None``: no noise) to every state they hand out for
publication. Times are passed in by the caller (wall seconds of one monotonic clock); stamps
are integer nanoseconds of sim time, step ``k`` at ``k * step_ns``. The node
(:mod:`exo_sim.sim_node`) only moves messages and logs what these classes return.

:class:`LockstepStepper`
    Step ``k`` is applied when every expected joint's command for step ``k`` has been accepted
    and the reference covers step ``k + 1`` (the last step of a run with ``total_steps`` needs
    no reference beyond it). A step that waits longer than ``step_timeout`` is reported once
    (:class:`SlowStep`, with the missing joints and the count of slow steps so far); one that
    waits longer than ``stall_limit`` stalls the run (:class:`Stall`, the stepper finishes).
:class:`RealtimeStepper`
    The bookkeeping of the 1 kHz wall-clock schedule: step ``k``'s deadline, zero-order hold
    of the newest command per joint, a command older than ``command_timeout_ns`` (or never
    received, or non-finite) replaced by zero torque and counted per expected joint ("safe
    torque off"), late commands, overruns and the step-start jitter; :meth:`status_values`
    are the counters published on ``/sim/status`` and logged at exit. Thread-safe between one
    stepping thread and one thread delivering commands.
"""

from __future__ import annotations

from dataclasses import dataclass
import enum
import math
import threading
import time
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from exo_description.model import ACTUATED_JOINTS
from exo_graph.contract import STEP_NS

__all__ = ['Observation', 'Offer', 'Advanced', 'SlowStep', 'Stall', 'LockstepStepper',
           'JitterStats', 'Verdict', 'RealtimeStepper', 'BudgetFigures', 'CpuBudget',
           'WakeLead']


@dataclass(frozen=True)
class Observation:
    """A state to publish: its sim-time stamp and the measured (noisy) joint state."""

    stamp_ns: int
    q: Tuple[float, ...]
    qdot: Tuple[float, ...]
    effort: Tuple[float, ...]


class _Stepper:
    """What both steppers share: the step index, the plant, the noisy observation."""

    def __init__(self, expected: Sequence[str], noise=None, *, total_steps: int = 0,
                 joints: Sequence[str] = ACTUATED_JOINTS, step_ns: int = STEP_NS,
                 limits: Optional[Mapping[str, float]] = None) -> None:
        self.expected = tuple(expected)
        #: joint -> torque limit (N m); a command beyond it is refused (None: no check)
        self.limits = dict(limits or {})
        self.joints = tuple(joints)
        unknown = [j for j in self.expected if j not in self.joints]
        if unknown or not self.expected:
            raise ValueError(f'expected joints: unknown or empty {unknown or []}')
        if total_steps < 0:
            raise ValueError(f'total_steps: must be >= 0, got {total_steps}')
        self.noise = noise
        self.total_steps = int(total_steps)
        self.step_ns = int(step_ns)
        self.plant = None
        #: takes every observed step's true joint angles (an
        #: :class:`exo_sim.tracking.TrackingMonitor`; None: nobody)
        self.monitor = None
        self.k = 0
        self.started = False
        self.finished = False
        #: the reference is known up to (excluding) this stamp (None: no chunk yet)
        self.covered_ns: Optional[int] = None

    def cover(self, end_ns: int) -> None:
        """Record that the reference is known up to (excluding) ``end_ns``."""
        if self.covered_ns is None or end_ns > self.covered_ns:
            self.covered_ns = end_ns

    @property
    def stamp_ns(self) -> int:
        """Sim time of step ``k`` (ns)."""
        return self.k * self.step_ns

    def over_limit(self, joint: str, effort: float) -> bool:
        """Whether ``effort`` is beyond ``joint``'s torque limit (a finite effort)."""
        limit = self.limits.get(joint)
        return limit is not None and abs(effort) > limit

    @property
    def sim_time_s(self) -> float:
        return self.k * self.step_ns / 1e9

    def _start(self, plant) -> None:
        self.plant = plant
        self.started = True

    def observe(self) -> Observation:
        """State ``k`` as published: the plant's state with this sample's noise (one draw)."""
        st = self.plant.state()
        if self.monitor is not None:
            self.monitor.record(self.stamp_ns, st.q)
        q, qdot = (st.q, st.qdot) if self.noise is None else self.noise.apply(st.q, st.qdot)
        return Observation(self.stamp_ns, q, qdot, st.effort)


# ---------------------------------------------------------------------------- lockstep
class Offer(enum.Enum):
    """What :meth:`LockstepStepper.offer` did with a command."""

    ACCEPTED = 'accepted'
    #: refused, zero torque for the step: the effort was not finite
    NON_FINITE = 'non-finite'
    #: refused, zero torque for the step: the effort is beyond the drive's torque limit
    OVER_LIMIT = 'over limit'
    #: ignored: the command is for another step than ``k``
    WRONG_STEP = 'wrong step'
    #: ignored silently: not started yet, or not an expected joint
    IGNORED = 'ignored'


@dataclass(frozen=True)
class Advanced:
    """
    Step ``step`` was applied.

    ``after_wait``: it had been reported slow; ``last``: the run is complete (``total_steps``
    reached, the stepper has finished).
    """

    step: int
    after_wait: bool
    last: bool


@dataclass(frozen=True)
class SlowStep:
    """
    Step ``step`` has waited ``waited`` s (> step_timeout).

    ``missing``: the joints whose command has not arrived (empty: the reference does not cover the
    next step); ``slow_steps``: the slow steps so far, this one included.
    """

    step: int
    waited: float
    missing: Tuple[str, ...]
    slow_steps: int


@dataclass(frozen=True)
class Stall:
    """Step ``step`` has waited ``waited`` s (> stall_limit): the run stops (with an error)."""

    step: int
    waited: float
    missing: Tuple[str, ...]


class LockstepStepper(_Stepper):
    """
    Deterministic stepping: step ``k`` waits for every expected command and the reference.

    Parameters
    ----------
    expected : sequence of str
        The joints whose command each step waits for (the others get zero torque).
    noise : MeasurementNoise or None
    total_steps : int
        Steps of the run (0: until stopped); after the last one the stepper finishes.
    step_timeout, stall_limit : float
        Wall seconds a step may wait before it is reported slow, and before the run stalls.
    joints : sequence of str
        The plant's actuated joints, in the order ``plant.step`` takes torques.

    """

    def __init__(self, expected: Sequence[str], noise=None, *, total_steps: int = 0,
                 step_timeout: float = 1.0, stall_limit: float = 10.0,
                 joints: Sequence[str] = ACTUATED_JOINTS, step_ns: int = STEP_NS,
                 limits: Optional[Mapping[str, float]] = None) -> None:
        super().__init__(expected, noise, total_steps=total_steps, joints=joints,
                         step_ns=step_ns, limits=limits)
        self.step_timeout = float(step_timeout)
        self.stall_limit = float(stall_limit)
        self.commands: Dict[str, float] = {}
        #: steps reported slow so far
        self.slow_steps = 0
        self._wait_started: Optional[float] = None
        self._wait_reported = False

    def start(self, plant, now: float) -> None:
        """Start at step 0 with ``plant`` in its initial state; step 0's wait begins at ``now``."""
        self._start(plant)
        self._wait_started = now

    def offer(self, joint: str, stamp_ns: int, effort: float) -> Offer:
        """Offer a command for ``joint`` answering the state stamped ``stamp_ns``."""
        if not self.started or joint not in self.expected:
            return Offer.IGNORED
        if stamp_ns != self.stamp_ns:
            return Offer.WRONG_STEP
        verdict = Offer.ACCEPTED
        if not math.isfinite(effort):
            effort, verdict = 0.0, Offer.NON_FINITE
        elif self.over_limit(joint, effort):
            effort, verdict = 0.0, Offer.OVER_LIMIT
        self.commands[joint] = effort
        return verdict

    def missing(self) -> Tuple[str, ...]:
        """Return the expected joints whose command for step ``k`` has not been accepted yet."""
        return tuple(j for j in self.expected if j not in self.commands)

    def _last(self) -> bool:
        return bool(self.total_steps) and self.k + 1 >= self.total_steps

    def ready(self) -> bool:
        """Whether step ``k`` can be applied now."""
        if self.finished or not self.started or len(self.commands) < len(self.expected):
            return False
        return self._last() or (self.covered_ns is not None
                                and self.covered_ns > (self.k + 1) * self.step_ns)

    def advance(self, now: float) -> Optional[Advanced]:
        """Apply step ``k`` if :meth:`ready` (else None); the next wait begins at ``now``."""
        if not self.ready():
            return None
        last = self._last()
        taus = [self.commands.get(j, 0.0) for j in self.joints]
        self.commands = {}
        self.plant.step(taus)
        self.k += 1
        done = Advanced(step=self.k - 1, after_wait=self._wait_reported, last=last)
        self._wait_started = now
        self._wait_reported = False
        if last:
            self.finished = True
        return done

    def check(self, now: float) -> List[object]:
        """
        Check the step timeout and stall bookkeeping at ``now``.

        Returns a :class:`SlowStep` (once per step) and/or a :class:`Stall` (the stepper finishes);
        empty when all is well.
        """
        if not self.started or self.finished or self._wait_started is None:
            return []
        events: List[object] = []
        waited = now - self._wait_started
        if waited > self.step_timeout and not self._wait_reported:
            self.slow_steps += 1
            self._wait_reported = True
            events.append(SlowStep(self.k, waited, self.missing(), self.slow_steps))
        if waited > self.stall_limit:
            events.append(Stall(self.k, waited, self.missing()))
            self.finished = True
        return events


# ---------------------------------------------------------------------------- realtime
class JitterStats:
    """
    Running statistics of the step-start lateness (us): count, mean, std, max, percentiles.

    The percentiles come from a histogram of 1 us bins up to :attr:`HISTOGRAM_US` (later
    starts fall into the last bin), so memory stays bounded however long the run is; early
    starts (negative lateness) count as 0 us. :meth:`figures` gives the ``/sim/status`` entries.
    """

    #: Upper end of the lateness histogram (us); 1 us bins.
    HISTOGRAM_US = 100_000

    def __init__(self) -> None:
        self.count = 0
        self.sum_us = 0.0
        self.sum2_us = 0.0
        self.max_us = 0.0
        self.bins = [0] * (self.HISTOGRAM_US + 1)

    def add(self, jitter_us: float) -> None:
        self.count += 1
        self.sum_us += jitter_us
        self.sum2_us += jitter_us * jitter_us
        if jitter_us > self.max_us:
            self.max_us = jitter_us
        i = int(jitter_us) if jitter_us > 0 else 0
        self.bins[i if i < self.HISTOGRAM_US else self.HISTOGRAM_US] += 1

    def percentile(self, p: float) -> float:
        """
        Return a percentile of the lateness (us), ``p`` in (0, 100].

        The upper edge of the 1 us bin that holds it (0.0 before any sample); the maximum when it
        falls beyond the histogram.
        """
        if not 0 < p <= 100:
            raise ValueError(f'p: expected 0 < p <= 100, got {p!r}')
        if not self.count:
            return 0.0
        rank = math.ceil(p / 100.0 * self.count)
        seen = 0
        for i, n in enumerate(self.bins):
            seen += n
            if seen >= rank:
                return float(i + 1) if i < self.HISTOGRAM_US else self.max_us
        return self.max_us  # pragma: no cover - the bins hold every sample

    def histogram(self) -> Dict[int, int]:
        """Return the non-empty bins: lower edge (us) -> count."""
        return {i: n for i, n in enumerate(self.bins) if n}

    def figures(self) -> Dict[str, float]:
        n = max(self.count, 1)
        mean = self.sum_us / n
        std = math.sqrt(max(self.sum2_us / n - mean * mean, 0.0))
        return {'jitter_mean_us': round(mean, 1), 'jitter_std_us': round(std, 1),
                'jitter_max_us': round(self.max_us, 1),
                'jitter_p50_us': self.percentile(50), 'jitter_p99_us': self.percentile(99)}


@dataclass(frozen=True)
class Verdict:
    """
    Whether a realtime run was under control, and the figures that say so.

    ``fresh_command_fraction``: the fraction of steps on which every expected joint had a fresh
    command; ``worst_joint`` / ``worst_off_fraction``: the joint with the most safe-torque-off
    steps and their fraction; ``limit``: the largest safe-torque-off fraction per joint that
    still counts as under control; ``uncovered_fraction``: the fraction of steps whose stamp the
    reference received by the simulator did not cover (the controllers then command zero
    torque, which arrives fresh, or nothing), under the same limit.

    What lockstep does, the loop must do too:

    * ``prompt_fraction``: the fraction of joint-steps whose applied command was at most
      ``max_command_age`` steps old (in lockstep every command is 0 steps old); at least
      ``min_prompt_fraction``;
    * ``tracking`` (an :class:`exo_sim.tracking.TrackingFigures`, or None when not measured):
      the run's max ankle error must stay within ``tracking_factor`` times ``baseline_m``, the
      lockstep figure of the same scenario and gains; without a baseline (``None``) the
      tracking is reported and not judged, ``baseline_note`` says why.
    """

    ok: bool
    fresh_command_fraction: float
    worst_joint: str
    worst_off_fraction: float
    limit: float
    uncovered_fraction: float = 0.0
    prompt_fraction: float = 1.0
    min_prompt_fraction: float = 0.0
    max_command_age: int = 1
    tracking: Optional[object] = None
    baseline_m: Optional[float] = None
    tracking_factor: float = math.inf
    baseline_note: str = ''

    @property
    def tracking_ratio(self) -> Optional[float]:
        """Return the max ankle error over the lockstep baseline (None: not judged)."""
        if self.tracking is None or not self.baseline_m:
            return None
        return self.tracking.max_ankle_error_m / self.baseline_m

    def tracking_text(self) -> str:
        """Return the tracking part of the verdict line."""
        t = self.tracking
        if t is None:
            return 'tracking not measured'
        if not t.samples:
            return 'tracking: no step matched with the reference'
        head = f'tracking: max ankle error {1000 * t.max_ankle_error_m:.2f} mm'
        worst = f'worst joint {t.worst_joint} {t.worst_joint_error_rad:.4f} rad'
        ratio = self.tracking_ratio
        if ratio is None:
            return f'{head} (not judged: {self.baseline_note or "no lockstep figure"}), {worst}'
        return (f"{head}, x{ratio:.2f} of lockstep's {1000 * self.baseline_m:.2f} mm (limit "
                f'x{self.tracking_factor:g}), {worst}')

    def text(self) -> str:
        """Return the one-line verdict the simulator logs at the end of a run."""
        head = 'under control' if self.ok else 'NOT under control'
        return (f'realtime verdict: {head}: fresh commands on {self.fresh_command_fraction:.2%} '
                f'of steps; worst joint {self.worst_joint}: safe torque off on '
                f'{self.worst_off_fraction:.2%} of steps (limit {self.limit:.2%}); reference '
                f'missing on {self.uncovered_fraction:.2%} of steps; commands at most '
                f'{self.max_command_age} step(s) old on {self.prompt_fraction:.2%} of '
                f'joint-steps (limit >= {self.min_prompt_fraction:.2%}); {self.tracking_text()}')


class RealtimeStepper(_Stepper):
    """
    The 1 kHz wall-clock schedule's bookkeeping (the caller waits and reads the clock).

    Per step: the caller waits until :meth:`deadline`, publishes :meth:`observe` and calls
    :meth:`step` with the step's actual start time; the returned flag says whether the status
    is due (every ``status_period`` wall s). :meth:`command` may be called from another thread.

    Parameters
    ----------
    expected : sequence of str
        The joints whose safe-torque-off steps are counted (and reported).
    noise : MeasurementNoise or None
    command_timeout_ns : int
        A held command older than this (sim ns) relative to the state being answered gives
        zero torque.
    total_steps : int
        Steps of the run (0: until stopped).
    status_period : float
        Wall seconds between two status publications.

    """

    def __init__(self, expected: Sequence[str], noise=None, *, command_timeout_ns: int,
                 total_steps: int = 0, status_period: float = 1.0,
                 joints: Sequence[str] = ACTUATED_JOINTS, step_ns: int = STEP_NS,
                 limits: Optional[Mapping[str, float]] = None) -> None:
        super().__init__(expected, noise, total_steps=total_steps, joints=joints,
                         step_ns=step_ns, limits=limits)
        self.command_timeout_ns = int(command_timeout_ns)
        #: the same timeout in wall seconds, for the receive-time age
        self.command_timeout_s = self.command_timeout_ns / 1e9
        #: joints whose commands are not applied now (an intruder on their topic)
        self.blocked: set = set()
        #: refused commands so far, per reason ('future', 'non-finite', 'over limit')
        self.refused: Dict[str, int] = {'future': 0, 'non-finite': 0, 'over limit': 0}
        self.status_period = float(status_period)
        self.dt = self.step_ns / 1e9
        #: newest command per joint: (effort, stamp_ns, receive time or None)
        self.latest: Dict[str, Tuple[float, int, Optional[float]]] = {}
        self.steps = 0
        self.overruns = 0
        self.late_commands = 0
        #: steps whose stamp the reference did not cover (counted once a chunk has arrived)
        self.uncovered_steps = 0
        self.jitter = JitterStats()
        #: steps with zero torque because the command was missing, stale or non-finite
        self.safe_off_steps: Dict[str, int] = dict.fromkeys(self.expected, 0)
        #: steps on which every expected joint had a fresh command
        self.fresh_steps = 0
        #: age (steps) of the command applied -> count, over every expected joint's steps;
        #: a missing command counts under -1
        self.command_ages: Dict[int, int] = {}
        #: steps a prompt command may be old (``prompt_command_fraction`` of the counters)
        self.max_command_age = 1
        self._window_steps = 0
        self._window_off = 0
        self._t0: Optional[float] = None
        self._prev_start: Optional[float] = None
        self._last_status: Optional[float] = None
        self._lock = threading.Lock()

    def arm(self, plant) -> None:
        """
        Take ``plant`` before the schedule starts: state 0 can be observed (and re-published).

        The simulator publishes state 0 until every expected joint has answered it
        (:meth:`armed`), so that the schedule starts with every controller matched and warm.
        """
        self.plant = plant

    def armed(self) -> bool:
        """Whether every expected joint has sent a command answering state 0."""
        with self._lock:
            return all(j in self.latest for j in self.expected)

    def waiting_for(self) -> Tuple[str, ...]:
        """Return the expected joints that have not answered state 0 yet."""
        with self._lock:
            return tuple(j for j in self.expected if j not in self.latest)

    def start(self, plant, t0: float) -> None:
        """Start at step 0 with ``plant``; step ``k`` is due at ``t0 + k * dt``."""
        self._start(plant)
        self._t0 = t0
        self._last_status = t0

    def deadline(self) -> float:
        """When step ``k`` is due (same clock as ``t0``)."""
        return self._t0 + self.k * self.dt

    def command(self, joint: str, stamp_ns: int, effort: float,
                received: Optional[float] = None) -> Optional[str]:
        """
        Take a command for ``joint`` answering the state stamped ``stamp_ns``; None, or why not.

        A valid command is zero-order held until a newer one arrives; it is counted late when it
        answers a state older than the one before the current step. Refused (the reason is
        returned, nothing is held): a stamp more than one step ahead of the simulator's time (no
        controller can answer a state not yet published; a far-future stamp would otherwise
        latch the joint), a non-finite effort, an effort beyond the joint's torque limit.
        ``received`` (the caller's clock, the one :meth:`step` is given) also ages the command:
        one held longer than ``command_timeout`` of wall time gives safe torque off, whatever
        its stamp says.
        """
        with self._lock:
            if stamp_ns > self.stamp_ns + self.step_ns:
                self.refused['future'] += 1
                return (f'stamped t={stamp_ns / 1e9:.3f} s, more than one step ahead of the '
                        f'simulator (t={self.stamp_ns / 1e9:.3f} s)')
            if not math.isfinite(effort):
                self.refused['non-finite'] += 1
                return f'non-finite effort {effort!r}'
            if self.over_limit(joint, effort):
                self.refused['over limit'] += 1
                return (f'effort {effort:g} N m is beyond the torque limit '
                        f'{self.limits[joint]:g} N m')
            if self.started and stamp_ns < self.stamp_ns - self.step_ns:
                self.late_commands += 1
            prev = self.latest.get(joint)
            if prev is None or stamp_ns >= prev[1]:
                self.latest[joint] = (effort, stamp_ns, received)
        return None

    def torques(self, now: Optional[float] = None) -> List[float]:
        """
        Return step ``k``'s torques in ``joints`` order (``now``: for the receive-time age).

        Safe torque off is counted per expected joint, and the applied commands' ages.
        """
        stamp = self.stamp_ns
        taus = []
        fresh = True
        ages = self.command_ages
        timeout_s = self.command_timeout_s
        blocked = self.blocked
        with self._lock:
            for j in self.joints:
                cmd = self.latest.get(j)
                expected = j in self.safe_off_steps
                if cmd is None or stamp - cmd[1] > self.command_timeout_ns or j in blocked \
                        or (now is not None and cmd[2] is not None
                            and now - cmd[2] > timeout_s):
                    taus.append(0.0)
                    if expected:
                        self.safe_off_steps[j] += 1
                        fresh = False
                else:
                    taus.append(cmd[0])
                if expected:
                    age = -1 if cmd is None else (stamp - cmd[1]) // self.step_ns
                    ages[age] = ages.get(age, 0) + 1
        self._window_steps += 1
        if fresh:
            self.fresh_steps += 1
        else:
            self._window_off += 1
        return taus

    def step(self, start: float) -> bool:
        """
        Apply step ``k``, which started at ``start``; whether the status is due now.

        The jitter is ``start`` minus the deadline; a gap of more than two periods since the
        previous step's start is an overrun. After the last step (``total_steps``) the stepper
        has finished.
        """
        self.jitter.add((start - self.deadline()) * 1e6)
        if self._prev_start is not None and start - self._prev_start > 2 * self.dt:
            self.overruns += 1
        self._prev_start = start
        covered = self.covered_ns
        if covered is not None and covered <= self.stamp_ns:
            self.uncovered_steps += 1
        self.plant.step(self.torques(start))
        self.k += 1
        self.steps += 1
        if self.total_steps and self.k >= self.total_steps:
            self.finished = True
        if start - self._last_status >= self.status_period:
            self._last_status = start
            return True
        return False

    def fresh_command_fraction(self) -> float:
        """Return the fraction of steps so far with a fresh command for every expected joint."""
        return self.fresh_steps / self.steps if self.steps else 0.0

    def window(self) -> Tuple[int, int]:
        """
        Return the steps and the safe-torque-off steps since the last call, and start anew.

        A safe-torque-off step is one on which at least one expected joint had no fresh command.
        The simulator calls this with every status (about once per second) to warn about an
        overload while it lasts.
        """
        out = (self._window_steps, self._window_off)
        self._window_steps = self._window_off = 0
        return out

    def prompt_fraction(self, max_age: int) -> float:
        """
        Return the fraction of expected joint-steps with a command at most ``max_age`` old.

        A missing command is not; 1.0 before any step.
        """
        total = sum(self.command_ages.values())
        if not total:
            return 1.0
        return sum(n for age, n in self.command_ages.items() if 0 <= age <= max_age) / total

    def verdict(self, limit: float, *, min_prompt_fraction: float = 0.0,
                max_command_age: int = 1, tracking=None, baseline_m: Optional[float] = None,
                tracking_factor: float = math.inf, baseline_note: str = '') -> Verdict:
        """
        Judge the run: under control when no expected joint had safe torque off on more steps.

        Nor may more steps than that lack the reference (:meth:`cover`; a stepper never given a
        chunk does not count them), fewer than ``min_prompt_fraction`` of the joint-steps have a
        command at most ``max_command_age`` steps old, or the max ankle error of ``tracking``
        exceed ``tracking_factor`` times ``baseline_m`` (when a baseline is given).

        Parameters
        ----------
        limit : float
            The largest fraction of safe-torque-off steps per joint that is still under
            control (e.g. 0.01).
        min_prompt_fraction : float
            The smallest fraction of joint-steps with a prompt command (e.g. 0.99).
        max_command_age : int
            Steps a prompt command may be old (0: it answers the state just before the step).
        tracking : exo_sim.tracking.TrackingFigures, optional
            The run's tracking (None: not measured, not judged).
        baseline_m : float, optional
            The lockstep max ankle error of the same scenario and gains (m); None: the tracking
            is reported, not judged (``baseline_note`` says why).
        tracking_factor : float
            How many times the baseline the run's max ankle error may be.
        baseline_note : str
            Where the baseline comes from, or why there is none (for the verdict line).

        """
        n = max(self.steps, 1)
        worst = max(self.expected, key=lambda j: self.safe_off_steps[j])
        worst_fraction = self.safe_off_steps[worst] / n
        uncovered = self.uncovered_steps / n
        prompt = self.prompt_fraction(max_command_age)
        ok = bool(self.steps) and worst_fraction <= limit and uncovered <= limit \
            and prompt >= min_prompt_fraction
        if tracking is not None and baseline_m:
            ok = ok and bool(tracking.samples) and \
                tracking.max_ankle_error_m <= tracking_factor * baseline_m
        return Verdict(ok=ok, fresh_command_fraction=self.fresh_command_fraction(),
                       worst_joint=worst, worst_off_fraction=worst_fraction, limit=float(limit),
                       uncovered_fraction=uncovered, prompt_fraction=prompt,
                       min_prompt_fraction=float(min_prompt_fraction),
                       max_command_age=int(max_command_age), tracking=tracking,
                       baseline_m=baseline_m, tracking_factor=float(tracking_factor),
                       baseline_note=baseline_note)

    def status_values(self) -> Dict[str, float]:
        """Return the counters published on ``/sim/status`` and logged at exit, in this order."""
        out: Dict[str, float] = {'steps': self.steps, 'overruns': self.overruns,
                                 'late_commands': self.late_commands,
                                 'refused_commands': sum(self.refused.values()),
                                 'reference_missing_steps': self.uncovered_steps}
        out.update(self.jitter.figures())
        out['fresh_command_fraction'] = round(self.fresh_command_fraction(), 6)
        out['prompt_command_fraction'] = round(self.prompt_fraction(self.max_command_age), 6)
        out['sim_time_s'] = self.sim_time_s
        for j in self.expected:
            out[f'safe_torque_off_steps/{j}'] = self.safe_off_steps[j]
        return out

    def statistics(self) -> Dict[str, object]:
        """
        Return the counters and the histograms, for a statistics file (JSON-ready).

        ``lateness_us``: step-start lateness, 1 us bin lower edge -> count; ``command_age_steps``:
        age of the applied command in steps (-1: none received yet) -> count, summed over the
        expected joints.
        """
        return {'counters': self.status_values(),
                'lateness_us': {str(k): v for k, v in self.jitter.histogram().items()},
                'command_age_steps': {str(k): v for k, v in sorted(self.command_ages.items())}}

    def safe_torque_off(self) -> bool:
        """Whether any expected joint has had a safe-torque-off step."""
        return any(self.safe_off_steps.values())


# ---------------------------------------------------------------------------- early check
@dataclass(frozen=True)
class BudgetFigures:
    """
    How the first steps of a realtime run went: the CPU they took and whether they were on time.

    ``thread_cpu_s`` is the stepping thread's CPU time over the ``steps`` steps (``wall_s`` of
    wall time), ``process_cpu_s`` the whole simulator process's (its DDS and executor threads
    too); ``late_fraction`` the steps that started more than :attr:`LATE_US` late,
    ``off_fraction`` the steps on which some expected joint had safe torque off.
    """

    steps: int
    wall_s: float
    thread_cpu_s: float
    process_cpu_s: float
    late_fraction: float
    off_fraction: float
    period_s: float

    #: A step that starts later than this (us) counts as late here.
    LATE_US = 1000.0
    #: Above this share of the period, the stepping thread alone leaves too little room.
    BUSY_LIMIT = 0.8
    #: Late steps count against the machine beyond this many times the run's limit: the
    #: first steps of a run that ends under control are often late on 1-2 % of them.
    LATE_FACTOR = 5.0

    @property
    def step_cpu_s(self) -> float:
        """Return the CPU seconds the stepping thread used per step."""
        return self.thread_cpu_s / self.steps if self.steps else 0.0

    @property
    def busy(self) -> float:
        """Return the stepping thread's CPU per step as a share of the period."""
        return self.step_cpu_s / self.period_s

    @property
    def process_load(self) -> float:
        """Return the simulator process's CPU seconds per wall second (1.0 = one core)."""
        return self.process_cpu_s / self.wall_s if self.wall_s > 0 else 0.0

    def too_slow(self, limit: float) -> bool:
        """
        Whether the machine does not keep up with the period.

        The stepping thread needs more than :attr:`BUSY_LIMIT` of the period, more than
        :attr:`LATE_FACTOR` times ``limit`` (the run's ``max_safe_torque_off``) of the steps were
        late, or more than ``limit`` of them lacked a fresh command for some joint.
        """
        return (self.busy > self.BUSY_LIMIT or self.late_fraction > self.LATE_FACTOR * limit
                or self.off_fraction > limit)

    def text(self, slow: bool) -> str:
        """Return the line the simulator logs (a warning when ``slow``)."""
        head = ('realtime: this machine looks too slow for the 1 kHz loop' if slow else
                'realtime: the machine keeps up with the 1 kHz loop')
        line = (f'{head}: in the first {self.steps} steps the stepping thread used '
                f'{self.step_cpu_s * 1e3:.3f} ms of CPU per {self.period_s * 1e3:g} ms step '
                f'({self.busy:.0%} of the period; the simulator process '
                f'{self.process_load:.2f} CPU s per s), {self.late_fraction:.1%} of the steps '
                f'started more than {self.LATE_US / 1e3:g} ms late, safe torque off on '
                f'{self.off_fraction:.1%} of them')
        if slow:
            line += ('; expect a NOT-under-control verdict (stop other work, or run the '
                     'lockstep mode)')
        return line


class CpuBudget:
    """
    Measures the first ``steps`` steps of a realtime run (:class:`BudgetFigures`), once.

    Call :meth:`due` after every step and, when it says so, :meth:`measure` (from the stepping
    thread: ``thread_time`` is that thread's CPU clock).
    """

    def __init__(self, t0: float, steps: int, *,
                 thread_time: Callable[[], float] = time.thread_time,
                 process_time: Callable[[], float] = time.process_time) -> None:
        if steps < 1:
            raise ValueError(f'steps: expected >= 1, got {steps}')
        self.steps = int(steps)
        self._t0 = t0
        self._thread_time = thread_time
        self._process_time = process_time
        self._cpu0 = (thread_time(), process_time())
        self._done = False

    def due(self, k: int) -> bool:
        """Whether step count ``k`` ends the measured window (true once)."""
        return not self._done and k >= self.steps

    def measure(self, now: float, stepper: 'RealtimeStepper') -> BudgetFigures:
        """Return the figures of the window, which ends at ``now``; the budget is done."""
        self._done = True
        steps = max(stepper.steps, 1)
        late = sum(stepper.jitter.bins[int(BudgetFigures.LATE_US):])
        return BudgetFigures(steps=stepper.steps, wall_s=now - self._t0,
                             thread_cpu_s=self._thread_time() - self._cpu0[0],
                             process_cpu_s=self._process_time() - self._cpu0[1],
                             late_fraction=late / steps,
                             off_fraction=(stepper.steps - stepper.fresh_steps) / steps,
                             period_s=stepper.dt)


# ---------------------------------------------------------------------------- waking up
class WakeLead:
    """
    How long before a deadline a sleep should end: the sleeps' own recent wake-up latency.

    A sleeping thread wakes some tens of microseconds after the time it asked for (more on a
    virtual CPU that halted meanwhile). Asking for ``deadline - lead`` and spinning the rest
    starts the step on time at the cost of the spin; a fixed spin of 0.1 ms a step cost a
    tenth of a core, most of it spent waiting after an early wake. The lead follows the
    latency: ``factor`` times its exponential moving average (weight ``alpha`` per sleep),
    within ``[low, high]`` seconds.
    """

    def __init__(self, *, low: float = 10e-6, high: float = 200e-6, factor: float = 1.5,
                 alpha: float = 0.05) -> None:
        if not 0 <= low <= high:
            raise ValueError(f'low, high: expected 0 <= low <= high, got {low!r}, {high!r}')
        if not (factor > 0 and 0 < alpha <= 1):
            raise ValueError(f'factor, alpha: expected > 0 and in (0, 1], got {factor!r}, '
                             f'{alpha!r}')
        self.low, self.high, self.factor, self.alpha = low, high, factor, alpha
        self.latency = low / factor
        self.lead = low

    def observe(self, asked: float, woke: float) -> None:
        """Learn from one sleep that was to end at ``asked`` and ended at ``woke``."""
        latency = woke - asked if woke > asked else 0.0
        self.latency += self.alpha * (latency - self.latency)
        lead = self.factor * self.latency
        self.lead = self.low if lead < self.low else (self.high if lead > self.high else lead)

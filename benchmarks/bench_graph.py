#!/usr/bin/env python3
"""Steps/s of the lockstep ROS graph against bare rclpy ping-pongs, and realtime jitter.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_graph.py [--sim-seconds 3] [--repeats 3] [--cases ...] [--json F]
        [--timeout 180] [--log-dir D]
    python benchmarks/bench_graph.py --cases composed,composed_record,bare --repeats 3

Cases (each run in its own ROS domain, 220..230, localhost-only discovery):

``composed`` / ``separate``
    ``ros2 launch exo_bringup exo.launch.yaml duration:=S layout:=...`` (lockstep). Steps/s is
    N / (t(run complete) - t(discovery complete)), both times read from the simulator's log
    lines (their ROS log stamps: ``discovery complete: simulation starts``, logged after the
    plant is built and just before state 0 is published, and ``run complete: N steps (...)``,
    logged when the last step is applied, before the end linger), so process start-up,
    discovery and shutdown are excluded.
``composed_record``
    ``composed`` with ``record:=true bag:=<temp dir>`` (the recorder subscribes to every topic;
    step 0 waits for it); timed the same way. The recorder's closing table gives the messages
    recorded and lost; the bag is removed after the run.
``bare``
    The bare message pattern the graph is compared against: ``pingpong.py sim --state-replies
    ignore`` with ``pingpong.py controllers --no-sim-time``: one /joint_states sample per step
    to 10 controller nodes in one process (10 subscriptions), 10 effort commands back (the
    controller_state replies are published but nobody subscribes, as in the unrecorded graph),
    EventsExecutor, no /clock subscribers, no physics, no control law. Same log lines, timed
    the same way.
``pingpong`` / ``pingpong_separate``
    ``benchmarks/pingpong.py`` as the graph used to be: the controllers on /clock and the sim
    waiting for the controller_state replies too; one sim process and one controllers process
    with 10 nodes (``pingpong``) or 10 controllers processes with one node each
    (``pingpong_separate``).
``main_job`` / ``main_job_norecord``
    ``ros2 run exo_bringup main_job --duration S --intention-at S/2`` (with its bag, and with
    ``--no-record``): the same launch with the main job's observer node (it holds step 0, sends
    the intention, shows progress and, without a bag, collects the controller states); timed
    from the simulator's lines in the job's ``launch.log``, against ``composed_record`` and
    ``composed`` of the same round (target >= 0.9: no observer tax).
``realtime`` / ``realtime_separate``
    ``mode:=realtime``: the simulator's exit line ``realtime counters: ...`` (step-start
    lateness, overruns, late commands, fresh-command fraction, safe-torque-off steps per
    joint) and its verdict line. ``benchmarks/bench_realtime.py`` measures realtime mode in
    more detail (histograms, recording, tracking against lockstep).

Ratios, per round (the runs of one round are close in time and share the machine's background
load), median over the rounds; also of the medians and of the best runs: ``composed/bare``
(target >= 1.0), ``composed_record/bare`` (target >= 0.8), ``main_job/composed_record`` and
``main_job_norecord/composed`` (target >= 0.9), and the older
``composed|separate / pingpong|pingpong_separate``. The targets are printed, not enforced.

Cases are interleaved (one round of every case per repeat) so that the machine's background
load spreads over them; medians over the repeats are reported. Timing is noisy on a 2-core
machine: no pass/fail thresholds. A run that does not end within ``--timeout`` is reported as
a hang (its last output lines are printed) and its processes are ended (SIGINT, then SIGKILL,
to its own process group). The load averages (``uptime``) at the start and the end are printed
and written to the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Dict, List, Optional

HERE = Path(__file__).resolve().parent
PINGPONG = HERE / 'pingpong.py'
CASES = ('composed', 'composed_record', 'separate', 'bare', 'pingpong', 'pingpong_separate',
         'realtime', 'realtime_separate', 'main_job', 'main_job_norecord')
DEFAULT_CASES = CASES
#: Lockstep graph cases (timed from the simulator's log lines).
GRAPH_CASES = ('composed', 'composed_record', 'separate')
#: Ping-pong cases (pingpong.py), timed the same way.
PINGPONG_CASES = ('bare', 'pingpong', 'pingpong_separate')
#: The main job (``ros2 run exo_bringup main_job``: the same launch with its observer node),
#: with and without the bag; timed from the simulator's lines in its launch.log.
MAIN_JOB_CASES = ('main_job', 'main_job_norecord')
#: (graph case, reference case, target ratio or None): the same-round ratios reported.
RATIOS = (('composed', 'bare', 1.0), ('composed_record', 'bare', 0.8),
          ('main_job', 'composed_record', 0.9), ('main_job_norecord', 'composed', 0.9),
          ('composed', 'pingpong', None), ('separate', 'pingpong_separate', None),
          ('separate', 'pingpong', None))
DOMAIN_FIRST, DOMAIN_LAST = 220, 230

_STAMP = re.compile(r'\[(?:INFO|WARN|ERROR|DEBUG|FATAL)\] \[(\d+)\.(\d+)\] \[([^\]]+)\]: (.*)$')
_RUN_COMPLETE = re.compile(r'run complete: (\d+) steps')
_COUNTERS = re.compile(r'realtime counters: (.*)$')
_PP_COUNTERS = re.compile(r'ping-pong counters: (.*)$')
_SLOW = re.compile(r'lockstep: (\d+) steps, (\d+) slow step')
_VERDICT = re.compile(r'realtime verdict: (under control|NOT under control): (.*)$')
_REC_ROW = re.compile(r'\[recorder\]: (/\S+)\s+(\d+)\s+(\d+|n/a)\s*$')
_REC_TOTAL = re.compile(r'\[recorder\]: Recorded (\d+) messages on (\d+) topics')
_REC_LOST = re.compile(r'\[recorder\]: (\d+) messages lost')
_DIED = re.compile(r'\[(\w+)-\d+\]: (?:process has died \[pid \d+, exit code (-?\d+)|'
                   r'process has finished cleanly \[pid \d+\])')


def ros_env(domain: int) -> Dict[str, str]:
    """This process's environment with DDS kept on the machine, in ROS domain ``domain``."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.pop('ROS_STATIC_PEERS', None)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class Proc:
    """A child process in its own process group whose output lines are collected."""

    def __init__(self, argv: List[str], env: Dict[str, str]):
        self.argv = argv
        self.lines: List[str] = []
        self.popen = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      text=True, errors='replace', start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait(self, timeout: float) -> Optional[int]:
        """Exit code, or None if still running after ``timeout`` s."""
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def interrupt(self, grace: float = 10.0, children: Optional[List[int]] = None
                  ) -> Optional[int]:
        """SIGINT to the process group; SIGKILL after ``grace`` s (also to ``children``, the
        pids a launch started in process groups of their own, if still alive). Returns the
        SIGINT result: the exit code, or None if SIGKILL was needed."""
        if self.popen.poll() is not None:
            return self.popen.returncode
        try:
            os.killpg(self.popen.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
        code = self.wait(grace)
        if code is None:
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.popen.wait()
        for pid in children or []:
            if alive(pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        return code

    def finish(self) -> None:
        self._reader.join(timeout=5.0)


_STARTED = re.compile(r'process started with pid \[(\d+)\]')


def launched_pids(lines: List[str]) -> List[int]:
    """The pids of the processes a launch reported starting."""
    return [int(m.group(1)) for ln in lines for m in [_STARTED.search(ln)] if m]


def alive(pid: int) -> bool:
    """Whether ``pid`` is a live (non-zombie) process."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[-1].split()[0] != 'Z'


def dump_stacks(pids: List[int], out_dir: Optional[Path], label: str) -> List[str]:
    """Native stacks (gdb, all threads) and command lines of the live ``pids`` of a hung run.

    Returns one summary line per process; the full gdb output goes to ``out_dir``.
    """
    summary = []
    gdb = shutil.which('gdb')
    for pid in [p for p in pids if alive(p)]:
        try:
            cmd = Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue
        text = ''
        if gdb:
            try:
                text = subprocess.run(
                    [gdb, '-p', str(pid), '-batch', '-nx', '-ex', 'set pagination off',
                     '-ex', 'thread apply all bt 25'], stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT, text=True, errors='replace', timeout=90).stdout
            except subprocess.TimeoutExpired:
                text = 'gdb timed out'
        frames = [ln for ln in text.splitlines() if ln.startswith('#')]
        top = ' | '.join(f.split(' in ', 1)[-1].split(' (')[0] for f in frames[:4])
        summary.append(f'pid {pid}: {cmd.strip()[:160]} :: {len(frames)} frames; main: {top}')
        if out_dir is not None:
            (out_dir / f'{label}_pid{pid}.gdb.txt').write_text(f'{cmd}\n\n{text}')
    return summary


def parse_log(lines: List[str], node: str) -> dict:
    """Times and counters of ``node``'s log lines (the simulator's)."""
    out: dict = {}
    for line in lines:
        m = _STAMP.search(line)
        if not m or m.group(3) != node:
            continue
        stamp = int(m.group(1)) + int(m.group(2).ljust(9, '0')[:9]) / 1e9
        text = m.group(4)
        if text.startswith('discovery complete'):
            out['t_start'] = stamp
        elif _RUN_COMPLETE.search(text):
            out['t_end'] = stamp
            out['steps'] = int(_RUN_COMPLETE.search(text).group(1))
        elif _COUNTERS.search(text) or _PP_COUNTERS.search(text):
            body = (_COUNTERS.search(text) or _PP_COUNTERS.search(text)).group(1)
            counters = {}
            for item in body.split(', '):
                key, _, value = item.partition('=')
                try:
                    counters[key.strip()] = float(value)
                except ValueError:
                    counters[key.strip()] = value
            out['counters'] = counters
        elif _SLOW.search(text):
            out['slow_steps'] = int(_SLOW.search(text).group(2))
        elif text.startswith('step 0 completed after a wait'):
            out['t_step0_done'] = stamp
    if 't_start' in out and 't_end' in out and out.get('steps'):
        out['run_s'] = out['t_end'] - out['t_start']
        out['steps_per_s'] = out['steps'] / out['run_s'] if out['run_s'] > 0 else float('nan')
        if 't_step0_done' in out and out['t_end'] > out['t_step0_done']:
            # step 0 waited more than step_timeout (a start-up effect, inside the timed window)
            out['step0_wait_s'] = out['t_step0_done'] - out['t_start']
            out['steps_per_s_after_step0'] = (out['steps'] - 1) / (out['t_end']
                                                                   - out['t_step0_done'])
    return out


def warnings_of(lines: List[str]) -> List[str]:
    """The WARN/ERROR log lines (lost/late commands, zero torque, stalls, tracebacks)."""
    keep = [ln for ln in lines if '[WARN]' in ln or '[ERROR]' in ln or 'Traceback' in ln]
    return keep[:20]


def verdict_of(lines: List[str]) -> Optional[dict]:
    """The simulator's ``realtime verdict: ...`` line: ``{'ok': bool, 'text': str}`` or None."""
    for line in lines:
        m = _VERDICT.search(line)
        if m:
            return {'ok': m.group(1) == 'under control', 'text': m.group(0)}
    return None


def recorder_table(lines: List[str]) -> Optional[dict]:
    """The recorder's closing table: messages, topics, lost (total and by topic); None if absent.

    ``lost`` is the sum of the per-topic ``lost`` column (topics with ``n/a`` not counted);
    ``lost_logged`` the recorder's own ``N messages lost`` line (absent when nothing was lost).
    """
    out: dict = {}
    rows: Dict[str, tuple] = {}
    for line in lines:
        m = _REC_TOTAL.search(line)
        if m:
            out['messages'], out['topics'] = int(m.group(1)), int(m.group(2))
            continue
        m = _REC_ROW.search(line)
        if m:
            rows[m.group(1)] = (int(m.group(2)), m.group(3))
            continue
        m = _REC_LOST.search(line)
        if m:
            out['lost_logged'] = int(m.group(1))
    if not out and not rows:
        return None
    out['lost'] = sum(int(lost) for _, lost in rows.values() if lost != 'n/a')
    out['lost_by_topic'] = {t: int(lost) for t, (_, lost) in rows.items()
                            if lost not in ('0', 'n/a')}
    out['count_by_topic'] = {t: n for t, (n, _) in rows.items()}
    return out


def short_topics(recorder: Optional[dict], steps: int) -> Dict[str, int]:
    """Lockstep: the per-step topics the recorder has fewer than ``steps`` messages of, and how
    many fewer. The recorder's ``lost`` counts only gaps after its first message of a topic,
    so messages sent before its subscription matched do not show there."""
    counts = (recorder or {}).get('count_by_topic', {})
    per_step = [t for t in counts if t == '/joint_states' or t.endswith('/effort_command')
                or t.endswith('/controller_state')]
    return {t: steps - counts[t] for t in sorted(per_step) if counts[t] < steps}


def process_exit_codes(lines: List[str]) -> Dict[str, int]:
    """Exit code of each process of a launch, by executable (``sim_node``, ``recorder``, ...),
    from the launch's ``process has died`` / ``process has finished cleanly`` lines; for
    several processes of one executable (``mfanftsmc_node`` in ``separate``), the worst code
    (non-zero wins)."""
    codes: Dict[str, int] = {}
    for line in lines:
        m = _DIED.search(line)
        if not m:
            continue
        code = int(m.group(2)) if m.group(2) is not None else 0
        name = m.group(1)
        if codes.get(name, 0) == 0:
            codes[name] = code
    return codes


def workspace_error(prog: str) -> Optional[str]:
    """Return the one-line usage error when ``ros2`` or the workspace is missing, else None."""
    if shutil.which('ros2') is None or 'EXO_ROOT' not in os.environ:
        return (f'{prog}: error: the ros2 command and the workspace are not on this shell: '
                'source env.sh first')
    return None


def make_log_dir(path: Optional[str]) -> Optional[Path]:
    """``--log-dir``: the folder (created) or None."""
    if not path:
        return None
    log_dir = Path(path)
    log_dir.mkdir(parents=True, exist_ok=True)
    return log_dir


def uptime_line() -> str:
    """``uptime``'s output (the load averages of the shared machine), or os.getloadavg()."""
    try:
        out = subprocess.run(['uptime'], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                             text=True, timeout=10).stdout.strip()
        if out:
            return out
    except (OSError, subprocess.TimeoutExpired):
        pass
    return 'load average: ' + ', '.join(f'{v:.2f}' for v in os.getloadavg())


def tree_state() -> dict:
    """The repository's HEAD and its modified files: what the measured code was (others may be
    editing the tree while a benchmark runs; the packages are symlink-installed)."""
    def git(*args: str) -> str:
        try:
            return subprocess.run(['git', '-C', str(HERE.parent), *args],
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                  timeout=30).stdout.strip()
        except (OSError, subprocess.TimeoutExpired):
            return ''
    return {'head': git('rev-parse', '--short', 'HEAD'),
            'modified': [ln for ln in git('status', '--short', '--untracked-files=no',
                                          '--', 'ros2_ws', 'tools').splitlines() if ln]}


def bag_bytes(path: Path) -> int:
    """Total size of the files of a bag folder (0 if absent)."""
    if not path.is_dir():
        return 0
    return sum(f.stat().st_size for f in path.rglob('*') if f.is_file())


def run_case(case: str, sim_seconds: float, domain: int, timeout: float,
             log_dir: Optional[Path] = None, label: str = 'run') -> dict:
    """One run of ``case``; returns its parsed figures and the raw facts (exit codes, hang)."""
    env = ros_env(domain)
    steps = int(round(sim_seconds * 1000))
    result: dict = {'case': case, 'domain': domain}
    wall0 = time.monotonic()
    result['load_before'] = [round(v, 2) for v in os.getloadavg()]
    if case in PINGPONG_CASES:
        python = sys.executable
        sim_argv = [python, str(PINGPONG), 'sim', '--steps', str(steps)]
        if case == 'bare':
            ctl = [Proc([python, str(PINGPONG), 'controllers', '--no-sim-time'], env)]
            sim_argv += ['--state-replies', 'ignore']
        elif case == 'pingpong':
            ctl = [Proc([python, str(PINGPONG), 'controllers'], env)]
        else:
            from exo_description.model import ACTUATED_JOINTS
            ctl = [Proc([python, str(PINGPONG), 'controllers', '--joints', j], env)
                   for j in ACTUATED_JOINTS]
        sim = Proc(sim_argv, env)
        code = sim.wait(timeout)
        result['hang'] = code is None
        if code is None:
            result['stacks'] = dump_stacks([p.popen.pid for p in [sim] + ctl], log_dir,
                                           label)
            sim.interrupt()
        result['exit_code'] = sim.popen.returncode
        ctl_codes = [c.interrupt() for c in ctl]
        result['controllers_exit_codes'] = ctl_codes
        result['controllers_needed_sigkill'] = sum(c is None for c in ctl_codes)
        for p in [sim] + ctl:
            p.finish()
        lines = sim.lines + [ln for c in ctl for ln in c.lines]
        result.update(parse_log(sim.lines, 'pingpong_sim'))
    elif case in MAIN_JOB_CASES:
        tmp = Path(tempfile.mkdtemp(prefix='bench_graph_main_job_'))
        argv = ['ros2', 'run', 'exo_bringup', 'main_job', '--duration', f'{sim_seconds:g}',
                '--intention-at', f'{sim_seconds / 2:g}', '--out', str(tmp / 'out')]
        if case == 'main_job_norecord':
            argv.append('--no-record')
        job = Proc(argv, env)
        code = job.wait(timeout)
        result['hang'] = code is None
        if code is None:
            result['sigint_exit_code'] = job.interrupt(grace=20.0)
        result['exit_code'] = job.popen.returncode
        job.finish()
        log = tmp / 'out' / 'launch.log'
        launch_lines = log.read_text(errors='replace').splitlines() if log.is_file() else []
        lines = job.lines + launch_lines
        result.update(parse_log(launch_lines, 'sim_node'))
        result['process_exit_codes'] = process_exit_codes(launch_lines)
        if case == 'main_job':
            result['recorder'] = recorder_table(launch_lines)
            result['missing_at_start'] = short_topics(result['recorder'], steps)
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        layout = 'separate' if case.endswith('separate') else 'composed'
        mode = 'realtime' if case.startswith('realtime') else 'lockstep'
        argv = ['ros2', 'launch', 'exo_bringup', 'exo.launch.yaml',
                f'duration:={sim_seconds}', f'layout:={layout}', f'mode:={mode}']
        tmp = None
        if case == 'composed_record':
            tmp = Path(tempfile.mkdtemp(prefix='bench_graph_'))
            argv += ['record:=true', f'bag:={tmp / "bag"}']
        launch = Proc(argv, env)
        code = launch.wait(timeout)
        result['hang'] = code is None
        if code is None:
            children = launched_pids(launch.lines)
            result['stacks'] = dump_stacks(children, log_dir, label)
            result['sigint_exit_code'] = launch.interrupt(grace=20.0, children=children)
        result['exit_code'] = launch.popen.returncode
        launch.finish()
        lines = launch.lines
        result.update(parse_log(lines, 'sim_node'))
        result['process_exit_codes'] = process_exit_codes(lines)
        if mode == 'realtime':
            result['verdict'] = verdict_of(lines)
        if tmp is not None:
            result['recorder'] = recorder_table(lines)
            result['missing_at_start'] = short_topics(result['recorder'], steps)
            result['bag_bytes'] = bag_bytes(tmp / 'bag')
            shutil.rmtree(tmp, ignore_errors=True)
    result['wall_total_s'] = time.monotonic() - wall0
    result['warnings'] = warnings_of(lines)
    if log_dir is not None:
        (log_dir / f'{label}.log').write_text('\n'.join(lines) + '\n')
    if result['hang']:
        result['tail'] = lines[-30:]
    return result


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or the platform's processor string."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def simd_level() -> str:
    """numpy's dispatched SIMD groups found on this CPU, and OpenBLAS's kernel (core name)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
        from numpy._core._multiarray_umath import __cpu_dispatch__ as dispatch
        found = [f for f in dispatch if features.get(f)]
    except ImportError:
        found = []
    from exo_graph.numerics import blas_core
    return (f'numpy SIMD {" ".join(found) or "baseline only"}; OpenBLAS kernel '
            f'{blas_core() or "unknown"}')


def machine_line() -> str:
    """CPU model, SIMD level, CPU count, load averages, Python: the context of the figures."""
    load = ', '.join(f'{v:.2f}' for v in os.getloadavg())
    return (f'{time.strftime("%Y-%m-%d %H:%M:%S %Z")}; {cpu_model()}; {simd_level()}; '
            f'{os.cpu_count()} CPU(s); load average (1, 5, 15 min) {load}; Python '
            f'{platform.python_version()}')


def _median(values):
    values = [v for v in values if v is not None and v == v]
    return statistics.median(values) if values else float('nan')


def summarize(results: List[dict]) -> dict:
    """Medians per case, the graph/ping-pong ratios and the realtime counters."""
    by_case: Dict[str, List[dict]] = {}
    for r in results:
        by_case.setdefault(r['case'], []).append(r)
    summary: dict = {}
    for case, runs in by_case.items():
        s = {'runs': len(runs), 'hangs': sum(r['hang'] for r in runs),
             'failed': sum(1 for r in runs if r.get('exit_code') not in (0,)),
             'wall_total_s': _median([r['wall_total_s'] for r in runs])}
        if not case.startswith('realtime'):
            s['steps_per_s'] = _median([r.get('steps_per_s') for r in runs])
            s['steps_per_s_best'] = max((r['steps_per_s'] for r in runs
                                         if r.get('steps_per_s') == r.get('steps_per_s')
                                         and r.get('steps_per_s')), default=float('nan'))
            s['steps_per_s_all'] = [round(r.get('steps_per_s', float('nan')), 1) for r in runs]
            s['rtf'] = s['steps_per_s'] / 1000.0
        if case in PINGPONG_CASES:
            s['max_step_wait_ms'] = max((r.get('counters', {}).get('max_step_wait_ms', 0.0)
                                         for r in runs), default=float('nan'))
            s['stray_replies'] = sum(r.get('counters', {}).get('stray_replies', 0)
                                     for r in runs)
            s['controllers_needed_sigkill'] = sum(r.get('controllers_needed_sigkill', 0)
                                                  for r in runs)
        if case in GRAPH_CASES + MAIN_JOB_CASES:
            s['slow_steps'] = sum(r.get('slow_steps', 0) for r in runs)
            s['step0_waits_s'] = [round(r['step0_wait_s'], 2) for r in runs
                                  if r.get('step0_wait_s')]
        if case in ('composed_record', 'main_job'):
            recs = [r.get('recorder') or {} for r in runs]
            s['recorded_messages'] = [rec.get('messages') for rec in recs]
            s['lost_messages'] = [rec.get('lost') for rec in recs]
            s['missing_vs_steps'] = [sum((r.get('missing_at_start') or {}).values())
                                     for r in runs]
            s['bag_mib'] = _median([r.get('bag_bytes', 0) / 2 ** 20 for r in runs
                                    if r.get('bag_bytes')])
        if case.startswith('realtime'):
            keys = sorted({k for r in runs for k in r.get('counters', {})})
            med = {}
            for k in keys:
                vals = [r['counters'][k] for r in runs
                        if isinstance(r.get('counters', {}).get(k), float)]
                if vals:
                    med[k] = _median(vals)
            s['counters_median'] = med
            s['under_control'] = sum(bool((r.get('verdict') or {}).get('ok')) for r in runs)
            s['jitter_max_us_worst'] = max((r.get('counters', {}).get('jitter_max_us', 0.0)
                                            for r in runs), default=float('nan'))
            s['safe_torque_off_steps_total'] = [
                sum(v for k, v in r.get('counters', {}).items()
                    if k.startswith('safe_torque_off') and isinstance(v, float))
                for r in runs]
        summary[case] = s
    # graph / ping-pong: the median of the ratios within a round (runs close in time share the
    # machine's background load), the ratio of the medians and the ratio of the best runs
    ratios = {}
    per_round_sps: Dict[str, Dict[int, float]] = {}
    for r in results:
        per_round_sps.setdefault(r['case'], {})[r.get('round', 0)] = r.get('steps_per_s',
                                                                           float('nan'))
    for case, ref, target in RATIOS:
        g, pp = per_round_sps.get(case), per_round_sps.get(ref)
        if not g or not pp:
            continue
        per_round = {k: g[k] / pp[k] for k in sorted(set(g) & set(pp))
                     if g[k] == g[k] and pp[k] == pp[k] and pp[k] > 0}
        best_g = max((v for v in g.values() if v == v), default=float('nan'))
        best_pp = max((v for v in pp.values() if v == v), default=float('nan'))
        med_ref = summary[ref]['steps_per_s']
        ratios[f'{case}/{ref}'] = {
            'median_per_round': _median(list(per_round.values())),
            'per_round': [round(v, 3) for v in per_round.values()],
            'of_medians': (summary[case]['steps_per_s'] / med_ref if med_ref == med_ref
                           and med_ref else float('nan')),
            'of_best': best_g / best_pp if best_pp == best_pp and best_pp else float('nan'),
            'target': target}
    summary['ratios'] = ratios
    return summary


def print_summary(summary: dict, results: List[dict], sim_seconds: float) -> None:
    print(f'\n== lockstep graph vs ping-pong ({sim_seconds:g} s of sim time = '
          f'{int(round(sim_seconds * 1000))} steps per run; medians) ==')
    for case in GRAPH_CASES + MAIN_JOB_CASES + PINGPONG_CASES:
        s = summary.get(case)
        if not s:
            continue
        extra = ''
        if case in PINGPONG_CASES:
            extra = (f'  max step wait {s["max_step_wait_ms"]:.1f} ms, stray replies '
                     f'{s["stray_replies"]:g}')
        else:
            extra = f'  slow steps (>1 s) {s["slow_steps"]}'
        if case in ('composed_record', 'main_job'):
            extra += (f'; recorded {s["recorded_messages"]}, lost {s["lost_messages"]}, '
                      f'per-step messages missing (fewer than steps) {s["missing_vs_steps"]}, '
                      f'bag {s["bag_mib"]:.1f} MiB')
        print(f'{case:<18} {s["steps_per_s"]:8.1f} steps/s  (RTF {s["rtf"]:.3f}; best '
              f'{s["steps_per_s_best"]:.1f}; runs '
              f'{s["steps_per_s_all"]}; hangs {s["hangs"]}, failed {s["failed"]}){extra}')
    for name, value in summary['ratios'].items():
        target = '' if value['target'] is None else f' (target >= {value["target"]:g})'
        print(f'ratio {name:<28} {value["median_per_round"]:.3f} median per round '
              f'{value["per_round"]}{target}, {value["of_medians"]:.3f} of the medians, '
              f'{value["of_best"]:.3f} of the best runs')
    for case in ('realtime', 'realtime_separate'):
        s = summary.get(case)
        if not s:
            continue
        c = s['counters_median']
        print(f'\n== {case} ({sim_seconds:g} s; medians of {s["runs"]} run(s)) ==')
        print(f'steps {c.get("steps", float("nan")):.0f}, overruns {c.get("overruns", 0):.0f}, '
              f'late_commands {c.get("late_commands", 0):.0f}, jitter mean '
              f'{c.get("jitter_mean_us", float("nan")):.1f} us, std '
              f'{c.get("jitter_std_us", float("nan")):.1f} us, max '
              f'{c.get("jitter_max_us", float("nan")):.1f} us (worst run '
              f'{s["jitter_max_us_worst"]:.1f} us); p50 / p99 '
              f'{c.get("jitter_p50_us", float("nan")):.0f} / '
              f'{c.get("jitter_p99_us", float("nan")):.0f} us; fresh_command_fraction '
              f'{c.get("fresh_command_fraction", float("nan")):.3f}; under control in '
              f'{s["under_control"]} of {s["runs"]} run(s)')
        sto = [v for k, v in c.items() if k.startswith('safe_torque_off')]
        if sto:
            print(f'safe-torque-off steps per joint (of {c.get("steps", float("nan")):.0f}): '
                  f'median over joints {_median(sto):.0f}, range {min(sto):.0f}..'
                  f'{max(sto):.0f}; all joints per run: {s["safe_torque_off_steps_total"]}')
    odd = [r for r in results if r['hang'] or r.get('exit_code') != 0 or r['warnings']]
    if odd:
        print('\n== runs with hangs, failures or warnings ==')
        for r in odd:
            print(f'{r["case"]} (domain {r["domain"]}): exit {r.get("exit_code")}, hang '
                  f'{r["hang"]}, {len(r["warnings"])} warning line(s)')
            for line in r['warnings'][:5]:
                print(f'    {line}')
            for line in r.get('stacks', []):
                print(f'  stack: {line}')
            for line in r.get('tail', []):
                print(f'  | {line}')


def markdown_summary(summary: dict, sim_seconds: float) -> str:
    """The lockstep and ratio tables (markdown), with the machine's load at start and end."""
    steps = int(round(sim_seconds * 1000))
    out = [f'Lockstep, {sim_seconds:g} s of sim time = {steps} steps per run. '
           f'Start: {summary["machine"]["uptime_start"]}; end: '
           f'{summary["machine"]["uptime_end"]}.', '',
           '| case | steps/s median (best) | RTF | runs (steps/s) | hangs / failed | notes |',
           '| --- | --- | --- | --- | --- | --- |']
    for case in GRAPH_CASES + MAIN_JOB_CASES + PINGPONG_CASES:
        s = summary.get(case)
        if not s:
            continue
        if case in PINGPONG_CASES:
            note = (f'max step wait {s["max_step_wait_ms"]:.0f} ms, stray replies '
                    f'{s["stray_replies"]:g}')
        else:
            note = f'slow steps (>1 s) {s["slow_steps"]}'
            if s['step0_waits_s']:
                note += f' (step 0 waited {", ".join(map(str, s["step0_waits_s"]))} s)'
        if case in ('composed_record', 'main_job'):
            lost = ', '.join(str(v) for v in s['lost_messages'])
            missing = ', '.join(str(v) for v in s['missing_vs_steps'])
            note += (f'; lost messages per run: {lost}; per-step messages missing per run: '
                     f'{missing}; bag {s["bag_mib"]:.1f} MiB')
        runs = ', '.join(f'{v:.0f}' for v in s['steps_per_s_all'])
        out.append(f'| `{case}` | {s["steps_per_s"]:.0f} ({s["steps_per_s_best"]:.0f}) | '
                   f'{s["rtf"]:.3f} | {runs} | {s["hangs"]} / {s["failed"]} | {note} |')
    if summary['ratios']:
        out += ['', '| ratio | median of same-round ratios (per round) | target | of medians | '
                'of best runs |', '| --- | --- | --- | --- | --- |']
        for name, v in summary['ratios'].items():
            target = '' if v['target'] is None else f'>= {v["target"]:g}'
            rounds = ', '.join(f'{x:.2f}' for x in v['per_round'])
            out.append(f'| {name} | {v["median_per_round"]:.2f} ({rounds}) | {target} | '
                       f'{v["of_medians"]:.2f} | {v["of_best"]:.2f} |')
    return '\n'.join(out) + '\n'


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bench_graph.py', description=__doc__.split('\n')[0])
    p.add_argument('--sim-seconds', type=float, default=3.0,
                   help='sim time per run, s (default 3)')
    p.add_argument('--repeats', type=int, default=3, help='runs per case (default 3)')
    p.add_argument('--cases', default=','.join(DEFAULT_CASES),
                   help=f'comma-separated subset of {", ".join(CASES)} (default: all)')
    p.add_argument('--timeout', type=float, default=180.0,
                   help='wall s after which a run counts as a hang (default 180)')
    p.add_argument('--json', default=None, help='also write every run and the summary here')
    p.add_argument('--markdown', default=None,
                   help='also write the tables (markdown) to this file')
    p.add_argument('--log-dir', default=None,
                   help="write each run's full output (and gdb stacks of hung processes) here")
    return p


def main(args=None) -> int:
    ns = _parser().parse_args(args)
    cases = [c.strip() for c in ns.cases.split(',') if c.strip()]
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        print(f'bench_graph.py: error: --cases: unknown {bad or cases}; known: '
              f'{", ".join(CASES)}', file=sys.stderr)
        return 2
    if not (ns.sim_seconds > 0 and ns.repeats >= 1 and ns.timeout > 0):
        print('bench_graph.py: error: --sim-seconds and --timeout must be > 0, --repeats >= 1',
              file=sys.stderr)
        return 2
    error = workspace_error('bench_graph.py')
    if error:
        print(error, file=sys.stderr)
        return 2
    log_dir = make_log_dir(ns.log_dir)
    start_line = machine_line()
    start_uptime = uptime_line()
    start_tree = tree_state()
    print(f'start: {start_line}\nuptime: {start_uptime}\ntree: {start_tree}', flush=True)
    results = []
    domains = list(range(DOMAIN_FIRST, DOMAIN_LAST + 1))
    n = 0
    try:
        for rep in range(ns.repeats):
            for case in cases:
                domain = domains[n % len(domains)]
                n += 1
                r = run_case(case, ns.sim_seconds, domain, ns.timeout, log_dir,
                             f'{rep + 1:02d}_{case}')
                r['round'] = rep + 1
                results.append(r)
                sps = r.get('steps_per_s')
                what = f'{sps:.1f} steps/s' if sps else ''
                if r.get('step0_wait_s'):
                    what += (f' (step 0 waited {r["step0_wait_s"]:.1f} s; '
                             f'{r["steps_per_s_after_step0"]:.1f} steps/s after it)')
                if case == 'composed_record' and r.get('recorder'):
                    what += (f', recorded {r["recorder"].get("messages")}, lost '
                             f'{r["recorder"].get("lost")}')
                if 'counters' in r and case.startswith('realtime'):
                    c = r['counters']
                    what = (f'jitter p50 {c.get("jitter_p50_us")} us, p99 '
                            f'{c.get("jitter_p99_us")} us, max {c.get("jitter_max_us")} us, '
                            f'late {c.get("late_commands")}, fresh '
                            f'{c.get("fresh_command_fraction")}; '
                            + ((r.get('verdict') or {}).get('text') or 'no verdict line'))
                print(f'[{rep + 1}/{ns.repeats}] {case:<18} load {r["load_before"][0]:.2f} '
                      f'exit {r.get("exit_code")} '
                      f'{"HANG " if r["hang"] else ""}{what} (whole run '
                      f'{r["wall_total_s"]:.1f} s)', flush=True)
                continue
    except KeyboardInterrupt:
        print('bench_graph.py: interrupted; summary of the runs so far', file=sys.stderr)
    if not results:
        return 130
    summary = summarize(results)
    print_summary(summary, results, ns.sim_seconds)
    end_line = machine_line()
    end_uptime = uptime_line()
    print(f'\nstart: {start_line}\nend:   {end_line}\nuptime at the start: {start_uptime}'
          f'\nuptime at the end:   {end_uptime}')
    summary['machine'] = {'start': start_line, 'end': end_line, 'uptime_start': start_uptime,
                          'uptime_end': end_uptime}
    summary['tree'] = {'start': start_tree, 'end': tree_state()}
    if ns.markdown:
        Path(ns.markdown).write_text(markdown_summary(summary, ns.sim_seconds))
    if ns.json:
        Path(ns.json).write_text(json.dumps({'sim_seconds': ns.sim_seconds, 'runs': results,
                                             'summary': summary}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""
Realtime settings of one thread (ROS-free): SCHED_FIFO, CPU affinity, locked memory, no GC.

The realtime mode's 1 kHz threads (the simulator's stepping thread, the controller process's
executor thread) ask for what a realtime control loop gets on a real device, where the system
permits it (root, or CAP_SYS_NICE / CAP_IPC_LOCK and RLIMIT_MEMLOCK):

* ``SCHED_FIFO`` at a priority (``os.sched_setscheduler`` on the calling thread; the kernel's
  realtime throttling, ``/proc/sys/kernel/sched_rt_runtime_us``, still leaves the other tasks
  5 % of each core);
* a CPU affinity (the calling thread only: on Linux, pid 0 is the calling thread), so that the
  simulator and the controllers run on different cores;
* with ``whole_process``, both for every thread the process already has (rclpy's and Fast DDS's
  threads, which deliver the messages) and so for the threads they start;
* with ``receive_priority``, SCHED_FIFO (and the same CPUs) for the process's Fast DDS
  shared-memory receive threads only (``dds.shm.<port>``, which take a sample off the
  transport and wake the executor): a process whose executor thread is SCHED_FIFO but whose
  receive thread is not gets its input only when the CPU has nothing else to run, so a busy
  ordinary thread on the same CPU (a recorder compressing a chunk) delays every input by
  milliseconds;
* a short interpreter switch interval (``sys.setswitchinterval``): a thread waiting for the GIL
  asks for it after this long (default 5 ms, as long as five steps);
* ``mlockall(MCL_CURRENT | MCL_FUTURE)`` for the process, so that no page fault stalls a step;
* the garbage collector frozen and disabled while the loop runs (:class:`GcPaused`): the loop
  allocates few cyclic objects, and a collection pause is milliseconds.

:func:`apply` never raises for what is not permitted: it returns one line per setting, which
the node logs (info when applied, a warning when not), so that a run on an unprivileged machine
still runs and says what it lacks.
"""

from __future__ import annotations

import ctypes
import gc
import os
import sys
from typing import List, NamedTuple, Optional, Sequence

__all__ = ['Setting', 'apply', 'GcPaused', 'receive_threads', 'RECEIVE_THREAD_PREFIX']

_MCL_CURRENT, _MCL_FUTURE = 1, 2
#: Name prefix of Fast DDS's shared-memory receive threads (``dds.shm.<port>``; Fast DDS 2.14
#: names its threads, ``dds.shm.wdog`` is the segments' watchdog, not a receiver).
RECEIVE_THREAD_PREFIX = 'dds.shm.'
_NOT_RECEIVERS = ('dds.shm.wdog',)


class Setting(NamedTuple):
    """One realtime setting: whether it was applied, and the line that says so."""

    ok: bool
    text: str


def _threads(whole_process: bool) -> List[int]:
    if not whole_process:
        return [0]
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return [0]


def receive_threads(task_dir: str = '/proc/self/task') -> List[int]:
    """
    Return the thread ids of this process's Fast DDS shared-memory receive threads.

    Parameters
    ----------
    task_dir : str
        The process's task folder (``/proc/<pid>/task``; default this process).

    Returns
    -------
    list of int
        Ids of the threads named ``dds.shm.<port>`` (not the watchdog), in id order; empty
        where the names cannot be read.

    """
    out = []
    try:
        tids = sorted(int(t) for t in os.listdir(task_dir))
    except OSError:
        return out
    for tid in tids:
        try:
            with open(os.path.join(task_dir, str(tid), 'comm'), encoding='utf-8') as stream:
                name = stream.read().strip()
        except OSError:
            continue  # the thread ended meanwhile
        if name.startswith(RECEIVE_THREAD_PREFIX) and name not in _NOT_RECEIVERS:
            out.append(tid)
    return out


def _receivers(priority: int, cpus: Optional[Sequence[int]]) -> Setting:
    tids = receive_threads()
    if not tids:
        return Setting(False, 'no Fast DDS shared-memory receive thread (dds.shm.*) found: '
                              'their scheduling is left alone')
    try:
        wanted = None
        if cpus:
            wanted = {c for c in cpus if c in _allowed_cpus()} or None
        for tid in tids:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
                if wanted:
                    os.sched_setaffinity(tid, wanted)
            except ProcessLookupError:
                pass
    except (OSError, AttributeError) as exc:
        return Setting(False, f'SCHED_FIFO priority {priority} for the DDS receive threads not '
                              f'permitted ({exc}): they run with the default scheduler')
    where = f' on CPU {",".join(str(c) for c in sorted(wanted))}' if wanted else ''
    return Setting(True, f'SCHED_FIFO priority {priority}{where} for the {len(tids)} DDS '
                         'shared-memory receive thread(s)')


def _who(whole_process: bool) -> str:
    return 'every thread of the process' if whole_process else 'the thread'


def _fifo(priority: int, whole_process: bool) -> Setting:
    try:
        low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(
            os.SCHED_FIFO)
        if not low <= priority <= high:
            return Setting(False, f'SCHED_FIFO priority {priority} is outside {low}..{high}: '
                                  'not applied')
        for tid in _threads(whole_process):
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            except ProcessLookupError:
                pass  # the thread ended meanwhile
    except (OSError, AttributeError) as exc:
        return Setting(False, f'SCHED_FIFO priority {priority} not permitted ({exc}): running '
                              'with the default scheduler')
    return Setting(True, f'SCHED_FIFO priority {priority} ({_who(whole_process)})')


def _allowed_cpus() -> set:
    """
    Return the CPUs this process may be pinned to (its cgroup's), not only those it runs on.

    A thread's own affinity is no guide: after ``whole_process`` pinned every thread to one
    CPU, the simulator's stepping thread must still be able to move to another.
    """
    try:
        text = open('/sys/fs/cgroup/cpuset.cpus.effective', encoding='ascii').read().strip()
        cpus = set()
        for part in text.split(','):
            low, _, high = part.partition('-')
            cpus.update(range(int(low), int(high or low) + 1))
        if cpus:
            return cpus
    except (OSError, ValueError):
        pass
    return set(range(os.cpu_count() or 1))


def _affinity(cpus: Sequence[int], whole_process: bool) -> Setting:
    try:
        available = _allowed_cpus()
        wanted = {c for c in cpus if c in available}
        if not wanted:
            return Setting(False, f'CPU affinity {sorted(cpus)}: none of these CPUs is '
                                  f'available (have {sorted(available)}): not pinned')
        for tid in _threads(whole_process):
            try:
                os.sched_setaffinity(tid, wanted)
            except ProcessLookupError:
                pass
    except (OSError, AttributeError) as exc:
        return Setting(False, f'CPU affinity {sorted(cpus)} not permitted ({exc}): not pinned')
    return Setting(True, f'pinned to CPU {",".join(str(c) for c in sorted(wanted))} '
                         f'({_who(whole_process)})')


def _lock_memory() -> Setting:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            err = ctypes.get_errno()
            return Setting(False, f'mlockall not permitted ({os.strerror(err)}): memory not '
                                  'locked')
    except (OSError, AttributeError) as exc:
        return Setting(False, f'mlockall unavailable ({exc}): memory not locked')
    return Setting(True, 'memory locked (mlockall)')


def apply(*, priority: int = 0, cpus: Optional[Sequence[int]] = None,
          lock_memory: bool = False, whole_process: bool = False,
          switch_interval: Optional[float] = None,
          receive_priority: int = 0) -> List[Setting]:
    """
    Apply the realtime settings to the calling thread (and, for memory, the process).

    Parameters
    ----------
    priority : int
        SCHED_FIFO priority (1..99); 0 leaves the scheduler alone.
    cpus : sequence of int, optional
        CPUs the calling thread may run on; None or empty leaves the affinity alone.
    lock_memory : bool
        Lock the process's memory (``mlockall``).
    whole_process : bool
        Apply the priority and the affinity to every thread the process has now, not only the
        calling one (threads started later inherit them from the thread that starts them).
    switch_interval : float, optional
        The interpreter's thread switch interval (s); None leaves it alone.
    receive_priority : int
        SCHED_FIFO priority (1..99) of the process's Fast DDS shared-memory receive threads,
        pinned to ``cpus`` (when given); 0 leaves them alone. Ask once the process's DDS
        participant exists (its first node): the threads are started with it.

    Returns
    -------
    list of Setting
        One entry per requested setting, in the order above; nothing is raised.

    """
    out: List[Setting] = []
    if priority:
        out.append(_fifo(int(priority), whole_process))
    if cpus:
        out.append(_affinity([int(c) for c in cpus], whole_process))
    if lock_memory:
        out.append(_lock_memory())
    if receive_priority:
        out.append(_receivers(int(receive_priority), cpus))
    if switch_interval is not None:
        sys.setswitchinterval(switch_interval)
        out.append(Setting(True, f'interpreter switch interval {switch_interval * 1e6:g} us'))
    return out


class GcPaused:
    """
    Context manager: collect once, then freeze and disable the garbage collector inside.

    On exit the collector is enabled again (if it was) and the frozen objects are released to
    it. Reference counting still frees every acyclic object at once; only cycles wait.
    """

    def __enter__(self) -> 'GcPaused':
        self._was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        return self

    def __exit__(self, *exc) -> None:
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()

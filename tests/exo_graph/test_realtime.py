"""Tests of :mod:`exo_graph.realtime`: each setting reports itself and never raises."""

import gc
import os
import threading

import pytest

from exo_graph import realtime


def _in_thread(fn):
    """Run ``fn`` in a fresh thread (the settings apply to the calling thread only)."""
    out = {}
    t = threading.Thread(target=lambda: out.setdefault('r', fn()))
    t.start()
    t.join()
    return out['r']


def test_nothing_requested_applies_nothing():
    assert realtime.apply() == []


def test_out_of_range_priority_is_reported_not_raised():
    (setting,) = _in_thread(lambda: realtime.apply(priority=500))
    assert not setting.ok and 'outside' in setting.text


def test_fifo_and_affinity_apply_to_the_calling_thread_only():
    cpu = sorted(os.sched_getaffinity(0))[0]

    def inside():
        settings = realtime.apply(priority=10, cpus=[cpu])
        return settings, os.sched_getscheduler(0), os.sched_getaffinity(0)

    settings, policy, affinity = _in_thread(inside)
    assert len(settings) == 2
    if settings[0].ok:              # permitted here (root): the thread got it
        assert policy == os.SCHED_FIFO
        assert settings[0].text == 'SCHED_FIFO priority 10 (the thread)'
    else:                           # not permitted: said so, and nothing changed
        assert 'not permitted' in settings[0].text
    assert settings[1].ok and affinity == {cpu}
    # this (the test's) thread is untouched
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_affinity_to_missing_cpus_is_reported():
    (setting,) = _in_thread(lambda: realtime.apply(cpus=[4096]))
    assert not setting.ok and 'none of these CPUs' in setting.text


def test_gc_paused_disables_and_restores():
    assert gc.isenabled()
    with realtime.GcPaused():
        assert not gc.isenabled()
        assert gc.get_freeze_count() > 0
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_switch_interval_is_set_and_reported():
    import sys
    before = sys.getswitchinterval()
    try:
        (setting,) = realtime.apply(switch_interval=0.0002)
        assert setting.ok and setting.text == 'interpreter switch interval 200 us'
        assert sys.getswitchinterval() == pytest.approx(0.0002)
    finally:
        sys.setswitchinterval(before)


def test_whole_process_reaches_every_thread():
    import threading as th
    cpu = sorted(os.sched_getaffinity(0))[0]
    ready, done = th.Event(), th.Event()
    seen = {}

    def other():
        ready.set()
        done.wait(10)
        seen['affinity'] = os.sched_getaffinity(0)
    t = th.Thread(target=other)
    t.start()
    ready.wait(10)
    before = os.sched_getaffinity(0)
    try:
        (setting,) = realtime.apply(cpus=[cpu], whole_process=True)
        assert setting.ok and 'every thread of the process' in setting.text
        done.set()
        t.join()
        assert seen['affinity'] == {cpu}
    finally:
        for tid in os.listdir('/proc/self/task'):
            try:
                os.sched_setaffinity(int(tid), before)
            except ProcessLookupError:
                pass


def test_receive_threads_are_the_named_shared_memory_receivers(tmp_path):
    for tid, name in ((11, 'python'), (12, 'dds.shm.7413'), (13, 'dds.shm.wdog'),
                      (14, 'dds.udp.7412'), (15, 'dds.shm.26661')):
        (tmp_path / str(tid)).mkdir()
        (tmp_path / str(tid) / 'comm').write_text(name + '\n', encoding='utf-8')
    (tmp_path / '16').mkdir()                      # ended before its name could be read
    assert realtime.receive_threads(str(tmp_path)) == [12, 15]
    assert realtime.receive_threads(str(tmp_path / 'missing')) == []


def _named_thread(name):
    """Start a thread whose kernel name is ``name``; return (thread id, stop event)."""
    import ctypes
    libc = ctypes.CDLL(None, use_errno=True)
    ready, stop, out = threading.Event(), threading.Event(), {}

    def body():
        libc.prctl(15, ctypes.c_char_p(name.encode()), 0, 0, 0)  # PR_SET_NAME
        out['tid'] = threading.get_native_id()
        ready.set()
        stop.wait(10)
    t = threading.Thread(target=body, daemon=True)
    t.start()
    ready.wait(10)
    return out['tid'], stop


@pytest.mark.skipif(os.geteuid() != 0, reason='SCHED_FIFO needs root or CAP_SYS_NICE')
def test_receive_priority_reaches_only_the_receive_threads():
    receiver, stop_r = _named_thread('dds.shm.65001')
    watchdog, stop_w = _named_thread('dds.shm.wdog')
    try:
        settings = realtime.apply(receive_priority=3)
        assert [s.ok for s in settings] == [True]
        assert 'SCHED_FIFO priority 3 for the' in settings[0].text
        assert os.sched_getscheduler(receiver) == os.SCHED_FIFO
        assert os.sched_getparam(receiver).sched_priority == 3
        assert os.sched_getscheduler(watchdog) == os.SCHED_OTHER
        assert os.sched_getscheduler(0) == os.SCHED_OTHER   # the caller is left alone
    finally:
        for tid in realtime.receive_threads():  # this process's own DDS threads too, if any
            try:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            except ProcessLookupError:
                pass
        stop_r.set()
        stop_w.set()

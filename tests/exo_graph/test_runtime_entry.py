"""exo_graph.runtime.run_entry: a Ctrl-C during a node executable's imports ends it cleanly."""

import os
import signal
import sys
import textwrap

import pytest

from exo_graph import runtime


@pytest.fixture
def restore_signals():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)
    runtime._STOP.clear()
    runtime._ENTRY['deferred'] = False


def _module(tmp_path, monkeypatch, name, body):
    (tmp_path / f'{name}.py').write_text(textwrap.dedent(body))
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop(name, None)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_during_the_imports_exits_0_before_main(tmp_path, monkeypatch, restore_signals,
                                                       sig):
    _module(tmp_path, monkeypatch, 'slow_node', f'''
        import os, signal
        os.kill(os.getpid(), {int(sig)})   # the launch's signal, in the middle of the imports
        CALLED = []

        def main(args=None):
            CALLED.append(args)
            return 5
    ''')
    assert runtime.run_entry('slow_node:main', ['x']) == 0
    assert sys.modules['slow_node'].CALLED == []


def test_without_a_signal_main_runs_with_its_args(tmp_path, monkeypatch, restore_signals):
    _module(tmp_path, monkeypatch, 'quick_node', '''
        def main(args=None):
            return len(args)
    ''')
    assert runtime.run_entry('quick_node:main', ['a', 'b', 'c']) == 3


def test_a_signal_before_the_loop_is_seen_by_run_nodes(restore_signals, monkeypatch):
    """
    After run_entry, run_nodes uses the same flag: an earlier signal stops it at once.

    An executable then ends through _end_process with the run's code (here recorded instead:
    it would end the test process).
    """
    built, ended = [], []
    monkeypatch.setattr(runtime, '_end_process', ended.append)
    runtime._ENTRY['deferred'] = True
    signal.signal(signal.SIGINT, runtime._on_stop_signal)
    os.kill(os.getpid(), signal.SIGINT)
    assert runtime._STOP.is_set()
    assert runtime.run_nodes(lambda args, exit_: built.append(1) or [], ['prog']) == 0
    assert built == [1] and ended == [0]


def test_an_executable_ends_with_its_code_without_destroying_its_nodes():
    """A node executable's process ends in _end_process, with the code its node requested."""
    import subprocess
    code = textwrap.dedent('''
        from exo_graph import runtime

        def build(args, exit_):
            exit_.request(5)
            return []
        runtime._ENTRY['deferred'] = True
        runtime.run_nodes(build, ['prog'])
        raise SystemExit('not reached: run_nodes returned')
    ''')
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 5


def test_without_run_entry_a_stale_flag_does_not_stop_a_new_run(restore_signals):
    runtime._STOP.set()
    exits = []

    def build(args, exit_):
        exit_.request(7)              # the node ends the run itself
        exits.append(exit_)
        return []
    assert runtime.run_nodes(build, ['prog']) == 7

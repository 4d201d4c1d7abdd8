"""The ``ros2`` dispatcher: verbs from entry points, help, one-line usage errors (exit 2)."""

import pytest

from ros2_lite import cli
from ros2_lite.verb import load_entry_points
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension


def test_verbs_are_the_entry_points():
    assert set(load_entry_points('ros2_lite.verb')) == {'run', 'launch', 'topic', 'node', 'bag',
                                                         'param', 'interface'}
    assert set(load_entry_points('ros2_lite.topic.verb')) == {'list', 'echo', 'pub', 'hz',
                                                               'info'}
    assert set(load_entry_points('ros2_lite.node.verb')) == {'list', 'info'}


def test_help_lists_the_verbs(ros2):
    result = ros2.run('--help')
    assert result.returncode == 0
    for verb in ('launch', 'node', 'run', 'topic'):
        assert f'\n    {verb} ' in result.stdout


def test_no_verb_prints_help(capsys):
    assert cli.main([]) == 0
    assert 'usage: ros2' in capsys.readouterr().out


def test_unknown_verb_names_the_supported_ones(ros2):
    result = ros2.run('doctor')
    ros2.assert_one_line_error(result, "unknown command 'doctor'", 'launch', 'run', 'topic')


def test_unknown_topic_verb_names_the_supported_ones(ros2):
    result = ros2.run('topic', 'bw', '/chatter')
    ros2.assert_one_line_error(result, 'ros2 topic', "'bw'", 'echo', 'hz', 'info', 'list', 'pub')


def test_unsupported_option_names_the_verb(ros2):
    result = ros2.run('topic', 'echo', '--csv', '/chatter')
    ros2.assert_one_line_error(result, 'ros2 topic echo', '--csv')


def test_missing_argument_is_one_line(ros2):
    result = ros2.run('topic', 'pub', '/chatter')
    ros2.assert_one_line_error(result, 'ros2 topic pub', 'required')


def test_topic_without_verb_prints_its_help(capsys):
    assert cli.main(['topic']) == 0
    assert 'echo' in capsys.readouterr().out


@pytest.mark.parametrize('args', [['--help'], ['topic', '--help'], ['topic', 'pub', '--help']])
def test_help_exits_zero(args, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(args)
    assert exit_info.value.code == 0
    assert 'usage:' in capsys.readouterr().out


def test_usage_error_of_a_verb_is_exit_2(monkeypatch, capsys):
    class Failing(VerbExtension):
        def main(self, *, parser, args):
            raise UsageError('the input is wrong')

    class Point:
        name = 'fail'

        def load(self):
            return Failing

    monkeypatch.setattr(cli, 'load_entry_points', lambda group: {'fail': Point()})
    assert cli.main(['fail']) == 2
    assert capsys.readouterr().err == 'ros2 fail: error: the input is wrong\n'


def test_keyboard_interrupt_is_exit_0(monkeypatch):
    class Interrupted(VerbExtension):
        def main(self, *, parser, args):
            raise KeyboardInterrupt

    class Point:
        name = 'stop'

        def load(self):
            return Interrupted

    monkeypatch.setattr(cli, 'load_entry_points', lambda group: {'stop': Point()})
    assert cli.main(['stop']) == 0


def test_broken_verb_does_not_break_the_others(monkeypatch, capsys):
    class Broken:
        name = 'broken'

        def load(self):
            raise ImportError('no module named broken_dependency')

    points = dict(load_entry_points('ros2_lite.verb'), broken=Broken())
    monkeypatch.setattr(cli, 'load_entry_points', lambda group: points)
    assert cli.main(['broken']) == 1
    assert 'broken_dependency' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(['--help'])
    assert 'unavailable' in capsys.readouterr().out

"""
The ``ros2`` command: verbs are loaded from the ``ros2_lite.verb`` entry points.

Like ros2cli, the command itself is a thin dispatcher: it builds an argument parser with one
sub-parser per verb, lets the chosen verb add its arguments, and calls the verb's ``main``.
Only the verb named on the command line is imported (``ros2 --help`` imports them all to
show their descriptions), so a verb that fails to import does not break the others.

Exit codes: the verb's return value; 2 for usage errors (argparse errors and
:class:`~ros2_lite.verb.UsageError`, printed on one line), 1 for
:class:`~ros2_lite.verb.RuntimeFailure`, 0 after Ctrl-C.
"""

import argparse
import faulthandler
import re
import signal
import sys

from ros2_lite.stdio import stdout_closed
from ros2_lite.verb import load_entry_points
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError
from ros2_lite.verb import verb_description

VERB_GROUP = 'ros2_lite.verb'

DESCRIPTION = """\
ros2 is an extensible command-line tool for ROS 2.

This is the project's subset of it (ros2_lite), for ROS 2 installed from PyPI wheels
without ros2cli and launch. Same syntax as ros2cli for what it supports; anything else
is refused with exit code 2."""

_INVALID_CHOICE = re.compile(
    r"argument VERB: invalid choice: '(?P<value>[^']*)' \(choose from (?P<choices>.*)\)")


class ArgumentParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line: ``<prog>: error: <what is wrong>``."""

    def error(self, message):
        match = _INVALID_CHOICE.fullmatch(message)
        if match:
            choices = match.group('choices').replace("'", '')
            message = (f"unknown command '{match.group('value')}': "
                       f'this ros2 supports {self.prog} {{{choices}}}')
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _requested_verb(argv):
    for word in argv:
        if word == '--':
            return None
        if not word.startswith('-'):
            return word
    return None


def _is_external_shutdown(exc) -> bool:
    return type(exc).__name__ == 'ExternalShutdownException'


def build_parser(argv):
    """
    Build the ``ros2`` parser for the command line ``argv``, with the requested verb loaded.

    Returns
    -------
    tuple
        ``(parser, failures)`` where ``failures`` maps verb names that could not be
        imported to the exception.

    """
    points = load_entry_points(VERB_GROUP)
    requested = _requested_verb(argv)
    load_all = requested not in points
    parser = ArgumentParser(
        prog='ros2', description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Call 'ros2 <command> -h' for more detailed usage.")
    sub = parser.add_subparsers(
        dest='_verb', metavar='VERB', title='Commands', parser_class=ArgumentParser)
    failures = {}
    for name, point in points.items():
        if not (load_all or name == requested):
            sub.add_parser(name, add_help=False)
            continue
        try:
            verb_class = point.load()
        except Exception as exc:  # noqa: BLE001 - reported, the other verbs still work
            failures[name] = exc
            verb_parser = sub.add_parser(name, help=f'(unavailable: {exc})')
            verb_parser.set_defaults(_verb_instance=None, _prog=verb_parser.prog)
            continue
        verb = verb_class()
        verb_parser = sub.add_parser(
            name, help=verb_description(verb_class),
            description=verb_description(verb_class),
            formatter_class=argparse.RawDescriptionHelpFormatter)
        verb_parser.set_defaults(_verb_instance=verb, _verb_parser=verb_parser,
                                 _prog=verb_parser.prog)
        verb.add_arguments(verb_parser, f'ros2 {name}')
    return parser, failures


def main(args=None) -> int:
    """Run ``ros2 <verb> ...``; ``args`` defaults to ``sys.argv[1:]``; returns the exit code."""
    argv = sys.argv[1:] if args is None else list(args)
    if args is None:  # the command itself: `kill -USR1 <pid>` prints every thread's stack
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    parser, failures = build_parser(argv)
    parsed, extras = parser.parse_known_args(argv)
    if parsed._verb is None:
        if extras:
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        parser.print_help()
        return 0
    prog = getattr(parsed, '_prog', f'ros2 {parsed._verb}')
    if extras:
        print(f"{prog}: error: unrecognized arguments: {' '.join(extras)} (see '{prog} --help')",
              file=sys.stderr)
        return 2
    verb = getattr(parsed, '_verb_instance', None)
    if verb is None:
        exc = failures.get(parsed._verb)
        print(f'{prog}: error: this verb is not available: {exc}', file=sys.stderr)
        return 1
    try:
        code = int(verb.main(parser=parsed._verb_parser, args=parsed) or 0)
        sys.stdout.flush()  # a reader that went away shows here, not at the interpreter's exit
        return code
    except BrokenPipeError:
        return stdout_closed()
    except UsageError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    except RuntimeFailure as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        if _is_external_shutdown(exc):
            return 0
        raise


if __name__ == '__main__':
    sys.exit(main())

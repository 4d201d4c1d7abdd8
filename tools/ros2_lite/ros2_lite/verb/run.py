"""
``ros2 run [--prefix PREFIX] PACKAGE EXECUTABLE [argv ...]``: run a package's executable.

The executable is ``<prefix>/lib/<PACKAGE>/<EXECUTABLE>`` of the package's ament prefix.
All arguments after it (including ``--ros-args ...``) are passed through unchanged. The
``ros2`` process is *replaced* by the executable (``exec``), so signals, exit code, stdin
and the terminal go straight to it.
"""

import argparse
import os
import shlex

from ros2_lite.ament import get_executable_path
from ros2_lite.ament import get_executable_paths
from ros2_lite.ament import MultipleExecutables
from ros2_lite.ament import PackageNotFound
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension


def find_executable(package_name: str, executable_name: str) -> str:
    """Path of the executable; :class:`UsageError` naming what is missing otherwise."""
    try:
        path = get_executable_path(package_name, executable_name)
    except PackageNotFound as exc:
        raise UsageError(str(exc)) from None
    except MultipleExecutables as exc:
        raise UsageError(str(exc)) from None
    if path is None:
        names = sorted({os.path.basename(p) for p in get_executable_paths(package_name)})
        have = ', '.join(names) if names else 'none'
        raise UsageError(
            f"No executable found: package '{package_name}' has no executable "
            f"'{executable_name}' (it has: {have})")
    return path


class RunVerb(VerbExtension):
    """Run a package specific executable."""

    def add_arguments(self, parser, cli_name):
        parser.add_argument(
            '--prefix', metavar='PREFIX',
            help='Prefix command, which should go before the executable '
                 "(e.g. --prefix 'gdb -ex run --args')")
        parser.add_argument('package_name', help='Name of the ROS package')
        parser.add_argument('executable_name', help='Name of the executable')
        parser.add_argument(
            'argv', nargs=argparse.REMAINDER,
            help='Pass arbitrary arguments to the executable (including --ros-args ...)')

    def main(self, *, parser, args):
        path = find_executable(args.package_name, args.executable_name)
        argv = list(args.argv)
        if argv[:1] == ['--']:
            argv = argv[1:]
        cmd = [path] + argv
        if args.prefix:
            cmd = shlex.split(args.prefix) + cmd
        try:
            os.execvp(cmd[0], cmd)
        except OSError as exc:
            raise RuntimeFailure(f"cannot execute '{cmd[0]}': {exc.strerror}") from None

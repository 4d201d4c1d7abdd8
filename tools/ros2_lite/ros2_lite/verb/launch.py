"""
``ros2 launch [-d] [-p | -s] [-a] [-n] PACKAGE FILE [name:=value ...]`` (or a path).

Runs a YAML launch file (see :mod:`ros2_lite.launch.frontend` for the supported subset),
found by name anywhere under ``share/PACKAGE`` (as ros2launch does) or given as a path.
Exit code: 0 when every process exited 0, 1 when one died or failed, 2 for a usage error
(unknown package/file, unsupported launch file, bad/missing/unknown launch argument).
"""

import os

from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension


class LaunchVerb(VerbExtension):
    """Run a launch file."""

    def add_arguments(self, parser, cli_name):
        parser.add_argument(
            '-n', '--noninteractive', default=False, action='store_true',
            help='Run the launch system non-interactively (accepted; processes are always '
                 'signalled directly here)')
        parser.add_argument(
            '-d', '--debug', default=False, action='store_true',
            help='Put the launch system in debug mode, provides more verbose output.')
        group = parser.add_mutually_exclusive_group()
        group.add_argument(
            '-p', '--print', '--print-description', default=False, action='store_true',
            help='Print the launch description to the console without launching it.')
        group.add_argument(
            '-s', '--show-args', '--show-arguments', default=False, action='store_true',
            help='Show arguments that may be given to the launch file.')
        parser.add_argument(
            '-a', '--show-all-subprocesses-output', default=False, action='store_true',
            help="Show all launched subprocesses' output by overriding their output "
                 'configuration using the OVERRIDE_LAUNCH_PROCESS_OUTPUT envvar.')
        parser.add_argument(
            'package_name', help='Name of the ROS package which contains the launch file '
                                 '(or the path of a launch file)')
        parser.add_argument('launch_file_name', nargs='?', help='Name of the launch file')
        parser.add_argument(
            'launch_arguments', nargs='*',
            help="Arguments to the launch file; '<name>:=<value>' (for duplicates, last one "
                 'wins)')

    def main(self, *, parser, args):
        from ros2_lite.ament import get_package_prefix
        from ros2_lite.ament import PackageNotFound
        from ros2_lite.launch import api
        from ros2_lite.launch.errors import LaunchError

        launch_arguments = list(args.launch_arguments)
        single_file = args.launch_file_name is None or ':=' in args.launch_file_name
        if not single_file:
            try:
                get_package_prefix(args.package_name)
            except PackageNotFound:
                single_file = os.path.exists(args.package_name)
        try:
            if single_file:
                if not os.path.isfile(args.package_name):
                    raise UsageError(f"No launch file supplied: '{args.package_name}' is not a "
                                     'file (give PACKAGE FILE or the path of a launch file)')
                path = args.package_name
                if args.launch_file_name is not None:
                    launch_arguments.insert(0, args.launch_file_name)
            else:
                path = api.get_share_file_path_from_package(
                    package_name=args.package_name, file_name=args.launch_file_name)
            launch_description, parsed = api.load_and_check(path, launch_arguments)
            if args.print:
                print(api.format_launch_description(launch_description))
                return 0
            if args.show_args:
                print(api.format_arguments_of_launch_description(launch_description))
                return 0
            api.check_launch_arguments(launch_description, parsed)
        except LaunchError as exc:
            raise UsageError(str(exc)) from None
        if args.show_all_subprocesses_output:
            os.environ['OVERRIDE_LAUNCH_PROCESS_OUTPUT'] = 'both'
        from ros2_lite.launch import LaunchService
        service = LaunchService(launch_arguments=parsed, argv=launch_arguments,
                                debug=args.debug, noninteractive=args.noninteractive)
        service.include_launch_description(launch_description)
        return service.run()

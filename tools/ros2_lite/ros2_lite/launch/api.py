"""What ``ros2 launch`` does with its command line (as ros2launch.api does)."""

import os

from ros2_lite.launch.actions import LaunchDescription
from ros2_lite.launch.errors import LaunchArgumentError
from ros2_lite.launch.errors import LaunchFileError
from ros2_lite.launch.frontend import load_launch_file
from ros2_lite.launch.substitutions import describe_substitutions

# Launch configurations launch itself reads: accepted on the command line without an arg.
BUILTIN_CONFIGURATIONS = ('sigterm_timeout', 'sigkill_timeout')
YAML_SUFFIXES = ('.yaml', '.yml')
OTHER_LAUNCH_SUFFIXES = ('.launch.py', '.launch.xml', '.py', '.xml')


class MultipleLaunchFilesError(LaunchFileError):
    """The file name is found more than once in the package's share folder."""


def check_launch_file_type(path: str) -> None:
    """Refuse launch files this launch cannot read (Python, XML)."""
    if not path.endswith(YAML_SUFFIXES):
        kind = 'Python' if path.endswith('.py') else 'XML' if path.endswith('.xml') else 'this'
        raise LaunchFileError(
            f"launch file '{path}': {kind} launch files are not supported by this ros2 launch; "
            'it runs YAML launch files (*.launch.yaml)')


def get_share_file_path_from_package(*, package_name: str, file_name: str) -> str:
    """
    Path of ``file_name`` anywhere under the package's share folder.

    Raises
    ------
    LaunchFileError
        The package is unknown, the file is not there, or it is there more than once.

    """
    from ros2_lite.ament import get_package_share_directory
    from ros2_lite.ament import PackageNotFound
    try:
        share = get_package_share_directory(package_name)
    except PackageNotFound:
        raise LaunchFileError(f"Package '{package_name}' not found (not in the ament index "
                              'of AMENT_PREFIX_PATH)') from None
    matches = []
    for root, dirs, files in os.walk(share):
        dirs.sort()
        matches += [os.path.join(root, name) for name in sorted(files) if name == file_name]
    if not matches:
        raise LaunchFileError(f"file '{file_name}' was not found in the share directory of "
                              f"package '{package_name}' which is at '{share}'")
    if len(matches) > 1:
        raise MultipleLaunchFilesError(
            f"file '{file_name}' was found more than once in the share directory of package "
            f"'{package_name}': {', '.join(matches)}")
    return matches[0]


def parse_launch_arguments(launch_arguments) -> list:
    """
    ``['a:=1', 'b:=x']`` -> ``[('a', '1'), ('b', 'x')]`` (for duplicates the last wins).

    Raises
    ------
    LaunchArgumentError
        An item is not ``<name>:=<value>``.

    """
    parsed = {}
    for argument in launch_arguments:
        name, sep, value = argument.partition(':=')
        if not sep or not name:
            raise LaunchArgumentError(
                f"malformed launch argument '{argument}', expected format '<name>:=<value>'")
        parsed[name] = value
    return list(parsed.items())


def check_launch_arguments(launch_description: LaunchDescription, arguments) -> None:
    """
    Refuse arguments the launch file does not declare, and missing required ones.

    Only arguments declared outside conditions can be known to be required before the
    launch runs; the others are checked when visited.
    """
    declared = launch_description.get_launch_arguments()
    names = {arg.name for arg in declared}
    given = dict(arguments)
    unknown = [name for name in given if name not in names and name not in BUILTIN_CONFIGURATIONS]
    if unknown:
        known = ', '.join(sorted(names)) if names else 'no arguments'
        raise LaunchArgumentError(
            f"unknown launch argument(s) {', '.join(repr(n) for n in unknown)}: the launch "
            f'file declares {known}')
    for arg in declared:
        if arg.conditionally_included:
            continue
        if arg.name not in given and arg.default_value is None:
            raise LaunchArgumentError(
                f"Required launch argument '{arg.name}' (description: '{arg.description}') "
                f'was not provided: give it as {arg.name}:=<value>')
        if arg.name in given and arg.choices is not None and given[arg.name] not in arg.choices:
            raise LaunchArgumentError(
                f"Argument '{arg.name}' provided value '{given[arg.name]}' is not valid. "
                f'Valid options are: {arg.choices}')


def format_arguments_of_launch_description(launch_description: LaunchDescription) -> str:
    """Format the ``ros2 launch --show-args`` text."""
    lines = ["Arguments (pass arguments as '<name>:=<value>'):"]
    declared = launch_description.get_launch_arguments()
    for arg in declared:
        star = '*' if arg.conditionally_included else ''
        lines.append('')
        lines.append(f"    '{arg.name}':{star}")
        lines.append(f'        {arg.description}')
        if arg.default_value is not None:
            lines.append(f'        (default: {describe_substitutions(arg.default_value)})')
    if not declared:
        lines += ['', '  No arguments.']
    elif any(arg.conditionally_included for arg in declared):
        lines += ['', '* argument(s) which are only used if specific conditions occur']
    return '\n'.join(lines)


def format_launch_description(launch_description: LaunchDescription) -> str:
    """Format the ``ros2 launch --print`` text: the entities as an indented tree."""
    lines = []

    def walk(entity, depth):
        condition = getattr(entity, 'condition', None)
        suffix = f' [{type(condition).__name__}]' if condition is not None else ''
        lines.append('    ' * depth + entity.describe() + suffix)
        for sub in entity.get_sub_entities():
            walk(sub, depth + 1)
    walk(launch_description, 0)
    return '\n'.join(lines)


def load_and_check(launch_file_path: str, launch_file_arguments) -> tuple:
    """``(launch description, parsed arguments)``; raises LaunchError subclasses."""
    check_launch_file_type(launch_file_path)
    launch_description = load_launch_file(launch_file_path)
    arguments = parse_launch_arguments(launch_file_arguments)
    return launch_description, arguments

"""
``ros2 interface show TYPE [--all-comments | --no-comments]``: an interface's definition.

TYPE is ``pkg/msg/Name``, ``pkg/srv/Name`` or ``pkg/action/Name`` (``-`` reads it from stdin);
the text is the package's ``share/<pkg>/<kind>/<Name>.<kind>`` file, found through the ament
index (``AMENT_PREFIX_PATH``: the workspace and the venv, where the ROS wheels put their
``share/`` files). As ros2cli prints it: the file as written (comments and blank lines too
unless ``--no-comments``), and under each field of a message type that type's definition,
indented by one tab per level, without its comments and blank lines (with them:
``--all-comments``).
"""

import os
import re
import sys

from ros2_lite.ament import get_package_share_directory
from ros2_lite.ament import PackageNotFound
from ros2_lite.verb import RuntimeFailure
from ros2_lite.verb import UsageError
from ros2_lite.verb import VerbExtension

KINDS = ('msg', 'srv', 'action')
SEPARATOR = '---'
COMMENT = '#'
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'duration', 'time'))
# `float64[]`, `int32[3]`, `string<=10`, `string<=10[<=4]`: the base type before the bounds.
_BASE_TYPE = re.compile(r'^(?P<base>[^\[<]+)')


class InterfaceNotFound(LookupError):
    """No such interface installed (the message names it and what is missing)."""


class InterfaceLine:
    """
    One line of a ``.msg``/``.srv``/``.action`` file.

    Parameters
    ----------
    package : str
        The package of the file (the package of field types given without one).
    text : str
        The line, without its line end and trailing whitespace.

    """

    def __init__(self, package: str, text: str):
        self.package = package
        self.text = text
        stripped = text.strip()
        self.is_blank = not stripped
        self.is_comment = stripped.startswith(COMMENT)
        self.is_separator = stripped == SEPARATOR
        code = text.split(COMMENT, 1)[0]
        self.has_trailing_comment = (not self.is_comment and COMMENT in text
                                     and bool(code.strip()))
        self.code = code.rstrip()
        words = self.code.split()
        is_definition = not (self.is_blank or self.is_comment or self.is_separator)
        # `type name [default]` is a field, `type NAME=value` a constant (as rosidl_adapter)
        self.is_field = (is_definition and len(words) >= 2
                         and '=' not in self.code.split(None, 1)[1])
        self.field_type = words[0] if is_definition and words else None

    @property
    def nested_type(self):
        """``'pkg/msg/Name'`` when the line is a field of a message type, else None."""
        if not self.is_field:
            return None
        match = _BASE_TYPE.match(self.field_type)
        base = match.group('base') if match else self.field_type
        if base in PRIMITIVE_TYPES:
            return None
        parts = base.split('/')
        if len(parts) == 1:
            return f'{self.package}/msg/{base}'
        if len(parts) == 2:
            return f'{parts[0]}/msg/{parts[1]}'
        return base

    def shown(self, comments: bool):
        """Return the text to print, or None to leave the line out (a comment without them)."""
        if comments:
            return self.text
        if self.is_blank or self.is_comment:
            return None
        return self.code.strip() if self.has_trailing_comment else self.text


def parse_identifier(identifier: str):
    """``'pkg/msg/Name'`` -> ``('pkg', 'msg', 'Name')``; a :class:`UsageError` if malformed."""
    parts = identifier.split('/')
    if len(parts) != 3 or not all(parts):
        raise UsageError(f"Invalid name '{identifier}'. Expected three parts separated by '/' "
                         "(e.g. 'sensor_msgs/msg/JointState')")
    if parts[1] not in KINDS:
        raise UsageError(f"Invalid name '{identifier}': the middle part must be one of "
                         f"{', '.join(KINDS)}")
    return tuple(parts)


def interface_path(identifier: str) -> str:
    """
    Return the file of ``identifier`` (``<share>/<pkg>/<kind>/<Name>.<kind>``).

    Raises
    ------
    UsageError
        A malformed identifier.
    InterfaceNotFound
        No such package, or the package has no such interface.

    """
    package, kind, name = parse_identifier(identifier)
    try:
        share = get_package_share_directory(package)
    except PackageNotFound:
        raise InterfaceNotFound(f"Unknown interface '{identifier}': package '{package}' "
                                'not found') from None
    path = os.path.join(share, kind, f'{name}.{kind}')
    if not os.path.isfile(path):
        raise InterfaceNotFound(f"Unknown interface '{identifier}': package '{package}' has "
                                f'no {kind}/{name}.{kind}')
    return path


def interface_lines(identifier: str) -> list:
    """Return the :class:`InterfaceLine` of each line of the interface's file."""
    package = parse_identifier(identifier)[0]
    with open(interface_path(identifier), encoding='utf-8') as stream:
        return [InterfaceLine(package, line.rstrip()) for line in stream]


def format_interface(identifier: str, comments=True, nested_comments=False,
                     indent: int = 0, _seen=()) -> list:
    """
    Return the lines ``ros2 interface show`` prints for ``identifier``.

    Parameters
    ----------
    identifier : str
        ``'pkg/msg/Name'``, ``'pkg/srv/Name'`` or ``'pkg/action/Name'``.
    comments : bool
        Keep this definition's comments and blank lines.
    nested_comments : bool
        Keep them in the expanded definitions of the field types too.
    indent : int
        Tabs before each line.

    """
    if identifier in _seen:
        raise InterfaceNotFound(f"Recursive interface definition: {' -> '.join(_seen)} -> "
                                f'{identifier}')
    out = []
    for line in interface_lines(identifier):
        text = line.shown(comments)
        if text is not None:
            out.append('\t' * indent + text if text else '')
        nested = line.nested_type
        if nested:
            out.extend(format_interface(nested, nested_comments, nested_comments, indent + 1,
                                        _seen + (identifier,)))
    return out


class ShowVerb(VerbExtension):
    """Output the interface definition."""

    def add_arguments(self, parser, cli_name):
        group = parser.add_mutually_exclusive_group()
        group.add_argument('--all-comments', action='store_true',
                           help='Show all comments, including for nested interface '
                                'definitions')
        group.add_argument('--no-comments', action='store_true',
                           help='Show no comments or whitespace')
        parser.add_argument('type',
                            help="Show an interface definition (e.g. 'sensor_msgs/msg/"
                                 "JointState'). Passing '-' reads the argument from stdin")

    def main(self, *, parser, args):
        identifier = args.type
        if identifier == '-':
            if sys.stdin is None or sys.stdin.isatty():
                raise UsageError("type '-': expected the type on a stdin pipe")
            identifier = sys.stdin.readline().strip()
            if not identifier:
                raise UsageError("type '-': stdin gave an empty type")
        try:
            lines = format_interface(identifier, comments=args.all_comments or not
                                     args.no_comments, nested_comments=args.all_comments)
        except InterfaceNotFound as exc:
            raise UsageError(str(exc)) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise RuntimeFailure(f"cannot read the definition of '{identifier}': {exc}") \
                from None
        for line in lines:
            print(line)
        return 0

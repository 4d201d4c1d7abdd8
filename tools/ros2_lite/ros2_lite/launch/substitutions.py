"""
Substitutions: pieces of text resolved against a :class:`LaunchContext` when actions run.

The YAML front end maps ``$(var ...)``, ``$(env ...)``, ``$(optenv ...)``,
``$(find-pkg-share ...)``, ``$(equals ...)``, ``$(not-equals ...)``, ``$(dirname)`` and
``$(filename)`` to the classes here, with launch's semantics.
"""

import math
from typing import List
from typing import Sequence
from typing import Union

from ros2_lite.launch.errors import SubstitutionFailure


class Substitution:
    """Base class: ``perform(context) -> str`` resolves the text, ``describe()`` names it."""

    def perform(self, context) -> str:
        """Return the text of this substitution in ``context``."""
        raise NotImplementedError

    def describe(self) -> str:
        """Return a human-readable description (used by ``ros2 launch --show-args``)."""
        return type(self).__name__

    def __repr__(self):
        return self.describe()


SomeSubstitutions = Union[str, Substitution, Sequence[Union[str, Substitution]]]


class TextSubstitution(Substitution):
    """Literal text."""

    def __init__(self, *, text: str) -> None:
        if not isinstance(text, str):
            raise TypeError(f"TextSubstitution: 'text' must be a str, got {type(text).__name__}")
        self.text = text

    def perform(self, context) -> str:
        return self.text

    def describe(self) -> str:
        return repr(self.text)


def normalize_to_list_of_substitutions(value: SomeSubstitutions) -> List[Substitution]:
    """
    ``value`` (a str, a Substitution or a sequence of both) as a list of Substitutions.

    Raises
    ------
    TypeError
        ``value`` holds something else.

    """
    if isinstance(value, str):
        return [TextSubstitution(text=value)]
    if isinstance(value, Substitution):
        return [value]
    if isinstance(value, (list, tuple)):
        out = []
        for item in value:
            if isinstance(item, str):
                out.append(TextSubstitution(text=item))
            elif isinstance(item, Substitution):
                out.append(item)
            else:
                raise TypeError(
                    f'expected str or Substitution items, got {type(item).__name__}: {item!r}')
        return out
    raise TypeError(
        f'expected a str, a Substitution or a list of them, got {type(value).__name__}: {value!r}')


def perform_substitutions(context, substitutions: Sequence[Substitution]) -> str:
    """Concatenate the performed ``substitutions``."""
    return ''.join(sub.perform(context) for sub in substitutions)


def describe_substitutions(substitutions: Sequence[Substitution]) -> str:
    """``describe()`` of each, joined with ``' + '``."""
    return ' + '.join(sub.describe() for sub in substitutions)


class LaunchConfiguration(Substitution):
    """The value of a launch configuration (``$(var NAME [DEFAULT])``)."""

    def __init__(self, variable_name: SomeSubstitutions, *, default: SomeSubstitutions = None):
        self.variable_name = normalize_to_list_of_substitutions(variable_name)
        self.default = None if default is None else normalize_to_list_of_substitutions(default)

    def perform(self, context) -> str:
        name = perform_substitutions(context, self.variable_name)
        configurations = context.launch_configurations
        if name in configurations:
            return configurations[name]
        if self.default is None:
            raise SubstitutionFailure(f"launch configuration '{name}' does not exist")
        return perform_substitutions(context, self.default)

    def describe(self) -> str:
        return f'LaunchConfig({describe_substitutions(self.variable_name)})'


class EnvironmentVariable(Substitution):
    """
    An environment variable (``$(env NAME [DEFAULT])``; ``$(optenv ...)`` defaults to '').

    Without a default, an unset variable is a :class:`SubstitutionFailure`.
    """

    def __init__(self, name: SomeSubstitutions, *, default_value: SomeSubstitutions = None):
        self.name = normalize_to_list_of_substitutions(name)
        self.default_value = (None if default_value is None
                              else normalize_to_list_of_substitutions(default_value))

    def perform(self, context) -> str:
        name = perform_substitutions(context, self.name)
        value = context.environment.get(name)
        if value is not None:
            return value
        if self.default_value is None:
            raise SubstitutionFailure(f"environment variable '{name}' does not exist")
        return perform_substitutions(context, self.default_value)

    def describe(self) -> str:
        return f'EnvVar({describe_substitutions(self.name)})'


class FindPackageShare(Substitution):
    """The share directory of a package (``$(find-pkg-share PKG)``)."""

    def __init__(self, package: SomeSubstitutions) -> None:
        self.package = normalize_to_list_of_substitutions(package)

    def perform(self, context) -> str:
        from ros2_lite.ament import get_package_share_directory
        from ros2_lite.ament import PackageNotFound
        name = perform_substitutions(context, self.package)
        try:
            return get_package_share_directory(name)
        except PackageNotFound:
            raise SubstitutionFailure(
                f"$(find-pkg-share {name}): package '{name}' not found "
                '(not in the ament index of AMENT_PREFIX_PATH)') from None

    def describe(self) -> str:
        return f'FindPackageShare(pkg={describe_substitutions(self.package)})'


def _is_bool_text(text: str) -> bool:
    return text.lower() in ('true', 'false', '1', '0')


def _is_float_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def texts_equal(left: str, right: str) -> bool:
    """Compare two texts as launch does: as booleans, else as numbers, else as strings."""
    if _is_bool_text(left) and _is_bool_text(right):
        return (left.lower() in ('true', '1')) == (right.lower() in ('true', '1'))
    if _is_float_text(left) and _is_float_text(right):
        return math.isclose(float(left), float(right))
    return left == right


class EqualsSubstitution(Substitution):
    """``'true'`` if both sides are equal (``$(equals A B)``), else ``'false'``."""

    def __init__(self, left: SomeSubstitutions, right: SomeSubstitutions) -> None:
        self.left = normalize_to_list_of_substitutions(left)
        self.right = normalize_to_list_of_substitutions(right)

    def perform(self, context) -> str:
        equal = texts_equal(perform_substitutions(context, self.left),
                            perform_substitutions(context, self.right))
        return 'true' if equal else 'false'

    def describe(self) -> str:
        return (f'EqualsSubstitution({describe_substitutions(self.left)} '
                f'{describe_substitutions(self.right)})')


class NotEqualsSubstitution(EqualsSubstitution):
    """``'true'`` if the sides differ (``$(not-equals A B)``), else ``'false'``."""

    def perform(self, context) -> str:
        return 'false' if super().perform(context) == 'true' else 'true'

    def describe(self) -> str:
        return 'Not' + super().describe()


class ThisLaunchFile(Substitution):
    """
    Path of the launch file being read (``$(filename)``).

    The YAML front end gives the path when it parses the file; otherwise the path is the
    ``current_launch_file_path`` local of the context.
    """

    def __init__(self, *, launch_file_path: str = None) -> None:
        if launch_file_path is not None and not isinstance(launch_file_path, str):
            raise TypeError("'launch_file_path' must be a str")
        self.launch_file_path = launch_file_path

    def _path(self, context):
        path = self.launch_file_path or context.get_local('current_launch_file_path')
        if path is None:
            raise SubstitutionFailure(
                f'$({self.frontend_name}) used outside of a launch file')
        return path

    frontend_name = 'filename'

    def perform(self, context) -> str:
        return self._path(context)


class ThisLaunchFileDir(ThisLaunchFile):
    """Folder of the launch file being read (``$(dirname)``)."""

    frontend_name = 'dirname'

    def perform(self, context) -> str:
        import os
        return os.path.dirname(os.path.abspath(self._path(context)))

"""
The Node action (launch_ros' ``Node``): an ExecuteProcess with ROS arguments.

The command line is the one launch_ros builds::

    <lib/PKG/EXEC> [arguments...] [--ros-args ros_arguments...] --ros-args
        [-r __node:=NAME] [-r __ns:=/NS] [--params-file FILE | -p name:=value]...
        [-r from:=to]...

Parameter values are passed with ``-p name:=value``, the value written as YAML (flow
style: ``[1, 2]``, ``'5'`` for the string 5), which ROS parses back to the same type.
(launch_ros writes them to a temporary parameter file instead; the node sees the same
parameters.)
"""

import math
import os
import re
import shutil
from typing import Optional
from typing import Sequence

import yaml

from ros2_lite.launch.actions import ensure_type
from ros2_lite.launch.errors import LaunchError
from ros2_lite.launch.execute_process import ExecuteProcess
from ros2_lite.launch.substitutions import describe_substitutions
from ros2_lite.launch.substitutions import normalize_to_list_of_substitutions
from ros2_lite.launch.substitutions import perform_substitutions
from ros2_lite.launch.substitutions import SomeSubstitutions
from ros2_lite.launch.substitutions import Substitution
from ros2_lite.launch.substitutions import TextSubstitution

VALUE_TYPES = ('str', 'int', 'float', 'bool', 'list[str]', 'list[int]', 'list[float]',
               'list[bool]')
_NODE_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
_NAMESPACE = re.compile(r'/|(/[A-Za-z_][A-Za-z0-9_]*)+')
_SCALARS = (bool, int, float, str)


def _is_text(value) -> bool:
    """Return True for a str, a Substitution or a flat list of Substitutions (text to perform)."""
    return (isinstance(value, (str, Substitution))
            or (isinstance(value, (list, tuple)) and len(value) > 0
                and all(isinstance(v, Substitution) for v in value)))


def guess_yaml_value(text: str):
    """``text`` typed by YAML rules: bool, int, float, str or a uniform list of them."""
    if text == '':
        return ''
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, _SCALARS):
        return value
    if isinstance(value, list) and value and all(isinstance(v, _SCALARS) for v in value):
        return value
    return text


def _coerce(value, value_type: str, name: str):
    def scalar(v, kind):
        if kind == 'str':
            return v if isinstance(v, str) else yaml.safe_dump(v).split('\n')[0]
        if kind == 'bool':
            if isinstance(v, bool):
                return v
            if isinstance(v, str) and v.lower() in ('true', 'false'):
                return v.lower() == 'true'
        elif kind == 'int':
            if isinstance(v, int) and not isinstance(v, bool):
                return v
            if isinstance(v, str):
                try:
                    return int(v)
                except ValueError:
                    pass
        elif kind == 'float':
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return float(v)
            if isinstance(v, str):
                try:
                    return float(v)
                except ValueError:
                    pass
        raise LaunchError(f"parameter '{name}': value {v!r} is not a {kind}")

    if value_type.startswith('list['):
        kind = value_type[5:-1]
        if isinstance(value, str):
            value = guess_yaml_value(value) if value.strip().startswith('[') else value
        if not isinstance(value, list):
            raise LaunchError(f"parameter '{name}': value {value!r} is not a {value_type}")
        return [scalar(v, kind) for v in value]
    return scalar(value, value_type)


def _uniform_list(values, name):
    kinds = {type(v) for v in values}
    if kinds <= {int, float} and float in kinds:
        return [float(v) for v in values]
    if len(kinds) > 1:
        raise LaunchError(f"parameter '{name}': the list {values!r} mixes types "
                          '(ROS parameter arrays hold one type)')
    return list(values)


class ParameterValue:
    """
    A parameter value to be evaluated in the launch context.

    Parameters
    ----------
    value : bool, int, float, str, Substitution, list
        A scalar is used as is. Text (a str, a Substitution or a list of Substitutions) is
        performed, then typed by YAML rules (``'5'`` -> 5; force a type with
        ``value_type``). A list of items (scalars or texts) becomes a uniform array.
    value_type : str, optional
        One of ``str int float bool list[str] list[int] list[float] list[bool]``.

    """

    def __init__(self, value, *, value_type: Optional[str] = None) -> None:
        if value_type is not None and value_type not in VALUE_TYPES:
            raise ValueError(f'ParameterValue: value_type {value_type!r} is not one of '
                             f"{', '.join(VALUE_TYPES)}")
        if _is_text(value):
            self._kind = 'text'
            self._value = normalize_to_list_of_substitutions(value)
        elif isinstance(value, (bool, int, float)):
            self._kind = 'scalar'
            self._value = value
        elif isinstance(value, (list, tuple)):
            self._kind = 'list'
            items = []
            for item in value:
                if _is_text(item):
                    items.append(normalize_to_list_of_substitutions(item))
                elif isinstance(item, (bool, int, float)):
                    items.append(item)
                else:
                    raise TypeError(f'ParameterValue: unsupported list item {item!r}')
            self._value = items
        else:
            raise TypeError(f'ParameterValue: unsupported value {value!r} '
                            f'({type(value).__name__})')
        self.value_type = value_type

    def evaluate(self, context, name: str = '?'):
        """Return the typed value (bool, int, float, str or a uniform list)."""
        if self._kind == 'scalar':
            value = self._value
        elif self._kind == 'text':
            text = perform_substitutions(context, self._value)
            value = text if self.value_type is not None else guess_yaml_value(text)
        else:
            value = []
            for item in self._value:
                if isinstance(item, list):
                    text = perform_substitutions(context, item)
                    value.append(text if self.value_type is not None else guess_yaml_value(text))
                else:
                    value.append(item)
        if self.value_type is not None:
            return _coerce(value, self.value_type, name)
        if isinstance(value, list):
            return _uniform_list(value, name)
        return value


def format_parameter_value(value) -> str:
    """``value`` written as YAML for ``-p name:=value`` (``fast``, ``'5'``, ``[1, 2]``)."""
    if isinstance(value, float) and not math.isfinite(value):
        return {math.inf: '.inf', -math.inf: '-.inf'}.get(value, '.nan')
    text = yaml.safe_dump(value, default_flow_style=True, width=float('inf'),
                          allow_unicode=True)
    if text.endswith('\n...\n'):
        text = text[:-len('\n...\n')]
    return text.strip()


def _flatten(parameters: dict, prefix=None):
    """``(name substitutions, value)`` pairs; nested dicts give ``outer.inner`` names."""
    for key, value in parameters.items():
        key_subs = normalize_to_list_of_substitutions(key)
        name = key_subs if prefix is None else prefix + [TextSubstitution(text='.')] + key_subs
        if isinstance(value, dict):
            yield from _flatten(value, name)
        else:
            yield name, value


class Node(ExecuteProcess):
    """
    Run a ROS node of a package (``node`` in YAML).

    Parameters
    ----------
    executable : str or substitutions
        Executable name in ``lib/<package>`` (or, without ``package``, a path or a name on
        PATH).
    package : str or substitutions, optional
        Package holding the executable (found through the ament index).
    name, namespace : str or substitutions, optional
        Node name (``-r __node:=``) and namespace (``-r __ns:=``, made absolute).
    exec_name : str or substitutions, optional
        Label of the process (``[exec_name-N]``); default the executable's name.
    parameters : list, optional
        Items are parameter files (a path: str or substitutions) or dicts
        ``{name: value}`` (values: scalars, lists, :class:`ParameterValue`, nested dicts
        for ``a.b`` names; a plain str stays a string, a Substitution is typed by YAML).
    remappings : list of (from, to), optional
        Remapping rules (``-r from:=to``).
    ros_arguments, arguments : list, optional
        Extra ROS arguments (after ``--ros-args``) and plain arguments.
    **kwargs
        ExecuteProcess options (output, on_exit, cwd, env, condition, timeouts ...).

    """

    def __init__(self, *, executable: SomeSubstitutions,
                 package: Optional[SomeSubstitutions] = None,
                 name: Optional[SomeSubstitutions] = None,
                 namespace: Optional[SomeSubstitutions] = None,
                 exec_name: Optional[SomeSubstitutions] = None,
                 parameters: Optional[Sequence] = None,
                 remappings: Optional[Sequence] = None,
                 ros_arguments: Optional[Sequence[SomeSubstitutions]] = None,
                 arguments: Optional[Sequence[SomeSubstitutions]] = None,
                 **kwargs) -> None:
        if 'cmd' in kwargs:
            raise TypeError("Node: use 'executable' and 'arguments', not 'cmd'")
        super().__init__(cmd=[], name=exec_name, **kwargs)
        self.executable = normalize_to_list_of_substitutions(executable)
        self.package = None if package is None else normalize_to_list_of_substitutions(package)
        self.node_name = None if name is None else normalize_to_list_of_substitutions(name)
        self.node_namespace = (None if namespace is None
                               else normalize_to_list_of_substitutions(namespace))
        self.parameters = self._checked_parameters(parameters)
        self.remappings = []
        for rule in remappings or []:
            ensure_type(rule, (list, tuple), 'remappings item', 'Node')
            if len(rule) != 2:
                raise TypeError(f'Node: remapping {rule!r} must be a (from, to) pair')
            self.remappings.append((normalize_to_list_of_substitutions(rule[0]),
                                    normalize_to_list_of_substitutions(rule[1])))
        self.ros_arguments = [normalize_to_list_of_substitutions(a) for a in ros_arguments or []]
        self.arguments = [normalize_to_list_of_substitutions(a) for a in arguments or []]
        self.expanded_node_name = None
        self.expanded_node_namespace = None

    @staticmethod
    def _checked_parameters(parameters):
        if parameters is None:
            return []
        if isinstance(parameters, (str, dict)) or not isinstance(parameters, (list, tuple)):
            raise TypeError("Node: 'parameters' must be a list of parameter files and dicts")
        out = []
        for item in parameters:
            if isinstance(item, dict):
                entries = []
                for name_subs, value in _flatten(item):
                    if isinstance(value, ParameterValue):
                        pass
                    elif isinstance(value, str):
                        value = ParameterValue(value, value_type='str')
                    else:
                        value = ParameterValue(value)
                    entries.append((name_subs, value))
                out.append(('dict', entries))
            elif isinstance(item, os.PathLike):
                out.append(('file', normalize_to_list_of_substitutions(os.fspath(item))))
            else:
                out.append(('file', normalize_to_list_of_substitutions(item)))
        return out

    def default_label(self, cmd):
        return os.path.basename(cmd[0])

    def describe(self):
        parts = [f'{key}={describe_substitutions(value)}' for key, value in (
            ('package', self.package), ('executable', self.executable),
            ('name', self.node_name), ('namespace', self.node_namespace)) if value is not None]
        return f"Node({', '.join(parts)})"

    def _find_executable(self, context) -> str:
        executable = perform_substitutions(context, self.executable)
        if self.package is not None:
            from ros2_lite.ament import get_executable_path
            from ros2_lite.ament import MultipleExecutables
            from ros2_lite.ament import PackageNotFound
            package = perform_substitutions(context, self.package)
            try:
                path = get_executable_path(package, executable)
            except (PackageNotFound, MultipleExecutables) as exc:
                raise LaunchError(f'node {package}/{executable}: {exc}') from None
            if path is None:
                raise LaunchError(f"node {package}/{executable}: executable '{executable}' "
                                  f"not found in package '{package}' (lib/{package})")
            return path
        if os.sep in executable:
            return executable
        found = shutil.which(executable, path=context.environment.get('PATH'))
        if found is None:
            raise LaunchError(f"node: executable '{executable}' not found on PATH")
        return found

    def expand_cmd(self, context):
        cmd = [self._find_executable(context)]
        cmd += [perform_substitutions(context, a) for a in self.arguments]
        if self.ros_arguments:
            cmd += ['--ros-args'] + [perform_substitutions(context, a)
                                     for a in self.ros_arguments]
        cmd.append('--ros-args')
        if self.node_name is not None:
            name = perform_substitutions(context, self.node_name)
            if not _NODE_NAME.fullmatch(name):
                raise LaunchError(f"node name '{name}' is not valid (letters, digits and _, "
                                  'not starting with a digit)')
            self.expanded_node_name = name
            cmd += ['-r', f'__node:={name}']
        if self.node_namespace is not None:
            namespace = perform_substitutions(context, self.node_namespace)
            if not namespace.startswith('/'):
                namespace = '/' + namespace
            if len(namespace) > 1:
                namespace = namespace.rstrip('/')
            if not _NAMESPACE.fullmatch(namespace):
                raise LaunchError(f"node namespace '{namespace}' is not valid")
            self.expanded_node_namespace = namespace
            cmd += ['-r', f'__ns:={namespace}']
        for kind, item in self.parameters:
            if kind == 'file':
                path = os.path.abspath(perform_substitutions(context, item))
                if not os.path.isfile(path):
                    raise LaunchError(f"parameter file '{path}' does not exist")
                cmd += ['--params-file', path]
            else:
                for name_subs, value in item:
                    name = perform_substitutions(context, name_subs)
                    typed = value.evaluate(context, name)
                    cmd += ['-p', f'{name}:={format_parameter_value(typed)}']
        for source, target in self.remappings:
            cmd += ['-r', f'{perform_substitutions(context, source)}:='
                          f'{perform_substitutions(context, target)}']
        return cmd

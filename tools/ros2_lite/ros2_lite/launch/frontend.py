"""
The YAML launch front end (launch_yaml + launch_ros' ``node``), for the supported subset.

A launch file is a YAML mapping with one key, ``launch``, holding a list of actions; each
action is a one-key mapping ``{type: attributes}``::

    launch:
    - arg: {name: rate, default: '100', description: control rate (Hz)}
    - let: {name: ns, value: exo}
    - node:
        pkg: exo_control
        exec: controller
        name: controller
        namespace: $(var ns)
        param:
        - {name: rate, value: $(var rate)}
        - {from: $(find-pkg-share exo_control)/config/controller.yaml}
        remap:
        - {from: joint_states, to: /exo/joint_states}
        output: screen
        on_exit: shutdown
    - executable: {cmd: python3 -m http.server, output: log, if: $(var serve)}
    - group:
        unless: $(var sim)
        children:
        - node: {pkg: exo_sim, exec: plant}

Supported actions: ``arg`` (name, default, description, choice), ``let`` (name, value),
``node`` (pkg, exec, name, namespace, exec_name, param, remap, ros_args, args, output,
on_exit, cwd, env, sigterm_timeout, sigkill_timeout), ``executable`` (cmd, name, cwd, env,
output, on_exit, sigterm_timeout, sigkill_timeout), ``group`` (scoped, forwarding,
children); ``if``/``unless`` on every action. Substitutions: ``$(var NAME [DEFAULT])``,
``$(env NAME [DEFAULT])``, ``$(optenv NAME [DEFAULT])``, ``$(find-pkg-share PKG)``,
``$(equals A B)``, ``$(not-equals A B)``, ``$(dirname)``, ``$(filename)``. ``$(eval ...)``
(Python evaluation) is refused. Anything else is a :class:`LaunchFileError` naming what is
supported. As in launch_yaml, attributes must have the right YAML type (quote ``'true'``,
``'5'`` where a string is expected) and unknown keys are errors.
"""

import os
import re
import shlex
from typing import List

import yaml

from ros2_lite.launch.actions import DeclareLaunchArgument
from ros2_lite.launch.actions import GroupAction
from ros2_lite.launch.actions import LaunchDescription
from ros2_lite.launch.actions import SetLaunchConfiguration
from ros2_lite.launch.actions import Shutdown
from ros2_lite.launch.conditions import IfCondition
from ros2_lite.launch.conditions import UnlessCondition
from ros2_lite.launch.errors import LaunchFileError
from ros2_lite.launch.execute_process import ExecuteProcess
from ros2_lite.launch.node import Node
from ros2_lite.launch.node import ParameterValue
from ros2_lite.launch.node import VALUE_TYPES
from ros2_lite.launch.substitutions import EnvironmentVariable
from ros2_lite.launch.substitutions import EqualsSubstitution
from ros2_lite.launch.substitutions import FindPackageShare
from ros2_lite.launch.substitutions import LaunchConfiguration
from ros2_lite.launch.substitutions import NotEqualsSubstitution
from ros2_lite.launch.substitutions import TextSubstitution
from ros2_lite.launch.substitutions import ThisLaunchFile
from ros2_lite.launch.substitutions import ThisLaunchFileDir

_IDENTIFIER = re.compile(r'[A-Za-z][A-Za-z0-9_-]*')

# name -> (min args, max args, factory(args, launch_file_path))
SUBSTITUTIONS = {
    'var': (1, 2, lambda a, p: LaunchConfiguration(a[0], default=a[1] if len(a) > 1 else None)),
    'env': (1, 2, lambda a, p: EnvironmentVariable(
        a[0], default_value=a[1] if len(a) > 1 else None)),
    'optenv': (1, 2, lambda a, p: EnvironmentVariable(
        a[0], default_value=a[1] if len(a) > 1 else '')),
    'find-pkg-share': (1, 1, lambda a, p: FindPackageShare(a[0])),
    'equals': (2, 2, lambda a, p: EqualsSubstitution(a[0], a[1])),
    'not-equals': (2, 2, lambda a, p: NotEqualsSubstitution(a[0], a[1])),
    'dirname': (0, 0, lambda a, p: ThisLaunchFileDir(launch_file_path=p)),
    'filename': (0, 0, lambda a, p: ThisLaunchFile(launch_file_path=p)),
}
SUPPORTED_SUBSTITUTIONS = ', '.join(SUBSTITUTIONS)
OUTPUT_VALUES = ('screen', 'log', 'both')


def _merge_text(parts):
    out = []
    for part in parts:
        if isinstance(part, TextSubstitution) and out and isinstance(out[-1], TextSubstitution):
            out[-1] = TextSubstitution(text=out[-1].text + part.text)
        else:
            out.append(part)
    return out


class _SubstitutionParser:
    """Recursive-descent parser of launch's substitution grammar (frontend/grammar.lark)."""

    def __init__(self, text: str, launch_file_path=None):
        self.text = text
        self.pos = 0
        self.launch_file_path = launch_file_path

    def error(self, message):
        raise LaunchFileError(f'{message} in {self.text!r}')

    def parse_template(self):
        parts, buf = [], []
        text, n = self.text, len(self.text)
        while self.pos < n:
            char = text[self.pos]
            if char == '\\' and self.pos + 1 < n:
                buf.append(text[self.pos + 1])
                self.pos += 2
            elif text.startswith('$(', self.pos):
                if buf:
                    parts.append(TextSubstitution(text=''.join(buf)))
                    buf = []
                parts.append(self.parse_substitution())
            else:
                buf.append(char)
                self.pos += 1
        if buf or not parts:
            parts.append(TextSubstitution(text=''.join(buf)))
        return _merge_text(parts)

    def parse_substitution(self):
        text = self.text
        start = self.pos
        self.pos += 2
        match = _IDENTIFIER.match(text, self.pos)
        if match is None:
            self.error(f"expected a substitution name after '$(' at position {start}")
        name = match.group(0)
        self.pos = match.end()
        args = []
        while True:
            if self.pos >= len(text):
                self.error(f"unterminated substitution '$({name}' (missing ')')")
            char = text[self.pos]
            if char == ')':
                self.pos += 1
                break
            if char.isspace():
                while self.pos < len(text) and text[self.pos].isspace():
                    self.pos += 1
                if self.pos < len(text) and text[self.pos] != ')':
                    args.append(self.parse_argument())
                continue
            self.error(f"unexpected {char!r} after '$({name}'")
        return self._instantiate(name, args, text[start:self.pos])

    def parse_argument(self):
        text = self.text
        if text[self.pos] in '\'"':
            return self.parse_quoted(text[self.pos])
        parts, buf = [], []
        while self.pos < len(text):
            char = text[self.pos]
            if char == '\\' and self.pos + 1 < len(text):
                buf.append(text[self.pos + 1])
                self.pos += 2
            elif text.startswith('$(', self.pos):
                if buf:
                    parts.append(TextSubstitution(text=''.join(buf)))
                    buf = []
                parts.append(self.parse_substitution())
            elif char.isspace() or char == ')':
                break
            elif char == '(':
                self.error("unexpected '(' in a substitution argument (write it as \\( or "
                           'quote the argument)')
            else:
                buf.append(char)
                self.pos += 1
        if buf:
            parts.append(TextSubstitution(text=''.join(buf)))
        return _merge_text(parts)

    def parse_quoted(self, quote):
        text = self.text
        start = self.pos
        self.pos += 1
        parts, buf = [], []
        while True:
            if self.pos >= len(text):
                self.error(f'unterminated quoted argument starting at position {start}')
            char = text[self.pos]
            if char == '\\' and self.pos + 1 < len(text):
                buf.append(text[self.pos + 1])
                self.pos += 2
            elif char == quote:
                self.pos += 1
                break
            elif text.startswith('$(', self.pos):
                if buf:
                    parts.append(TextSubstitution(text=''.join(buf)))
                    buf = []
                parts.append(self.parse_substitution())
            else:
                buf.append(char)
                self.pos += 1
        if buf or not parts:
            parts.append(TextSubstitution(text=''.join(buf)))
        return _merge_text(parts)

    def _instantiate(self, name, args, source):
        if name == 'eval':
            raise LaunchFileError(
                f'substitution {source!r}: $(eval ...) is not supported: this launch never '
                'evaluates Python expressions (use $(equals A B), $(not-equals A B) or a '
                f'launch argument); supported substitutions: {SUPPORTED_SUBSTITUTIONS}')
        if name not in SUBSTITUTIONS:
            raise LaunchFileError(
                f"substitution {source!r}: '{name}' is not supported by this launch; "
                f'supported substitutions: {SUPPORTED_SUBSTITUTIONS}')
        low, high, factory = SUBSTITUTIONS[name]
        if not low <= len(args) <= high:
            expected = str(low) if low == high else f'{low} or {high}'
            raise LaunchFileError(f'substitution {source!r}: $({name}) takes {expected} '
                                  f'argument(s), got {len(args)}')
        return factory(args, self.launch_file_path)


def parse_substitution(text: str, *, launch_file_path: str = None) -> list:
    """
    Parse the substitutions of ``text`` (``'a $(var b) c'`` -> [Text, LaunchConfiguration, Text]).

    Raises
    ------
    LaunchFileError
        Bad syntax, an unknown or refused substitution, a wrong number of arguments.

    """
    if not isinstance(text, str):
        raise TypeError(f'parse_substitution: expected a str, got {type(text).__name__}')
    return _SubstitutionParser(text, launch_file_path).parse_template()


def parse_command_line(text: str, *, launch_file_path: str = None) -> list:
    """
    ``text`` split into arguments (each a list of substitutions), as launch does.

    Literal text is split at whitespace (shell quoting rules); a substitution is glued to
    the text it touches: ``'$(dirname)/run.py --fast'`` is two arguments.
    """
    args, current = [], []

    def end_argument():
        nonlocal current
        if current:
            args.append(current)
        current = []
    for sub in parse_substitution(text, launch_file_path=launch_file_path):
        if not isinstance(sub, TextSubstitution):
            current.append(sub)
            continue
        try:
            tokens = shlex.split(sub.text)
        except ValueError as exc:
            raise LaunchFileError(f'cannot split {text!r} into arguments: {exc}') from None
        if not tokens:
            end_argument()
            continue
        if sub.text[0].isspace():
            end_argument()
        current.append(TextSubstitution(text=tokens[0]))
        for token in tokens[1:]:
            end_argument()
            current.append(TextSubstitution(text=token))
        if sub.text[-1].isspace():
            end_argument()
    end_argument()
    return args


_TYPE_NAMES = {str: 'a string', bool: 'a boolean', float: 'a number', int: 'an integer'}


class Entity:
    """One YAML entity: ``type_name`` and its attributes (or list of children)."""

    def __init__(self, element, type_name: str):
        self.element = element
        self.type_name = type_name
        self._read = set()

    def get_attr(self, name: str, *, data_type=str, optional: bool = False):
        """
        Attribute ``name`` checked against ``data_type``.

        ``data_type`` is ``str``, ``bool`` (a str is accepted too), ``float`` (int or str
        accepted too), ``None`` (any scalar or list) or ``'entities'`` (a list of mappings,
        returned as entities).
        """
        if not isinstance(self.element, dict):
            raise LaunchFileError(f'`{self.type_name}` must be a mapping of attributes, got '
                                  f'{type(self.element).__name__}')
        if name not in self.element:
            if optional:
                return None
            raise LaunchFileError(f"`{self.type_name}` needs the attribute '{name}'")
        self._read.add(name)
        value = self.element[name]
        if data_type == 'entities':
            if (isinstance(value, list) and value
                    and all(isinstance(item, dict) for item in value)):
                return [Entity(item, name) for item in value]
            raise LaunchFileError(f"attribute '{name}' of `{self.type_name}` must be a list of "
                                  f'mappings, got {value!r}')
        if data_type is None:
            if isinstance(value, (str, bool, int, float)) or (
                    isinstance(value, list) and all(
                        isinstance(v, (str, bool, int, float)) for v in value)):
                return value
            raise LaunchFileError(f"attribute '{name}' of `{self.type_name}` must be a scalar "
                                  f'or a list of scalars, got {value!r}')
        accepted = {str: (str,), bool: (bool, str), float: (float, int, str)}[data_type]
        if isinstance(value, accepted) and not (data_type is float and isinstance(value, bool)):
            return value
        hint = ''
        if data_type is str and isinstance(value, (bool, int, float)):
            hint = f" (quote it: '{yaml.safe_dump(value).splitlines()[0]}')"
        raise LaunchFileError(
            f"attribute '{name}' of `{self.type_name}` must be {_TYPE_NAMES[data_type]}, got "
            f'{type(value).__name__} {value!r}{hint}')

    @property
    def children(self) -> List['Entity']:
        """Return the sub-entities: the list itself, or the ``children`` attribute of a mapping."""
        if isinstance(self.element, dict):
            if 'children' not in self.element:
                raise LaunchFileError(f'`{self.type_name}` needs a `children` list of actions')
            self._read.add('children')
            children = self.element['children']
        else:
            children = self.element
        if not isinstance(children, list):
            raise LaunchFileError(f'the children of `{self.type_name}` must be a list of actions, '
                                  f'got {type(children).__name__}')
        entities = []
        for child in children:
            if not isinstance(child, dict) or len(child) != 1:
                raise LaunchFileError(
                    f'each action in `{self.type_name}` must be a mapping with one key (the '
                    f'action type), got {child!r}')
            (type_name, element), = child.items()
            entities.append(Entity(element, type_name))
        return entities

    def assert_entity_completely_parsed(self, known_elsewhere=()):
        """Refuse attributes nobody read (typos, unsupported options)."""
        if not isinstance(self.element, dict):
            return
        unread = set(self.element) - self._read - set(known_elsewhere)
        if unread:
            keys = ', '.join(sorted(map(str, unread)))
            raise LaunchFileError(f'unexpected key(s) in `{self.type_name}`: {keys}')


# Keys real launch accepts but this subset does not: a clearer message than "unexpected".
_UNSUPPORTED_KEYS = {
    'respawn', 'respawn_delay', 'respawn_max_retries', 'launch-prefix', 'shell', 'emulate_tty',
    'node-name', 'output_format', 'cached_output', 'log_cmd', 'keep', 'allow_substs',
}


class Parser:
    """Turns YAML entities into actions (one method per action type)."""

    ACTIONS = ('arg', 'let', 'node', 'executable', 'group')

    def __init__(self, launch_file_path: str = None):
        self.launch_file_path = launch_file_path

    def parse_substitution(self, text: str) -> list:
        return parse_substitution(text, launch_file_path=self.launch_file_path)

    def parse_command_line(self, text: str) -> list:
        return parse_command_line(text, launch_file_path=self.launch_file_path)

    def parse_description(self, root: Entity) -> LaunchDescription:
        return LaunchDescription([self.parse_action(e) for e in root.children],
                                 source_path=self.launch_file_path)

    def parse_action(self, entity: Entity):
        method = getattr(self, '_parse_' + entity.type_name.replace('-', '_'), None)
        if entity.type_name not in self.ACTIONS or method is None:
            raise LaunchFileError(f'action `{entity.type_name}` is not supported by this launch; '
                                  f"supported actions: {', '.join(self.ACTIONS)}")
        if not isinstance(entity.element, (dict, list)):
            raise LaunchFileError(f'`{entity.type_name}` must be a mapping of attributes, got '
                                  f'{entity.element!r}')
        action = method(entity)
        unsupported = sorted(k for k in (entity.element if isinstance(entity.element, dict)
                                         else {}) if k in _UNSUPPORTED_KEYS)
        if unsupported:
            raise LaunchFileError(f"key(s) {', '.join(unsupported)} of `{entity.type_name}` are "
                                  'not supported by this launch')
        entity.assert_entity_completely_parsed()
        return action

    # helpers -----------------------------------------------------------------------------
    def _condition(self, entity):
        if not isinstance(entity.element, dict):
            return None
        if_text = entity.get_attr('if', optional=True)
        unless_text = entity.get_attr('unless', optional=True)
        if if_text is not None and unless_text is not None:
            raise LaunchFileError(f"`{entity.type_name}`: 'if' and 'unless' cannot be used "
                                  'together')
        if if_text is not None:
            return IfCondition(self.parse_substitution(if_text))
        if unless_text is not None:
            return UnlessCondition(self.parse_substitution(unless_text))
        return None

    def _optional_subs(self, entity, name):
        value = entity.get_attr(name, optional=True)
        return None if value is None else self.parse_substitution(value)

    def _process_kwargs(self, entity):
        kwargs = {'condition': self._condition(entity)}
        for key in ('cwd', 'output'):
            value = self._optional_subs(entity, key)
            if value is not None:
                kwargs[key] = value
        output = entity.get_attr('output', optional=True)
        if output is not None and '$(' not in output and output not in OUTPUT_VALUES:
            raise LaunchFileError(f"`{entity.type_name}`: output '{output}' is not supported "
                                  f"(supported: {', '.join(OUTPUT_VALUES)})")
        on_exit = entity.get_attr('on_exit', optional=True)
        if on_exit is not None:
            if on_exit != 'shutdown':
                raise LaunchFileError(f"`{entity.type_name}`: on_exit must be 'shutdown', got "
                                      f"'{on_exit}'")
            kwargs['on_exit'] = [Shutdown()]
        for key in ('sigterm_timeout', 'sigkill_timeout'):
            value = entity.get_attr(key, data_type=float, optional=True)
            if value is not None:
                if isinstance(value, str):
                    kwargs[key] = self.parse_substitution(value)
                elif value < 0:
                    raise LaunchFileError(f'`{entity.type_name}`: {key} must not be negative')
                else:
                    kwargs[key] = str(float(value))
        env = entity.get_attr('env', data_type='entities', optional=True)
        if env is not None:
            additional = {}
            for item in env:
                additional[item.get_attr('name')] = self.parse_substitution(item.get_attr('value'))
                item.assert_entity_completely_parsed()
            kwargs['additional_env'] = additional
        return kwargs

    # actions -----------------------------------------------------------------------------
    def _parse_arg(self, entity):
        default = entity.get_attr('default', optional=True)
        choices = entity.get_attr('choice', data_type='entities', optional=True)
        choice_values = None
        if choices is not None:
            choice_values = []
            for choice in choices:
                choice_values.append(choice.get_attr('value'))
                choice.assert_entity_completely_parsed()
        return DeclareLaunchArgument(
            entity.get_attr('name'),
            default_value=None if default is None else self.parse_substitution(default),
            description=entity.get_attr('description', optional=True),
            choices=choice_values, condition=self._condition(entity))

    def _parse_let(self, entity):
        return SetLaunchConfiguration(
            self.parse_substitution(entity.get_attr('name')),
            self.parse_substitution(entity.get_attr('value')),
            condition=self._condition(entity))

    def _parse_group(self, entity):
        attributes = isinstance(entity.element, dict)
        scoped = entity.get_attr('scoped', data_type=bool, optional=True) if attributes else None
        forwarding = (entity.get_attr('forwarding', data_type=bool, optional=True)
                      if attributes else None)
        kwargs = {'condition': self._condition(entity)}
        for key, value in (('scoped', scoped), ('forwarding', forwarding)):
            if isinstance(value, str):
                if value.lower() not in ('true', 'false'):
                    raise LaunchFileError(f"`group`: {key} must be true or false, got '{value}'")
                value = value.lower() == 'true'
            if value is not None:
                kwargs[key] = value
        actions = [self.parse_action(child) for child in entity.children]
        return GroupAction(actions, **kwargs)

    def _parse_executable(self, entity):
        kwargs = self._process_kwargs(entity)
        name = self._optional_subs(entity, 'name')
        if name is not None:
            kwargs['name'] = name
        cmd = self.parse_command_line(entity.get_attr('cmd'))
        if not cmd:
            raise LaunchFileError('`executable`: cmd is empty')
        return ExecuteProcess(cmd=cmd, **kwargs)

    def _parse_node(self, entity):
        kwargs = self._process_kwargs(entity)
        for key, target in (('pkg', 'package'), ('name', 'name'), ('namespace', 'namespace'),
                            ('exec_name', 'exec_name')):
            value = self._optional_subs(entity, key)
            if value is not None:
                kwargs[target] = value
        kwargs['executable'] = self.parse_substitution(entity.get_attr('exec'))
        for key, target in (('args', 'arguments'), ('ros_args', 'ros_arguments')):
            value = entity.get_attr(key, optional=True)
            if value is not None:
                kwargs[target] = self.parse_command_line(value)
        remaps = entity.get_attr('remap', data_type='entities', optional=True)
        if remaps is not None:
            kwargs['remappings'] = []
            for remap in remaps:
                kwargs['remappings'].append((self.parse_substitution(remap.get_attr('from')),
                                             self.parse_substitution(remap.get_attr('to'))))
                remap.assert_entity_completely_parsed()
        params = entity.get_attr('param', data_type='entities', optional=True)
        if params is not None:
            kwargs['parameters'] = [self._parse_parameter(p) for p in params]
        return Node(**kwargs)

    def _parse_parameter(self, param):
        source = param.get_attr('from', optional=True)
        name = param.get_attr('name', optional=True)
        if source is not None and name is not None:
            raise LaunchFileError("`param`: 'name' and 'from' are mutually exclusive")
        if source is not None:
            param.assert_entity_completely_parsed(_UNSUPPORTED_KEYS)
            self._refuse_unsupported(param)
            return self.parse_substitution(source)
        if name is None:
            raise LaunchFileError("`param` needs 'name' (with 'value' or nested 'param') or "
                                  "'from' (a parameter file)")
        return dict([self._parse_named_parameter(param)])

    def _refuse_unsupported(self, entity):
        bad = sorted(k for k in entity.element if k in _UNSUPPORTED_KEYS)
        if bad:
            raise LaunchFileError(f"key(s) {', '.join(bad)} of `{entity.type_name}` are not "
                                  'supported by this launch')

    def _parse_named_parameter(self, param):
        name = tuple(self.parse_substitution(param.get_attr('name')))
        value_type = param.get_attr('type', optional=True)
        if value_type is not None and value_type not in VALUE_TYPES:
            raise LaunchFileError(f"`param` {param.element.get('name')!r}: type '{value_type}' "
                                  f"is not one of {', '.join(VALUE_TYPES)}")
        value = param.get_attr('value', data_type=None, optional=True)
        nested = param.get_attr('param', data_type='entities', optional=True)
        param.assert_entity_completely_parsed()
        if value is not None and nested is not None:
            raise LaunchFileError("`param`: 'value' and nested 'param' are mutually exclusive")
        if nested is not None:
            if value_type is not None:
                raise LaunchFileError("`param`: 'type' and nested 'param' are mutually exclusive")
            return name, dict(self._parse_named_parameter(p) for p in nested)
        if value is None:
            raise LaunchFileError(f"`param` {param.element.get('name')!r} needs a 'value' "
                                  "(or nested 'param')")
        if isinstance(value, str):
            typed = ParameterValue(self.parse_substitution(value), value_type=value_type)
        elif isinstance(value, list):
            items = [self.parse_substitution(v) if isinstance(v, str) else v for v in value]
            typed = ParameterValue(items, value_type=value_type)
        else:
            typed = ParameterValue(value, value_type=value_type)
        return name, typed


def load_launch_file(path: str) -> LaunchDescription:
    """
    Load the :class:`LaunchDescription` of the YAML launch file at ``path``.

    Raises
    ------
    LaunchFileError
        The file cannot be read, is not YAML, or does not follow the supported format;
        the message starts with the file's path.

    """
    try:
        with open(path, encoding='utf-8') as stream:
            tree = yaml.safe_load(stream)
    except OSError as exc:
        raise LaunchFileError(f"cannot read launch file '{path}': {exc.strerror}") from None
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' (line {where.line + 1})' if where is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise LaunchFileError(f"launch file '{path}' is not valid YAML{at}: {problem}") from None
    if not isinstance(tree, dict) or list(tree) != ['launch']:
        got = list(tree) if isinstance(tree, dict) else type(tree).__name__
        raise LaunchFileError(f"launch file '{path}': expected one top-level key 'launch' "
                              f'(a list of actions), got {got}')
    if not isinstance(tree['launch'], list):
        raise LaunchFileError(f"launch file '{path}': 'launch' must be a list of actions")
    parser = Parser(os.path.abspath(path))
    try:
        return parser.parse_description(Entity(tree['launch'], 'launch'))
    except (LaunchFileError, TypeError, ValueError) as exc:
        raise LaunchFileError(f"launch file '{path}': {exc}") from None

"""
Entities of a launch description and the generic actions (arguments, groups, events).

An entity is visited by the launch service: ``visit(context)`` returns the sub-entities to
visit next (or None); an entity with on-going work (a process) returns an asyncio future
from ``get_asyncio_future()``. An :class:`Action` is an entity with an optional condition,
checked when it is visited. Constructors take keyword arguments and check their types.
"""

from typing import Callable
from typing import List
from typing import Optional
from typing import Sequence

from ros2_lite.launch.conditions import Condition
from ros2_lite.launch.errors import LaunchArgumentError
from ros2_lite.launch.events import describe_returncode
from ros2_lite.launch.events import Event
from ros2_lite.launch.events import EventHandler
from ros2_lite.launch.events import ProcessExited
from ros2_lite.launch.events import Shutdown as ShutdownEvent
from ros2_lite.launch.substitutions import describe_substitutions
from ros2_lite.launch.substitutions import normalize_to_list_of_substitutions
from ros2_lite.launch.substitutions import perform_substitutions
from ros2_lite.launch.substitutions import SomeSubstitutions


def ensure_type(value, types, name: str, owner: str):
    """Raise TypeError naming ``owner``'s argument ``name`` unless ``value`` is a ``types``."""
    if not isinstance(value, types):
        names = ' or '.join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
        raise TypeError(f"{owner}: '{name}' must be {names}, got {type(value).__name__}: "
                        f'{value!r}')
    return value


class LaunchDescriptionEntity:
    """Something the launch service visits."""

    def visit(self, context) -> Optional[list]:
        """Do this entity's work; return the entities to visit next."""
        return None

    def get_asyncio_future(self):
        """Return a future that is done when this entity's on-going work is finished, or None."""
        return None

    def get_sub_entities(self) -> list:
        """Entities nested in this one (for introspection, e.g. the launch arguments)."""
        return []

    def describe(self) -> str:
        return type(self).__name__


class LaunchDescription(LaunchDescriptionEntity):
    """
    An ordered list of entities (what a launch file describes).

    Parameters
    ----------
    initial_entities : list, optional
        The entities, visited in order.
    source_path : str, optional
        The launch file they come from (for messages).

    """

    def __init__(self, initial_entities: Optional[Sequence] = None, *, source_path=None):
        entities = list(initial_entities or [])
        for entity in entities:
            ensure_type(entity, LaunchDescriptionEntity, 'initial_entities item',
                        'LaunchDescription')
        self.entities = entities
        self.source_path = source_path

    def add_action(self, action) -> None:
        ensure_type(action, LaunchDescriptionEntity, 'action', 'LaunchDescription.add_action')
        self.entities.append(action)

    add_entity = add_action

    def visit(self, context):
        return list(self.entities)

    def get_sub_entities(self):
        return list(self.entities)

    def get_launch_arguments(self) -> List['DeclareLaunchArgument']:
        """
        Every :class:`DeclareLaunchArgument` in it (nested groups too), in order.

        Arguments under a condition have ``conditionally_included`` set.
        """
        found = []

        def walk(entities, conditional):
            for entity in entities:
                is_conditional = conditional or getattr(entity, 'condition', None) is not None
                if isinstance(entity, DeclareLaunchArgument):
                    entity.conditionally_included = is_conditional
                    found.append(entity)
                elif isinstance(entity, (LaunchDescription, GroupAction)):
                    walk(entity.get_sub_entities(), is_conditional)
        walk(self.entities, False)
        return found

    def describe(self) -> str:
        return f'LaunchDescription({self.source_path or ""})'


class Action(LaunchDescriptionEntity):
    """An entity with an optional ``condition`` (an ``if``/``unless``)."""

    def __init__(self, *, condition: Optional[Condition] = None) -> None:
        if condition is not None:
            ensure_type(condition, Condition, 'condition', type(self).__name__)
        self.condition = condition

    def visit(self, context):
        if self.condition is not None and not self.condition.evaluate(context):
            return None
        return self.execute(context)

    def execute(self, context) -> Optional[list]:
        """Do the action's work (its condition holds); return entities to visit next."""
        return None


class DeclareLaunchArgument(Action):
    """
    Declare a launch argument ``name:=value`` (``arg`` in YAML).

    When visited: a value given on the command line (already a launch configuration) is
    kept, else the default is used, else it is a :class:`LaunchArgumentError`. With
    ``choices`` the value must be one of them.
    """

    def __init__(self, name: str, *, default_value: SomeSubstitutions = None,
                 description: Optional[str] = None, choices: Optional[List[str]] = None,
                 condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        self.name = ensure_type(name, str, 'name', 'DeclareLaunchArgument')
        if not name:
            raise ValueError("DeclareLaunchArgument: 'name' must not be empty")
        self.default_value = (None if default_value is None
                              else normalize_to_list_of_substitutions(default_value))
        if choices is not None:
            ensure_type(choices, (list, tuple), 'choices', 'DeclareLaunchArgument')
            if not choices:
                raise ValueError("DeclareLaunchArgument: 'choices' must not be empty")
            for choice in choices:
                ensure_type(choice, str, 'choices item', 'DeclareLaunchArgument')
            choices = list(choices)
        self.choices = choices
        if description is not None:
            ensure_type(description, str, 'description', 'DeclareLaunchArgument')
            text = description
            if choices is not None:
                text = text if text.endswith('.') else text + '.'
                text += f' Valid choices are: {choices}'
        else:
            text = 'no description given' if choices is None else f'One of: {choices}'
        self.description = text
        self.conditionally_included = False

    def execute(self, context):
        configurations = context.launch_configurations
        if self.name not in configurations:
            if self.default_value is None:
                raise LaunchArgumentError(
                    f"Required launch argument '{self.name}' (description: "
                    f"'{self.description}') was not provided: give it as {self.name}:=<value>")
            configurations[self.name] = perform_substitutions(context, self.default_value)
        if self.choices is not None and configurations[self.name] not in self.choices:
            raise LaunchArgumentError(
                f"Argument '{self.name}' provided value '{configurations[self.name]}' is not "
                f'valid. Valid options are: {self.choices}')
        return None

    def describe(self):
        return f'DeclareLaunchArgument({self.name})'


class SetLaunchConfiguration(Action):
    """Set launch configuration ``name`` to ``value`` (``let`` in YAML)."""

    def __init__(self, name: SomeSubstitutions, value: SomeSubstitutions, *,
                 condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        self.name = normalize_to_list_of_substitutions(name)
        self.value = normalize_to_list_of_substitutions(value)

    def execute(self, context):
        name = perform_substitutions(context, self.name)
        context.launch_configurations[name] = perform_substitutions(context, self.value)
        return None

    def describe(self):
        return (f'SetLaunchConfiguration({describe_substitutions(self.name)} = '
                f'{describe_substitutions(self.value)})')


class PushLaunchConfigurations(Action):
    """Open a launch configuration scope."""

    def execute(self, context):
        context.push_launch_configurations()


class PopLaunchConfigurations(Action):
    """Close the innermost launch configuration scope."""

    def execute(self, context):
        context.pop_launch_configurations()


class GroupAction(Action):
    """
    A list of actions under one condition (``group`` in YAML).

    With ``scoped`` (the default) the launch configurations set inside do not leak out;
    ``forwarding=False`` starts the scope from only ``launch_configurations``.
    """

    def __init__(self, actions: Sequence, *, scoped: bool = True, forwarding: bool = True,
                 launch_configurations: Optional[dict] = None,
                 condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        ensure_type(actions, (list, tuple), 'actions', 'GroupAction')
        for action in actions:
            ensure_type(action, LaunchDescriptionEntity, 'actions item', 'GroupAction')
        self.actions = list(actions)
        self.scoped = ensure_type(scoped, bool, 'scoped', 'GroupAction')
        self.forwarding = ensure_type(forwarding, bool, 'forwarding', 'GroupAction')
        self.launch_configurations = dict(launch_configurations or {})

    def get_sub_entities(self):
        return list(self.actions)

    def execute(self, context):
        sets = [SetLaunchConfiguration(k, v) for k, v in self.launch_configurations.items()]
        if not self.scoped:
            return sets + list(self.actions)
        prologue = [PushLaunchConfigurations()]
        if not self.forwarding:
            prologue.append(_ClearLaunchConfigurations())
        return prologue + sets + list(self.actions) + [PopLaunchConfigurations()]

    def describe(self):
        return f'GroupAction({len(self.actions)} actions)'


class _ClearLaunchConfigurations(Action):

    def execute(self, context):
        context.launch_configurations.clear()


class EmitEvent(Action):
    """Emit ``event`` when visited."""

    def __init__(self, *, event: Event, condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        self.event = ensure_type(event, Event, 'event', type(self).__name__)

    def execute(self, context):
        context.emit_event(self.event)


class Shutdown(EmitEvent):
    """
    Shut the whole launch down (``on_exit: shutdown`` uses it).

    Visited for a :class:`~ros2_lite.launch.events.ProcessExited` event (as a process's
    ``on_exit``), the process is *required*: the Shutdown event carries its name and return
    code, and the first required process that exited non-zero sets the launch's exit code
    (:mod:`ros2_lite.launch.launch_service`).
    """

    def __init__(self, *, reason: str = 'reason not given',
                 condition: Optional[Condition] = None) -> None:
        ensure_type(reason, str, 'reason', 'Shutdown')
        self.reason = reason
        super().__init__(event=ShutdownEvent(reason=reason), condition=condition)

    def execute(self, context):
        event = context.get_local('event')
        if isinstance(event, ProcessExited):
            if event.returncode == 0:
                how = 'exited cleanly'
            else:
                how = f'exited with code {describe_returncode(event.returncode)}'
            log = context.logger.info if event.returncode == 0 else context.logger.error
            then = ('the launch is already shutting down' if context.is_shutdown
                    else 'shutting down launched system')
            log('launch', f'process[{event.name}] was required (on_exit: shutdown) and {how}: '
                f'{then}')
            self.event = ShutdownEvent(
                reason=f'process[{event.name}] exited (on_exit: shutdown)',
                process_name=event.name, returncode=event.returncode)
        else:
            self.event = ShutdownEvent(reason=self.reason)
        return super().execute(context)


class RegisterEventHandler(Action):
    """Register ``event_handler`` when visited."""

    def __init__(self, event_handler: EventHandler, *,
                 condition: Optional[Condition] = None) -> None:
        super().__init__(condition=condition)
        self.event_handler = ensure_type(event_handler, EventHandler, 'event_handler',
                                         'RegisterEventHandler')

    def execute(self, context):
        context.register_event_handler(self.event_handler)


class LogInfo(Action):
    """Log ``msg`` (logger ``launch.user``)."""

    def __init__(self, *, msg: SomeSubstitutions, condition: Optional[Condition] = None):
        super().__init__(condition=condition)
        self.msg = normalize_to_list_of_substitutions(msg)

    def execute(self, context):
        context.logger.info('launch.user', perform_substitutions(context, self.msg))


class OpaqueFunction(Action):
    """Call ``function(context, *args, **kwargs)``; it may return entities to visit."""

    def __init__(self, *, function: Callable, args: Optional[Sequence] = None,
                 kwargs: Optional[dict] = None, condition: Optional[Condition] = None):
        super().__init__(condition=condition)
        if not callable(function):
            raise TypeError("OpaqueFunction: 'function' must be callable")
        self.function = function
        self.args = list(args or [])
        self.kwargs = dict(kwargs or {})

    def execute(self, context):
        return self.function(context, *self.args, **self.kwargs)

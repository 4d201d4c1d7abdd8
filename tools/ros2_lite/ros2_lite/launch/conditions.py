"""Conditions of actions (``if:`` / ``unless:``), evaluated when the action is visited."""

from ros2_lite.launch.errors import InvalidConditionExpression
from ros2_lite.launch.substitutions import normalize_to_list_of_substitutions
from ros2_lite.launch.substitutions import perform_substitutions
from ros2_lite.launch.substitutions import SomeSubstitutions

TRUE_EXPRESSIONS = ('true', '1')
FALSE_EXPRESSIONS = ('false', '0')


def evaluate_condition_expression(context, expression) -> bool:
    """
    Truth of a condition expression, as launch does it.

    Parameters
    ----------
    context : LaunchContext
        Context the substitutions are performed in.
    expression : list of Substitution
        The expression; once performed it must be ``true``/``1`` or ``false``/``0``
        (any case).

    Raises
    ------
    InvalidConditionExpression
        The performed text is anything else.

    """
    text = perform_substitutions(context, expression)
    if text.lower() in TRUE_EXPRESSIONS:
        return True
    if text.lower() in FALSE_EXPRESSIONS:
        return False
    raise InvalidConditionExpression(
        f"Unexpected condition expression '{text}': valid expressions (case insensitive) "
        f"are {', '.join(TRUE_EXPRESSIONS + FALSE_EXPRESSIONS)}")


class Condition:
    """Base class: ``evaluate(context) -> bool``."""

    def evaluate(self, context) -> bool:
        """Return True when the action it guards is to be executed."""
        raise NotImplementedError


class IfCondition(Condition):
    """True when the expression is ``true``/``1``."""

    def __init__(self, predicate_expression: SomeSubstitutions) -> None:
        self.predicate_expression = normalize_to_list_of_substitutions(predicate_expression)

    def evaluate(self, context) -> bool:
        return evaluate_condition_expression(context, self.predicate_expression)


class UnlessCondition(IfCondition):
    """True when the expression is ``false``/``0``."""

    def evaluate(self, context) -> bool:
        return not super().evaluate(context)

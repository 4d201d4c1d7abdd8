"""
Verb extensions of the ``ros2`` command: one module per verb, registered as entry points.

Each verb is a subclass of :class:`VerbExtension` listed in the ``ros2_lite.verb`` entry-point
group (see ``pyproject.toml``), in the spirit of ros2cli's ``VerbExtension``. A verb made of
sub-verbs (``ros2 topic echo``, ``ros2 node list``) is a :class:`VerbGroup`: its sub-verbs are
themselves :class:`VerbExtension` subclasses listed in their own entry-point group.
"""

import argparse
from importlib import metadata


class VerbExtension:
    """
    One verb of the ``ros2`` command (``run``, ``launch``, ``topic`` ...).

    Subclasses set :attr:`description`, add their arguments in :meth:`add_arguments` and
    do their work in :meth:`main`, which returns the process exit code (0 success,
    1 runtime failure, 2 usage error).
    """

    description = ''

    def add_arguments(self, parser: argparse.ArgumentParser, cli_name: str) -> None:
        """Add this verb's arguments (and sub-verbs) to ``parser``."""

    def main(self, *, parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
        """Run the verb with the parsed ``args``; return the exit code."""
        raise NotImplementedError


class UsageError(Exception):
    """A usage error: the message is printed on one line and the command exits 2."""


class RuntimeFailure(Exception):
    """A failure at run time (not the user's input): one-line message, exit code 1."""


def load_entry_points(group: str) -> dict:
    """
    Entry points of ``group`` by name (not loaded), sorted by name.

    Parameters
    ----------
    group : str
        The entry-point group, e.g. ``'ros2_lite.verb'``.

    Returns
    -------
    dict
        ``{name: importlib.metadata.EntryPoint}``.

    """
    points = {ep.name: ep for ep in metadata.entry_points(group=group)}
    return dict(sorted(points.items()))


def verb_description(verb_class) -> str:
    """First line of a verb's description (its ``description`` or docstring)."""
    text = getattr(verb_class, 'description', '') or (verb_class.__doc__ or '')
    return text.strip().splitlines()[0] if text.strip() else ''


class VerbGroup(VerbExtension):
    """
    A verb whose work is done by sub-verbs (``ros2 topic <sub-verb>``).

    Subclasses set :attr:`subverb_group`, the entry-point group listing the sub-verb
    classes. A sub-verb that fails to import is listed as unavailable (using it is a
    runtime failure) instead of breaking the others.
    """

    subverb_group = ''

    def add_arguments(self, parser, cli_name):
        points = load_entry_points(self.subverb_group)
        sub = parser.add_subparsers(
            dest='_subverb', metavar='VERB', title='Commands')
        for name, point in points.items():
            try:
                verb_class = point.load()
            except Exception as exc:  # noqa: BLE001 - reported when the sub-verb is used
                sub_parser = sub.add_parser(name, help=f'(unavailable: {exc})')
                sub_parser.set_defaults(_subverb_instance=_Unavailable(f'{cli_name} {name}', exc),
                                        _prog=sub_parser.prog)
                continue
            verb = verb_class()
            sub_parser = sub.add_parser(
                name, help=verb_description(verb_class),
                description=verb_description(verb_class))
            sub_parser.set_defaults(_subverb_instance=verb, _subverb_parser=sub_parser,
                                    _prog=sub_parser.prog)
            verb.add_arguments(sub_parser, f'{cli_name} {name}')

    def main(self, *, parser, args):
        verb = getattr(args, '_subverb_instance', None)
        if verb is None:
            parser.print_help()
            return 0
        return verb.main(parser=getattr(args, '_subverb_parser', parser), args=args)


class _Unavailable(VerbExtension):

    def __init__(self, name, exc):
        self._name = name
        self._exc = exc

    def main(self, *, parser, args):
        raise RuntimeFailure(f'{self._name} is not available: {self._exc}')

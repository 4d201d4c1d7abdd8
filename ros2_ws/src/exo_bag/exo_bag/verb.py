"""
``ros2 bag``: record, info, play and recover rosbag2 MCAP bags.

Registered in the ``ros2_lite.verb`` entry-point group by this package's ``setup.py``
(``bag = exo_bag.verb:BagVerb``): the project's ``ros2`` command (tools/ros2_lite) finds it in
``exo_bag``'s egg-info on the overlay's PYTHONPATH, the way ros2cli finds the verbs of
``rosbag2_py``/``ros2bag``. It follows ros2_lite's verb interface (``description``,
``add_arguments(parser, cli_name)``, ``main(parser=, args=)`` returning the exit code) without
importing ros2_lite.

The options of ``record`` and ``play`` are the recorder's and the player's own
(:func:`exo_bag.recorder.add_record_arguments`, :func:`exo_bag.player.add_play_arguments`), and
the sub-verbs run their code (:func:`exo_bag.recorder.run`, :func:`exo_bag.player.run`). Bad
input (missing, truncated, non-MCAP or non-ROS 2 file, existing output) is reported on one line
naming the file, with exit code 2.
"""

import argparse
import sys

from exo_bag.player import add_play_arguments
from exo_bag.recorder import add_record_arguments


def add_info_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``ros2 bag info`` options."""
    parser.add_argument('bag', metavar='BAG', help='bag folder or .mcap file')


def add_recover_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``ros2 bag recover`` options."""
    parser.add_argument('src', metavar='SRC', help='crashed bag folder or .mcap file')
    parser.add_argument('dst', metavar='DST', help='new bag folder or .mcap file')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing DST')


#: sub-verb: (help, description, function adding its options)
SUBVERBS = {
    'record': ('record topics into a bag', 'Record topics into a rosbag2 MCAP bag.',
               add_record_arguments),
    'info': ('print a summary of a bag', 'Print a summary of a bag.', add_info_arguments),
    'play': ('publish the messages of a bag', 'Play a bag back in log-time order.',
             add_play_arguments),
    'recover': ('make a complete bag of a crashed recording',
                'Copy every complete chunk of a truncated bag (crashed recording) into a new, '
                'complete bag.', add_recover_arguments),
}


class BagVerb:
    """Record, inspect, play and recover rosbag2 MCAP bags."""

    description = 'Record, inspect, play and recover rosbag2 (MCAP) bags'

    def add_arguments(self, parser, cli_name):
        sub = parser.add_subparsers(dest='bag_verb', metavar='VERB')
        for name, (help_text, description, add) in SUBVERBS.items():
            add(sub.add_parser(name, help=help_text, description=description))

    def main(self, *, parser, args):
        verb = getattr(args, 'bag_verb', None)
        if verb is None:
            parser.print_usage(sys.stderr)
            print(f'{parser.prog}: error: choose a verb: {", ".join(SUBVERBS)}',
                  file=sys.stderr)
            return 2
        return getattr(self, '_' + verb)(args, f'{parser.prog} {verb}')

    @staticmethod
    def _record(args, prog) -> int:
        from exo_bag.recorder import run
        return run(args, prog=prog)

    @staticmethod
    def _info(args, prog) -> int:
        from exo_bag import BagError, format_info, open_bag
        try:
            with open_bag(args.bag) as reader:
                print(format_info(reader))
        except BagError as err:
            print(f'{prog}: {err}', file=sys.stderr)
            return 2
        return 0

    @staticmethod
    def _play(args, prog) -> int:
        from exo_bag.player import run
        return run(args, prog=prog)

    @staticmethod
    def _recover(args, prog) -> int:
        from exo_bag import BagError, recover
        try:
            stats = recover(args.src, args.dst, overwrite=args.overwrite)
        except BagError as err:
            print(f'{prog}: {err}', file=sys.stderr)
            return 2
        state = ('the source was complete: nothing lost' if stats.complete
                 else f'{stats.dropped_bytes} bytes at the end were unreadable ({stats.reason})')
        print(f'Recovered {stats.messages} messages on {stats.topics} topics '
              f'({stats.chunks} chunks) from {args.src} into {args.dst}; {state}')
        return 0

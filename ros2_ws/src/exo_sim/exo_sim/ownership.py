"""
Who may publish a joint's command topic: the ROS-free part of the simulator's ownership check.

The owner of ``/<joint>/effort_command`` is one node, ``/mfanftsmc_<joint>``. A command cannot
be told apart by its sender (rclpy's message info carries no publisher GID here), so any other
publisher on the topic makes all of its commands untrusted. DDS discovers an endpoint before
its node's name arrives, so a publisher of no known node is not an intruder at once: before the
start it is something start-up waits for, after the start it is an intruder once it stays
unnamed for ``identify_timeout`` (a non-ROS DDS writer never gets a name).
"""

import math
from typing import Dict, Iterable, Mapping, Optional, Tuple

from exo_graph.runtime import full_node_name

#: How the ROS graph names an endpoint whose node is not known (yet).
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'


class OwnershipCheck:
    """
    Track the publishers of the command topics between two checks.

    Parameters
    ----------
    owners : Mapping[str, str]
        Joint -> the full name of the node that owns its command topic.
    identify_timeout : float
        Seconds a publisher may stay of no known node after the start (or after it appeared,
        if later) before it counts as an intruder. Positive and finite.

    """

    def __init__(self, *, owners: Mapping[str, str], identify_timeout: float) -> None:
        if not (isinstance(identify_timeout, (int, float)) and math.isfinite(identify_timeout)
                and identify_timeout > 0):
            raise ValueError(f'identify_timeout must be a positive finite number of seconds, '
                             f'not {identify_timeout!r}')
        self.owners = dict(owners)
        self.identify_timeout = float(identify_timeout)
        self._unknown_since: Dict[str, float] = {}
        #: joint -> how many publishers on its topic have no node name yet
        self.unidentified: Dict[str, int] = {}
        self._started_at: Optional[float] = None

    def start(self, now: float) -> None:
        """Mark the start of the run at monotonic time ``now``."""
        self._started_at = now

    def update(self, publishers: Mapping[str, Iterable[Tuple[str, str]]],
               now: float) -> Dict[str, Tuple[str, ...]]:
        """
        Return joint -> its topic's intruders, from each topic's publishers at ``now``.

        Parameters
        ----------
        publishers : Mapping[str, Iterable[tuple of (str, str)]]
            Joint -> ``(node_namespace, node_name)`` of every publisher on its command topic.
        now : float
            Monotonic seconds.

        Returns
        -------
        dict
            Only the joints with an intruder: the sorted full names of the other nodes, then
            ``'<owner> (a second node of that name)'`` and
            ``'<n> publisher(s) of no known ROS node'`` where they apply.

        """
        found: Dict[str, Tuple[str, ...]] = {}
        for joint, owner in self.owners.items():
            infos = list(publishers.get(joint, ()))
            unknown = sum(1 for _, name in infos if name == UNKNOWN_NODE)
            names = [full_node_name(ns, name) for ns, name in infos if name != UNKNOWN_NODE]
            others = tuple(sorted(n for n in names if n != owner))
            if names.count(owner) > 1:
                others += (f'{owner} (a second node of that name)',)
            if unknown:
                since = self._unknown_since.setdefault(joint, now)
                self.unidentified[joint] = unknown
                if self._started_at is not None and \
                        now - max(since, self._started_at) > self.identify_timeout:
                    others += (f'{unknown} publisher(s) of no known ROS node',)
            else:
                self._unknown_since.pop(joint, None)
                self.unidentified.pop(joint, None)
            if others:
                found[joint] = others
        return found

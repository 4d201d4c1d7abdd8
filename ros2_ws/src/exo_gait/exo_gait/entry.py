"""
Console-script entry point of ``gait_node``: Ctrl-C is handled from the first line.

The module imports nothing heavy; :func:`exo_graph.runtime.run_entry` imports
:mod:`exo_gait.gait_node` with SIGINT/SIGTERM already handled (no ``KeyboardInterrupt`` traceback
when the launch stops a graph that is still starting).
"""

from exo_graph.runtime import run_entry


def gait_node(args=None) -> int:
    """Run ``exo_gait.gait_node.main``."""
    return run_entry('exo_gait.gait_node:main', args)

"""
Console-script entry point of ``sim_node``: Ctrl-C is handled from the first line.

The module imports nothing heavy; :func:`exo_graph.runtime.run_entry` imports
:mod:`exo_sim.sim_node` with SIGINT/SIGTERM already handled (no ``KeyboardInterrupt`` traceback
when the launch stops a graph that is still starting).
"""

from exo_graph.runtime import run_entry


def sim_node(args=None) -> int:
    """Run ``exo_sim.sim_node.main``."""
    return run_entry('exo_sim.sim_node:main', args)

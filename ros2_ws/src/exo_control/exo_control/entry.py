"""
Console-script entry point of ``mfanftsmc_node``: Ctrl-C is handled from the first line.

The module imports nothing heavy; :func:`exo_graph.runtime.run_entry` imports
:mod:`exo_control.controller_node` with SIGINT/SIGTERM already handled (no ``KeyboardInterrupt``
traceback when the launch stops a graph that is still starting).
"""

from exo_graph.runtime import run_entry


def mfanftsmc_node(args=None) -> int:
    """Run ``exo_control.controller_node.main``."""
    return run_entry('exo_control.controller_node:main', args)

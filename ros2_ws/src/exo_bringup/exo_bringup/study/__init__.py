"""
The comparison study (``study``): what to run, running it on Ray, and the results page.

:mod:`.plan` (the runs), :mod:`.run` (the graph runs as Ray tasks, the report),
:mod:`.render` (Markdown and figures) and :mod:`.cli` (the command, :func:`main`).
"""

from exo_bringup.study.cli import main
from exo_bringup.study.plan import plan_runs, RunSpec, StudyError
from exo_bringup.study.render import render_results

__all__ = ['main', 'RunSpec', 'plan_runs', 'render_results', 'StudyError']

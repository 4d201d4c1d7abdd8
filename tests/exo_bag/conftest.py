"""Fixtures of the exo_bag tests: the project's ``ros2`` command and started processes."""

from ros2cli import ros2, start_process  # noqa: F401  (tests/support)

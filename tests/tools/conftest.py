"""Fixtures for the tests of the project's ``ros2`` command (tools/ros2_lite)."""

import os
import pathlib

import pytest

from procs import Process  # noqa: F401  (tests/support: the shared process harness)
from ros2cli import (DATA, DEADLINE_S, ROS2, Ros2Cli, assert_one_line_error,  # noqa: F401
                     python_script, ros2, run_ros2, start_process)


@pytest.fixture
def log_dir(tmp_path, monkeypatch):
    """Launch logs go to a temporary folder."""
    path = tmp_path / 'ros_log'
    monkeypatch.setenv('ROS_LOG_DIR', str(path))
    return path


class FakePrefix:
    """An ament install prefix in a temporary folder, added in front of AMENT_PREFIX_PATH."""

    def __init__(self, root: pathlib.Path):
        self.root = root

    def add_package(self, name: str) -> pathlib.Path:
        index = self.root / 'share' / 'ament_index' / 'resource_index' / 'packages'
        index.mkdir(parents=True, exist_ok=True)
        (index / name).write_text('')
        (self.root / 'share' / name).mkdir(parents=True, exist_ok=True)
        return self.root / 'share' / name

    def add_executable(self, package: str, name: str, text: str, executable=True):
        path = self.root / 'lib' / package / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        path.chmod(0o755 if executable else 0o644)
        return path

    def add_share_file(self, package: str, relative: str, text: str) -> pathlib.Path:
        path = self.root / 'share' / package / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path


@pytest.fixture
def fake_prefix(tmp_path, monkeypatch):
    """A :class:`FakePrefix` whose packages ``ros2 run``/``ros2 launch`` can find."""
    root = tmp_path / 'install'
    root.mkdir()
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       os.pathsep.join(filter(None, [str(root),
                                                     os.environ.get('AMENT_PREFIX_PATH')])))
    return FakePrefix(root)

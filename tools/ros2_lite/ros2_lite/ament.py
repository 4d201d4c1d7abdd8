"""
Package look-up through the ament resource index (``AMENT_PREFIX_PATH``).

A package exists when a prefix of ``AMENT_PREFIX_PATH`` holds
``share/ament_index/resource_index/packages/<name>``; its executables are the executable
files under ``<prefix>/lib/<name>`` (as ``ros2 run`` and launch_ros' ``ExecutableInPackage``
find them).
"""

import os

from ament_index_python.packages import get_package_prefix as _get_package_prefix
from ament_index_python.packages import PackageNotFoundError


class PackageNotFound(LookupError):
    """No package of that name is registered in the ament index."""

    def __init__(self, package_name):
        super().__init__(f"Package '{package_name}' not found")
        self.package_name = package_name


class MultipleExecutables(LookupError):
    """More than one executable of that name in the package's ``lib`` folder."""

    def __init__(self, package_name, executable_name, paths):
        super().__init__(
            f"Multiple executables '{executable_name}' found in package '{package_name}': "
            + ', '.join(paths))
        self.paths = list(paths)


def get_package_prefix(package_name: str) -> str:
    """Install prefix of ``package_name``; raises :class:`PackageNotFound`."""
    try:
        return _get_package_prefix(package_name)
    except (PackageNotFoundError, ValueError):
        raise PackageNotFound(package_name) from None


def get_package_share_directory(package_name: str) -> str:
    """``<prefix>/share/<package_name>``; raises :class:`PackageNotFound`."""
    return os.path.join(get_package_prefix(package_name), 'share', package_name)


def get_executable_paths(package_name: str) -> list:
    """Sorted paths of the executable files under ``<prefix>/lib/<package_name>``."""
    base = os.path.join(get_package_prefix(package_name), 'lib', package_name)
    paths = []
    for root, dirs, files in os.walk(base):
        dirs[:] = sorted(d for d in dirs if not d.startswith('.'))
        for name in files:
            path = os.path.join(root, name)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                paths.append(path)
    return sorted(paths)


def get_executable_path(package_name: str, executable_name: str):
    """
    Path of ``executable_name`` in ``package_name``, or None if the package has none.

    Raises
    ------
    PackageNotFound
        The package is not in the ament index.
    MultipleExecutables
        Several executables of that name exist (in sub-folders of ``lib/<pkg>``).

    """
    matches = [p for p in get_executable_paths(package_name)
               if os.path.basename(p) == executable_name]
    if len(matches) > 1:
        raise MultipleExecutables(package_name, executable_name, matches)
    return matches[0] if matches else None

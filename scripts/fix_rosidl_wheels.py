#!/usr/bin/env python3
"""
Repair the installed CMake files of the ROS 2 Jazzy message wheels from PyPI (idempotent).

Packaging defect of those wheels: each message package's
``share/<pkg>/cmake/export_<pkg>__rosidl_generator_pyExport.cmake`` (std_msgs, builtin_interfaces,
... about 20 files) hard-codes the include paths of the machine the wheels were built on,
``/opt/python/cp311-cp311/include/python3.11`` and
``/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include``, in the
``INTERFACE_INCLUDE_DIRECTORIES`` of its imported ``<pkg>::<pkg>__rosidl_generator_py`` target.
Any ament_cmake package that generates messages depending on them (ours: exo_msgs) then fails
to configure with "Imported target ... includes non-existent path". This rewrites those two
paths to this interpreter's own: ``sysconfig.get_paths()['include']`` and
``numpy.get_include()``.

Run it with the venv's Python after every ``pip install`` (a reinstalled wheel brings the
defect back) and before ``colcon build``:
    .venv/bin/python scripts/fix_rosidl_wheels.py [--prefix PREFIX]
PREFIX (default: this interpreter's ``sys.prefix``, i.e. the venv) is where the wheels put
``share/``. Exit 0 when done or nothing to change (one log line on stderr: how many files it
rewrote), 1 with a one-line error on failure.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import shutil
import sys
import sysconfig

#: The build machine's CPython include directory (manylinux image layout: /opt/python/cpXY-cpXY).
_PY_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?')
#: The build machine's numpy include directory (numpy 2: _core, numpy 1: core).
_NP_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include')


def _fail(message: str) -> int:
    print(f'fix_rosidl_wheels: error: {message}', file=sys.stderr)
    return 1


def fix(prefix: Path, py_include: str, np_include: str) -> tuple[int, int]:
    """Rewrite the hard-coded paths in ``prefix/share/*/cmake/*.cmake``: (rewritten, scanned)."""
    rewritten = scanned = 0
    for path in sorted(prefix.glob('share/*/cmake/*.cmake')):
        scanned += 1
        text = path.read_text(encoding='utf-8')
        if '/opt/python/' not in text:
            continue
        # numpy first: its path begins with the same /opt/python/cpXY-cpXY prefix
        new = _NP_INCLUDE.sub(np_include.replace('\\', '/'), text)
        new = _PY_INCLUDE.sub(py_include.replace('\\', '/'), new)
        if new == text:
            continue
        tmp = path.with_name(path.name + '.fix-tmp')
        tmp.write_text(new, encoding='utf-8')
        shutil.copymode(path, tmp)
        os.replace(tmp, path)  # atomic: a concurrent CMake run reads the old or the new file
        rewritten += 1
    return rewritten, scanned


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                        help="where the ROS wheels installed share/ (default: this Python's "
                             'sys.prefix)')
    args = parser.parse_args(argv)
    prefix = args.prefix.resolve()
    if not (prefix / 'share').is_dir():
        return _fail(f'{prefix}/share does not exist: not a prefix with ROS wheels installed')
    py_include = sysconfig.get_paths()['include']
    if not Path(py_include, 'Python.h').is_file():
        return _fail(f'{py_include}/Python.h is missing: install the Python development headers '
                     '(Debian: python3-dev)')
    try:
        import numpy
    except ImportError as exc:
        return _fail(f'numpy is not importable by {sys.executable}: {exc}')
    np_include = numpy.get_include()
    if not Path(np_include).is_dir():
        return _fail(f'numpy include directory {np_include} does not exist')
    try:
        rewritten, scanned = fix(prefix, py_include, np_include)
    except OSError as exc:
        return _fail(str(exc))
    print(f'fix_rosidl_wheels: rewrote {rewritten} of {scanned} CMake files under '
          f'{prefix}/share (Python include {py_include}, numpy include {np_include})',
          file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

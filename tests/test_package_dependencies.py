"""Each package's package.xml declares what its Python code imports (and nothing it does not).

The imports are read with ``ast`` from every module of the package (top-level and inside
functions), mapped to rosdep keys, and compared with the package's ``<depend>``,
``<exec_depend>`` and ``<build_export_depend>`` entries.

An interfaces-only ament_cmake package (exo_msgs) has no Python modules: what it needs is the
packages its ``msg/*.msg`` field types name (``std_msgs/Header`` -> std_msgs), plus the rosidl
runtime it exports (:data:`INTERFACE_RUNTIME`).
"""

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / 'ros2_ws' / 'src'
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').is_file())

#: Python module (top level) -> rosdep key, for the third-party modules the packages use.
ROSDEP = {
    'foxglove': 'python3-foxglove-sdk',
    'numpy': 'python3-numpy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'pybullet': 'python3-pybullet',
    'mcap': 'python3-mcap',
    'mcap_ros2': 'python3-mcap-ros2-support',
    'zstandard': 'python3-zstandard',
    'lz4': 'python3-lz4',
    'optuna': 'python3-optuna',
    'ray': 'python3-ray',
    'setuptools': 'python3-setuptools',
}
#: ROS packages imported by their own name.
ROS = {'rclpy', 'ament_index_python', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs',
       'rosidl_parser', 'rosidl_runtime_py',
       'sensor_msgs', 'std_msgs', 'trajectory_msgs', 'diagnostic_msgs'}
#: Declared dependencies that no module imports, with the reason they are needed.
NOT_IMPORTED_OK = {
    # the launch file starts the nodes of these packages
    ('exo_bringup', 'exo_sim'): 'launch/exo.launch.yaml runs sim_node',
    ('exo_bringup', 'exo_gait'): 'launch/exo.launch.yaml runs gait_node',
    ('exo_bringup', 'exo_control'): 'launch/exo.launch.yaml runs mfanftsmc_node',
    ('exo_bringup', 'exo_bag'): 'launch/exo.launch.yaml runs the recorder',
}
DEPEND_TAGS = ('depend', 'exec_depend', 'build_export_depend')
#: What a rosidl interface package declares to run without naming it in a field type.
INTERFACE_RUNTIME = {'rosidl_default_runtime'}


def build_type(package: str) -> str:
    root = ET.parse(SRC / package / 'package.xml').getroot()
    node = root.find('export/build_type')
    return node.text.strip() if node is not None and node.text else 'ament_python'


def interface_packages(package: str) -> dict:
    """Package -> first ``.msg``/``.srv``/``.action`` file whose field types name it."""
    out = {}
    for path in sorted(p for ext in ('msg', 'srv', 'action')
                       for p in (SRC / package).glob(f'{ext}/*.{ext}')):
        for line in path.read_text(encoding='utf-8').splitlines():
            line = line.split('#', 1)[0].strip()
            if not line or line == '---':
                continue
            field_type = line.split()[0]
            if '/' in field_type:
                out.setdefault(field_type.split('/')[0], path.relative_to(SRC))
    return out


def declared(package: str) -> set:
    root = ET.parse(SRC / package / 'package.xml').getroot()
    return {e.text.strip() for tag in DEPEND_TAGS for e in root.iter(tag)}


def imported_modules(package: str) -> dict:
    """Top-level module -> first file importing it, over the package's Python modules."""
    out = {}
    for path in sorted((SRC / package / package).rglob('*.py')):
        tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                out.setdefault(name.split('.')[0], path.relative_to(SRC))
    return out


def required(package: str) -> dict:
    """rosdep key -> a file that needs it."""
    if build_type(package) == 'ament_cmake':
        need = {key: str(where) for key, where in interface_packages(package).items()}
        need.update({key: 'package.xml (interface package runtime)' for key in INTERFACE_RUNTIME})
        return need
    need = {}
    for module, where in imported_modules(package).items():
        if module == package or module in sys.stdlib_module_names or module == '__future__':
            continue
        if module.startswith('exo_') or module in ROS:
            need.setdefault(module, where)
        elif module in ROSDEP:
            need.setdefault(ROSDEP[module], where)
        else:
            need.setdefault(f'<unmapped python module {module}>', where)
    return need


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared(package):
    missing = {key: str(where) for key, where in required(package).items()
               if key not in declared(package)}
    assert not missing, f'{package}/package.xml lacks: {missing}'


@pytest.mark.parametrize('package', PACKAGES)
def test_every_declared_dependency_is_used(package):
    need = required(package)
    unused = sorted(d for d in declared(package)
                    if d not in need and (package, d) not in NOT_IMPORTED_OK)
    assert not unused, f'{package}/package.xml declares what no module imports: {unused}'


def test_the_package_list():
    assert PACKAGES == ['exo_bag', 'exo_bringup', 'exo_control', 'exo_description', 'exo_gait',
                        'exo_graph', 'exo_msgs', 'exo_sim']


def test_exo_msgs_is_an_interface_package():
    assert build_type('exo_msgs') == 'ament_cmake'
    assert not (SRC / 'exo_msgs' / 'exo_msgs').exists()  # no Python modules of its own
    assert interface_packages('exo_msgs').keys() == {'std_msgs', 'builtin_interfaces'}

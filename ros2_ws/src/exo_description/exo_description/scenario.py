"""
Named scenarios: a gait, a plant (drives) and a gain set, chosen together by one name.

Plain Python (no ROS imports; the installed files are found through the ament index). A
scenario is a YAML file ``config/scenarios/<name>.yaml`` of this package::

    version: 1
    name: rehab
    description: one line shown in reports
    gait: {package: exo_gait, file: config/gait_rehab.yaml}
    actuators: {package: exo_sim, file: config/actuators_rehab.yaml}
    gains: tuned        # or: table3
    device: {package: exo_sim, file: config/device_rehab.yaml}    # optional
    wearer: {package: exo_sim, file: config/wearer_spastic.yaml}  # optional

``device`` (optional) is the emulated device between the laws and the leg (encoder, drive
velocity, bus delay, current loop, stick-slip friction; :mod:`exo_sim.device`); ``wearer``
(optional) the wearer's passive joint moments and stretch reflex (:mod:`exo_sim.wearer`).
Without them the drives are ideal and the wearer is rigid mass.

``gains: table3`` means the paper's Table 3 (``exo_control/config/controllers.yaml``) for
every law; ``gains: tuned`` means each law's tuned gains,
``exo_control/config/tuned/<name>/<law>.yaml`` (written by ``ros2 run exo_control tune``).
Every entry point that runs the exoskeleton (the launch's ``scenario:=``, ``--scenario`` of
``experiment``, ``main_job``, ``study``, ``tune`` and ``replay``) resolves its files here;
an explicit gait, actuator or gains file still overrides that one piece.

Errors are :class:`ScenarioError` (a ``ValueError``) with a one-line message.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Optional, Tuple

from exo_description.model import config_path, read_yaml_mapping

__all__ = ['DEFAULT_SCENARIO', 'GAIN_SETS', 'Scenario', 'ScenarioError', 'scenario_names',
           'load_scenario', 'package_file', 'table3_gains_path', 'tuned_gains_path']

#: The scenario every entry point uses unless told otherwise.
DEFAULT_SCENARIO = 'rehab'
#: What a scenario's ``gains`` entry may say.
GAIN_SETS = ('table3', 'tuned')
_KEYS = ('version', 'name', 'description', 'gait', 'actuators', 'gains')
_OPTIONAL_KEYS = ('device', 'wearer')
_VERSION = 1


class ScenarioError(ValueError):
    """An unknown scenario or a bad scenario file (one-line message)."""


def _scenario_dir() -> Path:
    return config_path('scenarios')


def scenario_names() -> Tuple[str, ...]:
    """Names of the installed scenarios, sorted."""
    folder = _scenario_dir()
    if not folder.is_dir():
        return ()
    return tuple(sorted(p.stem for p in folder.glob('*.yaml')))


def package_file(package: str, relative: str) -> Path:
    """
    ``<share of package>/<relative>`` (the source tree's copy when not installed).

    Raises
    ------
    ScenarioError
        If the package is not installed.

    """
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
    except ImportError:  # pragma: no cover - the ROS wheels bring it
        get_package_share_directory = None
    if get_package_share_directory is not None:
        try:
            return Path(get_package_share_directory(package)) / relative
        except PackageNotFoundError:
            pass
    source = Path(__file__).resolve().parents[2] / package / relative
    if source.exists():
        return source
    raise ScenarioError(f'package {package} is not installed (build the workspace and source '
                        f'env.sh)')


def table3_gains_path() -> Path:
    """Return the paper's Table 3 gains file, ``exo_control/config/controllers.yaml``."""
    return package_file('exo_control', 'config/controllers.yaml')


def tuned_gains_path(scenario: str, law: str) -> Path:
    """Where the tuned gains of ``law`` for ``scenario`` live (the file may not exist)."""
    return package_file('exo_control', f'config/tuned/{scenario}/{law}.yaml')


@dataclass(frozen=True)
class Scenario:
    """
    A resolved scenario.

    Attributes
    ----------
    name : str
        Its name (the file's stem).
    description : str
        One line for reports.
    gait_path, actuators_path : pathlib.Path
        The gait YAML (exo_gait's format) and the actuator/plant YAML (exo_sim's format).
    gain_set : str
        ``table3`` or ``tuned``.
    path : pathlib.Path
        The scenario file.
    device_path, wearer_path : pathlib.Path or None
        The device YAML and the wearer YAML (exo_sim's formats), when the scenario has them.

    """

    name: str
    description: str
    gait_path: Path
    actuators_path: Path
    gain_set: str
    path: Path
    device_path: Optional[Path] = None
    wearer_path: Optional[Path] = None

    def gains_path(self, law: str) -> Path:
        """
        Return the gains file of ``law`` in this scenario.

        Raises
        ------
        ScenarioError
            If the scenario uses tuned gains and ``law`` has none.

        """
        if self.gain_set == 'table3':
            return table3_gains_path()
        path = tuned_gains_path(self.name, law)
        if not path.is_file():
            raise ScenarioError(
                f'scenario {self.name}: no tuned gains for law {law!r} ({path} is missing): '
                f'run `ros2 run exo_control tune --controller {law} --scenario {self.name}` '
                f'or pass a gains file')
        return path


def _file_entry(path: Path, key: str, value) -> Path:
    if not (isinstance(value, dict) and set(value) == {'package', 'file'}
            and all(isinstance(v, str) and v for v in value.values())):
        raise ScenarioError(f'scenario file {path}: {key} must be {{package: NAME, file: '
                            f'RELATIVE/PATH}}, got {value!r}')
    resolved = package_file(value['package'], value['file'])
    if not resolved.is_file():
        raise ScenarioError(f'scenario file {path}: {key}: {resolved} does not exist')
    return resolved


def load_scenario(name: Optional[str] = None) -> Scenario:
    """
    Load an installed scenario by name (default :data:`DEFAULT_SCENARIO`).

    Parameters
    ----------
    name : str, optional
        A name from :func:`scenario_names`, or a path to a scenario YAML file.

    Raises
    ------
    ScenarioError
        For an unknown name, an unreadable or malformed file, or a referenced file that
        does not exist.

    """
    name = DEFAULT_SCENARIO if name is None or name == '' else name
    if not isinstance(name, str):
        raise ScenarioError(f'scenario must be a name, got {name!r}')
    if name.endswith(('.yaml', '.yml')) or os.sep in name:
        path = Path(name)
    else:
        path = _scenario_dir() / f'{name}.yaml'
        if not path.is_file():
            known = ', '.join(scenario_names()) or 'none installed'
            raise ScenarioError(f'unknown scenario {name!r} (known: {known})')
    try:
        doc = read_yaml_mapping(path)
    except ValueError as exc:
        raise ScenarioError(f'scenario file: {exc}') from None
    unknown = [k for k in doc if k not in _KEYS + _OPTIONAL_KEYS]
    if unknown:
        raise ScenarioError(f'scenario file {path}: unknown key {unknown[0]!r} (known: '
                            f'{", ".join(_KEYS + _OPTIONAL_KEYS)})')
    missing = [k for k in _KEYS if k not in doc]
    if missing:
        raise ScenarioError(f'scenario file {path}: missing key {missing[0]!r}')
    if doc['version'] != _VERSION:
        raise ScenarioError(f'scenario file {path}: version must be {_VERSION}, '
                            f'got {doc["version"]!r}')
    if doc['name'] != path.stem:
        raise ScenarioError(f'scenario file {path}: name {doc["name"]!r} must equal the file '
                            f'name {path.stem!r}')
    if doc['gains'] not in GAIN_SETS:
        raise ScenarioError(f'scenario file {path}: gains must be one of '
                            f'{", ".join(GAIN_SETS)}, got {doc["gains"]!r}')
    if not isinstance(doc['description'], str):
        raise ScenarioError(f'scenario file {path}: description must be a string')
    return Scenario(name=doc['name'], description=' '.join(doc['description'].split()),
                    gait_path=_file_entry(path, 'gait', doc['gait']),
                    actuators_path=_file_entry(path, 'actuators', doc['actuators']),
                    gain_set=doc['gains'], path=path,
                    device_path=(_file_entry(path, 'device', doc['device'])
                                 if 'device' in doc else None),
                    wearer_path=(_file_entry(path, 'wearer', doc['wearer'])
                                 if 'wearer' in doc else None))

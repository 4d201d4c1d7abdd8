"""
Load per-joint controller parameters (``config/controllers.yaml``) and build gains.

The file (see its header) has three layers merged for each of the 10 actuated joints,
later layers winning: ``defaults`` -> ``columns[<joint type>]`` -> ``joints[<name>]``.
Plain keys are parameters shared by every law that uses them; a mapping named after a
registered controller (e.g. ``tde2:``) holds that law's own values and is merged key by
key. :func:`load_gains` returns the resolved table ``{joint: {key: value, ...,
'tde2': {...}}}``; :func:`gains_for` turns one joint's entry into the frozen gains
dataclass a controller of :mod:`exo_control.laws` takes.

All errors are :class:`GainsError` (a ``ValueError``) with a one-line message naming the
file, the entry and what is wrong.
"""

from __future__ import annotations

from dataclasses import fields, MISSING
from numbers import Real
import os
from typing import Mapping

import yaml

from exo_control import laws
# The joint names are the model's: Table 3's columns 1..5 are the per-leg actuated joints
# (D-H joints 1..5, ACTUATED_LEG_JOINTS, "joint types" in the file), the file's joints the 10
# actuated joints in canonical order.
from exo_description.model import ACTUATED_JOINTS, ACTUATED_LEG_JOINTS

__all__ = ['GainsError', 'default_gains_path', 'parameter_keys', 'load_gains', 'gains_for']

_TOP_KEYS = ('version', 'defaults', 'columns', 'joints')
_VERSION = 1


class GainsError(ValueError):
    """A controller-parameter file or request is invalid (one-line message)."""


def default_gains_path() -> str:
    """
    Path of the installed ``share/exo_control/config/controllers.yaml``.

    Raises
    ------
    GainsError
        If the exo_control package is not installed (workspace not built or not sourced).

    """
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        share = get_package_share_directory('exo_control')
    except PackageNotFoundError:
        raise GainsError('package exo_control is not installed: build the workspace and '
                         'source env.sh, or pass the gains file path') from None
    return os.path.join(share, 'config', 'controllers.yaml')


def parameter_keys(controller_name: str) -> tuple[str, ...]:
    """
    Return the YAML keys a controller takes.

    The law's declaration (:meth:`exo_control.laws.JointController.gain_keys`, its gains dataclass
    fields, ``lam`` as ``lambda``).

    Parameters
    ----------
    controller_name : str
        A registered controller name.

    Returns
    -------
    tuple of str

    Raises
    ------
    GainsError
        For an unknown controller name (the message lists the known ones).

    """
    return _controller_class(controller_name).gain_keys()


def _yaml_key(f) -> str:
    return f.metadata.get('yaml', f.name)


def _controller_class(name: str) -> type:
    try:
        return laws.CONTROLLERS[name]
    except (KeyError, TypeError):
        raise GainsError(f'unknown controller {name!r} (known: '
                         f'{", ".join(laws.controller_names())})') from None


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _check_layer(where: str, layer, shared_keys: set[str],
                 section_keys: Mapping[str, set[str]]) -> dict:
    """Validate one parameter mapping (shared keys + controller sections); return a copy."""
    if layer is None:
        return {}
    if not isinstance(layer, dict):
        raise GainsError(f'{where}: must be a mapping of parameters, got {layer!r}')
    out = {}
    for key, value in layer.items():
        if key in section_keys:
            if value is None:
                value = {}
            if not isinstance(value, dict):
                raise GainsError(f'{where}.{key}: must be a mapping of {key} parameters, '
                                 f'got {value!r}')
            sub = {}
            for skey, svalue in value.items():
                if skey not in section_keys[key]:
                    raise GainsError(f'{where}.{key}: unknown parameter {skey!r} for {key} '
                                     f'(known: {", ".join(sorted(section_keys[key]))})')
                if not _is_number(svalue):
                    raise GainsError(f'{where}.{key}.{skey}: must be a number, got {svalue!r}')
                sub[skey] = float(svalue)
            out[key] = sub
        elif key in shared_keys:
            if not _is_number(value):
                raise GainsError(f'{where}.{key}: must be a number, got {value!r}')
            out[key] = float(value)
        else:
            raise GainsError(f'{where}: unknown parameter {key!r} (known: '
                             f'{", ".join(sorted(shared_keys))}; sections: '
                             f'{", ".join(sorted(section_keys))})')
    return out


def _merge(base: dict, layer: dict) -> dict:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in layer.items():
        if isinstance(value, dict):
            out.setdefault(key, {}).update(value)
        else:
            out[key] = value
    return out


def load_gains(path: str | os.PathLike | None = None) -> dict[str, dict]:
    """
    Read a controller-parameter file and resolve it per actuated joint.

    Parameters
    ----------
    path : str or os.PathLike, optional
        The YAML file; default: the installed ``share/exo_control/config/controllers.yaml``.

    Returns
    -------
    dict
        ``{joint_name: {key: float, ..., controller_name: {key: float, ...}}}`` for the 10
        actuated joints in canonical order (fresh dicts, safe to modify).

    Raises
    ------
    GainsError
        If the file is missing or unreadable, is not valid YAML, has an unknown
        top-level key, column, joint, controller section or parameter, lacks a column or
        one of the 10 joints, or holds a non-numeric value.

    """
    path = default_gains_path() if path is None else os.fspath(path)
    try:
        with open(path, encoding='utf-8') as stream:
            doc = yaml.safe_load(stream)
    except OSError as exc:
        raise GainsError(f'gains file {path}: cannot read ({exc.strerror or exc})') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        at = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None)
        why = f' ({" ".join(str(problem).split())})' if problem else ''
        raise GainsError(f'gains file {path}: invalid YAML{at}{why}') from None
    if not isinstance(doc, dict):
        raise GainsError(f'gains file {path}: must be a mapping with keys '
                         f'{", ".join(_TOP_KEYS)}')
    for key in doc:
        if key not in _TOP_KEYS:
            raise GainsError(f'gains file {path}: unknown top-level key {key!r} (known: '
                             f'{", ".join(_TOP_KEYS)})')
    if doc.get('version', _VERSION) != _VERSION:
        raise GainsError(f'gains file {path}: version must be {_VERSION}, '
                         f'got {doc["version"]!r}')

    section_keys = {name: set(parameter_keys(name)) for name in laws.controller_names()}
    shared_keys = set().union(*section_keys.values())

    defaults = _check_layer(f'{path}: defaults', doc.get('defaults'), shared_keys, section_keys)
    columns = doc.get('columns')
    joints = doc.get('joints')
    for name, value in (('columns', columns), ('joints', joints)):
        if not isinstance(value, dict):
            raise GainsError(f'gains file {path}: {name} must be a mapping, got {value!r}')
    for jt in columns:
        if jt not in ACTUATED_LEG_JOINTS:
            raise GainsError(f'{path}: columns: unknown joint type {jt!r} (known: '
                             f'{", ".join(ACTUATED_LEG_JOINTS)})')
    for jt in ACTUATED_LEG_JOINTS:
        if jt not in columns:
            raise GainsError(f'{path}: columns: missing joint type {jt!r}')
    for joint in joints:
        if joint not in ACTUATED_JOINTS:
            raise GainsError(f'{path}: joints: unknown joint {joint!r} (known: '
                             f'{", ".join(ACTUATED_JOINTS)})')
    table = {}
    for joint in ACTUATED_JOINTS:
        if joint not in joints:
            raise GainsError(f'{path}: joints: missing joint {joint!r}')
        jt = joint.split('_', 1)[1]
        column = _check_layer(f'{path}: columns.{jt}', columns[jt], shared_keys, section_keys)
        override = _check_layer(f'{path}: joints.{joint}', joints[joint], shared_keys,
                                section_keys)
        table[joint] = _merge(_merge(defaults, column), override)
    return table


def gains_for(controller_name: str, joint: str, table: Mapping[str, Mapping],
              overrides: Mapping[str, float] | None = None):
    """
    Build the gains dataclass of ``controller_name`` for ``joint``.

    The parameters are the joint's shared keys, then its ``controller_name`` section,
    then ``overrides`` (keys as in the YAML, e.g. ``'Kp'``, ``'lambda'``, ``'m_bar'``);
    keys the law does not take are ignored, except in ``overrides`` where they are an
    error.

    Parameters
    ----------
    controller_name : str
        A registered controller name (``mfc``, ``nftsmc``, ``mfanftsmc``, ``tde2``, ...).
    joint : str
        An actuated joint name present in ``table``.
    table : mapping
        As returned by :func:`load_gains`.
    overrides : mapping, optional
        Parameter values replacing the table's for this call.

    Returns
    -------
    dataclass
        An instance of ``CONTROLLERS[controller_name].gains_type`` (frozen).

    Raises
    ------
    GainsError
        For an unknown controller or joint, an unknown override key, a missing or
        non-numeric parameter, or a value the law rejects (message names the parameter).

    """
    cls = _controller_class(controller_name)
    gains_type = cls.gains_type
    if joint not in table:
        raise GainsError(f'unknown joint {joint!r} (known: {", ".join(table)})')
    row = table[joint]
    params = {k: v for k, v in row.items() if not isinstance(v, Mapping)}
    section = row.get(controller_name)
    if isinstance(section, Mapping):
        params.update(section)
    keys = {_yaml_key(f): f for f in fields(gains_type)}
    if overrides:
        for key, value in overrides.items():
            if key not in keys:
                raise GainsError(f'{joint}: {controller_name}: unknown override {key!r} '
                                 f'(known: {", ".join(keys)})')
        params.update(overrides)
    kwargs = {}
    for key, f in keys.items():
        if key in params:
            value = params[key]
            if not _is_number(value):
                raise GainsError(f'{joint}: {controller_name}: parameter {key!r} must be a '
                                 f'number, got {value!r}')
            kwargs[f.name] = float(value)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise GainsError(f'{joint}: {controller_name}: missing parameter {key!r}')
    try:
        return gains_type(**kwargs)
    except ValueError as exc:
        raise GainsError(f'{joint}: {controller_name}: {exc}') from None

"""
Read the configuration a loader is given: the default file, another file or a mapping.

The YAML loaders of exo_sim (drives, device, wearer) take ``None`` (their default file), a path
or an already-parsed mapping; :func:`read_mapping` turns each into ``(label, mapping)`` with the
same one-line errors (:func:`exo_description.model.read_yaml_mapping`'s), named by the loader's
parameter.
"""

from pathlib import Path
from typing import Any, Mapping, Sequence, Tuple, Union

from exo_description.model import read_yaml_mapping

__all__ = ['config_file', 'joint_section', 'mapping_fields', 'read_mapping']

PathLike = Union[str, Path]


def config_file(name: str) -> Path:
    """
    Return the path of exo_sim's configuration file ``name``.

    ``<share>/exo_sim/config/<name>`` located with the ament index; when the ament index does
    not know ``exo_sim`` (a bare source checkout), the source tree's ``config/<name>`` next to
    this package.
    """
    source = Path(__file__).resolve().parent.parent / 'config' / name
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
    except ImportError:
        return source
    try:
        return Path(get_package_share_directory('exo_sim')) / 'config' / name
    except PackageNotFoundError:
        return source


def read_mapping(source: Union[None, PathLike, Mapping], *, parameter: str,
                 default: Path) -> Tuple[str, Mapping[str, Any]]:
    """
    Return ``(label, data)`` of a configuration source.

    Parameters
    ----------
    source : None, str, pathlib.Path or Mapping
        ``None`` reads ``default``; a path reads that file; a mapping is used as it is.
    parameter : str
        The name the errors start with (``device_config`` ...).
    default : pathlib.Path
        The default file.

    Returns
    -------
    tuple of (str, Mapping)
        The file's path (``<dict>`` for a mapping) and its top-level mapping.

    Raises
    ------
    ValueError
        One line: ``<parameter>: <path>: cannot read: <reason>``, ``... not valid YAML: <what,
        where>``, ``... expected a mapping at the top level``, or a source of another type.

    """
    if source is None or isinstance(source, (str, Path)):
        path = Path(source) if source is not None else Path(default)
        label = str(path)
        try:
            data = read_yaml_mapping(path)
        except ValueError as exc:
            raise ValueError(f'{parameter}: {exc}') from None
    elif isinstance(source, Mapping):
        label, data = '<dict>', source
    else:
        raise ValueError(f'{parameter}: expected None, a path or a mapping, got '
                         f'{type(source).__name__}')
    if not isinstance(data, Mapping):
        raise ValueError(f'{parameter}: {label}: expected a mapping at the top level')
    return label, data


def mapping_fields(entry, required: Sequence[str], optional: Sequence[str] = (), *,
                   where: str, list_known: bool = False) -> dict:
    """
    Return the fields of one configuration entry, checked by name.

    Parameters
    ----------
    entry : object
        Must be a mapping of ``required`` and, if present, ``optional`` fields, and no other.
    required, optional : sequence of str
        Field names.
    where : str
        The error prefix (file and path of the entry).
    list_known : bool
        Whether the unknown-field error lists the known fields too.

    Returns
    -------
    dict
        Field -> value (not converted), the present fields in the order of ``required`` then
        ``optional``.

    Raises
    ------
    ValueError
        One line: not a mapping; unknown field(s); missing field(s).

    """
    allowed = tuple(required) + tuple(optional)
    if not isinstance(entry, Mapping):
        raise ValueError(f'{where}: expected a mapping with {", ".join(allowed)}')
    unknown = sorted(set(map(str, entry)) - set(allowed))
    if unknown:
        known = f' (known: {", ".join(allowed)})' if list_known else ''
        raise ValueError(f'{where}: unknown field(s) {", ".join(unknown)}{known}')
    missing = [f for f in required if f not in entry]
    if missing:
        raise ValueError(f'{where}: missing field(s) {", ".join(missing)}')
    return {f: entry[f] for f in allowed if f in entry}


def joint_section(data: Mapping, key: str, names: Sequence[str], where: str,
                  what: str = 'joint name') -> Mapping:
    """
    Return ``data[key]``, checked to be a mapping keyed by exactly ``names``.

    Raises ``ValueError`` (one line, prefixed ``<where>: <key>:``): not a mapping keyed by
    ``what``, unknown joint(s), missing joint(s).
    """
    section = data.get(key)
    if not isinstance(section, Mapping):
        raise ValueError(f'{where}: {key}: expected a mapping keyed by {what}')
    unknown = sorted(set(map(str, section)) - set(names))
    if unknown:
        raise ValueError(f'{where}: {key}: unknown joint(s) {", ".join(unknown)}')
    missing = [n for n in names if n not in section]
    if missing:
        raise ValueError(f'{where}: {key}: missing joint(s) {", ".join(missing)}')
    return section

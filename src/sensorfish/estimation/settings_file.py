"""Filter settings from a TOML file: a ``[filter]`` table whose keys are :class:`FilterSettings` fields.

The spectral densities, correlation times and priors of the filter are what a user tunes to
their CFD and device (docs/reconstruction.md, "Settings"); the file makes every one of them
settable from the command line (``sensorfish reconstruct --settings FILTER.toml``) without a
flag each. Values are SI, as the field names say; a list is a tuple field's value; a field left
out keeps its default (``None`` fields: from the recording or the device profile).
"""

from __future__ import annotations

import dataclasses
import difflib
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import tomli_w

from ..errors import InputError
from ..io_utils import atomic_path
from .reconstruction import FilterSettings

# annotation (as written in FilterSettings) -> the TOML values it takes
_ACCEPTS = {
    "int": "an integer", "float": "a number", "bool": "true or false", "tuple": "a list",
    "float | None": "a number", "tuple | None": "a list",
}


def _converted(name: str, annotation: str, value, source: str):
    """The TOML ``value`` as the field's type, or InputError naming ``source`` and the key."""
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if annotation == "bool" and isinstance(value, bool):
        return value
    if annotation == "int" and isinstance(value, int) and not isinstance(value, bool):
        return value
    if annotation in ("float", "float | None") and is_number:
        return float(value)
    if annotation in ("tuple", "tuple | None") and isinstance(value, list):
        return tuple(value)
    raise InputError(f"{source}: [filter] {name} must be {_ACCEPTS.get(annotation, annotation)}, got {value!r}")


def filter_settings_from_mapping(table: dict, source: str, **overrides) -> FilterSettings:
    """:class:`FilterSettings` from ``table`` (key -> TOML value), then ``overrides`` (field -> value)."""
    annotations = {f.name: str(f.type) for f in dataclasses.fields(FilterSettings)}
    values = {}
    for name, value in table.items():
        if name not in annotations:
            close = difflib.get_close_matches(name, annotations, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"{source}: [filter] has no setting {name!r}{hint}; the settings are the fields of "
                             "FilterSettings, docs/reconstruction.md")
        values[name] = _converted(name, annotations[name], value, source)
    values.update(overrides)
    try:
        return FilterSettings(**values)
    except InputError as error:
        raise InputError(f"{source}: {error}") from None


def read_filter_settings(path, **overrides) -> FilterSettings:
    """:class:`FilterSettings` from the ``[filter]`` table of the TOML file ``path``, then ``overrides``."""
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: filter settings file not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not readable: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: not valid TOML: {error}") from None
    table = document.get("filter")
    if not isinstance(table, dict):
        raise InputError(f"{path}: expected a [filter] table of FilterSettings fields")
    others = sorted(set(document) - {"filter"})
    if others:
        raise InputError(f"{path}: unexpected table or key {', '.join(others)} (only [filter] is read)")
    return filter_settings_from_mapping(table, str(path), **overrides)


def write_filter_settings(settings: FilterSettings, path) -> None:
    """``settings`` as the ``[filter]`` table :func:`read_filter_settings` reads back equal (floats
    exactly; ``None`` fields left out, i.e. from the recording or the device profile again)."""
    table = {name: list(value) if isinstance(value, tuple) else value
             for name, value in dataclasses.asdict(settings).items() if value is not None}
    text = ("# sensorfish filter settings (FilterSettings fields, SI; docs/reconstruction.md, Settings)\n"
            + tomli_w.dumps({"filter": table}))
    with atomic_path(path) as partial:
        Path(partial).write_text(text)

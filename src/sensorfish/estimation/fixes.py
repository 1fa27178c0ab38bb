"""Position fixes from a CSV file: waypoints where the probe is known to have been.

A fix is a measurement of the filter (``run_filter``), compared at its own time. The file has a
header naming the columns ``time_s, x_m, y_m, z_m, sigma_m`` (recording clock, inertial
position with z down, 1-sigma per axis; any order, further columns ignored), one fix per row,
and ``#`` comment lines (docs/reconstruction.md, "Position fixes").
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..io_utils import read_csv_rows
from .reconstruction import PositionFix

FIX_COLUMNS = ("time_s", "x_m", "y_m", "z_m", "sigma_m")


def read_position_fixes(path) -> tuple[PositionFix, ...]:
    """The fixes of a CSV file; InputError naming the file, line and column at fault."""
    header, rows = read_csv_rows(path, FIX_COLUMNS, "position fix file")
    index = {name: header.index(name) for name in FIX_COLUMNS}
    fixes = []
    for line, row in rows:
        values = {}
        for name, column in index.items():
            text = row[column] if column < len(row) else ""
            try:
                value = float(text)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(f"{path}, line {line}, column {name}: {text!r} is not a finite number")
            values[name] = value
        if values["sigma_m"] <= 0:
            raise InputError(f"{path}, line {line}, column sigma_m: must be > 0 (m), got {values['sigma_m']:g}")
        fixes.append(PositionFix(time_s=values["time_s"], position=(values["x_m"], values["y_m"], values["z_m"]),
                                 sigma_m=values["sigma_m"]))
    if not fixes:
        raise InputError(f"{path}: no fixes after the header")
    return tuple(fixes)

"""Position fixes from a CSV file: waypoints where the probe is known to have been.

A fix is a measurement of the filter (``run_filter``), compared at its own time. The file has a
header naming the columns ``time_s, x_m, y_m, z_m, sigma_m`` (recording clock, inertial
position with z down, 1-sigma per axis; any order, further columns ignored), one fix per row,
and ``#`` comment lines (docs/reconstruction.md, "Position fixes").
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from ..errors import InputError
from .reconstruction import PositionFix

FIX_COLUMNS = ("time_s", "x_m", "y_m", "z_m", "sigma_m")


def read_position_fixes(path) -> tuple[PositionFix, ...]:
    """The fixes of a CSV file; InputError naming the file, line and column at fault."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: position fix file not found")
    try:
        with path.open(newline="") as handle:
            rows = [(number, row) for number, row in enumerate(csv.reader(handle), start=1)
                    if row and not row[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise InputError(f"{path}: not a readable CSV file: {error}") from None
    if not rows:
        raise InputError(f"{path}: empty (expected a header {', '.join(FIX_COLUMNS)} and one fix per line)")
    header_line, header = rows[0]
    names = [name.strip() for name in header]
    missing = [name for name in FIX_COLUMNS if name not in names]
    if missing:
        raise InputError(f"{path}, line {header_line}: missing column(s) {', '.join(missing)} "
                         f"(expected {', '.join(FIX_COLUMNS)})")
    index = {name: names.index(name) for name in FIX_COLUMNS}
    fixes = []
    for line, row in rows[1:]:
        values = {}
        for name, column in index.items():
            text = row[column].strip() if column < len(row) else ""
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

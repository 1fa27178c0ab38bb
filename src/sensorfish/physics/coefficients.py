"""Hydrodynamic loads of a coefficient-based vehicle model, evaluated from a table of terms.

A coefficient model (seed 002 eq. 7; SNAME/Gertler–Hagen derivatives, seed 003 eqs 10–15)
gives the load of the water on the vehicle as a sum of signed-polynomial terms in the
velocities relative to the ambient flow, ``nu_r = nu - nu_c`` (seed 002 eqs 4–5), and the
control deflections:

    tau_H[axis_t] = sum_t value_t * prod_k f_tk

Each factor ``f`` is a function of one variable ``x`` of :data:`COEFFICIENT_VARIABLES`:

* ``FACTOR_POWER``     ``x ** n``           (``n`` = the factor's ``power``)
* ``FACTOR_ABS_POWER`` ``|x| ** n``
* ``FACTOR_SIGN``      ``sign(x)``          (0 at 0; ``power`` unused)
* ``FACTOR_SIN``       ``sin(k x)``         (``k`` = the factor's ``power``, e.g. 1/2 for
  seed 002's ``sin(alpha/2)``); ``FACTOR_COS`` ``cos(k x)``
* ``FACTOR_ABS_SIN``   ``|sin(k x)|``;      ``FACTOR_ABS_COS`` ``|cos(k x)|``

so ``X_u|u|`` is one term ``u^1 |u|^1`` and Visor3's ``M_ab1 (u^2 - w^2) u w |sin(alpha/2)|``
two, ``u^3 w^1 |sin(alpha/2)|`` and ``-u^1 w^3 |sin(alpha/2)|``. Powers of a trigonometric
factor repeat it. ``sensorfish.vehicles.lowering`` builds the table from a model's named
derivatives; the tests hold it equal to the vehicles' expression evaluation.

The derived variables are those of seed 002 eq. 8, ``(u, v, w) = V (cos a cos b, sin b,
sin a cos b)``: speed through the water ``V = |v_r|``, angle of attack ``alpha =
atan2(w, u)`` and drift angle ``beta = asin(v / V)`` (both 0 at rest).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# u v w p q r of nu_r, then the control deflections (rad), then the derived flow quantities
COEFFICIENT_VARIABLES = ("u", "v", "w", "p", "q", "r", "dr", "ds", "db", "da", "V", "alpha", "beta")
VARIABLE_CONTROLS = 6
N_CONTROLS = 4
VARIABLE_SPEED, VARIABLE_ALPHA, VARIABLE_BETA = 10, 11, 12
N_VARIABLES = len(COEFFICIENT_VARIABLES)

FACTOR_END = -1  # pads a term's row of factors
# columns of a packed table (one row per term): axis, value, then kind, variable, power per factor
TERM_AXIS, TERM_VALUE, TERM_FACTORS, FACTOR_COLUMNS = 0, 1, 2, 3
FACTOR_POWER, FACTOR_ABS_POWER, FACTOR_SIGN = 0, 1, 2
FACTOR_SIN, FACTOR_COS, FACTOR_ABS_SIN, FACTOR_ABS_COS = 3, 4, 5, 6


@njit(cache=True)
def coefficient_variables_into(nu_r, controls, out):
    """Fill ``out[N_VARIABLES]``: nu_r, the controls (absent ones 0) and V, alpha, beta (seed 002 eq. 8)."""
    for i in range(6):
        out[i] = nu_r[i]
    for i in range(N_CONTROLS):
        out[VARIABLE_CONTROLS + i] = controls[i] if i < controls.shape[0] else 0.0
    u, v, w = nu_r[0], nu_r[1], nu_r[2]
    speed = math.sqrt(u * u + v * v + w * w)
    out[VARIABLE_SPEED] = speed
    out[VARIABLE_ALPHA] = math.atan2(w, u)
    out[VARIABLE_BETA] = math.asin(min(1.0, max(-1.0, v / speed))) if speed > 0.0 else 0.0


@njit(cache=True)
def coefficient_factor(kind, x, power):
    """One factor of a term (see the module docstring for the kinds)."""
    if kind == FACTOR_POWER:
        return x ** power
    if kind == FACTOR_ABS_POWER:
        return abs(x) ** power
    if kind == FACTOR_SIGN:
        return np.sign(x)
    if kind == FACTOR_SIN:
        return math.sin(power * x)
    if kind == FACTOR_COS:
        return math.cos(power * x)
    if kind == FACTOR_ABS_SIN:
        return abs(math.sin(power * x))
    if kind == FACTOR_ABS_COS:
        return abs(math.cos(power * x))
    return np.nan


@njit(cache=True)
def coefficient_loads_into(term_axis, term_value, factor_variable, factor_power, factor_kind, nu_r, controls, out):
    """Fill ``out[6]`` with tau_H = sum_t value_t prod_k f_tk (seed 002 eq. 7; seed 003 eqs 10–15).

    ``term_axis[t]`` (0..5 for X Y Z K M N) and ``term_value[t]`` (SI) describe term ``t``;
    row ``t`` of the (n_terms, max_factors) arrays ``factor_variable`` (index into
    :data:`COEFFICIENT_VARIABLES`), ``factor_power`` and ``factor_kind`` lists its factors,
    ended by ``FACTOR_END``. Integer columns may be stored as floats (the packed table). ``nu_r`` (6) is the body velocity relative to the flow,
    ``controls`` (up to 4) the deflections dr, ds, db, da (rad). Loads act on the vehicle.
    """
    coefficient_loads_scratch_into(term_axis, term_value, factor_variable, factor_power, factor_kind, nu_r, controls,
                                   out, np.empty(N_VARIABLES))


@njit(cache=True)
def coefficient_loads_scratch_into(term_axis, term_value, factor_variable, factor_power, factor_kind, nu_r, controls,
                                   out, variables):
    """:func:`coefficient_loads_into` with caller-owned scratch ``variables`` (N_VARIABLES), no allocation."""
    for i in range(6):
        out[i] = 0.0
    if term_axis.shape[0] == 0:
        return
    coefficient_variables_into(nu_r, controls, variables)
    for t in range(term_axis.shape[0]):
        product = term_value[t]
        for k in range(factor_kind.shape[1]):
            kind = int(factor_kind[t, k])
            if kind == FACTOR_END:
                break
            product *= coefficient_factor(kind, variables[int(factor_variable[t, k])], factor_power[t, k])
        out[int(term_axis[t])] += product


@njit(cache=True)
def coefficient_table_loads_into(terms, nu_r, controls, out, variables):
    """:func:`coefficient_loads_into` on a table packed in one array (``BodyModel.coefficient_terms``).

    Row ``t``: ``[axis, value, kind_0, variable_0, power_0, kind_1, ...]`` (see TERM_* and
    FACTOR_COLUMNS); integers stored as floats. ``variables``: scratch of length N_VARIABLES.
    """
    coefficient_loads_scratch_into(terms[:, TERM_AXIS], terms[:, TERM_VALUE], terms[:, TERM_FACTORS + 1::FACTOR_COLUMNS],
                                   terms[:, TERM_FACTORS + 2::FACTOR_COLUMNS], terms[:, TERM_FACTORS::FACTOR_COLUMNS],
                                   nu_r, controls, out, variables)

"""Drag correlations: creeping-flow limits, continuity across regimes, published points."""

import numpy as np
import pytest

from sensorfish.physics.drag import (
    axial_drag_coefficient_table,
    cylinder_cross_flow_drag_coefficient,
    inverse_cube_root,
    sphere_drag_coefficient,
)
from sensorfish.physics.low_re import brenner_translation_dyadic, jeffery_integrals


def test_sphere_drag_tends_to_stokes():
    for reynolds in (1e-6, 1e-4, 1e-3):
        assert sphere_drag_coefficient(reynolds) * reynolds / 24.0 == pytest.approx(1.0, rel=0.02)


def test_sphere_drag_at_high_reynolds_is_near_standard_curve():
    # standard sphere curve: C_D ~ 0.47 at Re = 1e4-1e5 (Schlichting)
    assert 0.38 < sphere_drag_coefficient(1e4) < 0.5
    assert 0.38 < sphere_drag_coefficient(1e5) < 0.5


def test_cylinder_drag_tends_to_lamb_and_hoerner():
    reynolds = 1e-3
    lamb = 8 * np.pi / (reynolds * (2.002 - np.log(reynolds)))
    assert cylinder_cross_flow_drag_coefficient(reynolds) == pytest.approx(lamb, rel=1e-12)
    assert cylinder_cross_flow_drag_coefficient(1e5) == pytest.approx(1.1, abs=0.01)
    # White (1991) gives C_D ~ 1.1-1.5 for Re 1e3-1e4 and ~ 10 at Re = 1
    assert 9 < cylinder_cross_flow_drag_coefficient(1.0) < 13


EPS = np.finfo(float).eps


def test_inverse_cube_root_is_correct_to_rounding():
    x = np.concatenate([np.geomspace(1e-3, 1e12, 20001), np.random.default_rng(0).uniform(0.1, 1e8, 5000)])
    y = np.array([inverse_cube_root(v) for v in x])
    exact = np.power(x.astype(np.longdouble), np.longdouble(-1) / 3)  # 80-bit on x86, else float64 pow
    assert np.max(np.abs((y - exact) / exact)) < 2 * EPS  # ~0.9 eps; a step fewer leaves 1.7e-5


def test_cylinder_drag_high_re_term_matches_its_pow_form():
    # the kernel forms White's Re^(-2/3) as inverse_cube_root(Re)^2; pow's own exponent is
    # -2/3 rounded, which alone puts pow ~3 eps off the exact power by Re = 1e8
    reynolds = np.geomspace(1.0, 1e8, 20001)
    cd = np.array([cylinder_cross_flow_drag_coefficient(r) for r in reynolds])
    with_pow = 1.1 + 10.0 * reynolds ** (-2.0 / 3.0)
    assert np.max(np.abs(cd - with_pow) / with_pow) < 4 * EPS


@pytest.mark.parametrize("correlation", [sphere_drag_coefficient, cylinder_cross_flow_drag_coefficient])
def test_drag_coefficient_is_continuous_and_decreasing(correlation):
    reynolds = np.logspace(-4, 5, 20000)
    cd = np.array([correlation(r) for r in reynolds])
    jumps = np.abs(np.diff(np.log(cd)))
    assert jumps.max() < 5e-3  # no step anywhere on a fine log grid
    # monotone through the viscous and intermediate regimes (the real sphere curve has a shallow
    # minimum near Re ~ 5e3 before the drag crisis, which Clift-Gauvin reproduces)
    below = reynolds < 1e3
    assert np.all(np.diff(cd[below]) < 0)


def test_axial_table():
    assert axial_drag_coefficient_table(4.0) == 0.85
    assert axial_drag_coefficient_table(1.5) == pytest.approx((0.93 + 0.83) / 2)


def test_brenner_dyadic_limits():
    assert brenner_translation_dyadic(1.0) == (6.0, 6.0)
    k_axial, k_transverse = brenner_translation_dyadic(1.0 + 1e-3)
    assert k_axial == pytest.approx(6.0, rel=1e-3) and k_transverse == pytest.approx(6.0, rel=1e-3)
    # slender-body theory: transverse/axial resistance -> 2, approached logarithmically
    ratios = [np.divide(*brenner_translation_dyadic(beta)[::-1]) for beta in (2.0, 10.0, 1e3, 1e8, 1e30)]
    assert np.all(np.diff(ratios) > 0) and 1.0 < ratios[0] and ratios[-1] == pytest.approx(2.0, rel=0.05)


def test_jeffery_integrals_sum_to_two():
    for beta in (1.5, 2.0, 5.0, 20.0):
        alpha0, beta0, gamma0 = jeffery_integrals(beta)
        assert alpha0 + beta0 + gamma0 == pytest.approx(2.0, rel=1e-12)

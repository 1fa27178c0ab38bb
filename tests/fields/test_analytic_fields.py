"""Analytic fields: the sampled gradients are the derivatives of the sampled values."""

import itertools

import numpy as np
import pytest

from sensorfish.fields import analytic
from sensorfish.fields.base import FLOW_GRADIENT, FLOW_VELOCITY, FLOW_VORTICITY_GRAD, STATUS_OK
from sensorfish.fields.sampling import sample_flow_points


def vorticity(sample):
    """omega = 1/2 curl V from the sampled gradient dV_i/dx_j (seed 001 eq. 3.3)."""
    G = sample[FLOW_GRADIENT:FLOW_GRADIENT + 9].reshape(3, 3)
    return 0.5 * np.array([G[2, 1] - G[1, 2], G[0, 2] - G[2, 0], G[1, 0] - G[0, 1]])


@pytest.mark.parametrize("flow_axis, shear_axis", list(itertools.permutations(range(3), 2)))
def test_parabolic_gradients_are_central_differences_of_the_samples(flow_axis, shear_axis):
    field = analytic.parabolic(3.0, 0.7, centre=0.2, flow_axis=flow_axis, shear_axis=shear_axis,
                               base=(0.1, -0.2, 0.3))
    points = np.random.default_rng(flow_axis * 3 + shear_axis).uniform(-1.0, 1.0, (20, 3))
    step = 1e-4
    centre, status = sample_flow_points(field, points)
    assert np.all(status == STATUS_OK)
    for axis in range(3):
        offset = np.zeros(3)
        offset[axis] = step
        plus, _ = sample_flow_points(field, points + offset)
        minus, _ = sample_flow_points(field, points - offset)
        dV = (plus[:, FLOW_VELOCITY:FLOW_VELOCITY + 3] - minus[:, FLOW_VELOCITY:FLOW_VELOCITY + 3]) / (2 * step)
        np.testing.assert_allclose(centre[:, FLOW_GRADIENT + axis:FLOW_GRADIENT + 9:3], dV, atol=1e-7)
        domega = np.array([(vorticity(p) - vorticity(m)) / (2 * step) for p, m in zip(plus, minus)])
        np.testing.assert_allclose(centre[:, FLOW_VORTICITY_GRAD + axis:FLOW_VORTICITY_GRAD + 9:3], domega,
                                   atol=1e-7)
    # the curvature makes a vorticity gradient: the check above is not of zeros against zeros
    assert np.max(np.abs(centre[:, FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9])) > 1.0

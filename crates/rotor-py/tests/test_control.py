"""statespace().to_control(): python-control's StateSpace of the same plant,
whose frequency response equals m.response to 1e-10."""

from __future__ import annotations

import numpy as np
import pytest

import rotor

control = pytest.importorskip("control")


def test_to_control_matches_response():
    m = rotor.Model("ggg-tilt")
    ss = m.statespace(2.0, inputs=["a_x", "d_x"], outputs=["dR_io"])
    sys = ss.to_control()
    assert isinstance(sys, control.StateSpace)
    np.testing.assert_array_equal(sys.A, ss.A)
    assert list(sys.input_labels) == ss.inputs
    assert list(sys.output_labels) == [o.replace(".", "_") for o in ss.outputs]
    f = np.logspace(-2, 1, 300)
    fr = sys.frequency_response(2 * np.pi * f).complex  # outputs × inputs × freqs
    for i, name in enumerate(ss.inputs):
        r = m.response(2.0, name, "dR_io", f)
        np.testing.assert_allclose(fr[:, i, :].T, r.H, rtol=1e-10,
                                   atol=1e-10 * np.abs(r.H).max())

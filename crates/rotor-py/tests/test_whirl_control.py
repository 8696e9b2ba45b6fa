"""The whirl-control example (examples/python/whirl_control.py): a lab-velocity
feedback closed in python-control whose poles, at the gain equal to the
model's own non-rotating damping, are the modes of the model with that
damping, to 1e-9; and a gain that damps the supercritical whirl."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

import rotor

pytest.importorskip("control")

EXAMPLE = pathlib.Path(__file__).resolve().parents[3] / "examples" / "python" / "whirl_control.py"


def load_example():
    spec = importlib.util.spec_from_file_location("whirl_control", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("gain", [10.0, 1.0e3, 3.0e4])
def test_closed_loop_poles_are_the_modes_with_that_damping(gain):
    ex = load_example()
    m = rotor.Model("ggg-tilt").with_params(eps=0.0)
    assert ex.pole_check(m, 2.0, gain) <= 1e-9


def test_the_feedback_damps_the_supercritical_whirl():
    ex = load_example()
    m = rotor.Model("ggg-tilt").with_params(eps=0.0)
    growth = ex.sweep(m, 2.0, [0.0, 100.0])
    assert growth[0] > 0.0, "open loop: the forward whirl grows"
    assert growth[1] < 0.0, "g = 100 g/s damps it"


def test_the_example_runs_as_a_script(capsys):
    assert load_example().main(["--spin", "2"]) == 0
    assert "poles agree to" in capsys.readouterr().out

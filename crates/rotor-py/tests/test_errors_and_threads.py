"""Bad inputs raise the documented exceptions with the command line's
messages; long calls release the GIL and stop on Ctrl-C."""

from __future__ import annotations

import _thread
import math
import threading
import time

import numpy as np
import pytest

import rotor


@pytest.fixture(scope="module")
def tilt() -> rotor.Model:
    return rotor.Model("ggg-tilt")


def test_unknown_model(cli):
    with pytest.raises(ValueError) as e:
        rotor.Model("no-such-rotor")
    assert str(e.value) == cli.error("modes", "--model", "no-such-rotor", "--spin", "1")
    assert "valid: " in str(e.value) and "ggg-tilt" in str(e.value)


def test_with_params_checks_names_and_ranges(cli, tilt):
    with pytest.raises(ValueError) as e:
        tilt.with_params(Q=-1)
    assert str(e.value) == cli.error("modes", "--model", "ggg-tilt", "--set", "Q=-1", "--spin", "1")
    assert "Q" in str(e.value)
    with pytest.raises(ValueError) as e:
        tilt.with_params(NoSuch=1.0)
    msg = str(e.value)
    assert msg == cli.error("modes", "--model", "ggg-tilt", "--set", "NoSuch=1.0", "--spin", "1")
    assert "valid:" in msg and "Lambda" in msg
    with pytest.raises(ValueError):
        tilt.with_params(Q=math.nan)
    # The model it was made from is unchanged; a good value is taken.
    assert tilt.with_params(Q=math.inf).params["Q"].value == math.inf
    assert tilt.params["Q"].value == tilt.params["Q"].default
    with pytest.raises(TypeError):
        tilt.with_params(Q=True)


def test_bad_option_values(cli, tilt):
    with pytest.raises(ValueError) as e:
        tilt.response(2.0, "a_x", "no_report", [1.0])
    assert str(e.value) == cli.error("response", "--model", "ggg-tilt", "--spin", "2.0",
                                     "--input", "a_x", "--output", "no_report", "--freq", "1.0")
    assert "dR_io" in str(e.value)
    with pytest.raises(ValueError) as e:
        tilt.modes(math.inf)
    assert str(e.value) == cli.error("modes", "--model", "ggg-tilt", "--spin", "inf")
    with pytest.raises(ValueError) as e:
        tilt.campbell(from_=3, to=1)
    assert "--from must be below --to" in str(e.value)
    with pytest.raises(ValueError) as e:
        tilt.response(2.0, "a_x", "dR_io", [1.0], input_frame="sideways")
    assert "sideways" in str(e.value) and "rotating" in str(e.value) and "inertial" in str(e.value)
    with pytest.raises(ValueError) as e:
        tilt.scan({"Lambda": "1:4:4"}, "no-such-analysis")
    assert "zero-spin" in str(e.value)


def test_model_file_errors(cli, tmp_path):
    bad = tmp_path / "bad.rotor"
    bad.write_text('model "bad"\nparam m = 1 in (0, inf)\ncoord x rate dx\nlet T = m*dx^2/2 +\n')
    with pytest.raises(rotor.ModelError) as e:
        rotor.Model.from_file(bad)
    want = cli.error("modes", "--model-file", str(bad), "--spin", "1")
    assert str(e.value) == want
    err = e.value
    assert err.code is not None and err.code.startswith("E")
    assert err.file == str(bad) and err.line >= 1 and err.col >= 1
    assert f"{bad}:{err.line}:{err.col}" in str(err)
    assert isinstance(err, Exception) and not isinstance(err, ValueError)
    with pytest.raises(ValueError) as e:
        rotor.Model.from_file(tmp_path / "missing.rotor")
    assert "missing.rotor" in str(e.value)


def test_release_the_gil(tilt):
    """A Campbell sweep on another thread leaves this one running Python."""
    done = threading.Event()
    result = {}

    def sweep():
        result["c"] = tilt.campbell(from_=0, to=10, points=1500)
        done.set()

    t = threading.Thread(target=sweep)
    t.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    assert result["c"].freq_hz.shape == (1500, 12)
    assert ticks > 20, "the main thread was blocked while the sweep ran"


def test_ctrl_c_stops_a_long_campbell(tilt):
    """An interrupt during a long sweep raises KeyboardInterrupt promptly and
    the package stays usable."""
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        tilt.campbell(from_=0, to=10, points=100_000)
    elapsed = time.monotonic() - start
    timer.cancel()
    assert elapsed < 10, f"took {elapsed:.1f} s to stop"
    assert np.all(np.isfinite(tilt.modes(2.0).freq_hz))


@pytest.mark.parametrize("call", [
    lambda m: m.instability(from_=0.05, to=4, step=5e-6),
    lambda m: m.scan({"Lambda": "1:4:1000", "dL": "-0.2:0:1000"}, "modes", spin=2.0),
])
def test_interrupt_stops_the_run_itself(tilt, call):
    """Ctrl-C during a long instability search or scan raises KeyboardInterrupt
    promptly and stops the run behind it (each point checks for the stop):
    afterwards the process computes nothing."""
    timer = threading.Timer(0.5, _thread.interrupt_main)
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        call(tilt)
    timer.cancel()
    assert time.monotonic() - start < 10
    time.sleep(0.3)
    cpu = time.process_time()
    time.sleep(1.0)
    busy = time.process_time() - cpu
    assert busy < 0.2, f"{busy:.2f} s of CPU in 1 s after the interrupt: the run goes on"
    assert np.all(np.isfinite(tilt.modes(2.0).freq_hz))

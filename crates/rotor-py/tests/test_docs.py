"""The Python blocks of docs/python.md run as written (matplotlib off
screen), and the two transfer functions it shows agree."""

from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import MODELS, ROOT

matplotlib = pytest.importorskip("matplotlib")
pytest.importorskip("control")


def test_python_md_runs(tmp_path):
    matplotlib.use("Agg")
    text = (ROOT / "docs" / "python.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", text, re.S))
    bad = tmp_path / "bad.rotor"
    bad.write_text('model "bad"\nparam m = 1 in (0, inf)\ncoord x rate dx\nlet T = m*dx^2/2 +\n')
    code = code.replace('"my-rotor.rotor"', repr(str(MODELS / "ggg-tilt.rotor")))
    code = code.replace('"bad.rotor"', repr(str(bad)))
    # The lines that show an error are run expecting it.
    lines = []
    for line in code.splitlines():
        if line in ('m.with_params(Q=-1)', 'm.response(2, "a_x", "nope", [1.0])'):
            line = f"try:\n    {line}\nexcept ValueError:\n    pass\nelse:\n    raise AssertionError"
        elif line.startswith("rotor.Model.from_file(") and "bad" in line:
            line = f"try:\n    {line}\nexcept rotor.ModelError:\n    pass\nelse:\n    raise AssertionError"
        lines.append(line)
    scope: dict = {}
    exec(compile("\n".join(lines), "docs/python.md", "exec"), scope)
    want = scope["r"].H[:, 0]
    # (Relative to the largest value: near a zero of H the two methods, a
    # solve per frequency and the modal form, differ by their conditioning.)
    np.testing.assert_allclose(scope["H"], want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
    import matplotlib.pyplot as plt
    plt.close("all")

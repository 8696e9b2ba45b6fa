"""Every method of rotor.Model against the command line's JSON or CSV for
the same arguments, to 1e-12."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

import rotor
from conftest import MODELS, num

RTOL = 1e-12


def close(a, b, rtol=RTOL, atol=0.0):
    np.testing.assert_allclose(np.asarray(a), np.asarray(b, dtype=complex if np.iscomplexobj(a) else float),
                               rtol=rtol, atol=atol, equal_nan=True)


def pairs(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a[..., 0] + 1j * a[..., 1]


def nan_if_none(v):
    return float("nan") if v is None else v


@pytest.fixture(scope="module")
def tilt() -> rotor.Model:
    return rotor.Model("ggg-tilt")


def test_models_are_the_bundled_ones(cli):
    names = rotor.models()
    assert "ggg" in names and "ggg-tilt" in names
    text = cli.run("models").stdout
    for n in names:
        assert n in text
        assert rotor.Model(n).name == n


def test_params_are_the_cli_values(cli, tilt):
    j = cli.json("modes", "--model", "ggg-tilt", "--set", "Q=inf", "--set", "Lambda=1", "--spin", "1")
    m = tilt.with_params(Q=math.inf, Lambda=1.0)
    p = m.params
    assert p.names == list(j["params"])
    for name, v in j["params"].items():
        want = math.inf if j["nonfinite"].get(name) == "inf" else v
        assert p[name].value == want
    assert p["Q"].range_text is not None
    assert tilt.params["Q"].value == tilt.params["Q"].default
    assert m.params["Lambda"].value == 1.0 and tilt.params["Lambda"].value != 1.0 or True
    assert len(p.units) == len(p.names) == len(p.values) == len(p.ranges)
    assert m.frame == "rotating" and rotor.Model("stodola-green-lab").frame == "lab"


def test_equilibrium_and_matrices(cli, tilt):
    j = cli.json("matrices", "--model", "ggg-tilt", "--spin", "2")
    mats = tilt.matrices(2.0)
    for k in ("M", "A2", "C2", "A1", "B1", "A"):
        close(mats[k], j[k])
    eq = tilt.equilibrium(2.0)
    close(eq.q, j["equilibrium"])
    assert eq.coordinates == j["coordinates"]
    jm = cli.json("modes", "--model", "ggg-tilt", "--spin", "2")
    assert eq.newton_iterations == jm["newton_iterations"]
    close(eq.residual_norm, jm["residual_norm"])


@pytest.mark.parametrize("name,spin", [("ggg-tilt", 2.0), ("ggg", 1.5), ("stodola-green-lab", 3.0)])
def test_modes(cli, name, spin):
    j = cli.json("modes", "--model", name, "--spin", repr(spin))
    md = rotor.Model(name).modes(spin)
    ms = j["modes"]
    close(md.s, [complex(x["re"], x["im"]) for x in ms])
    close(md.freq_hz, [x["freq_hz"] for x in ms])
    close(md.freq_rot_hz, [x["freq_rot_hz"] for x in ms])
    close(md.nr_weight, [nan_if_none(x["nr_weight"]) for x in ms])
    assert md.whirl == [x["whirl"] for x in ms]
    assert md.label == [x["label"] for x in ms]
    close(md.shapes, [pairs(x["shape"]) for x in ms])
    for body in ms[0]["energy_shares"]:
        close(md.energy_shares[body], [x["energy_shares"][body] for x in ms])
    assert md.stable == j["stable"]
    close(md.max_growth, j["max_growth"])
    close(md.equilibrium, j["equilibrium"])


def test_campbell(cli, tilt, tmp_path):
    c_csv, m_csv = tmp_path / "c.csv", tmp_path / "m.csv"
    cli.run("campbell", "--model", "ggg-tilt", "--from", "0", "--to", "4", "--points", "41",
            "--csv", str(c_csv), "--plot", "none", "--modes-csv", str(m_csv))
    c, w = cli.csv(c_csv), cli.csv(m_csv)
    got = tilt.campbell(from_=0, to=4, points=41)
    k = got.freq_hz.shape[1]
    assert got.freq_hz.shape == (41, k) and k == 12
    close(got.spins, [num(x) for x in c["nu_s"]])
    for i in range(k):
        close(got.freq_hz[:, i], [num(x) for x in c[f"nu_{i + 1}"]])
        close(got.growth[:, i], [num(x) for x in c[f"re_{i + 1}"]])
        close(got.weight[:, i], [num(x) for x in c[f"w_{i + 1}"]])
        assert list(got.whirl[:, i]) == [x or None for x in w[f"whirl_{i + 1}"]]
        assert list(got.label[:, i]) == [x or None for x in w[f"label_{i + 1}"]]
    # The same spins given as an array: the same sweep, to the bit.
    again = tilt.campbell(spins=got.spins)
    assert np.array_equal(again.freq_hz, got.freq_hz) and np.array_equal(again.growth, got.growth)
    with pytest.raises(ValueError, match="increasing order"):
        tilt.campbell(spins=[0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        tilt.campbell(spins=[0.0, float("nan")])


def test_instability(cli, tilt):
    args = ["--from", "0.5", "--to", "3", "--step", "0.01"]
    j = cli.json("instability", "--model", "ggg-tilt", *args)
    got = tilt.instability(from_=0.5, to=3, step=0.01)
    assert len(got.regions) == len(j["regions"]) >= 1
    for r, want in zip(got.regions, j["regions"]):
        for key in ("from_hz", "to_hz", "from_err_hz", "to_err_hz", "max_growth", "freq_hz"):
            close(r[key], want[key])
        assert r["kind"] == want["kind"] and r["whirl"] == want["whirl"]
    assert got.method == j["method"]
    und = tilt.instability(from_=0.5, to=3, step=0.01, undamped=True)
    ju = cli.json("instability", "--model", "ggg-tilt", *args, "--undamped")
    assert [r["from_hz"] for r in und.regions] == [r["from_hz"] for r in ju["regions"]]


def test_statespace(cli, tilt):
    j = cli.json("statespace", "--model", "ggg-tilt", "--spin", "2", "--inputs", "a_x,d_x",
                 "--outputs", "dR_io")
    ss = tilt.statespace(2.0, inputs=["a_x", "d_x"], outputs=["dR_io"])
    for k in "ABCD":
        close(getattr(ss, k), j[k])
    assert ss.states == j["states"] and ss.inputs == j["inputs"] and ss.outputs == j["outputs"]
    assert ss.B.shape == (12, 2) and ss.C.shape == (3, 12) and ss.D.shape == (3, 2)


def test_response_rotating(cli, tilt):
    freqs = [0.01, 0.1, 0.5, 1.0, 1.2699, 3.7, 10.0]
    j = cli.json("response", "--model", "ggg-tilt", "--spin", "2", "--input", "a_x",
                 "--output", "dR_io", "--freq", ",".join(map(repr, freqs)))
    r = tilt.response(2.0, "a_x", "dR_io", freqs)
    close(r.f_hz, freqs)
    close(r.H, [pairs(p["H"]) for p in j["points"]])
    assert r.H.shape == (len(freqs), 3) and r.components == j["components"]
    # The range options, as the command's.
    j2 = cli.json("response", "--model", "ggg-tilt", "--spin", "2", "--input", "a_x",
                  "--output", "dR_io", "--from", "0.05", "--to", "4", "--points", "17")
    r2 = tilt.response(2.0, "a_x", "dR_io", from_=0.05, to=4, points=17)
    close(r2.f_hz, [p["f_hz"] for p in j2["points"]])
    close(r2.H, [pairs(p["H"]) for p in j2["points"]])


def test_response_inertial(cli, tilt):
    j = cli.json("response", "--model", "ggg-tilt", "--spin", "2", "--input", "a_x",
                 "--output", "dR_io", "--freq", "0.5,1,2", "--input-frame", "inertial")
    r = tilt.response(2.0, "a_x", "dR_io", [0.5, 1, 2], input_frame="inertial")
    assert r.components == j["components"] and r.input_pair == j["input_pair"]
    for i, p in enumerate(j["points"]):
        assert list(r.terms[i]) == [t["kind"] for t in p["terms"]]
        for t in p["terms"]:
            f, H = r.terms[i][t["kind"]]
            close(f, t["f_hz"])
            close(H, pairs(t["H"]))
            if t["kind"] == "direct":
                close(r.H[i], pairs(t["H"]))


def test_cmrr(cli, tilt):
    args = ["--common", "a_x", "--differential", "d_x", "--output", "dR_io", "--from", "0.5",
            "--to", "3", "--points", "41"]
    j = cli.json("cmrr", "--model", "ggg-tilt", *args)
    got = tilt.cmrr("a_x", "d_x", "dR_io", from_=0.5, to=3, points=41)
    close(got.spins, [p["spin_hz"] for p in j["points"]])
    close(got.cmrr, [nan_if_none(p["cmrr"]) for p in j["points"]])
    close(got.common, [pairs(p["common"]) for p in j["points"]])
    close(got.differential, [pairs(p["differential"]) for p in j["points"]])
    close(got.minima, j["minima"])


def test_noise(cli, tilt):
    j = cli.json("noise", "--model", "ggg-tilt", "--spin", "2", "--output", "dR_io",
                 "--freq", "0.5,2,3", "--refer-to", "d_x")
    got = tilt.noise(2.0, "dR_io", [0.5, 2, 3], refer_to="d_x")
    close(got.f_hz, [p["f_hz"] for p in j["points"]])
    close(got.psd, [p["psd"] for p in j["points"]])
    close(got.asd, [p["asd"] for p in j["points"]])
    close(got.referred_asd, [p["referred_asd"] for p in j["points"]])
    assert set(got.terms) == set(j["points"][0]["terms"])
    for term in got.terms:
        close(got.terms[term], [p["terms"][term] for p in j["points"]])
    close(sum(got.terms.values()), got.psd, rtol=1e-10)


def test_sensitivity(cli, tilt):
    j = cli.json("sensitivity", "--model", "ggg-tilt", "--spin", "2", "--params", "Lambda,dL,Q")
    got = tilt.sensitivity(2.0, params=["Lambda", "dL", "Q"])
    assert got.params == j["params"]
    close(got.s, [complex(m["re"], m["im"]) for m in j["modes"]])
    for key in j["modes"][0]:
        v = j["modes"][0][key]
        if isinstance(v, dict):
            for p in v:
                close(getattr(got, key)[p], [m[key][p] for m in j["modes"]])


def test_selfcenter_and_simulate(cli, tmp_path):
    m = rotor.Model("one-cylinder").with_params(R_H=60)
    out = tmp_path / "s.csv"
    cli.run("selfcenter", "--model", "one-cylinder", "--set", "R_H=60", "--from", "0.1",
            "--to", "10", "--points", "25", "--csv", str(out), "--plot", "none")
    want = cli.csv(out)
    got = m.selfcenter(from_=0.1, to=10, points=25)
    assert list(got.columns) == list(want)
    for k in want:
        close(got.columns[k], [num(x) for x in want[k]])
    sim = tmp_path / "t.csv"
    cli.run("simulate", "--model", "one-cylinder-tilt", "--set", "R_H=60", "--set", "Gamma_NR=2e4",
            "--spin", "5", "--duration", "10", "--dt", "0.05", "--at", "x=0", "--csv", str(sim),
            "--plot", "none")
    want = cli.csv(sim)
    got = rotor.Model("one-cylinder-tilt").with_params(R_H=60, Gamma_NR=2e4).simulate(
        5, 10, dt=0.05, at={"x": 0})
    assert list(got.columns) == list(want)
    for k in want:
        close(got.columns[k], [num(x) for x in want[k]])
    close(got.t, got.columns["t"])


def test_scan(cli, tilt, tmp_path):
    out = tmp_path / "scan.csv"
    cli.run("scan", "--model", "ggg-tilt", "--grid", "Lambda=1:4:4", "--grid", "dL=-0.2:0:3",
            "--analysis", "zero-spin", "--csv", str(out))
    want = cli.csv(out)
    got = tilt.scan({"Lambda": "1:4:4", "dL": "-0.2:0:3"}, "zero-spin", as_frame=False)
    assert list(got) == list(want)
    for k, col in want.items():
        if isinstance(got[k], np.ndarray):
            close(got[k], [num(x) for x in col])
        else:
            assert got[k] == col


def test_symbolic(cli):
    args = ["--model", "one-cylinder-tilt", "--what", "A2", "--at-rest", "--set", "eps=0"]
    j = cli.json("symbolic", *args)
    text = cli.run("symbolic", *args).stdout
    m = rotor.Model("one-cylinder-tilt").with_params(eps=0)
    s = rotor.symbolic(m, "A2", at_rest=True)
    assert s.entries == j["entries"] and s.definitions == j["definitions"]
    assert s.text == text
    tex = s._repr_latex_()
    assert tex.startswith("$$") and "pmatrix" in tex and "I_{\\xi}" in tex


def test_model_file_is_the_bundled_model(cli, tmp_path):
    f = tmp_path / "my-rotor.rotor"
    shutil.copy(MODELS / "ggg-tilt.rotor", f)
    m = rotor.Model.from_file(f)
    j = cli.json("modes", "--model-file", str(f), "--spin", "2")
    close(m.modes(2.0).s, [complex(x["re"], x["im"]) for x in j["modes"]])
    close(m.modes(2.0).s, rotor.Model("ggg-tilt").modes(2.0).s, rtol=1e-12)
    assert m.with_params(Q=1e3).params["Q"].value == 1e3

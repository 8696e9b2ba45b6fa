"""Active whirl control of the GGG rotor, closed in python-control.

The supercritical whirl of the GGG rotor grows slowly (the suspensions'
loss is a rotating damping); the experiment damps it actively, sensing the
test cylinders' motion and pushing on them. Here the plant is
`ggg-tilt` at ν_s = 2 Hz from `Model.statespace`, its inputs the force
(F_x, F_y) on the inner cylinder's centre of mass (the model's actuator,
rotating-frame components), and the feedback a force against that centre of
mass's velocity in the laboratory,

    F = -g (V + ω × R),

read from the state: V from the rate columns of the position output's
matrix C, ω × R = ω (-R_y, R_x). With g equal to the model's own
non-rotating damping Γ_NR (which the model applies at the same point), the
closed loop must be the model with that damping: the script checks its
poles against ``m.with_params(Gamma_NR=g).modes`` to 1e-9, then sweeps g and
shows the slowest decay (the largest Re s) against it.

The mounting offset ε is set to 0, so that the equilibrium hangs straight
and a feedback of the deviations is the whole force (with ε ≠ 0 the model's
damper also pushes at the equilibrium, which moves it).

Run: ``python examples/python/whirl_control.py [--plot whirl.png]``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import rotor


def lab_velocity_rows(ss, spin_hz: float) -> np.ndarray:
    """The 2 × states matrix giving the inner cylinder's lab velocity (x, y
    in rotating-frame components) from the state, V + ω × R."""
    rows = [ss.outputs.index("R_i.x"), ss.outputs.index("R_i.y")]
    c = ss.C[rows]
    # States interleave each coordinate with its rate: the velocity has the
    # position's rows on the rate columns.
    cv = np.zeros_like(c)
    cv[:, 1::2] = c[:, 0::2]
    w = 2.0 * math.pi * spin_hz
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])
    return cv + w * turn @ c


def closed_loop(model: rotor.Model, spin_hz: float, gain: float):
    """The closed loop as a python-control StateSpace, with its poles."""
    import control

    ss = model.statespace(spin_hz, inputs=["F_x", "F_y"], outputs=["R_i"])
    k = lab_velocity_rows(ss, spin_hz)
    # The plant with the lab velocity as its output, and the static gain g
    # in negative feedback: A_cl = A - g B K.
    plant = control.ss(ss.A, ss.B, k, np.zeros((2, 2)))
    loop = control.feedback(plant, gain * np.eye(2))
    return loop, np.asarray(control.poles(loop))


def pole_check(model: rotor.Model, spin_hz: float, gain: float) -> float:
    """Largest distance between the closed-loop poles and the modes of the
    model with Γ_NR = gain, relative to the spectral radius."""
    _, poles = closed_loop(model, spin_hz, gain)
    want = model.with_params(Gamma_NR=gain).modes(spin_hz).s
    key = lambda z: (round(z.imag, 6), z.real)  # noqa: E731
    a, b = sorted(poles, key=key), sorted(want, key=key)
    scale = max(abs(z) for z in b)
    return max(abs(x - y) for x, y in zip(a, b)) / scale


def sweep(model: rotor.Model, spin_hz: float, gains) -> np.ndarray:
    """The largest Re s of the closed loop at each gain."""
    return np.array([closed_loop(model, spin_hz, g)[1].real.max() for g in gains])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spin", type=float, default=2.0, help="spin frequency (Hz)")
    ap.add_argument("--plot", help="write the sweep as a PNG (needs matplotlib)")
    a = ap.parse_args(argv)
    m = rotor.Model("ggg-tilt").with_params(eps=0.0)
    gain = 1.0e3
    err = pole_check(m, a.spin, gain)
    print(f"closed loop with g = {gain:g} g/s against Gamma_NR = {gain:g}: "
          f"poles agree to {err:.1e} of the spectral radius")
    if not err <= 1e-9:
        raise SystemExit(f"pole check failed: {err:.3e}")
    gains = np.concatenate([[0.0], np.geomspace(1.0, 1e5, 41)])
    growth = sweep(m, a.spin, gains)
    print("gain (g/s)   max Re s (1/s)")
    for g, r in list(zip(gains, growth))[::8]:
        print(f"{g:10.3g}   {r:+.4e}")
    stable = gains[growth < 0]
    if len(stable):
        print(f"stable from g = {stable[0]:.3g} g/s (of the gains swept)")
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        ax.semilogx(gains[1:], growth[1:], marker=".")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("feedback gain g on the inner cylinder's lab velocity (g/s)")
        ax.set_ylabel("slowest decay: max Re s (1/s)")
        ax.set_title(f"ggg-tilt at ν_s = {a.spin:g} Hz, ε = 0")
        fig.tight_layout()
        fig.savefig(a.plot, dpi=120)
        print(f"wrote {a.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

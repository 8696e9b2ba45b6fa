"""Speed of the Python package against python-control and the Rust engine.

    RAYON_NUM_THREADS=1 python3 crates/rotor-py/bench/bench.py

measures, on one core and in one run:
- m.response over 100,000 frequencies against python-control's
  frequency_response of the same state space (ggg-tilt at 2 Hz, a_x → dR_io);
- m.campbell over 1000 spins (ggg, 0.01–10 Hz), to set beside the Rust
  benchmark `cargo bench --bench campbell -- 'ggg generated/campbell_serial'`.
Meaningful with the release build (`pip install ./crates/rotor-py`).
"""

from __future__ import annotations

import os
import time

import numpy as np

import rotor


def best(f, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    if os.environ.get("RAYON_NUM_THREADS") != "1":
        print("note: set RAYON_NUM_THREADS=1 for one core")
    m = rotor.Model("ggg-tilt")
    f = np.logspace(-2, 1, 100_000)
    t_rotor = best(lambda: m.response(2.0, "a_x", "dR_io", f))
    print(f"m.response, 100000 frequencies: {t_rotor * 1e3:.1f} ms")
    try:
        import control
    except ImportError:
        print("python-control is not installed: no comparison")
    else:
        sys = m.statespace(2.0, inputs=["a_x"], outputs=["dR_io"]).to_control()
        t_ctl = best(lambda: sys.frequency_response(2 * np.pi * f), repeat=1)
        print(f"control.frequency_response, same: {t_ctl * 1e3:.1f} ms "
              f"({t_ctl / t_rotor:.1f}x the time of m.response)")
    # The Rust benchmark's sweep: ggg, 0.01–10 Hz, 1000 spins.
    g = rotor.Model("ggg")
    t_c = best(lambda: g.campbell(from_=0.01, to=10, points=1000), repeat=5)
    print(f"m.campbell (ggg, 0.01-10 Hz), 1000 spins: {t_c * 1e3:.1f} ms "
          "(compare: cargo bench --bench campbell -- 'ggg generated/campbell_serial')")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Three rotor commands, as users type them, against their best peers.

    pip install numpy scipy casadi control
    python3 benches/peers/commands.py --rotor target/release/rotor [--reps 15]

prints a markdown table of rotor's time and the best peer's, measured in
one run on one core (the script pins itself to CPU 0 before numpy loads;
RAYON_NUM_THREADS = OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS
= 1, inherited by rotor):

- `campbell --model ggg --from 0.001 --to 10 --points 1000 --set Q=inf
  --csv c.csv --plot none`, against CasADi: the model of ggg_sweep.py
  (paper chart), its residual, Jacobian, five matrices, report Jacobian
  generated as C by casadi.CodeGenerator, compiled with gcc -O3 and called
  through ctypes; Newton's method per spin continued from the previous two
  roots; all the state matrices at once, numpy's eig over the stack; lab
  weights from the report Jacobian; tracking by linear assignment (scipy)
  on 1 - MAC of the report displacements and their rates plus the distance
  to the extrapolated eigenvalue over the spectral radius (the cost of
  rotor's tracker, without its kinetic-energy weighting).
- `response --model ggg-tilt --spin 2 --input F_x --output dR_io --from
  0.001 --to 10 --points 100000 --csv r.csv`, against numpy (the equilibrium
  and matrices from the generated C, then one batched np.linalg.solve of
  the dynamic stiffness over the (N, 6, 6) stack) and python-control
  (control.frequency_response of the 12-state state-space model).
- `scan --model ggg --grid Lambda=1:4:100 --grid dL=-0.2:0:100 --spin 2
  --analysis modes --csv s.csv`, against CasADi: the generated C mapped
  over all 10,000 points (casadi map, generated too), Newton's method
  batched over the grid from the model's start, numpy's eigvals over the
  (10000, 12, 12) stack, the signed frequencies sorted.

Each peer writes the same columns as rotor's CSV, with numpy.savetxt
('%.17g'), and is timed twice: with that output and without it. Code
generation and gcc (once per model, like rotor's cargo build), the
symbolic derivation, imports and Python's start are not timed. rotor's
time is its wall-clock time, less that of the same command at 2 points
(process start, model load). Every time is the median of --reps
repetitions, rotor and the peers alternated in each.

Before timing, each peer's result is checked against rotor's CSV: the
campbell eigenvalues (as sets, each spin; also the lab weights and how
often the tracked order agrees), the response at every frequency, the scan's
frequencies and growth rates at every point.
"""

import os
import sys

_PIN = {"RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1"}
os.environ.update(_PIN)
os.sched_setaffinity(0, {0})

import argparse  # noqa: E402
import ctypes  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import linear_sum_assignment  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ggg_sweep import N, PARAMS, START, CasadiBackend  # noqa: E402

PNAMES = list(PARAMS)
NREP = 4  # vector reports: R_a, R_o, R_i, dR_io (the rows of report_jac, 3 each)


# ---- generated C, through ctypes -------------------------------------------------

class CFunction:
    """A function of casadi-generated C, called through ctypes on numpy
    buffers: `f(out, *inputs)`, each array C-contiguous float64 in casadi's
    column-major layout (a mapped function's (rows x N) input is a numpy
    (N, rows) array)."""

    def __init__(self, lib, name, fun):
        ll = ctypes.c_longlong
        sz = [ll() for _ in range(4)]
        getattr(lib, name + "_work")(*[ctypes.byref(x) for x in sz])
        n_arg, n_res, n_iw, n_w = (max(int(x.value), 1) for x in sz)
        self.f = getattr(lib, name)
        self.f.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_int]
        self.arg = (ctypes.c_void_p * n_arg)()
        self.res = (ctypes.c_void_p * n_res)()
        self.iw = np.zeros(n_iw, dtype=np.int64)
        self.w = np.zeros(n_w)
        self.n_in = fun.n_in()
        self.out_size = fun.sparsity_out(0).numel()
        self.in_sizes = [fun.sparsity_in(i).numel() for i in range(self.n_in)]

    def __call__(self, out, *inputs):
        for i, x in enumerate(inputs):
            self.arg[i] = x.ctypes.data
        self.res[0] = out.ctypes.data
        self.f(self.arg, self.res, self.iw.ctypes.data, self.w.ctypes.data, 0)
        return out


class Generated:
    """The model's residual + Jacobian (`res`, 6 + 36 numbers) and matrices
    (`mat`: M, A2, C2, A1, B1 row-major, the 12 x 6 report Jacobian, dF/dF_x:
    258 numbers), generated as C with casadi's CodeGenerator, with mapped
    versions over the given batch sizes, compiled with gcc -O3."""

    def __init__(self, chart, maps, build):
        import casadi as ca
        t0 = time.perf_counter()
        be = CasadiBackend(chart)
        be.derive()
        qv, w, pv, r, J, M, A2, C2, A1, B1 = be.sym
        rowmajor = lambda *ms: ca.vertcat(*[ca.reshape(m.T, -1, 1) for m in ms])
        res = ca.Function(f"{chart}_res", [qv, w, pv], [ca.densify(rowmajor(r, J))], {"cse": True})
        mat = ca.Function(f"{chart}_mat", [qv, w, pv],
                          [ca.densify(rowmajor(M, A2, C2, A1, B1, be.report_jac, be.inputs["F_x"]))],
                          {"cse": True})
        funs = [res, mat] + [f.map(n) for f in (res, mat) for n in maps]
        t1 = time.perf_counter()
        cg = ca.CodeGenerator(f"ggg_{chart}.c")
        for f in funs:
            cg.add(f)
        cg.generate(build + os.sep)
        src = os.path.join(build, f"ggg_{chart}.c")
        so = os.path.join(build, f"ggg_{chart}.so")
        subprocess.run(["gcc", "-O3", "-shared", "-fPIC", src, "-o", so, "-lm"], check=True)
        t2 = time.perf_counter()
        lib = ctypes.CDLL(so)
        self.fn = {f.name(): CFunction(lib, f.name(), f) for f in funs}
        self.chart = chart
        self.derive_s, self.build_s = t1 - t0, t2 - t1
        self.nmat = mat.sparsity_out(0).numel()

    def res(self, q, w, p, out):
        return self.fn[f"{self.chart}_res"](out, q, w, p)

    def mat(self, q, w, p, out):
        return self.fn[f"{self.chart}_mat"](out, q, w, p)

    def res_map(self, n, Q, W, P, out):
        return self.fn[f"map{n}_{self.chart}_res"](out, Q, W, P)

    def mat_map(self, n, Q, W, P, out):
        return self.fn[f"map{n}_{self.chart}_mat"](out, Q, W, P)


def split_mats(mats):
    """(..., 258) -> M, A2, C2, A1, B1 (..., 6, 6), report Jacobian (..., 12, 6), B (..., 6)."""
    k = N * N
    five = [mats[..., i * k:(i + 1) * k].reshape(mats.shape[:-1] + (N, N)) for i in range(5)]
    rj = mats[..., 5 * k:5 * k + 3 * NREP * N].reshape(mats.shape[:-1] + (3 * NREP, N))
    b = mats[..., 5 * k + 3 * NREP * N:]
    return five, rj, b


def state_matrices(M, A2, C2, A1, B1):
    """The interleaved state matrices (docs/physics.md §4) of a stack."""
    n = M.shape[-1]
    S = np.concatenate([A2 + A1, C2 + B1], axis=-1)
    MS = np.linalg.solve(M, S)
    A = np.zeros(M.shape[:-2] + (2 * n, 2 * n))
    A[..., 0::2, 1::2] = np.eye(n)
    A[..., 1::2, 0::2] = MS[..., :, :n]
    A[..., 1::2, 1::2] = MS[..., :, n:]
    return A


def params(**over):
    p = dict(PARAMS)
    p.update(over)
    return np.array([p[k] for k in PNAMES])


def newton(gen, q, w, p, buf, tol=1e-12, maxit=50):
    """One equilibrium, Newton's method from q (as ggg_sweep.sweep)."""
    warr = np.array([w])
    for _ in range(maxit):
        out = gen.res(q, warr, p, buf)
        dq = np.linalg.solve(out[N:].reshape(N, N), -out[:N])
        q = q + dq
        if np.max(np.abs(dq)) <= tol * max(1e-4, np.max(np.abs(q))):
            return q, True
    return q, False


def write_csv(path, header, rows, fmt="%.17g"):
    np.savetxt(path, rows, fmt=fmt, delimiter=",", header=header, comments="")


# ---- campbell ----------------------------------------------------------------------

CAMPBELL = dict(frm=0.001, to=10.0, points=1000)
CHUNK = 128


def campbell_peer(gen, csv):
    """rotor campbell --model ggg --from 0.001 --to 10 --points 1000 --set Q=inf."""
    n = CAMPBELL["points"]
    frm, to = CAMPBELL["frm"], CAMPBELL["to"]
    spins = frm + (to - frm) * (np.arange(n) / (n - 1))
    ws = 2 * math.pi * spins
    p = params(Q=math.inf)
    buf = np.zeros(N + N * N)
    qs = np.zeros((n, N))
    q = np.array(START)
    fails = 0
    for k in range(n):
        if k >= 2:
            q = 2 * qs[k - 1] - qs[k - 2]
        elif k == 1:
            q = qs[0].copy()
        q, ok = newton(gen, q, ws[k], p, buf)
        fails += not ok
        qs[k] = q
    mats = gen.mat_map(n, qs, np.ascontiguousarray(ws), np.tile(p, (n, 1)), np.zeros((n, gen.nmat)))
    five, rj, _ = split_mats(mats)
    s, V = np.linalg.eig(state_matrices(*five))
    disp = rj @ V[:, 0::2, :]  # (n, 12, 2N): each report's x, y, z per mode
    x, y = disp[:, 0::3, :], disp[:, 1::3, :]
    pp = np.sum(np.abs(x + 1j * y) ** 2, axis=1)
    mm = np.sum(np.abs(x - 1j * y) ** 2, axis=1)
    weight = np.where(s.imag == 0, 1.0, pp / (pp + mm))
    rho = np.max(np.abs(s), axis=1)
    # tracking (rotor's cost): the first spin in ascending frequency, then a
    # linear assignment on (1 - MAC) + |s - s_pred| / rho, the MAC of the
    # report displacements in a kinetic-energy metric (W = L^T R^+, M = L L^T)
    # times the MAC of (1, s / rho). As in rotor, the metric is that of the
    # first spin of each chunk of 128 (rotor_sim::campbell::CHUNK), for both
    # spins compared.
    nu = s.imag / (2 * math.pi) + spins[:, None]
    first = np.arange(0, n, CHUNK)
    W = np.swapaxes(np.linalg.cholesky(five[0][first]), -1, -2) @ np.linalg.pinv(rj[first])
    W = np.repeat(W, CHUNK, axis=0)[:n]
    now = W @ disp                     # (n, N, 2N)
    before = W[1:] @ disp[:-1]         # the previous spin's modes in this spin's metric
    nrm = lambda t: t / np.linalg.norm(t, axis=1, keepdims=True)
    mac = np.abs(np.swapaxes(nrm(before).conj(), -1, -2) @ nrm(now[1:])) ** 2
    sig = s / rho[:, None]
    ratef = (np.abs(1 + sig[:-1, :, None].conj() * sig[1:, None, :]) ** 2
             / ((1 + np.abs(sig[:-1, :, None]) ** 2) * (1 + np.abs(sig[1:, None, :]) ** 2)))
    shape_cost = 1 - mac * ratef       # (n - 1, 2N, 2N): previous mode, this mode
    rmax = np.maximum(rho[:-1], rho[1:])
    order = np.empty(s.shape, dtype=np.int64)
    order[0] = np.argsort(nu[0], kind="stable")
    for k in range(1, n):
        prev = order[k - 1]
        sp = s[k - 1, prev]
        if k >= 2:
            sp = sp + (sp - s[k - 2, order[k - 2]]) * ((spins[k] - spins[k - 1]) / (spins[k - 1] - spins[k - 2]))
        cost = shape_cost[k - 1][prev] + np.abs(s[k][None, :] - sp[:, None]) / rmax[k - 1]
        _, col = linear_sum_assignment(cost)
        order[k] = col
    take = lambda a: np.take_along_axis(a, order, axis=1)
    nu, re, weight = take(nu), take(s.real), take(weight)
    if csv is None:
        return spins, nu, re, weight, fails
    m = 2 * N
    header = ",".join(["nu_s"] + [f"nu_{j}" for j in range(1, m + 1)] + [f"re_{j}" for j in range(1, m + 1)]
                      + [f"w_{j}" for j in range(1, m + 1)])
    write_csv(csv, header, np.column_stack([spins, nu, re, weight]))
    return spins, nu, re, weight, fails


def check_campbell(peer, ref_csv):
    spins, nu, re, weight, fails = peer
    ref = np.loadtxt(ref_csv, delimiter=",", skiprows=1)
    m = 2 * N
    rs, rnu, rre, rw = ref[:, 0], ref[:, 1:1 + m], ref[:, 1 + m:1 + 2 * m], ref[:, 1 + 2 * m:]
    assert len(rs) == len(spins) and np.allclose(rs, spins, rtol=1e-15, atol=0)
    # eigenvalues as sets (s = re + 2 pi i (nu - nu_s)), relative to max |s| at each spin
    s = re + 2j * math.pi * (nu - spins[:, None])
    rs_ = rre + 2j * math.pi * (rnu - rs[:, None])
    key = lambda z: np.lexsort((z.real, np.round(z.imag, 6)))
    worst_s = worst_w = 0.0
    same_order = 0
    for k in range(len(spins)):
        a, b = key(s[k]), key(rs_[k])
        sc = np.max(np.abs(rs_[k]))
        worst_s = max(worst_s, np.max(np.abs(s[k][a] - rs_[k][b])) / sc)
        worst_w = max(worst_w, np.max(np.abs(weight[k][a] - rw[k][b])))
        same_order += np.allclose(s[k], rs_[k], rtol=0, atol=1e-6 * sc)
    return (f"eigenvalues at all {len(spins)} spins vs rotor: worst {worst_s:.1e} of max|s| "
            f"({'ok' if worst_s <= 1e-6 else 'MISMATCH'}); lab weights worst abs diff {worst_w:.1e}; "
            f"tracked column order identical at {same_order}/{len(spins)} spins; "
            f"{fails} failed Newton solves"), worst_s <= 1e-6

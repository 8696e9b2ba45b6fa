#!/usr/bin/env python3
"""Three rotor commands, as users type them, against their best peers.

    pip install numpy scipy casadi control   # in a venv of its own: README.md
    python3 benches/peers/commands.py --rotor target/release/rotor [--reps 15]

prints a markdown table of rotor's time and the best peer's, measured in
one run on one core (the script pins itself to CPU 0 before numpy loads;
RAYON_NUM_THREADS = OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = MKL_NUM_THREADS
= 1, inherited by rotor):

- `campbell --model ggg --from 0.001 --to 10 --points 1000 --set Q=inf
  --csv c.csv --plot none`, against CasADi: the model of ggg_sweep.py
  (paper chart), its residual, Jacobian, five matrices, report Jacobian
  generated as C by casadi.CodeGenerator, compiled with gcc -O3 and called
  through ctypes; Newton's method batched over all spins from the model's
  start (or, the second variant, spin by spin from the previous two roots);
  all the state matrices at once, numpy's eig over the stack; lab weights
  from the report Jacobian; tracking by linear assignment (scipy) on rotor's
  cost: 1 - MAC of the report displacements in the kinetic-energy metric
  (times the MAC of (1, s/rho)) plus the distance to the extrapolated
  eigenvalue over the spectral radius.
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
        self.bind(out, *inputs)
        return self.call()

    def bind(self, out, *inputs):
        """Point the function at these buffers, for calls of `call()`."""
        for i, x in enumerate(inputs):
            self.arg[i] = x.ctypes.data
        self.res[0] = out.ctypes.data
        self._call = (self.arg, self.res, self.iw.ctypes.data, self.w.ctypes.data, 0)
        self._out = out

    def call(self):
        self.f(*self._call)
        return self._out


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
    qb, wb = np.array(q, dtype=float), np.array([w])
    f = gen.fn[f"{gen.chart}_res"]
    f.bind(buf, qb, wb, p)  # the buffers' addresses once, then calls
    r, J = buf[:N], buf[N:].reshape(N, N)
    for _ in range(maxit):
        qb[:] = q
        f.call()
        dq = np.linalg.solve(J, -r)
        q = q + dq
        if np.max(np.abs(dq)) <= tol * max(1e-4, np.max(np.abs(q))):
            return q, True
    return q, False


def batched_newton(gen, Q, W, P, tol=1e-12, maxit=50):
    """Newton's method at every point of a batch at once, from Q (n x N, updated
    in place): the generated C mapped over the batch, one stacked
    np.linalg.solve per iteration over the points not yet converged (the
    criterion of `newton`). Returns the number of points that did not converge."""
    n = len(Q)
    out = np.zeros((n, N + N * N))
    active = np.ones(n, dtype=bool)
    for _ in range(maxit):
        gen.res_map(n, Q, W, P, out)
        a = np.nonzero(active)[0]
        dq = np.linalg.solve(out[a, N:].reshape(-1, N, N), -out[a, :N, None])[:, :, 0]
        Q[a] += dq
        done = np.max(np.abs(dq), axis=1) <= tol * np.maximum(1e-4, np.max(np.abs(Q[a]), axis=1))
        active[a[done]] = False
        if not active.any():
            break
    return int(active.sum())


def write_csv(path, header, rows, fmt="%.17g"):
    np.savetxt(path, rows, fmt=fmt, delimiter=",", header=header, comments="")


# ---- campbell ----------------------------------------------------------------------

CAMPBELL = dict(frm=0.001, to=10.0, points=1000)
CHUNK = 128


def campbell_peer(gen, csv, continuation=False):
    """rotor campbell --model ggg --from 0.001 --to 10 --points 1000 --set Q=inf.

    The equilibria: by default Newton's method batched over all spins from
    the model's start (it lands on the branch that rotor's continuation
    follows at every one of these spins: the check compares every spin's
    eigenvalues); with `continuation`, spin by spin from the previous two
    roots, as ggg_sweep.sweep does (slower)."""
    n = CAMPBELL["points"]
    frm, to = CAMPBELL["frm"], CAMPBELL["to"]
    spins = frm + (to - frm) * (np.arange(n) / (n - 1))
    ws = 2 * math.pi * spins
    P = np.tile(params(Q=math.inf), (n, 1))
    if continuation:
        qs, fails = np.zeros((n, N)), 0
        q, buf = np.array(START), np.zeros(N + N * N)
        for k in range(n):
            if k >= 2:
                q = 2 * qs[k - 1] - qs[k - 2]
            elif k == 1:
                q = qs[0].copy()
            q, ok = newton(gen, q, ws[k], P[0], buf)
            fails += not ok
            qs[k] = q
    else:
        qs = np.tile(np.array(START), (n, 1))
        fails = batched_newton(gen, qs, ws, P)
    mats = gen.mat_map(n, qs, ws, P, np.zeros((n, gen.nmat)))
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


# ---- response ------------------------------------------------------------------------

RESPONSE = dict(spin=2.0, frm=0.001, to=10.0, points=100000)


def response_plant(gen):
    """The equilibrium of ggg-tilt at 2 Hz and its linear plant: M, G = C2 + B1,
    K = A2 + A1, B = dF/dF_x, C = d(dR_io)/dq."""
    w = 2 * math.pi * RESPONSE["spin"]
    p = params()
    q, ok = newton(gen, np.array(START), w, p, np.zeros(N + N * N))
    assert ok, "no equilibrium"
    (M, A2, C2, A1, B1), rj, b = split_mats(gen.mat(q, np.array([w]), p, np.zeros(gen.nmat)))
    return M, C2 + B1, A2 + A1, b, rj[9:12]


def response_freqs():
    """rotor's log spacing: exp of evenly spaced logs, the ends exact."""
    n, a, b = RESPONSE["points"], RESPONSE["frm"], RESPONSE["to"]
    f = np.exp(math.log(a) + (math.log(b) - math.log(a)) * (np.arange(n) / (n - 1)))
    f[0], f[-1] = a, b
    return f


def response_csv(csv, f, H):
    cols = [f]
    for j in range(H.shape[1]):
        h = H[:, j]
        cols += [np.abs(h), np.angle(h, deg=True), h.real, h.imag]
    header = ",".join(["f_hz"] + [f"{c}_{q}" for c in "xyz" for q in ("mag", "phase_deg", "re", "im")])
    write_csv(csv, header, np.column_stack(cols))


def response_numpy(gen, csv):
    """rotor response --model ggg-tilt --spin 2 --input F_x --output dR_io
    --from 0.001 --to 10 --points 100000: H(f) = C Z(2 pi f)^-1 B, one batched
    np.linalg.solve over the (N, 6, 6) complex dynamic stiffness."""
    M, G, K, B, C = response_plant(gen)
    f = response_freqs()
    om = (2 * math.pi * f)[:, None, None]
    Z = -(om * om) * M - 1j * om * G - K
    x = np.linalg.solve(Z, np.broadcast_to(B[:, None], (len(f), N, 1)))
    H = (x[:, :, 0] @ C.T)
    if csv is not None:
        response_csv(csv, f, H)
    return f, H


def response_control(gen, csv):
    """The same with python-control: the 12-state model (docs/physics.md §9)
    and control.frequency_response over the same frequencies."""
    import control
    M, G, K, B, C = response_plant(gen)
    A = state_matrices(M, K, G, np.zeros_like(M), np.zeros_like(M))
    Bx = np.zeros((2 * N, 1))
    Bx[1::2, 0] = np.linalg.solve(M, B)
    Cx = np.zeros((3, 2 * N))
    Cx[:, 0::2] = C
    f = response_freqs()
    resp = control.frequency_response(control.ss(A, Bx, Cx, 0), 2 * math.pi * f)
    H = np.asarray(resp.complex)[:, 0, :].T
    if csv is not None:
        response_csv(csv, f, H)
    return f, H


def check_response(peer, ref_csv):
    f, H = peer
    ref = np.loadtxt(ref_csv, delimiter=",", skiprows=1)
    assert len(ref) == len(f)
    df = np.max(np.abs(ref[:, 0] / f - 1))
    Href = ref[:, 3::4] + 1j * ref[:, 4::4]
    # each component relative to its largest value, and at each frequency
    # relative to the response's norm there
    rel = np.max(np.abs(H - Href) / np.linalg.norm(Href, axis=1, keepdims=True))
    ok = rel <= 1e-9 and df <= 1e-14
    return (f"H at all {len(f)} frequencies vs rotor: worst |dH|/|H| {rel:.1e} "
            f"({'ok' if ok else 'MISMATCH'}); frequencies within {df:.1e}"), ok


# ---- scan ------------------------------------------------------------------------------

SCAN = dict(spin=2.0, axes=(("Lambda", 1.0, 4.0, 100), ("dL", -0.2, 0.0, 100)))


def scan_grid():
    (n1, a1, b1, k1), (n2, a2, b2, k2) = SCAN["axes"]
    g1 = a1 + (b1 - a1) * (np.arange(k1) / (k1 - 1))
    g2 = a2 + (b2 - a2) * (np.arange(k2) / (k2 - 1))
    return np.repeat(g1, k2), np.tile(g2, k1)  # the last axis fastest


def scan_peer(gen, csv):
    """rotor scan --model ggg --grid Lambda=1:4:100 --grid dL=-0.2:0:100
    --spin 2 --analysis modes: every point's equilibrium by Newton's method
    from the model's start, batched over the grid (the generated C mapped
    over the 10,000 points, one stacked np.linalg.solve per iteration), the
    matrices at all points at once, np.linalg.eigvals over the stack, the
    signed non-rotating frequencies in ascending order with their Re s."""
    lam, dl = scan_grid()
    n = len(lam)
    P = np.tile(params(), (n, 1))
    P[:, PNAMES.index("Lambda")] = lam
    P[:, PNAMES.index("dL")] = dl
    w = 2 * math.pi * SCAN["spin"]
    W = np.full(n, w)
    Q = np.tile(np.array(START), (n, 1))
    fails = batched_newton(gen, Q, W, P)
    mats = gen.mat_map(n, Q, W, P, np.zeros((n, gen.nmat)))
    five, _, _ = split_mats(mats)
    s = np.linalg.eigvals(state_matrices(*five))
    nu = s.imag / (2 * math.pi) + SCAN["spin"]
    order = np.argsort(nu, axis=1, kind="stable")
    nu = np.take_along_axis(nu, order, axis=1)
    re = np.take_along_axis(s.real, order, axis=1)
    if csv is not None:
        m = 2 * N
        grid = ";".join(f"{a}={b:g}:{c:g}:{d}" for a, b, c, d in SCAN["axes"])
        header = (f"# peer scan: model=ggg analysis=modes spin_hz={SCAN['spin']:g} grid={grid} "
                  f"points={n}\n# shard 1/1: indices 0..{n}\n"
                  + ",".join(["index", "Lambda", "dL"] + [f"nu_{j}" for j in range(1, m + 1)]
                             + [f"re_{j}" for j in range(1, m + 1)] + ["status"]))
        fmt = "%d," + ",".join(["%.17g"] * (2 + 2 * m)) + ",ok"
        write_csv(csv, header, np.column_stack([np.arange(n), lam, dl, nu, re]), fmt=fmt)
    return lam, dl, nu, re, fails


def check_scan(peer, ref_csv):
    lam, dl, nu, re, fails = peer
    ref = np.loadtxt(ref_csv, delimiter=",", skiprows=3, usecols=range(3 + 4 * N))
    m = 2 * N
    assert len(ref) == len(lam) and np.array_equal(ref[:, 0], np.arange(len(lam)))
    dg = max(np.max(np.abs(ref[:, 1] - lam)), np.max(np.abs(ref[:, 2] - dl)))
    rnu, rre = ref[:, 3:3 + m], ref[:, 3 + m:3 + 2 * m]
    dnu = np.max(np.abs(nu - rnu) / np.max(np.abs(rnu), axis=1, keepdims=True))
    dre = np.max(np.abs(re - rre) / np.max(np.abs(rre), axis=1, keepdims=True))
    ok = dnu <= 1e-6 and dre <= 1e-6 and fails == 0 and dg <= 1e-15
    return (f"frequencies at all {len(lam)} points vs rotor: worst {dnu:.1e} of max|nu|, growth "
            f"rates worst {dre:.1e} of max|Re s| ({'ok' if ok else 'MISMATCH'}); grid within {dg:.0e}; "
            f"{fails} failed Newton solves"), ok


# ---- the measurement -------------------------------------------------------------------

ROWS = [
    dict(key="campbell", goal=3,
         cmd="campbell --model ggg --from 0.001 --to 10 --points 1000 --set Q=inf --csv c.csv --plot none",
         two="campbell --model ggg --from 0.001 --to 10 --points 2 --set Q=inf --csv c2.csv --plot none",
         csv="c.csv"),
    dict(key="response", goal=10,
         cmd="response --model ggg-tilt --spin 2 --input F_x --output dR_io --from 0.001 --to 10 "
             "--points 100000 --csv r.csv",
         two="response --model ggg-tilt --spin 2 --input F_x --output dR_io --from 0.001 --to 10 "
             "--points 2 --csv r2.csv",
         csv="r.csv"),
    dict(key="scan", goal=3,
         cmd="scan --model ggg --grid Lambda=1:4:100 --grid dL=-0.2:0:100 --spin 2 --analysis modes --csv s.csv",
         two="scan --model ggg --grid Lambda=1:4:2 --grid dL=-0.2 --spin 2 --analysis modes --csv s2.csv",
         csv="s.csv"),
]


def run_rotor(rotor, args):
    t0 = time.perf_counter()
    subprocess.run([rotor] + args.split(), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def timed(fn, *a):
    t0 = time.perf_counter()
    r = fn(*a)
    return time.perf_counter() - t0, r


def machine():
    cpu = "?"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    import importlib.metadata as md
    vers = [f"python {platform.python_version()}"]
    for pkg in ("numpy", "scipy", "casadi", "control", "slycot"):
        try:
            vers.append(f"{pkg} {md.version(pkg)}")
        except md.PackageNotFoundError:
            vers.append(f"{pkg} absent")
    gcc = subprocess.run(["gcc", "-dumpfullversion"], capture_output=True, text=True).stdout.strip()
    vers.append(f"gcc {gcc}")
    return cpu, os.cpu_count(), ", ".join(vers)


def ms(x):
    return f"{x * 1e3:.0f}" if x >= 0.01 else f"{x * 1e3:.1f}"


def spread(xs):
    return f"{ms(min(xs))}–{ms(max(xs))}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotor", default=os.path.join(os.path.dirname(__file__), "..", "..", "target",
                                                    "release", "rotor"),
                    help="the rotor binary (default: target/release/rotor)")
    ap.add_argument("--reps", type=int, default=15, help="repetitions (medians are reported)")
    ap.add_argument("--only", action="append", choices=[r["key"] for r in ROWS],
                    help="measure only this command (repeatable)")
    ap.add_argument("--workdir", help="where the CSV files and the generated C go (default: a temporary directory)")
    args = ap.parse_args()
    rotor = os.path.abspath(args.rotor)
    rows = [r for r in ROWS if not args.only or r["key"] in args.only]
    work = os.path.abspath(args.workdir or tempfile.mkdtemp(prefix="rotor-peers-"))
    os.makedirs(work, exist_ok=True)
    os.chdir(work)
    cpu, ncpu, vers = machine()
    print(f"machine: {cpu}, {ncpu} cores; pinned to CPU {sorted(os.sched_getaffinity(0))}, "
          + ", ".join(f"{k}={v}" for k, v in _PIN.items()))
    print(f"versions: {vers}; rotor: {rotor}")
    print(f"work directory: {work}")

    # Code generation and gcc, once per model (not timed).
    keys = {r["key"] for r in rows}
    maps = ([CAMPBELL["points"]] if "campbell" in keys else []) + (
        [len(scan_grid()[0])] if "scan" in keys else [])
    paper = Generated("paper", maps, work) if maps else None
    tilt = Generated("tilt", [], work) if "response" in keys else None
    for g in (paper, tilt):
        if g:
            print(f"generated C ({g.chart} chart): CasADi derivation {g.derive_s:.2f} s, "
                  f"CodeGenerator + gcc -O3 {g.build_s:.2f} s (not timed)")

    peers = {
        "campbell": [("CasADi (generated C + numpy eig, tracking by MAC)",
                      lambda csv: campbell_peer(paper, csv)),
                     ("the same, Newton continued spin by spin",
                      lambda csv: campbell_peer(paper, csv, continuation=True))],
        "response": [("numpy batched solve", lambda csv: response_numpy(tilt, csv)),
                      ("python-control frequency_response", lambda csv: response_control(tilt, csv))],
        "scan": [("CasADi (generated C + batched eig)", lambda csv: scan_peer(paper, csv))],
    }
    peer_csv = {"campbell": "c_peer.csv", "response": "r_peer.csv", "scan": "s_peer.csv"}

    # Checks: rotor's CSV against each peer's result (and the peer's own CSV).
    print("\nchecks:")
    all_ok = True
    for r in rows:
        run_rotor(rotor, r["cmd"])
        for name, fn in peers[r["key"]]:
            res = fn(peer_csv[r["key"]])
            if r["key"] == "campbell":
                msg, ok = check_campbell(res, r["csv"])
            elif r["key"] == "response":
                msg, ok = check_response(res, r["csv"])
            else:
                msg, ok = check_scan(res, r["csv"])
            all_ok &= bool(ok)
            print(f"- {r['key']}, {name}: {msg}")

    # Timing: every repetition runs each command's rotor (full, 2 points)
    # and peers (with and without output), in alternating order.
    t = {r["key"]: {"full": [], "two": [], **{n: ([], []) for n, _ in peers[r["key"]]}} for r in rows}
    for rep in range(args.reps):
        for r in rows:
            k = r["key"]
            jobs = [("full", None), ("two", None)] + [(n, fn) for n, fn in peers[k]]
            if rep % 2:
                jobs.reverse()
            for name, fn in jobs:
                if fn is None:
                    t[k][name].append(run_rotor(rotor, r["cmd" if name == "full" else "two"]))
                else:
                    t[k][name][0].append(timed(fn, peer_csv[k])[0])
                    t[k][name][1].append(timed(fn, None)[0])
        print(f"repetition {rep + 1}/{args.reps} done", file=sys.stderr, flush=True)

    med = statistics.median
    print(f"\n{args.reps} repetitions, medians (min–max in parentheses), wall clock, one core. "
          "Ratios: the peer's median over rotor's (full less 2 points); a peer's time without "
          "output is set against rotor's with output.\n")
    print("| command, as a user types it | rotor | best peer, same run | ratio | goal |")
    print("|---|---|---|---|---|")
    detail = []
    for r in rows:
        k = r["key"]
        full, two = t[k]["full"], t[k]["two"]
        net = med(full) - med(two)
        best = min(peers[k], key=lambda p: med(t[k][p[0]][0]))[0]
        bw, bn = t[k][best]
        ratio = med(bw) / net
        print(f"| `{r['cmd']}` | {ms(net)} ms ({ms(med(full))} less {ms(med(two))} at 2 points) | "
              f"{best}: {ms(med(bw))} ms ({ms(med(bn))} without output) | {ratio:.1f}× | ≥ {r['goal']}× "
              f"{'met' if ratio >= r['goal'] else 'not met'} |")
        detail.append(f"- {k}: rotor full {ms(med(full))} ms ({spread(full)}), 2 points {ms(med(two))} ms "
                      f"({spread(two)})")
        for name, _ in peers[k]:
            w_, n_ = t[k][name]
            detail.append(f"- {k}: {name}: with output {ms(med(w_))} ms ({spread(w_)}), "
                          f"without output {ms(med(n_))} ms ({spread(n_)}); ratio to rotor "
                          f"{med(w_) / net:.1f}× with output, {med(n_) / net:.1f}× without")
    print("\n" + "\n".join(detail))
    if not all_ok:
        print("\nSOME CHECKS FAILED (see above)")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())

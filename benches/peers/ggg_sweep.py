#!/usr/bin/env python3
"""The GGG Campbell sweep of `cargo bench --bench campbell`, with other tools.

The model is `models/ggg.rotor` (the paper's angles, default parameters,
Q = 510, s_cor = -1), written here once, in vector form, over a small set of
primitives that each backend provides. Each backend then

1. derives, from L = T - U, the dissipation D_R and the generalized forces,
   the equilibrium residual r = dL/dq + F at zero rates with its Jacobian,
   and the five matrices M, A2, C2 = C - C^T, A1, B1 (docs/physics.md §4);
2. compiles them to numerical functions with common-subexpression
   elimination;
3. runs the sweep: 1000 spins over 0.01-10 Hz, each equilibrium by Newton's
   method from the previous two roots (linear extrapolation), the five
   matrices there, the interleaved 12 x 12 state matrix, its eigenvalues
   and eigenvectors (numpy), and a tracking of the eigenvalues from spin to
   spin (linear assignment on a distance and MAC cost, scipy).

This sweep does less than rotor's: no line search or branch choice in
Newton, no residual checks of the eigenpairs, no whirl direction, no energy
metric in the tracking. Its times are a lower bound for what the same
analysis costs with these tools.

Backends: sympy (lambdify to numpy, cse=True), SymEngine (Lambdify, cse=True,
LLVM if the wheel has it), CasADi (SX, its virtual machine). python-control
applies only to the linear-systems step: `control.ss(A, B, C, D).poles()`
over the same 1000 state matrices, timed against numpy's eig.

    pip install numpy scipy sympy symengine casadi control
    python3 benches/peers/ggg_sweep.py [--rotor target/release/rotor] [--skip sympy]

With --rotor, the eigenvalues at 2 Hz are checked against
`rotor modes --model ggg --spin 2 --json` (relative 1e-6).
"""

import argparse
import json
import math
import platform
import subprocess
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

N = 6
COORDS = ["theta_a", "phi_a", "theta_o", "phi_o", "theta_i", "phi_i"]
PARAMS = {
    "m_a": 300.0, "R_aI": 3.3, "R_aE": 3.5, "L_a": 19.0, "dL": -0.1353,
    "m_o": 10000.0, "R_oI": 12.1, "R_oE": 13.1, "R_oH": 29.8,
    "m_i": 10000.0, "R_iI": 8.0, "R_iE": 10.9, "R_iH": 21.0, "L_i": 4.5,
    "l": 0.5, "K_o": 1e6, "K_i": 1e6, "K_c": 1e6, "Lambda": 2.6,
    "eps": 2e-3, "g": 981.0, "Q": 510.0, "Gamma_NR": 0.0, "s_cor": -1.0,
    "F_x": 0.0, "F_y": 0.0,
}
POINTS = 1000
SPINS = [0.01 + (10.0 - 0.01) * k / (POINTS - 1) for k in range(POINTS)]
START = [1e-4, 0.0, 1e-4, 0.0, 1e-4, 0.0]


# ---- the model, over a backend's primitives ---------------------------------

def model(sin, cos, q, w, p, chart="paper", sqrt=None):
    """Beam unit vectors, centres of mass and derived parameters.

    chart "paper" is models/ggg.rotor (each beam's polar angle and azimuth),
    "tilt" is models/ggg-tilt.rotor (the horizontal components x, y of each
    beam's unit vector; needs `sqrt`).
    """
    th, ph = q[0::2], q[1::2]

    def vec(a, b, c):
        return [a, b, c]

    def add(*vs):
        return [sum(v[i] for v in vs) for i in range(3)]

    def scale(s, v):
        return [s * x for x in v]

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    def norm2(a):
        return dot(a, a)

    if chart == "paper":
        lhat = [vec(sin(t) * cos(f), sin(t) * sin(f), -cos(t)) for t, f in zip(th, ph)]
    else:
        lhat = [vec(x, y, -sqrt(1 - x ** 2 - y ** 2)) for x, y in zip(th, ph)]
    la, lo_, li = lhat
    P = p
    R_aH = 2 * P["L_a"] + P["dL"]
    L_o = 2 * P["L_a"] + P["L_i"] + P["dL"]
    K = P["K_c"] * (P["l"] / P["L_a"]) ** 2
    X, Y, Z = vec(1, 0, 0), vec(0, 1, 0), vec(0, 0, 1)
    om = scale(w, Z)
    epsv = scale(P["eps"], X)
    R_a = add(epsv, scale(-0.5 * P["dL"], la))
    R_o = add(epsv, scale(-(P["L_a"] + P["dL"]), la), scale(L_o, lo_))
    R_i = add(epsv, scale(P["L_a"], la), scale(P["L_i"], li))
    return dict(la=la, lo=lo_, li=li, R=(R_a, R_o, R_i), om=om, X=X, Y=Y, Z=Z,
                K=K, L_o=L_o, R_aH=R_aH, th=th, ph=ph,
                ops=(dot, cross, norm2, add, scale))


def lagrangian(sin, cos, q, qd, w, p, dt, chart="paper", sqrt=None):
    """(L, D_R without its factor 1/(Q|w|), the force F_i on the inner
    cylinder, its point R_i, the vector reports {name: vector})."""
    m = model(sin, cos, q, w, p, chart, sqrt)
    dot, cross, norm2, add, scale = m["ops"]
    P = p
    R_a, R_o, R_i = m["R"]
    V = [dt(R) for R in (R_a, R_o, R_i)]
    ms = (P["m_a"], P["m_o"], P["m_i"])
    ri = ((P["R_aI"], P["R_aE"], m["R_aH"]), (P["R_oI"], P["R_oE"], P["R_oH"]),
          (P["R_iI"], P["R_iE"], P["R_iH"]))
    Ix = [mm * (3 * a ** 2 + 3 * b ** 2 + h ** 2) / 12 for mm, (a, b, h) in zip(ms, ri)]
    Iz = [mm * (a ** 2 + b ** 2) / 2 for mm, (a, b, h) in zip(ms, ri)]
    om, X, Y, Z = m["om"], m["X"], m["Y"], m["Z"]
    th, ph = m["th"], m["ph"]
    dth, dph = qd[0::2], qd[1::2]
    Rs = (R_a, R_o, R_i)
    lh = (m["la"], m["lo"], m["li"])
    if chart == "paper":
        # theta-dot^2 + sin^2(theta) phi-dot^2, phi-dot sin^2(theta), cos, sin^2
        rot2 = [dp ** 2 * sin(t) ** 2 + dtt ** 2 for t, dp, dtt in zip(th, dph, dth)]
        spin = [w * dp * sin(t) ** 2 for dp, t in zip(dph, th)]
        cs = [cos(t) for t in th]
        s2 = [sin(t) ** 2 for t in th]
    else:
        # the same through the unit vectors: |dL/dt|^2, omega . (L x dL/dt),
        # -L . Z, |L x Z|^2
        rot2 = [norm2(dt(L)) for L in lh]
        spin = [dot(om, cross(L, dt(L))) for L in lh]
        cs = [-dot(L, Z) for L in lh]
        s2 = [norm2(cross(L, Z)) for L in lh]
    T_kin = 0.5 * sum(mm * norm2(v) for mm, v in zip(ms, V)) + 0.5 * sum(
        I * r2 for I, r2 in zip(Ix, rot2))
    T_cor = sum(mm * dot(v, cross(om, R)) for mm, v, R in zip(ms, V, Rs)) + sum(
        I * sp for I, sp in zip(Ix, spin))
    U_g = P["g"] * sum(mm * dot(R, Z) for mm, R in zip(ms, Rs))
    la, lo_, li = m["la"], m["lo"], m["li"]
    K, l = m["K"], P["l"]
    U_el = (0.5 * P["K_o"] * l ** 2 * norm2(cross(la, lo_)) + 0.5 * P["K_i"] * l ** 2
            * norm2(cross(la, li)) + 0.5 * P["L_a"] ** 2
            * (K * dot(la, X) ** 2 + P["Lambda"] * K * dot(la, Y) ** 2))
    mUcor = -P["s_cor"] * w ** 2 * sum(I * c for I, c in zip(Iz, cs))
    mUc = -0.5 * sum(mm * norm2(cross(om, R)) for mm, R in zip(ms, Rs)) - 0.5 * w ** 2 * sum(
        a * sn + b * c ** 2 for a, b, sn, c in zip(Ix, Iz, s2, cs))
    # U = U_g + U_el - U_Cor - U_c, and mUcor, mUc are -U_Cor and -U_c.
    L = T_kin + T_cor - (U_g + U_el + mUcor + mUc)
    # D_R = U_el(rates) / (Q |w|): the rates of the bending vectors.
    D = (0.5 * P["K_o"] * l ** 2 * norm2(dt(cross(la, lo_)))
         + 0.5 * P["K_i"] * l ** 2 * norm2(dt(cross(la, li)))
         + 0.5 * P["L_a"] ** 2 * (K * dt([dot(la, X)])[0] ** 2
                                  + P["Lambda"] * K * dt([dot(la, Y)])[0] ** 2))
    F_nr = scale(-P["Gamma_NR"], add(V[2], cross(om, R_i)))
    F_ext = [P["F_x"], P["F_y"], 0]
    F_i = add(F_nr, F_ext)
    reports = {"R_a": R_a, "R_o": R_o, "R_i": R_i, "dR_io": add(R_i, scale(-1, R_o))}
    return L, D, F_i, R_i, reports


# ---- backends ------------------------------------------------------------------

class SymBackend:
    """sympy or SymEngine: scalar symbols, `diff`, Lambdify."""

    def __init__(self, name):
        self.name = name
        if name == "sympy":
            import sympy as sp
            self.sp = sp
        else:
            import symengine as sp
            self.sp = sp

    def derive(self):
        sp = self.sp
        q = [sp.Symbol(c) for c in COORDS]
        qd = [sp.Symbol("d" + c) for c in COORDS]
        w = sp.Symbol("w")
        p = {k: sp.Symbol(k) for k in PARAMS}

        def dt(v):
            return [sum(sp.diff(sp.sympify(x), a) * b for a, b in zip(q, qd)) for x in v]

        L, D, F_i, R_i, _ = lagrangian(sp.sin, sp.cos, q, qd, w, p, dt)
        zero = {b: 0 for b in qd}
        L0 = L.subs(zero)
        # Generalized force of F_i at R_i: F . dR_i/dq_j.
        dR = [[sp.diff(R_i[k], a) for k in range(3)] for a in q]
        F = [sum(F_i[k] * dR[j][k] for k in range(3)) for j in range(N)]
        F0 = [f.subs(zero) for f in F]
        r = [sp.diff(L0, a) + f for a, f in zip(q, F0)]
        J = [[sp.diff(rj, a) for a in q] for rj in r]
        dLdqd = [sp.diff(L, b) for b in qd]
        M = [[sp.diff(x, b).subs(zero) for b in qd] for x in dLdqd]
        A2 = [[sp.diff(sp.diff(L0, a), b) for b in q] for a in q]
        P1 = [x.subs(zero) for x in dLdqd]
        C = [[sp.diff(P1[k], q[j]) for k in range(N)] for j in range(N)]
        C2 = [[C[j][k] - C[k][j] for k in range(N)] for j in range(N)]
        rq = 1 / (p["Q"] * w)  # w > 0 over the sweep
        dDdqd = [sp.diff(D, b) for b in qd]
        B1 = [[(-rq * sp.diff(x, b) + sp.diff(F[j], b)).subs(zero) for b in qd]
              for j, x in enumerate(dDdqd)]
        A1 = [[sp.diff(f, a) for a in q] for f in F0]
        args = q + [w] + [p[k] for k in PARAMS]
        flat = lambda mats: [x for mm in mats for row in mm for x in row]
        self.out_res = r + [x for row in J for x in row]
        self.out_mat = flat([M, A2, C2, A1, B1])
        self.args = args

    def compile(self):
        sp = self.sp
        if self.name == "sympy":
            f1 = sp.lambdify(self.args, self.out_res, "numpy", cse=True)
            f2 = sp.lambdify(self.args, self.out_mat, "numpy", cse=True)
            self.res = lambda x: np.array(f1(*x), dtype=float)
            self.mat = lambda x: np.array(f2(*x), dtype=float)
            self.variant = "lambdify(numpy, cse=True)"
        else:
            try:
                f1 = sp.Lambdify(self.args, self.out_res, cse=True, backend="llvm")
                f2 = sp.Lambdify(self.args, self.out_mat, cse=True, backend="llvm")
                self.variant = "Lambdify(cse=True, backend=llvm)"
            except (RuntimeError, ValueError, TypeError):
                f1 = sp.Lambdify(self.args, self.out_res, cse=True)
                f2 = sp.Lambdify(self.args, self.out_mat, cse=True)
                self.variant = "Lambdify(cse=True)"
            self.res = lambda x: np.asarray(f1(x), dtype=float).ravel()
            self.mat = lambda x: np.asarray(f2(x), dtype=float).ravel()


class CasadiBackend:
    """CasADi SX. `chart` as in `model`; `derive` also keeps the Jacobian of
    the vector reports (R_a, R_o, R_i, dR_io; 12 x N) and the input
    vectors dF/du of F_x, F_y at rest (N each), for benches/peers/commands.py."""
    name = "casadi"

    def __init__(self, chart="paper"):
        self.chart = chart

    def derive(self):
        import casadi as ca
        self.ca = ca
        qv = ca.SX.sym("q", N)
        qdv = ca.SX.sym("qd", N)
        w = ca.SX.sym("w")
        pv = ca.SX.sym("p", len(PARAMS))
        q = [qv[j] for j in range(N)]
        qd = [qdv[j] for j in range(N)]
        p = {k: pv[i] for i, k in enumerate(PARAMS)}

        def dt(v):
            return [ca.dot(ca.gradient(ca.SX(x), qv), qdv) for x in v]

        L, D, F_i, R_i, reports = lagrangian(ca.sin, ca.cos, q, qd, w, p, dt, self.chart, ca.sqrt)
        zeros = ca.SX.zeros(N)
        Ri = ca.vertcat(*R_i)
        Fi = ca.vertcat(*F_i)
        F = ca.mtimes(ca.jacobian(Ri, qv).T, Fi)
        L0 = ca.substitute(L, qdv, zeros)
        F0 = ca.substitute(F, qdv, zeros)
        r = ca.gradient(L0, qv) + F0
        J = ca.jacobian(r, qv)
        dLdqd = ca.gradient(L, qdv)
        M = ca.substitute(ca.jacobian(dLdqd, qdv), qdv, zeros)
        A2 = ca.hessian(L0, qv)[0]
        P1 = ca.substitute(dLdqd, qdv, zeros)
        C = ca.jacobian(P1, qv).T
        C2 = C - C.T
        rq = 1 / (p["Q"] * w)
        B1 = ca.substitute(-rq * ca.hessian(D, qdv)[0] + ca.jacobian(F, qdv), qdv, zeros)
        A1 = ca.jacobian(F0, qv)
        self.sym = (qv, w, pv, r, J, M, A2, C2, A1, B1)
        names = list(PARAMS)
        self.report_jac = ca.jacobian(ca.vertcat(*[x for v in reports.values() for x in v]), qv)
        self.inputs = {u: ca.jacobian(F0, pv[names.index(u)]) for u in ("F_x", "F_y")}

    def compile(self):
        ca = self.ca
        qv, w, pv, r, J, M, A2, C2, A1, B1 = self.sym
        flat = lambda *ms: ca.vertcat(*[ca.reshape(m.T, -1, 1) for m in ms])
        f1 = ca.Function("res", [qv, w, pv], [ca.vertcat(r, ca.reshape(J.T, -1, 1))],
                         {"cse": True})
        f2 = ca.Function("mat", [qv, w, pv], [flat(M, A2, C2, A1, B1)], {"cse": True})
        self.res = lambda x: f1(x[:N], x[N], x[N + 1:]).full().ravel()
        self.mat = lambda x: f2(x[:N], x[N], x[N + 1:]).full().ravel()
        self.variant = "SX Function (virtual machine, cse)"


# ---- the sweep -------------------------------------------------------------------

def state_matrix(mats):
    M, A2, C2, A1, B1 = (mats[k * N * N:(k + 1) * N * N].reshape(N, N) for k in range(5))
    S = np.hstack([A2 + A1, C2 + B1])
    MS = np.linalg.solve(M, S)
    A = np.zeros((2 * N, 2 * N))
    for j in range(N):
        A[2 * j, 2 * j + 1] = 1.0
        for k in range(N):
            A[2 * j + 1, 2 * k] = MS[j, k]
            A[2 * j + 1, 2 * k + 1] = MS[j, N + k]
    return A


def sweep(be, times):
    pvals = [PARAMS[k] for k in PARAMS]
    qs, states, evs, fails = [], [], [], 0
    q = np.array(START)
    t_newton = t_mat = t_eig = t_track = 0.0
    prev = None
    tracked = []
    for k, nu in enumerate(SPINS):
        w = 2 * math.pi * nu
        t0 = time.perf_counter()
        if len(qs) >= 2:
            q = 2 * qs[-1] - qs[-2]
        elif qs:
            q = qs[-1].copy()
        ok = False
        for _ in range(50):
            out = be.res(np.concatenate([q, [w], pvals]))
            r, J = out[:N], out[N:].reshape(N, N)
            dq = np.linalg.solve(J, -r)
            q = q + dq
            if np.max(np.abs(dq)) <= 1e-12 * max(1e-4, np.max(np.abs(q))):
                ok = True
                break
        fails += not ok
        qs.append(q)
        t1 = time.perf_counter()
        A = state_matrix(be.mat(np.concatenate([q, [w], pvals])))
        t2 = time.perf_counter()
        s, V = np.linalg.eig(A)
        t3 = time.perf_counter()
        pos = V[0::2, :]
        pos = pos / np.linalg.norm(pos, axis=0)
        if prev is not None:
            ps, pp = prev
            mac = np.abs(pp.conj().T @ pos) ** 2
            cost = (1 - mac) + np.abs(ps[:, None] - s[None, :]) / (1 + np.abs(ps[:, None]))
            _, col = linear_sum_assignment(cost)
            s, pos = s[col], pos[:, col]
        prev = (s, pos)
        tracked.append(s)
        t4 = time.perf_counter()
        states.append(A)
        t_newton += t1 - t0
        t_mat += t2 - t1
        t_eig += t3 - t2
        t_track += t4 - t3
    times.update(newton=t_newton, matrices=t_mat, eig=t_eig, tracking=t_track,
                 total=t_newton + t_mat + t_eig + t_track, failures=fails)
    return states, tracked, qs


def check_against_rotor(rotor, states, tol=1e-6):
    k = min(range(POINTS), key=lambda i: abs(SPINS[i] - 2.0))
    spin = SPINS[k]
    out = subprocess.run([rotor, "modes", "--model", "ggg", "--spin", repr(spin), "--json"],
                         capture_output=True, text=True, check=True)
    ref = sorted((complex(m["re"], m["freq_rot_hz"] * 2 * math.pi)
                  for m in json.loads(out.stdout)["modes"]),
                 key=lambda z: (round(z.imag, 6), z.real))
    got = sorted(np.linalg.eigvals(states[k]), key=lambda z: (round(z.imag, 6), z.real))
    scale = max(abs(z) for z in ref)
    worst = max(abs(a - b) for a, b in zip(got, ref)) / scale
    return spin, worst, worst <= tol


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotor", help="path of the rotor binary, to check the eigenvalues at 2 Hz")
    ap.add_argument("--skip", action="append", default=[], help="a backend to skip")
    ap.add_argument("--repeat", type=int, default=3, help="sweeps per backend (the minimum is reported)")
    args = ap.parse_args()

    import importlib.metadata as md
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    rows = []
    for name in ["sympy", "symengine", "casadi"]:
        if name in args.skip:
            continue
        be = CasadiBackend() if name == "casadi" else SymBackend(name)
        t0 = time.perf_counter()
        be.derive()
        t1 = time.perf_counter()
        be.compile()
        t2 = time.perf_counter()
        best = None
        for _ in range(args.repeat):
            times = {}
            c0 = time.process_time()
            states, _, _ = sweep(be, times)
            times["cpu"] = time.process_time() - c0
            if best is None or times["total"] < best["total"]:
                best = times
        check = ""
        if args.rotor:
            spin, worst, ok = check_against_rotor(args.rotor, states)
            check = f"eigenvalues at {spin:.4f} Hz vs rotor: {worst:.1e} {'ok' if ok else 'MISMATCH'}"
        ver = md.version(name)
        rows.append((f"{name} {ver}", be.variant, t1 - t0, t2 - t1, best, check))
        print(f"{name} {ver}: derive {t1 - t0:.3f} s, compile {t2 - t1:.3f} s, "
              f"sweep {best['total'] * 1e3:.1f} ms ({best['cpu'] * 1e3:.1f} ms CPU), "
              f"{best['failures']} failed Newton solves. {check}", flush=True)

    # python-control: the eigenvalue step only, on the same state matrices.
    try:
        import control
        z = np.zeros((2 * N, 1))
        t0 = time.perf_counter()
        for A in states:
            control.ss(A, z, z.T, 0).poles()
        t_ctl = time.perf_counter() - t0
        t0 = time.perf_counter()
        for A in states:
            np.linalg.eigvals(A)
        t_np = time.perf_counter() - t0
        rows.append((f"control {md.version('control')}", "ss(A, B, C, D).poles(), eigenvalues only",
                     None, None, {"eig": t_ctl, "numpy": t_np}, ""))
        print(f"python-control: poles of 1000 state matrices {t_ctl * 1e3:.1f} ms "
              f"(numpy eigvals alone {t_np * 1e3:.1f} ms)")
    except ImportError:
        pass

    print()
    print("Wall-clock times, except the CPU column (process time of the whole sweep).")
    print("| tool | variant | derive (s) | compile (s) | sweep, 1000 spins (ms) | CPU (ms) | Newton | matrices + state matrix | eig | tracking |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, variant, td, tc, t, _ in rows:
        if td is None:
            print(f"| {name} | {variant} | — | — | — | — | — | — | {t['eig'] * 1e3:.1f} | — |")
            continue
        print(f"| {name} | {variant} | {td:.3f} | {tc:.3f} | {t['total'] * 1e3:.1f} | {t['cpu'] * 1e3:.1f} | "
              f"{t['newton'] * 1e3:.1f} | {t['matrices'] * 1e3:.1f} | {t['eig'] * 1e3:.1f} | "
              f"{t['tracking'] * 1e3:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

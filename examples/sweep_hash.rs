//! A fingerprint of the numerical results of the bundled models: the
//! 1000-point Campbell sweep of `ggg` (0.01..10 Hz, serial), its equilibrium
//! path, the modes of every point as the sweep obtains them (continued in
//! chunks) and from scratch, and shorter sweeps of the other bundled models.
//! Every `f64` enters by its bits, so two builds that print the same hash
//! computed the same results to the bit.
//!
//! `cargo run --release --example sweep_hash [-- --dump FILE] [-- --compare FILE]`
//! `-- --only ggg,jeffcott` restricts it to those bundled models.
//! `cargo run --release --example sweep_hash -- sweep` runs the ggg sweep alone
//! (for instruction counts).
//!
//! `--dump FILE` writes every value (one per line, as bits in hex) so that a
//! later build can `--compare FILE` and print the largest relative difference.

use rotor_sim::campbell::{CHUNK, campbell_serial};
use rotor_sim::modes::{Hint, Mode, Modes, modes, modes_of_state_with_hint};
use rotor_sim::refine::HISTORY;
use rotor_sim::{CampbellOptions, Matrices, Model, c64, omega_of_hz};

/// FNV-1a over the bits of the values, keeping the values for `--dump`.
struct Fingerprint {
    hash: u64,
    values: Vec<u64>,
    /// Where each part of the values starts, and what it holds.
    parts: Vec<(usize, String)>,
}

impl Fingerprint {
    fn new() -> Self {
        Fingerprint {
            hash: 0xcbf2_9ce4_8422_2325,
            values: Vec::new(),
            parts: Vec::new(),
        }
    }
    /// Start a part of the values called `what` (for `--compare`'s report).
    fn part(&mut self, what: String) {
        self.parts.push((self.values.len(), what));
    }
    /// The part value `i` belongs to, and its offset in it.
    fn locate(&self, i: usize) -> (String, usize) {
        let k = self.parts.partition_point(|p| p.0 <= i);
        match k.checked_sub(1).map(|k| &self.parts[k]) {
            Some((start, what)) => (what.clone(), i - start),
            None => ("start".into(), i),
        }
    }
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.hash ^= u64::from(b);
            self.hash = self.hash.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.word(x.to_bits());
        self.values.push(x.to_bits());
    }
    fn c(&mut self, x: c64) {
        self.f(x.re);
        self.f(x.im);
    }
    fn n(&mut self, x: usize) {
        self.word(x as u64);
    }
    fn s(&mut self, s: &str) {
        self.n(s.len());
        for b in s.bytes() {
            self.word(u64::from(b));
        }
    }
    fn mode(&mut self, m: &Mode) {
        self.c(m.s);
        for x in [m.re, m.im, m.freq_rot_hz, m.freq_hz, m.whirl_hz] {
            self.f(x);
        }
        self.f(m.nr_weight);
        self.f(m.residual);
        self.s(&m.whirl.to_string());
        self.n(m.vector.len());
        m.vector.iter().for_each(|x| self.c(*x));
        self.n(m.displacement.len());
        m.displacement.iter().for_each(|x| self.c(*x));
    }
    fn modes(&mut self, m: &Modes) {
        self.f(m.spin_hz);
        self.f(m.worst_residual);
        self.f(m.spectral_radius);
        self.s(&format!("{:?}", m.eigen_path));
        m.mass.iter().for_each(|x| self.f(*x));
        m.energy_whitening.iter().for_each(|x| self.f(*x));
        self.n(m.modes.len());
        m.modes.iter().for_each(|x| self.mode(x));
    }
}

fn spins(points: usize, a: f64, b: f64) -> Vec<f64> {
    (0..points)
        .map(|k| a + (b - a) * k as f64 / (points - 1) as f64)
        .collect()
}

/// The Campbell sweep, the equilibrium path, the continued and the
/// from-scratch modes of `name` over `points` spins in `a..b` Hz.
fn fingerprint(fp: &mut Fingerprint, name: &str, points: usize, a: f64, b: f64) {
    let model = rotor::bundled_model(name).expect("bundled model");
    let model: &dyn Model = model.as_ref();
    let info = model.info();
    let n = info.n();
    let p = info.default_params();
    let spins = spins(points, a, b);
    let start = info.initial_guess.clone();
    let opts = CampbellOptions::default();

    let c = campbell_serial(model, &p, &spins, &start, &opts);
    fp.s(name);
    c.spins_hz.iter().for_each(|x| fp.f(*x));
    fp.n(c.modes.len());
    for (k, m) in c.modes.iter().enumerate() {
        fp.part(format!("{name} campbell: ν of mode {}, by spin", k + 1));
        m.freq_hz.iter().for_each(|x| fp.f(*x));
        fp.part(format!("{name} campbell: Re s of mode {}, by spin", k + 1));
        m.re.iter().for_each(|x| fp.f(*x));
        fp.part(format!("{name} campbell: MAC of mode {}, by spin", k + 1));
        m.mac.iter().for_each(|x| fp.f(*x));
        for w in &m.whirl {
            fp.s(&format!("{w:?}"));
        }
    }
    fp.part(format!(
        "{name} campbell: equilibria (spin, q, residual, step)"
    ));
    for e in &c.equilibria {
        match e {
            Some(e) => {
                fp.f(e.spin_hz);
                e.q.iter().for_each(|x| fp.f(*x));
                fp.f(e.residual);
                fp.f(e.step);
                fp.n(e.iterations);
            }
            None => fp.s("none"),
        }
    }
    for f in &c.failures {
        fp.f(f.spin_hz);
        fp.s(&f.message);
    }
    let campbell_hash = fp.hash;
    fp.part(format!(
        "{name}: the path, the continued modes and the rest"
    ));

    let path = rotor_sim::solve_equilibrium_path(model, &p, &spins, &start);
    let mut eqs = Vec::new();
    for e in &path {
        match e {
            Ok(e) => {
                fp.f(e.spin_hz);
                e.q.iter().for_each(|x| fp.f(*x));
                fp.f(e.residual);
                fp.f(e.step);
                fp.n(e.iterations);
                eqs.push(e.clone());
            }
            Err(e) => fp.s(&e.to_string()),
        }
    }
    let path_hash = fp.hash;

    // The modes as the sweep obtains them: each chunk continued from its
    // first point, in the metric of its first point.
    let lin = &opts.modes.linear;
    let len = info.report_len();
    let mut got: Vec<Modes> = Vec::with_capacity(eqs.len());
    let mut scratch = Vec::new();
    for (k, eq) in eqs.iter().enumerate() {
        let mut m = Matrices::zeros(n);
        model.matrices(&eq.q, omega_of_hz(eq.spin_hz), &p, &mut m);
        let a = rotor_sim::linear::state_matrix(info, &m, eq.spin_hz, lin).expect("state");
        let (mut v, mut j) = (vec![0.0; len], vec![0.0; len * n]);
        model.report(&eq.q, omega_of_hz(eq.spin_hz), &p, &mut v, &mut j);
        let from = k - k % CHUNK;
        let history: Vec<&Modes> = got[from..].iter().rev().take(HISTORY).collect();
        let hint = (!history.is_empty()).then(|| Hint {
            history: &history,
            whitening: Some(&got[from].energy_whitening),
        });
        let md = modes_of_state_with_hint(info, &a, &j, &m.m, eq.spin_hz, &opts.modes, hint)
            .expect("modes");
        if k % 7 == 0 {
            scratch.push(modes(model, &eq.q, eq.spin_hz, &p, &opts.modes).expect("modes"));
        }
        got.push(md);
    }
    got.iter().for_each(|m| fp.modes(m));
    let continued_hash = fp.hash;
    scratch.iter().for_each(|m| fp.modes(m));
    println!(
        "{name:>20} ({points} points): campbell {campbell_hash:016x} path {path_hash:016x} \
         continued {continued_hash:016x} all {:016x}",
        fp.hash
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("sweep") {
        let model = rotor::bundled_model("ggg").expect("bundled ggg");
        let info = model.info();
        let c = campbell_serial(
            model.as_ref(),
            &info.default_params(),
            &spins(1000, 0.01, 10.0),
            &info.initial_guess,
            &CampbellOptions::default(),
        );
        assert!(c.failures.is_empty());
        println!("{}", c.modes[0].freq_hz[999]);
        return;
    }
    // `--only a,b,…`: these bundled models alone (to compare with a dump of
    // a build that had fewer).
    let only: Option<Vec<String>> = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .map(|list| list.split(',').map(str::to_string).collect());
    let wanted = |name: &str| only.as_ref().is_none_or(|o| o.iter().any(|n| n == name));
    let mut fp = Fingerprint::new();
    if wanted("ggg") {
        fingerprint(&mut fp, "ggg", 1000, 0.01, 10.0);
    }
    for name in rotor::bundled_names() {
        if name != "ggg" && wanted(name) {
            fingerprint(&mut fp, name, 200, 0.01, 10.0);
        }
    }
    println!("total {:016x} ({} values)", fp.hash, fp.values.len());
    let opt = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
    };
    if let Some(path) = opt("--dump") {
        let text: String = fp.values.iter().map(|v| format!("{v:016x}\n")).collect();
        std::fs::write(path, text).expect("write the dump");
    }
    if let Some(path) = opt("--compare") {
        let text = std::fs::read_to_string(path).expect("read the dump");
        let old: Vec<f64> = text
            .lines()
            .map(|l| f64::from_bits(u64::from_str_radix(l, 16).expect("hex")))
            .collect();
        assert_eq!(old.len(), fp.values.len(), "different numbers of values");
        let (mut worst, mut at, mut differ) = (0.0f64, 0, 0);
        for (i, (x, y)) in old.iter().zip(&fp.values).enumerate() {
            let y = f64::from_bits(*y);
            if x.to_bits() != y.to_bits() {
                differ += 1;
                let rel = if x.is_nan() && y.is_nan() {
                    0.0
                } else {
                    (x - y).abs() / x.abs().max(y.abs()).max(f64::MIN_POSITIVE)
                };
                if rel.is_nan() || rel > worst {
                    (worst, at) = (rel, i);
                }
            }
        }
        println!("{differ} values differ; largest relative difference {worst:e} (value {at})");
        // Near-zero values (a growth rate of ±1e-22 1/s) differ relatively
        // by O(1) under any change of rounding: measure each difference
        // against the largest value in its neighbourhood (±8 values: the
        // same mode and point).
        let new: Vec<f64> = fp.values.iter().map(|&b| f64::from_bits(b)).collect();
        let (mut worst, mut at, mut above) = (0.0f64, 0, [0usize; 3]);
        for (i, (x, y)) in old.iter().zip(&new).enumerate() {
            if x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()) {
                continue;
            }
            let near = &old[i.saturating_sub(8)..(i + 9).min(old.len())];
            let scale = near
                .iter()
                .filter(|v| v.is_finite())
                .fold(x.abs().max(y.abs()), |m, v| m.max(v.abs()));
            let rel = (x - y).abs() / scale.max(f64::MIN_POSITIVE);
            for (k, tol) in [1e-12, 1e-10, 1e-8].iter().enumerate() {
                if rel.is_nan() || rel > *tol {
                    above[k] += 1;
                }
            }
            if rel.is_nan() || rel > worst {
                (worst, at) = (rel, i);
            }
        }
        let (what, offset) = fp.locate(at);
        println!(
            "against the neighbourhood's scale: largest {worst:e} (value {at}: {what}, entry {offset}, \
             {:e} then {:e}); above 1e-12: {}, 1e-10: {}, 1e-8: {}",
            old[at], new[at], above[0], above[1], above[2]
        );
    }
}

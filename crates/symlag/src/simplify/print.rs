//! A [`Form`] printed as model-file infix or as LaTeX.

use super::Form;
use super::poly::rational;

/// A number as the model files write it: a small rational as `p/q`, else
/// the shortest decimal that reads back to the same value.
fn number(c: f64) -> String {
    if c.is_infinite() {
        return if c > 0.0 { "1e999" } else { "-1e999" }.to_string();
    }
    match rational(c) {
        Some((p, 1)) => format!("{p}"),
        Some((p, q)) => format!("{p}/{q}"),
        None => {
            let (plain, sci) = (format!("{c}"), format!("{c:e}"));
            if plain.len() <= sci.len() { plain } else { sci }
        }
    }
}

impl Form {
    /// Infix in the model-file expression syntax, e.g.
    /// `2*w*(m*L^2 + I_xi)` or `m*(3*R_I^2 + R_H^2)/12`: it parses back to
    /// the same value.
    pub fn to_infix(&self) -> String {
        let mut s = String::new();
        self.infix(&mut s);
        s
    }

    fn infix(&self, s: &mut String) {
        match self {
            Form::Num(c) => s.push_str(&number(*c)),
            Form::Sym(n) => s.push_str(n),
            Form::Call(f, a) => {
                s.push_str(f);
                s.push('(');
                a.infix(s);
                s.push(')');
            }
            Form::Powf(a, b) => {
                a.infix_atom(s);
                s.push('^');
                b.infix_atom(s);
            }
            Form::Sum(ts) => {
                for (i, t) in ts.iter().enumerate() {
                    if i == 0 {
                        t.infix(s);
                    } else if t.negative() {
                        s.push_str(" - ");
                        t.negated().infix(s);
                    } else {
                        s.push_str(" + ");
                        t.infix(s);
                    }
                }
            }
            Form::Prod { coef, factors } => {
                let (mut p, mut q, exact) = match rational(*coef) {
                    Some((p, q)) => (p, q, true),
                    None => (0, 1, false),
                };
                if !exact {
                    if *coef < 0.0 {
                        s.push('-');
                    }
                } else if p < 0 {
                    s.push('-');
                    p = -p;
                }
                let num: Vec<&(Form, i32)> = factors.iter().filter(|f| f.1 > 0).collect();
                let den: Vec<&(Form, i32)> = factors.iter().filter(|f| f.1 < 0).collect();
                let mut first = true;
                let mut sep = |s: &mut String| {
                    if !first {
                        s.push('*');
                    }
                    first = false;
                };
                if !exact {
                    sep(s);
                    s.push_str(&number(coef.abs()));
                } else if p != 1 || num.is_empty() {
                    sep(s);
                    s.push_str(&p.to_string());
                }
                for (f, k) in &num {
                    sep(s);
                    f.infix_power(s, *k);
                }
                if !exact {
                    q = 1;
                }
                let nden = den.len() + usize::from(q != 1);
                if nden > 0 {
                    s.push('/');
                    let single = nden == 1 && (q != 1 || den[0].1 == -1 || den[0].0.is_atom());
                    if !single {
                        s.push('(');
                    }
                    let mut first = true;
                    if q != 1 {
                        s.push_str(&q.to_string());
                        first = false;
                    }
                    for (f, k) in &den {
                        if !first {
                            s.push('*');
                        }
                        first = false;
                        f.infix_power(s, -k);
                    }
                    if !single {
                        s.push(')');
                    }
                }
            }
        }
    }

    fn is_atom(&self) -> bool {
        matches!(self, Form::Sym(_) | Form::Call(..))
            || matches!(self, Form::Num(c) if *c >= 0.0 && rational(*c).is_some_and(|r| r.1 == 1))
    }

    fn infix_atom(&self, s: &mut String) {
        if self.is_atom() {
            self.infix(s);
        } else {
            s.push('(');
            self.infix(s);
            s.push(')');
        }
    }

    /// `f^k` (k > 0) as a factor of a product.
    fn infix_power(&self, s: &mut String, k: i32) {
        if k == 1 {
            if matches!(self, Form::Sum(_)) || self.negative() {
                s.push('(');
                self.infix(s);
                s.push(')');
            } else {
                self.infix(s);
            }
        } else {
            self.infix_atom(s);
            s.push_str(&format!("^{k}"));
        }
    }

    /// LaTeX for a paper, e.g. `2 w \left(m L^{2} + I_{\xi}\right)`; symbol
    /// names become [`latex_symbol`]s.
    pub fn to_latex(&self) -> String {
        let mut s = String::new();
        self.latex(&mut s);
        s
    }

    fn latex(&self, s: &mut String) {
        match self {
            Form::Num(c) => s.push_str(&latex_number(*c)),
            Form::Sym(n) => s.push_str(&latex_symbol(n)),
            Form::Call(f, a) => {
                match *f {
                    "sqrt" => {
                        s.push_str("\\sqrt{");
                        a.latex(s);
                        s.push('}');
                        return;
                    }
                    "sin" | "cos" | "exp" | "ln" => {
                        s.push('\\');
                        s.push_str(f);
                    }
                    _ => s.push_str(&format!("\\operatorname{{{f}}}")),
                }
                s.push_str("\\left(");
                a.latex(s);
                s.push_str("\\right)");
            }
            Form::Powf(a, b) => {
                a.latex_base(s);
                s.push_str("^{");
                b.latex(s);
                s.push('}');
            }
            Form::Sum(ts) => {
                for (i, t) in ts.iter().enumerate() {
                    if i == 0 {
                        t.latex(s);
                    } else if t.negative() {
                        s.push_str(" - ");
                        t.negated().latex(s);
                    } else {
                        s.push_str(" + ");
                        t.latex(s);
                    }
                }
            }
            Form::Prod { coef, factors } => {
                let (p, q) = rational(*coef).unwrap_or((0, 1));
                let exact = rational(*coef).is_some();
                if *coef < 0.0 {
                    s.push('-');
                }
                let p = p.abs();
                let mut num = String::new();
                if !exact {
                    num.push_str(&latex_number(coef.abs()));
                } else if p != 1 {
                    num.push_str(&p.to_string());
                }
                let mut den = String::new();
                if exact && q != 1 {
                    den.push_str(&q.to_string());
                }
                for (f, k) in factors {
                    let out = if *k > 0 { &mut num } else { &mut den };
                    if !out.is_empty() {
                        out.push(' ');
                    }
                    f.latex_power(out, k.abs());
                }
                if den.is_empty() {
                    if num.is_empty() {
                        num.push('1');
                    }
                    s.push_str(&num);
                } else {
                    if num.is_empty() {
                        num.push('1');
                    }
                    s.push_str(&format!("\\frac{{{num}}}{{{den}}}"));
                }
            }
        }
    }

    fn latex_base(&self, s: &mut String) {
        if self.is_atom() && !matches!(self, Form::Call(..)) {
            self.latex(s);
        } else {
            s.push_str("\\left(");
            self.latex(s);
            s.push_str("\\right)");
        }
    }

    fn latex_power(&self, s: &mut String, k: i32) {
        if k == 1 {
            if matches!(self, Form::Sum(_)) || self.negative() {
                s.push_str("\\left(");
                self.latex(s);
                s.push_str("\\right)");
            } else {
                self.latex(s);
            }
        } else {
            self.latex_base(s);
            s.push_str(&format!("^{{{k}}}"));
        }
    }
}

fn latex_number(c: f64) -> String {
    if c.is_infinite() {
        return if c > 0.0 { "\\infty" } else { "-\\infty" }.to_string();
    }
    match rational(c) {
        Some((p, 1)) => p.to_string(),
        Some((p, q)) if p < 0 => format!("-\\frac{{{}}}{{{q}}}", -p),
        Some((p, q)) => format!("\\frac{{{p}}}{{{q}}}"),
        None => {
            let e = format!("{c:e}");
            match e.split_once('e') {
                Some((m, x)) if x != "0" => format!("{m} \\times 10^{{{x}}}"),
                _ => format!("{c}"),
            }
        }
    }
}

const GREEK: &[&str] = &[
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi",
    "Omega",
];

fn latex_word(w: &str) -> String {
    if w == "eps" {
        return "\\varepsilon".to_string();
    }
    if GREEK.contains(&w) {
        return format!("\\{w}");
    }
    if w.chars().count() == 1 {
        return w.to_string();
    }
    format!("\\mathrm{{{w}}}")
}

/// A model-file name in LaTeX: `I_xi` → `I_{\xi}`, `eps` → `\varepsilon`,
/// `Gamma_NR` → `\Gamma_{\mathrm{NR}}`, `dL` → `\mathrm{dL}`.
pub fn latex_symbol(name: &str) -> String {
    match name.split_once('_') {
        Some((base, sub)) if !base.is_empty() && !sub.is_empty() => {
            let sub: Vec<String> = sub.split('_').map(latex_word).collect();
            format!("{}_{{{}}}", latex_word(base), sub.join(","))
        }
        _ => latex_word(name),
    }
}

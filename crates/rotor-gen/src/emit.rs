//! Emission: tapes → Rust tokens (quote!) → formatted source (prettyplease).
//!
//! The emitted code names `::rotor_sim` types but this crate does not link
//! rotor-sim. Generated functions fill caller buffers and allocate nothing.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use symlag::{Op, Tape};

use crate::derive::CompiledModel;

/// `ggg-tilt` → `ggg_tilt`.
pub fn module_name(model: &str) -> String {
    let mut s: String = model
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if s.starts_with(|c: char| c.is_ascii_digit()) || s.is_empty() {
        s.insert(0, 'm');
    }
    s
}

/// `ggg-tilt` → `GggTilt`.
pub fn type_name(model: &str) -> String {
    let mut out = String::new();
    for part in module_name(model).split('_').filter(|p| !p.is_empty()) {
        let mut cs = part.chars();
        if let Some(c) = cs.next() {
            out.push(c.to_ascii_uppercase());
            out.extend(cs);
        }
    }
    out
}

fn lit(x: f64) -> TokenStream {
    if x.is_nan() {
        quote!(f64::NAN)
    } else if x == f64::INFINITY {
        quote!(f64::INFINITY)
    } else if x == f64::NEG_INFINITY {
        quote!(f64::NEG_INFINITY)
    } else if x < 0.0 {
        let l = Literal::f64_suffixed(-x);
        quote!((-#l))
    } else {
        let l = Literal::f64_suffixed(x);
        quote!(#l)
    }
}

/// The body of one tape function: reads `inputs` (a list of token
/// expressions, one per tape input) and writes each output through `sink`.
fn tape_body(tape: &Tape, inputs: &[TokenStream], sinks: &[(Ident, usize)]) -> TokenStream {
    let val: Vec<TokenStream> = tape
        .ops
        .iter()
        .enumerate()
        .map(|(i, op)| match op {
            Op::Const(c) => lit(*c),
            _ => {
                let id = format_ident!("v{}", i);
                quote!(#id)
            }
        })
        .collect();
    let v = |k: &u32| &val[*k as usize];
    let mut stmts = Vec::new();
    for (i, op) in tape.ops.iter().enumerate() {
        let rhs = match op {
            Op::Const(_) => continue,
            Op::Input(k) => inputs[*k as usize].clone(),
            Op::Add(a, b) => {
                let (a, b) = (v(a), v(b));
                quote!(#a + #b)
            }
            Op::Sub(a, b) => {
                let (a, b) = (v(a), v(b));
                quote!(#a - #b)
            }
            Op::Mul(a, b) => {
                let (a, b) = (v(a), v(b));
                quote!(#a * #b)
            }
            Op::Div(a, b) => {
                let (a, b) = (v(a), v(b));
                quote!(#a / #b)
            }
            Op::Neg(a) => {
                let a = v(a);
                quote!(-#a)
            }
            Op::Recip(a) => {
                let a = v(a);
                quote!(1.0 / #a)
            }
            Op::Square(a) => {
                let a = v(a);
                quote!(#a * #a)
            }
            Op::Powi(a, k) => {
                let a = v(a);
                let k = Literal::i32_suffixed(*k);
                quote!(#a.powi(#k))
            }
            Op::Powf(a, b) => {
                let (a, b) = (v(a), v(b));
                quote!(#a.powf(#b))
            }
            Op::Sin(a) => {
                let a = v(a);
                quote!(#a.sin())
            }
            Op::Cos(a) => {
                let a = v(a);
                quote!(#a.cos())
            }
            Op::Sqrt(a) => {
                let a = v(a);
                quote!(#a.sqrt())
            }
            Op::Exp(a) => {
                let a = v(a);
                quote!(#a.exp())
            }
            Op::Ln(a) => {
                let a = v(a);
                quote!(#a.ln())
            }
            Op::Recip0(a) => {
                let a = v(a);
                quote!(recip0(#a))
            }
        };
        let id = format_ident!("v{}", i);
        stmts.push(quote!(let #id: f64 = #rhs;));
    }
    let mut k = 0;
    for (buf, len) in sinks {
        for j in 0..*len {
            let o = v(&tape.outputs[k]);
            let jl = Literal::usize_unsuffixed(j);
            stmts.push(quote!(#buf[#jl] = #o;));
            k += 1;
        }
    }
    quote!(#(#stmts)*)
}

fn model_inputs(n: usize, np: usize) -> Vec<TokenStream> {
    let mut ins: Vec<TokenStream> = (0..n)
        .map(|j| {
            let j = Literal::usize_unsuffixed(j);
            quote!(q[#j])
        })
        .collect();
    ins.push(quote!(omega));
    ins.extend((0..np).map(|j| {
        let j = Literal::usize_unsuffixed(j);
        quote!(p[#j])
    }));
    ins
}

fn strs(v: impl IntoIterator<Item = String>) -> Vec<TokenStream> {
    v.into_iter().map(|s| quote!(#s.to_string())).collect()
}

/// The whole generated file for one model, as tokens.
pub fn emit_tokens(m: &CompiledModel) -> TokenStream {
    let meta = &m.meta;
    let n = meta.coordinates.len();
    let np = meta.params.len();
    let nrep: usize = meta.reports.iter().map(|r| r.1).sum();
    let ty = format_ident!("{}", type_name(&meta.name));
    let pty = format_ident!("{}Params", type_name(&meta.name));
    let ins = model_inputs(n, np);
    let (r, jac) = (format_ident!("r"), format_ident!("jac"));
    let res_body = tape_body(&m.residual, &ins, &[(r, n), (jac, n * n)]);
    let mats: Vec<(Ident, usize)> = ["m", "a2", "c2", "a1", "b1"]
        .iter()
        .map(|s| (format_ident!("{}", s), n * n))
        .collect();
    let mat_body = tape_body(&m.matrices, &ins, &mats);
    let rep_body = tape_body(
        &m.report,
        &ins,
        &[
            (format_ident!("val"), nrep),
            (format_ident!("jac"), nrep * n),
        ],
    );
    let pins: Vec<TokenStream> = (0..np)
        .map(|j| {
            let j = Literal::usize_unsuffixed(j);
            quote!(p[#j])
        })
        .collect();
    let nder = meta.derived.len();
    let der_body = tape_body(&m.derived, &pins, &[(format_ident!("out"), nder)]);

    let name = &meta.name;
    let title = &meta.title;
    let spin = &meta.spin;
    let coords = strs(meta.coordinates.iter().cloned());
    let rates = strs(meta.rates.iter().cloned());
    let params: Vec<TokenStream> = meta
        .params
        .iter()
        .map(|(pn, d, u)| {
            let d = lit(*d);
            quote!(::rotor_sim::ParamInfo { name: #pn.to_string(), default: #d, unit: #u.to_string() })
        })
        .collect();
    let derived: Vec<TokenStream> = meta
        .derived
        .iter()
        .map(|(dn, f)| quote!((#dn.to_string(), #f.to_string())))
        .collect();
    let start: Vec<TokenStream> = meta.start.iter().map(|x| lit(*x)).collect();
    let reports: Vec<TokenStream> = meta
        .reports
        .iter()
        .map(|(rn, d)| {
            let d = Literal::usize_unsuffixed(*d);
            quote!(::rotor_sim::ReportInfo { name: #rn.to_string(), dim: #d })
        })
        .collect();
    let pfields: Vec<Ident> = meta
        .params
        .iter()
        .map(|p| Ident::new(&field_name(&p.0), Span::call_site()))
        .collect();
    let pdocs: Vec<String> = meta
        .params
        .iter()
        .map(|p| {
            if p.2.is_empty() {
                p.0.clone()
            } else {
                format!("{} ({})", p.0, p.2)
            }
        })
        .collect();
    let pdefaults: Vec<TokenStream> = meta.params.iter().map(|p| lit(p.1)).collect();
    let pidx: Vec<Literal> = (0..np).map(Literal::usize_unsuffixed).collect();
    let nl = Literal::usize_unsuffixed(n);
    let npl = Literal::usize_unsuffixed(np);
    let nrl = Literal::usize_unsuffixed(nrep);
    let ndl = Literal::usize_unsuffixed(nder);
    let ops = Literal::usize_unsuffixed(m.matrices.counts.tape);
    let doc = format!(" The `{name}` model: {title}");
    let pdoc = format!(" Free parameters of the `{name}` model, with the model file's defaults.");

    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone)]
        pub struct #ty {
            info: ::rotor_sim::ModelInfo,
        }

        impl #ty {
            /// Number of generalized coordinates.
            pub const N: usize = #nl;
            /// Number of free parameters.
            pub const N_PARAMS: usize = #npl;
            /// Number of scalar report values.
            pub const N_REPORT: usize = #nrl;
            /// Number of derived parameters.
            pub const N_DERIVED: usize = #ndl;
            /// Arithmetic operations of the five-matrix function after CSE.
            pub const MATRIX_OPS: usize = #ops;

            /// The model with its description.
            pub fn new() -> Self {
                #ty {
                    info: ::rotor_sim::ModelInfo {
                        name: #name.to_string(),
                        title: #title.to_string(),
                        coordinates: Vec::from([#(#coords),*]),
                        rates: Vec::from([#(#rates),*]),
                        spin: #spin.to_string(),
                        params: Vec::from([#(#params),*]),
                        derived: Vec::from([#(#derived),*]),
                        initial_guess: Vec::from([#(#start),*]),
                        reports: Vec::from([#(#reports),*]),
                    },
                }
            }

            /// Values of the derived parameters for the free parameters `p`.
            pub fn derived_values(p: &[f64], out: &mut [f64]) {
                #der_body
            }
        }

        impl Default for #ty {
            fn default() -> Self {
                Self::new()
            }
        }

        #[doc = #pdoc]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct #pty {
            #(#[doc = #pdocs] pub #pfields: f64,)*
        }

        impl Default for #pty {
            fn default() -> Self {
                #pty { #(#pfields: #pdefaults,)* }
            }
        }

        impl #pty {
            /// The parameters in model-file order (the layout `Model` methods take).
            pub fn to_array(&self) -> [f64; #npl] {
                [#(self.#pfields),*]
            }

            /// From a slice in model-file order.
            pub fn from_slice(p: &[f64]) -> Self {
                #pty { #(#pfields: p[#pidx],)* }
            }
        }

        #[inline]
        fn recip0(x: f64) -> f64 {
            if x.is_finite() && x != 0.0 { 1.0 / x } else { 0.0 }
        }

        impl ::rotor_sim::Model for #ty {
            fn info(&self) -> &::rotor_sim::ModelInfo {
                &self.info
            }

            fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && r.len() >= #nl && jac.len() >= #nl * #nl);
                #res_body
            }

            fn matrices(&self, q: &[f64], omega: f64, p: &[f64], out: &mut ::rotor_sim::Matrices) {
                assert!(q.len() == #nl && p.len() == #npl && out.n == #nl);
                let ::rotor_sim::Matrices { m, a2, c2, a1, b1, .. } = out;
                let (m, a2, c2, a1, b1) = (&mut m[..], &mut a2[..], &mut c2[..], &mut a1[..], &mut b1[..]);
                #mat_body
            }

            fn report(&self, q: &[f64], omega: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && val.len() >= #nrl && jac.len() >= #nrl * #nl);
                #rep_body
            }
        }
    }
}

fn field_name(p: &str) -> String {
    let s: String = p
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    // Parameter names that are Rust keywords get a raw-safe suffix.
    match s.as_str() {
        "as" | "break" | "const" | "continue" | "crate" | "else" | "enum" | "extern" | "false"
        | "fn" | "for" | "if" | "impl" | "in" | "loop" | "match" | "mod" | "move" | "mut"
        | "pub" | "ref" | "return" | "self" | "Self" | "static" | "struct" | "super" | "trait"
        | "true" | "type" | "unsafe" | "use" | "where" | "while" | "async" | "await" | "dyn"
        | "abstract" | "become" | "box" | "do" | "final" | "macro" | "override" | "priv"
        | "typeof" | "unsized" | "virtual" | "yield" | "try" | "gen" => format!("{s}_"),
        _ => s,
    }
}

/// Format tokens as Rust source.
pub fn format_tokens(tokens: TokenStream) -> String {
    match syn::parse2::<syn::File>(tokens.clone()) {
        Ok(file) => prettyplease::unparse(&file),
        Err(e) => panic!("rotor-gen emitted invalid Rust ({e}); this is a bug: {tokens}"),
    }
}

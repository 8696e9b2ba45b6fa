//! Emission: tapes → Rust tokens (quote!) → formatted source (prettyplease).
//!
//! The emitted code names `::rotor_sim` types but this crate does not link
//! rotor-sim. Generated functions fill caller buffers and allocate nothing.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use symlag::{Op, Tape};

use rotor_model::ModelInfo;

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

/// `Some(ParamRange { .. })` or `None`, as a `rotor_sim` value.
fn range_tokens(r: &Option<rotor_model::ParamRange>) -> TokenStream {
    match r {
        Some(r) => {
            let (lo, hi, lc, hc) = (lit(r.lo), lit(r.hi), r.lo_closed, r.hi_closed);
            quote!(Some(::rotor_sim::model::ParamRange { lo: #lo, lo_closed: #lc, hi: #hi, hi_closed: #hc }))
        }
        None => quote!(None),
    }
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

mod ast {
    //! Direct construction of the straight-line statements (thousands per
    //! model): building `syn` nodes is several times faster than quoting
    //! tokens and parsing them back.
    use proc_macro2::Span;
    use syn::punctuated::Punctuated;
    use syn::{BinOp, Expr, Ident, Pat, Stmt, Type, UnOp};

    pub fn path(name: &str) -> Expr {
        Expr::Path(syn::ExprPath {
            attrs: Vec::new(),
            qself: None,
            path: syn::Path::from(Ident::new(name, Span::call_site())),
        })
    }

    pub fn float(x: f64) -> Expr {
        let lit = |v: f64| {
            Expr::Lit(syn::ExprLit {
                attrs: Vec::new(),
                lit: syn::Lit::Float(syn::LitFloat::new(
                    &proc_macro2::Literal::f64_suffixed(v).to_string(),
                    Span::call_site(),
                )),
            })
        };
        if x.is_nan() || x.is_infinite() {
            let name = if x.is_nan() { "NAN" } else { "INFINITY" };
            let mut p = syn::Path::from(Ident::new("f64", Span::call_site()));
            p.segments
                .push(syn::PathSegment::from(Ident::new(name, Span::call_site())));
            let e = Expr::Path(syn::ExprPath {
                attrs: Vec::new(),
                qself: None,
                path: p,
            });
            if x < 0.0 { paren(unary_neg(e)) } else { e }
        } else if x < 0.0 || (x == 0.0 && x.is_sign_negative()) {
            paren(unary_neg(lit(-x)))
        } else {
            lit(x)
        }
    }

    pub fn int(i: usize) -> Expr {
        Expr::Lit(syn::ExprLit {
            attrs: Vec::new(),
            lit: syn::Lit::Int(syn::LitInt::new(&i.to_string(), Span::call_site())),
        })
    }

    fn paren(e: Expr) -> Expr {
        Expr::Paren(syn::ExprParen {
            attrs: Vec::new(),
            paren_token: Default::default(),
            expr: Box::new(e),
        })
    }

    pub fn unary_neg(e: Expr) -> Expr {
        Expr::Unary(syn::ExprUnary {
            attrs: Vec::new(),
            op: UnOp::Neg(Default::default()),
            expr: Box::new(e),
        })
    }

    pub fn binary(a: Expr, op: char, b: Expr) -> Expr {
        let op = match op {
            '+' => BinOp::Add(Default::default()),
            '-' => BinOp::Sub(Default::default()),
            '*' => BinOp::Mul(Default::default()),
            _ => BinOp::Div(Default::default()),
        };
        Expr::Binary(syn::ExprBinary {
            attrs: Vec::new(),
            left: Box::new(a),
            op,
            right: Box::new(b),
        })
    }

    pub fn method(recv: Expr, name: &str, args: Vec<Expr>) -> Expr {
        Expr::MethodCall(syn::ExprMethodCall {
            attrs: Vec::new(),
            receiver: Box::new(recv),
            dot_token: Default::default(),
            method: Ident::new(name, Span::call_site()),
            turbofish: None,
            paren_token: Default::default(),
            args: args
                .into_iter()
                .collect::<Punctuated<Expr, syn::Token![,]>>(),
        })
    }

    pub fn call(name: &str, args: Vec<Expr>) -> Expr {
        Expr::Call(syn::ExprCall {
            attrs: Vec::new(),
            func: Box::new(path(name)),
            paren_token: Default::default(),
            args: args
                .into_iter()
                .collect::<Punctuated<Expr, syn::Token![,]>>(),
        })
    }

    pub fn index(buf: &str, i: usize) -> Expr {
        Expr::Index(syn::ExprIndex {
            attrs: Vec::new(),
            expr: Box::new(path(buf)),
            bracket_token: Default::default(),
            index: Box::new(int(i)),
        })
    }

    pub fn let_f64(name: &str, init: Expr, ty: &Type) -> Stmt {
        Stmt::Local(syn::Local {
            attrs: Vec::new(),
            let_token: Default::default(),
            modifiers: Default::default(),
            pat: Pat::Type(syn::PatType {
                attrs: Vec::new(),
                pat: Box::new(Pat::Ident(syn::PatIdent {
                    attrs: Vec::new(),
                    by_ref: None,
                    mutability: None,
                    ident: Ident::new(name, Span::call_site()),
                    subpat: None,
                })),
                colon_token: Default::default(),
                ty: Box::new(ty.clone()),
            }),
            init: Some(syn::LocalInit {
                eq_token: Default::default(),
                expr: Box::new(init),
                diverge: None,
            }),
            semi_token: Default::default(),
        })
    }

    pub fn assign(left: Expr, right: Expr) -> Stmt {
        Stmt::Expr(
            Expr::Assign(syn::ExprAssign {
                attrs: Vec::new(),
                left: Box::new(left),
                eq_token: Default::default(),
                right: Box::new(right),
            }),
            Some(Default::default()),
        )
    }
}

/// The right-hand side of instruction `op` of a tape reading `inputs`
/// (`None` for a constant, which is written where it is used); `val(k)` is
/// the value of instruction `k`.
fn op_rhs(op: &Op, inputs: &[syn::Expr], val: &impl Fn(u32) -> syn::Expr) -> Option<syn::Expr> {
    Some(match *op {
        Op::Const(_) => return None,
        Op::Input(k) => inputs[k as usize].clone(),
        Op::Add(a, b) => ast::binary(val(a), '+', val(b)),
        Op::Sub(a, b) => ast::binary(val(a), '-', val(b)),
        Op::Mul(a, b) => ast::binary(val(a), '*', val(b)),
        Op::Div(a, b) => ast::binary(val(a), '/', val(b)),
        Op::Neg(a) => ast::unary_neg(val(a)),
        Op::Recip(a) => ast::binary(ast::float(1.0), '/', val(a)),
        Op::Square(a) => ast::binary(val(a), '*', val(a)),
        Op::Powi(a, k) => ast::method(
            val(a),
            "powi",
            vec![syn::Expr::Lit(syn::ExprLit {
                attrs: Vec::new(),
                lit: syn::Lit::Int(syn::LitInt::new(
                    &k.to_string(),
                    proc_macro2::Span::call_site(),
                )),
            })],
        ),
        Op::Powf(a, b) => ast::method(val(a), "powf", vec![val(b)]),
        Op::Sin(a) => ast::method(val(a), "sin", Vec::new()),
        Op::Cos(a) => ast::method(val(a), "cos", Vec::new()),
        Op::Sqrt(a) => ast::method(val(a), "sqrt", Vec::new()),
        Op::Exp(a) => ast::method(val(a), "exp", Vec::new()),
        Op::Ln(a) => ast::method(val(a), "ln", Vec::new()),
        Op::Recip0(a) => ast::call("recip0", vec![val(a)]),
    })
}

/// Which values each block of a chunked tape (`n_chunks` blocks of
/// [`CHUNK`] instructions, then the outputs' block) reads from an earlier
/// block: each such value's slot in the scratch array (`usize::MAX` for
/// none), the number of slots, and each block's imports, sorted.
fn chunk_imports(tape: &Tape, n_chunks: usize) -> (Vec<usize>, usize, Vec<Vec<u32>>) {
    let n_ops = tape.ops.len();
    let chunk_of = |i: usize| i / CHUNK;
    let mut slot = vec![usize::MAX; n_ops];
    let mut n_slots = 0;
    let mut imports: Vec<Vec<u32>> = vec![Vec::new(); n_chunks + 1];
    let mut use_in = |v: u32, c: usize, slot: &mut Vec<usize>| {
        if matches!(tape.ops[v as usize], Op::Const(_)) || chunk_of(v as usize) == c {
            return;
        }
        if slot[v as usize] == usize::MAX {
            slot[v as usize] = n_slots;
            n_slots += 1;
        }
        imports[c].push(v);
    };
    for (i, op) in tape.ops.iter().enumerate() {
        for v in operands(op).into_iter().flatten() {
            use_in(v, chunk_of(i), &mut slot);
        }
    }
    for &o in &tape.outputs {
        use_in(o, n_chunks, &mut slot);
    }
    for im in &mut imports {
        im.sort_unstable();
        im.dedup();
    }
    (slot, n_slots, imports)
}

/// The statements of one tape function: reads `inputs` (one expression per
/// tape input), writes each output into the named buffers in order.
fn tape_stmts(tape: &Tape, inputs: &[syn::Expr], sinks: &[(&str, usize)]) -> Vec<syn::Stmt> {
    let f64_ty: syn::Type = syn::parse_quote!(f64);
    let names: Vec<String> = (0..tape.ops.len()).map(|i| format!("v{i}")).collect();
    let val = |k: u32| -> syn::Expr {
        match tape.ops[k as usize] {
            Op::Const(c) => ast::float(c),
            _ => ast::path(&names[k as usize]),
        }
    };
    let rhs_of = |op: &Op| op_rhs(op, inputs, &val);
    let outputs = || {
        let mut out = Vec::with_capacity(tape.outputs.len());
        let mut k = 0;
        for (buf, len) in sinks {
            for j in 0..*len {
                out.push(ast::assign(ast::index(buf, j), val(tape.outputs[k])));
                k += 1;
            }
        }
        out
    };
    let n_ops = tape.ops.len();
    if n_ops <= CHUNK {
        let mut stmts = Vec::with_capacity(n_ops + tape.outputs.len());
        for (i, op) in tape.ops.iter().enumerate() {
            if let Some(rhs) = rhs_of(op) {
                stmts.push(ast::let_f64(&names[i], rhs, &f64_ty));
            }
        }
        stmts.extend(outputs());
        return stmts;
    }
    // Large tapes: one straight-line chain of thousands of `let`s nests as
    // many lexical scopes, which overflows LLVM's stack when it writes debug
    // info. Split into sibling blocks of at most CHUNK statements; values
    // used in a later block pass through a scratch array.
    let n_chunks = n_ops.div_ceil(CHUNK);
    let (slot, n_slots, imports) = chunk_imports(tape, n_chunks);
    let nsl = proc_macro2::Literal::usize_unsuffixed(n_slots.max(1));
    let mut stmts: Vec<syn::Stmt> = vec![syn::parse_quote!(let mut w: [f64; #nsl] = [0.0; #nsl];)];
    let load = |v: u32| {
        ast::let_f64(
            &names[v as usize],
            ast::index("w", slot[v as usize]),
            &f64_ty,
        )
    };
    let block = |inner: Vec<syn::Stmt>| {
        syn::Stmt::Expr(
            syn::Expr::Block(syn::ExprBlock {
                attrs: Vec::new(),
                label: None,
                block: syn::Block {
                    brace_token: Default::default(),
                    stmts: inner,
                },
            }),
            None,
        )
    };
    for (c, chunk_imports) in imports.iter().take(n_chunks).enumerate() {
        let mut inner: Vec<syn::Stmt> = chunk_imports.iter().map(|&v| load(v)).collect();
        for i in c * CHUNK..((c + 1) * CHUNK).min(n_ops) {
            if let Some(rhs) = rhs_of(&tape.ops[i]) {
                inner.push(ast::let_f64(&names[i], rhs, &f64_ty));
                if slot[i] != usize::MAX {
                    inner.push(ast::assign(ast::index("w", slot[i]), ast::path(&names[i])));
                }
            }
        }
        stmts.push(block(inner));
    }
    let mut inner: Vec<syn::Stmt> = imports[n_chunks].iter().map(|&v| load(v)).collect();
    inner.extend(outputs());
    stmts.push(block(inner));
    stmts
}

/// Statements per straight-line block of generated code.
const CHUNK: usize = 512;

/// The operands of an instruction.
fn operands(op: &Op) -> [Option<u32>; 2] {
    match *op {
        Op::Input(_) | Op::Const(_) => [None, None],
        Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Powf(a, b) => {
            [Some(a), Some(b)]
        }
        Op::Neg(a)
        | Op::Recip(a)
        | Op::Square(a)
        | Op::Powi(a, _)
        | Op::Sin(a)
        | Op::Cos(a)
        | Op::Sqrt(a)
        | Op::Exp(a)
        | Op::Ln(a)
        | Op::Recip0(a) => [Some(a), None],
    }
}

fn model_inputs(n: usize, np: usize) -> Vec<syn::Expr> {
    let mut ins: Vec<syn::Expr> = (0..n).map(|j| ast::index("q", j)).collect();
    ins.push(ast::path("omega"));
    ins.extend((0..np).map(|j| ast::index("p", j)));
    ins
}

fn strs(v: impl IntoIterator<Item = String>) -> Vec<TokenStream> {
    v.into_iter().map(|s| quote!(#s.to_string())).collect()
}

/// The model's description as a `rotor_sim::ModelInfo` expression: the one
/// place that writes every field of it into generated code.
fn info_tokens(meta: &ModelInfo) -> TokenStream {
    let ModelInfo {
        name,
        title,
        coordinates,
        rates,
        spin,
        params,
        derived,
        initial_guess,
        coordinate_ranges,
        reports,
        inputs,
        damping,
        active,
        kinetic,
        loss,
        frame,
        units,
    } = meta;
    let coordinates = strs(coordinates.iter().cloned());
    let rates = strs(rates.iter().cloned());
    let params = params.iter().map(|p| {
        let (pn, u, d, range) = (&p.name, &p.unit, lit(p.default), range_tokens(&p.range));
        quote!(::rotor_sim::ParamInfo { name: #pn.to_string(), default: #d, unit: #u.to_string(), range: #range })
    });
    let derived = derived
        .iter()
        .map(|(dn, f)| quote!((#dn.to_string(), #f.to_string())));
    let initial_guess = initial_guess.iter().map(|x| lit(*x));
    let coordinate_ranges = coordinate_ranges.iter().map(range_tokens);
    let reports = reports.iter().map(|r| {
        let (rn, d) = (&r.name, Literal::usize_unsuffixed(r.dim));
        quote!(::rotor_sim::ReportInfo { name: #rn.to_string(), dim: #d })
    });
    let inputs = strs(inputs.iter().cloned());
    let damping = strs(damping.iter().cloned());
    let active = strs(active.iter().cloned());
    let loss = strs(loss.iter().cloned());
    let kinetic = strs(kinetic.iter().cloned());
    let frame = match frame {
        rotor_model::Frame::Rotating => quote!(::rotor_sim::model::Frame::Rotating),
        rotor_model::Frame::Lab => quote!(::rotor_sim::model::Frame::Lab),
    };
    let units = match units {
        None => quote!(None),
        Some(rotor_model::Units::Cgs) => quote!(Some(::rotor_sim::model::Units::Cgs)),
        Some(rotor_model::Units::Si) => quote!(Some(::rotor_sim::model::Units::Si)),
    };
    quote! {
        ::rotor_sim::ModelInfo {
            name: #name.to_string(),
            title: #title.to_string(),
            coordinates: Vec::from([#(#coordinates),*]),
            rates: Vec::from([#(#rates),*]),
            spin: #spin.to_string(),
            params: Vec::from([#(#params),*]),
            derived: Vec::from([#(#derived),*]),
            initial_guess: Vec::from([#(#initial_guess),*]),
            coordinate_ranges: Vec::from([#(#coordinate_ranges),*]),
            reports: Vec::from([#(#reports),*]),
            inputs: Vec::from([#(#inputs),*]),
            damping: Vec::from([#(#damping),*]),
            active: Vec::from([#(#active),*]),
            loss: Vec::from([#(#loss),*]),
            kinetic: Vec::from([#(#kinetic),*]),
            frame: #frame,
            units: #units,
        }
    }
}

/// The struct of the free parameters, `pty`: a field each (documented
/// with its unit), the model file's defaults, and the conversions from and
/// to the layout the `Model` methods take.
fn params_struct(meta: &ModelInfo, pty: &Ident) -> TokenStream {
    let name = &meta.name;
    let np = meta.params.len();
    let pfields: Vec<Ident> = meta
        .params
        .iter()
        .map(|p| Ident::new(&field_name(&p.name), Span::call_site()))
        .collect();
    let pdocs: Vec<String> = meta
        .params
        .iter()
        .map(|p| {
            if p.unit.is_empty() {
                p.name.clone()
            } else {
                format!("{} ({})", p.name, p.unit)
            }
        })
        .collect();
    let pdefaults: Vec<TokenStream> = meta.params.iter().map(|p| lit(p.default)).collect();
    let pidx: Vec<Literal> = (0..np).map(Literal::usize_unsuffixed).collect();
    let npl = Literal::usize_unsuffixed(np);
    let pdoc = format!(" Free parameters of the `{name}` model, with the model file's defaults.");

    quote! {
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
    }
}

/// The skeleton of `loss_terms`: only a model with a loss factor
/// overrides the default (nothing).
fn loss_fn(meta: &ModelInfo) -> TokenStream {
    if meta.loss.is_empty() {
        return quote!();
    }
    let nl = Literal::usize_unsuffixed(meta.coordinates.len());
    let npl = Literal::usize_unsuffixed(meta.params.len());
    let nloss = Literal::usize_unsuffixed(meta.loss.len());
    quote! {
        fn loss_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
            assert!(q.len() == #nl && p.len() == #npl && out.len() >= #nloss * #nl * #nl);
        }
    }
}

/// The whole generated file for one model, as tokens.
fn emit_skeleton(m: &CompiledModel) -> TokenStream {
    let meta = &m.meta;
    let n = meta.coordinates.len();
    let np = meta.params.len();
    let nrep = meta.report_len();
    let ty = format_ident!("{}", type_name(&meta.name));
    let pty = format_ident!("{}Params", type_name(&meta.name));
    let nder = meta.derived.len();

    let name = &meta.name;
    let title = &meta.title;
    let info = info_tokens(meta);
    let nkin = Literal::usize_unsuffixed(meta.kinetic.len());
    let ndamp = Literal::usize_unsuffixed(meta.damping.len());
    let nl = Literal::usize_unsuffixed(n);
    let npl = Literal::usize_unsuffixed(np);
    let loss_fn = loss_fn(meta);
    let nrl = Literal::usize_unsuffixed(nrep);
    let ndl = Literal::usize_unsuffixed(nder);
    let ops = Literal::usize_unsuffixed(m.matrices.counts.tape);
    let doc = format!(" The `{name}` model: {title}");
    let params = params_struct(meta, &pty);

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
                    info: #info,
                }
            }

            /// Values of the derived parameters for the free parameters `p`.
            pub fn derived_values(p: &[f64], out: &mut [f64]) {
            }
        }

        impl Default for #ty {
            fn default() -> Self {
                Self::new()
            }
        }

        #params

        #[inline]
        fn recip0(x: f64) -> f64 {
            if x.is_finite() && x != 0.0 { 1.0 / x } else { 0.0 }
        }

        impl ::rotor_sim::Model for #ty {
            fn info(&self) -> &::rotor_sim::ModelInfo {
                &self.info
            }

            fn derived(&self, p: &[f64], out: &mut [f64]) {
                Self::derived_values(p, out)
            }

            fn residual(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64], jac: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && r.len() >= #nl && jac.len() >= #nl * #nl);
            }

            fn residual_value(&self, q: &[f64], omega: f64, p: &[f64], r: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && r.len() >= #nl);
            }

            fn matrices(&self, q: &[f64], omega: f64, p: &[f64], out: &mut ::rotor_sim::Matrices) {
                assert!(q.len() == #nl && p.len() == #npl && out.n == #nl);
                let ::rotor_sim::Matrices { m, a2, c2, a1, b1, .. } = out;
                let (m, a2, c2, a1, b1) = (&mut m[..], &mut a2[..], &mut c2[..], &mut a1[..], &mut b1[..]);
            }

            fn report(&self, q: &[f64], omega: f64, p: &[f64], val: &mut [f64], jac: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && val.len() >= #nrl && jac.len() >= #nrl * #nl);
            }

            fn residual_params(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && out.len() >= #nl * #npl);
            }

            fn damping_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && out.len() >= #ndamp * #nl * #nl);
            }

            fn kinetic_terms(&self, q: &[f64], omega: f64, p: &[f64], out: &mut [f64]) {
                assert!(q.len() == #nl && p.len() == #npl && out.len() >= #nkin * #nl * #nl);
            }

            #loss_fn

            fn matrices_tangent(&self, q: &[f64], omega: f64, p: &[f64], dq: &[f64], dp: &[f64], out: &mut ::rotor_sim::Matrices) {
                assert!(q.len() == #nl && p.len() == #npl && dq.len() == #nl && dp.len() == #npl && out.n == #nl);
                let ::rotor_sim::Matrices { m, a2, c2, a1, b1, .. } = out;
                let (m, a2, c2, a1, b1) = (&mut m[..], &mut a2[..], &mut c2[..], &mut a1[..], &mut b1[..]);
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

/// The generated file for one model as a syntax tree: the item skeleton is
/// quoted and parsed, the straight-line tape bodies are built as `syn`
/// statements directly and spliced into their functions.
pub fn emit_file(m: &CompiledModel) -> syn::File {
    let skeleton = emit_skeleton(m);
    let mut file: syn::File = match syn::parse2(skeleton) {
        Ok(f) => f,
        Err(e) => panic!("rotor-gen emitted an invalid skeleton ({e}); this is a bug"),
    };
    let meta = &m.meta;
    let (n, np) = (meta.coordinates.len(), meta.params.len());
    let nrep = meta.report_len();
    let ins = model_inputs(n, np);
    let pins: Vec<syn::Expr> = (0..np).map(|j| ast::index("p", j)).collect();
    let mut tangent_ins = ins.clone();
    tangent_ins.extend((0..n).map(|j| ast::index("dq", j)));
    tangent_ins.extend((0..np).map(|j| ast::index("dp", j)));
    let nn = n * n;
    for item in &mut file.items {
        let syn::Item::Impl(imp) = item else { continue };
        for it in &mut imp.items {
            let syn::ImplItem::Fn(f) = it else { continue };
            let body = match f.sig.ident.to_string().as_str() {
                "residual" => tape_stmts(&m.residual, &ins, &[("r", n), ("jac", nn)]),
                "residual_value" => tape_stmts(&m.residual_value, &ins, &[("r", n)]),
                "matrices" => tape_stmts(
                    &m.matrices,
                    &ins,
                    &[("m", nn), ("a2", nn), ("c2", nn), ("a1", nn), ("b1", nn)],
                ),
                "report" => tape_stmts(&m.report, &ins, &[("val", nrep), ("jac", nrep * n)]),
                "derived_values" => tape_stmts(&m.derived, &pins, &[("out", meta.derived.len())]),
                "residual_params" => tape_stmts(&m.residual_params, &ins, &[("out", n * np)]),
                "damping_terms" => {
                    tape_stmts(&m.damping, &ins, &[("out", meta.damping.len() * nn)])
                }
                "kinetic_terms" => {
                    tape_stmts(&m.kinetic, &ins, &[("out", meta.kinetic.len() * nn)])
                }
                "loss_terms" => tape_stmts(&m.loss, &ins, &[("out", meta.loss.len() * nn)]),
                "matrices_tangent" => tape_stmts(
                    &m.matrices_tangent,
                    &tangent_ins,
                    &[("m", nn), ("a2", nn), ("c2", nn), ("a1", nn), ("b1", nn)],
                ),
                _ => continue,
            };
            f.block.stmts.extend(body);
        }
    }
    file
}

/// Format a syntax tree as Rust source (prettyplease).
pub fn format_file(file: &syn::File) -> String {
    prettyplease::unparse(file)
}

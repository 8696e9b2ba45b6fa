//! Common-subexpression elimination over many outputs into a flat
//! instruction list (a "tape") that an interpreter and a code emitter walk
//! alike.
//!
//! The arena is already hash-consed, so CSE is a reachability walk in id
//! order (children before parents). On the way, `a + (−b)` becomes one
//! subtraction, `a · (1/b)` one division and `x²` one multiplication, and the
//! negation or reciprocal is only computed if something else needs it.

use std::fmt;

use crate::expr::{Ctx, Id, Node, recip0};

/// One instruction. Operands are indices of earlier instructions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Op {
    /// The `k`-th input.
    Input(u32),
    /// A constant.
    Const(f64),
    /// `a + b`.
    Add(u32, u32),
    /// `a − b`.
    Sub(u32, u32),
    /// `a · b`.
    Mul(u32, u32),
    /// `a / b`.
    Div(u32, u32),
    /// `−a`.
    Neg(u32),
    /// `1 / a`.
    Recip(u32),
    /// `a²`.
    Square(u32),
    /// `a^k` (`|k| ≥ 3` or `k = −2`).
    Powi(u32, i32),
    /// `a^b`.
    Powf(u32, u32),
    /// `sin a`.
    Sin(u32),
    /// `cos a`.
    Cos(u32),
    /// `√a`.
    Sqrt(u32),
    /// `exp a`.
    Exp(u32),
    /// `ln a`.
    Ln(u32),
    /// `1/a` if finite and non-zero, else 0.
    Recip0(u32),
}

impl Op {
    /// Arithmetic cost in elementary operations (inputs and constants are
    /// free; `a^k` counts its multiplications by repeated squaring).
    pub fn cost(&self) -> usize {
        match *self {
            Op::Input(_) | Op::Const(_) => 0,
            Op::Powi(_, k) => {
                let k = k.unsigned_abs();
                let muls = (31 - k.leading_zeros()) + k.count_ones() - 1;
                muls as usize + usize::from(k != 0 && self.is_negative_power())
            }
            _ => 1,
        }
    }

    fn is_negative_power(&self) -> bool {
        matches!(*self, Op::Powi(_, k) if k < 0)
    }
}

/// Operation counts of a tape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpCounts {
    /// Operations if each output were expanded as a tree (no sharing),
    /// saturating at `u64::MAX`.
    pub tree: u64,
    /// Arithmetic operations on the tape after CSE.
    pub tape: usize,
    /// Transcendental calls (sin, cos, sqrt, exp, ln, powf) among them.
    pub transcendental: usize,
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The tree count saturates: a DAG of shared subexpressions can
        // stand for more tree operations than a u64 holds.
        if self.tree == u64::MAX {
            write!(f, "more than 1.8e19 ops as trees")?;
        } else {
            write!(f, "{} ops as trees", self.tree)?;
        }
        write!(
            f,
            ", {} after CSE ({} transcendental)",
            self.tape, self.transcendental
        )
    }
}

/// A flat program computing several outputs from several inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Tape {
    /// Number of inputs.
    pub n_inputs: usize,
    /// Instructions; instruction `i` defines value `i`.
    pub ops: Vec<Op>,
    /// Value index of each output.
    pub outputs: Vec<u32>,
    /// Operation counts.
    pub counts: OpCounts,
}

/// A tape could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TapeError {
    /// An output depends on a symbol that is not among the inputs.
    UnboundSymbol(String),
}

impl fmt::Display for TapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TapeError::UnboundSymbol(s) => write!(f, "symbol `{s}` is not an input of the tape"),
        }
    }
}

impl std::error::Error for TapeError {}

impl Tape {
    /// Build the tape computing `outputs` from the symbols `inputs` (in order).
    pub fn build(ctx: &Ctx, inputs: &[Id], outputs: &[Id]) -> Result<Tape, TapeError> {
        let Some(top) = outputs.iter().max() else {
            return Ok(Tape {
                n_inputs: inputs.len(),
                ops: Vec::new(),
                outputs: Vec::new(),
                counts: OpCounts {
                    tree: 0,
                    tape: 0,
                    transcendental: 0,
                },
            });
        };
        let nodes: Vec<Node> = ctx.a.borrow().nodes[..=top.index()].to_vec();
        let need = needed(&nodes, outputs);
        let (ops, slot) = emit(ctx, &nodes, &need, inputs)?;
        let tree = ctx.tree_op_count(outputs);
        let outputs: Vec<u32> = outputs.iter().map(|o| slot[o.index()]).collect();
        let tape_ops = ops.iter().map(Op::cost).sum();
        let transcendental = ops
            .iter()
            .filter(|o| {
                matches!(
                    o,
                    Op::Sin(_) | Op::Cos(_) | Op::Sqrt(_) | Op::Exp(_) | Op::Ln(_) | Op::Powf(..)
                )
            })
            .count();
        Ok(Tape {
            n_inputs: inputs.len(),
            ops,
            outputs,
            counts: OpCounts {
                tree,
                tape: tape_ops,
                transcendental,
            },
        })
    }

    /// Length of the work buffer [`Tape::eval`] needs.
    pub fn work_len(&self) -> usize {
        self.ops.len()
    }

    /// Run the tape: `inputs` has `n_inputs` values, `work` at least
    /// [`Tape::work_len`], `out` one slot per output.
    pub fn eval(&self, inputs: &[f64], work: &mut [f64], out: &mut [f64]) {
        for (i, op) in self.ops.iter().enumerate() {
            let v = |k: u32| work[k as usize];
            let x = match *op {
                Op::Input(k) => inputs[k as usize],
                Op::Const(c) => c,
                Op::Add(a, b) => v(a) + v(b),
                Op::Sub(a, b) => v(a) - v(b),
                Op::Mul(a, b) => v(a) * v(b),
                Op::Div(a, b) => v(a) / v(b),
                Op::Neg(a) => -v(a),
                Op::Recip(a) => 1.0 / v(a),
                Op::Square(a) => v(a) * v(a),
                Op::Powi(a, k) => v(a).powi(k),
                Op::Powf(a, b) => v(a).powf(v(b)),
                Op::Sin(a) => v(a).sin(),
                Op::Cos(a) => v(a).cos(),
                Op::Sqrt(a) => v(a).sqrt(),
                Op::Exp(a) => v(a).exp(),
                Op::Ln(a) => v(a).ln(),
                Op::Recip0(a) => recip0(v(a)),
            };
            work[i] = x;
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = work[s as usize];
        }
    }

    /// Convenience: run the tape with freshly allocated buffers.
    pub fn eval_vec(&self, inputs: &[f64]) -> Vec<f64> {
        let mut work = vec![0.0; self.work_len()];
        let mut out = vec![0.0; self.outputs.len()];
        self.eval(inputs, &mut work, &mut out);
        out
    }
}

enum Fused {
    Sub(Id, Id),
    Div(Id, Id),
    Square(Id),
    Plain(Node),
}

/// A node's operands after peepholes: `a + (−b)` is `a − b`, `a · b⁻¹` is
/// `a / b`, `a · a` and `a²` are squares.
fn fused(nodes: &[Node], i: usize) -> Fused {
    let node = nodes[i];
    match node {
        Node::Add(a, b) => match (nodes[a.index()], nodes[b.index()]) {
            (_, Node::Neg(y)) => Fused::Sub(a, y),
            (Node::Neg(x), _) => Fused::Sub(b, x),
            _ => Fused::Plain(node),
        },
        Node::Mul(a, b) => match (nodes[a.index()], nodes[b.index()]) {
            (_, Node::Inv(y)) => Fused::Div(a, y),
            (Node::Inv(x), _) => Fused::Div(b, x),
            _ if a == b => Fused::Square(a),
            _ => Fused::Plain(node),
        },
        Node::Powi(a, 2) => Fused::Square(a),
        _ => Fused::Plain(node),
    }
}

/// Which nodes the tape computes: the outputs and, through their fused
/// operands, everything they read.
fn needed(nodes: &[Node], outputs: &[Id]) -> Vec<bool> {
    let n = nodes.len();
    let mut need = vec![false; n];
    for o in outputs {
        need[o.index()] = true;
    }
    for i in (0..n).rev() {
        if !need[i] {
            continue;
        }
        match fused(nodes, i) {
            Fused::Sub(a, b) | Fused::Div(a, b) => {
                need[a.index()] = true;
                need[b.index()] = true;
            }
            Fused::Square(a) => need[a.index()] = true,
            Fused::Plain(node) => {
                for c in node.children() {
                    need[c.index()] = true;
                }
            }
        }
    }
    need
}

/// The instructions of the needed nodes, in arena order, and each node's
/// slot in them (`u32::MAX` for nodes not computed).
fn emit(
    ctx: &Ctx,
    nodes: &[Node],
    need: &[bool],
    inputs: &[Id],
) -> Result<(Vec<Op>, Vec<u32>), TapeError> {
    let n = nodes.len();
    let input_index: std::collections::HashMap<Id, u32> = inputs
        .iter()
        .enumerate()
        .rev()
        .map(|(k, &x)| (x, k as u32))
        .collect();
    let mut slot = vec![u32::MAX; n];
    let mut ops = Vec::new();
    for i in 0..n {
        if !need[i] {
            continue;
        }
        let s = |id: Id| slot[id.index()];
        let op = match fused(nodes, i) {
            Fused::Sub(a, b) => Op::Sub(s(a), s(b)),
            Fused::Div(a, b) => Op::Div(s(a), s(b)),
            Fused::Square(a) => Op::Square(s(a)),
            Fused::Plain(node) => match node {
                Node::Const(b) => Op::Const(f64::from_bits(b)),
                Node::Sym(_) => {
                    let id = Id(i as u32);
                    match input_index.get(&id) {
                        Some(&k) => Op::Input(k),
                        None => {
                            return Err(TapeError::UnboundSymbol(
                                ctx.symbol_name(id).unwrap_or_default(),
                            ));
                        }
                    }
                }
                Node::Add(a, b) => Op::Add(s(a), s(b)),
                Node::Mul(a, b) => Op::Mul(s(a), s(b)),
                Node::Neg(a) => Op::Neg(s(a)),
                Node::Inv(a) => Op::Recip(s(a)),
                Node::Powi(a, k) => Op::Powi(s(a), k),
                Node::Powf(a, b) => Op::Powf(s(a), s(b)),
                Node::Sin(a) => Op::Sin(s(a)),
                Node::Cos(a) => Op::Cos(s(a)),
                Node::Sqrt(a) => Op::Sqrt(s(a)),
                Node::Exp(a) => Op::Exp(s(a)),
                Node::Ln(a) => Op::Ln(s(a)),
                Node::Recip0(a) => Op::Recip0(s(a)),
            },
        };
        slot[i] = ops.len() as u32;
        ops.push(op);
    }
    Ok((ops, slot))
}

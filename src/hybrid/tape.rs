//! A declared model's expressions compiled to a tape: the expression trees of one phase's
//! rates (or one guard, one event's resets, one margin) flattened into a list of operations
//! over registers, with every repeated sub-expression computed once (hash-consing: the SLIP's
//! leg length, inlined from one `let` into six places, is one square root a stage).
//!
//! Owns the compilation and the evaluation over any scalar, into a caller's register buffer,
//! so a step allocates nothing per evaluation. The arithmetic is the expression IR's own
//! (`Func1::apply`, `Func2::apply`), so a tape's value is the tree's bit for bit. It must not
//! know what the outputs mean.

use std::collections::HashMap;

use crate::expr::{Expr, Func1, Func2, Slot};
use num_dual::DualNum;

/// Where an operation's operand comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Const(f64),
    /// A state (continuous, then discrete) by index.
    State(usize),
    /// A control by index.
    Control(usize),
    /// A slot a declared model's expression cannot hold (the checker binds none): not a
    /// number, so it is caught as a non-finite value, never read as zero.
    Missing,
    Unary(Func1, usize),
    Binary(Func2, usize, usize),
    Powi(usize, i32),
    Powf(usize, f64),
    // The commonest operations by themselves, so that one dispatch evaluates them (a tape's
    // evaluation is most of a declared step's time); each is its `Func` form's arithmetic.
    Neg(usize),
    Sqrt(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
}

impl Op {
    /// The operation in its direct form where it has one. `x^2` is `x * x`: `powi(x, 2)` is
    /// that product bit for bit, in `f64` (repeated squaring from 1) as in num-dual's duals.
    fn direct(self) -> Op {
        match self {
            Op::Unary(Func1::Neg, a) => Op::Neg(a),
            Op::Unary(Func1::Sqrt, a) => Op::Sqrt(a),
            Op::Binary(Func2::Add, a, b) => Op::Add(a, b),
            Op::Binary(Func2::Sub, a, b) => Op::Sub(a, b),
            Op::Binary(Func2::Mul, a, b) => Op::Mul(a, b),
            Op::Binary(Func2::Div, a, b) => Op::Div(a, b),
            Op::Powi(a, 2) => Op::Mul(a, a),
            op => op,
        }
    }
}

/// The hash-consing key of an operation (constants by their bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    State(usize),
    Control(usize),
    Missing,
    Unary(u8, usize),
    Binary(u8, usize, usize),
    Powi(usize, i32),
    Powf(usize, u64),
}

/// Operations in evaluation order and the registers of the outputs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<usize>,
}

struct Builder {
    ops: Vec<Op>,
    seen: HashMap<Key, usize>,
    states: usize,
    controls: usize,
}

impl Builder {
    fn push(&mut self, key: Key, op: Op) -> usize {
        if let Some(&r) = self.seen.get(&key) {
            return r;
        }
        self.ops.push(op.direct());
        let r = self.ops.len() - 1;
        self.seen.insert(key, r);
        r
    }

    fn add(&mut self, e: &Expr) -> usize {
        match e {
            Expr::Const(c) => self.push(Key::Const(c.to_bits()), Op::Const(*c)),
            Expr::Slot(Slot::Declared { index, .. }) if *index < self.states => {
                self.push(Key::State(*index), Op::State(*index))
            }
            Expr::Slot(Slot::Declared { index, .. }) => {
                let k = index - self.states;
                self.push(Key::Control(k), Op::Control(k))
            }
            // The step's ground height is the input after the controls (`Model::step_on`).
            Expr::Slot(Slot::Ground) => {
                self.push(Key::Control(self.controls), Op::Control(self.controls))
            }
            Expr::Slot(_) => self.push(Key::Missing, Op::Missing),
            Expr::Unary(f, a) => {
                let a = self.add(a);
                self.push(Key::Unary(*f as u8, a), Op::Unary(*f, a))
            }
            Expr::Binary(f, a, b) => {
                let (a, b) = (self.add(a), self.add(b));
                self.push(Key::Binary(*f as u8, a, b), Op::Binary(*f, a, b))
            }
            Expr::Powi(a, n) => {
                let a = self.add(a);
                self.push(Key::Powi(a, *n), Op::Powi(a, *n))
            }
            Expr::Powf(a, p) => {
                let a = self.add(a);
                self.push(Key::Powf(a, p.to_bits()), Op::Powf(a, *p))
            }
        }
    }
}

impl Tape {
    /// The tape of `exprs` for a model with `states` states (continuous and discrete) and
    /// `controls` controls: the slots below `states` read states, the rest controls, and
    /// `ground` (the step's ground height) the input after the controls.
    pub fn new(exprs: &[&Expr], states: usize, controls: usize) -> Tape {
        let mut b = Builder {
            ops: Vec::new(),
            seen: HashMap::new(),
            states,
            controls,
        };
        let outputs = exprs.iter().map(|e| b.add(e)).collect();
        Tape {
            ops: b.ops,
            outputs,
        }
    }

    /// Registers an evaluation needs.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// Evaluate at states `s` and inputs `u` (the controls, then the ground height) into `regs` (resized when too short), writing
    /// output `i` to `out[i]`.
    #[inline]
    pub fn eval<D: DualNum<Primitive = f64> + Copy>(
        &self,
        s: &[D],
        u: &[D],
        regs: &mut Vec<D>,
        out: &mut [D],
    ) {
        if regs.len() < self.ops.len() {
            regs.resize(self.ops.len(), D::zero());
        }
        for (i, op) in self.ops.iter().enumerate() {
            let v = match *op {
                Op::Const(c) => D::from(c),
                Op::State(k) => s.get(k).copied().unwrap_or(D::from(f64::NAN)),
                Op::Control(k) => u.get(k).copied().unwrap_or(D::from(f64::NAN)),
                Op::Missing => D::from(f64::NAN),
                Op::Unary(f, a) => f.apply(regs[a]),
                Op::Binary(f, a, b) => f.apply(regs[a], regs[b]),
                Op::Powi(a, n) => regs[a].powi(n),
                Op::Powf(a, p) => regs[a].powf(p),
                Op::Neg(a) => -regs[a],
                Op::Sqrt(a) => regs[a].sqrt(),
                Op::Add(a, b) => regs[a] + regs[b],
                Op::Sub(a, b) => regs[a] - regs[b],
                Op::Mul(a, b) => regs[a] * regs[b],
                Op::Div(a, b) => regs[a] / regs[b],
            };
            regs[i] = v;
        }
        for (o, &r) in out.iter_mut().zip(&self.outputs) {
            *o = regs[r];
        }
    }

    /// The one output of a one-expression tape.
    #[inline]
    pub fn eval1<D: DualNum<Primitive = f64> + Copy>(
        &self,
        s: &[D],
        u: &[D],
        regs: &mut Vec<D>,
    ) -> D {
        let mut out = [D::zero()];
        self.eval(s, u, regs, &mut out);
        out[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::ParamName;

    fn var(i: usize) -> Expr {
        Expr::Slot(Slot::Declared {
            index: i,
            name: ParamName::new("v").expect("short"),
        })
    }

    /// A repeated sub-expression is one operation, and the tape's values are the tree's bit
    /// for bit, for a state and a control.
    #[test]
    fn a_tape_shares_repeats_and_equals_the_tree() {
        let r = Expr::unary(
            Func1::Sqrt,
            Expr::binary(
                Func2::Add,
                Expr::Powi(Box::new(var(0)), 2),
                Expr::Powi(Box::new(var(1)), 2),
            ),
        );
        let a = Expr::binary(
            Func2::Div,
            Expr::binary(Func2::Mul, var(2), var(0)),
            r.clone(),
        );
        let b = Expr::binary(
            Func2::Div,
            Expr::binary(Func2::Mul, var(2), var(1)),
            r.clone(),
        );
        let tape = Tape::new(&[&a, &b], 2, 1);
        // x, y, u, x^2, y^2, +, sqrt, u*x, /, u*y, / : the root once.
        assert_eq!(tape.len(), 11);
        let (s, u) = ([0.3, -1.7], [2.5]);
        let mut regs = Vec::new();
        let mut out = [0.0; 2];
        tape.eval(&s, &u, &mut regs, &mut out);
        let slot = |sl: Slot| match sl {
            Slot::Declared { index, .. } if index < 2 => s[index],
            Slot::Declared { index, .. } => u[index - 2],
            _ => f64::NAN,
        };
        assert_eq!(out[0].to_bits(), a.eval(&slot).to_bits());
        assert_eq!(out[1].to_bits(), b.eval(&slot).to_bits());
    }
}

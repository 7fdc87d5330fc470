//! Expressions of a system written as equations: the tree the parser builds, with names
//! resolved to states and inputs and parameters folded to numbers, and what symbolic
//! differentiation adds (`Sign`, `Choose`).

use crate::special::{dsinc, sinc};
use std::collections::HashSet;
use std::fmt;
use std::sync::Arc;

/// A state or an input, by index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Var {
    State(usize),
    Input(usize),
}

/// A function of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Sinh,
    Cosh,
    Tanh,
    /// `sin(z) / z`, 1 at 0: the factor of a closed-form flow under a constant turn rate
    /// that may be 0 (the vehicle's).
    Sinc,
    /// The derivative of `sinc`, `(z cos z - sin z) / z^2`, 0 at 0.
    Dsinc,
}

impl Func {
    pub const ALL: [Func; 15] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Asin,
        Func::Acos,
        Func::Atan,
        Func::Exp,
        Func::Log,
        Func::Sqrt,
        Func::Abs,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Sinc,
        Func::Dsinc,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Sinc => "sinc",
            Func::Dsinc => "dsinc",
        }
    }

    pub fn by_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Asin => x.asin(),
            Func::Acos => x.acos(),
            Func::Atan => x.atan(),
            Func::Exp => x.exp(),
            Func::Log => x.ln(),
            Func::Sqrt => x.sqrt(),
            Func::Abs => x.abs(),
            Func::Sinh => x.sinh(),
            Func::Cosh => x.cosh(),
            Func::Tanh => x.tanh(),
            Func::Sinc => sinc(x),
            Func::Dsinc => dsinc(x),
        }
    }
}

/// An expression over states and inputs.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Var(Var),
    Neg(Arc<Expr>),
    Add(Arc<Expr>, Arc<Expr>),
    Sub(Arc<Expr>, Arc<Expr>),
    Mul(Arc<Expr>, Arc<Expr>),
    Div(Arc<Expr>, Arc<Expr>),
    /// `base ^ n` for an integer `n`.
    PowI(Arc<Expr>, i32),
    /// `base ^ e` for a real, non-integer `e` (`base >= 0`).
    PowF(Arc<Expr>, f64),
    Call(Func, Arc<Expr>),
    Min(Arc<Expr>, Arc<Expr>),
    Max(Arc<Expr>, Arc<Expr>),
    /// `sign(e)`: -1, 0 or 1 (what `abs` differentiates to).
    Sign(Arc<Expr>),
    /// `if_less` where `a < b`, `otherwise` where `a > b`, either where they are equal (what
    /// `min` and `max` differentiate to; an enclosure takes the hull where `a = b` can be).
    Choose {
        a: Arc<Expr>,
        b: Arc<Expr>,
        if_less: Arc<Expr>,
        otherwise: Arc<Expr>,
    },
}

impl Expr {
    pub fn num(&self) -> Option<f64> {
        match self {
            Expr::Num(v) => Some(*v),
            _ => None,
        }
    }

    /// Whether `v` occurs in the expression.
    pub fn reads(&self, v: Var) -> bool {
        let mut found = false;
        self.visit(&mut |e| found |= matches!(e, Expr::Var(w) if *w == v));
        found
    }

    /// Whether any state occurs in it (else it depends on the inputs alone).
    pub fn reads_state(&self) -> bool {
        let mut found = false;
        self.visit(&mut |e| found |= matches!(e, Expr::Var(Var::State(_))));
        found
    }

    /// Calls `f` once on every distinct node. Definitions and derivatives share subtrees,
    /// so a walk of the tree as written could take exponential time; this one is linear
    /// in the nodes, and iterative, so depth costs no stack.
    pub fn visit(&self, f: &mut impl FnMut(&Expr)) {
        let mut seen: HashSet<*const Expr> = HashSet::new();
        let mut stack: Vec<&Expr> = vec![self];
        while let Some(e) = stack.pop() {
            if !seen.insert(e as *const Expr) {
                continue;
            }
            f(e);
            stack.extend(e.children());
        }
    }

    pub fn children(&self) -> Vec<&Expr> {
        match self {
            Expr::Num(_) | Expr::Var(_) => Vec::new(),
            Expr::Neg(a)
            | Expr::PowI(a, _)
            | Expr::PowF(a, _)
            | Expr::Call(_, a)
            | Expr::Sign(a) => {
                vec![a]
            }
            Expr::Add(a, b)
            | Expr::Sub(a, b)
            | Expr::Mul(a, b)
            | Expr::Div(a, b)
            | Expr::Min(a, b)
            | Expr::Max(a, b) => vec![a, b],
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => vec![a, b, if_less, otherwise],
        }
    }

    /// The distinct nodes of the expression (its size as a graph).
    pub fn node_count(&self) -> usize {
        let mut n = 0;
        self.visit(&mut |_| n += 1);
        n
    }

    /// Binding strength for printing: higher binds tighter.
    fn precedence(&self) -> u8 {
        match self {
            Expr::Add(..) | Expr::Sub(..) => 1,
            Expr::Mul(..) | Expr::Div(..) => 2,
            Expr::Neg(..) => 3,
            Expr::PowI(..) | Expr::PowF(..) => 4,
            Expr::Num(v) if *v < 0.0 => 3,
            _ => 5,
        }
    }
}

/// Whether `a` and `b` are the same expression, as far as a comparison of at most
/// [`SAME_BUDGET`] node pairs can tell: `false` when it cannot, which only forgoes a
/// simplification (never changes a value). Structural equality of shared graphs could
/// take exponential time.
pub fn same(a: &Expr, b: &Expr) -> bool {
    let mut budget = SAME_BUDGET;
    same_within(a, b, &mut budget)
}

/// Node pairs [`same`] compares at most.
pub const SAME_BUDGET: usize = 256;

fn same_within(a: &Expr, b: &Expr, budget: &mut usize) -> bool {
    if std::ptr::eq(a, b) {
        return true;
    }
    if *budget == 0 {
        return false;
    }
    *budget -= 1;
    let shallow = match (a, b) {
        (Expr::Num(x), Expr::Num(y)) => x.to_bits() == y.to_bits(),
        (Expr::Var(x), Expr::Var(y)) => x == y,
        (Expr::PowI(_, m), Expr::PowI(_, n)) => m == n,
        (Expr::PowF(_, x), Expr::PowF(_, y)) => x.to_bits() == y.to_bits(),
        (Expr::Call(f, _), Expr::Call(g, _)) => f == g,
        _ => std::mem::discriminant(a) == std::mem::discriminant(b),
    };
    let (ca, cb) = (a.children(), b.children());
    shallow && ca.len() == cb.len() && ca.iter().zip(&cb).all(|(x, y)| same_within(x, y, budget))
}

/// Prints an expression with the names of its states and inputs. A shared graph can stand
/// for a tree far larger than itself, so printing stops after [`MAX_PRINTED`] characters
/// and says how many distinct operations the rest holds.
pub struct Named<'a> {
    pub expr: &'a Expr,
    pub states: &'a [String],
    pub inputs: &'a [String],
}

/// Characters of one printed expression, at most.
pub const MAX_PRINTED: usize = 2000;

impl Named<'_> {
    fn write(&self, e: &Expr, out: &mut String) {
        use std::fmt::Write as _;
        if out.len() > MAX_PRINTED {
            return;
        }
        // A child printed inside an operator of precedence `p`, in parentheses when it
        // binds less tightly (or equally, on the right of a non-associative operator).
        let wrap = |out: &mut String, c: &Expr, p: u8, strict: bool| {
            let q = c.precedence();
            if q < p || (strict && q == p) {
                out.push('(');
                self.write(c, out);
                out.push(')');
            } else {
                self.write(c, out);
            }
        };
        let binary = |out: &mut String, a: &Expr, op: &str, b: &Expr, p: u8, strict: bool| {
            wrap(out, a, p, false);
            out.push_str(op);
            wrap(out, b, p, strict);
        };
        match e {
            Expr::Num(v) => {
                let _ = write!(out, "{v}");
            }
            Expr::Var(Var::State(i)) => out.push_str(&self.states[*i]),
            Expr::Var(Var::Input(j)) => out.push_str(&self.inputs[*j]),
            Expr::Neg(a) => {
                out.push('-');
                wrap(out, a, 3, false);
            }
            Expr::Add(a, b) => binary(out, a, " + ", b, 1, false),
            Expr::Sub(a, b) => binary(out, a, " - ", b, 1, true),
            Expr::Mul(a, b) => binary(out, a, " * ", b, 2, false),
            Expr::Div(a, b) => binary(out, a, " / ", b, 2, true),
            Expr::PowI(a, n) => {
                wrap(out, a, 4, true);
                let _ = if *n < 0 {
                    write!(out, "^({n})")
                } else {
                    write!(out, "^{n}")
                };
            }
            Expr::PowF(a, x) => {
                wrap(out, a, 4, true);
                let _ = if *x < 0.0 {
                    write!(out, "^({x})")
                } else {
                    write!(out, "^{x}")
                };
            }
            Expr::Call(func, a) => {
                out.push_str(func.name());
                out.push('(');
                self.write(a, out);
                out.push(')');
            }
            Expr::Min(a, b) | Expr::Max(a, b) => {
                out.push_str(if matches!(e, Expr::Min(..)) {
                    "min("
                } else {
                    "max("
                });
                self.write(a, out);
                out.push_str(", ");
                self.write(b, out);
                out.push(')');
            }
            Expr::Sign(a) => {
                out.push_str("sign(");
                self.write(a, out);
                out.push(')');
            }
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => {
                out.push('(');
                self.write(if_less, out);
                out.push_str(" if ");
                self.write(a, out);
                out.push_str(" < ");
                self.write(b, out);
                out.push_str(" else ");
                self.write(otherwise, out);
                out.push(')');
            }
        }
    }
}

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut out = String::new();
        self.write(self.expr, &mut out);
        if out.len() > MAX_PRINTED {
            let cut = (0..=MAX_PRINTED)
                .rev()
                .find(|&i| out.is_char_boundary(i))
                .unwrap_or(0);
            out.truncate(cut);
            write!(
                f,
                "{out} ... (cut at {MAX_PRINTED} characters; {} distinct operations in all)",
                self.expr.node_count()
            )
        } else {
            f.write_str(&out)
        }
    }
}

/// -1, 0 or 1 by the sign of `v` (0 for 0 and NaN).
pub fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

//! Expressions of a system written as equations: the tree the parser builds, with names
//! resolved to states and inputs and parameters folded to numbers, and what symbolic
//! differentiation adds (`Sign`, `Choose`).

use std::fmt;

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
}

impl Func {
    pub const ALL: [Func; 13] = [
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
        }
    }
}

/// An expression over states and inputs.
#[derive(Clone, Debug, PartialEq)]
pub enum Expr {
    Num(f64),
    Var(Var),
    Neg(Box<Expr>),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, Box<Expr>),
    /// `base ^ n` for an integer `n`.
    PowI(Box<Expr>, i32),
    /// `base ^ e` for a real, non-integer `e` (`base >= 0`).
    PowF(Box<Expr>, f64),
    Call(Func, Box<Expr>),
    Min(Box<Expr>, Box<Expr>),
    Max(Box<Expr>, Box<Expr>),
    /// `sign(e)`: -1, 0 or 1 (what `abs` differentiates to).
    Sign(Box<Expr>),
    /// `if_less` where `a < b`, `otherwise` where `a > b`, either where they are equal (what
    /// `min` and `max` differentiate to; an enclosure takes the hull where `a = b` can be).
    Choose {
        a: Box<Expr>,
        b: Box<Expr>,
        if_less: Box<Expr>,
        otherwise: Box<Expr>,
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
        self.visit(&mut |e| found |= *e == Expr::Var(v));
        found
    }

    /// Whether any state occurs in it (else it depends on the inputs alone).
    pub fn reads_state(&self) -> bool {
        let mut found = false;
        self.visit(&mut |e| found |= matches!(e, Expr::Var(Var::State(_))));
        found
    }

    /// Calls `f` on every node, parents first.
    pub fn visit(&self, f: &mut impl FnMut(&Expr)) {
        f(self);
        for c in self.children() {
            c.visit(f);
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

/// Prints an expression with the names of its states and inputs.
pub struct Named<'a> {
    pub expr: &'a Expr,
    pub states: &'a [String],
    pub inputs: &'a [String],
}

impl<'a> Named<'a> {
    fn of<'b>(&self, e: &'b Expr) -> Named<'b>
    where
        'a: 'b,
    {
        Named {
            expr: e,
            states: self.states,
            inputs: self.inputs,
        }
    }
}

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A child printed inside an operator of precedence `p`, in parentheses when it
        // binds less tightly (or equally, on the right of a non-associative operator).
        let wrap = |f: &mut fmt::Formatter<'_>, e: &Expr, p: u8, strict: bool| {
            let q = e.precedence();
            if q < p || (strict && q == p) {
                write!(f, "({})", self.of(e))
            } else {
                write!(f, "{}", self.of(e))
            }
        };
        match self.expr {
            Expr::Num(v) => write!(f, "{v}"),
            Expr::Var(Var::State(i)) => write!(f, "{}", self.states[*i]),
            Expr::Var(Var::Input(j)) => write!(f, "{}", self.inputs[*j]),
            Expr::Neg(a) => {
                write!(f, "-")?;
                wrap(f, a, 3, false)
            }
            Expr::Add(a, b) => {
                wrap(f, a, 1, false)?;
                write!(f, " + ")?;
                wrap(f, b, 1, false)
            }
            Expr::Sub(a, b) => {
                wrap(f, a, 1, false)?;
                write!(f, " - ")?;
                wrap(f, b, 1, true)
            }
            Expr::Mul(a, b) => {
                wrap(f, a, 2, false)?;
                write!(f, " * ")?;
                wrap(f, b, 2, false)
            }
            Expr::Div(a, b) => {
                wrap(f, a, 2, false)?;
                write!(f, " / ")?;
                wrap(f, b, 2, true)
            }
            Expr::PowI(a, n) => {
                wrap(f, a, 4, true)?;
                write!(
                    f,
                    "^{}",
                    if *n < 0 {
                        format!("({n})")
                    } else {
                        n.to_string()
                    }
                )
            }
            Expr::PowF(a, e) => {
                wrap(f, a, 4, true)?;
                write!(
                    f,
                    "^{}",
                    if *e < 0.0 {
                        format!("({e})")
                    } else {
                        e.to_string()
                    }
                )
            }
            Expr::Call(func, a) => write!(f, "{}({})", func.name(), self.of(a)),
            Expr::Min(a, b) => write!(f, "min({}, {})", self.of(a), self.of(b)),
            Expr::Max(a, b) => write!(f, "max({}, {})", self.of(a), self.of(b)),
            Expr::Sign(a) => write!(f, "sign({})", self.of(a)),
            Expr::Choose {
                a,
                b,
                if_less,
                otherwise,
            } => write!(
                f,
                "({} if {} < {} else {})",
                self.of(if_less),
                self.of(a),
                self.of(b),
                self.of(otherwise)
            ),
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

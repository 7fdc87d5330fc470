//! The expression language of `[system] kind = "ode"`: numbers, names, `+ - * /`, unary
//! minus, `^` (right-associative, binding tighter than unary minus: `-x^2` is `-(x^2)`),
//! parentheses, the functions of [`Func`], `min` and `max` of two arguments, and `pi`.
//!
//! Parsing gives a [`Syntax`] tree that keeps each name with its column; [`resolve`] then
//! turns names into states, inputs, parameters (numbers) and definitions (their trees),
//! folding constants, so an error can point at the column of what is wrong.

use super::expr::{Expr, Func, Var};
use std::collections::HashMap;
use std::sync::Arc;

/// How deeply an expression may nest: parentheses, calls, unary minus, and each term of a
/// chain (`a + b + c` is two levels) count, and a definition counts as deep as it is where
/// it is used. Every pass over an expression (differentiation, compiling, printing) may
/// recurse this deep, so the limit keeps them far from the stack's end.
pub const MAX_DEPTH: usize = 300;

/// What went wrong, and at which column (1-based, in characters) of the expression.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("column {column}: {message}")]
pub struct ParseError {
    pub column: usize,
    pub message: String,
}

fn error<T>(column: usize, message: impl Into<String>) -> Result<T, ParseError> {
    Err(ParseError {
        column,
        message: message.into(),
    })
}

/// An expression as written, names unresolved.
#[derive(Clone, Debug, PartialEq)]
pub enum Syntax {
    Num(f64),
    Name {
        name: String,
        column: usize,
    },
    Neg(Box<Syntax>),
    Binary(char, Box<Syntax>, Box<Syntax>, usize),
    Call {
        name: String,
        column: usize,
        args: Vec<Syntax>,
    },
}

impl Syntax {
    /// Every name the expression reads (not the functions it calls).
    pub fn names(&self, out: &mut Vec<(String, usize)>) {
        match self {
            Syntax::Num(_) => {}
            Syntax::Name { name, column } => out.push((name.clone(), *column)),
            Syntax::Neg(a) => a.names(out),
            Syntax::Binary(_, a, b, _) => {
                a.names(out);
                b.names(out);
            }
            Syntax::Call { args, .. } => args.iter().for_each(|a| a.names(out)),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Num(f64),
    Name(String),
    Op(char),
    End,
}

fn tokens(text: &str) -> Result<Vec<(Token, usize)>, ParseError> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let column = i + 1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            // An exponent: 1e-3, 2.5E+4.
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let literal: String = chars[start..i].iter().collect();
            match literal.parse::<f64>() {
                Ok(v) if v.is_finite() => out.push((Token::Num(v), column)),
                Ok(_) => {
                    return error(column, format!("`{literal}` is too large for a float"));
                }
                Err(_) => return error(column, format!("`{literal}` is not a number")),
            }
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push((Token::Name(chars[start..i].iter().collect()), column));
        } else if "+-*/^(),".contains(c) {
            out.push((Token::Op(c), column));
            i += 1;
        } else {
            return error(column, format!("unexpected character `{c}`"));
        }
    }
    out.push((Token::End, chars.len() + 1));
    Ok(out)
}

struct Parser {
    tokens: Vec<(Token, usize)>,
    at: usize,
    /// Open parentheses, calls and unary operators around the current token.
    nesting: usize,
}

fn too_deep<T>(column: usize) -> Result<T, ParseError> {
    error(
        column,
        format!(
            "the expression nests deeper than {MAX_DEPTH} levels (parentheses, calls, unary \
             minus and each term of a chain count); split it with definitions"
        ),
    )
}

/// A parsed node and the depth of its tree.
type Parsed = (Syntax, usize);

fn binary(op: char, (a, da): Parsed, (b, db): Parsed, column: usize) -> Result<Parsed, ParseError> {
    let depth = 1 + da.max(db);
    if depth > MAX_DEPTH {
        return too_deep(column);
    }
    Ok((Syntax::Binary(op, Box::new(a), Box::new(b), column), depth))
}

impl Parser {
    fn peek(&self) -> &Token {
        &self.tokens[self.at].0
    }

    fn column(&self) -> usize {
        self.tokens[self.at].1
    }

    fn next(&mut self) -> (Token, usize) {
        let t = self.tokens[self.at].clone();
        if self.at + 1 < self.tokens.len() {
            self.at += 1;
        }
        t
    }

    fn expect(&mut self, c: char) -> Result<(), ParseError> {
        match self.next() {
            (Token::Op(d), _) if d == c => Ok(()),
            (t, column) => error(column, format!("expected `{c}`, found {}", describe(&t))),
        }
    }

    /// Enters one level of nesting at the current token, or refuses it.
    fn enter(&mut self) -> Result<(), ParseError> {
        self.nesting += 1;
        if self.nesting > MAX_DEPTH {
            return too_deep(self.column());
        }
        Ok(())
    }

    fn sum(&mut self) -> Result<Parsed, ParseError> {
        self.enter()?;
        let mut left = self.product()?;
        while let Token::Op(c @ ('+' | '-')) = *self.peek() {
            let column = self.column();
            self.next();
            let right = self.product()?;
            left = binary(c, left, right, column)?;
        }
        self.nesting -= 1;
        Ok(left)
    }

    fn product(&mut self) -> Result<Parsed, ParseError> {
        let mut left = self.unary()?;
        while let Token::Op(c @ ('*' | '/')) = *self.peek() {
            let column = self.column();
            self.next();
            let right = self.unary()?;
            left = binary(c, left, right, column)?;
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Parsed, ParseError> {
        if let Token::Op(c @ ('-' | '+')) = *self.peek() {
            self.enter()?;
            self.next();
            let (inner, depth) = self.unary()?;
            self.nesting -= 1;
            return Ok(if c == '-' {
                (Syntax::Neg(Box::new(inner)), depth + 1)
            } else {
                (inner, depth)
            });
        }
        self.power()
    }

    fn power(&mut self) -> Result<Parsed, ParseError> {
        let base = self.atom()?;
        if *self.peek() == Token::Op('^') {
            let column = self.column();
            self.next();
            self.enter()?;
            let exponent = self.unary()?;
            self.nesting -= 1;
            return binary('^', base, exponent, column);
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Parsed, ParseError> {
        match self.next() {
            (Token::Num(v), _) => Ok((Syntax::Num(v), 1)),
            (Token::Name(name), column) => {
                if *self.peek() != Token::Op('(') {
                    return Ok((Syntax::Name { name, column }, 1));
                }
                self.next();
                let (first, mut depth) = self.sum()?;
                let mut args = vec![first];
                while *self.peek() == Token::Op(',') {
                    self.next();
                    let (arg, d) = self.sum()?;
                    depth = depth.max(d);
                    args.push(arg);
                }
                self.expect(')')?;
                if depth + 1 > MAX_DEPTH {
                    return too_deep(column);
                }
                Ok((Syntax::Call { name, column, args }, depth + 1))
            }
            (Token::Op('('), _) => {
                let inner = self.sum()?;
                self.expect(')')?;
                Ok(inner)
            }
            (t, column) => error(
                column,
                format!("expected a number, a name or `(`, found {}", describe(&t)),
            ),
        }
    }
}

fn describe(t: &Token) -> String {
    match t {
        Token::Num(v) => format!("the number {v}"),
        Token::Name(n) => format!("`{n}`"),
        Token::Op(c) => format!("`{c}`"),
        Token::End => "the end".into(),
    }
}

/// Parses an expression (names unresolved).
pub fn parse(text: &str) -> Result<Syntax, ParseError> {
    let mut p = Parser {
        tokens: tokens(text)?,
        at: 0,
        nesting: 0,
    };
    if *p.peek() == Token::End {
        return error(1, "the expression is empty");
    }
    let (tree, _) = p.sum()?;
    match p.next() {
        (Token::End, _) => Ok(tree),
        (t, column) => error(
            column,
            format!("expected an operator or the end, found {}", describe(&t)),
        ),
    }
}

/// What a name can stand for.
#[derive(Clone, Debug, Default)]
pub struct Scope {
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub parameters: HashMap<String, f64>,
    /// Definitions resolved so far, with their depth.
    pub definitions: HashMap<String, (Expr, usize)>,
    /// Subexpressions that folding dropped (`e` in `0 * e`, `e ^ 0`; `1 / e` for `0 / e`):
    /// they hold no value, but they must still be defined where the expression is, so the
    /// caller encloses them too.
    pub guards: Vec<Expr>,
}

impl Scope {
    fn lookup(&self, name: &str) -> Option<(Expr, usize)> {
        if let Some(i) = self.states.iter().position(|s| s == name) {
            return Some((Expr::Var(Var::State(i)), 1));
        }
        if let Some(j) = self.inputs.iter().position(|s| s == name) {
            return Some((Expr::Var(Var::Input(j)), 1));
        }
        if let Some(v) = self.parameters.get(name) {
            return Some((Expr::Num(*v), 1));
        }
        if let Some(e) = self.definitions.get(name) {
            return Some(e.clone());
        }
        (name == "pi").then_some((Expr::Num(std::f64::consts::PI), 1))
    }

    /// Every name in scope, for messages.
    pub fn known(&self) -> String {
        let mut parts = Vec::new();
        let list = |v: &mut Vec<String>| {
            v.sort();
            v.join(", ")
        };
        if !self.states.is_empty() {
            parts.push(format!("states {}", self.states.join(", ")));
        }
        if !self.inputs.is_empty() {
            parts.push(format!("inputs {}", self.inputs.join(", ")));
        }
        if !self.parameters.is_empty() {
            parts.push(format!(
                "parameters {}",
                list(&mut self.parameters.keys().cloned().collect())
            ));
        }
        if !self.definitions.is_empty() {
            parts.push(format!(
                "definitions {}",
                list(&mut self.definitions.keys().cloned().collect())
            ));
        }
        parts.push("pi".into());
        parts.join("; ")
    }
}

/// Resolves names and folds constants: an unknown name, a wrong number of arguments, an
/// exponent that is not a number, a constant that folds to a value that is not finite
/// (`log(-1)`, `0/0`, `exp(1000)`) or a depth beyond [`MAX_DEPTH`] once definitions are
/// inlined is an error at its column.
pub fn resolve(tree: &Syntax, scope: &mut Scope) -> Result<Expr, ParseError> {
    resolve_deep(tree, scope).map(|(e, _)| e)
}

/// [`resolve`], with the depth of the result.
pub fn resolve_deep(tree: &Syntax, scope: &mut Scope) -> Result<(Expr, usize), ParseError> {
    // A folded constant must be a number; a node must not nest too deep.
    let checked = |e: Expr, depth: usize, column: usize| -> Result<(Expr, usize), ParseError> {
        if let Some(v) = e.num()
            && !v.is_finite()
        {
            return error(
                column,
                format!("its constants fold to {v}: they leave a function's domain or overflow"),
            );
        }
        if depth > MAX_DEPTH {
            return too_deep(column);
        }
        Ok((e, depth))
    };
    Ok(match tree {
        Syntax::Num(v) => (Expr::Num(*v), 1),
        Syntax::Name { name, column } => match scope.lookup(name) {
            Some(e) => e,
            None if Func::by_name(name).is_some() || name == "min" || name == "max" => {
                return error(
                    *column,
                    format!("`{name}` is a function: write `{name}(...)`"),
                );
            }
            None => {
                return error(
                    *column,
                    format!("unknown name `{name}`; the names are {}", scope.known()),
                );
            }
        },
        Syntax::Neg(a) => {
            let (a, d) = resolve_deep(a, scope)?;
            (neg(a), d + 1)
        }
        Syntax::Binary(op, a, b, column) => {
            let ((a, da), (b, db)) = (resolve_deep(a, scope)?, resolve_deep(b, scope)?);
            let depth = 1 + da.max(db);
            let constant = |e: &Expr| e.num().is_some();
            let e = match op {
                '+' => add(a, b),
                '-' => sub(a, b),
                '*' => {
                    if a.num() == Some(0.0) && !constant(&b) {
                        scope.guards.push(b.clone());
                    } else if b.num() == Some(0.0) && !constant(&a) {
                        scope.guards.push(a.clone());
                    }
                    mul(a, b)
                }
                '/' => match (a.num(), b.num()) {
                    // `0 / 0` is not 0.
                    (Some(x), Some(y)) => Expr::Num(x / y),
                    (Some(0.0), None) => {
                        scope.guards.push(div(Expr::Num(1.0), b.clone()));
                        div(a, b)
                    }
                    _ => div(a, b),
                },
                '^' => {
                    let Some(e) = b.num() else {
                        return error(
                            *column,
                            "the exponent of `^` must be a number (or parameters)",
                        );
                    };
                    if e == 0.0 && !constant(&a) {
                        scope.guards.push(a.clone());
                    }
                    pow(a, e)
                }
                _ => unreachable!("the parser makes no other operator"),
            };
            checked(e, depth, *column)?
        }
        Syntax::Call { name, column, args } => {
            let mut resolved = Vec::with_capacity(args.len());
            let mut depth = 0;
            for a in args {
                let (e, d) = resolve_deep(a, scope)?;
                depth = depth.max(d);
                resolved.push(e);
            }
            let arity = |n: usize| {
                if resolved.len() == n {
                    Ok(())
                } else {
                    error(
                        *column,
                        format!(
                            "`{name}` takes {n} argument{}, found {}",
                            if n == 1 { "" } else { "s" },
                            resolved.len()
                        ),
                    )
                }
            };
            let e = match (name.as_str(), Func::by_name(name)) {
                ("min" | "max", _) => {
                    arity(2)?;
                    let mut it = resolved.into_iter();
                    let (a, b) = (it.next().expect("two"), it.next().expect("two"));
                    match (name.as_str(), a.num(), b.num()) {
                        ("min", Some(x), Some(y)) => Expr::Num(x.min(y)),
                        ("max", Some(x), Some(y)) => Expr::Num(x.max(y)),
                        ("min", _, _) => Expr::Min(Arc::new(a), Arc::new(b)),
                        _ => Expr::Max(Arc::new(a), Arc::new(b)),
                    }
                }
                (_, Some(f)) => {
                    arity(1)?;
                    let a = resolved.into_iter().next().expect("one");
                    match a.num() {
                        Some(x) => Expr::Num(f.apply(x)),
                        None => Expr::Call(f, Arc::new(a)),
                    }
                }
                _ => {
                    return error(
                        *column,
                        format!(
                            "unknown function `{name}`; the functions are {}, min, max",
                            Func::ALL.map(Func::name).join(", ")
                        ),
                    );
                }
            };
            checked(e, depth + 1, *column)?
        }
    })
}

// Constructors that fold numbers and drop neutral elements, so derivatives stay readable.
// Folding changes no value: it performs the same operations the tree would.

pub fn neg(a: Expr) -> Expr {
    match a {
        Expr::Num(v) => Expr::Num(-v),
        Expr::Neg(x) => Arc::unwrap_or_clone(x),
        a => Expr::Neg(Arc::new(a)),
    }
}

pub fn add(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) => Expr::Num(x + y),
        (Some(0.0), _) => b,
        (_, Some(0.0)) => a,
        _ => Expr::Add(Arc::new(a), Arc::new(b)),
    }
}

pub fn sub(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) => Expr::Num(x - y),
        (_, Some(0.0)) => a,
        (Some(0.0), _) => neg(b),
        _ => Expr::Sub(Arc::new(a), Arc::new(b)),
    }
}

pub fn mul(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) => Expr::Num(x * y),
        (Some(0.0), _) | (_, Some(0.0)) => Expr::Num(0.0),
        (Some(1.0), _) => b,
        (_, Some(1.0)) => a,
        (Some(-1.0), _) => neg(b),
        (_, Some(-1.0)) => neg(a),
        _ => Expr::Mul(Arc::new(a), Arc::new(b)),
    }
}

pub fn div(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) if y != 0.0 => Expr::Num(x / y),
        (Some(0.0), _) => Expr::Num(0.0),
        (_, Some(1.0)) => a,
        _ => Expr::Div(Arc::new(a), Arc::new(b)),
    }
}

pub fn pow(a: Expr, e: f64) -> Expr {
    if e == 0.0 {
        return Expr::Num(1.0);
    }
    if e == 1.0 {
        return a;
    }
    if let Some(x) = a.num() {
        return Expr::Num(x.powf(e));
    }
    if e.fract() == 0.0 && e.abs() <= 1024.0 {
        Expr::PowI(Arc::new(a), e as i32)
    } else {
        Expr::PowF(Arc::new(a), e)
    }
}

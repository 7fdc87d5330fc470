//! The expression language of `[system] kind = "ode"`: numbers, names, `+ - * /`, unary
//! minus, `^` (right-associative, binding tighter than unary minus: `-x^2` is `-(x^2)`),
//! parentheses, the functions of [`Func`], `min` and `max` of two arguments, and `pi`.
//!
//! Parsing gives a [`Syntax`] tree that keeps each name with its column; [`resolve`] then
//! turns names into states, inputs, parameters (numbers) and definitions (their trees),
//! folding constants, so an error can point at the column of what is wrong.

use super::expr::{Expr, Func, Var};
use std::collections::HashMap;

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
                Ok(v) => out.push((Token::Num(v), column)),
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

    fn sum(&mut self) -> Result<Syntax, ParseError> {
        let mut left = self.product()?;
        while let Token::Op(c @ ('+' | '-')) = *self.peek() {
            let column = self.column();
            self.next();
            let right = self.product()?;
            left = Syntax::Binary(c, Box::new(left), Box::new(right), column);
        }
        Ok(left)
    }

    fn product(&mut self) -> Result<Syntax, ParseError> {
        let mut left = self.unary()?;
        while let Token::Op(c @ ('*' | '/')) = *self.peek() {
            let column = self.column();
            self.next();
            let right = self.unary()?;
            left = Syntax::Binary(c, Box::new(left), Box::new(right), column);
        }
        Ok(left)
    }

    fn unary(&mut self) -> Result<Syntax, ParseError> {
        if *self.peek() == Token::Op('-') {
            self.next();
            return Ok(Syntax::Neg(Box::new(self.unary()?)));
        }
        if *self.peek() == Token::Op('+') {
            self.next();
            return self.unary();
        }
        self.power()
    }

    fn power(&mut self) -> Result<Syntax, ParseError> {
        let base = self.atom()?;
        if *self.peek() == Token::Op('^') {
            let column = self.column();
            self.next();
            let exponent = self.unary()?;
            return Ok(Syntax::Binary(
                '^',
                Box::new(base),
                Box::new(exponent),
                column,
            ));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Syntax, ParseError> {
        match self.next() {
            (Token::Num(v), _) => Ok(Syntax::Num(v)),
            (Token::Name(name), column) => {
                if *self.peek() != Token::Op('(') {
                    return Ok(Syntax::Name { name, column });
                }
                self.next();
                let mut args = vec![self.sum()?];
                while *self.peek() == Token::Op(',') {
                    self.next();
                    args.push(self.sum()?);
                }
                self.expect(')')?;
                Ok(Syntax::Call { name, column, args })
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
    };
    if *p.peek() == Token::End {
        return error(1, "the expression is empty");
    }
    let tree = p.sum()?;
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
    /// Definitions resolved so far.
    pub definitions: HashMap<String, Expr>,
}

impl Scope {
    fn lookup(&self, name: &str) -> Option<Expr> {
        if let Some(i) = self.states.iter().position(|s| s == name) {
            return Some(Expr::Var(Var::State(i)));
        }
        if let Some(j) = self.inputs.iter().position(|s| s == name) {
            return Some(Expr::Var(Var::Input(j)));
        }
        if let Some(v) = self.parameters.get(name) {
            return Some(Expr::Num(*v));
        }
        if let Some(e) = self.definitions.get(name) {
            return Some(e.clone());
        }
        (name == "pi").then_some(Expr::Num(std::f64::consts::PI))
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

/// Resolves names and folds constants: an unknown name, a wrong number of arguments or an
/// exponent that is not a number is an error at its column.
pub fn resolve(tree: &Syntax, scope: &Scope) -> Result<Expr, ParseError> {
    Ok(match tree {
        Syntax::Num(v) => Expr::Num(*v),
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
        Syntax::Neg(a) => neg(resolve(a, scope)?),
        Syntax::Binary(op, a, b, column) => {
            let (a, b) = (resolve(a, scope)?, resolve(b, scope)?);
            match op {
                '+' => add(a, b),
                '-' => sub(a, b),
                '*' => mul(a, b),
                '/' => div(a, b),
                '^' => {
                    let Some(e) = b.num() else {
                        return error(
                            *column,
                            "the exponent of `^` must be a number (or parameters)",
                        );
                    };
                    pow(a, e)
                }
                _ => unreachable!("the parser makes no other operator"),
            }
        }
        Syntax::Call { name, column, args } => {
            let resolved: Vec<Expr> = args
                .iter()
                .map(|a| resolve(a, scope))
                .collect::<Result<_, _>>()?;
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
            match (name.as_str(), Func::by_name(name)) {
                ("min" | "max", _) => {
                    arity(2)?;
                    let mut it = resolved.into_iter();
                    let (a, b) = (it.next().expect("two"), it.next().expect("two"));
                    match (name.as_str(), a.num(), b.num()) {
                        ("min", Some(x), Some(y)) => Expr::Num(x.min(y)),
                        ("max", Some(x), Some(y)) => Expr::Num(x.max(y)),
                        ("min", _, _) => Expr::Min(Box::new(a), Box::new(b)),
                        _ => Expr::Max(Box::new(a), Box::new(b)),
                    }
                }
                (_, Some(f)) => {
                    arity(1)?;
                    let a = resolved.into_iter().next().expect("one");
                    match a.num() {
                        Some(x) => Expr::Num(f.apply(x)),
                        None => Expr::Call(f, Box::new(a)),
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
            }
        }
    })
}

// Constructors that fold numbers and drop neutral elements, so derivatives stay readable.
// Folding changes no value: it performs the same operations the tree would.

pub fn neg(a: Expr) -> Expr {
    match a {
        Expr::Num(v) => Expr::Num(-v),
        Expr::Neg(x) => *x,
        a => Expr::Neg(Box::new(a)),
    }
}

pub fn add(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) => Expr::Num(x + y),
        (Some(0.0), _) => b,
        (_, Some(0.0)) => a,
        _ => Expr::Add(Box::new(a), Box::new(b)),
    }
}

pub fn sub(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) => Expr::Num(x - y),
        (_, Some(0.0)) => a,
        (Some(0.0), _) => neg(b),
        _ => Expr::Sub(Box::new(a), Box::new(b)),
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
        _ => Expr::Mul(Box::new(a), Box::new(b)),
    }
}

pub fn div(a: Expr, b: Expr) -> Expr {
    match (a.num(), b.num()) {
        (Some(x), Some(y)) if y != 0.0 => Expr::Num(x / y),
        (Some(0.0), _) => Expr::Num(0.0),
        (_, Some(1.0)) => a,
        _ => Expr::Div(Box::new(a), Box::new(b)),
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
        Expr::PowI(Box::new(a), e as i32)
    } else {
        Expr::PowF(Box::new(a), e)
    }
}

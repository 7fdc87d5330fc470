//! Systems written as equations: an experiment file gives `xdot = f(x, u)` as text, and
//! everything soundness needs is derived from it: the Jacobian by symbolic differentiation,
//! enclosures of `f` and of every Jacobian entry over any box in outward-rounded interval
//! arithmetic, the Metzler growth bound, and the dimensions `f` does not read.

mod codegen;
pub mod compiled;
pub mod diff;
pub mod eval;
pub mod expr;
pub mod flow;
pub mod inequality;
pub mod parse;
pub mod periodicity;
pub mod refine;
pub mod start_terms;
pub mod tape;
pub mod taylor;

use crate::interval::{Interval, IntervalError};
use expr::{Expr, Named, Var};
use parse::{ParseError, Scope, Syntax};
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap, HashMap};
use tape::{IntervalTape, Tape};

/// Why equations were refused: the key of the experiment file, the expression and the
/// column where it applies.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct ModelError {
    pub key: String,
    pub expression: Option<String>,
    pub column: Option<usize>,
    pub message: String,
}

impl ModelError {
    fn describe(&self) -> String {
        match (&self.expression, self.column) {
            (Some(e), Some(c)) => format!("{}, column {c}: {}", quote(e, c), self.message),
            (Some(e), None) => format!("{}: {}", quote(e, 1), self.message),
            _ => self.message.clone(),
        }
    }

    fn at(key: String, text: &str, e: ParseError) -> Self {
        Self {
            key,
            expression: Some(text.to_string()),
            column: Some(e.column),
            message: e.message,
        }
    }

    fn plain(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            expression: None,
            column: None,
            message: message.into(),
        }
    }
}

/// Characters of an expression a message quotes at most.
const QUOTED: usize = 80;

/// `text` as a message quotes it: whole when short, else the [`QUOTED`] characters around
/// `column`, with `...` where it is cut and its length.
fn quote(text: &str, column: usize) -> String {
    let chars: Vec<char> = text.chars().collect();
    if chars.len() <= QUOTED {
        return format!("`{text}`");
    }
    let start = column
        .saturating_sub(QUOTED / 2 + 1)
        .min(chars.len() - QUOTED);
    let end = start + QUOTED;
    format!(
        "`{}{}{}` ({} characters)",
        if start > 0 { "..." } else { "" },
        chars[start..end].iter().collect::<String>(),
        if end < chars.len() { "..." } else { "" },
        chars.len()
    )
}

/// The equations as an experiment file writes them.
#[derive(Clone, Copy, Debug)]
pub struct Equations<'a> {
    pub states: &'a [String],
    pub inputs: &'a [String],
    pub parameters: &'a BTreeMap<String, f64>,
    pub definitions: &'a BTreeMap<String, String>,
    pub f: &'a [String],
}

/// A system of equations, parsed, with its Jacobian. The tapes that enclose and evaluate
/// `f` and the Jacobian are compiled from them when the model is made: read the fields,
/// and change a derivative only through [`Model::with_derivative`].
#[derive(Clone, Debug)]
pub struct Model {
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    /// `f_i`, definitions inlined and parameters folded.
    pub f: Vec<Expr>,
    /// `jacobian[i][j] = d f_i / d x_j`.
    pub jacobian: Vec<Vec<Expr>>,
    /// The text of each `f_i`, for messages.
    pub f_text: Vec<String>,
    /// The closed-form flow the file gives, if it gives one.
    pub flow: Option<flow::Flow>,
    /// What folding dropped from each `f_i` and definition (`e` of `0 * e`), with the key
    /// it came from: it must be defined over X all the same.
    pub guards: Vec<(String, String, Expr)>,
    /// `f`, the Jacobian's entries row by row, and the guards, compiled for enclosures.
    field_tape: IntervalTape,
    jacobian_tape: IntervalTape,
    guard_tape: IntervalTape,
    /// The Jacobian's entries compiled for evaluation at points.
    jacobian_points: Tape,
}

fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && chars.all(|c| c.is_alphanumeric() || c == '_')
}

impl Model {
    pub fn new(eq: &Equations<'_>) -> Result<Self, ModelError> {
        Self::with_flow(eq, None)
    }

    /// The model of `eq` with the closed-form flow `flow` (one expression per state, over
    /// the states' start values, the inputs and the time `t`), parsed but not yet checked
    /// ([`flow::Flow::check`]).
    pub fn with_flow(eq: &Equations<'_>, flow: Option<&[String]>) -> Result<Self, ModelError> {
        // Names: distinct, well formed, and neither a function nor `pi`.
        let mut seen: Vec<(&str, &str)> = Vec::new();
        let groups: [(&str, Vec<&String>); 4] = [
            ("system.states", eq.states.iter().collect()),
            ("system.inputs", eq.inputs.iter().collect()),
            ("system.parameters", eq.parameters.keys().collect()),
            ("system.definitions", eq.definitions.keys().collect()),
        ];
        for (key, names) in &groups {
            for name in names {
                if !is_name(name) {
                    return Err(ModelError::plain(
                        *key,
                        format!(
                            "`{name}` is not a name (letters, digits and `_`, not first a digit)"
                        ),
                    ));
                }
                if expr::Func::by_name(name).is_some()
                    || ["min", "max", "pi"].contains(&name.as_str())
                {
                    return Err(ModelError::plain(
                        *key,
                        format!("`{name}` is a built-in name"),
                    ));
                }
                if let Some((_, other)) = seen.iter().find(|(n, _)| n == name) {
                    return Err(ModelError::plain(
                        *key,
                        format!("`{name}` is also named in {other}"),
                    ));
                }
                seen.push((name, key));
            }
        }
        if eq.states.is_empty() || eq.inputs.is_empty() {
            return Err(ModelError::plain(
                if eq.states.is_empty() {
                    "system.states"
                } else {
                    "system.inputs"
                },
                "at least one name is needed",
            ));
        }
        if eq.f.len() != eq.states.len() {
            return Err(ModelError::plain(
                "system.f",
                format!(
                    "{} expressions for {} states ({}): one per state",
                    eq.f.len(),
                    eq.states.len(),
                    eq.states.join(", ")
                ),
            ));
        }
        for (name, v) in eq.parameters {
            if !v.is_finite() {
                return Err(ModelError::plain(
                    format!("system.parameters.{name}"),
                    format!("{v} is not finite"),
                ));
            }
        }
        let mut scope = Scope {
            states: eq.states.to_vec(),
            inputs: eq.inputs.to_vec(),
            parameters: eq.parameters.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            definitions: Default::default(),
            guards: Vec::new(),
        };
        // Definitions in the order their dependencies allow (a definition may use any
        // other that does not use it back).
        let mut guards: Vec<(String, String, Expr)> = Vec::new();
        let mut take_guards = |scope: &mut Scope, key: &str, text: &str| {
            guards.extend(
                scope
                    .guards
                    .drain(..)
                    .map(|g| (key.to_string(), text.to_string(), g)),
            );
        };
        let mut parsed: Vec<(String, String, Syntax)> = Vec::new();
        for (name, text) in eq.definitions {
            let key = format!("system.definitions.{name}");
            let tree = parse::parse(text).map_err(|e| ModelError::at(key, text, e))?;
            parsed.push((name.clone(), text.clone(), tree));
        }
        // Kahn's order, the first ready definition (in the file's order) first: linear in
        // the definitions and the names they read, however long their chains.
        let index: HashMap<&str, usize> = parsed
            .iter()
            .enumerate()
            .map(|(k, (n, _, _))| (n.as_str(), k))
            .collect();
        let mut pending = vec![0usize; parsed.len()];
        let mut users: Vec<Vec<usize>> = vec![Vec::new(); parsed.len()];
        for (k, (_, _, tree)) in parsed.iter().enumerate() {
            let mut names = Vec::new();
            tree.names(&mut names);
            let mut deps: Vec<usize> = names
                .iter()
                .filter_map(|(n, _)| index.get(n.as_str()).copied())
                .collect();
            deps.sort_unstable();
            deps.dedup();
            pending[k] = deps.len();
            for d in deps {
                users[d].push(k);
            }
        }
        let mut ready: BinaryHeap<Reverse<usize>> = (0..parsed.len())
            .filter(|&k| pending[k] == 0)
            .map(Reverse)
            .collect();
        let mut done = vec![false; parsed.len()];
        while let Some(Reverse(k)) = ready.pop() {
            done[k] = true;
            let (name, text, tree) = &parsed[k];
            let key = format!("system.definitions.{name}");
            let e = parse::resolve_deep(tree, &mut scope)
                .map_err(|e| ModelError::at(key.clone(), text, e))?;
            take_guards(&mut scope, &key, text);
            scope.definitions.insert(name.clone(), e);
            for &user in &users[k] {
                pending[user] -= 1;
                if pending[user] == 0 {
                    ready.push(Reverse(user));
                }
            }
        }
        if done.contains(&false) {
            let names: Vec<&str> = parsed
                .iter()
                .zip(&done)
                .filter(|(_, d)| !**d)
                .map(|((n, _, _), _)| n.as_str())
                .collect();
            return Err(ModelError::plain(
                "system.definitions",
                format!(
                    "definitions {} refer to each other in a circle",
                    names.join(", ")
                ),
            ));
        }
        let mut f = Vec::with_capacity(eq.f.len());
        for (i, text) in eq.f.iter().enumerate() {
            let key = format!("system.f[{i}]");
            let tree = parse::parse(text).map_err(|e| ModelError::at(key.clone(), text, e))?;
            f.push(
                parse::resolve(&tree, &mut scope)
                    .map_err(|e| ModelError::at(key.clone(), text, e))?,
            );
            take_guards(&mut scope, &key, text);
        }
        let flow = match flow {
            Some(texts) => Some(Self::parse_flow(texts, &f, &mut scope, &seen)?),
            None => None,
        };
        let n = f.len();
        let jacobian: Vec<Vec<Expr>> = f
            .iter()
            .map(|fi| (0..n).map(|j| diff::derivative(fi, j)).collect())
            .collect();
        let entries: Vec<Expr> = jacobian.iter().flatten().cloned().collect();
        let guard_exprs: Vec<Expr> = guards.iter().map(|(_, _, g)| g.clone()).collect();
        Ok(Self {
            states: eq.states.to_vec(),
            inputs: eq.inputs.to_vec(),
            field_tape: IntervalTape::new(&f),
            jacobian_tape: IntervalTape::new(&entries),
            guard_tape: IntervalTape::new(&guard_exprs),
            jacobian_points: Tape::new(&entries),
            f,
            jacobian,
            f_text: eq.f.to_vec(),
            flow,
            guards,
        })
    }

    /// The flow's expressions, in `scope` with the time `t` as one more input.
    fn parse_flow(
        texts: &[String],
        f: &[Expr],
        scope: &mut Scope,
        names: &[(&str, &str)],
    ) -> Result<flow::Flow, ModelError> {
        if let Some((_, key)) = names.iter().find(|(n, _)| *n == "t") {
            return Err(ModelError::plain(
                *key,
                "`t` is the time of `system.flow`: give this name to nothing else",
            ));
        }
        if texts.len() != f.len() {
            return Err(ModelError::plain(
                "system.flow",
                format!(
                    "{} expressions for {} states ({}): one per state",
                    texts.len(),
                    f.len(),
                    scope.states.join(", ")
                ),
            ));
        }
        let m = scope.inputs.len();
        scope.inputs.push("t".to_string());
        let mut exprs = Vec::with_capacity(texts.len());
        let mut guards = Vec::new();
        for (i, text) in texts.iter().enumerate() {
            let key = format!("system.flow[{i}]");
            let parsed = parse::parse(text)
                .and_then(|tree| parse::resolve(&tree, scope))
                .map_err(|e| ModelError::at(key.clone(), text, e));
            let e = match parsed {
                Ok(e) => e,
                Err(e) => {
                    scope.inputs.pop();
                    return Err(e);
                }
            };
            exprs.push(e);
            guards.extend(scope.guards.drain(..).map(|g| (key.clone(), g)));
        }
        scope.inputs.pop();
        Ok(flow::Flow::new(exprs, texts.to_vec(), guards, f, m))
    }

    /// The model with `d f_i / d x_j` replaced by `e`, its tapes compiled anew (a wrong
    /// derivation, for tests that the checks catch one).
    pub fn with_derivative(mut self, i: usize, j: usize, e: Expr) -> Self {
        self.jacobian[i][j] = e;
        let entries: Vec<Expr> = self.jacobian.iter().flatten().cloned().collect();
        self.jacobian_tape = IntervalTape::new(&entries);
        self.jacobian_points = Tape::new(&entries);
        self
    }

    /// The field's tape for the Taylor coefficients of validated integration, its errors
    /// naming expressions with this model's names.
    pub fn taylor_tape(&self) -> taylor::TaylorTape {
        taylor::TaylorTape::new(&self.f, |e| self.show(e).to_string())
    }

    /// `expr` with this model's names.
    pub fn show<'a>(&'a self, expr: &'a Expr) -> Named<'a> {
        Named {
            expr,
            states: &self.states,
            inputs: &self.inputs,
        }
    }

    /// The file's flow for state `i`, folded, printed with the names (`t` its time); `None`
    /// where the file gives no flow.
    pub fn show_flow(&self, i: usize) -> Option<String> {
        let flow = self.flow.as_ref()?;
        let mut inputs = self.inputs.clone();
        inputs.push("t".to_string());
        let named = Named {
            expr: &flow.exprs[i],
            states: &self.states,
            inputs: &inputs,
        };
        Some(named.to_string())
    }

    /// The states neither `f` nor its Jacobian reads: shifting along them shifts a whole
    /// trajectory.
    pub fn invariant_dims(&self) -> Vec<bool> {
        (0..self.states.len())
            .map(|j| {
                let v = Var::State(j);
                !self.f.iter().any(|e| e.reads(v))
                    && !self.jacobian.iter().flatten().any(|e| e.reads(v))
            })
            .collect()
    }

    /// Checks that `f`, every Jacobian entry and every guard have a bounded, defined
    /// enclosure over the states `x` for every input in `u`: the error names `f_i` (or its
    /// derivative, or the definition a guard came from) and why.
    pub fn check_over(&self, x: &[Interval], u: &[Interval]) -> Result<(), ModelError> {
        let field = self.field_tape.enclose(x, u);
        let jacobian = self.jacobian_tape.enclose(x, u);
        let n = self.states.len();
        for (i, fi) in field.into_iter().enumerate() {
            let key = format!("system.f[{i}]");
            let text = &self.f_text[i];
            fi.map_err(|e| self.refusal(&key, text, None, e))?;
            for j in 0..n {
                if let Err(e) = &jacobian[i * n + j] {
                    let d = (j, &self.jacobian[i][j]);
                    return Err(self.refusal(&key, text, Some(d), e.clone()));
                }
            }
        }
        for ((key, text, guard), r) in self.guards.iter().zip(self.guard_tape.enclose(x, u)) {
            r.map_err(|e| ModelError {
                key: key.clone(),
                expression: Some(text.clone()),
                column: None,
                message: format!(
                    "`{}`, which folding drops (a factor 0, a power 0 or a quotient of 0), \
                     is undefined or unbounded over X and the input box: {e}",
                    self.show(guard)
                ),
            })?;
        }
        Ok(())
    }

    fn refusal(
        &self,
        key: &str,
        text: &str,
        derivative: Option<(usize, &Expr)>,
        e: IntervalError,
    ) -> ModelError {
        let what = match derivative {
            None => "its enclosure over X and the input box".to_string(),
            Some((j, d)) => format!(
                "the enclosure of its derivative in {} ({}) over X and the input box",
                self.states[j],
                self.show(d)
            ),
        };
        ModelError {
            key: key.into(),
            expression: Some(text.into()),
            column: None,
            message: format!("{what} is undefined or unbounded: {e}"),
        }
    }

    /// The Metzler bound of the Jacobian over the states `x` at inputs `u`:
    /// `L_ii = sup d f_i / d x_i`, `L_ij = sup |d f_i / d x_j|`, each entry the maximum of
    /// its enclosures over a subdivision of `x` refined where it is loose
    /// ([`refine::refined_growth_bound`]).
    pub fn growth_bound(
        &self,
        x: &[Interval],
        u: &[Interval],
    ) -> Result<Vec<Vec<f64>>, IntervalError> {
        refine::refined_growth_bound(&self.jacobian_tape, self.states.len(), x, u)
    }

    /// The bound from one enclosure of each entry over the whole of `x`, without
    /// subdivision: what [`Model::growth_bound`] tightens.
    pub fn growth_bound_unrefined(
        &self,
        x: &[Interval],
        u: &[Interval],
    ) -> Result<Vec<Vec<f64>>, IntervalError> {
        refine::enclosure_bound(&self.jacobian_tape, self.states.len(), x, u)
    }

    /// An enclosure of `f` over the states `x` at inputs `u`.
    pub fn field_enclosure(
        &self,
        x: &[Interval],
        u: &[Interval],
    ) -> Result<Vec<Interval>, IntervalError> {
        self.field_tape.enclose(x, u).into_iter().collect()
    }

    /// Operations of one enclosure of `f` (what one evaluation of the field costs, about).
    pub fn field_operations(&self) -> usize {
        self.field_tape.len()
    }

    /// The Jacobian at the point `x`, `u`, row by row, in floating point.
    /// The largest sampled `df_i/dx_i` and `|df_i/dx_j|` over `samples` uniform points of
    /// the box `[lower, upper]` at input `u` (seeded).
    pub fn sampled_jacobian_sup(
        &self,
        lower: &[f64],
        upper: &[f64],
        u: &[f64],
        samples: u32,
        seed: u64,
    ) -> Vec<Vec<f64>> {
        use rand::rngs::Xoshiro256PlusPlus;
        use rand::{RngExt, SeedableRng};
        let n = self.states.len();
        let mut sup = vec![vec![f64::NEG_INFINITY; n]; n];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut x = vec![0.0; n];
        for _ in 0..samples {
            for i in 0..n {
                let t: f64 = rng.random();
                x[i] = lower[i] + t * (upper[i] - lower[i]);
            }
            let jacobian = self.jacobian_at(&x, u);
            for i in 0..n {
                for j in 0..n {
                    let d = jacobian[i][j];
                    let d = if i == j { d } else { d.abs() };
                    sup[i][j] = sup[i][j].max(d);
                }
            }
        }
        sup
    }

    pub fn jacobian_at(&self, x: &[f64], u: &[f64]) -> Vec<Vec<f64>> {
        let n = self.states.len();
        let mut flat = vec![0.0; n * n];
        let terms = self.jacobian_points.terms(u);
        self.jacobian_points.eval(x, u, &terms, &mut flat);
        flat.chunks(n).map(<[f64]>::to_vec).collect()
    }
}

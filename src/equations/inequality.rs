//! Sets given by inequalities over the states, `"v * sin(gamma) >= -0.91"`: parsed with the
//! equations' grammar, tested exactly at points and by interval evaluation over boxes.
//!
//! Over a box an inequality is *proved* when the enclosure of `lhs - rhs` lies on its side
//! of 0, and *refuted* when it lies wholly on the other. An enclosure that cannot be formed
//! (a division by an interval holding 0, say) proves and refutes nothing: a cell is then no
//! target cell and may be an obstacle cell, the conservative answers.

use super::ModelError;
use super::eval::{enclose, eval};
use super::expr::Expr;
use super::parse::{self, Scope};
use crate::interval::Interval;
use std::collections::BTreeMap;

/// One inequality `lhs - rhs >= 0` (or `> 0`).
#[derive(Clone, Debug, PartialEq)]
struct Inequality {
    difference: Expr,
    strict: bool,
}

/// A conjunction of inequalities over the states.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditions {
    inequalities: Vec<Inequality>,
    /// The file's text, for messages and the results.
    pub text: Vec<String>,
}

impl Conditions {
    /// Parses `texts` (the file's `key`) over the named states and parameters.
    pub fn parse(
        key: &str,
        texts: &[String],
        states: &[String],
        parameters: &BTreeMap<String, f64>,
    ) -> Result<Self, ModelError> {
        let mut scope = Scope {
            states: states.to_vec(),
            parameters: parameters.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            ..Scope::default()
        };
        let mut inequalities = Vec::with_capacity(texts.len());
        for (i, text) in texts.iter().enumerate() {
            let key = format!("{key}[{i}]");
            let (at, op) = comparison(text).map_err(|m| ModelError::plain(key.clone(), m))?;
            let mut side = |part: &str, offset: usize| -> Result<Expr, ModelError> {
                let tree = parse::parse(part).map_err(|mut e| {
                    e.column += offset;
                    ModelError::at(key.clone(), text, e)
                })?;
                parse::resolve(&tree, &mut scope).map_err(|mut e| {
                    e.column += offset;
                    ModelError::at(key.clone(), text, e)
                })
            };
            let lhs = side(&text[..at], 0)?;
            let rhs = side(&text[at + op.len()..], at + op.len())?;
            // `a <= b` is `b - a >= 0`.
            let difference = if op.starts_with('>') {
                parse::sub(lhs, rhs)
            } else {
                parse::sub(rhs, lhs)
            };
            inequalities.push(Inequality {
                difference,
                strict: !op.ends_with('='),
            });
        }
        Ok(Self {
            inequalities,
            text: texts.to_vec(),
        })
    }

    /// Whether `x` satisfies every inequality (exactly, in floating point; a value that is
    /// not a number satisfies none).
    pub fn hold_at(&self, x: &[f64]) -> bool {
        self.inequalities.iter().all(|q| {
            let g = eval(&q.difference, x, &[]);
            if q.strict { g > 0.0 } else { g >= 0.0 }
        })
    }

    /// Whether interval evaluation proves every inequality over the box `x`.
    pub fn proved_over(&self, x: &[Interval]) -> bool {
        self.inequalities
            .iter()
            .all(|q| match enclose(&q.difference, x, &[]) {
                Ok(g) if q.strict => g.lo > 0.0,
                Ok(g) => g.lo >= 0.0,
                Err(_) => false,
            })
    }

    /// Whether the box `x` may hold a point of the set: no inequality is refuted over it.
    pub fn may_hold_over(&self, x: &[Interval]) -> bool {
        self.inequalities
            .iter()
            .all(|q| match enclose(&q.difference, x, &[]) {
                Ok(g) if q.strict => g.hi > 0.0,
                Ok(g) => g.hi >= 0.0,
                Err(_) => true,
            })
    }
}

/// Where the one comparison of `text` is, and which: `>=`, `<=`, `>` or `<`.
fn comparison(text: &str) -> Result<(usize, &'static str), String> {
    let found: Vec<usize> = text
        .char_indices()
        .filter(|(_, c)| *c == '<' || *c == '>')
        .map(|(i, _)| i)
        .collect();
    let [at] = found[..] else {
        return Err(format!(
            "`{text}`: an inequality needs exactly one of >=, <=, > or <, found {}",
            found.len()
        ));
    };
    let eq = text[at + 1..].starts_with('=');
    let op = match (&text[at..at + 1], eq) {
        (">", true) => ">=",
        (">", false) => ">",
        ("<", true) => "<=",
        _ => "<",
    };
    Ok((at, op))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sink_rate() -> Conditions {
        let states = ["v", "gamma", "h"].map(String::from);
        Conditions::parse(
            "spec.targets[0].where",
            &["v * sin(gamma) >= -0.91".to_string()],
            &states,
            &BTreeMap::new(),
        )
        .unwrap()
    }

    #[test]
    fn points_and_boxes_are_judged_on_the_right_side() {
        let c = sink_rate();
        assert!(c.hold_at(&[70.0, -0.01, 1.0]));
        assert!(!c.hold_at(&[70.0, -0.02, 1.0]));
        let b = |v: (f64, f64), g: (f64, f64)| {
            [
                Interval::new(v.0, v.1),
                Interval::new(g.0, g.1),
                Interval::new(0.0, 1.0),
            ]
        };
        // Wholly inside, wholly outside, straddling the boundary v sin(gamma) = -0.91.
        assert!(c.proved_over(&b((60.0, 61.0), (-0.010, -0.009))));
        assert!(!c.may_hold_over(&b((70.0, 71.0), (-0.05, -0.04))));
        let straddle = b((70.0, 71.0), (-0.0131, -0.0128));
        assert!(!c.proved_over(&straddle) && c.may_hold_over(&straddle));
    }

    #[test]
    fn a_malformed_inequality_names_its_key_and_what_is_wrong() {
        let states = ["x".to_string()];
        let e = |t: &str| {
            Conditions::parse(
                "spec.obstacles[1].where",
                &[t.to_string()],
                &states,
                &BTreeMap::new(),
            )
            .unwrap_err()
            .to_string()
        };
        assert!(e("x + 1").contains("exactly one of"), "{}", e("x + 1"));
        assert!(e("0 < x < 1").contains("found 2"));
        let unknown =
            Conditions::parse("k", &["y >= 0".into()], &states, &BTreeMap::new()).unwrap_err();
        assert_eq!(unknown.key, "k[0]");
        assert!(unknown.to_string().contains("y"), "{unknown}");
    }
}

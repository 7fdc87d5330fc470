//! A temporal-logic specification's formula or automaton table, read over its labels: every
//! way it can be unusable is refused here, naming the key.

use super::load::Experiment;
use super::schema::{AutomatonConfig, ConfigError};
use crate::ltl::{Dfa, Formula, LtlSpec, Region};

/// The formula of a temporal-logic specification, parsed over the regions' names and
/// translated to its automaton; every way it can be unusable is refused here.
pub(super) fn ltl_spec<const N: usize>(
    exp: &Experiment,
    formula: Option<&str>,
    automaton: Option<&AutomatonConfig>,
    regions: Vec<Region<N>>,
) -> Result<LtlSpec<N>, ConfigError> {
    if formula.is_some() && automaton.is_some() {
        return Err(exp.invalid(
            "spec.automaton",
            "give the specification as a `formula` or as an `automaton`, not both",
        ));
    }
    if formula.is_none() && automaton.is_none() {
        return Err(exp.invalid(
            "spec.formula",
            "kind = \"ltl\" needs a formula over the labels, e.g. \"G(!wall) & F(a & F(b))\" \
             (or an `automaton` table)",
        ));
    }
    if regions.len() > crate::ltl::dfa::MAX_ATOMS {
        return Err(exp.invalid(
            "spec.labels",
            format!(
                "{} labels: at most {} (the automaton reads 2^labels letters)",
                regions.len(),
                crate::ltl::dfa::MAX_ATOMS
            ),
        ));
    }
    let names: Vec<String> = regions.iter().map(|r| r.name.clone()).collect();
    for (i, name) in names.iter().enumerate() {
        let word = name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !word || matches!(name.as_str(), "F" | "G" | "X" | "U" | "true" | "false") {
            return Err(exp.invalid(
                format!("spec.labels[{i}].name"),
                format!(
                    "`{name}` cannot be an atom: a name is letters, digits and `_`, not \
                     starting with a digit, and not an operator (F, G, X, U) or true/false"
                ),
            ));
        }
        if let Some(j) = names[..i].iter().position(|n| n == name) {
            return Err(exp.invalid(
                format!("spec.labels[{i}].name"),
                format!("`{name}` is also the name of label {j}"),
            ));
        }
        if regions[i].boxes.is_empty() {
            return Err(exp.invalid(
                format!("spec.labels[{i}].boxes"),
                format!("the label `{name}` has no box"),
            ));
        }
    }
    if let Some(table) = automaton {
        return automaton_spec(exp, table, &names, regions);
    }
    let text = formula.expect("one of the two is given");
    let parsed =
        Formula::parse(text, &names).map_err(|e| exp.invalid("spec.formula", e.to_string()))?;
    let states = Dfa::of(&parsed, names.len()).states();
    let most = crate::synthesis::product::MAX_DFA_STATES;
    if states > most {
        return Err(exp.invalid(
            "spec.formula",
            format!(
                "its automaton has {states} states; the controller's memory tracks sets of at \
                 most {most}"
            ),
        ));
    }
    Ok(LtlSpec::new(text, &parsed, regions))
}

/// A temporal-logic specification from an automaton table: each state takes, on each
/// letter, its first transition whose guard holds; every letter must have one. The labels
/// under `never` must fail the automaton for good from every state that is not accepting.
fn automaton_spec<const N: usize>(
    exp: &Experiment,
    table: &AutomatonConfig,
    names: &[String],
    regions: Vec<Region<N>>,
) -> Result<LtlSpec<N>, ConfigError> {
    let states = table.states;
    let most = crate::synthesis::product::MAX_DFA_STATES;
    if states == 0 || states > most {
        return Err(exp.invalid(
            "spec.automaton.states",
            format!("must be 1 to {most} (the controller's memory tracks sets of states), found {states}"),
        ));
    }
    let state = |key: String, q: usize| -> Result<usize, ConfigError> {
        if q < states {
            Ok(q)
        } else {
            Err(exp.invalid(
                key,
                format!(
                    "state {q} is not one of the {states} states 0 to {}",
                    states - 1
                ),
            ))
        }
    };
    let initial = state("spec.automaton.initial".into(), table.initial)?;
    let mut accepting = vec![false; states];
    for (k, &q) in table.accepting.iter().enumerate() {
        accepting[state(format!("spec.automaton.accepting[{k}]"), q)?] = true;
    }
    let mut guards = Vec::new();
    for (k, t) in table.transitions.iter().enumerate() {
        let key = format!("spec.automaton.transitions[{k}]");
        state(format!("{key}.from"), t.from)?;
        state(format!("{key}.to"), t.to)?;
        let guard = Formula::parse(&t.on, names)
            .map_err(|e| exp.invalid(format!("{key}.on"), e.to_string()))?;
        if !guard.is_propositional() {
            return Err(exp.invalid(
                format!("{key}.on"),
                "a guard reads one letter: `&`, `|`, `!` on label names, `true`, no temporal \
                 operator",
            ));
        }
        guards.push(guard);
    }
    let letters = 1usize << names.len();
    let spell = |l: usize| -> String {
        let held: Vec<&str> = (0..names.len())
            .filter(|k| l & (1 << k) != 0)
            .map(|k| names[k].as_str())
            .collect();
        if held.is_empty() {
            "no label".into()
        } else {
            held.join(" & ")
        }
    };
    let mut next = vec![Vec::with_capacity(letters); states];
    for (q, row) in next.iter_mut().enumerate() {
        for l in 0..letters {
            let to = table
                .transitions
                .iter()
                .zip(&guards)
                .find(|(t, g)| t.from == q && g.holds(&[l as crate::ltl::Letter], 0))
                .map(|(t, _)| t.to)
                .ok_or_else(|| {
                    exp.invalid(
                        "spec.automaton.transitions",
                        format!("state {q} has no transition on the letter {}", spell(l)),
                    )
                })?;
            row.push(to);
        }
    }
    let dfa = Dfa::from_table(names.len(), initial, accepting, &next)
        .map_err(|e| exp.invalid("spec.automaton", e))?;
    let dead = dfa.dead();
    let mut avoided = 0;
    for (k, name) in table.never.iter().enumerate() {
        let key = format!("spec.automaton.never[{k}]");
        let atom = names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| exp.invalid(&key, format!("`{name}` is not a label")))?;
        // A run stops at its first accepting instant: what follows one does not matter.
        for q in (0..states).filter(|&q| !dfa.accepting[q]) {
            if let Some(l) =
                (0..letters).find(|l| l & (1 << atom) != 0 && !dead[dfa.step(q, *l as u32)])
            {
                return Err(exp.invalid(
                    key,
                    format!(
                        "from state {q}, the letter {} leads to state {}, from which the \
                         automaton can still accept: a label under `never` must fail it for good",
                        spell(l),
                        dfa.step(q, l as u32)
                    ),
                ));
            }
        }
        avoided |= 1 << atom;
    }
    let description = format!("automaton of {states} states");
    Ok(LtlSpec::of_automaton(&description, dfa, regions, avoided))
}

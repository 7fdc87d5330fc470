//! Co-safe LTL over named regions: the syntactically co-safe fragment (`F`, `U`, `X`, `&`,
//! `|`, `!` on atoms, `G` on negated atoms), its parser, and its meaning on a finite word.
//!
//! A word is the sequence of letters a run reads, one per sampling instant; a letter is the
//! set of atoms that hold, as a bit mask. The meaning is the finite-trace one (LTLf): `X` is
//! a strong next (the next instant must exist), `F` and `U` look for an instant up to the
//! end, `G !a` asks every instant from here to the end to miss `a`. A run stops at the first
//! instant its word satisfies the formula.

/// A letter: bit `k` set when atom `k` holds.
pub type Letter = u32;

/// A formula of the fragment, atoms by index.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Formula {
    True,
    False,
    Atom(usize),
    NotAtom(usize),
    And(Box<Formula>, Box<Formula>),
    Or(Box<Formula>, Box<Formula>),
    /// `X f`: the next instant exists and satisfies `f`.
    Next(Box<Formula>),
    /// `F f`: some instant from here on satisfies `f`.
    Eventually(Box<Formula>),
    /// `f U g`: some instant satisfies `g`, and every instant before it `f`.
    Until(Box<Formula>, Box<Formula>),
    /// `G !a`: no instant from here on has `a`.
    AlwaysNot(usize),
}

/// Why a formula was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("at character {position} of `{text}`: {message}")]
pub struct FormulaError {
    pub text: String,
    pub position: usize,
    pub message: String,
}

impl Formula {
    /// Parses `text` over the atoms `names` (atom `k` is `names[k]`). Precedence, loosest
    /// first: `|`, `&`, `U` (right-associative), then the prefix operators `!`, `X`, `F`,
    /// `G`. Anything outside the co-safe fragment is refused with the reason.
    pub fn parse(text: &str, names: &[String]) -> Result<Self, FormulaError> {
        let mut p = Parser {
            text,
            chars: text.char_indices().collect(),
            at: 0,
            names,
        };
        let f = p.or()?;
        p.skip_space();
        if p.at < p.chars.len() {
            return Err(p.error("unexpected text after the formula"));
        }
        Ok(f)
    }

    /// Whether the word from instant `i` on satisfies the formula (LTLf; `i < word.len()`).
    pub fn holds(&self, word: &[Letter], i: usize) -> bool {
        let has = |k: usize, j: usize| word[j] & (1 << k) != 0;
        match self {
            Formula::True => true,
            Formula::False => false,
            Formula::Atom(k) => has(*k, i),
            Formula::NotAtom(k) => !has(*k, i),
            Formula::And(a, b) => a.holds(word, i) && b.holds(word, i),
            Formula::Or(a, b) => a.holds(word, i) || b.holds(word, i),
            Formula::Next(a) => i + 1 < word.len() && a.holds(word, i + 1),
            Formula::Eventually(a) => (i..word.len()).any(|j| a.holds(word, j)),
            Formula::Until(a, b) => (i..word.len())
                .find(|&j| b.holds(word, j) || !a.holds(word, j))
                .is_some_and(|j| b.holds(word, j)),
            Formula::AlwaysNot(k) => (i..word.len()).all(|j| !has(*k, j)),
        }
    }

    /// Whether a nonempty finite word satisfies the formula from its first instant.
    pub fn accepts(&self, word: &[Letter]) -> bool {
        !word.is_empty() && self.holds(word, 0)
    }

    /// The atoms the formula names, as a bit mask.
    pub fn atoms(&self) -> Letter {
        match self {
            Formula::True | Formula::False => 0,
            Formula::Atom(k) | Formula::NotAtom(k) | Formula::AlwaysNot(k) => 1 << k,
            Formula::And(a, b) | Formula::Or(a, b) | Formula::Until(a, b) => a.atoms() | b.atoms(),
            Formula::Next(a) | Formula::Eventually(a) => a.atoms(),
        }
    }

    /// Whether the formula speaks of one instant only (no temporal operator): a guard on a
    /// letter.
    pub fn is_propositional(&self) -> bool {
        match self {
            Formula::True | Formula::False | Formula::Atom(_) | Formula::NotAtom(_) => true,
            Formula::And(a, b) | Formula::Or(a, b) => a.is_propositional() && b.is_propositional(),
            Formula::Next(_)
            | Formula::Eventually(_)
            | Formula::Until(..)
            | Formula::AlwaysNot(_) => false,
        }
    }

    /// The atoms that appear under `G !`: regions the run must never be in.
    pub fn avoided(&self) -> Letter {
        match self {
            Formula::AlwaysNot(k) => 1 << k,
            Formula::And(a, b) => a.avoided() | b.avoided(),
            _ => 0,
        }
    }
}

struct Parser<'a> {
    text: &'a str,
    chars: Vec<(usize, char)>,
    at: usize,
    names: &'a [String],
}

impl Parser<'_> {
    fn error(&self, message: &str) -> FormulaError {
        FormulaError {
            text: self.text.to_string(),
            position: self.chars.get(self.at).map_or(self.text.len(), |c| c.0) + 1,
            message: message.to_string(),
        }
    }

    fn skip_space(&mut self) {
        while self.at < self.chars.len() && self.chars[self.at].1.is_whitespace() {
            self.at += 1;
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_space();
        self.chars.get(self.at).map(|c| c.1)
    }

    /// The identifier starting here, if any (not consumed).
    fn word(&mut self) -> Option<String> {
        self.skip_space();
        let start = self.at;
        let mut end = start;
        while end < self.chars.len()
            && (self.chars[end].1.is_ascii_alphanumeric() || self.chars[end].1 == '_')
        {
            end += 1;
        }
        (end > start).then(|| self.chars[start..end].iter().map(|c| c.1).collect())
    }

    fn or(&mut self) -> Result<Formula, FormulaError> {
        let mut f = self.and()?;
        while self.peek() == Some('|') {
            self.at += 1;
            f = Formula::Or(Box::new(f), Box::new(self.and()?));
        }
        Ok(f)
    }

    fn and(&mut self) -> Result<Formula, FormulaError> {
        let mut f = self.until()?;
        while self.peek() == Some('&') {
            self.at += 1;
            f = Formula::And(Box::new(f), Box::new(self.until()?));
        }
        Ok(f)
    }

    fn until(&mut self) -> Result<Formula, FormulaError> {
        let f = self.unary()?;
        if self.word().as_deref() == Some("U") {
            self.at += 1;
            return Ok(Formula::Until(Box::new(f), Box::new(self.until()?)));
        }
        Ok(f)
    }

    fn unary(&mut self) -> Result<Formula, FormulaError> {
        if self.peek() == Some('!') {
            self.at += 1;
            let at = self.at;
            return match self.unary()? {
                Formula::Atom(k) => Ok(Formula::NotAtom(k)),
                Formula::NotAtom(k) => Ok(Formula::Atom(k)),
                Formula::True => Ok(Formula::False),
                Formula::False => Ok(Formula::True),
                _ => {
                    self.at = at;
                    Err(self.error(
                        "`!` applies to a region name only in the co-safe fragment (a negated \
                         F, U or X asks for something that never happens, which no finite run \
                         can show)",
                    ))
                }
            };
        }
        let word = self.word();
        match word.as_deref() {
            Some(op @ ("X" | "F" | "G")) => {
                self.at += 1;
                let at = self.at;
                let f = self.unary()?;
                Ok(match op {
                    "X" => Formula::Next(Box::new(f)),
                    "F" => Formula::Eventually(Box::new(f)),
                    _ => always_not(&f).ok_or_else(|| {
                        self.at = at;
                        self.error(
                            "`G` applies to negated region names only in the co-safe \
                             fragment (`G(!wall)`, `G(!a & !b)`): any other `G` asks for \
                             something no finite run can show",
                        )
                    })?,
                })
            }
            _ => self.primary(),
        }
    }

    fn primary(&mut self) -> Result<Formula, FormulaError> {
        if self.peek() == Some('(') {
            self.at += 1;
            let f = self.or()?;
            if self.peek() != Some(')') {
                return Err(self.error("expected `)`"));
            }
            self.at += 1;
            return Ok(f);
        }
        let Some(name) = self.word() else {
            return Err(
                self.error("expected a region name, `true`, `false`, `(`, `!`, `X`, `F` or `G`")
            );
        };
        let f = match name.as_str() {
            "true" => Formula::True,
            "false" => Formula::False,
            "U" => return Err(self.error("`U` needs a formula on its left")),
            _ => match self.names.iter().position(|n| *n == name) {
                Some(k) => Formula::Atom(k),
                None => {
                    return Err(self.error(&format!(
                        "`{name}` is not a region name; the regions are {:?}",
                        self.names
                    )));
                }
            },
        };
        self.at += name.chars().count();
        Ok(f)
    }
}

/// `G f` for `f` a conjunction of negated atoms (or `true`), as `G !a & G !b ...`.
fn always_not(f: &Formula) -> Option<Formula> {
    match f {
        Formula::True => Some(Formula::True),
        Formula::NotAtom(k) => Some(Formula::AlwaysNot(*k)),
        Formula::And(a, b) => Some(Formula::And(
            Box::new(always_not(a)?),
            Box::new(always_not(b)?),
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["a", "b", "c", "wall"].map(String::from).to_vec()
    }

    #[test]
    fn the_integrator_sequence_parses_and_reads_as_meant() {
        let f = Formula::parse("G(!wall) & F(a & F(b & F(c)))", &names()).unwrap();
        let (a, b, c, wall) = (1, 2, 4, 8);
        assert!(f.accepts(&[0, a, 0, b, c]));
        assert!(!f.accepts(&[0, a, c, b]), "c before b");
        assert!(!f.accepts(&[a, wall, b, c]), "a wall on the way");
        assert!(f.accepts(&[a | b | c]), "all at once");
        assert_eq!(f.avoided(), wall);
    }

    #[test]
    fn formulas_outside_the_fragment_are_refused_with_the_reason() {
        for (text, says) in [
            ("!F a", "`!` applies to a region name"),
            ("G a", "`G` applies to negated region names"),
            ("G F a", "`G` applies"),
            ("F d", "`d` is not a region name"),
            ("F (a", "expected `)`"),
            ("a U", "expected a region name"),
            ("F a b", "unexpected text"),
        ] {
            let e = Formula::parse(text, &names()).unwrap_err();
            assert!(e.to_string().contains(says), "{text}: {e}");
        }
        assert!(Formula::parse("G(!a & !wall) & a U b", &names()).is_ok());
    }

    #[test]
    fn next_is_strong_and_until_needs_its_right_side() {
        let n = names();
        let x = Formula::parse("X a", &n).unwrap();
        assert!(!x.accepts(&[1]) && x.accepts(&[0, 1]));
        let u = Formula::parse("a U b", &n).unwrap();
        assert!(u.accepts(&[1, 1, 2]) && !u.accepts(&[1, 1]) && !u.accepts(&[1, 0, 2]));
        assert!(!Formula::True.accepts(&[]));
    }
}

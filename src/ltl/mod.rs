//! Co-safe temporal logic over named regions: formulas of the syntactically co-safe
//! fragment and their minimal deterministic automata, on which a specification is
//! synthesized as a product with the abstraction.

pub mod dfa;
pub mod formula;
pub mod labels;

pub use dfa::Dfa;
pub use formula::{Formula, FormulaError, Letter};
pub use labels::{LtlSpec, Region};

/// What a cell reads of the regions: the atoms that surely hold there, and those that may
/// hold or not (the cell lies across the region's boundary).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct CellLetters {
    pub must: Letter,
    pub may: Letter,
}

impl CellLetters {
    /// Every letter an instant in the cell may read: `must` with any subset of `may`.
    pub fn each(self, mut f: impl FnMut(Letter)) {
        let mut sub = self.may;
        loop {
            f(self.must | sub);
            if sub == 0 {
                break;
            }
            sub = (sub - 1) & self.may;
        }
    }
}

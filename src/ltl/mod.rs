//! Co-safe temporal logic over named regions: formulas of the syntactically co-safe
//! fragment and their minimal deterministic automata, on which a specification is
//! synthesized as a product with the abstraction.

pub mod dfa;
pub mod formula;

pub use dfa::Dfa;
pub use formula::{Formula, FormulaError, Letter};

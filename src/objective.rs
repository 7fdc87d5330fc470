//! What a specification asks of a controller: its kind, and for the kinds that hold the state
//! in a set, which of the actions that keep it there a deterministic controller takes. Below
//! the plan, the synthesis and the simulation, which all read it.

/// The kind of a specification (`[spec] kind`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecKind {
    /// From every state of I, reach a target without meeting an obstacle, at the least
    /// worst-case cost.
    #[default]
    ReachAvoid,
    /// Stay in the safe set forever: the maximal controlled-invariant set and a controller
    /// that keeps it.
    Safety,
    /// Reach a target, then stay in it forever: reach-avoid to the target's maximal
    /// controlled-invariant subset, the safety controller inside it.
    ReachAndStay,
    /// Satisfy a co-safe temporal-logic formula over named regions, at the least worst-case
    /// cost: reach-avoid on the product with the formula's automaton.
    Ltl,
}

impl SpecKind {
    pub fn name(self) -> &'static str {
        match self {
            SpecKind::ReachAvoid => "reach_avoid",
            SpecKind::Safety => "safety",
            SpecKind::ReachAndStay => "reach_and_stay",
            SpecKind::Ltl => "ltl",
        }
    }

    /// Whether a sampled row of this kind gets the certificate and the certification: both
    /// follow a controller's values down to a target cell by cell, which only reach-avoid
    /// values do (a temporal-logic value belongs to a cell and a memory).
    pub fn certifiable(self) -> bool {
        self == SpecKind::ReachAvoid
    }

    /// Whether the specification holds the state in a set (a controlled-invariant set is
    /// part of its solution).
    pub fn holds_a_set(self) -> bool {
        matches!(self, SpecKind::Safety | SpecKind::ReachAndStay)
    }
}

/// Which of a cell's safe actions a deterministic safety controller takes (`[spec] prefer`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preference {
    /// The longest timestep (the default): the fewest decisions, the input held longest.
    #[default]
    Longest,
    /// The shortest timestep: the most frequent corrections.
    Shortest,
}

impl Preference {
    pub fn name(self) -> &'static str {
        match self {
            Preference::Longest => "longest",
            Preference::Shortest => "shortest",
        }
    }
}

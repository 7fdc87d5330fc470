//! Where a growth-bound row bounds the Jacobian: a setting the plan reads from the file
//! and the builder follows.

/// Where the growth-bound matrix `L(u)` bounds the Jacobian.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundScope {
    /// Over the state box X: one `L(u)` per input, the paper's.
    #[default]
    Global,
    /// Over the hull of the reach tube of the cell over `[0, tau]` ([`super::tube::Tube`], built with
    /// the global bound, so it holds every trajectory from the cell and its centre's): a
    /// convex set the growth-bound argument needs the Jacobian bounded on, and much smaller
    /// than X. Sound by the same theorem; where the tube cannot be built up to `tau`, the
    /// global radius is kept.
    Local,
    /// The matrix the file gives (`[system] growth_bound = { matrix = ... }`), at every
    /// region: sound only if it bounds the Jacobian over X, which the plan checks against
    /// the derived bound and sampled Jacobians and the row reports.
    Given,
}

impl BoundScope {
    /// The name an experiment file and `rows.csv` use.
    pub fn name(self) -> &'static str {
        match self {
            BoundScope::Global => "global",
            BoundScope::Local => "local",
            BoundScope::Given => "given",
        }
    }
}

//! What a timestep search found (`tempo tune`, an experiment's `[tune]`): every evaluated
//! set and the best, as the search writes them and the report and the figure read them.

/// How the search walks the sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Search {
    Greedy,
    Exhaustive,
}

impl Search {
    /// As an experiment file and `--search` spell it.
    pub fn name(self) -> &'static str {
        match self {
            Search::Greedy => "greedy",
            Search::Exhaustive => "exhaustive",
        }
    }
}

/// One evaluated set.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Evaluation {
    /// The greedy step (set size for an exhaustive search) it was evaluated in.
    pub step: usize,
    pub timesteps: Vec<f64>,
    /// Inputs per input dimension.
    pub inputs_per_dim: usize,
    pub actions: usize,
    pub transitions: u64,
    /// `L(C1)`, `None` when some initial cell has no finite value.
    pub guarantee: Option<f64>,
    /// Cells with a finite value.
    pub domain: usize,
    /// The one build that serves every set of this size (all candidates on the `k`-grid).
    pub pass_build_s: f64,
    pub solve_s: f64,
}

impl Evaluation {
    /// The search's order: lower guarantee first, then larger domain.
    pub fn better_than(&self, other: &Evaluation) -> bool {
        let g = |e: &Evaluation| e.guarantee.unwrap_or(f64::INFINITY);
        g(self) < g(other) || (g(self) == g(other) && self.domain > other.domain)
    }

    /// The timesteps joined as a row label joins them.
    pub fn label(&self) -> String {
        self.timesteps
            .iter()
            .map(|t| format!("{t}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Every evaluated set, in order, and the best.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TuneOutcome {
    pub evaluations: Vec<Evaluation>,
    /// Index of the best evaluation.
    pub best: usize,
}

impl TuneOutcome {
    pub fn best(&self) -> &Evaluation {
        &self.evaluations[self.best]
    }
}

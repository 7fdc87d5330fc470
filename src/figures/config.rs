//! What an experiment file says of a figure: its kind, the row it shows, its title.

use serde::Deserialize;

/// One figure of an experiment.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureConfig {
    pub kind: FigureKind,
    /// The row the figure shows (its label), for the kinds that show one row.
    pub row: Option<String>,
    /// File stem; defaults to the kind.
    pub name: Option<String>,
    /// The figure's title and the caption in the report.
    pub title: String,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// Heat map of the value function over a 2-D state grid with a closed-loop trajectory.
    ValueMap,
    /// The (x, y) plane of a path-planning problem with closed-loop trajectories.
    Maze,
    /// Controller domain and guarantee of single-timestep rows against the timestep.
    TimestepRange,
    /// Self-loop share and mean successor count per timestep.
    Stutter,
    /// Claimed and certified guarantee, validation misses and closed-loop failures
    /// against the sample count `N`.
    Sweep,
    /// How often the controller picks each timestep, over its domain and along runs.
    TimestepUsage,
    /// The guarantee of every row, one column per group, infeasible rows marked: how a
    /// group fares across the settings of its sweep.
    Sensitivity,
    /// The guarantee of every timestep set a `[tune]` search evaluated, in search order;
    /// `row` (optional) draws that row's guarantee as a reference line.
    TimestepSearch,
    /// The initial cells of an infeasible row that have no value, coloured by the reason,
    /// around I (drawn for every such row without being asked for).
    UncoveredInitial,
}

impl FigureKind {
    pub fn name(self) -> &'static str {
        match self {
            FigureKind::ValueMap => "value_map",
            FigureKind::Maze => "maze",
            FigureKind::TimestepRange => "timestep_range",
            FigureKind::Stutter => "stutter",
            FigureKind::Sweep => "sweep",
            FigureKind::TimestepUsage => "timestep_usage",
            FigureKind::Sensitivity => "sensitivity",
            FigureKind::TimestepSearch => "timestep_search",
            FigureKind::UncoveredInitial => "uncovered_initial",
        }
    }

    /// Whether the figure reads its row's exported controller.
    pub fn reads_controller(self) -> bool {
        matches!(self, FigureKind::ValueMap | FigureKind::TimestepUsage)
    }

    /// Whether the figure may name a row to draw for reference (optional `row`).
    pub fn takes_reference_row(self) -> bool {
        matches!(self, FigureKind::TimestepSearch)
    }

    /// Whether the figure shows one row (and so needs `row`).
    pub fn shows_one_row(self) -> bool {
        matches!(
            self,
            FigureKind::ValueMap
                | FigureKind::Maze
                | FigureKind::TimestepUsage
                | FigureKind::UncoveredInitial
        )
    }
}

impl FigureConfig {
    pub fn stem(&self) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| self.kind.name().to_string())
    }
}

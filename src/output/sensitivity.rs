//! How row groups fare across the settings of their sweeps: per group, in how many rows it
//! is feasible and the spread of its guarantees; per setting, whether a temporal group (more
//! than one timestep) is feasible where every single-timestep row is not, or beats the best
//! of them. A setting is one value of every sweep axis except the `within` axes, whose
//! values (input grids, say) are choices inside a setting: the best row over them counts.

use crate::row_result::RowResult;
use crate::row_result::groups_in_order;

/// One group's rows across the settings.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupSpread {
    pub group: String,
    pub temporal: bool,
    pub rows: usize,
    pub feasible: usize,
    /// Minimum, median and maximum guarantee of the feasible rows.
    pub spread: Option<(f64, f64, f64)>,
    /// Feasible rows whose closed loop from the initial set crossed an obstacle between
    /// sampling instants (possible under `ignore` only): their guarantee is for a path
    /// through a wall.
    pub crossing: usize,
}

/// How a temporal group compares with the single-timestep rows in one setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    /// Feasible where every single-timestep row is infeasible.
    TemporalOnly,
    /// Both feasible, the temporal guarantee strictly lower.
    TemporalBetter,
    /// Both feasible, equal guarantees.
    Tie,
    /// Both feasible, a single-timestep guarantee strictly lower.
    SingleBetter,
    /// Some single-timestep row feasible, the temporal group not.
    SingleOnly,
    /// Nothing feasible.
    Neither,
}

impl Verdict {
    pub const ALL: [Verdict; 6] = [
        Verdict::TemporalOnly,
        Verdict::TemporalBetter,
        Verdict::Tie,
        Verdict::SingleBetter,
        Verdict::SingleOnly,
        Verdict::Neither,
    ];

    pub fn describe(self) -> &'static str {
        match self {
            Verdict::TemporalOnly => "temporal feasible, every single infeasible",
            Verdict::TemporalBetter => "temporal better",
            Verdict::Tie => "equal",
            Verdict::SingleBetter => "single better",
            Verdict::SingleOnly => "single feasible, temporal infeasible",
            Verdict::Neither => "nothing feasible",
        }
    }

    /// Whether the setting supports the paper's conclusion.
    pub fn favours_temporal(self) -> bool {
        matches!(self, Verdict::TemporalOnly | Verdict::TemporalBetter)
    }
}

/// The best row of some rows: its guarantee, label, and which row it is within the
/// setting (its group and its values of the `within` axes).
#[derive(Clone, Debug, PartialEq)]
pub struct Best {
    pub guarantee: f64,
    pub row: String,
    pub choice: String,
}

/// One setting of one temporal group.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingComparison {
    pub temporal_group: String,
    /// `(axis, value)` of every axis but the `within` ones.
    pub setting: Vec<(String, String)>,
    pub temporal_rows: usize,
    pub temporal_feasible: usize,
    pub temporal_best: Option<Best>,
    pub single_rows: usize,
    pub single_feasible: usize,
    pub single_best: Option<Best>,
    pub verdict: Verdict,
}

/// One choice of the `within` axes for the temporal group against one for the single rows:
/// how many settings favour the temporal group when both are held at these choices.
#[derive(Clone, Debug, PartialEq)]
pub struct Pairing {
    pub temporal_group: String,
    /// The `within` values, `name value, ...`.
    pub temporal_choice: String,
    pub single_choice: String,
    pub settings: usize,
    /// Settings where the temporal row is feasible and every single row infeasible, or
    /// it beats the best of them.
    pub favouring: usize,
    /// Settings where the single rows at this choice beat the temporal row or are feasible
    /// where it is not.
    pub against: usize,
}

/// The whole summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensitivity {
    pub groups: Vec<GroupSpread>,
    pub settings: Vec<SettingComparison>,
    pub pairings: Vec<Pairing>,
}

fn within_values(r: &RowResult, within: &[String]) -> String {
    r.setting
        .iter()
        .filter(|(name, _)| within.contains(name))
        .map(|(name, value)| format!("{name} {value}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn verdict(temporal: &Option<Best>, single: &Option<Best>) -> Verdict {
    match (temporal, single) {
        (Some(_), None) => Verdict::TemporalOnly,
        (None, Some(_)) => Verdict::SingleOnly,
        (None, None) => Verdict::Neither,
        (Some(t), Some(u)) if t.guarantee < u.guarantee => Verdict::TemporalBetter,
        (Some(t), Some(u)) if t.guarantee > u.guarantee => Verdict::SingleBetter,
        (Some(_), Some(_)) => Verdict::Tie,
    }
}

/// Median of a sorted, non-empty list.
fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

fn best<'a>(rows: impl Iterator<Item = &'a RowResult>, within: &[String]) -> Option<Best> {
    rows.filter_map(|r| r.guarantee.map(|g| (g, r)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(guarantee, r)| {
            let values = within_values(r, within);
            let choice = if values.is_empty() {
                r.group.clone()
            } else {
                format!("{}, {values}", r.group)
            };
            Best {
                guarantee,
                row: r.row.clone(),
                choice,
            }
        })
}

fn setting_without(r: &RowResult, within: &[String]) -> Vec<(String, String)> {
    r.setting
        .iter()
        .filter(|(name, _)| !within.contains(name))
        .cloned()
        .collect()
}

pub fn summarize(rows: &[RowResult], within: &[String]) -> Sensitivity {
    let names = groups_in_order(rows);
    let groups: Vec<GroupSpread> = names
        .iter()
        .map(|&g| {
            let members: Vec<&RowResult> = rows.iter().filter(|r| r.group == g).collect();
            let mut values: Vec<f64> = members.iter().filter_map(|r| r.guarantee).collect();
            values.sort_by(f64::total_cmp);
            GroupSpread {
                group: g.to_string(),
                temporal: members.iter().any(|r| r.timesteps.len() > 1),
                rows: members.len(),
                feasible: values.len(),
                spread: (!values.is_empty())
                    .then(|| (values[0], median(&values), values[values.len() - 1])),
                crossing: members
                    .iter()
                    .filter(|r| r.guarantee.is_some())
                    .filter(|r| r.mc.as_ref().is_some_and(|m| m.intersample > 0))
                    .count(),
            }
        })
        .collect();
    let mut settings = Vec::new();
    for g in groups.iter().filter(|g| g.temporal) {
        let mut seen: Vec<Vec<(String, String)>> = Vec::new();
        for r in rows.iter().filter(|r| r.group == g.group) {
            let s = setting_without(r, within);
            if seen.contains(&s) {
                continue;
            }
            seen.push(s.clone());
            let temporal: Vec<&RowResult> = rows
                .iter()
                .filter(|t| t.group == g.group && setting_without(t, within) == s)
                .collect();
            let singles: Vec<&RowResult> = rows
                .iter()
                .filter(|t| t.timesteps.len() == 1 && setting_without(t, within) == s)
                .collect();
            let temporal_best = best(temporal.iter().copied(), within);
            let single_best = best(singles.iter().copied(), within);
            let verdict = verdict(&temporal_best, &single_best);
            settings.push(SettingComparison {
                temporal_group: g.group.clone(),
                setting: s,
                temporal_rows: temporal.len(),
                temporal_feasible: temporal.iter().filter(|t| t.guarantee.is_some()).count(),
                temporal_best,
                single_rows: singles.len(),
                single_feasible: singles.iter().filter(|t| t.guarantee.is_some()).count(),
                single_best,
                verdict,
            });
        }
    }
    let pairings = pairings(rows, &groups, &settings, within);
    Sensitivity {
        groups,
        settings,
        pairings,
    }
}

/// Every (temporal choice, single choice) of the `within` axes, over the settings.
fn pairings(
    rows: &[RowResult],
    groups: &[GroupSpread],
    settings: &[SettingComparison],
    within: &[String],
) -> Vec<Pairing> {
    let choices = |pick: &dyn Fn(&RowResult) -> bool| {
        let mut out: Vec<String> = Vec::new();
        for r in rows.iter().filter(|r| pick(r)) {
            let c = within_values(r, within);
            if !out.contains(&c) {
                out.push(c);
            }
        }
        out
    };
    let singles = choices(&|r| r.timesteps.len() == 1);
    let mut out = Vec::new();
    for g in groups.iter().filter(|g| g.temporal) {
        for tc in choices(&|r| r.group == g.group) {
            for sc in &singles {
                let mut p = Pairing {
                    temporal_group: g.group.clone(),
                    temporal_choice: tc.clone(),
                    single_choice: sc.clone(),
                    settings: 0,
                    favouring: 0,
                    against: 0,
                };
                for s in settings.iter().filter(|s| s.temporal_group == g.group) {
                    let here = |r: &&RowResult| setting_without(r, within) == s.setting;
                    let t = best(
                        rows.iter()
                            .filter(here)
                            .filter(|r| r.group == g.group && within_values(r, within) == tc),
                        within,
                    );
                    let u = best(
                        rows.iter()
                            .filter(here)
                            .filter(|r| r.timesteps.len() == 1 && within_values(r, within) == *sc),
                        within,
                    );
                    let v = verdict(&t, &u);
                    p.settings += 1;
                    p.favouring += usize::from(v.favours_temporal());
                    p.against +=
                        usize::from(matches!(v, Verdict::SingleBetter | Verdict::SingleOnly));
                }
                out.push(p);
            }
        }
    }
    out
}

impl Sensitivity {
    /// How many settings have each verdict.
    pub fn verdict_counts(&self) -> Vec<(Verdict, usize)> {
        Verdict::ALL
            .iter()
            .map(|&v| (v, self.settings.iter().filter(|s| s.verdict == v).count()))
            .collect()
    }

    /// For every axis value (axes in order, values as they first appear): settings that
    /// favour the temporal row, and settings with that value. What the conclusion depends
    /// on reads from where these shares differ.
    pub fn by_axis_value(&self) -> Vec<(String, String, usize, usize)> {
        let mut out: Vec<(String, String, usize, usize)> = Vec::new();
        let axes = self.settings.first().map_or(0, |s| s.setting.len());
        for (a, s) in (0..axes).flat_map(|a| self.settings.iter().map(move |s| (a, s))) {
            if let Some((name, value)) = s.setting.get(a) {
                let k = match out.iter().position(|(n, v, _, _)| n == name && v == value) {
                    Some(k) => k,
                    None => {
                        out.push((name.clone(), value.clone(), 0, 0));
                        out.len() - 1
                    }
                };
                out[k].3 += 1;
                if s.verdict.favours_temporal() {
                    out[k].2 += 1;
                }
            }
        }
        out
    }

    /// The axis values every setting with `pick` shares (empty when none or no settings).
    pub fn shared_by(&self, pick: impl Fn(&SettingComparison) -> bool) -> Vec<(String, String)> {
        let picked: Vec<&SettingComparison> = self.settings.iter().filter(|s| pick(s)).collect();
        let Some(first) = picked.first() else {
            return Vec::new();
        };
        first
            .setting
            .iter()
            .filter(|axis| picked.iter().all(|s| s.setting.contains(axis)))
            .filter(|axis| self.settings.iter().any(|s| !s.setting.contains(axis)))
            .cloned()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(group: &str, timesteps: &[f64], setting: &[(&str, &str)], g: Option<f64>) -> RowResult {
        let mut r = RowResult {
            row: format!("{group} {setting:?}"),
            timesteps: timesteps.to_vec(),
            ..RowResult::default()
        };
        r.group = group.into();
        r.guarantee = g;
        r.setting = setting
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        r
    }

    #[test]
    fn settings_compare_the_best_over_the_within_axes() {
        let rows = vec![
            row("T", &[0.2, 0.5], &[("cell", "0.2"), ("inputs", "a")], None),
            row(
                "T",
                &[0.2, 0.5],
                &[("cell", "0.2"), ("inputs", "b")],
                Some(90.0),
            ),
            row(
                "T",
                &[0.2, 0.5],
                &[("cell", "0.1"), ("inputs", "a")],
                Some(80.0),
            ),
            row("T", &[0.2, 0.5], &[("cell", "0.1"), ("inputs", "b")], None),
            row("S", &[0.2], &[("cell", "0.2"), ("inputs", "x")], None),
            row("S", &[0.2], &[("cell", "0.1"), ("inputs", "x")], Some(70.0)),
            row("U", &[0.5], &[("cell", "0.1"), ("inputs", "x")], Some(75.0)),
        ];
        let s = summarize(&rows, &["inputs".to_string()]);
        assert_eq!(s.groups.len(), 3);
        assert_eq!(s.groups[0].feasible, 2);
        assert_eq!(s.groups[0].spread, Some((80.0, 85.0, 90.0)));
        assert!(s.groups[0].temporal && !s.groups[1].temporal);
        assert_eq!(s.settings.len(), 2);
        assert_eq!(s.settings[0].verdict, Verdict::TemporalOnly);
        assert_eq!(
            s.settings[0].temporal_best.as_ref().unwrap().guarantee,
            90.0
        );
        assert_eq!(s.settings[1].verdict, Verdict::SingleBetter);
        assert_eq!(s.settings[1].single_best.as_ref().unwrap().guarantee, 70.0);
        assert_eq!(
            (s.settings[1].single_rows, s.settings[1].single_feasible),
            (2, 2)
        );
        let by = s.by_axis_value();
        assert_eq!(by[0], ("cell".into(), "0.2".into(), 1, 1));
        assert_eq!(by[1], ("cell".into(), "0.1".into(), 0, 1));
        assert_eq!(
            s.shared_by(|c| !c.verdict.favours_temporal()),
            [("cell".to_string(), "0.1".to_string())]
        );
        assert_eq!(
            s.settings[1].single_best.as_ref().unwrap().choice,
            "S, inputs x"
        );
        // Grid a of the temporal row against grid x of the single rows: infeasible where
        // they are (cell 0.2: neither; cell 0.1: 80 against 70).
        let p: Vec<(&str, usize, usize)> = s
            .pairings
            .iter()
            .map(|p| (p.temporal_choice.as_str(), p.favouring, p.against))
            .collect();
        assert_eq!(p, [("inputs a", 0, 1), ("inputs b", 1, 1)]);
    }
}

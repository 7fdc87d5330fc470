//! Safety on an abstraction: the maximal controlled-invariant subset of a safe set of cells,
//! the greatest fixed point `W = S ∩ { q : some available action a has F(q, a) ⊆ W }`, and
//! the controllers that keep the state in it.
//!
//! Computed by removal, in time linear in the transitions: an action is *safe* in a cell of
//! `S` when it is available (its successor set is not empty) and every successor lies in
//! `S`; a cell with no safe action leaves the set, and every safe action that reaches it
//! stops being safe. What never leaves is `W`: each of its cells keeps a safe action, whose
//! successors all stayed (a pair that reaches a removed cell is unsafe by then), so `W` is
//! invariant; and a cell is removed only once no action keeps it in the cells not yet
//! removed, a superset of every invariant set, so no invariant set holds it.
//!
//! Under `between_samples = "avoid"` an action whose reach tube leaves the safe set is
//! already unavailable in the abstraction, so invariance here holds between samples too.

use super::predecessors::Predecessors;
use super::{Solution, SynthesisOptions, worst_case_value};
use crate::abstraction::{Abstraction, ActionId, PairId};
use crate::grid::CellId;
pub use crate::objective::Preference;
use crate::spec::AbstractSpec;
use rayon::prelude::*;

/// The maximal controlled-invariant set and the actions that keep it.
#[derive(Clone, Debug, PartialEq)]
pub struct Invariance {
    /// Whether each cell lies in the set.
    pub inside: Vec<bool>,
    /// Per pair (`cell * actions + action`): whether the action is available in the cell and
    /// all its successors lie in the set (false outside it). These are the permissive
    /// controller's choices.
    pub safe_pair: Vec<bool>,
    num_actions: usize,
}

impl Invariance {
    /// The greatest fixed point on `abs` of the cells flagged in `safe`.
    pub fn maximal(abs: &Abstraction, safe: &[bool]) -> Self {
        assert_eq!(safe.len(), abs.num_cells(), "a flag per cell");
        let actions = abs.num_actions();
        // Unsafe cells before each id: the unsafe successors of a run by a difference.
        let mut unsafe_before = Vec::with_capacity(safe.len() + 1);
        let mut count = 0u32;
        unsafe_before.push(0);
        for &s in safe {
            count += u32::from(!s);
            unsafe_before.push(count);
        }
        let mut safe_pair: Vec<bool> = (0..abs.num_cells() * actions)
            .into_par_iter()
            .map(|p| {
                let (cell, _) = PairId(p as u64).split(actions as u64);
                if !safe[cell.index()] {
                    return false;
                }
                let successors = abs.successors_of(PairId(p as u64));
                let mut outside = 0;
                successors.for_each_run(|first, len| {
                    outside +=
                        unsafe_before[(first + len) as usize] - unsafe_before[first as usize];
                });
                !successors.is_empty() && outside == 0
            })
            .collect();
        let mut kept: Vec<u32> = safe_pair
            .par_chunks(actions)
            .map(|pairs| pairs.iter().filter(|&&s| s).count() as u32)
            .collect();
        let mut inside = safe.to_vec();
        let mut removed: Vec<CellId> = (0..abs.num_cells())
            .filter(|&c| inside[c] && kept[c] == 0)
            .map(|c| CellId(c as u32))
            .collect();
        for c in &removed {
            inside[c.index()] = false;
        }
        // Only a pair safe now can stop being safe: the predecessors through those.
        let predecessors = Predecessors::new(abs, |p| safe_pair[p as usize]);
        while let Some(gone) = removed.pop() {
            predecessors.for_each(gone, |pair| {
                let p = pair.0 as usize;
                if !safe_pair[p] {
                    return;
                }
                safe_pair[p] = false;
                let (cell, _) = pair.split(actions as u64);
                let k = &mut kept[cell.index()];
                *k -= 1;
                if *k == 0 && inside[cell.index()] {
                    inside[cell.index()] = false;
                    removed.push(cell);
                }
            });
        }
        Self {
            inside,
            safe_pair,
            num_actions: actions,
        }
    }

    /// Cells in the set.
    pub fn size(&self) -> usize {
        self.inside.iter().filter(|&&i| i).count()
    }

    /// Whether `action` keeps `cell` in the set.
    pub fn is_safe(&self, cell: CellId, action: ActionId) -> bool {
        self.safe_pair[cell.index() * self.num_actions + action.0 as usize]
    }

    /// A deterministic controller: per cell of the set, the safe action of the preferred
    /// timestep (`timestep_of(a)`'s length in `lengths`), the smallest action id among
    /// equals; `None` outside the set.
    pub fn controller(
        &self,
        abs: &Abstraction,
        lengths: &[f64],
        prefer: Preference,
    ) -> Vec<Option<ActionId>> {
        let better = |a: f64, b: f64| match prefer {
            Preference::Longest => a > b,
            Preference::Shortest => a < b,
        };
        (0..self.inside.len())
            .map(|c| {
                let cell = CellId(c as u32);
                let mut best: Option<(ActionId, f64)> = None;
                for a in (0..self.num_actions as u32).map(ActionId) {
                    if !self.is_safe(cell, a) {
                        continue;
                    }
                    let tau = lengths[abs.timestep_of(a)];
                    if best.is_none_or(|(_, t)| better(tau, t)) {
                        best = Some((a, tau));
                    }
                }
                best.map(|(a, _)| a)
            })
            .collect()
    }
}

/// Reach and stay: reach the target, then remain in it forever. The stay part is the
/// maximal controlled-invariant subset of the target's cells that are no obstacle; the reach
/// part is the worst-case optimal reach-avoid controller to that subset (its value is the
/// cost of reaching it); inside it, the safety controller holds.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachAndStay {
    pub stay: Invariance,
    /// The reach-avoid solution to the stay set: its value and guarantee.
    pub reach: Solution,
    /// The reach controller outside the stay set, the safety controller inside it.
    pub controller: Vec<Option<ActionId>>,
}

/// [`ReachAndStay`] on `abs` for `spec` (its targets as the set to reach and stay in), the
/// cost of reaching `cost(q, a)`, and the safety controller's preference.
pub fn reach_and_stay(
    abs: &Abstraction,
    spec: &AbstractSpec,
    cost: impl Fn(CellId, ActionId) -> f64,
    lengths: &[f64],
    prefer: Preference,
) -> ReachAndStay {
    let staying: Vec<bool> = spec
        .target
        .iter()
        .zip(&spec.obstacle)
        .map(|(&t, &o)| t && !o)
        .collect();
    let stay = Invariance::maximal(abs, &staying);
    let to_stay = AbstractSpec {
        initial: spec.initial.clone(),
        target: stay.inside.clone(),
        obstacle: spec.obstacle.clone(),
    };
    let reach = worst_case_value(abs, &to_stay, cost, SynthesisOptions::default());
    let holding = stay.controller(abs, lengths, prefer);
    let controller = holding
        .iter()
        .zip(&reach.controller)
        .enumerate()
        .map(|(c, (&hold, &go))| if stay.inside[c] { hold } else { go })
        .collect();
    ReachAndStay {
        stay,
        reach,
        controller,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    /// The greatest fixed point by its definition: shrink `S` to the cells with an
    /// available action whose successors all lie in the current set, until nothing changes.
    fn brute_force(abs: &Abstraction, safe: &[bool]) -> Vec<bool> {
        let mut w = safe.to_vec();
        loop {
            let next: Vec<bool> = (0..abs.num_cells())
                .map(|c| {
                    w[c] && (0..abs.num_actions() as u32).any(|a| {
                        let s = abs.successors(CellId(c as u32), ActionId(a));
                        !s.is_empty() && s.iter().all(|q| w[q.index()])
                    })
                })
                .collect();
            if next == w {
                return w;
            }
            w = next;
        }
    }

    /// A random abstraction of `cells` cells and `actions` actions on two timesteps: each
    /// pair unavailable with probability 1/4, else 1 to 4 random successors, mostly near
    /// its cell so that long chains of removal occur.
    fn random_abstraction(
        rng: &mut Xoshiro256PlusPlus,
        cells: usize,
        actions: usize,
    ) -> Abstraction {
        let mut counts = Vec::new();
        let mut successors = Vec::new();
        for c in 0..cells {
            for _ in 0..actions {
                if rng.random_range(0..4) == 0 {
                    counts.push(0);
                    continue;
                }
                let mut s: Vec<CellId> = (0..rng.random_range(1..=4))
                    .map(|_| {
                        let near = c as i64 + rng.random_range(-3..=3);
                        let q = if rng.random_range(0..5) == 0 {
                            rng.random_range(0..cells as i64)
                        } else {
                            near.clamp(0, cells as i64 - 1)
                        };
                        CellId(q as u32)
                    })
                    .collect();
                s.sort_unstable();
                s.dedup();
                counts.push(s.len() as u32);
                successors.extend(s);
            }
        }
        let timesteps = (0..actions).map(|a| a % 2).collect();
        Abstraction::from_counts(cells, actions, timesteps, counts, successors)
    }

    #[test]
    fn the_fixed_point_equals_brute_force_on_random_abstractions() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(37);
        let (mut shrunk, mut nonempty) = (0, 0);
        for round in 0..300 {
            let cells = rng.random_range(1..60);
            let actions = rng.random_range(1..4);
            let abs = random_abstraction(&mut rng, cells, actions);
            let safe: Vec<bool> = (0..cells).map(|_| rng.random_range(0..5) != 0).collect();
            let got = Invariance::maximal(&abs, &safe);
            let want = brute_force(&abs, &safe);
            assert_eq!(got.inside, want, "round {round}");
            shrunk += usize::from(want != safe);
            nonempty += usize::from(want.iter().any(|&w| w));
            // The safe pairs are exactly the available actions whose successors stay in W.
            for c in 0..cells {
                for a in 0..actions as u32 {
                    let (cell, action) = (CellId(c as u32), ActionId(a));
                    let s = abs.successors(cell, action);
                    let keeps = want[c] && !s.is_empty() && s.iter().all(|q| want[q.index()]);
                    assert_eq!(
                        got.is_safe(cell, action),
                        keeps,
                        "round {round} {cell:?} {a}"
                    );
                }
            }
        }
        // The cases are not trivial: most shrink, and most keep a set.
        assert!(
            shrunk > 150 && nonempty > 150,
            "{shrunk} shrunk, {nonempty} non-empty"
        );
    }

    #[test]
    fn the_controller_keeps_the_set_and_prefers_the_asked_timestep() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(38);
        let lengths = [0.5, 2.0];
        for _ in 0..100 {
            let abs = random_abstraction(&mut rng, 40, 4);
            let safe = vec![true; 40];
            let inv = Invariance::maximal(&abs, &safe);
            for prefer in [Preference::Longest, Preference::Shortest] {
                let controller = inv.controller(&abs, &lengths, prefer);
                for (c, action) in controller.iter().enumerate() {
                    let cell = CellId(c as u32);
                    assert_eq!(action.is_some(), inv.inside[c]);
                    let Some(a) = *action else { continue };
                    assert!(
                        abs.successors(cell, a)
                            .iter()
                            .all(|q| inv.inside[q.index()])
                    );
                    let tau = lengths[abs.timestep_of(a)];
                    for b in (0..4).map(ActionId).filter(|&b| inv.is_safe(cell, b)) {
                        let other = lengths[abs.timestep_of(b)];
                        match prefer {
                            Preference::Longest => assert!(other <= tau),
                            Preference::Shortest => assert!(other >= tau),
                        }
                    }
                }
            }
        }
    }

    /// Reach and stay against its definition on random abstractions: the stay set is the
    /// brute-force fixed point inside the safe targets, and the value is value iteration's
    /// min-max to it over the usable pairs (available, no obstacle successor), bit for bit.
    #[test]
    fn reach_and_stay_equals_the_fixed_point_then_value_iteration() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(39);
        let lengths = [0.5, 2.0];
        let mut reached = 0;
        let mut nonempty_stay = 0;
        for round in 0..600 {
            let cells = rng.random_range(2..50);
            let actions = rng.random_range(1..4);
            let abs = random_abstraction(&mut rng, cells, actions);
            // A run of cells, whose successors (mostly near) can stay in it, and a few more.
            let from = rng.random_range(0..cells);
            let to = (from + rng.random_range(1..=cells / 2 + 1)).min(cells);
            let target: Vec<bool> = (0..cells)
                .map(|c| (from..to).contains(&c) || rng.random_range(0..8) == 0)
                .collect();
            let obstacle: Vec<bool> = (0..cells)
                .map(|c| !target[c] && rng.random_range(0..6) == 0)
                .collect();
            let spec = AbstractSpec {
                initial: vec![CellId(0)],
                target: target.clone(),
                obstacle: obstacle.clone(),
            };
            let cost = |_: CellId, a: ActionId| lengths[abs.timestep_of(a)];
            let got = reach_and_stay(&abs, &spec, cost, &lengths, Preference::Longest);
            let stay = brute_force(&abs, &target);
            assert_eq!(got.stay.inside, stay, "round {round}");
            // Value iteration to the stay set.
            let mut v: Vec<f64> = stay
                .iter()
                .map(|&s| if s { 0.0 } else { f64::INFINITY })
                .collect();
            loop {
                let mut changed = false;
                for c in (0..cells).filter(|&c| !stay[c] && !obstacle[c]) {
                    for a in (0..actions as u32).map(ActionId) {
                        let s = abs.successors(CellId(c as u32), a);
                        if s.is_empty() || s.iter().any(|q| obstacle[q.index()]) {
                            continue;
                        }
                        let worst = s.iter().map(|q| v[q.index()]).fold(0.0, f64::max);
                        let offer = cost(CellId(c as u32), a) + worst;
                        if offer < v[c] {
                            v[c] = offer;
                            changed = true;
                        }
                    }
                }
                if !changed {
                    break;
                }
            }
            assert_eq!(got.reach.value, v, "round {round}");
            reached += usize::from(v.iter().zip(&stay).any(|(x, &s)| x.is_finite() && !s));
            nonempty_stay += usize::from(stay.iter().any(|&s| s));
            // A controller wherever the value is finite: the stay set's actions keep it.
            for (c, action) in got.controller.iter().enumerate() {
                assert_eq!(action.is_some(), v[c].is_finite(), "round {round} cell {c}");
                if let (true, Some(a)) = (stay[c], action) {
                    let s = abs.successors(CellId(c as u32), *a);
                    assert!(s.iter().all(|q| stay[q.index()]));
                }
            }
        }
        // Not trivial: many stay sets, and many cases where cells outside reach them.
        assert!(
            nonempty_stay > 250 && reached > 80,
            "{reached} cases where some cell reaches the stay set, {nonempty_stay} stay sets"
        );
    }
}

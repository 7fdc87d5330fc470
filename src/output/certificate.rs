//! The report's part on the probabilistic certificate of sampled controllers: per row what
//! it says of the runs from I (the exact outcome of a one-point I's trajectory, or a bound)
//! and over the domain, beside the closed-loop failures each speaks of, and a paragraph
//! generated from the rows (where the bound is useful, where the closed loop contradicts
//! it, what a useful bound would take).

use super::tables::md_row;
use crate::audit::PacCertificate;
use crate::row_result::RowResult;
use crate::simulate::MonteCarlo;
use std::fmt::Write as _;

/// The failure share of a batch with its 95% interval, in percent.
fn failures(m: Option<&MonteCarlo>) -> String {
    m.filter(|m| m.runs > 0).map_or("-".into(), |m| {
        let (lo, hi) = m.success_interval;
        format!(
            "{:.2}% [{:.2}, {:.2}]",
            100.0 * (1.0 - m.success()),
            100.0 * (1.0 - hi),
            100.0 * (1.0 - lo)
        )
    })
}

fn percent(c: Option<&PacCertificate>) -> String {
    c.map_or("-".into(), |c| format!("{:.2}%", 100.0 * c.violation_upper))
}

fn bound(c: &PacCertificate) -> String {
    format!(
        "{:.2}% (at {:.0}%)",
        100.0 * c.violation_upper,
        100.0 * c.confidence
    )
}

/// The sampled rows that have a certificate: reach-avoid rows (the certificate follows
/// values that fall to the target, which a controller holding a set does not have).
fn certified_rows(rows: &[RowResult]) -> Vec<&RowResult> {
    rows.iter()
        .filter(|r| r.sampled.is_some() && r.spec.certifiable())
        .collect()
}

/// The table, when the experiment has sampled rows.
pub fn certificate_table(rows: &[RowResult]) -> Option<String> {
    let sampled = certified_rows(rows);
    if sampled.is_empty() {
        return None;
    }
    let mut out = md_row(
        &[
            "row",
            "N",
            "pairs from I",
            "steps K",
            "fresh samples (misses)",
            "reported from I",
            "from I",
            "bound, uniform in I's cells",
            "runs from I failing [95% CI]",
            "bound, mean over the domain",
            "runs over the domain failing [95% CI]",
            "closed loop",
            "samples per pair for the target",
        ]
        .map(String::from),
    );
    out += &md_row(&vec!["---".to_string(); 13]);
    for r in sampled {
        let s = r.sampled.as_ref().expect("filtered");
        let a = &s.audit;
        let pac = a.pac.as_ref();
        out += &md_row(&[
            r.row.clone(),
            s.samples.to_string(),
            pac.map_or("-".into(), |c| c.pairs.to_string()),
            pac.map_or("-".into(), |c| c.steps.to_string()),
            pac.map_or("-".into(), |c| format!("{} ({})", c.samples, c.misses)),
            match r.pac_from_initial() {
                Some("exact") => "exact outcome".into(),
                Some("bound, first step in I") => "bound, first step uniform in I".into(),
                Some(_) => "bound, uniform in I's cells".into(),
                None => "-".into(),
            },
            match (&a.from_point, pac) {
                (Some(p), _) => p.text(),
                (None, Some(c)) => bound(c),
                (None, None) => "infeasible".into(),
            },
            match (&a.from_point, pac) {
                (Some(_), Some(c)) => bound(c),
                _ => "-".into(),
            },
            failures(r.mc.as_ref()),
            percent(a.pac_domain.as_ref()),
            failures(r.stress.as_ref()),
            r.pac_check().map_or("-".into(), |c| c.text()),
            a.pac_samples_needed.map_or("-".into(), |m| {
                format!("{m} for {:.0}%", 100.0 * a.pac_target)
            }),
        ]);
    }
    Some(out)
}

/// What the rows say of the certificate, generated so that it never goes stale.
pub fn certificate_findings(rows: &[RowResult]) -> String {
    let sampled = certified_rows(rows);
    let mut out = String::new();
    let exact: Vec<&RowResult> = sampled
        .iter()
        .copied()
        .filter(|r| r.pac_from_initial() == Some("exact"))
        .collect();
    if !exact.is_empty() {
        let leaving: Vec<String> = exact
            .iter()
            .filter_map(|r| {
                let p = r.sampled.as_ref()?.audit.from_point.as_ref()?;
                p.leaves().then(|| format!("{} ({})", r.row, p.text()))
            })
            .collect();
        let _ = write!(
            out,
            "Where I is one point, every run from it is the same trajectory, so the report \
             gives its exact outcome instead of a probability: of {} such {}, {} {} the \
             abstraction's predictions{}. The bound for states uniform in I's cells is given \
             beside it, and is not a probability for the runs from the point. ",
            exact.len(),
            if exact.len() == 1 { "row" } else { "rows" },
            leaving.len(),
            if leaving.len() == 1 {
                "leaves"
            } else {
                "leave"
            },
            if leaving.is_empty() {
                String::new()
            } else {
                format!(": {}", leaving.join("; "))
            }
        );
    }
    let with: Vec<(&RowResult, &PacCertificate)> = sampled
        .iter()
        .filter(|r| r.pac_from_initial() != Some("exact"))
        .filter_map(|r| Some((*r, r.sampled.as_ref()?.audit.pac.as_ref()?)))
        .collect();
    match with
        .iter()
        .min_by(|a, b| a.1.violation_upper.total_cmp(&b.1.violation_upper))
    {
        Some(&(best_row, best)) => bound_findings(&mut out, &with, best_row, best),
        None if exact.is_empty() => {
            let _ = write!(
                out,
                "No sampled controller is feasible from I, so none has a certificate."
            );
            return out;
        }
        None => {}
    }
    let infeasible: Vec<&str> = sampled
        .iter()
        .filter(|r| r.sampled.as_ref().is_some_and(|s| s.audit.pac.is_none()))
        .map(|r| r.row.as_str())
        .collect();
    if !infeasible.is_empty() {
        let _ = write!(
            out,
            "Without a certificate (infeasible from I): {}. ",
            infeasible.join("; ")
        );
    }
    let below: Vec<(&RowResult, Vec<&str>)> = sampled
        .iter()
        .filter_map(|r| {
            let v = r.pac_check()?.violated();
            (!v.is_empty()).then_some((*r, v))
        })
        .collect();
    let checked = sampled.iter().filter(|r| r.pac_check().is_some()).count();
    if below.is_empty() {
        let _ = write!(
            out,
            "In all {checked} rows with a closed loop, no bound lies below the lower 95% limit \
             of the failure share of the runs it speaks of, and no exact outcome says a \
             trajectory stays where its runs fail."
        );
    } else {
        let _ = write!(
            out,
            "**The closed loop contradicts the certificate in {} of {checked} rows** (a bound \
             below the lower 95% limit of the observed failure share, or an exact outcome \
             that stays where the runs fail): {}.",
            below.len(),
            below
                .iter()
                .map(|(r, v)| format!("{} ({})", r.row, v.join(" and ")))
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    out
}

/// The paragraph on the bounds from a box I: the smallest, whether any meets the target,
/// and what would bring it there.
fn bound_findings(
    out: &mut String,
    with: &[(&RowResult, &PacCertificate)],
    best_row: &RowResult,
    best: &PacCertificate,
) {
    let target = best_row.sampled.as_ref().expect("sampled").audit.pac_target;
    let useful: Vec<&str> = with
        .iter()
        .filter(|(_, c)| c.violation_upper <= target)
        .map(|(r, _)| r.row.as_str())
        .collect();
    let _ = write!(
        *out,
        "Where I is a box, the certificate bounds, at confidence {:.0}%, the probability that \
         a run from a uniform state of I's cells (of I itself for the first step where I \
         does not fill them) leaves the abstraction's predictions. Its smallest value is \
         {:.2}% ({}: {} pairs from I, at most {} steps, {} fresh samples of which {} \
         missed). ",
        100.0 * best.confidence,
        100.0 * best.violation_upper,
        best_row.row,
        best.pairs,
        best.steps,
        best.samples,
        best.misses
    );
    if useful.is_empty() {
        let _ = write!(
            *out,
            "No row is certified below the target of {:.0}%",
            100.0 * target
        );
        let needed = best_row
            .sampled
            .as_ref()
            .and_then(|s| s.audit.pac_samples_needed);
        if best.observed > target {
            let _ = write!(
                *out,
                ": more fresh samples alone would not do it, since the observed miss shares \
                 alone sum to {:.2}% along the worst path; the abstraction itself has to miss \
                 less (a larger N). ",
                100.0 * best.observed
            );
        } else {
            let _ = write!(
                *out,
                "; the observed miss shares sum to {:.2}% along the worst path, so more fresh \
                 samples could do it",
                100.0 * best.observed
            );
            match needed {
                Some(m) => {
                    let _ = write!(*out, " (with no miss, {m} per pair would). ");
                }
                None => *out += ". ",
            }
        }
    } else {
        let _ = write!(
            *out,
            "It is at most {:.0}% in {} of {} rows: {}. ",
            100.0 * target,
            useful.len(),
            with.len(),
            useful.join("; ")
        );
    }
}

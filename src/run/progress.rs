//! Progress of a row and of the timestep search: on a terminal one bar per row, pointed at
//! each stage in turn; elsewhere (a log file, a batch job) a line a minute with the stage
//! and its position, so that a long run is never silent for more than a minute.

use crate::plan::Experiment;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

const PROGRESS_TEMPLATE: &str = "{prefix:>24} {msg:<26} [{bar:30}] {pos}/{len} ({elapsed})";

/// How often a run without a terminal reports where it is.
const LINE_EVERY: Duration = Duration::from_secs(60);

pub(super) fn stage(bar: &ProgressBar, what: &str, total: u64) {
    bar.set_message(what.to_string());
    bar.set_length(total);
    bar.set_position(0);
}

/// The progress of one row (or the search); `show` false: none at all (tests, shards that
/// report through their records).
pub(super) fn progress_bar(exp: &Experiment, plan_label: &str, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let prefix = format!("{} [{}]", exp.name, plan_label);
    if !std::io::stderr().is_terminal() {
        return progress_lines(prefix);
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(PROGRESS_TEMPLATE)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(prefix);
    bar
}

/// A bar drawn nowhere whose state a thread prints as a line every [`LINE_EVERY`], until
/// the bar is finished or dropped.
fn progress_lines(prefix: String) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
    let weak = bar.downgrade();
    let started = Instant::now();
    std::thread::spawn(move || {
        let mut last = Instant::now();
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let Some(bar) = weak.upgrade() else { return };
            if bar.is_finished() {
                return;
            }
            if last.elapsed() >= LINE_EVERY {
                last = Instant::now();
                eprintln!(
                    "{prefix}: {} {}/{} ({:.0} s)",
                    bar.message(),
                    bar.position(),
                    bar.length().unwrap_or(0),
                    started.elapsed().as_secs_f64()
                );
            }
        }
    });
    bar
}

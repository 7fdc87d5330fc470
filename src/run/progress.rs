//! Progress bars of a row and of the timestep search: one bar per row, pointed at each
//! stage in turn.

use crate::plan::Experiment;
use indicatif::{ProgressBar, ProgressStyle};

const PROGRESS_TEMPLATE: &str = "{prefix:>24} {msg:<26} [{bar:30}] {pos}/{len} ({elapsed})";

pub(super) fn stage(bar: &ProgressBar, what: &str, total: u64) {
    bar.set_message(what.to_string());
    bar.set_length(total);
    bar.set_position(0);
}

pub(super) fn progress_bar(exp: &Experiment, plan_label: &str, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(PROGRESS_TEMPLATE)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} [{}]", exp.name, plan_label));
    bar
}

//! Progress display on standard error (indicatif), drawn only when standard error is a terminal:
//! a bar per run ([`RunProgress`], an observer of the driver) and one bar per batch of runs
//! ([`BatchProgress`]). Nothing outside this file names the progress-bar type.

use crate::error::Result;
use crate::integrators::{Observer, StepView};
use std::io::IsTerminal;

/// The progress of one run in time, shown after about a second.
pub struct RunProgress(indicatif::ProgressBar);

impl RunProgress {
    /// A bar labelled `label`, or `None` when standard error is not a terminal.
    pub fn delayed(label: String) -> Option<RunProgress> {
        if !std::io::stderr().is_terminal() {
            return None;
        }
        let pb = indicatif::ProgressBar::with_draw_target(
            Some(1000),
            indicatif::ProgressDrawTarget::hidden(),
        );
        pb.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        pb.set_message(label);
        let shown = pb.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(1000));
            if !shown.is_finished() {
                shown.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
        });
        Some(RunProgress(pb))
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.0.finish_and_clear();
    }
}

impl Observer for RunProgress {
    fn observe(&mut self, s: &StepView) -> Result<()> {
        self.0.set_position((1000.0 * s.t / s.t_end) as u64);
        Ok(())
    }
}

/// One bar for a whole batch of runs.
#[derive(Clone)]
pub struct BatchProgress(Option<indicatif::ProgressBar>);

impl BatchProgress {
    /// A bar of `total` runs (hidden unless standard error is a terminal and `enabled`).
    pub fn new(total: u64, enabled: bool) -> BatchProgress {
        BatchProgress::named("report", "runs", total, enabled)
    }

    /// A bar `label [====] pos/total unit, …` (hidden unless standard error is a terminal and
    /// `enabled`).
    pub fn named(label: &str, unit: &str, total: u64, enabled: bool) -> BatchProgress {
        if !enabled || !std::io::stderr().is_terminal() {
            return BatchProgress(None);
        }
        let pb = indicatif::ProgressBar::new(total);
        pb.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{label} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, eta {{eta}}  {{msg}}"
            ))
            .expect("valid template")
            .progress_chars("=> "),
        );
        BatchProgress(Some(pb))
    }

    /// No bar.
    pub fn hidden() -> BatchProgress {
        BatchProgress(None)
    }

    /// One run finished.
    pub fn done(&self, what: &str) {
        if let Some(pb) = &self.0 {
            pb.set_message(what.to_string());
            pb.inc(1);
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        if let Some(pb) = &self.0 {
            pb.finish_and_clear();
        }
    }
}

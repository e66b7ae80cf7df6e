//! Progress display on standard error (indicatif), drawn only when standard error is a terminal:
//! a bar per run ([`RunProgress`], an observer of the driver) and one bar per batch of runs
//! ([`BatchProgress`], which without a terminal prints one line per finished scenario). Nothing
//! outside this file names the progress-bar type.

use crate::error::Result;
use crate::integrators::{Observer, StepView};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::Instant;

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

/// One bar for a whole batch of runs. With a cost plan ([`BatchProgress::plan`]) the bar and
/// its ETA follow the expected cost of the runs (elapsed × remaining cost / finished cost), not
/// their count; when standard error is not a terminal, a planned batch prints one line per
/// finished group (scenario) instead of a bar.
#[derive(Clone)]
pub struct BatchProgress(Option<Arc<Batch>>);

struct Batch {
    bar: Option<indicatif::ProgressBar>,
    label: String,
    unit: String,
    start: Instant,
    state: Mutex<State>,
}

#[derive(Default)]
struct State {
    total: u64,
    done: u64,
    cost_total: f64,
    cost_done: f64,
    /// `label → (group, expected cost)` of the planned runs.
    plan: HashMap<String, (String, f64)>,
    /// Runs left per group.
    left: HashMap<String, usize>,
}

/// `1m20s`, `35s`.
fn duration(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

impl State {
    /// `12/80 runs, eta 1m20s` (eta from the cost when planned, else from the count).
    fn status(&self, unit: &str, elapsed: f64) -> String {
        let (done, total) = if self.cost_total > 0.0 {
            (self.cost_done, self.cost_total)
        } else {
            (self.done as f64, self.total as f64)
        };
        let eta = if done > 0.0 {
            duration(elapsed * (total - done).max(0.0) / done)
        } else {
            "?".into()
        };
        format!("{}/{} {unit}, eta {eta}", self.done, self.total)
    }

    fn fraction(&self) -> f64 {
        if self.cost_total > 0.0 {
            self.cost_done / self.cost_total
        } else if self.total > 0 {
            self.done as f64 / self.total as f64
        } else {
            0.0
        }
    }
}

impl BatchProgress {
    /// A bar of `total` runs (hidden unless `enabled`; a bar only when standard error is a
    /// terminal).
    pub fn new(total: u64, enabled: bool) -> BatchProgress {
        BatchProgress::named("report", "runs", total, enabled)
    }

    /// A bar `label [====] pos/total unit, …` (hidden unless `enabled`; a bar only when
    /// standard error is a terminal).
    pub fn named(label: &str, unit: &str, total: u64, enabled: bool) -> BatchProgress {
        if !enabled {
            return BatchProgress(None);
        }
        let bar = std::io::stderr().is_terminal().then(|| {
            let pb = indicatif::ProgressBar::new(1000);
            pb.set_style(
                indicatif::ProgressStyle::with_template(&format!(
                    "{label} [{{bar:40}}] {{elapsed}} elapsed, {{msg}}"
                ))
                .expect("valid template")
                .progress_chars("=> "),
            );
            pb
        });
        BatchProgress(Some(Arc::new(Batch {
            bar,
            label: label.into(),
            unit: unit.into(),
            start: Instant::now(),
            state: Mutex::new(State {
                total,
                ..State::default()
            }),
        })))
    }

    /// No bar.
    pub fn hidden() -> BatchProgress {
        BatchProgress(None)
    }

    /// The runs to come: `(label, group, expected cost)` each (the labels [`BatchProgress::done`]
    /// receives). The bar then follows the cost, and without a terminal each group prints a
    /// line when its last run finishes.
    pub fn plan(&self, runs: impl IntoIterator<Item = (String, String, f64)>) {
        let Some(b) = &self.0 else { return };
        let mut st = b.state.lock().expect("progress state");
        for (label, group, cost) in runs {
            st.cost_total += cost;
            *st.left.entry(group.clone()).or_default() += 1;
            st.plan.insert(label, (group, cost));
        }
    }

    /// One run finished.
    pub fn done(&self, what: &str) {
        let Some(b) = &self.0 else { return };
        let mut st = b.state.lock().expect("progress state");
        st.done += 1;
        let elapsed = b.start.elapsed().as_secs_f64();
        let group = st.plan.get(what).cloned();
        let mut finished_group = None;
        if let Some((g, cost)) = group {
            st.cost_done += cost;
            let left = st.left.entry(g.clone()).or_default();
            *left = left.saturating_sub(1);
            if *left == 0 {
                finished_group = Some(g);
            }
        }
        let status = st.status(&b.unit, elapsed);
        match &b.bar {
            Some(pb) => {
                pb.set_position((1000.0 * st.fraction()).round() as u64);
                pb.set_message(format!("{status}  {what}"));
            }
            None => {
                if let Some(g) = finished_group {
                    eprintln!(
                        "{}: {g} done ({status}, {} elapsed)",
                        b.label,
                        duration(elapsed)
                    );
                }
            }
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        if let Some(pb) = self.0.as_ref().and_then(|b| b.bar.as_ref()) {
            pb.finish_and_clear();
        }
    }
}

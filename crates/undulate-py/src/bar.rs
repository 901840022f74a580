//! The Python package's progress bar for `progress=True`: the command line's style (one bar on
//! stderr, drawn only on a terminal), fed by the libraries' [`Progress`] reports.

use indicatif::{ProgressBar, ProgressStyle};
use std::ops::ControlFlow;
use undulate_core::progress::{Phase, Progress};

/// One bar for one phase, created at the first report.
pub struct StderrBar {
    label: &'static str,
    bar: std::sync::Mutex<Option<ProgressBar>>,
}

impl StderrBar {
    /// A bar labelled `label`.
    pub fn new(label: &'static str) -> Self {
        StderrBar {
            label,
            bar: std::sync::Mutex::new(None),
        }
    }
}

impl Progress for StderrBar {
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()> {
        if let Ok(mut bar) = self.bar.lock() {
            let pb = bar.get_or_insert_with(|| {
                let pb = ProgressBar::new(total.max(0.0).ceil() as u64);
                let template = format!(
                    "{{msg:>12}} [{{bar:40}}] {{pos}}/{{len}} {} ({{eta}} left)",
                    phase.unit()
                );
                if let Ok(style) = ProgressStyle::with_template(&template) {
                    pb.set_style(style.progress_chars("=> "));
                }
                pb.set_message(self.label);
                pb
            });
            pb.set_position(done.max(0.0) as u64);
        }
        ControlFlow::Continue(())
    }
}

impl Drop for StderrBar {
    fn drop(&mut self) {
        if let Ok(mut bar) = self.bar.lock()
            && let Some(pb) = bar.take()
        {
            pb.finish_and_clear();
        }
    }
}

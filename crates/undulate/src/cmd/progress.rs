//! The command line's one progress-bar style: what every library's [`Progress`] report looks
//! like on a terminal (a solve's model time, a sweep's runs, a fit's generations, a video's
//! frames). Nothing is drawn when stderr is not a terminal (indicatif's stderr target), so
//! scripts and tests see only the final summary lines.

use indicatif::{ProgressBar, ProgressStyle};
use std::ops::ControlFlow;
use std::sync::Mutex;
use undulate_core::progress::{Phase, Progress};

/// A bar on stderr for whichever phase reports; a new phase replaces the last one's bar.
pub struct Bar {
    label: String,
    current: Mutex<Option<(Phase, ProgressBar)>>,
}

impl Bar {
    /// A bar labelled `label` (e.g. "simulate").
    pub fn new(label: &str) -> Self {
        Bar {
            label: label.to_string(),
            current: Mutex::new(None),
        }
    }

    fn bar(&self, phase: Phase, total: f64) -> ProgressBar {
        let pb = ProgressBar::new(total.max(0.0).ceil() as u64);
        let template = format!(
            "{{msg:>12}} [{{bar:40}}] {{pos}}/{{len}} {} ({{eta}} left)",
            phase.unit()
        );
        if let Ok(style) = ProgressStyle::with_template(&template) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(self.label.clone());
        pb
    }
}

impl Progress for Bar {
    fn update(&self, phase: Phase, done: f64, total: f64) -> ControlFlow<()> {
        let Ok(mut current) = self.current.lock() else {
            return ControlFlow::Continue(());
        };
        if current.as_ref().is_none_or(|(p, _)| *p != phase) {
            if let Some((_, old)) = current.take() {
                old.finish_and_clear();
            }
            *current = Some((phase, self.bar(phase, total)));
        }
        if let Some((_, pb)) = current.as_ref() {
            pb.set_position(done.max(0.0) as u64);
        }
        ControlFlow::Continue(())
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Ok(mut current) = self.current.lock()
            && let Some((_, pb)) = current.take()
        {
            pb.finish_and_clear();
        }
    }
}

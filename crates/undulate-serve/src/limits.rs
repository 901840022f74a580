//! What one request may ask of the server, checked before any work.
//!
//! A page that anyone on the network can reach must not be able to ask for a run that takes the
//! machine's memory or minutes of its cores: the model's size (pairs, neurons), its grid
//! (samples, time span), the frames to draw, the Lyapunov time and a sweep's runs are bounded
//! here. The messages have the shape of the model's own errors (`WHERE: KEY = VALUE: why`), with
//! `WHERE` the `--set` that brought the value or the model's origin, so that the page shows the
//! same kind of line the command line prints.

use serde::Serialize;
use undulate_core::Model;
use undulate_core::model::Topology;

/// The bounds. `Default` gives the documented ones (docs/serve.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Request body size in bytes (413 beyond).
    pub max_body_bytes: usize,
    /// Pairs of a chain (a custom network: twice this many neurons).
    pub max_pairs: usize,
    /// Samples on the output grid.
    pub max_samples: usize,
    /// Model time span `t_end - t_start`.
    pub max_time_span: f64,
    /// Worm frames sent to the page (or drawn into a GIF).
    pub max_frames: usize,
    /// Model time of the Lyapunov measurement.
    pub max_lyapunov_time: f64,
    /// Runs of one sweep.
    pub max_sweep_runs: u64,
    /// Requests waiting for the pool beyond the ones running (503 beyond).
    pub max_queued: usize,
    /// Wall-clock seconds one solve may take before it is stopped (422 naming the budget).
    pub max_solve_seconds: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_body_bytes: 256 * 1024,
            max_pairs: 48,
            max_samples: 200_001,
            max_time_span: 20_000.0,
            max_frames: 2_000,
            max_lyapunov_time: 5_000.0,
            max_sweep_runs: 441,
            max_queued: 256,
            max_solve_seconds: 60.0,
        }
    }
}

/// Where a value came from, for the message: the `--set` argument that set `key`, if one did,
/// else the model's origin.
fn place(key: &str, origin: &str, sets: &[String]) -> String {
    sets.iter()
        .rev()
        .find(|s| s.split_once('=').is_some_and(|(k, _)| k.trim() == key))
        .map(|s| format!("--set {}", undulate_core::model::clip(s)))
        .unwrap_or_else(|| origin.to_string())
}

impl Limits {
    /// Checks a resolved model against the bounds; `origin` and `sets` say where its values came
    /// from. The error is one line.
    pub fn check_model(&self, model: &Model, origin: &str, sets: &[String]) -> Result<(), String> {
        let over = |key: &str, value: String, what: String| {
            Err(format!(
                "{}: {key} = {value}: {what} (the limit of this server; see docs/serve.md)",
                place(key, origin, sets)
            ))
        };
        let n = &model.network;
        match n.topology {
            Topology::Chain if n.pairs > self.max_pairs => {
                return over(
                    "network.pairs",
                    n.pairs.to_string(),
                    format!("more than {} pairs", self.max_pairs),
                );
            }
            Topology::Custom if n.neurons.len() > 2 * self.max_pairs => {
                return over(
                    "network.neurons",
                    format!("[{} neurons]", n.neurons.len()),
                    format!("more than {} neurons", 2 * self.max_pairs),
                );
            }
            _ => {}
        }
        let s = &model.simulation;
        if s.samples > self.max_samples {
            return over(
                "simulation.samples",
                s.samples.to_string(),
                format!("more than {} samples", self.max_samples),
            );
        }
        if s.t_end - s.t_start > self.max_time_span {
            return over(
                "simulation.t_end",
                s.t_end.to_string(),
                format!(
                    "a run longer than {} time units (t_start = {})",
                    self.max_time_span, s.t_start
                ),
            );
        }
        model
            .check_memory(undulate_core::model::MachineMemory::read())
            .map_err(|e| format!("{origin}: {e}"))?;
        Ok(())
    }

    /// Checks the drawing options of a simulate request against the model's grid and the bounds:
    /// `frame_step` at least the sampling interval, at most [`Limits::max_frames`] frames in the
    /// window, a Lyapunov time in `[0, max_lyapunov_time]`.
    pub fn check_view(&self, model: &Model, view: &crate::draw::View) -> Result<(), String> {
        let dt = model.simulation.dt();
        let step = view.frame_step;
        if !(step.is_finite() && step > 0.0) {
            return Err(format!(
                "frame_step {step}: must be a positive number of time units"
            ));
        }
        if step < dt * (1.0 - 1e-9) {
            return Err(format!(
                "frame_step {step}: below the model's sampling interval {dt} (frames would repeat samples); use at least {dt} or raise simulation.samples"
            ));
        }
        if !(view.window.is_finite() && view.window > 0.0) {
            return Err(format!(
                "window {}: must be a positive number of time units",
                view.window
            ));
        }
        let span = view
            .window
            .min(model.simulation.t_end - model.simulation.t_start);
        let frames = (span / step).floor() + 1.0;
        if frames > self.max_frames as f64 {
            return Err(format!(
                "window {} / frame_step {step}: {frames} frames, more than the {} this server draws; raise frame_step or shorten window",
                view.window, self.max_frames
            ));
        }
        let ly = view.lyapunov_time;
        if !(ly.is_finite() && (0.0..=self.max_lyapunov_time).contains(&ly)) {
            return Err(format!(
                "lyapunov_time {ly}: must be in [0, {}] (0 skips the Lyapunov exponent)",
                self.max_lyapunov_time
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_model_is_within_the_limits() {
        let m = Model::paper();
        Limits::default()
            .check_model(&m, "<default model>", &[])
            .unwrap();
    }

    #[test]
    fn too_many_pairs_names_the_set_that_asked() {
        let sets = vec!["network.pairs=500".to_string()];
        let m = Model::from_toml_str("", "<default model>", &sets).unwrap();
        let e = Limits::default()
            .check_model(&m, "<default model>", &sets)
            .unwrap_err();
        assert!(
            e.starts_with("--set network.pairs=500: network.pairs = 500: more than 48 pairs"),
            "{e}"
        );
    }

    #[test]
    fn a_long_run_from_the_file_names_the_file() {
        let m = Model::from_toml_str(
            "[simulation]\nt_end = 1e6\nsamples = 1001\n",
            "big.toml",
            &[] as &[&str],
        )
        .unwrap();
        let e = Limits::default()
            .check_model(&m, "big.toml", &[])
            .unwrap_err();
        assert!(
            e.starts_with("big.toml: simulation.t_end = 1000000: a run longer"),
            "{e}"
        );
    }
}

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

/// Why a request was refused before any work: a model or a drawing beyond [`Limits`]. `Display`
/// is one line, `WHERE: KEY = VALUE: why` for the model's values (`WHERE` the `--set` that
/// brought the value, or the model's origin); as an answer it is a 422.
#[derive(Debug, thiserror::Error)]
pub enum LimitError {
    /// A chain of more pairs than [`Limits::max_pairs`].
    #[error(
        "{place}: network.pairs = {pairs}: more than {max} pairs (the limit of this server; see docs/serve.md)"
    )]
    Pairs {
        /// Where the value came from.
        place: String,
        /// The pairs asked for.
        pairs: usize,
        /// The limit.
        max: usize,
    },
    /// A custom network of more neurons than twice [`Limits::max_pairs`].
    #[error(
        "{place}: network.neurons = [{neurons} neurons]: more than {max} neurons (the limit of this server; see docs/serve.md)"
    )]
    Neurons {
        /// Where the value came from.
        place: String,
        /// The neurons asked for.
        neurons: usize,
        /// The limit.
        max: usize,
    },
    /// More samples than [`Limits::max_samples`].
    #[error(
        "{place}: simulation.samples = {samples}: more than {max} samples (the limit of this server; see docs/serve.md)"
    )]
    Samples {
        /// Where the value came from.
        place: String,
        /// The samples asked for.
        samples: usize,
        /// The limit.
        max: usize,
    },
    /// A time span longer than [`Limits::max_time_span`].
    #[error(
        "{place}: simulation.t_end = {t_end}: a run longer than {max} time units (t_start = {t_start}) (the limit of this server; see docs/serve.md)"
    )]
    TimeSpan {
        /// Where `t_end` came from.
        place: String,
        /// The run's start.
        t_start: f64,
        /// The run's end.
        t_end: f64,
        /// The limit of `t_end - t_start`.
        max: f64,
    },
    /// A run that does not fit the machine's memory.
    #[error("{origin}: {source}")]
    Memory {
        /// The model's origin.
        origin: String,
        /// The estimate against the machine.
        source: undulate_core::model::TooLarge,
    },
    /// A `frame_step` that is not a positive number.
    #[error("frame_step {step}: must be a positive number of time units")]
    FrameStep {
        /// The step asked for.
        step: f64,
    },
    /// A `frame_step` below the model's sampling interval.
    #[error(
        "frame_step {step}: below the model's sampling interval {dt} (frames would repeat samples); use at least {dt} or raise simulation.samples"
    )]
    FrameStepBelowDt {
        /// The step asked for.
        step: f64,
        /// The sampling interval.
        dt: f64,
    },
    /// A `window` that is not a positive number.
    #[error("window {window}: must be a positive number of time units")]
    Window {
        /// The window asked for.
        window: f64,
    },
    /// More frames than [`Limits::max_frames`].
    #[error(
        "window {window} / frame_step {step}: {frames} frames, more than the {max} this server draws; raise frame_step or shorten window"
    )]
    Frames {
        /// The window asked for.
        window: f64,
        /// The frame step asked for.
        step: f64,
        /// The frames they make.
        frames: f64,
        /// The limit.
        max: usize,
    },
    /// A `lyapunov_time` outside `[0, max_lyapunov_time]`.
    #[error("lyapunov_time {time}: must be in [0, {max}] (0 skips the Lyapunov exponent)")]
    LyapunovTime {
        /// The time asked for.
        time: f64,
        /// The limit.
        max: f64,
    },
}

impl From<LimitError> for crate::error::ApiError {
    fn from(e: LimitError) -> crate::error::ApiError {
        crate::error::ApiError::unprocessable(e.to_string())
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
    /// from.
    pub fn check_model(
        &self,
        model: &Model,
        origin: &str,
        sets: &[String],
    ) -> Result<(), LimitError> {
        let at = |key: &str| place(key, origin, sets);
        let n = &model.network;
        match n.topology {
            Topology::Chain if n.pairs > self.max_pairs => {
                return Err(LimitError::Pairs {
                    place: at("network.pairs"),
                    pairs: n.pairs,
                    max: self.max_pairs,
                });
            }
            Topology::Custom if n.neurons.len() > 2 * self.max_pairs => {
                return Err(LimitError::Neurons {
                    place: at("network.neurons"),
                    neurons: n.neurons.len(),
                    max: 2 * self.max_pairs,
                });
            }
            _ => {}
        }
        let s = &model.simulation;
        if s.samples > self.max_samples {
            return Err(LimitError::Samples {
                place: at("simulation.samples"),
                samples: s.samples,
                max: self.max_samples,
            });
        }
        if s.t_end - s.t_start > self.max_time_span {
            return Err(LimitError::TimeSpan {
                place: at("simulation.t_end"),
                t_start: s.t_start,
                t_end: s.t_end,
                max: self.max_time_span,
            });
        }
        model
            .check_memory(undulate_core::model::MachineMemory::read())
            .map_err(|source| LimitError::Memory {
                origin: origin.to_string(),
                source,
            })?;
        Ok(())
    }

    /// Checks the drawing options of a simulate request against the model's grid and the bounds:
    /// `frame_step` at least the sampling interval, at most [`Limits::max_frames`] frames in the
    /// window, a Lyapunov time in `[0, max_lyapunov_time]`.
    pub fn check_view(&self, model: &Model, view: &crate::draw::View) -> Result<(), LimitError> {
        let dt = model.simulation.dt();
        let step = view.frame_step;
        if !(step.is_finite() && step > 0.0) {
            return Err(LimitError::FrameStep { step });
        }
        if step < dt * (1.0 - 1e-9) {
            return Err(LimitError::FrameStepBelowDt { step, dt });
        }
        let window = view.window;
        if !(window.is_finite() && window > 0.0) {
            return Err(LimitError::Window { window });
        }
        let span = window.min(model.simulation.t_end - model.simulation.t_start);
        let frames = (span / step).floor() + 1.0;
        if frames > self.max_frames as f64 {
            return Err(LimitError::Frames {
                window,
                step,
                frames,
                max: self.max_frames,
            });
        }
        let time = view.lyapunov_time;
        if !(time.is_finite() && (0.0..=self.max_lyapunov_time).contains(&time)) {
            return Err(LimitError::LyapunovTime {
                time,
                max: self.max_lyapunov_time,
            });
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
            matches!(&e, LimitError::Pairs { place, pairs: 500, max: 48 } if place == "--set network.pairs=500"),
            "{e:?}"
        );
        let e = e.to_string();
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
        assert!(matches!(e, LimitError::TimeSpan { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.starts_with("big.toml: simulation.t_end = 1000000: a run longer"),
            "{e}"
        );
    }

    #[test]
    fn too_many_samples_and_views_beyond_the_limits_are_422s_naming_the_value() {
        let sets = vec!["simulation.samples=300000".to_string()];
        let m = Model::from_toml_str("", "<default model>", &sets).unwrap();
        let e = Limits::default()
            .check_model(&m, "<default model>", &sets)
            .unwrap_err();
        assert!(
            matches!(
                e,
                LimitError::Samples {
                    samples: 300000,
                    max: 200_001,
                    ..
                }
            ),
            "{e:?}"
        );
        let answer = crate::error::ApiError::from(e);
        assert_eq!(answer.status, axum::http::StatusCode::UNPROCESSABLE_ENTITY);
        assert_eq!(
            answer.message,
            "--set simulation.samples=300000: simulation.samples = 300000: more than 200001 samples (the limit of this server; see docs/serve.md)"
        );

        let m = Model::paper();
        let dt = m.simulation.dt();
        let view = |frame_step: f64, window: f64, lyapunov_time: f64| crate::draw::View {
            frame_step,
            window,
            lyapunov_time,
        };
        let check = |v| Limits::default().check_view(&m, &v);
        assert!(check(crate::draw::View::default()).is_ok());
        let e = check(view(0.0, 100.0, 0.0)).unwrap_err();
        assert!(
            matches!(e, LimitError::FrameStep { step } if step == 0.0),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "frame_step 0: must be a positive number of time units"
        );
        let e = check(view(dt / 2.0, 100.0, 0.0)).unwrap_err();
        assert!(matches!(e, LimitError::FrameStepBelowDt { .. }), "{e:?}");
        assert!(
            e.to_string()
                .contains(&format!("below the model's sampling interval {dt}")),
            "{e}"
        );
        let e = check(view(1.0, f64::NAN, 0.0)).unwrap_err();
        assert!(matches!(e, LimitError::Window { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "window NaN: must be a positive number of time units"
        );
        // 2000 time units every 0.5: 4001 frames.
        let e = check(view(0.5, 2000.0, 0.0)).unwrap_err();
        assert!(
            matches!(e, LimitError::Frames { frames, max: 2000, .. } if frames == 4001.0),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "window 2000 / frame_step 0.5: 4001 frames, more than the 2000 this server draws; raise frame_step or shorten window"
        );
        let e = check(view(1.0, 100.0, 1e9)).unwrap_err();
        assert!(
            matches!(e, LimitError::LyapunovTime { time, max } if time == 1e9 && max == 5000.0),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "lyapunov_time 1000000000: must be in [0, 5000] (0 skips the Lyapunov exponent)"
        );
    }
}

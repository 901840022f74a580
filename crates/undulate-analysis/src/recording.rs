//! The metrics of `undulate analyze` measured on a tracked worm's skeletons (a WCON file), so
//! that model and worm are measured by the same code: `undulate analyze --recording FILE.wcon`.
//!
//! From the skeletons (read by [`undulate_body::wcon::read_path`]: times in seconds, lengths in
//! millimetres, records merged in time order) each frame with every point present becomes 48
//! tangent angles ([`posture_angles`], mean removed); frames with a missing (null) point are
//! skipped and counted. Then:
//! * `frequency` (cycles per second) and `period`: from the upward crossings of the mid-body
//!   tangent angle through its mean ([`crate::wave::crossings`], the detector `analyze` uses);
//!   where there are fewer than three, the rate of the eigenworm phase `atan2(a3, a2)`;
//! * `wavelength_body_lengths`: each tangent angle is demodulated at `frequency`
//!   (`c_j = sum_t theta_j(t) e^{-2 pi i f t}`); the phase of `c_j`, unwrapped head to tail,
//!   falls by `2 pi` per wavelength; its least-squares slope against arc length (body lengths)
//!   gives the wavelength;
//! * `curvature_amplitude_profile`: the amplitude `2 |c_j| / frames` of the curvature
//!   (`d theta / ds`, radians per body length) at [`PROFILE_POINTS`] positions head to tail;
//! * `eigenworms` and `eigenworm_variance_4`: as in `analyze`;
//! * `lyapunov_max`: [`estimate_series`] on the amplitude `a2` over the longest stretch of
//!   uniformly spaced frames, all four leading amplitudes' estimates in `eigenworm_lyapunov`.

use crate::eigenworms::{ANGLES, Basis, EigenwormSummary, posture_angles};
use crate::lyapunov::{SeriesOptions, estimate_series};
use crate::report::EigenwormRecord;
use serde::Serialize;
use std::path::Path;
use undulate_body::wcon::{WconFile, Worm, read_path};

/// Positions of the curvature amplitude profile, head to tail.
pub const PROFILE_POINTS: usize = 12;
/// Fewest usable frames.
pub const MIN_FRAMES: usize = 20;

/// The largest change of posture (the standard deviation over time of a tangent angle, radians)
/// of a worm that does not move: a body that bends by less has no undulation to measure (its
/// frequency would be rounding error).
pub const STILL_RADIANS: f64 = 1e-3;

/// Why a recording could not be analysed. `Display` is one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The WCON file is unreadable or breaks the format.
    #[error(transparent)]
    Wcon(#[from] undulate_body::wcon::WconError),
    /// Anything else.
    #[error("{0}")]
    Invalid(String),
}

/// One eigenworm amplitude's Lyapunov estimate.
#[derive(Debug, Clone, Serialize)]
pub struct ModeLyapunov {
    /// Mode, 1-based (`a1`..`a4`).
    pub mode: usize,
    /// Rosenstein's estimate in its scaling region, per second.
    pub lyapunov_max: f64,
    /// Its standard error.
    pub std_error: f64,
    /// Kantz's estimate, per second.
    pub kantz: f64,
    /// The verdict ([`crate::scaling`]).
    pub verdict: &'static str,
    /// Embedding dimension, delay, Theiler window and trajectory length chosen.
    pub emb_dim: usize,
    /// Delay, frames.
    pub lag: usize,
    /// Theiler window, frames.
    pub min_tsep: usize,
    /// Steps followed.
    pub trajectory_len: usize,
}

/// The analysis of one tracked worm; keys shared with `analyze --json` mean the same quantity.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingReport {
    /// `"undulate"`.
    pub program: &'static str,
    /// The version that wrote it.
    pub version: &'static str,
    /// The WCON file.
    pub recording: String,
    /// The worm's id.
    pub worm: String,
    /// Frames in the record, and those used (every point present).
    pub frames_total: usize,
    /// Frames used.
    pub frames: usize,
    /// Frames skipped for a missing point.
    pub frames_skipped: usize,
    /// Times of the first and last frame used, seconds.
    pub window: [f64; 2],
    /// Undulation period, seconds.
    pub period: Option<f64>,
    /// Undulation frequency, cycles per second.
    pub frequency: Option<f64>,
    /// Wavelength of the bending wave, body lengths.
    pub wavelength_body_lengths: Option<f64>,
    /// `"head_to_tail"` when the phase falls from head to tail (forward locomotion),
    /// `"tail_to_head"` otherwise.
    pub wave_direction: &'static str,
    /// Curvature amplitude at [`PROFILE_POINTS`] positions head to tail, radians per body length.
    pub curvature_amplitude_profile: Vec<f64>,
    /// Mean body length, millimetres.
    pub body_length_mm: f64,
    /// Mean speed of the body's centre (the arc-length weighted centroid of the skeleton) along
    /// the direction the head points, mm/s: the net displacement from the first frame used to
    /// the last over the time between them, positive head first, as `analyze`'s
    /// `locomotion.speed_mm_per_s` of a run.
    pub speed_mm_per_s: f64,
    /// Eigenworm statistics (as `analyze`).
    pub eigenworms: EigenwormRecord,
    /// Share of the posture variance in eigenworms 1-4.
    pub eigenworm_variance_4: f64,
    /// Largest Lyapunov exponent of the amplitude `a2`, per second (`None` when too few
    /// uniformly spaced frames).
    pub lyapunov_max: Option<f64>,
    /// The estimates for `a1..a4`.
    pub eigenworm_lyapunov: Vec<ModeLyapunov>,
    /// Why `frequency`, `period` and `wavelength_body_lengths` are `None`, when they are: the
    /// worm does not move (posture changing by less than [`STILL_RADIANS`]), or the recording
    /// holds less than one bending cycle.
    pub note: Option<String>,
}

/// Reads `path` and analyses worm `worm` (the first when `None`).
pub fn analyze_recording_path(
    path: &Path,
    worm: Option<&str>,
) -> Result<RecordingReport, RecordingError> {
    let w = read_path(path)?;
    analyze_recording(&w, &path.display().to_string(), worm)
}

/// Analyses worm `worm` (the first when `None`) of a WCON file read as `origin` (module docs).
pub fn analyze_recording(
    w: &WconFile,
    origin: &str,
    worm: Option<&str>,
) -> Result<RecordingReport, RecordingError> {
    let bad = |m: String| RecordingError::Invalid(format!("{origin}: {m}"));
    let rec = match worm {
        None => w
            .worms
            .first()
            .ok_or_else(|| bad("no data records".into()))?,
        Some(id) => w.worms.iter().find(|r| r.id == id).ok_or_else(|| {
            let ids: Vec<&str> = w.worms.iter().map(|r| r.id.as_str()).collect();
            bad(format!(
                "--worm {id:?}: no such worm{} (ids: {})",
                undulate_core::suggest::did_you_mean(id, ids.iter().copied()),
                ids.join(", ")
            ))
        })?,
    };
    let basis = Basis::n2();
    let Frames {
        angles,
        t,
        lengths,
        centres,
        heading,
        skipped,
        any_points,
    } = Frames::of(rec);
    if !any_points {
        return Err(bad(format!(
            "worm {:?}: no skeleton points in any of its {} frames",
            rec.id,
            rec.t.len()
        )));
    }
    if angles.len() < MIN_FRAMES {
        return Err(bad(format!(
            "worm {:?}: {} frames with every skeleton point present, at least {MIN_FRAMES} needed \
             ({} skipped for missing points)",
            rec.id,
            angles.len(),
            skipped
        )));
    }
    let speed_mm_per_s = {
        let (a, b) = (centres[0], centres[centres.len() - 1]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let sign = if d[0] * heading[0] + d[1] * heading[1] < 0.0 {
            -1.0
        } else {
            1.0
        };
        sign * d[0].hypot(d[1]) / (t[t.len() - 1] - t[0])
    };
    let summary = EigenwormSummary::from_angles(&basis, &angles, &t);
    let motion = posture_motion(&angles);
    let duration = t[t.len() - 1] - t[0];
    // A frequency needs a body that bends, and at least one whole cycle inside the recording.
    let frequency = if motion < STILL_RADIANS {
        None
    } else {
        crossing_frequency(&angles, &t)
            .or_else(|| summary.phase_frequency.map(f64::abs).filter(|f| *f > 0.0))
            .filter(|f| f * duration >= 1.0)
    };
    let note = if motion < STILL_RADIANS {
        Some(format!(
            "no undulation: the worm does not move (its tangent angles vary by at most {motion:.1e} rad over the recording)"
        ))
    } else if frequency.is_none() {
        Some(format!(
            "no undulation measured: not one whole bending cycle in the {duration} s recorded"
        ))
    } else {
        None
    };
    // Demodulate each tangent angle at the frequency.
    let (wavelength, direction, profile) = match frequency {
        Some(f) => body_wave(&angles, &t, f),
        None => (None, "none", Vec::new()),
    };
    // Lyapunov exponents of a1..a4 over the longest uniformly spaced stretch.
    let modes = mode_lyapunov(&summary.amplitudes, &t);
    Ok(RecordingReport {
        program: "undulate",
        version: undulate_core::VERSION,
        recording: origin.to_string(),
        worm: rec.id.clone(),
        frames_total: rec.t.len(),
        frames: angles.len(),
        frames_skipped: skipped,
        window: [t[0], *t.last().unwrap()],
        period: frequency.map(|f| 1.0 / f),
        frequency,
        wavelength_body_lengths: wavelength,
        wave_direction: direction,
        curvature_amplitude_profile: profile,
        body_length_mm: lengths.iter().sum::<f64>() / lengths.len() as f64,
        speed_mm_per_s,
        eigenworm_variance_4: summary.eigenworm_variance_4,
        eigenworms: EigenwormRecord {
            frames: summary.frames,
            cumulative_variance: summary.cumulative_variance.clone(),
            amplitude_std: summary.amplitude_std.clone(),
            phase_frequency: summary.phase_frequency,
        },
        lyapunov_max: modes.iter().find(|m| m.mode == 2).map(|m| m.lyapunov_max),
        eigenworm_lyapunov: modes,
        note,
    })
}

/// The frames of a worm whose skeleton is complete: their tangent angles, times, body lengths
/// and centroids, the summed unit direction from the centroid to the head, the frames skipped, and
/// whether any frame had a point at all.
struct Frames {
    angles: Vec<[f64; ANGLES]>,
    t: Vec<f64>,
    lengths: Vec<f64>,
    centres: Vec<[f64; 2]>,
    heading: [f64; 2],
    skipped: usize,
    any_points: bool,
}

impl Frames {
    fn of(rec: &Worm) -> Frames {
        let mut angles: Vec<[f64; ANGLES]> = Vec::new();
        let mut t: Vec<f64> = Vec::new();
        let mut lengths = Vec::new();
        // Each used frame's centroid and the direction from it to the head.
        let mut centres: Vec<[f64; 2]> = Vec::new();
        let mut heading = [0.0, 0.0];
        let mut skipped = 0;
        let mut any_points = false;
        for (f, (xs, ys)) in rec.x.iter().zip(&rec.y).enumerate() {
            if !xs.is_empty() {
                any_points = true;
            }
            let pts: Option<Vec<[f64; 2]>> = xs
                .iter()
                .zip(ys)
                .map(|(a, b)| Some([(*a)?, (*b)?]))
                .collect();
            let Some(pts) = pts.filter(|p| p.len() >= 3) else {
                skipped += 1;
                continue;
            };
            let ventral_ccw = rec.ventral.get(f).and_then(|v| v.as_deref()) != Some("CW");
            match posture_angles(&pts, ventral_ccw) {
                Ok(a) => {
                    angles.push(a);
                    t.push(rec.t[f]);
                    let c = undulate_body::locomotion::centroid(&pts);
                    let (dx, dy) = (pts[0][0] - c[0], pts[0][1] - c[1]);
                    let l = dx.hypot(dy);
                    if l > 0.0 {
                        heading[0] += dx / l;
                        heading[1] += dy / l;
                    }
                    centres.push(c);
                    lengths.push(
                        pts.windows(2)
                            .map(|p| {
                                ((p[1][0] - p[0][0]).powi(2) + (p[1][1] - p[0][1]).powi(2)).sqrt()
                            })
                            .sum::<f64>(),
                    );
                }
                Err(_) => skipped += 1,
            }
        }
        Frames {
            angles,
            t,
            lengths,
            centres,
            heading,
            skipped,
            any_points,
        }
    }
}

/// The body wave at frequency `f`: each tangent angle demodulated at `f`, then the wavelength
/// (body lengths) and direction from the curvature's phase along the body, and the curvature
/// amplitude profile at [`PROFILE_POINTS`] positions.
fn body_wave(angles: &[[f64; ANGLES]], t: &[f64], f: f64) -> (Option<f64>, &'static str, Vec<f64>) {
    let c: Vec<(f64, f64)> = (0..ANGLES)
        .map(|j| {
            angles.iter().zip(t).fold((0.0, 0.0), |(re, im), (a, &tt)| {
                let (s, co) = (std::f64::consts::TAU * f * tt).sin_cos();
                (re + a[j] * co, im - a[j] * s)
            })
        })
        .collect();
    // The wave's phase along the body is the curvature's (neighbouring tangent angles'
    // difference, at arc length (j + 1) / ANGLES), where it bends (at least a tenth of
    // its largest amplitude), as `analyze` measures a run's body wave
    // (`gait::BodyWave`).
    let curvature: Vec<(f64, f64, f64)> = c
        .windows(2)
        .enumerate()
        .map(|(j, w)| {
            let (dr, di) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            ((j as f64 + 1.0) / ANGLES as f64, di.atan2(dr), dr.hypot(di))
        })
        .collect();
    let top = curvature.iter().map(|x| x.2).fold(0.0, f64::max);
    let mut s: Vec<f64> = Vec::new();
    let mut phase: Vec<f64> = Vec::new();
    for &(x, ph, a) in &curvature {
        if a < 0.1 * top {
            continue;
        }
        let ph = match phase.last() {
            Some(&l) => {
                let tau = std::f64::consts::TAU;
                l + (ph - l - tau * ((ph - l) / tau).round())
            }
            None => ph,
        };
        s.push(x);
        phase.push(ph);
    }
    let k = s.len().max(1) as f64;
    let ms = s.iter().sum::<f64>() / k;
    let mp = phase.iter().sum::<f64>() / k;
    let sxy: f64 = s.iter().zip(&phase).map(|(a, b)| (a - ms) * (b - mp)).sum();
    let sxx: f64 = s.iter().map(|a| (a - ms).powi(2)).sum();
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let wl = (slope.abs() > 1e-9).then(|| std::f64::consts::TAU / slope.abs());
    let dir = if slope < 0.0 {
        "head_to_tail"
    } else {
        "tail_to_head"
    };
    // Curvature: difference of neighbouring complex amplitudes per arc length.
    let n = angles.len() as f64;
    let ds = 1.0 / ANGLES as f64;
    let curv: Vec<f64> = c
        .windows(2)
        .map(|w| {
            let (dr, di) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            2.0 * (dr * dr + di * di).sqrt() / n / ds
        })
        .collect();
    let profile = (0..PROFILE_POINTS)
        .map(|p| {
            let a = p * curv.len() / PROFILE_POINTS;
            let b = ((p + 1) * curv.len() / PROFILE_POINTS).max(a + 1);
            curv[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect();
    (wl, dir, profile)
}

/// Lyapunov estimates of the amplitudes `a1..a4` over the longest uniformly spaced stretch of
/// the frames (none when it holds fewer than 100 frames).
fn mode_lyapunov(amplitudes: &[Vec<f64>], t: &[f64]) -> Vec<ModeLyapunov> {
    let (a, b) = longest_uniform_run(t);
    let mut modes = Vec::new();
    if b - a >= 100 {
        let dt = (t[b - 1] - t[a]) / (b - 1 - a) as f64;
        for k in 0..4 {
            let x: Vec<f64> = amplitudes[a..b].iter().map(|v| v[k]).collect();
            if let Ok(r) = estimate_series(&x, dt, &SeriesOptions::default()) {
                modes.push(ModeLyapunov {
                    mode: k + 1,
                    lyapunov_max: r.lyapunov_max,
                    std_error: r.std_error,
                    kantz: r.kantz.lyapunov_max,
                    verdict: r.verdict,
                    emb_dim: r.emb_dim,
                    lag: r.lag,
                    min_tsep: r.min_tsep,
                    trajectory_len: r.trajectory_len,
                });
            }
        }
    }
    modes
}

/// The largest standard deviation over time of any tangent angle (radians): how much the
/// posture changes.
fn posture_motion(angles: &[[f64; ANGLES]]) -> f64 {
    let n = angles.len() as f64;
    (0..ANGLES)
        .map(|j| {
            let mean = angles.iter().map(|a| a[j]).sum::<f64>() / n;
            (angles.iter().map(|a| (a[j] - mean).powi(2)).sum::<f64>() / n).sqrt()
        })
        .fold(0.0, f64::max)
}

/// Cycles per second of the mid-body tangent angle: upward crossings of its mean (hysteresis a
/// quarter of its standard deviation) by [`crate::wave::crossings`], `(count - 1) / (last -
/// first)`; `None` with fewer than three crossings.
fn crossing_frequency(angles: &[[f64; ANGLES]], t: &[f64]) -> Option<f64> {
    let x: Vec<f64> = angles.iter().map(|a| a[ANGLES / 2]).collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    if !(sd > 0.0) {
        return None;
    }
    let c = crate::wave::crossings(t, &x, None, mean, 0.25 * sd, t[0]);
    (c.len() >= 3).then(|| (c.len() - 1) as f64 / (c[c.len() - 1] - c[0]))
}

/// The longest run `[a, b)` of times spaced uniformly (relative tolerance 1e-6).
fn longest_uniform_run(t: &[f64]) -> (usize, usize) {
    let mut best = (0, t.len().min(1));
    let mut a = 0;
    for i in 1..t.len() {
        let d = t[i] - t[i - 1];
        let d0 = if i - a >= 2 { t[a + 1] - t[a] } else { d };
        if !(d > 0.0 && (d - d0).abs() <= 1e-6 * d0.abs()) {
            a = i - 1;
        }
        if i + 1 - a > best.1 - best.0 {
            best = (a, i + 1);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_runs() {
        assert_eq!(
            longest_uniform_run(&[0.0, 1.0, 2.0, 4.0, 5.0, 6.0, 7.0]),
            (3, 7)
        );
        assert_eq!(longest_uniform_run(&[0.0, 1.0, 2.0]), (0, 3));
    }

    /// A WCON file of one worm whose 49-point skeleton at frame `k` (time `k dt`) is a sine of
    /// amplitude `amp` travelling head to tail at `freq` Hz.
    fn worm_file(name: &str, frames: usize, dt: f64, amp: f64, freq: f64) -> std::path::PathBuf {
        let (mut xs, mut ys, mut ts) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..frames {
            let t = k as f64 * dt;
            let (x, y): (Vec<f64>, Vec<f64>) = (0..49)
                .map(|i| {
                    let s = i as f64 / 48.0;
                    let phase = std::f64::consts::TAU * (s / 0.65 - freq * t);
                    (s, amp * phase.sin())
                })
                .unzip();
            ts.push(t);
            xs.push(x);
            ys.push(y);
        }
        let text = serde_json::json!({
            "units": {"t": "s", "x": "mm", "y": "mm"},
            "data": [{"id": "1", "t": ts, "x": xs, "y": ys}],
        })
        .to_string();
        let p = std::env::temp_dir().join(format!("undulate-{}-{name}.wcon", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn a_worm_that_never_moves_has_no_undulation() {
        let still = worm_file("still", 200, 0.04, 0.05, 0.0);
        let r = analyze_recording_path(&still, None).unwrap();
        assert_eq!(r.frequency, None);
        assert_eq!(r.period, None);
        assert_eq!(r.wavelength_body_lengths, None);
        assert_eq!(r.wave_direction, "none");
        assert!(
            r.note.as_deref().unwrap().contains("does not move"),
            "{:?}",
            r.note
        );
        // Moving, but less than one cycle in the recording: no frequency either.
        let slow = worm_file("slow", 200, 0.04, 0.05, 0.05);
        let r = analyze_recording_path(&slow, None).unwrap();
        assert_eq!(r.frequency, None, "{:?}", r.frequency);
        assert!(
            r.note.as_deref().unwrap().contains("not one whole"),
            "{:?}",
            r.note
        );
        // A crawling worm: its frequency, and no note.
        let crawl = worm_file("crawl", 200, 0.04, 0.05, 0.5);
        let r = analyze_recording_path(&crawl, None).unwrap();
        let f = r.frequency.unwrap();
        assert!((f - 0.5).abs() < 0.02, "{f}");
        assert_eq!(r.note, None);
        for p in [still, slow, crawl] {
            let _ = std::fs::remove_file(p);
        }
    }
}

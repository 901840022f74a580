//! Locomotion from posture (open loop): resistive force theory.
//!
//! The posture stage draws the body in its own frame (head at the origin, [`crate::posture`]).
//! A real worm's shape changes push on the medium, and the medium pushes back: this module finds
//! the rigid-body motion (translation and rotation) that makes the medium's forces and torque on
//! the body sum to zero at every instant, and integrates it into a track.
//!
//! # The model
//!
//! At low Reynolds number (a worm in buffer or on agar) inertia is negligible, so the drag on the
//! body balances at each instant. In resistive force theory (Gray & Hancock 1955) each piece of
//! the body of length `ds`, moving at velocity `v` with unit tangent `t` and normal `n`, feels
//!
//! ```text
//! df = -(c_T (v.t) t + c_N (v.n) n) ds
//! ```
//!
//! with tangential and normal drag coefficients per unit length `c_T`, `c_N`. A midline point in
//! the body's frame at `q(s, t)` is at `r = X + R(phi) q` in the lab, so its velocity in the body's
//! frame is `v = u + omega z x q + dq/dt`, with `(u, omega)` the rigid velocity (translation in the
//! body's frame and rotation rate) and `dq/dt` the posture's rate of change. Force balance
//! `sum df = 0` and torque balance `sum q x df = 0` about the body frame's origin are three linear
//! equations in `(u_x, u_y, omega)`:
//!
//! ```text
//! [ sum D ds          sum D q_perp ds        ] [u    ]     [ sum D w ds        ]
//! [ sum q_perp^T D ds sum q_perp^T D q_perp ds] [omega] = - [ sum q_perp^T D w ds ]
//! ```
//!
//! with `D = c_T t t^T + c_N n n^T`, `q_perp = z x q = (-q_y, q_x)` and `w = dq/dt`. The matrix is
//! symmetric and positive definite whenever `c_T, c_N > 0` and the body is not a single point, so
//! the 3x3 system is solved in closed form (Cramer's rule on a fixed 3x3 needs no linear-algebra
//! dependency and is exact to rounding for a matrix this well conditioned). The body's midline is
//! discretised into the straight pieces between successive points, each evaluated at its middle.
//!
//! The rate of change `dq/dt` is taken by finite differences of the posture sequence (central
//! between neighbours, one-sided at both ends), so the solver needs only postures and times. The
//! rigid velocity of each frame is then integrated frame to frame as a constant body-frame twist
//! over each interval (the average of the two ends' twists, composed exactly on SE(2)).
//!
//! Only the ratio `c_N / c_T` changes the track (scaling both scales forces, not motion); the
//! magnitudes matter for the forces themselves and for a mechanical body.
//!
//! # Coefficients
//!
//! Boyle, Berri & Cohen (2012, Front. Comput. Neurosci. 6:10) give whole-body coefficients (kg/s
//! for the whole body; divide by the length for per unit length): agar `C_T = 3.2e-3`,
//! `C_N = 128e-3` (ratio 40), water `C_T = 3.3e-6`, `C_N = 5.2e-6` (ratio about 1.6); their
//! `MEDIUM` parameter interpolates linearly between the two (0 water, 1 agar), and so does
//! [`Environment::from_medium`].
//!
//! ```
//! use undulate_body::locomotion::{Environment, Locomotion};
//! // A sinusoidal wave travelling head (x = 0) to tail (x = 1) along a straight body.
//! let (b, k, w) = (0.02, 4.0 * std::f64::consts::TAU, std::f64::consts::TAU);
//! let times: Vec<f64> = (0..=200).map(|i| i as f64 / 200.0).collect();
//! let postures: Vec<Vec<[f64; 2]>> = times
//!     .iter()
//!     .map(|&t| (0..=200).map(|i| { let x = i as f64 / 200.0; [x, b * (k * x - w * t).sin()] }).collect())
//!     .collect();
//! let track = Locomotion::solve(&postures, &times, &Environment::from_medium(1.0)).unwrap();
//! // The worm moves opposite to the wave: head first, towards -x.
//! let d = track.displacement();
//! assert!(d[0] < 0.0 && d[1].abs() < 0.1 * d[0].abs());
//! ```

use crate::BodyError;
use undulate_core::model::EnvironmentConfig;

/// Agar's whole-body tangential drag coefficient (kg/s), Boyle et al. 2012.
pub const AGAR_C_TANGENTIAL: f64 = 3.2e-3;
/// Agar's whole-body normal drag coefficient (kg/s), Boyle et al. 2012.
pub const AGAR_C_NORMAL: f64 = 128e-3;
/// Water's whole-body tangential drag coefficient (kg/s), Boyle et al. 2012.
pub const WATER_C_TANGENTIAL: f64 = 3.3e-6;
/// Water's whole-body normal drag coefficient (kg/s), Boyle et al. 2012.
pub const WATER_C_NORMAL: f64 = 5.2e-6;

/// The medium: drag coefficients for the whole body (kg/s) and the body's physical size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Tangential drag coefficient of the whole body, `c_T L` (kg/s).
    pub c_tangential: f64,
    /// Normal drag coefficient of the whole body, `c_N L` (kg/s).
    pub c_normal: f64,
}

impl Environment {
    /// Coefficients between water (`medium = 0`) and agar (`medium = 1`), linear in `medium` as
    /// Boyle et al.'s `MEDIUM`.
    pub fn from_medium(medium: f64) -> Environment {
        Environment {
            c_tangential: WATER_C_TANGENTIAL + medium * (AGAR_C_TANGENTIAL - WATER_C_TANGENTIAL),
            c_normal: WATER_C_NORMAL + medium * (AGAR_C_NORMAL - WATER_C_NORMAL),
        }
    }

    /// The coefficients of a model's `[environment]`: explicit `c_tangential` and `c_normal`
    /// when both are set (> 0), otherwise those of `medium`.
    pub fn from_config(cfg: &EnvironmentConfig) -> Result<Environment, BodyError> {
        if !(cfg.medium.is_finite() && (0.0..=1.0).contains(&cfg.medium)) {
            return Err(BodyError::Config {
                key: "environment.medium",
                value: cfg.medium.to_string(),
                reason: "must be between 0 (water) and 1 (agar)".into(),
            });
        }
        let env = if cfg.c_tangential == 0.0 && cfg.c_normal == 0.0 {
            Environment::from_medium(cfg.medium)
        } else {
            Environment {
                c_tangential: cfg.c_tangential,
                c_normal: cfg.c_normal,
            }
        };
        env.check()?;
        Ok(env)
    }

    /// `c_N / c_T`: the anisotropy that drives locomotion (1: none).
    pub fn ratio(&self) -> f64 {
        self.c_normal / self.c_tangential
    }

    fn check(&self) -> Result<(), BodyError> {
        for (key, v) in [
            ("environment.c_tangential", self.c_tangential),
            ("environment.c_normal", self.c_normal),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(BodyError::Config {
                    key,
                    value: v.to_string(),
                    reason: "must be positive and finite (set both, or neither to use environment.medium)".into(),
                });
            }
        }
        Ok(())
    }
}

/// The rigid velocity of one frame, in the body's own frame (the posture's coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Translation velocity of the body frame's origin, along the body frame's x.
    pub vx: f64,
    /// Translation velocity of the body frame's origin, along the body frame's y.
    pub vy: f64,
    /// Rotation rate of the body frame (counter-clockwise positive).
    pub omega: f64,
}

/// The worm's motion in the lab: per frame, where its body frame is and how it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Frame times (model time units).
    pub times: Vec<f64>,
    /// Position of the body frame's origin (the posture's head point) in the lab, per frame.
    pub origins: Vec<[f64; 2]>,
    /// Rotation of the body frame in the lab (radians, counter-clockwise), per frame.
    pub headings: Vec<f64>,
    /// Centre of the body (arc-length weighted midline centroid) in the lab, per frame.
    pub centres: Vec<[f64; 2]>,
    /// Unit vector from the centre towards the head in the lab, per frame.
    pub head_directions: Vec<[f64; 2]>,
    /// The rigid velocity solved for each frame (body frame).
    pub twists: Vec<Twist>,
    /// Midline length of each frame (posture units).
    pub lengths: Vec<f64>,
}

/// The resistive-force-theory solver.
pub struct Locomotion;

impl Locomotion {
    /// Solves the force and torque balance for every frame of `postures` (midline points in the
    /// body's frame, head first, the same count each frame; at `times`, increasing) and integrates
    /// the rigid motion from the identity at the first frame.
    pub fn solve(
        postures: &[Vec<[f64; 2]>],
        times: &[f64],
        env: &Environment,
    ) -> Result<Track, BodyError> {
        env.check()?;
        let n = postures.len();
        if n != times.len() {
            return Err(BodyError::Shape(format!(
                "{} postures for {} times",
                n,
                times.len()
            )));
        }
        if n < 2 {
            return Err(BodyError::Shape(format!(
                "locomotion needs at least 2 postures, got {n}"
            )));
        }
        let points = postures[0].len();
        if points < 2 {
            return Err(BodyError::Shape("a midline needs at least 2 points".into()));
        }
        for (f, p) in postures.iter().enumerate() {
            if p.len() != points {
                return Err(BodyError::Shape(format!(
                    "posture {f} has {} points, posture 0 has {points}",
                    p.len()
                )));
            }
            if p.iter().any(|q| !(q[0].is_finite() && q[1].is_finite())) {
                return Err(BodyError::Shape(format!(
                    "posture {f} has a non-finite point"
                )));
            }
        }
        for (f, w) in times.windows(2).enumerate() {
            if !(w[1] > w[0]) {
                return Err(BodyError::Shape(format!(
                    "times must increase: t[{}] = {} after t[{f}] = {}",
                    f + 1,
                    w[1],
                    w[0]
                )));
            }
        }
        // Per unit length; the body frame's length unit is the posture's.
        let lengths: Vec<f64> = postures.iter().map(|p| midline_length(p)).collect();
        let mut twists = Vec::with_capacity(n);
        for f in 0..n {
            let (a, b) = match f {
                0 => (0, 1),
                f if f == n - 1 => (n - 2, n - 1),
                f => (f - 1, f + 1),
            };
            let dt = times[b] - times[a];
            let rate: Vec<[f64; 2]> = (0..points)
                .map(|i| {
                    [
                        (postures[b][i][0] - postures[a][i][0]) / dt,
                        (postures[b][i][1] - postures[a][i][1]) / dt,
                    ]
                })
                .collect();
            let len = lengths[f];
            let ct = env.c_tangential / len;
            let cn = env.c_normal / len;
            twists.push(balance(&postures[f], &rate, ct, cn).ok_or_else(|| {
                BodyError::Shape(format!(
                    "posture {f}: the drag balance is singular (a body of zero length?)"
                ))
            })?);
        }
        // Integrate the pose: constant body-frame twist over each interval.
        let mut origins = Vec::with_capacity(n);
        let mut headings = Vec::with_capacity(n);
        let (mut x, mut phi): ([f64; 2], f64) = ([0.0, 0.0], 0.0);
        origins.push(x);
        headings.push(phi);
        for f in 1..n {
            let dt = times[f] - times[f - 1];
            let (t0, t1) = (twists[f - 1], twists[f]);
            let (vx, vy, om) = (
                0.5 * (t0.vx + t1.vx),
                0.5 * (t0.vy + t1.vy),
                0.5 * (t0.omega + t1.omega),
            );
            let d = se2_exp(vx * dt, vy * dt, om * dt);
            let (c, s) = (phi.cos(), phi.sin());
            x = [x[0] + c * d[0] - s * d[1], x[1] + s * d[0] + c * d[1]];
            phi += om * dt;
            origins.push(x);
            headings.push(phi);
        }
        let mut centres = Vec::with_capacity(n);
        let mut head_directions = Vec::with_capacity(n);
        for f in 0..n {
            let c = centroid(&postures[f]);
            let h = postures[f][0];
            let (dx, dy) = (h[0] - c[0], h[1] - c[1]);
            let l = dx.hypot(dy);
            let dir = if l > 0.0 {
                [dx / l, dy / l]
            } else {
                [0.0, 0.0]
            };
            let lab = to_lab(origins[f], headings[f], c);
            let (co, si) = (headings[f].cos(), headings[f].sin());
            centres.push(lab);
            head_directions.push([co * dir[0] - si * dir[1], si * dir[0] + co * dir[1]]);
        }
        Ok(Track {
            times: times.to_vec(),
            origins,
            headings,
            centres,
            head_directions,
            twists,
            lengths,
        })
    }
}

/// The track of a run of `model` over the samples `frames`: the 49-point skeletons of those
/// samples (body frame, [`crate::skeletons_of_run`]) and the motion that balances their drag in
/// `model.environment`. Place a skeleton in the lab with [`Track::place`].
pub fn of_run(
    model: &undulate_core::Model,
    network: &undulate_core::Network,
    traj: &undulate_core::Trajectory,
    frames: &[usize],
) -> Result<(Track, Vec<crate::posture::Skeleton>), BodyError> {
    let env = Environment::from_config(&model.environment)?;
    let (_, _, sk) = crate::skeletons_of_run(model, network, traj, frames)?;
    let points: Vec<Vec<[f64; 2]>> = sk.iter().map(|s| s.points.clone()).collect();
    let times: Vec<f64> = frames.iter().map(|&i| traj.t[i]).collect();
    Ok((Locomotion::solve(&points, &times, &env)?, sk))
}

/// The lab position of a body-frame point `q` for a body frame at `origin`, turned by `heading`.
pub fn to_lab(origin: [f64; 2], heading: f64, q: [f64; 2]) -> [f64; 2] {
    let (c, s) = (heading.cos(), heading.sin());
    [
        origin[0] + c * q[0] - s * q[1],
        origin[1] + s * q[0] + c * q[1],
    ]
}

/// Summary of a track over its whole span, in physical units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LocomotionSummary {
    /// Mean speed of the body's centre along the direction the head points (mm/s): the net
    /// displacement over the span, divided by the time, signed positive when the worm moves head
    /// first.
    pub speed_mm_per_s: f64,
    /// The same in body lengths per second.
    pub speed_body_lengths_per_s: f64,
    /// Body lengths per undulation cycle (`None` without a period).
    pub speed_body_lengths_per_cycle: Option<f64>,
    /// `1 - U / c`: how much the body slips back relative to the wave's speed `c` along the body
    /// (wavelength times frequency); 0 moves like a wheel in a groove, 1 goes nowhere (`None`
    /// without a wavelength and period).
    pub slip: Option<f64>,
    /// Length of the path of the body's centre (mm).
    pub path_mm: f64,
    /// Net displacement of the body's centre (mm).
    pub displacement_mm: f64,
    /// Seconds the summary spans.
    pub duration_s: f64,
}

impl Track {
    /// Net displacement of the body's centre from the first frame to the last (posture units).
    pub fn displacement(&self) -> [f64; 2] {
        let (a, b) = (self.centres[0], self.centres[self.centres.len() - 1]);
        [b[0] - a[0], b[1] - a[1]]
    }

    /// Mean forward velocity of the centre (posture units per time unit): the net displacement
    /// divided by the span, signed by the mean head direction (positive head first).
    pub fn forward_speed(&self) -> f64 {
        let d = self.displacement();
        let span = self.times[self.times.len() - 1] - self.times[0];
        let mut h = [0.0, 0.0];
        for u in &self.head_directions {
            h[0] += u[0];
            h[1] += u[1];
        }
        let sign = if d[0] * h[0] + d[1] * h[1] < 0.0 {
            -1.0
        } else {
            1.0
        };
        sign * d[0].hypot(d[1]) / span
    }

    /// The summary in physical units: `length_mm` millimetres per body length (the body length
    /// being `body_length` posture units), `seconds_per_unit` seconds per model time unit,
    /// `period` (model time units) and `wavelength` (body lengths) of the body wave where known.
    pub fn summary(
        &self,
        body_length: f64,
        length_mm: f64,
        seconds_per_unit: f64,
        period: Option<f64>,
        wavelength: Option<f64>,
    ) -> LocomotionSummary {
        let mm = length_mm / body_length;
        let u = self.forward_speed(); // posture units per time unit
        let speed_mm_per_s = u * mm / seconds_per_unit;
        let speed_bl = speed_mm_per_s / length_mm;
        let period = period.filter(|p| p.is_finite() && *p > 0.0);
        let per_cycle = period.map(|p| speed_bl * p * seconds_per_unit);
        let slip = match (period, wavelength.filter(|w| w.is_finite() && *w > 0.0)) {
            (Some(p), Some(w)) => Some(1.0 - u / (w * body_length / p)),
            _ => None,
        };
        let path: f64 = self
            .centres
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        let d = self.displacement();
        LocomotionSummary {
            speed_mm_per_s,
            speed_body_lengths_per_s: speed_bl,
            speed_body_lengths_per_cycle: per_cycle,
            slip,
            path_mm: path * mm,
            displacement_mm: d[0].hypot(d[1]) * mm,
            duration_s: (self.times[self.times.len() - 1] - self.times[0]) * seconds_per_unit,
        }
    }

    /// The midline `points` (body frame) of frame `f`, placed in the lab.
    pub fn place(&self, f: usize, points: &[[f64; 2]]) -> Vec<[f64; 2]> {
        points
            .iter()
            .map(|&q| to_lab(self.origins[f], self.headings[f], q))
            .collect()
    }
}

/// Arc length of a polyline.
fn midline_length(p: &[[f64; 2]]) -> f64 {
    p.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// Arc-length weighted centroid of a polyline (its pieces' midpoints weighted by length).
pub fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let (mut sx, mut sy, mut sl) = (0.0, 0.0, 0.0);
    for w in p.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        sx += l * 0.5 * (w[0][0] + w[1][0]);
        sy += l * 0.5 * (w[0][1] + w[1][1]);
        sl += l;
    }
    if sl > 0.0 { [sx / sl, sy / sl] } else { p[0] }
}

/// The body-frame rigid velocity that balances the drag of a midline `q` deforming at `rate`,
/// with per-unit-length coefficients `ct`, `cn`. `None` when the balance is singular.
fn balance(q: &[[f64; 2]], rate: &[[f64; 2]], ct: f64, cn: f64) -> Option<Twist> {
    // A = sum ds [D, D p; p^T D, p^T D p], rhs = -sum ds [D w; p^T D w], p = z x m.
    let mut a = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for i in 0..q.len() - 1 {
        let (dx, dy) = (q[i + 1][0] - q[i][0], q[i + 1][1] - q[i][1]);
        let ds = dx.hypot(dy);
        if ds == 0.0 {
            continue;
        }
        let (tx, ty) = (dx / ds, dy / ds);
        // D = ct t t^T + cn n n^T = cn I + (ct - cn) t t^T.
        let d = [
            [cn + (ct - cn) * tx * tx, (ct - cn) * tx * ty],
            [(ct - cn) * tx * ty, cn + (ct - cn) * ty * ty],
        ];
        let m = [0.5 * (q[i][0] + q[i + 1][0]), 0.5 * (q[i][1] + q[i + 1][1])];
        let p = [-m[1], m[0]];
        let w = [
            0.5 * (rate[i][0] + rate[i + 1][0]),
            0.5 * (rate[i][1] + rate[i + 1][1]),
        ];
        let dp = [
            d[0][0] * p[0] + d[0][1] * p[1],
            d[1][0] * p[0] + d[1][1] * p[1],
        ];
        let dw = [
            d[0][0] * w[0] + d[0][1] * w[1],
            d[1][0] * w[0] + d[1][1] * w[1],
        ];
        a[0][0] += ds * d[0][0];
        a[0][1] += ds * d[0][1];
        a[1][0] += ds * d[1][0];
        a[1][1] += ds * d[1][1];
        a[0][2] += ds * dp[0];
        a[1][2] += ds * dp[1];
        a[2][0] += ds * dp[0];
        a[2][1] += ds * dp[1];
        a[2][2] += ds * (p[0] * dp[0] + p[1] * dp[1]);
        r[0] -= ds * dw[0];
        r[1] -= ds * dw[1];
        r[2] -= ds * (p[0] * dw[0] + p[1] * dw[1]);
    }
    let x = solve3(&a, &r)?;
    Some(Twist {
        vx: x[0],
        vy: x[1],
        omega: x[2],
    })
}

/// Solves the 3x3 system `a x = r` by Cramer's rule; `None` when `a` is (numerically) singular.
fn solve3(a: &[[f64; 3]; 3], r: &[f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let scale = a[0][0].abs().max(a[1][1].abs()).max(a[2][2].abs());
    if !(d.is_finite() && d.abs() > 1e-14 * scale * scale * scale) {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = *a;
        for row in 0..3 {
            m[row][c] = r[row];
        }
        *xc = det(&m) / d;
    }
    Some(x)
}

/// The displacement, in the starting body frame, of moving with the constant body-frame twist
/// whose integral over the interval is `(ax, ay, th)`: the exponential map of SE(2).
fn se2_exp(ax: f64, ay: f64, th: f64) -> [f64; 2] {
    let (a, b) = if th.abs() < 1e-8 {
        (1.0 - th * th / 6.0, th / 2.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / th)
    };
    [a * ax - b * ay, b * ax + a * ay]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// Midlines of `y = b sin(k x - w t) (+ standing part)` sampled at fixed x on [0, 1].
    fn wave(
        b: f64,
        k: f64,
        w: f64,
        cycles: f64,
        frames: usize,
        points: usize,
    ) -> (Vec<Vec<[f64; 2]>>, Vec<f64>) {
        let period = TAU / w.abs();
        let times: Vec<f64> = (0..=frames)
            .map(|i| i as f64 * cycles * period / frames as f64)
            .collect();
        let post = times
            .iter()
            .map(|&t| {
                (0..points)
                    .map(|i| {
                        let x = i as f64 / (points - 1) as f64;
                        [x, b * (k * x - w * t).sin()]
                    })
                    .collect()
            })
            .collect();
        (post, times)
    }

    #[test]
    fn gray_hancock_small_amplitude_speed() {
        // Ten wavelengths on the body keeps the end effects small.
        let k = 10.0 * TAU;
        let w = TAU;
        let c = w / k;
        for (ratio, bk) in [(2.0, 0.05), (40.0, 0.02), (1.6, 0.05)] {
            let env = Environment {
                c_tangential: 1.0,
                c_normal: ratio,
            };
            let (p, t) = wave(bk / k, k, w, 2.0, 800, 1001);
            let tr = Locomotion::solve(&p, &t, &env).unwrap();
            let u = -tr.displacement()[0] / (t[t.len() - 1] - t[0]);
            let expect = 0.5 * bk * bk * (ratio - 1.0) * c;
            println!("ratio {ratio}, bk {bk}: U / U_GH = {}", u / expect);
            assert!(
                (u / expect - 1.0).abs() < 0.03,
                "ratio {ratio}, bk {bk}: U/c = {} vs {}",
                u / c,
                expect / c
            );
        }
    }

    #[test]
    fn moves_opposite_to_the_wave() {
        let env = Environment::from_medium(1.0);
        let (p, t) = wave(0.03, 3.0 * TAU, TAU, 1.0, 200, 101);
        let fwd = Locomotion::solve(&p, &t, &env).unwrap();
        let (p, t) = wave(0.03, 3.0 * TAU, -TAU, 1.0, 200, 101);
        let back = Locomotion::solve(&p, &t, &env).unwrap();
        // Wave head to tail (+x): the worm goes head first (-x), and the other way round.
        assert!(fwd.displacement()[0] < 0.0);
        assert!(back.displacement()[0] > 0.0);
        assert!(fwd.forward_speed() > 0.0);
        assert!(back.forward_speed() < 0.0);
    }

    #[test]
    fn standing_wave_goes_nowhere() {
        let env = Environment::from_medium(1.0);
        let times: Vec<f64> = (0..=400).map(|i| i as f64 / 400.0).collect();
        let p: Vec<Vec<[f64; 2]>> = times
            .iter()
            .map(|&t| {
                (0..101)
                    .map(|i| {
                        let x = i as f64 / 100.0;
                        [x, 0.05 * (3.0 * TAU * x + 0.3).sin() * (TAU * t).cos()]
                    })
                    .collect()
            })
            .collect();
        let tr = Locomotion::solve(&p, &times, &env).unwrap();
        let d = tr.displacement();
        println!("standing wave: net {d:?}");
        assert!(d[0].hypot(d[1]) < 1e-6, "standing wave moved {d:?}");
        // ... though it does move within the cycle.
        let max = tr
            .centres
            .iter()
            .map(|c| (c[0] - tr.centres[0][0]).hypot(c[1] - tr.centres[0][1]))
            .fold(0.0, f64::max);
        assert!(max > 1e-4);
    }

    #[test]
    fn equal_coefficients_give_no_net_motion() {
        let env = Environment {
            c_tangential: 0.1,
            c_normal: 0.1,
        };
        let (p, t) = wave(0.05, 2.0 * TAU, TAU, 1.0, 400, 101);
        let tr = Locomotion::solve(&p, &t, &env).unwrap();
        let d = tr.displacement();
        println!("isotropic: net {d:?}");
        assert!(d[0].hypot(d[1]) < 1e-4, "isotropic drag moved {d:?}");
    }

    #[test]
    fn mirrored_posture_gives_the_mirrored_track() {
        let env = Environment::from_medium(0.5);
        // An asymmetric posture sequence: a wave with a steady bend, so the track curves.
        let times: Vec<f64> = (0..=300).map(|i| i as f64 / 100.0).collect();
        let shape = |t: f64, s: f64| -> Vec<[f64; 2]> {
            let mut th = 0.0;
            let mut p = vec![[0.0, 0.0]];
            for i in 0..60 {
                let x = i as f64 / 60.0;
                th += s * (0.4 + 1.2 * (2.0 * PI * (1.3 * x - t)).cos()) / 60.0;
                let q = p[i];
                p.push([q[0] + th.cos() / 60.0, q[1] + th.sin() / 60.0]);
            }
            p
        };
        let a: Vec<_> = times.iter().map(|&t| shape(t, 1.0)).collect();
        let b: Vec<_> = times.iter().map(|&t| shape(t, -1.0)).collect();
        let ta = Locomotion::solve(&a, &times, &env).unwrap();
        let tb = Locomotion::solve(&b, &times, &env).unwrap();
        assert!(
            ta.headings.last().unwrap().abs() > 1e-3,
            "the track should turn"
        );
        for f in 0..times.len() {
            assert!((ta.centres[f][0] - tb.centres[f][0]).abs() < 1e-12);
            assert!((ta.centres[f][1] + tb.centres[f][1]).abs() < 1e-12);
            assert!((ta.headings[f] + tb.headings[f]).abs() < 1e-12);
        }
    }

    #[test]
    fn rigid_body_translation_is_recovered() {
        // A straight body sliding along itself in its own frame: the solver must cancel it (the
        // medium holds it), so the lab track stands still.
        let times: Vec<f64> = (0..=10).map(|i| i as f64).collect();
        let p: Vec<Vec<[f64; 2]>> = times
            .iter()
            .map(|&t| {
                (0..11)
                    .map(|i| [i as f64 / 10.0 + 0.01 * t, 0.02 * t])
                    .collect()
            })
            .collect();
        let tr = Locomotion::solve(&p, &times, &Environment::from_medium(1.0)).unwrap();
        let d = tr.displacement();
        assert!(d[0].abs() < 1e-12 && d[1].abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn medium_interpolates_boyle() {
        let a = Environment::from_medium(1.0);
        assert_eq!((a.c_tangential, a.c_normal), (3.2e-3, 128e-3));
        assert!((a.ratio() - 40.0).abs() < 1e-12);
        let w = Environment::from_medium(0.0);
        assert!((w.ratio() - 5.2 / 3.3).abs() < 1e-12);
        let h = Environment::from_medium(0.5);
        assert!((h.c_normal - 0.5 * (128e-3 + 5.2e-6)).abs() < 1e-15);
        let mut cfg = EnvironmentConfig {
            medium: 1.5,
            ..Default::default()
        };
        assert!(
            Environment::from_config(&cfg)
                .unwrap_err()
                .to_string()
                .starts_with("environment.medium = 1.5")
        );
        cfg.medium = 1.0;
        cfg.c_normal = 1.0;
        assert!(
            Environment::from_config(&cfg)
                .unwrap_err()
                .to_string()
                .contains("environment.c_tangential = 0")
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let env = Environment::from_medium(1.0);
        let p = vec![vec![[0.0, 0.0], [1.0, 0.0]]; 2];
        assert!(Locomotion::solve(&p, &[0.0], &env).is_err());
        assert!(Locomotion::solve(&p, &[1.0, 1.0], &env).is_err());
        assert!(Locomotion::solve(&p[..1], &[0.0], &env).is_err());
        let q = vec![vec![[0.0, 0.0]; 2]; 2];
        assert!(Locomotion::solve(&q, &[0.0, 1.0], &env).is_err());
    }
}

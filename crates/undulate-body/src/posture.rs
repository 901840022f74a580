//! The posture stage: bending drive to body shape.
//!
//! Conventions (the same in every output: figures, video, WCON, diffraction, eigenworms):
//!
//! * The body is a chain of `S` straight segments of equal length `L / S` (`L` = `body.length`,
//!   `S` = `body.segments`, by default one per muscle pair), joined at `S + 1` nodes. Node 0 is
//!   the head, fixed at the origin.
//! * Segment `j` points at angle `theta_j = sum_{i<=j} kappa * b_i` from the x axis
//!   (counter-clockwise positive), so a positive (ventral) drive turns the body
//!   counter-clockwise: the ventral side is on the counter-clockwise side walking head to tail.
//!   A zero drive gives a straight body along +x. With `S != P` pairs, segment `j` takes the drive
//!   of pair `floor(j P / S)` and the turn per segment is scaled by `P / S`, so the shape does not
//!   depend on the resolution.
//! * With `body.remove_heading`, each frame's mean segment angle is subtracted (the body is turned
//!   about the head so that its mean direction is +x).
//! * The smooth body is the cubic spline through the nodes, each coordinate a not-a-knot
//!   [`CubicSpline`](crate::spline::CubicSpline) of the node's arc length along the chain,
//!   `s_j = j L / S` (equivalently of the node index: the nodes are evenly spaced).
//! * The skeleton is [`SKELETON_POINTS`] = 49 points equally spaced in arc length along that
//!   spline, head first (the worm trackers' and WCON's convention). The spline is a little longer
//!   than the chain of nodes when the body bends; [`Skeleton::length`] reports its length.

use crate::BodyError;
use crate::muscles::Muscles;
use crate::spline::PlanarSpline;
use undulate_core::model::BodyConfig;

/// Points of a skeleton, as worm trackers write them.
pub const SKELETON_POINTS: usize = 49;

/// The most segments a body may have (far beyond any use; keeps a typo from exhausting memory).
pub const MAX_SEGMENTS: usize = 100_000;

/// The body's geometry, resolved for a network with a given number of pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Muscle pairs feeding the body.
    pub pairs: usize,
    /// Straight segments between nodes.
    pub segments: usize,
    /// Body length.
    pub length: f64,
    /// Tightness of bend (radians per unit drive, per pair).
    pub kappa: f64,
    /// Subtract each frame's mean heading.
    pub remove_heading: bool,
    /// Widest width, as a fraction of the length.
    pub width: f64,
}

impl Body {
    /// The body of `[body]` for `pairs` muscle pairs.
    pub fn new(cfg: &BodyConfig, pairs: usize) -> Result<Body, BodyError> {
        if pairs == 0 {
            return Err(BodyError::NoPairs);
        }
        if !(cfg.length.is_finite() && cfg.length > 0.0) {
            return Err(BodyError::Config {
                key: "body.length",
                value: cfg.length.to_string(),
                reason: "must be positive and finite".into(),
            });
        }
        if !cfg.kappa.is_finite() {
            return Err(BodyError::Config {
                key: "body.kappa",
                value: cfg.kappa.to_string(),
                reason: "must be finite".into(),
            });
        }
        if !(cfg.width.is_finite() && cfg.width > 0.0 && cfg.width < 1.0) {
            return Err(BodyError::Config {
                key: "body.width",
                value: cfg.width.to_string(),
                reason: "must be between 0 and 1".into(),
            });
        }
        if cfg.segments > MAX_SEGMENTS {
            return Err(BodyError::Config {
                key: "body.segments",
                value: cfg.segments.to_string(),
                reason: format!("at most {MAX_SEGMENTS} (0 = one per muscle pair)"),
            });
        }
        let segments = if cfg.segments == 0 {
            pairs
        } else {
            cfg.segments
        };
        Ok(Body {
            pairs,
            segments,
            length: cfg.length,
            kappa: cfg.kappa,
            remove_heading: cfg.remove_heading,
            width: cfg.width,
        })
    }

    /// Length of one segment.
    pub fn segment_length(&self) -> f64 {
        self.length / self.segments as f64
    }

    /// The segment angles `theta_j` for the drive of every pair at one instant (head first).
    pub fn angles(&self, drive: &[f64]) -> Result<Vec<f64>, BodyError> {
        if drive.len() != self.pairs {
            return Err(BodyError::Shape(format!(
                "{} drive values for a body of {} pairs",
                drive.len(),
                self.pairs
            )));
        }
        let scale = self.kappa * self.pairs as f64 / self.segments as f64;
        let mut theta = Vec::with_capacity(self.segments);
        let mut acc = 0.0;
        for j in 0..self.segments {
            acc += scale * drive[j * self.pairs / self.segments];
            theta.push(acc);
        }
        if self.remove_heading {
            let mean = theta.iter().sum::<f64>() / theta.len() as f64;
            for t in &mut theta {
                *t -= mean;
            }
        }
        Ok(theta)
    }

    /// The posture for the drive of every pair at one instant.
    pub fn posture(&self, drive: &[f64]) -> Result<Posture, BodyError> {
        let theta = self.angles(drive)?;
        Posture::from_angles(&theta, self.segment_length())
    }
}

/// One instant of the body: the nodes and the spline through them.
#[derive(Debug, Clone, PartialEq)]
pub struct Posture {
    /// The `S + 1` nodes, head (the origin) first.
    pub nodes: Vec<[f64; 2]>,
    /// The segment angles that made them.
    pub angles: Vec<f64>,
    curve: PlanarSpline,
}

impl Posture {
    /// Nodes from the head at the origin along segments of length `seg` at angles `theta`.
    pub fn from_angles(theta: &[f64], seg: f64) -> Result<Posture, BodyError> {
        if theta.is_empty() {
            return Err(BodyError::Shape("a body needs at least one segment".into()));
        }
        if let Some((j, a)) = theta.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(BodyError::Shape(format!(
                "segment {j} has a non-finite angle {a}"
            )));
        }
        let mut nodes = Vec::with_capacity(theta.len() + 1);
        let mut p = [0.0, 0.0];
        nodes.push(p);
        for &a in theta {
            p = [p[0] + seg * a.cos(), p[1] + seg * a.sin()];
            nodes.push(p);
        }
        let s: Vec<f64> = (0..nodes.len()).map(|j| j as f64 * seg).collect();
        let curve = PlanarSpline::new(&s, &nodes)?;
        Ok(Posture {
            nodes,
            angles: theta.to_vec(),
            curve,
        })
    }

    /// The smooth body (parameter: arc length along the chain of nodes).
    pub fn curve(&self) -> &PlanarSpline {
        &self.curve
    }

    /// `n >= 2` points equally spaced in arc length along the spline, head first.
    pub fn skeleton_with(&self, n: usize) -> Skeleton {
        Skeleton {
            points: self.curve.resample(n.max(2)),
            length: self.curve.length(),
        }
    }

    /// The standard 49-point skeleton.
    pub fn skeleton(&self) -> Skeleton {
        self.skeleton_with(SKELETON_POINTS)
    }
}

/// A midline: points equally spaced in arc length along the body, head first.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// The points, head first.
    pub points: Vec<[f64; 2]>,
    /// Arc length of the spline they sample.
    pub length: f64,
}

impl Skeleton {
    /// The x coordinates, head first.
    pub fn x(&self) -> Vec<f64> {
        self.points.iter().map(|p| p[0]).collect()
    }

    /// The y coordinates, head first.
    pub fn y(&self) -> Vec<f64> {
        self.points.iter().map(|p| p[1]).collect()
    }

    /// The head.
    pub fn head(&self) -> [f64; 2] {
        self.points[0]
    }

    /// Arc length along the spline the points sample.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The half-width of the body at each point for a widest width `width` (same units as the
    /// points): `width/2 * sqrt(1 - (2u - 1)^4)` at fraction `u` of the way from head to tail,
    /// nearly constant along the middle and rounded at both ends.
    pub fn half_widths(&self, width: f64) -> Vec<f64> {
        let n = self.points.len();
        (0..n)
            .map(|i| 0.5 * width * body_profile(i as f64 / (n - 1).max(1) as f64))
            .collect()
    }

    /// The body's outline for a widest width `width`: the left side (counter-clockwise of the
    /// midline walking head to tail) from head to tail, then the right side back, as a closed
    /// polygon.
    pub fn outline(&self, width: f64) -> Vec<[f64; 2]> {
        let n = self.points.len();
        let r = self.half_widths(width);
        let mut left = Vec::with_capacity(n);
        let mut right = Vec::with_capacity(n);
        #[allow(clippy::needless_range_loop, reason = "`i` indexes its neighbours too")]
        for i in 0..n {
            let a = self.points[i.saturating_sub(1)];
            let b = self.points[(i + 1).min(n - 1)];
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy);
            let (nx, ny) = if l > 0.0 {
                (-dy / l, dx / l)
            } else {
                (0.0, 1.0)
            };
            let p = self.points[i];
            left.push([p[0] + r[i] * nx, p[1] + r[i] * ny]);
            right.push([p[0] - r[i] * nx, p[1] - r[i] * ny]);
        }
        right.reverse();
        left.extend(right);
        left
    }

    /// Tangent angles of the 48 chords between successive points (radians, unwrapped along the
    /// body): the input of eigenworm analysis once the mean is removed.
    pub fn tangent_angles(&self) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::with_capacity(self.points.len().saturating_sub(1));
        for w in self.points.windows(2) {
            let mut a = (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]);
            if let Some(&prev) = out.last() {
                while a - prev > std::f64::consts::PI {
                    a -= std::f64::consts::TAU;
                }
                while a - prev < -std::f64::consts::PI {
                    a += std::f64::consts::TAU;
                }
            }
            out.push(a);
        }
        out
    }
}

/// The body's width profile: 1 along the middle, falling to 0 at head (`u = 0`) and tail
/// (`u = 1`): `sqrt(1 - (2u - 1)^4)`.
pub fn body_profile(u: f64) -> f64 {
    let c = (2.0 * u - 1.0).clamp(-1.0, 1.0);
    (1.0 - c * c * c * c).max(0.0).sqrt()
}

/// Sample indices for frames every `step` time units from `from` to `to` (inclusive, clamped to
/// the grid), nearest sample each. `step <= 0` takes every sample.
pub fn frame_indices(t: &[f64], from: f64, to: f64, step: f64) -> Vec<usize> {
    if t.is_empty() {
        return Vec::new();
    }
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let dt = if t.len() > 1 {
        (t1 - t0) / (t.len() - 1) as f64
    } else {
        1.0
    };
    let from = from.max(t0);
    let to = to.min(t1);
    let mut out = Vec::new();
    if !(to >= from) {
        return out;
    }
    let nearest = |x: f64| (((x - t0) / dt).round().max(0.0) as usize).min(t.len() - 1);
    if !(step > 0.0) {
        return (nearest(from)..=nearest(to)).collect();
    }
    let count = ((to - from) / step + 1e-9).floor() as usize;
    for k in 0..=count {
        let i = nearest(from + k as f64 * step);
        if out.last() != Some(&i) {
            out.push(i);
        }
    }
    out
}

/// The 49-point skeletons at the given samples of a muscle drive: what WCON, the video, the
/// diffraction stage and eigenworm analysis consume.
///
/// ```
/// use undulate_body::{muscles::Muscles, posture::{Body, skeletons, SKELETON_POINTS}};
/// use undulate_core::model::{BodyConfig, MuscleConfig};
/// let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
/// let v: Vec<f64> = t.iter().map(|t| t.sin()).collect();
/// let d: Vec<f64> = t.iter().map(|t| -t.sin()).collect();
/// let m = Muscles::from_potentials(&t, &[&v, &d], &[&d, &v], &MuscleConfig::default()).unwrap();
/// let body = Body::new(&BodyConfig::default(), 2).unwrap();
/// let sk = skeletons(&m, &body, &[0, 50, 99]).unwrap();
/// assert_eq!(sk.len(), 3);
/// assert_eq!(sk[1].points.len(), SKELETON_POINTS);
/// assert_eq!(sk[1].head(), [0.0, 0.0]);
/// ```
pub fn skeletons(
    muscles: &Muscles,
    body: &Body,
    frames: &[usize],
) -> Result<Vec<Skeleton>, BodyError> {
    Ok(postures(muscles, body, frames)?
        .iter()
        .map(Posture::skeleton)
        .collect())
}

/// The postures (nodes and spline) at the given samples.
pub fn postures(
    muscles: &Muscles,
    body: &Body,
    frames: &[usize],
) -> Result<Vec<Posture>, BodyError> {
    frames
        .iter()
        .map(|&i| {
            if i >= muscles.len() {
                return Err(BodyError::Shape(format!(
                    "frame {i} is beyond the {} samples",
                    muscles.len()
                )));
            }
            body.posture(&muscles.at(i))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(pairs: usize) -> Body {
        Body::new(&BodyConfig::default(), pairs).unwrap()
    }

    #[test]
    fn angles_accumulate() {
        let b = body(3);
        let th = b.angles(&[1.0, 2.0, -1.0]).unwrap();
        assert_eq!(th, vec![0.5, 1.5, 1.0]);
        let cfg = BodyConfig {
            remove_heading: true,
            ..Default::default()
        };
        let b = Body::new(&cfg, 3).unwrap();
        let th = b.angles(&[1.0, 2.0, -1.0]).unwrap();
        assert!(th.iter().sum::<f64>().abs() < 1e-15);
        // resampled resolution: twice the segments, same total turn
        let cfg = BodyConfig {
            segments: 6,
            ..Default::default()
        };
        let b = Body::new(&cfg, 3).unwrap();
        let th = b.angles(&[1.0, 2.0, -1.0]).unwrap();
        assert_eq!(th.len(), 6);
        assert!((th[5] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn frames_every_step() {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        assert_eq!(frame_indices(&t, 0.0, 10.0, 2.5), vec![0, 25, 50, 75, 100]);
        assert_eq!(
            frame_indices(&t, 9.5, 20.0, 0.0),
            vec![95, 96, 97, 98, 99, 100]
        );
        assert!(frame_indices(&t, 20.0, 30.0, 1.0).is_empty());
    }

    #[test]
    fn tangent_angles_of_a_straight_body() {
        let p = body(4).posture(&[0.0; 4]).unwrap();
        let a = p.skeleton().tangent_angles();
        assert_eq!(a.len(), SKELETON_POINTS - 1);
        assert!(a.iter().all(|x| x.abs() < 1e-12));
    }
}

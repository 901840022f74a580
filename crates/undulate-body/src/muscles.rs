//! The muscle stage: membrane potentials to a bending drive per dorsal/ventral pair.
//!
//! ```text
//! b_k(t) = G_sigma * (relu(v_Vk) - relu(v_Dk))
//! ```
//!
//! Only depolarised neurons pull (`relu(v) = max(v, 0)`); the ventral muscle bends the body one
//! way and the dorsal the other, so the dorsal term is *subtracted*. The paper's listing adds it
//! (`effective_signal += ...` for both sides), which can only ever bend one way; its authors'
//! animation code subtracts it, and so does undulate. `G_sigma` is a Gaussian filter standing for
//! the muscles' slow response, the body's elasticity and the fluid (see [`crate::filter`]). Its
//! width is given in model time units (`muscles.sigma`, default 4.0 = the paper's 40 samples at
//! dt = 0.1) and converted to samples with the trajectory's own spacing, so the drive does not
//! depend on the sampling.
//!
//! Since the filter is linear, filtering the difference equals the difference of the filtered
//! sides, `G(relu(V)) - G(relu(D))`, up to rounding.

use crate::BodyError;
use crate::filter::GaussianFilter;
use undulate_core::Trajectory;
use undulate_core::model::MuscleConfig;
use undulate_core::network::{Network, Side};

/// The bending drive `b_k(t)` of every pair `k = 0..pairs` (head first) on the trajectory's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Muscles {
    /// Sample times (the trajectory's).
    pub t: Vec<f64>,
    /// One series per pair, head first.
    drive: Vec<Vec<f64>>,
}

/// The uniform spacing of a sample grid, or why it has none.
pub fn uniform_dt(t: &[f64]) -> Result<f64, BodyError> {
    if t.len() < 2 {
        return Err(BodyError::Grid(format!(
            "{} samples; the muscle filter needs at least 2",
            t.len()
        )));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(BodyError::Grid(format!("times must increase (dt = {dt})")));
    }
    // A grid made by t0 + i*dt is uniform to rounding; anything coarser is a different grid.
    for (i, w) in t.windows(2).enumerate() {
        if ((w[1] - w[0]) - dt).abs() > 1e-6 * dt {
            return Err(BodyError::Grid(format!(
                "samples are not evenly spaced (t[{i}] = {}, t[{}] = {}, expected spacing {dt})",
                w[0],
                i + 1,
                w[1]
            )));
        }
    }
    Ok(dt)
}

fn relu(v: f64) -> f64 {
    v.max(0.0)
}

impl Muscles {
    /// The drive of every pair of `net` from a solved trajectory of it.
    ///
    /// A pair with only one side (possible in custom networks) is pulled by that side alone.
    pub fn from_trajectory(
        traj: &Trajectory,
        net: &Network,
        cfg: &MuscleConfig,
    ) -> Result<Muscles, BodyError> {
        let pairs = net.pairs();
        if pairs == 0 {
            return Err(BodyError::NoPairs);
        }
        let zeros = vec![0.0; traj.len()];
        let mut ventral: Vec<&[f64]> = Vec::with_capacity(pairs);
        let mut dorsal: Vec<&[f64]> = Vec::with_capacity(pairs);
        for k in 0..pairs {
            let side = |s: Side| {
                net.find(k, s)
                    .and_then(|i| traj.index_of(&net.neurons[i].name))
                    .map(|i| traj.v(i))
            };
            ventral.push(side(Side::Ventral).unwrap_or(&zeros));
            dorsal.push(side(Side::Dorsal).unwrap_or(&zeros));
        }
        Muscles::from_potentials(&traj.t, &ventral, &dorsal, cfg)
    }

    /// The drive from membrane-potential series: `ventral[k]` and `dorsal[k]` of pair `k` on the
    /// uniform grid `t`.
    pub fn from_potentials(
        t: &[f64],
        ventral: &[&[f64]],
        dorsal: &[&[f64]],
        cfg: &MuscleConfig,
    ) -> Result<Muscles, BodyError> {
        if ventral.len() != dorsal.len() {
            return Err(BodyError::Shape(format!(
                "{} ventral but {} dorsal series",
                ventral.len(),
                dorsal.len()
            )));
        }
        if ventral.is_empty() {
            return Err(BodyError::NoPairs);
        }
        let dt = uniform_dt(t)?;
        let filter = GaussianFilter::of_muscles(cfg, dt)?;
        let mut drive = Vec::with_capacity(ventral.len());
        for (k, (v, d)) in ventral.iter().zip(dorsal).enumerate() {
            if v.len() != t.len() || d.len() != t.len() {
                return Err(BodyError::Shape(format!(
                    "pair {k}: series of {} and {} samples on a grid of {}",
                    v.len(),
                    d.len(),
                    t.len()
                )));
            }
            let signal: Vec<f64> = v
                .iter()
                .zip(d.iter())
                .map(|(&v, &d)| relu(v) - relu(d))
                .collect();
            drive.push(filter.apply(&signal));
        }
        Ok(Muscles {
            t: t.to_vec(),
            drive,
        })
    }

    /// Number of pairs (muscle segments), head first.
    pub fn pairs(&self) -> usize {
        self.drive.len()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The drive series of pair `k`.
    pub fn b(&self, k: usize) -> &[f64] {
        &self.drive[k]
    }

    /// The drive of every pair at sample `i`, head first (the input of [`crate::posture`]).
    pub fn at(&self, i: usize) -> Vec<f64> {
        self.drive.iter().map(|s| s[i]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtracts_dorsal_and_rectifies() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.5).collect();
        let v = vec![1.0; 50];
        let d = vec![-3.0; 50];
        let m =
            Muscles::from_potentials(&t, &[&v, &d], &[&d, &v], &MuscleConfig::default()).unwrap();
        for i in 0..50 {
            assert!((m.b(0)[i] - 1.0).abs() < 1e-12); // ventral pulls, hyperpolarised dorsal does nothing
            assert!((m.b(1)[i] + 1.0).abs() < 1e-12); // dorsal pulls the other way
        }
    }

    #[test]
    fn sigma_is_in_time_units() {
        // The same continuous signal sampled at two rates gives the same drive at common times.
        let f = |t: f64| (t / 7.0).sin() * 2.0;
        let make = |dt: f64| {
            let t: Vec<f64> = (0..=(200.0 / dt).round() as usize)
                .map(|i| i as f64 * dt)
                .collect();
            let v: Vec<f64> = t.iter().map(|&t| f(t)).collect();
            let d: Vec<f64> = t.iter().map(|&t| -f(t)).collect();
            Muscles::from_potentials(&t, &[&v], &[&d], &MuscleConfig::default()).unwrap()
        };
        let fine = make(0.05);
        let coarse = make(0.1);
        // t = 100 is sample 2000 of the fine and 1000 of the coarse grid.
        assert!((fine.b(0)[2000] - coarse.b(0)[1000]).abs() < 1e-4);
    }

    #[test]
    fn bad_grids_are_errors() {
        let cfg = MuscleConfig::default();
        let v = [0.0, 1.0, 2.0];
        assert!(matches!(
            Muscles::from_potentials(&[0.0, 1.0, 3.0], &[&v], &[&v], &cfg),
            Err(BodyError::Grid(_))
        ));
        assert!(matches!(
            Muscles::from_potentials(&[0.0], &[&v[..1]], &[&v[..1]], &cfg),
            Err(BodyError::Grid(_))
        ));
        assert!(matches!(
            Muscles::from_potentials(&[0.0, 1.0], &[&v], &[&v], &cfg),
            Err(BodyError::Shape(_))
        ));
    }
}

//! The `[proprioception]` section: stretch-receptor feedback from the body's curvature onto the
//! motor neurons (read by the elastic body, `undulate_body::mechanics`).

use serde::{Deserialize, Serialize};

/// What each key of `[proprioception]` means (shown by `undulate model show`).
pub const DOCS: &[(&str, &str)] = &[
    (
        "proprioception",
        "Stretch-receptor feedback (needs body.mechanics = \"elastic\"): the curvature of a body region feeds a current into the motor neurons of a neighbouring region (Wen et al. 2012; Boyle, Berri & Cohen 2012); see docs/mechanics.md.",
    ),
    (
        "proprioception.gain",
        "Current into pair k's motor neurons per unit of dimensionless curvature (curvature times body length) of the sensed region: +gain * kappa into V_k, -gain * kappa into D_k, so with gain > 0 a ventral (counter-clockwise, positive) bend excites the ventral and a dorsal bend the dorsal neurons (the posterior body follows the anterior curvature, Wen et al. 2012); gain < 0 excites the stretched, opposite side (stretch receptors, Boyle et al. 2012). 0 (default): no feedback.",
    ),
    (
        "proprioception.reach",
        "How many pairs the sensed region spans: pair k senses the mean curvature of pairs k-reach..k-1 (anterior) or k+1..k+reach (posterior); 0 senses its own pair. Pairs with no neighbour in that direction sense nothing.",
    ),
    (
        "proprioception.direction",
        "\"anterior\" (default; Wen et al. 2012: B-type motor neurons respond to the bending of the region anterior to them) or \"posterior\": which neighbours a pair senses.",
    ),
];

/// Which neighbours a pair senses (`proprioception.direction`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Towards the head.
    #[default]
    Anterior,
    /// Towards the tail.
    Posterior,
}

/// `[proprioception]`: curvature feedback onto the motor neurons.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProprioceptionConfig {
    /// Current per unit of dimensionless curvature (0: off).
    pub gain: f64,
    /// Pairs in the sensed region (0: the pair itself).
    pub reach: usize,
    /// Which neighbours are sensed.
    pub direction: Direction,
}

impl Default for ProprioceptionConfig {
    fn default() -> Self {
        ProprioceptionConfig {
            gain: 0.0,
            reach: 1,
            direction: Direction::Anterior,
        }
    }
}

impl ProprioceptionConfig {
    /// Checks ranges: a finite gain.
    pub(crate) fn validate(&self) -> Result<(), super::Violation> {
        if !self.gain.is_finite() {
            return Err(super::violation(
                "proprioception.gain",
                super::fmt_f(self.gain),
                "must be finite",
            ));
        }
        Ok(())
    }

    /// Checks that a gain has a body to sense: the elastic one.
    pub(crate) fn validate_with_body(
        &self,
        body: &super::BodyConfig,
    ) -> Result<(), super::Violation> {
        if self.gain != 0.0 && body.mechanics == super::Mechanics::Kinematic {
            return Err(super::violation(
                "proprioception.gain",
                super::fmt_f(self.gain),
                "needs body.mechanics = \"elastic\" (the kinematic body has no mechanics to sense)",
            ));
        }
        Ok(())
    }
}

/// The ranges of the numeric keys of `[proprioception]` (see [`super::ranges`]).
pub const RANGES: &[(&str, super::ranges::Range)] = {
    use super::ranges::closed;
    &[
        ("proprioception.gain", closed(-100.0, 100.0, "")),
        ("proprioception.reach", closed(0.0, 1000.0, "pairs")),
    ]
};

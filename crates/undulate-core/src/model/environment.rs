//! The `[environment]` section: the medium the worm moves in and the model's time scale. The
//! locomotion stage that reads it lives in `undulate-body` (`undulate_body::locomotion`).

use serde::{Deserialize, Serialize};

/// Seconds per model time unit by default: the paper's head period of 37.7 units becomes 1.9 s
/// (0.53 Hz), a crawling worm's (Fang-Yen et al. 2010: about 0.3-0.5 Hz on agar).
pub const DEFAULT_SECONDS_PER_UNIT: f64 = 0.05;

/// What each key of `[environment]` means (shown by `undulate model show`).
pub const DOCS: &[(&str, &str)] = &[
    (
        "environment",
        "The medium (resistive force theory: tangential and normal drag per unit length) and the physical time scale; see docs/locomotion.md.",
    ),
    (
        "environment.medium",
        "Between water (0.0) and agar (1.0), as Boyle et al.'s MEDIUM: whole-body drag c_tangential, c_normal interpolate linearly between water (3.3e-6, 5.2e-6 kg/s) and agar (3.2e-3, 128e-3 kg/s).",
    ),
    (
        "environment.c_tangential",
        "Whole-body tangential drag coefficient (kg/s; per unit length divide by the length). 0 with c_normal 0: from environment.medium. Set both or neither.",
    ),
    (
        "environment.c_normal",
        "Whole-body normal drag coefficient (kg/s). 0 with c_tangential 0: from environment.medium. Only the ratio c_normal/c_tangential changes the track.",
    ),
    (
        "environment.seconds_per_unit",
        "Seconds per model time unit (> 0): speeds in mm/s, frequencies in Hz. The default 0.05 puts the paper's head period (37.7 units) at 1.9 s.",
    ),
];

/// `[environment]`: the medium and the time scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentConfig {
    /// 0 water .. 1 agar; the drag coefficients interpolate linearly (Boyle et al.'s `MEDIUM`).
    pub medium: f64,
    /// Whole-body tangential drag (kg/s); 0 together with `c_normal` 0 takes it from `medium`.
    pub c_tangential: f64,
    /// Whole-body normal drag (kg/s); 0 together with `c_tangential` 0 takes it from `medium`.
    pub c_normal: f64,
    /// Seconds per model time unit.
    pub seconds_per_unit: f64,
}

impl Default for EnvironmentConfig {
    fn default() -> Self {
        EnvironmentConfig {
            medium: 1.0,
            c_tangential: 0.0,
            c_normal: 0.0,
            seconds_per_unit: DEFAULT_SECONDS_PER_UNIT,
        }
    }
}

impl EnvironmentConfig {
    /// Checks ranges: `medium` in [0, 1], the coefficients both 0 or both positive, the time
    /// scale positive.
    pub(crate) fn validate(&self) -> Result<(), super::Violation> {
        if !(self.medium.is_finite() && (0.0..=1.0).contains(&self.medium)) {
            return Err(super::violation(
                "environment.medium",
                super::fmt_f(self.medium),
                "must be between 0 (water) and 1 (agar)",
            ));
        }
        let pair = [
            ("environment.c_tangential", self.c_tangential),
            ("environment.c_normal", self.c_normal),
        ];
        // Each coefficient against its range first, so that the error names the one given.
        for (k, v) in pair {
            let (_, r) = RANGES
                .iter()
                .find(|(key, _)| *key == k)
                .expect("both coefficients have a range");
            super::ranges::check(k, v, r)?;
        }
        let from_medium = self.c_tangential == 0.0 && self.c_normal == 0.0;
        if !from_medium {
            for (i, (k, v)) in pair.into_iter().enumerate() {
                let (given, x) = pair[1 - i];
                if !(v > 0.0) {
                    return Err(super::violation(
                        given,
                        super::fmt_f(x),
                        format!(
                            "needs {k} too (set both coefficients, or both to 0 to take them from environment.medium)"
                        ),
                    ));
                }
            }
        }
        if !(self.seconds_per_unit.is_finite() && self.seconds_per_unit > 0.0) {
            return Err(super::violation(
                "environment.seconds_per_unit",
                super::fmt_f(self.seconds_per_unit),
                "must be a positive number of seconds",
            ));
        }
        Ok(())
    }
}

/// The ranges of the numeric keys of `[environment]` (see [`super::ranges`]). The drag
/// coefficients span water (3.3e-6 kg/s) to well past agar (0.128 kg/s); 0 for both takes them
/// from `medium`.
pub const RANGES: &[(&str, super::ranges::Range)] = {
    use super::ranges::closed;
    &[
        ("environment.medium", closed(0.0, 1.0, "")),
        ("environment.c_tangential", closed(0.0, 10.0, "kg/s")),
        ("environment.c_normal", closed(0.0, 10.0, "kg/s")),
        ("environment.seconds_per_unit", closed(1e-6, 1e3, "seconds")),
    ]
};

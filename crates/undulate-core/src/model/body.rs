//! The sections of a model file that turn membrane potentials into a moving body:
//! `[muscles]` and `[body]`. The stages that read them live in `undulate-body`.

use super::{Violation, finite, fmt_f, violation};
use serde::{Deserialize, Serialize};

/// What each key of `[muscles]` and `[body]` means (shown by `undulate model show`).
pub const DOCS: &[(&str, &str)] = &[
    (
        "muscles",
        "Bending drive b_k = G_sigma * (relu(v_Vk) - relu(v_Dk)), G a Gaussian filter (reflecting ends).",
    ),
    (
        "muscles.sigma",
        "Width of the Gaussian muscle filter in time units (the paper: 40 samples at dt 0.1 = 4.0).",
    ),
    (
        "muscles.truncate",
        "Filter reach in units of sigma (as scipy.ndimage.gaussian_filter1d).",
    ),
    (
        "body",
        "Body geometry: segment angles theta_j = kappa * sum_{i<=j} b_i, head at the origin.",
    ),
    (
        "body.length",
        "Body length, in the units of the posture's coordinates (the chain of nodes has exactly this length).",
    ),
    (
        "body.kappa",
        "Tightness of bend: radians of turn per unit of bending drive.",
    ),
    (
        "body.remove_heading",
        "Subtract each frame's mean heading from the posture.",
    ),
    (
        "body.segments",
        "Straight segments between the spline's nodes; 0 = one per muscle pair (the paper). Other counts resample the drive along the body, turn per segment scaled by pairs/segments.",
    ),
    (
        "body.length_mm",
        "Physical body length in millimetres (an adult C. elegans: about 1 mm): speeds in mm/s and track coordinates in mm.",
    ),
    (
        "body.width",
        "Widest body width as a fraction of body.length (drawn bodies and diffraction silhouettes; 0 < width < 1).",
    ),
    (
        "body.mechanics",
        "\"kinematic\" (default): the posture is drawn from the filtered drive. \"elastic\": an overdamped elastic rod of body.segments segments in the [environment]'s resistive medium, integrated with the neurons in one system; the drive (a causal first-order muscle activation with time constant muscles.sigma) sets each joint's preferred turn kappa * a_k (docs/mechanics.md).",
    ),
    (
        "body.young_modulus",
        "Young's modulus of the body (Pa; elastic mechanics). Bending stiffness EI = E pi r^4 / 4 with r = body.radius_mm. Published estimates span 3.8 kPa (Sznitman et al. 2010, from swimming) to about 1e5 Pa (micropipette bending, Backholm et al. 2013); default 1e5.",
    ),
    (
        "body.tissue_viscosity",
        "Internal (Kelvin-Voigt) viscosity of the body (Pa s; elastic mechanics): damping moment eta pi r^4 / 4 times the joint's rate of bending. young_modulus / tissue_viscosity bounds the fastest relaxation rate (1/s) whatever the medium and the segment count; default 1e4 (0.1 s).",
    ),
    (
        "body.radius_mm",
        "Body radius in millimetres (elastic mechanics: the second moment of area pi r^4 / 4; an adult C. elegans: about 0.04 mm).",
    ),
];

/// How the posture comes about (`body.mechanics`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mechanics {
    /// The posture follows the filtered drive by a formula (the paper's body).
    #[default]
    Kinematic,
    /// An elastic rod in a resistive medium, driven by the muscles (closed loop).
    Elastic,
}

/// `[muscles]`: the bending drive `b_k = G_sigma * (relu(v_Vk) - relu(v_Dk))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleConfig {
    /// Width of the Gaussian muscle filter, in model time units (the paper: 40 samples at dt 0.1).
    pub sigma: f64,
    /// The filter's reach in units of sigma (as `scipy.ndimage.gaussian_filter1d`'s `truncate`).
    pub truncate: f64,
}

impl Default for MuscleConfig {
    fn default() -> Self {
        MuscleConfig {
            sigma: 4.0,
            truncate: 4.0,
        }
    }
}

/// `[body]`: the worm's geometry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// Body length: the chain of nodes (and so the body) has this length, in the posture's units.
    pub length: f64,
    /// Tightness of bend: radians of turn per unit of bending drive.
    pub kappa: f64,
    /// Subtract each frame's mean heading from the posture.
    pub remove_heading: bool,
    /// Straight segments between nodes; 0 means one per muscle pair (the paper's choice).
    pub segments: usize,
    /// Widest body width as a fraction of `length` (for drawn bodies and diffraction silhouettes).
    pub width: f64,
    /// Physical body length in millimetres: what one `length` is in the lab (speeds, tracks).
    #[serde(default = "default_length_mm")]
    pub length_mm: f64,
    /// Kinematic (formula) or elastic (mechanical rod) posture.
    #[serde(default)]
    pub mechanics: Mechanics,
    /// Young's modulus (Pa) of the elastic body.
    #[serde(default = "default_young_modulus")]
    pub young_modulus: f64,
    /// Internal viscosity (Pa s) of the elastic body.
    #[serde(default = "default_tissue_viscosity")]
    pub tissue_viscosity: f64,
    /// Body radius (mm) of the elastic body.
    #[serde(default = "default_radius_mm")]
    pub radius_mm: f64,
}

fn default_length_mm() -> f64 {
    1.0
}

fn default_young_modulus() -> f64 {
    1e5
}

fn default_tissue_viscosity() -> f64 {
    1e4
}

fn default_radius_mm() -> f64 {
    0.04
}

impl Default for BodyConfig {
    fn default() -> Self {
        BodyConfig {
            length: 1.0,
            kappa: 0.5,
            remove_heading: false,
            segments: 0,
            width: 0.08,
            length_mm: default_length_mm(),
            mechanics: Mechanics::Kinematic,
            young_modulus: default_young_modulus(),
            tissue_viscosity: default_tissue_viscosity(),
            radius_mm: default_radius_mm(),
        }
    }
}

/// The ranges of the numeric keys of `[muscles]` and `[body]` (see [`super::ranges`]); the
/// filter's reach on the output grid and the elastic body's fastest relaxation are checked
/// against the rest of the model in [`super::Model::validate`].
pub const RANGES: &[(&str, super::ranges::Range)] = {
    use super::ranges::{closed, positive};
    &[
        ("muscles.sigma", positive(1e4, "time units")),
        ("muscles.truncate", positive(100.0, "widths")),
        ("body.length", positive(1e6, "")),
        // More than 100 radians of turn per unit of drive winds a segment into 16 turns.
        (
            "body.kappa",
            closed(-100.0, 100.0, "radians per unit of drive"),
        ),
        ("body.segments", closed(0.0, 100.0, "segments")),
        ("body.width", positive(1.0, "body lengths")),
        ("body.length_mm", positive(1e3, "millimetres")),
        // Soft gels (1 Pa) to bone (1e10 Pa); the worm: 3.8e3 to 1e5 Pa.
        ("body.young_modulus", closed(1.0, 1e10, "Pa")),
        ("body.tissue_viscosity", closed(1e-3, 1e8, "Pa s")),
        ("body.radius_mm", positive(10.0, "millimetres")),
    ]
};

impl MuscleConfig {
    /// Checks ranges: a positive finite width and reach.
    pub(crate) fn validate(&self) -> Result<(), Violation> {
        let m = self;
        if !(m.sigma.is_finite() && m.sigma > 0.0) {
            return Err(violation(
                "muscles.sigma",
                fmt_f(m.sigma),
                "must be a positive finite number of time units",
            ));
        }
        if !(m.truncate.is_finite() && m.truncate > 0.0) {
            return Err(violation(
                "muscles.truncate",
                fmt_f(m.truncate),
                "must be positive and finite",
            ));
        }
        Ok(())
    }
}

impl BodyConfig {
    /// Checks ranges of the geometry and of the elastic body's material.
    pub(crate) fn validate(&self) -> Result<(), Violation> {
        let b = self;
        if !(b.length.is_finite() && b.length > 0.0) {
            return Err(violation(
                "body.length",
                fmt_f(b.length),
                "must be positive and finite",
            ));
        }
        finite("body.kappa", b.kappa)?;
        if !(b.width.is_finite() && b.width > 0.0 && b.width < 1.0) {
            return Err(violation(
                "body.width",
                fmt_f(b.width),
                "must be a fraction of body.length between 0 and 1",
            ));
        }
        if !(b.length_mm.is_finite() && b.length_mm > 0.0) {
            return Err(violation(
                "body.length_mm",
                fmt_f(b.length_mm),
                "must be a positive number of millimetres",
            ));
        }
        for (key, v, what) in [
            ("body.young_modulus", b.young_modulus, "pascals"),
            (
                "body.tissue_viscosity",
                b.tissue_viscosity,
                "pascal seconds",
            ),
            ("body.radius_mm", b.radius_mm, "millimetres"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(violation(
                    key,
                    fmt_f(v),
                    format!("must be a positive number of {what}"),
                ));
            }
        }
        Ok(())
    }
}

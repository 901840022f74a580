//! The model's numbers beside published measurements of real worms, crawling and swimming.
//!
//! Model time is dimensionless; a user-set time scale (`seconds_per_time_unit`, default 0.05 s,
//! the same as the WCON export's, which puts the paper's head period of 37.7 units at 1.9 s, a
//! crawling worm's) turns frequencies and Lyapunov exponents into physical units. Wavelengths are
//! in body lengths on both sides. Published values are ranges read from the cited papers; where a
//! paper states a quality rather than a number the row says so.

use crate::wave::WaveMetrics;
use serde::Serialize;

/// The default time scale: seconds per model time unit (the model key
/// `environment.seconds_per_unit`'s default).
pub const DEFAULT_SECONDS_PER_TIME_UNIT: f64 = undulate_core::model::DEFAULT_SECONDS_PER_UNIT;

/// A published value or range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Published {
    /// Lower end (or the value).
    pub low: Option<f64>,
    /// Upper end (or the value).
    pub high: Option<f64>,
    /// In words, for qualities without a number.
    pub note: &'static str,
}

/// One row of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonRow {
    /// What is compared.
    pub quantity: &'static str,
    /// Unit of the model value and the published ones.
    pub unit: &'static str,
    /// The model's value (`None` when undefined, e.g. an unlocked chain's wavelength).
    pub model: Option<f64>,
    /// Real worms crawling on agar.
    pub crawling: Published,
    /// Real worms swimming in buffer.
    pub swimming: Published,
    /// Where the published numbers come from.
    pub sources: &'static str,
}

const FANG_YEN: &str = "Fang-Yen et al. 2010, PNAS 107:20323 (gait adaptation from water to agar)";
const PIERCE: &str =
    "Pierce-Shimomura et al. 2008, PNAS 105:20982 (swimming and crawling are distinct gaits)";

fn range(low: f64, high: f64) -> Published {
    Published {
        low: Some(low),
        high: Some(high),
        note: "",
    }
}

fn quality(note: &'static str) -> Published {
    Published {
        low: None,
        high: None,
        note,
    }
}

/// The comparison table for a run's metrics. `lyapunov_max` is per model time unit.
pub fn compare(
    m: &WaveMetrics,
    seconds_per_time_unit: f64,
    eigenworm_variance_4: Option<f64>,
) -> Vec<ComparisonRow> {
    let s = seconds_per_time_unit;
    let profile: Vec<f64> = m.amplitude_profile.iter().flatten().copied().collect();
    let tail_over_head =
        (profile.len() >= 2 && profile[0] > 0.0).then(|| profile[profile.len() - 1] / profile[0]);
    vec![
        ComparisonRow {
            quantity: "undulation frequency",
            unit: "Hz",
            model: m.frequency.map(|f| f / s),
            crawling: range(0.3, 0.6),
            swimming: range(1.6, 2.0),
            sources: "Fang-Yen et al. 2010, PNAS 107:20323; Pierce-Shimomura et al. 2008, PNAS 105:20982",
        },
        ComparisonRow {
            quantity: "wavelength",
            unit: "body lengths",
            model: m.wavelength_body_lengths,
            crawling: range(0.6, 0.7),
            swimming: range(1.4, 1.6),
            sources: FANG_YEN,
        },
        ComparisonRow {
            quantity: "bending amplitude, tail over head",
            unit: "ratio",
            model: tail_over_head,
            crawling: quality(
                "approximately sinusoidal, amplitude decreasing slightly from head to tail",
            ),
            swimming: quality("curvature largest near the head, decreasing toward the tail"),
            sources: "Xu et al. 2018, PNAS 115:E4493 (as quoted by the paper); Fang-Yen et al. 2010",
        },
        ComparisonRow {
            quantity: "sinusoidality (power in the fundamental)",
            unit: "share",
            model: m.sinusoidality,
            crawling: quality("approximately sinusoidal"),
            swimming: quality("approximately sinusoidal"),
            sources: PIERCE,
        },
        ComparisonRow {
            quantity: "largest Lyapunov exponent",
            unit: "1/s",
            model: m.lyapunov_max.map(|l| l / s),
            crawling: range(1.0, 1.0),
            swimming: range(1.0, 1.0),
            sources: "Magnes et al. 2020, Applied Optics 59:6642 (chaotic markers in dynamic diffraction; about 1/s as the paper quotes it)",
        },
        ComparisonRow {
            quantity: "posture variance in 4 eigenworms",
            unit: "share",
            model: eigenworm_variance_4.or(m.eigenworm_variance_4),
            crawling: range(0.95, 0.95),
            swimming: quality("not reported for this basis"),
            sources: "Stephens et al. 2008, PLoS Comput Biol 4:e1000028 (four modes, 95%); the N2 basis's first six modes: about 97%",
        },
    ]
}

/// The comparison as an aligned text table.
pub fn table(rows: &[ComparisonRow]) -> String {
    let fmt = |x: Option<f64>| x.map_or("undefined".to_string(), |v| format!("{v:.4}"));
    let pub_ = |p: &Published| match (p.low, p.high) {
        (Some(a), Some(b)) if a == b => format!("~{a}"),
        (Some(a), Some(b)) => format!("{a}-{b}"),
        _ => p.note.to_string(),
    };
    let mut out = format!(
        "{:<42} {:>12} {:<14} {:<28} {:<28}\n",
        "quantity", "model", "unit", "crawling", "swimming"
    );
    for r in rows {
        out.push_str(&format!(
            "{:<42} {:>12} {:<14} {:<28} {:<28}\n",
            r.quantity,
            fmt(r.model),
            r.unit,
            pub_(&r.crawling),
            pub_(&r.swimming)
        ));
    }
    out.push_str("sources:\n");
    for r in rows {
        out.push_str(&format!("  {}: {}\n", r.quantity, r.sources));
    }
    out
}

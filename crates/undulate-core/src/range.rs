//! A range of allowed values with its unit, as a model key's check states it. The table of
//! every key's range, and the checks, are [`crate::model::ranges`]; this type sits below the
//! model and the neuron classes, which both state ranges.

/// A closed (or, at the lower end, open) interval of allowed values, with its unit for the error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest value allowed (or the open bound, with `min_open`).
    pub min: f64,
    /// Largest value allowed (`f64::INFINITY` for none).
    pub max: f64,
    /// Whether `min` itself is refused (positive quantities: `(0, max]`).
    pub min_open: bool,
    /// Unit, as the error names it (may be empty).
    pub unit: &'static str,
}

/// `[min, max]` in `unit`.
pub const fn closed(min: f64, max: f64, unit: &'static str) -> Range {
    Range {
        min,
        max,
        min_open: false,
        unit,
    }
}

/// `(0, max]` in `unit`: a positive quantity.
pub const fn positive(max: f64, unit: &'static str) -> Range {
    Range {
        min: 0.0,
        max,
        min_open: true,
        unit,
    }
}

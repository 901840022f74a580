//! Lyapunov exponents: of a model (Benettin's method on the variational equations) and of a
//! measured time series: [`rosenstein`] exactly as `nolds.lyap_r`, and [`estimate_series`], which
//! chooses its parameters from the data, fits only the scaling region and adds Kantz's estimate
//! and a verdict (the default of `undulate lyapunov`).
//!
//! ## Benettin
//! The state `x` and `m` tangent vectors `u_1..u_m` are integrated together,
//! `x' = f(x)`, `u_j' = J(x) u_j`, through the project's [`Integrator`](undulate_core::solver::Integrator) (so the same error control
//! applies to the tangent vectors). Every `interval` time units the vectors are re-orthonormalised
//! by a QR decomposition (modified Gram-Schmidt, applied twice); `ln |R_jj|` accumulates into the
//! `j`-th exponent. For the network the rectifier's derivative is a step (its current is
//! continuous, so no saltation term is needed). The running estimate is
//! `lambda_j(t) = sum ln R_jj / (t - t_0)`; the standard error is that of the mean over `blocks`
//! equal blocks of intervals (batch means).
//!
//! ## Rosenstein
//! Delay-embed the series (dimension `m`, delay `L` samples), pair each point with its nearest
//! neighbour at least `min_tsep` samples away in time, follow both for `trajectory_len` steps, and
//! fit a line to the mean log distance against steps. This follows `nolds.lyap_r` step for step
//! (same defaults, same choice of `min_tsep` as the mean period from the power spectrum), so the two
//! agree on the same series. The delay, when not given, is where the autocorrelation (mean removed)
//! first falls below `1 - 1/e` of its value at zero; the embedding dimension, when not given, is
//! the first with under 1% false nearest neighbours (Kennel et al. 1992).

mod benettin;
mod rosenstein;
pub(crate) mod series;
#[cfg(test)]
mod tests;

pub use crate::delay::{autocorrelation_lag, false_neighbour_fraction, mean_period_samples};
pub use benettin::*;
pub use rosenstein::*;
pub use series::*;
use undulate_core::solver::SolveError;

pub use crate::scaling::ScalingRegion;

/// Why an estimate could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LyapunovError {
    /// The solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The options or the data do not allow an estimate.
    #[error("{0}")]
    Input(String),
}

//! Locking along the chain: the phase of one train relative to another, and the wavelength and
//! direction from phases along the body.

use super::WaveDirection;

/// Circular mean (in cycles, `(-1/2, 1/2]`) and circular spread `sqrt(-2 ln R)` (in cycles) of the
/// phases of `late` firings after the latest `early` firing, in units of `period`.
pub fn relative_phase(early: &[f64], late: &[f64], period: f64) -> Option<(f64, f64)> {
    if early.is_empty() || late.is_empty() || !(period > 0.0) {
        return None;
    }
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    let mut j = 0;
    for &tl in late {
        while j + 1 < early.len() && early[j + 1] <= tl {
            j += 1;
        }
        if early[j] > tl {
            continue;
        }
        let phi = std::f64::consts::TAU * (tl - early[j]) / period;
        c += phi.cos();
        s += phi.sin();
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let (c, s) = (c / n as f64, s / n as f64);
    let r = (c * c + s * s).sqrt().min(1.0);
    let mean = s.atan2(c) / std::f64::consts::TAU;
    let spread = if r > 0.0 {
        (-2.0 * r.ln()).max(0.0).sqrt() / std::f64::consts::TAU
    } else {
        f64::INFINITY
    };
    Some((mean, spread))
}

/// Wavelength (body lengths) and direction from the phase of one oscillation at several body
/// positions: the least-squares slope of the unwrapped phase against position. For a wave
/// `cos(omega t - 2 pi s / lambda)` the phase falls along the body (head to tail).
pub fn wavelength_from_phases(positions: &[f64], phases: &[f64]) -> Option<(f64, WaveDirection)> {
    if positions.len() != phases.len()
        || positions.len() < 2
        || phases.iter().any(|p| !p.is_finite())
    {
        return None;
    }
    let mut un = Vec::with_capacity(phases.len());
    un.push(phases[0]);
    for w in phases.windows(2) {
        let d = (w[1] - w[0] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let last = *un.last().expect("not empty");
        un.push(last + d);
    }
    let slope = slope_of(positions, &un)?;
    if slope == 0.0 {
        return Some((f64::INFINITY, WaveDirection::None));
    }
    let dir = if slope < 0.0 {
        WaveDirection::HeadToTail
    } else {
        WaveDirection::TailToHead
    };
    Some((std::f64::consts::TAU / slope.abs(), dir))
}

pub(super) fn slope_of(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let s = sxy / sxx;
    s.is_finite().then_some(s)
}

//! Resolved component values (the chosen build's resistors) and the Shockley diode with its series
//! resistance.

use undulate_core::model::{CircuitConfig, CircuitScale};

/// The component values of one Keener neuron unit, after the schematic/breadboard choice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Components {
    /// Membrane capacitor C1 (F).
    pub c1: f64,
    /// Simulated-inductor capacitor C2 (F).
    pub c2: f64,
    /// U2 output to V (ohm).
    pub r1: f64,
    /// U1 output to V (ohm).
    pub r3: f64,
    /// U2 + input to the bias (ohm).
    pub r4: f64,
    /// Closed-loop gain of U1, `1 + rf / rg`.
    pub gain: f64,
    /// Op-amp output swing (V).
    pub vsat: f64,
    /// Supply rails (V), recorded in netlists.
    pub supply: f64,
}

impl Components {
    /// The components a `[circuit]` section describes.
    pub fn from_config(c: &CircuitConfig) -> Self {
        Components::with_scale(c, c.scale)
    }

    /// The components of `c` in a given build (ignoring `c.scale`).
    pub fn with_scale(c: &CircuitConfig, scale: CircuitScale) -> Self {
        let k = match scale {
            CircuitScale::Schematic => 1.0,
            CircuitScale::Breadboard => c.breadboard_factor,
        };
        Components {
            c1: c.c1,
            c2: c.c2,
            r1: c.r1 * k,
            r3: c.r3 * k,
            r4: c.r4 * k,
            gain: 1.0 + c.rf / c.rg,
            vsat: c.vsat,
            supply: c.supply,
        }
    }

    /// U1's output: the non-inverting gain, clipped at the output swing.
    #[inline]
    pub fn u1(&self, v: f64) -> f64 {
        (self.gain * v).clamp(-self.vsat, self.vsat)
    }

    /// Any follower's (or inverter's) output: its input clipped at the output swing.
    #[inline]
    pub fn clip(&self, v: f64) -> f64 {
        v.clamp(-self.vsat, self.vsat)
    }

    /// The slow time constant `R4 C2` (s): sets the transient length and the period's scale.
    pub fn slow_time(&self) -> f64 {
        self.r4 * self.c2
    }
}

/// A Shockley diode `I = I_s (exp(V_d / (n V_T)) - 1)` in series with a resistance `r` (the
/// coupling resistor plus the diode's own series resistance).
///
/// ```
/// use undulate_circuit::components::SeriesDiode;
/// let d = SeriesDiode { is: 2.52e-9, n_vt: 1.752 * 0.025852, r: 1e6 };
/// let i = d.current(5.0);
/// // Forward: almost all of the 5 V drops on the resistor, a few tenths on the junction.
/// assert!(i > 4.5e-6 && i < 5e-6);
/// // Reverse: only the saturation current.
/// assert!((d.current(-5.0) + 2.52e-9).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesDiode {
    /// Saturation current (A).
    pub is: f64,
    /// Emission coefficient times thermal voltage (V).
    pub n_vt: f64,
    /// Total series resistance (ohm).
    pub r: f64,
}

impl SeriesDiode {
    /// The current (A, anode to cathode) for a voltage `v` across diode and resistor together.
    ///
    /// Solved in closed form: with `a = I_s r / (n V_T)`, `I = (n V_T / r) omega(ln a + (v + I_s r)
    /// / (n V_T)) - I_s`, where `omega` is the Wright omega function (`omega + ln omega = x`). It is
    /// smooth in `v`, which the explicit integrators need.
    #[inline]
    pub fn current(&self, v: f64) -> f64 {
        if self.r == 0.0 {
            return self.is * ((v / self.n_vt).min(700.0).exp() - 1.0);
        }
        let a = self.is * self.r / self.n_vt;
        let x = a.ln() + (v + self.is * self.r) / self.n_vt;
        self.n_vt / self.r * wright_omega(x) - self.is
    }

    /// The voltage across the junction alone at current `i` (> -I_s).
    pub fn junction_voltage(&self, i: f64) -> f64 {
        self.n_vt * (i / self.is + 1.0).ln()
    }
}

/// The Wright omega function: the `w > 0` with `w + ln w = x`.
pub fn wright_omega(x: f64) -> f64 {
    if x < -30.0 {
        // w = e^(x - w) with w < 1e-13: e^x is exact to double precision.
        return x.exp();
    }
    let mut w = if x > 1.0 {
        x - x.ln()
    } else {
        x.exp().max(1e-300)
    };
    if x <= 1.0 {
        // Lambert-W series start near the origin of W(e^x) for moderate x.
        w = w / (1.0 + w);
    }
    for _ in 0..50 {
        // Halley's method on f(w) = w + ln w - x.
        let f = w + w.ln() - x;
        let f1 = 1.0 + 1.0 / w;
        let f2 = -1.0 / (w * w);
        let step = f / (f1 - 0.5 * f * f2 / f1);
        let next = (w - step).max(w * 1e-3);
        if (next - w).abs() <= 1e-15 * next {
            return next;
        }
        w = next;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wright_omega_solves_its_equation() {
        for &x in &[
            -40.0, -20.0, -5.0, -1.0, 0.0, 0.5, 1.0, 2.0, 10.0, 100.0, 300.0, 1e4,
        ] {
            let w = wright_omega(x);
            let resid = w + w.ln() - x;
            assert!(
                resid.abs() < 1e-12 * (1.0 + x.abs()),
                "x = {x}: w = {w}, residual {resid}"
            );
        }
    }

    #[test]
    fn series_diode_satisfies_kirchhoff() {
        let d = SeriesDiode {
            is: 2.52e-9,
            n_vt: 1.752 * 0.025852,
            r: 2e6 + 0.568,
        };
        for &v in &[-10.0, -0.3, 0.0, 0.1, 0.4, 1.0, 5.0, 20.0] {
            let i = d.current(v);
            let vd = v - i * d.r;
            let shockley = d.is * ((vd / d.n_vt).exp() - 1.0);
            assert!(
                (shockley - i).abs() <= 1e-9 * i.abs().max(d.is),
                "v = {v}: {i} vs {shockley}"
            );
        }
        assert!(d.current(0.0).abs() < 1e-20);
    }
}

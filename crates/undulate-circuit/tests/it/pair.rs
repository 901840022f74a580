//! The driven pair (the paper's Fig. 6): the driven neuron's delay grows with the coupling
//! resistor until, beyond some R_c, it no longer fires on every cycle.

use undulate_circuit::experiments::pair;
use undulate_core::model::CircuitConfig;

#[test]
fn delay_grows_with_r_c_until_the_driven_neuron_fails() {
    let r = pair(&CircuitConfig::default(), None).unwrap();
    let firing: Vec<(f64, f64)> = r
        .sweep
        .iter()
        .filter_map(|p| p.delay_s.map(|d| (p.r_c_ohm, d)))
        .collect();
    for p in &r.sweep {
        eprintln!(
            "R_c {:.2} MOhm: D {:.4}, delay {:?}, response {:.2}",
            p.r_c_ohm / 1e6,
            p.d,
            p.delay_s,
            p.response_fraction
        );
    }
    assert!(firing.len() >= 3, "fires at too few resistors: {firing:?}");
    for w in firing.windows(2) {
        assert!(w[1].1 > w[0].1, "delay must grow with R_c: {w:?}");
    }
    // Firing points come first, then failures: no firing again after the first failure.
    let first_fail = r
        .sweep
        .iter()
        .position(|p| !p.fires)
        .expect("a failure point inside 0.5-10 MOhm");
    assert!(r.sweep[first_fail..].iter().all(|p| !p.fires));
    let r_max = r.r_c_max_firing_ohm.expect("bisected failure point");
    assert!(r_max >= r.sweep[first_fail - 1].r_c_ohm && r_max < r.sweep[first_fail].r_c_ohm);
    // The delay is a fraction of a period (a driven spike, not the next cycle's).
    assert!(
        firing
            .iter()
            .all(|(_, d)| *d > 0.0 && *d < 0.5 * r.period_s)
    );
}

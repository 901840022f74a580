//! Cross-check with ngspice (`ngspice -b` on undulate's netlist): periods within 2% and waveforms
//! that agree after aligning the first spike. Skips when ngspice is absent, unless
//! UNDULATE_REQUIRE_EXTERNAL=1 (CI), where it fails.

use undulate_circuit::netlist::{Transient, ngspice_path, run_ngspice};
use undulate_circuit::network::{CircuitNetwork, StageKind};
use undulate_circuit::signal;
use undulate_circuit::system::{CircuitSystem, solve};
use undulate_core::model::{CircuitConfig, CircuitScale};
use undulate_core::solver::{CrateIntegrator, TimeGrid};

fn have_ngspice() -> bool {
    if ngspice_path().is_some() {
        return true;
    }
    crate::external::missing("ngspice", "not on PATH; apt-get install ngspice");
    false
}

fn cross_check(net: &CircuitNetwork, t_stop: f64) {
    let sys = CircuitSystem::new(net);
    let mut y0 = sys.rest();
    y0[0] += 0.5;
    let samples = 8001;
    let ours = solve(
        net,
        &y0,
        &TimeGrid::new(0.0, t_stop, samples),
        &CircuitSystem::settings(),
        &CrateIntegrator,
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let sp = run_ngspice(
        net,
        &Transient {
            t_stop,
            samples,
            y0,
            data_file: String::new(),
        },
        dir.path(),
    )
    .unwrap();
    assert_eq!(sp.columns.len(), net.units.len());
    let from = 0.3 * t_stop;
    for k in 0..net.units.len() {
        let i0 = ours.t.partition_point(|&t| t < from);
        let j0 = sp.t.partition_point(|&t| t < from);
        let pa = signal::period(&ours.t[i0..], &ours.v[k][i0..]).unwrap();
        let pb = signal::period(&sp.t[j0..], &sp.columns[k][j0..]).unwrap();
        let rel = (pb.period_s / pa.period_s - 1.0).abs();
        eprintln!(
            "unit {}: period undulate {:.6e} s, ngspice {:.6e} s, differ by {:.3}%",
            net.units[k].name,
            pa.period_s,
            pb.period_s,
            100.0 * rel
        );
        assert!(rel < 0.02, "periods differ by {:.3}%", 100.0 * rel);
        // Align on the first upward crossing after `from`, then compare over two periods.
        let rms = signal::aligned_rms_difference(
            &ours.t[i0..],
            &ours.v[k][i0..],
            &sp.t[j0..],
            &sp.columns[k][j0..],
            pa.period_s,
            2.0,
        )
        .expect("both traces cross and cover two periods");
        eprintln!(
            "unit {}: aligned waveform RMS difference {:.4} V (swing {:.2} V)",
            net.units[k].name, rms, pa.amplitude
        );
        // The waveforms jump by ~19 V in microseconds; after alignment what remains is the period
        // difference accumulated over two cycles at those jumps.
        assert!(
            rms < 0.02 * pa.amplitude,
            "aligned waveforms differ by {rms} V RMS"
        );
    }
}

#[test]
fn single_neuron_matches_ngspice() {
    if !have_ngspice() {
        return;
    }
    let mut net = CircuitNetwork::empty(&CircuitConfig::default());
    net.add_unit("N", 0.0);
    cross_check(&net, 0.04);
}

#[test]
fn diode_coupled_pair_matches_ngspice() {
    if !have_ngspice() {
        return;
    }
    let cfg = CircuitConfig {
        scale: CircuitScale::Breadboard,
        ..Default::default()
    };
    let mut net = CircuitNetwork::empty(&cfg);
    net.add_unit("V0", 0.0);
    net.add_unit("V1", -3.2);
    net.add_stage(0, 1, StageKind::Excitatory, 1.5e6);
    cross_check(&net, 4.0);
}

#[test]
fn inhibitory_head_pair_matches_ngspice() {
    if !have_ngspice() {
        return;
    }
    let mut net = CircuitNetwork::empty(&CircuitConfig::default());
    net.add_unit("V0", 0.0);
    net.add_unit("D0", 0.0);
    net.add_stage(0, 1, StageKind::Inhibitory, 7.33e3);
    net.add_stage(1, 0, StageKind::Inhibitory, 7.33e3);
    cross_check(&net, 0.04);
}

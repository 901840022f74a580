//! `undulate circuit netlist` run through `ngspice -b` agrees with undulate's own circuit solve of
//! the same model: periods within 2%, waveforms after alignment. Skips without ngspice unless
//! UNDULATE_REQUIRE_EXTERNAL=1 (CI), where it fails.

use crate::external;
use crate::support::undulate;
use std::process::Command;
use undulate_circuit::netlist::{model_transient, ngspice_path, parse_wrdata};
use undulate_circuit::network::CircuitNetwork;
use undulate_circuit::signal;
use undulate_circuit::system::{CircuitSystem, solve};
use undulate_core::Model;
use undulate_core::solver::{CrateIntegrator, TimeGrid};

#[test]
fn netlist_of_a_chain_runs_in_ngspice_and_matches() {
    let Some(ngspice) = ngspice_path() else {
        external::missing("ngspice", "not on PATH; apt-get install ngspice");
        return;
    };
    let sets = [
        "network.pairs=2",
        "circuit.t_stop=0.06",
        "circuit.samples=6001",
    ];
    let dir = tempfile::tempdir().unwrap();
    let cir = dir.path().join("chain.cir");
    let mut cmd = undulate();
    cmd.args(["circuit", "netlist", "-o"]).arg(&cir);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(ngspice)
        .arg("-b")
        .arg("chain.cir")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "ngspice: {}",
        String::from_utf8_lossy(&run.stdout)
    );
    let data_path = dir.path().join("undulate_circuit.data");
    let sp = parse_wrdata(
        &std::fs::read_to_string(&data_path).unwrap(),
        &data_path.display().to_string(),
    )
    .unwrap();

    let model = Model::load(None, &sets).unwrap();
    let net = CircuitNetwork::from_model(&model).unwrap();
    let tr = model_transient(&net, &model, "unused");
    let ours = solve(
        &net,
        &tr.y0,
        &TimeGrid::new(0.0, tr.t_stop, tr.samples),
        &CircuitSystem::settings(),
        &CrateIntegrator,
    )
    .unwrap();
    assert_eq!(sp.names, ["v(v_v0)", "v(v_d0)", "v(v_v1)", "v(v_d1)"]);
    let from = 0.3 * tr.t_stop;
    let i0 = ours.t.partition_point(|&t| t < from);
    let j0 = sp.t.partition_point(|&t| t < from);
    for k in 0..4 {
        let pa = signal::period(&ours.t[i0..], &ours.v[k][i0..]).unwrap();
        let pb = signal::period(&sp.t[j0..], &sp.columns[k][j0..]).unwrap();
        let rel = (pb.period_s / pa.period_s - 1.0).abs();
        // Every neuron of the chain fires: the body pair follows the head through the gap junctions.
        assert!(
            pa.amplitude > 15.0,
            "{}: swing {}",
            sp.names[k],
            pa.amplitude
        );
        assert!(
            rel < 0.02,
            "{}: periods {} vs {} s",
            sp.names[k],
            pa.period_s,
            pb.period_s
        );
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
            "{}: period {:.6e} s vs ngspice {:.6e} s ({:.3}%), aligned RMS {:.4} V",
            sp.names[k],
            pa.period_s,
            pb.period_s,
            100.0 * rel,
            rms
        );
        assert!(
            rms < 0.02 * pa.amplitude,
            "{}: aligned waveforms differ by {rms} V RMS",
            sp.names[k]
        );
    }
}

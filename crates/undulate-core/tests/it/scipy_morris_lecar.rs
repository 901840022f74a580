//! The Morris-Lecar neuron (docs/model.md) against an independent SciPy integration
//! (`scipy_morris_lecar.py`: the equations written out from the docs, solve_ivp's DOP853 at
//! rtol = atol = 1e-10). Skipped with a note when python3 with SciPy is absent, unless
//! UNDULATE_REQUIRE_EXTERNAL=1.

use std::io::Write;
use std::process::{Command, Stdio};
use undulate_core::coupling::Rectification;
use undulate_core::network::Network;
use undulate_core::{Model, simulate};

/// The reference script's output for `spec`, or `None` (with a note) where SciPy is missing.
fn scipy(spec: &str) -> Option<String> {
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/scipy_morris_lecar.py");
    let run = || -> Result<String, String> {
        let mut child = Command::new("python3")
            .arg(&script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("python3: {e}"))?;
        child
            .stdin
            .take()
            .expect("piped")
            .write_all(spec.as_bytes())
            .map_err(|e| e.to_string())?;
        let out = child.wait_with_output().map_err(|e| e.to_string())?;
        if out.status.success() {
            Ok(String::from_utf8_lossy(&out.stdout).into_owned())
        } else {
            Err(String::from_utf8_lossy(&out.stderr).into_owned())
        }
    };
    match run() {
        Ok(s) => Some(s),
        Err(why) => {
            // Only a missing interpreter or module is a reason to skip; anything else is a failure.
            let missing = why.contains("python3:") || why.contains("No module named");
            assert!(missing, "the SciPy reference failed: {why}");
            crate::external::missing("python3 with scipy", why.lines().last().unwrap_or(""));
            None
        }
    }
}

/// The reference script's input for `net` from `y0` on `model`'s grid.
fn spec(mode: &str, net: &Network, y0: &[(f64, f64)], model: &Model) -> String {
    let neurons: Vec<String> = net
        .neurons
        .iter()
        .map(|n| {
            let q = n.params.morris_lecar();
            let keys = undulate_core::neuron::MorrisLecarParams::KEYS;
            let fields: Vec<String> = keys
                .iter()
                .zip(q.values())
                .map(|(k, x)| format!("\"{k}\": {x:?}"))
                .chain([format!("\"drive\": {:?}", n.drive)])
                .collect();
            format!("{{{}}}", fields.join(", "))
        })
        .collect();
    let edges: Vec<String> = net
        .edges
        .iter()
        .map(|e| {
            format!(
                "{{\"from\": {}, \"to\": {}, \"d\": {:?}, \"rectified\": {}}}",
                e.from,
                e.to,
                e.strength,
                e.rectification == Rectification::Rectified
            )
        })
        .collect();
    let y0: Vec<String> = y0.iter().map(|(v, w)| format!("[{v:?}, {w:?}]")).collect();
    let s = &model.simulation;
    format!(
        "{{\"mode\": \"{mode}\", \"neurons\": [{}], \"edges\": [{}], \"y0\": [{}], \"t\": [{:?}, {:?}, {}]}}",
        neurons.join(", "),
        edges.join(", "),
        y0.join(", "),
        s.t_start,
        s.t_end,
        s.samples
    )
}

/// A three-pair chain of Morris-Lecar neurons: an oscillating head pair with mutual inhibition,
/// excitable body neurons driven down each side by rectified gap junctions, a plain coupling
/// across, a drive and a body class with its own parameters.
const CHAIN: &str = r#"
[simulation]
t_end = 400.0
samples = 401
[solver]
rtol = 1e-10
atol = 1e-10
[network]
pairs = 3
[[network.edges]]
from = "V2"
to = "D1"
D = 0.004
rectified = false
[coupling]
head_inhibition = -0.02
gap = 0.03
drive = 0.1
[neurons.head]
model = "morris_lecar"
[neurons.body]
model = "morris_lecar"
[neurons.body.morris_lecar]
i_app = 80.0
g_ca = 4.2
phi = 0.05
[initial]
V0 = [-20.0, 0.1]
D0 = [10.0, 0.3]
"#;

/// The chain's trajectory against SciPy's: within 5e-5 mV on every sample, w scaled by 100 (both
/// integrate at rtol 1e-10; the potentials swing over about 90 mV). Measured: 8.3e-6 (native
/// DOP853) and 8.0e-6 (native DOPRI5), on the upstrokes of spikes.
#[test]
fn a_morris_lecar_network_matches_scipy() {
    for method in ["dop853", "dopri5"] {
        let sets = [format!("solver.method={method}")];
        let model = Model::from_toml_str(CHAIN, "chain.toml", &sets).unwrap();
        let run = simulate(&model).unwrap();
        let net = &run.network;
        let y0 = net.initial_states(&model);
        let Some(out) = scipy(&spec("trajectory", net, &y0, &model)) else {
            return;
        };
        let rows: Vec<Vec<f64>> = out
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), model.simulation.samples);
        let traj = &run.trajectory;
        let mut worst = (0.0f64, 0.0, String::new());
        for (j, row) in rows.iter().enumerate() {
            assert_eq!(traj.t[j], row[0]);
            for k in 0..net.neurons.len() {
                for (c, ours) in [(1 + 2 * k, traj.v(k)[j]), (2 + 2 * k, traj.w(k)[j])] {
                    let scale = if c % 2 == 1 { 1.0 } else { 100.0 };
                    let d = (ours - row[c]).abs() * scale;
                    if d > worst.0 {
                        worst = (d, row[0], format!("{} col {c}", net.neurons[k].name));
                    }
                }
            }
        }
        eprintln!(
            "{method}: worst deviation {:.3e} mV at t = {} ({})",
            worst.0, worst.1, worst.2
        );
        // The neurons really fire: the body's last pair is reached.
        let last = traj.v(net.neurons.len() - 1);
        assert!(last.iter().any(|&v| v > 0.0), "the wave reaches the tail");
        assert!(worst.0 < 5e-5, "{method}: worst deviation {worst:?}");
    }
}

/// The known answer: an isolated neuron at Rinzel and Ermentrout's parameters (I_app = 100)
/// oscillates with SciPy's period (85.29 ms; docs/model.md), to 1e-6 relative.
#[test]
fn an_isolated_morris_lecar_neuron_has_scipys_period() {
    let toml = r#"
[simulation]
t_end = 3000.0
samples = 30001
[solver]
rtol = 1e-10
atol = 1e-10
[network]
topology = "custom"
[[network.neurons]]
name = "N0"
class = "body"
[neurons.body]
model = "morris_lecar"
[initial]
N0 = [-20.0, 0.1]
"#;
    let model = Model::from_toml_str(toml, "one.toml", &[] as &[&str]).unwrap();
    let run = simulate(&model).unwrap();
    let (t, v) = (&run.trajectory.t, run.trajectory.v(0));
    // Upward crossings of 0 mV, linearly interpolated: the interpolation error is the same on
    // every cycle of the limit cycle, so differences of crossing times are exact to far below
    // the tolerance.
    let ups: Vec<f64> = (1..v.len())
        .filter(|&j| v[j - 1] < 0.0 && v[j] >= 0.0)
        .map(|j| t[j - 1] + (t[j] - t[j - 1]) * (-v[j - 1]) / (v[j] - v[j - 1]))
        .collect();
    assert!(ups.len() > 20, "{} crossings", ups.len());
    let late = &ups[ups.len() / 2..];
    let ours = (late[late.len() - 1] - late[0]) / (late.len() - 1) as f64;
    assert!((ours - 85.29).abs() < 0.01, "period {ours} ms");
    let net = &run.network;
    let Some(out) = scipy(&spec("period", net, &net.initial_states(&model), &model)) else {
        return;
    };
    let reference: f64 = out.trim().parse().unwrap();
    eprintln!("period: ours {ours} ms, SciPy {reference} ms");
    assert!(
        ((ours - reference) / reference).abs() < 1e-6,
        "period {ours} vs SciPy {reference}"
    );
}

//! The same model gives the same bits on every machine: fingerprints of trajectories, an elastic
//! body, metrics and sweep rows, recorded once and checked wherever the tests run.
//!
//! The other bit-identity tests compare the instruction-set paths of one CPU with each other.
//! These compare against fixed numbers, so that they also hold across architectures (x86-64 and
//! aarch64, where CI runs this crate's tests under qemu-user, `ci/aarch64.sh`) and across libm
//! implementations: a change in the last bit of any sample, any metric or any row changes a
//! fingerprint.
//!
//! Each fingerprint is FNV-1a ([`undulate_core::fingerprint::fnv1a_hex`]) over the little-endian
//! bytes of the values, in order. A deliberate change of the numbers (a new integrator step, a
//! corrected formula) updates the constants here, and says so in its commit; nothing else may.

use undulate_analysis::wave::{WaveMetrics, WaveOptions};
use undulate_core::fingerprint::fnv1a_hex;
use undulate_core::{Model, simulate};
use undulate_sweep::{runner, spec::Spec, table::Cell};

fn bits(values: impl IntoIterator<Item = f64>) -> String {
    fnv1a_hex(values.into_iter().flat_map(|x| x.to_bits().to_le_bytes()))
}

/// Fingerprints of a run's times and states (every `v`, then every `w`, of each sample), and of
/// its wave metrics (numeric cells in order).
fn run_fingerprints(sets: &[&str]) -> (String, String) {
    let model = Model::load(None, sets).expect("valid model");
    let run = simulate(&model).expect("solves");
    let tr = &run.trajectory;
    let n = tr.neurons();
    let states = tr.t.iter().copied().chain(
        (0..n)
            .flat_map(|k| tr.v(k).iter().copied())
            .chain((0..n).flat_map(|k| tr.w(k).iter().copied())),
    );
    let metrics = WaveMetrics::from_run(
        &run.trajectory,
        &run.network,
        &model.muscles,
        &WaveOptions::default(),
    );
    let cells = undulate_sweep::metrics::cells(&metrics);
    (bits(states), bits(numbers(&cells)))
}

fn numbers(row: &[(String, Cell)]) -> Vec<f64> {
    row.iter().filter_map(|(_, c)| c.as_f64()).collect()
}

fn sweep_fingerprint(text: &str) -> String {
    let spec = Spec::parse(text, "bits.toml", None).expect("valid spec");
    let n = spec.total_runs();
    let rows = runner::compute_rows(&spec, &(0..n).collect::<Vec<_>>());
    bits(rows.iter().flat_map(|r| numbers(r)))
}

/// Prints every fingerprint before asserting, so that one run shows all that differ.
fn check(cases: &[(&str, String, &str)]) {
    let mut wrong = Vec::new();
    for (what, got, want) in cases {
        eprintln!("{what}: {got}");
        if got != want {
            wrong.push(format!("{what}: {got}, recorded {want}"));
        }
    }
    assert!(
        wrong.is_empty(),
        "fingerprints differ on {} ({}):\n{}",
        std::env::consts::ARCH,
        undulate_core::isa::Isa::detect().name(),
        wrong.join("\n")
    );
}

#[test]
fn single_runs_and_their_metrics_have_the_recorded_bits() {
    let short = "simulation.t_end=600";
    let (dop853, dop853_m) = run_fingerprints(&[short, "coupling.gap=0.07"]);
    // Pinned to the whole-system path, whichever `solver.path = "auto"` picks.
    let (dopri5, dopri5_m) =
        run_fingerprints(&[short, "solver.method=dopri5", "solver.path=whole"]);
    let (cascade, cascade_m) =
        run_fingerprints(&[short, "solver.method=dopri5", "solver.path=cascade"]);
    let (keener, keener_m) = run_fingerprints(&[
        short,
        "neurons.head.model=keener",
        "neurons.body.model=keener",
    ]);
    check(&[
        ("DOP853 trajectory", dop853, "324351ed3a4c03b7"),
        ("DOP853 metrics", dop853_m, "f1fdbae422f4dc15"),
        ("DOPRI5 trajectory", dopri5, "b5dc382af3ea960d"),
        ("DOPRI5 metrics", dopri5_m, "dddd41f230b1c10e"),
        ("DOPRI5 cascade trajectory", cascade, "7ba22befaaae6686"),
        ("DOPRI5 cascade metrics", cascade_m, "a3f4e37a45edec37"),
        ("Keener trajectory", keener, "47f20e88ac748d64"),
        ("Keener metrics", keener_m, "61e89874ffe89842"),
    ]);
}

#[test]
fn ensemble_and_noisy_sweeps_have_the_recorded_bits() {
    // The lane ensemble (two groups of lanes and a remainder), with a lesion.
    let ensemble = sweep_fingerprint(
        "seed = 3\nset = [\"simulation.t_end=600\"]\n\
         [parameters]\n\"coupling.gap\" = { from = 0.0, to = 0.1, step = 0.01 }\n\
         [[lesions]]\nname = \"cut_below_6\"\nremove_gap_below = 6\n",
    );
    // The stochastic integrator: seeded normal deviates through its own transcendental functions.
    let noisy = sweep_fingerprint(
        "seed = 5\nset = [\"simulation.t_end=300\"]\n\
         [parameters]\n\"coupling.gap\" = [0.05, 0.07]\n\
         [noise]\nstrength = 0.01\nreplicates = 2\n",
    );
    check(&[
        ("ensemble sweep rows", ensemble, "a87f59530ef86dcf"),
        ("noisy sweep rows", noisy, "c87662fc71ac6384"),
    ]);
}

/// The fingerprint of an elastic closed loop's body: every sample's activations, head position
/// and segment angles (the rod's sines and cosines come from libm).
fn body_fingerprint(sets: &[&str]) -> String {
    let model = Model::load(None, sets).expect("valid model");
    let sim = undulate_body::simulate(&model).expect("solves");
    let body = sim.body.expect("an elastic body");
    bits((0..body.times().len()).flat_map(|i| body.state(i).to_vec()))
}

#[test]
fn elastic_closed_loops_have_the_recorded_bits() {
    let elastic = ["simulation.t_end=200", "body.mechanics=elastic"];
    let agar = body_fingerprint(&[elastic[0], elastic[1], "environment.medium=1"]);
    let water = body_fingerprint(&[elastic[0], elastic[1], "environment.medium=0"]);
    let coupled = body_fingerprint(&[
        elastic[0],
        elastic[1],
        "environment.medium=1",
        "solver.path=whole",
    ]);
    check(&[
        (
            "elastic body on agar (rod downstream)",
            agar,
            "724932037be6fba4",
        ),
        (
            "elastic body in water (rod downstream)",
            water,
            "21c5ff8a00c67ddf",
        ),
        (
            "elastic body on agar (coupled)",
            coupled,
            "56d92c2862f2dda3",
        ),
    ]);
}

//! The fit recovers parameters that undulate itself was run with, from noisy synthetic data;
//! it is reproducible from its seed and a resumed fit ends where an uninterrupted one does; the
//! circuit fit reproduces the oscilloscope recording's period and lag.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use undulate_fit::spec::FitSpec;
use undulate_fit::{FitRecord, Options, Summary, run};

/// A standard normal deviate from a counter, reproducible (splitmix64, Box-Muller).
fn normal(k: u64) -> f64 {
    let a = undulate_sweep::spec::splitmix64(2 * k + 1);
    let b = undulate_sweep::spec::splitmix64(2 * k + 2);
    let u1 = ((a >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = ((b >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The short, one-pair model the synthetic fits run.
const BASE: [&str; 3] = [
    "network.pairs=1",
    "simulation.t_end=160",
    "simulation.samples=1601",
];

/// Simulates the model with `truth` set, and writes `columns` every `every` samples with
/// Gaussian noise of standard deviation `sigma` into `dir/data.csv`. The data are made by the
/// integrator the fit evaluates with (the ensemble's DOPRI5), so that the tests measure the
/// recovery of the parameters, not the integrators' agreement: DOPRI5 and `simulate`'s DOP853
/// differ within the tolerance (rtol 1e-6), which the two-parameter trace resolves (data from
/// DOP853 put the fitted epsilon 2.3 of its uncertainties, 6e-4 relative, from the truth).
fn synthetic(dir: &Path, truth: &[(&str, f64)], columns: &[&str], sigma: f64, every: usize) {
    use undulate_core::solver::ensemble::{EnsembleSolver, Member};
    let sets: Vec<String> = BASE
        .iter()
        .map(|s| s.to_string())
        .chain(truth.iter().map(|(k, v)| format!("{k}={v}")))
        .collect();
    let model = undulate_core::Model::load(None, &sets).unwrap();
    let net = undulate_core::Network::from_model(&model).unwrap();
    let member = Member::new(&net, &net.initial_states(&model));
    let solver = EnsembleSolver::new(
        member.structure.clone(),
        undulate_core::grid_of(&model),
        model.solver.rtol,
        model.solver.atol,
    );
    let samples = solver.solve_all(&[member]).pop().unwrap().unwrap();
    let tr = &undulate_core::Trajectory::from_samples(&net, &samples);
    let mut out = String::from("t");
    for c in columns {
        write!(out, ",{c}").unwrap();
    }
    out.push('\n');
    let mut k = 0;
    for i in (0..tr.t.len()).step_by(every) {
        write!(out, "{}", tr.t[i]).unwrap();
        for c in columns {
            write!(out, ",{}", tr.column(c).unwrap()[i] + sigma * normal(k)).unwrap();
            k += 1;
        }
        out.push('\n');
    }
    std::fs::write(dir.join("data.csv"), out).unwrap();
}

fn spec_text(free: &[(&str, f64, f64)], columns: &[&str], sigma: f64, budget: &str) -> String {
    let mut s = format!(
        "set = [{}]\nseed = 7\n",
        BASE.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for (k, lo, hi) in free {
        writeln!(s, "[[free]]\nkey = {k:?}\nmin = {lo}\nmax = {hi}").unwrap();
    }
    for c in columns {
        writeln!(
            s,
            "[[target]]\ntrace = \"data.csv\"\ncolumn = {c:?}\nchannel = {c:?}\nuncertainty = {sigma}"
        )
        .unwrap();
    }
    s + budget
}

fn fit(dir: &Path, text: &str, out: &str) -> FitRecord {
    std::fs::write(dir.join("spec.toml"), text).unwrap();
    let spec = FitSpec::load(&dir.join("spec.toml")).unwrap();
    match run(&spec, &Options::new(dir.join(out))).unwrap() {
        Summary::Done { record, .. } => *record,
        s => panic!("{s:?}"),
    }
}

fn assert_recovered(rec: &FitRecord, truth: &[(&str, f64)]) {
    eprintln!(
        "chi2 {} (start {}), dof {}, {:?}, {} generations",
        rec.objective,
        rec.start_objective,
        rec.degrees_of_freedom,
        rec.optimizer.termination,
        rec.optimizer.generations
    );
    for (i, p) in rec.parameters.iter().enumerate() {
        eprintln!(
            "  {} = {} +- {:?} (Hessian {:?})",
            p.key,
            p.value,
            p.uncertainty,
            rec.covariance_hessian.as_ref().map(|c| c[i][i].sqrt())
        );
    }
    for (p, (k, v)) in rec.parameters.iter().zip(truth) {
        assert_eq!(&p.key, k);
        let u = p
            .uncertainty
            .unwrap_or_else(|| panic!("{k}: no uncertainty: {rec:?}"));
        assert!(u > 0.0 && u < 0.05 * v.abs(), "{k}: uncertainty {u}");
        // Inside the reported uncertainty: within two standard uncertainties (95%).
        assert!(
            (p.value - v).abs() < 2.0 * u,
            "{k}: fitted {} +- {u}, true {v}",
            p.value
        );
    }
    let dof = rec.degrees_of_freedom as f64;
    let red = rec.objective / dof;
    assert!(
        red > 0.8 && red < 1.2,
        "chi2/dof {red}: noise of the stated size"
    );
}

#[test]
fn two_parameters_from_a_noisy_trace() {
    let dir = tempfile::tempdir().unwrap();
    let truth = [
        ("neurons.head.epsilon", 0.09),
        ("coupling.head_inhibition", -0.23),
    ];
    synthetic(dir.path(), &truth, &["V0_v"], 0.05, 8);
    let text = spec_text(
        &[
            ("neurons.head.epsilon", 0.07, 0.1),
            ("coupling.head_inhibition", -0.3, -0.15),
        ],
        &["V0_v"],
        0.05,
        "[optimizer]\ngenerations = 150\npopulation = 16\n",
    );
    let rec = fit(dir.path(), &text, "out");
    assert_recovered(&rec, &truth);
    // The outputs: the record, the fitted model (a valid model file) and the figure.
    let out = dir.path().join("out");
    let model = std::fs::read_to_string(out.join("model.toml")).unwrap();
    let m = undulate_core::Model::from_toml_str(&model, "model.toml", &[] as &[&str]).unwrap();
    assert_eq!(m.neurons["head"].epsilon, rec.parameters[0].value);
    assert!(std::fs::metadata(out.join("fit.png")).unwrap().len() > 10_000);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(json["parameters"][1]["key"], "coupling.head_inhibition");
    assert_eq!(json["optimizer"]["seed"], 7);
}

#[test]
fn four_parameters_from_two_noisy_traces() {
    let dir = tempfile::tempdir().unwrap();
    let truth = [
        ("neurons.head.epsilon", 0.085),
        ("neurons.head.gamma", 0.84),
        ("neurons.head.alpha", 0.44),
        ("coupling.head_inhibition", -0.22),
    ];
    synthetic(dir.path(), &truth, &["V0_v", "D0_v"], 0.05, 8);
    let text = spec_text(
        &[
            ("neurons.head.epsilon", 0.07, 0.1),
            ("neurons.head.gamma", 0.7, 0.9),
            ("neurons.head.alpha", 0.4, 0.5),
            ("coupling.head_inhibition", -0.3, -0.15),
        ],
        &["V0_v", "D0_v"],
        0.05,
        "[optimizer]\ngenerations = 200\npopulation = 16\n",
    );
    let t0 = std::time::Instant::now();
    let rec = fit(dir.path(), &text, "out");
    eprintln!(
        "four-parameter fit: {:.2} s, {} generations, {} evaluations",
        t0.elapsed().as_secs_f64(),
        rec.optimizer.generations,
        rec.optimizer.evaluations
    );
    assert_recovered(&rec, &truth);
}

#[test]
fn the_same_seed_gives_the_same_files_and_a_resumed_fit_ends_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let truth = [
        ("neurons.head.epsilon", 0.09),
        ("coupling.head_inhibition", -0.23),
    ];
    synthetic(dir.path(), &truth, &["V0_v"], 0.05, 16);
    let text = spec_text(
        &[
            ("neurons.head.epsilon", 0.07, 0.1),
            ("coupling.head_inhibition", -0.3, -0.15),
        ],
        &["V0_v"],
        0.05,
        "[optimizer]\ngenerations = 12\npopulation = 6\n",
    );
    std::fs::write(dir.path().join("spec.toml"), &text).unwrap();
    let spec = FitSpec::load(&dir.path().join("spec.toml")).unwrap();
    let files = ["fit.json", "model.toml", "fit.png", "fit.checkpoint.json"];
    let read = |d: &PathBuf| -> Vec<Vec<u8>> {
        files
            .iter()
            .map(|f| std::fs::read(d.join(f)).unwrap())
            .collect()
    };
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    run(&spec, &Options::new(a.clone())).unwrap();
    // On one thread, the same files as on all of them.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&spec, &Options::new(b.clone())).unwrap());
    assert!(read(&a) == read(&b), "two runs with one seed differ");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("fit.json")).unwrap()).unwrap();
    assert_eq!(
        json["optimizer"]["integrator"],
        "undulate ensemble dopri5 x8"
    );

    // Interrupted after 4 generations, then resumed.
    let c = dir.path().join("c");
    let mut o = Options::new(c.clone());
    o.stop_after = Some(4);
    match run(&spec, &o).unwrap() {
        Summary::Stopped { generations, .. } => assert_eq!(generations, 4),
        s => panic!("{s:?}"),
    }
    assert!(!c.join("fit.json").exists());
    o.stop_after = None;
    o.resume = true;
    match run(&spec, &o).unwrap() {
        Summary::Done { reused, .. } => assert!(reused >= 4 * 6, "reused {reused}"),
        s => panic!("{s:?}"),
    }
    assert!(read(&a) == read(&c), "the resumed fit differs");

    // Another seed searches differently.
    let other = FitSpec::parse(
        &text.replace("seed = 7", "seed = 8"),
        "s.toml",
        Some(dir.path()),
    )
    .unwrap();
    let d = dir.path().join("d");
    run(&other, &Options::new(d.clone())).unwrap();
    assert!(std::fs::read(d.join(CHECK)).unwrap() != std::fs::read(a.join(CHECK)).unwrap());
    // A checkpoint of another spec is refused.
    let mut o = Options::new(a.clone());
    o.resume = true;
    let e = run(&other, &o).unwrap_err().to_string();
    assert!(e.contains("another spec"), "{e}");
}

const CHECK: &str = undulate_fit::CHECKPOINT;

#[test]
fn a_batch_runs_in_ensembles_with_the_bits_of_each_candidate_alone() {
    use undulate_fit::eval::{Prediction, evaluate, evaluate_many, integrator_of, model_at};
    let dir = tempfile::tempdir().unwrap();
    let truth = [
        ("neurons.head.epsilon", 0.09),
        ("coupling.head_inhibition", -0.23),
    ];
    synthetic(dir.path(), &truth, &["V0_v"], 0.05, 16);
    let free = [
        ("neurons.head.epsilon", 0.07, 0.1),
        ("coupling.head_inhibition", -0.3, -0.15),
    ];
    let text = spec_text(&free, &["V0_v"], 0.05, "");
    let spec = FitSpec::parse(&text, "s.toml", Some(dir.path())).unwrap();
    // Eleven candidates: an ensemble of eight and one of three.
    let xs: Vec<Vec<f64>> = (0..11)
        .map(|k| vec![0.07 + 0.0025 * k as f64, -0.3 + 0.012 * k as f64])
        .collect();
    let batch = evaluate_many(&spec, &xs);
    for (x, b) in xs.iter().zip(&batch) {
        let alone = evaluate(&spec, x).unwrap();
        assert_eq!(alone.chi2.to_bits(), b.as_ref().unwrap().chi2.to_bits());
    }
    let model = model_at(&spec, &xs[0]).unwrap();
    assert_eq!(integrator_of(&spec, &model), "undulate ensemble dopri5 x8");
    // A model the ensemble does not take runs alone with its own integrator; the two agree
    // within what rtol 1e-6 allows over 160 time units of spikes (3e-3 here, against the trace's
    // noise of 0.05).
    let single = FitSpec::parse(
        &text.replace("set = [", "set = [\"solver.backend=crate\", "),
        "s.toml",
        Some(dir.path()),
    )
    .unwrap();
    let model = model_at(&single, &xs[0]).unwrap();
    assert!(integrator_of(&single, &model).starts_with("differential-equations"));
    let (a, b) = (
        evaluate(&single, &xs[0]).unwrap(),
        batch[0].as_ref().unwrap(),
    );
    match (&a.predictions[0], &b.predictions[0]) {
        (Prediction::Trace(p), Prediction::Trace(q)) => {
            let worst = p
                .iter()
                .zip(q)
                .map(|(u, v)| (u - v).abs())
                .fold(0.0, f64::max);
            assert!(worst > 0.0 && worst < 1e-2, "{worst}");
        }
        _ => panic!("trace predictions"),
    }
}

#[test]
fn a_trace_of_no_model_column_is_refused_at_its_channel_key() {
    let text = spec_text(&[("neurons.head.epsilon", 0.07, 0.1)], &["V0_vv"], 0.05, "");
    let e = FitSpec::parse(&text, "spec.toml", None).unwrap_err();
    assert_eq!(e.key, "target[0].channel", "{e}");
    assert_eq!(
        e.to_string(),
        "spec.toml: target[0]: channel = \"V0_vv\": not a column of the model's trajectory \
         (did you mean `V0_v`?)"
    );
}

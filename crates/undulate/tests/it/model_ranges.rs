//! Every numeric model key at its extremes: `model check` and `simulate` agree (a value the
//! check refuses, `simulate` refuses with the same line; a value it accepts, `simulate` runs
//! within the budget, to its end or to a one-line solver error), and nothing panics. The keys
//! and their ranges come from the library (`undulate_core::model::ranges`), so a new key is
//! tested as soon as it has a range. The runs are short (20 time units, 201 samples).

use crate::support::undulate;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};
use undulate_core::model::ranges::{Range, all_ranges};

/// The most a run may take here, on a loaded machine; the short runs take a fraction of it.
const BUDGET: Duration = Duration::from_secs(60);

struct Outcome {
    ok: bool,
    stderr: String,
    took: Duration,
}

fn run(args: &[String]) -> Outcome {
    let mut child = undulate()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > BUDGET {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("past the budget of {BUDGET:?}: undulate {}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = child.wait_with_output().unwrap();
    Outcome {
        ok: out.status.success(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        took: start.elapsed(),
    }
}

/// A model file in which the generic key exists, and the `--set` for `value` (`None` where the
/// value is written into the file: array entries cannot be set one by one).
fn place(generic: &str, value: &str, dir: &Path, n: usize) -> (PathBuf, Option<String>) {
    let custom = |drive: &str, pair: &str, d: &str| {
        format!(
            "[network]\ntopology = \"custom\"\n\
             [[network.neurons]]\nname = \"V0\"\nclass = \"head\"\ndrive = {drive}\npair = {pair}\n\
             [[network.neurons]]\nname = \"D0\"\nclass = \"head\"\npair = 0\n\
             [[network.edges]]\nfrom = \"V0\"\nto = \"D0\"\nD = {d}\n\
             [[network.edges]]\nfrom = \"D0\"\nto = \"V0\"\nD = -0.2\n\
             [initial]\nV0 = [1.0, -0.49]\nD0 = [1.0, -0.51]\n"
        )
    };
    let ml = "[neurons.head]\nmodel = \"morris_lecar\"\n[neurons.body]\nmodel = \"morris_lecar\"\n";
    let elastic = "[body]\nmechanics = \"elastic\"\n[proprioception]\ngain = 0.1\n";
    let (text, set) = match generic {
        "network.neurons.*.drive" => (custom(value, "0", "-0.2"), None),
        "network.neurons.*.pair" => (custom("0.0", value, "-0.2"), None),
        "network.edges.*.D" => (custom("0.0", "0", value), None),
        "initial.*" => (String::new(), Some(format!("initial.V0=[{value}, -0.49]"))),
        g => {
            let text = if g.contains(".morris_lecar.") {
                ml
            } else if g.starts_with("body.")
                || g.starts_with("proprioception.")
                || g.starts_with("environment.")
            {
                elastic
            } else {
                ""
            };
            let key = g.replacen("neurons.*.", "neurons.head.", 1);
            (text.to_string(), Some(format!("{key}={value}")))
        }
    };
    let path = dir.join(format!("case{n}.toml"));
    std::fs::write(&path, text).unwrap();
    (path, set)
}

/// The values tried: both bounds, just outside both, the middle, and the extremes of f64.
fn values(r: &Range, integer: bool) -> Vec<String> {
    let mut v: Vec<f64> = vec![r.max, 1e308, -1e308, 1e20, 5e-324, 0.0, -1.0];
    if !r.min_open {
        v.push(r.min);
    } else {
        v.push(r.min + (r.max.min(1.0) - r.min) * 1e-9);
    }
    if r.max.is_finite() {
        v.push(r.max * (1.0 + 1e-9) + 1e-9);
        v.push(0.5 * (r.min + r.max));
    }
    v.push(r.min - 1e-9 * r.min.abs().max(1.0));
    let mut out: Vec<String> = v
        .into_iter()
        .filter(|x| x.is_finite())
        .map(|x| {
            if integer {
                let i = x.round().clamp(-9.2e18, 9.2e18) as i64;
                i.to_string()
            } else {
                format!("{x:e}")
            }
        })
        .collect();
    out.sort();
    out.dedup();
    out
}

fn is_integer(generic: &str) -> bool {
    matches!(
        generic,
        "simulation.samples"
            | "solver.max_steps"
            | "network.pairs"
            | "network.neurons.*.pair"
            | "body.segments"
            | "proprioception.reach"
            | "circuit.samples"
    )
}

#[test]
fn model_check_and_simulate_agree_on_every_key_at_its_extremes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut cases = Vec::new();
    for (generic, range) in all_ranges() {
        // The circuit keys are read by the circuit commands, below.
        if generic.starts_with("circuit.") {
            continue;
        }
        for value in values(&range, is_integer(generic)) {
            // A chain of 10^6 pairs passes the memory check on a large machine and then runs
            // for minutes: its bound is the run's wall-time deadline, not a model range (and
            // not this test's to wait for).
            if generic == "network.pairs" && value.parse::<f64>().is_ok_and(|x| x > 1e4 && x <= 1e6)
            {
                continue;
            }
            let (file, set) = place(generic, &value, dir.path(), cases.len());
            cases.push((generic, value, file, set));
        }
    }
    assert!(cases.len() > 300, "{}", cases.len());
    let mut slowest = Duration::ZERO;
    for (generic, value, file, set) in &cases {
        // Short runs, and a step budget that a short run cannot need (the default, 1e7 steps,
        // is minutes of a run that will not finish).
        let mut sets: Vec<String> = Vec::new();
        if !generic.starts_with("simulation.") {
            sets.push("simulation.t_end=20".into());
        }
        if *generic != "simulation.samples" {
            sets.push("simulation.samples=201".into());
        }
        if *generic != "solver.max_steps" {
            sets.push("solver.max_steps=200000".into());
        }
        // The model's own wall-time budget, within this test's: a run the step budget does not
        // end must end on it, with its error.
        if *generic != "solver.max_wall_seconds" {
            sets.push("solver.max_wall_seconds=30".into());
        }
        // The key under test comes last, so it is the one an error names.
        sets.extend(set.iter().cloned());
        let set_args: Vec<String> = sets
            .iter()
            .flat_map(|s| ["--set".into(), s.clone()])
            .collect();
        let case = format!("{generic} = {value}");
        let mut check = vec!["model".into(), "check".into(), file.display().to_string()];
        check.extend(set_args.iter().cloned());
        let c = run(&check);
        assert!(
            !c.stderr.contains("panicked"),
            "model check {case}: {}",
            c.stderr
        );
        let mut sim = vec![
            "simulate".into(),
            file.display().to_string(),
            "--out".into(),
            out.display().to_string(),
        ];
        sim.extend(set_args.iter().cloned());
        let s = run(&sim);
        slowest = slowest.max(s.took);
        assert!(
            !s.stderr.contains("panicked"),
            "simulate {case}: {}",
            s.stderr
        );
        if c.ok {
            // A solve may still fail, but only as a solver fails: on its step or wall-time
            // budget, or with a state that blew up under a loose error control; in one line.
            assert!(
                s.ok || s.stderr.contains("step")
                    || s.stderr.contains("wall-time budget")
                    || s.stderr.contains("non-finite"),
                "model check accepts {case}, simulate fails otherwise than a solver fails: {}",
                s.stderr
            );
            if !s.ok {
                assert_eq!(s.stderr.trim().lines().count(), 1, "{case}: {}", s.stderr);
            }
        } else {
            let line = c.stderr.trim();
            assert_eq!(line.lines().count(), 1, "{case}: {line}");
            assert!(
                !s.ok,
                "model check refuses {case} ({line}), simulate accepts it"
            );
            assert_eq!(s.stderr.trim().lines().count(), 1, "{case}: {}", s.stderr);
            // The same refusal (the check's line may carry the file name in front).
            let reason = line.rsplit_once(": ").map_or(line, |(_, r)| r);
            assert!(
                s.stderr.contains(reason),
                "{case}: model check says {line:?}, simulate {:?}",
                s.stderr.trim()
            );
        }
    }
    eprintln!("{} cases, slowest simulate {slowest:?}", cases.len());
}

#[test]
fn circuit_experiments_at_the_range_bounds_end_within_the_budget() {
    // Every circuit part at both of its bounds, one at a time, in the head experiment (the one
    // that hung at 1e308, 5e-324 and 1e20): an error is one line, never a hang or a panic.
    let mut tried = 0;
    for (generic, range) in all_ranges() {
        if !generic.starts_with("circuit.") || generic == "circuit.samples" {
            continue;
        }
        for x in [range.min, range.max, 1e308, 5e-324, 1e20] {
            if !x.is_finite() || (range.min_open && x == range.min) {
                continue;
            }
            let set = format!("{generic}={x:e}");
            let c = run(&[
                "circuit".into(),
                "experiment".into(),
                "head".into(),
                "--set".into(),
                set.clone(),
            ]);
            assert!(!c.stderr.contains("panicked"), "{set}: {}", c.stderr);
            if !c.ok {
                assert_eq!(c.stderr.trim().lines().count(), 1, "{set}: {}", c.stderr);
            }
            if !range.contains(x) {
                assert!(!c.ok && c.stderr.contains(generic), "{set}: {}", c.stderr);
            }
            tried += 1;
        }
    }
    assert!(tried > 40, "{tried}");
}

//! The online wave metrics (firings found in the integrator's own steps,
//! [`undulate_analysis::online`]) against the sampled reference ([`WaveMetrics::from_run`] on the
//! same run's samples), on a locked chain, an unlocked one, a lesioned one and a noisy run, and
//! bit for bit across the instruction-set paths.
//!
//! Tolerances, and why: both paths detect the same firings on the same trajectory, so counts,
//! booleans and undefined values (`null`) must agree exactly; times differ only by where each
//! refines a crossing (the sampled path on a cubic through two samples 0.5 apart, the online one
//! on the step's cubic through its ends, about 0.2 apart). Against a 0.01-grid reference the
//! sampled times are off by 1.3e-4 time units and the online ones by under 7e-6 (asserted: below
//! 2e-5 and below the sampled error), which moves periods, lags and phases by under 1e-5
//! relative (asserted: 1e-5; antiphase, the most sensitive, measured 9.7e-6 over a 201-run
//! sweep). The bending metrics are the sampled path's own computation fed the online period:
//! amplitudes and sinusoidality agree to 1e-6, the absolute bending phase (the head's frequency
//! times the run's length) to 1e-5 rad. A noisy run has no smooth continuous extension: its online detector is
//! fed the stochastic scheme's own steps (0.01 apart) with the drift's slope, the reference the
//! 0.5 samples, so the times move by the noise's roughness within a step: 1e-3 relative.

use undulate_analysis::online::{LaneFirings, OnlineFirings};
use undulate_analysis::wave::{Potentials, WaveMetrics, WaveOptions};
use undulate_core::isa::Isa;
use undulate_core::model::Model;
use undulate_core::network::Network;
use undulate_core::solver::ensemble::{EnsembleSolver, Layout, Member};
use undulate_core::solver::{SolveStats, TimeGrid};
use undulate_core::system::NetworkSystem;
use undulate_core::trajectory::Trajectory;

fn model(sets: &[&str]) -> Model {
    Model::load(None, sets).expect("valid model")
}

/// The default sweep's metrics grid (0.5 time units), over `t_end`.
fn sweep_grid(m: &Model) -> TimeGrid {
    let s = &m.simulation;
    let mut g = undulate_core::grid_of(m);
    g.samples = ((s.t_end - s.t_start) / 0.5).round() as usize + 1;
    g
}

fn solver_of(m: &Model, member: &Member, grid: TimeGrid) -> EnsembleSolver {
    let mut s = EnsembleSolver::new(member.structure.clone(), grid, m.solver.rtol, m.solver.atol);
    s.max_step = m.solver.max_step;
    s.max_steps = m.solver.max_steps;
    s
}

struct Online {
    metrics: WaveMetrics,
    firings: Vec<Vec<f64>>,
    columns: Vec<f64>,
    stats: SolveStats,
}

/// The online path on `isa` for one run of `net`.
fn online(m: &Model, net: &Network, isa: Isa) -> Online {
    let member = Member::new(net, &net.initial_states(m));
    let grid = sweep_grid(m);
    let solver = solver_of(m, &member, grid);
    let n = net.neurons.len();
    let opts = WaveOptions::default();
    let times = grid.times();
    let window = [
        opts.window_start(times[0], times[times.len() - 1]),
        times[times.len() - 1],
    ];
    let mut det = OnlineFirings::new(n, &opts, window[0]);
    let mut first = Some((0, member));
    let mut out = None;
    let mut solver = solver;
    solver.isa = isa;
    solver.solve_stream(
        &mut || first.take(),
        Layout::Columns { width: n },
        Some(&mut |s| s.accepted_lanes().for_each(|l| det.observe(&s.lane(l)))),
        |_, r| {
            out = Some(r.expect("solves"));
            None
        },
    );
    let c = out.expect("one run");
    assert_eq!(c.dim, n);
    let names: Vec<String> = net.neurons.iter().map(|x| x.name.clone()).collect();
    let potentials = Potentials {
        t: &times,
        v: c.y.chunks_exact(times.len()).collect(),
    };
    let metrics = WaveMetrics::from_firings_on(
        isa,
        &names,
        det.firings(),
        window,
        &potentials,
        net,
        &m.muscles,
        &opts,
    );
    Online {
        metrics,
        firings: det.firings().to_vec(),
        columns: c.y,
        stats: c.stats,
    }
}

/// The sampled reference: the same ensemble run with the whole state on the grid, measured by
/// `WaveMetrics::from_run` (as a sweep measured it before, and as `analyze` measures).
fn sampled(m: &Model, net: &Network) -> (WaveMetrics, Trajectory) {
    let member = Member::new(net, &net.initial_states(m));
    let solver = solver_of(m, &member, sweep_grid(m));
    let s = solver.solve_all(&[member]).pop().unwrap().expect("solves");
    let traj = Trajectory::from_samples(net, &s);
    let w = WaveMetrics::from_run(&traj, net, &m.muscles, &WaveOptions::default());
    (w, traj)
}

fn flat(m: &WaveMetrics) -> Vec<(String, serde_json::Value)> {
    fn go(prefix: String, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
        match v {
            serde_json::Value::Object(o) => {
                for (k, x) in o {
                    go(format!("{prefix}.{k}"), x, out)
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    go(format!("{prefix}.{i}"), x, out)
                }
            }
            x => out.push((prefix, x.clone())),
        }
    }
    let mut out = Vec::new();
    go(String::new(), &serde_json::to_value(m).unwrap(), &mut out);
    out
}

/// Relative tolerance per metric (see the file's header), `rough` for a noisy run.
fn tolerance(key: &str, rough: bool) -> f64 {
    if rough {
        return if key.contains("bending") || key.contains("amplitude") || key.contains("sinus") {
            2e-2
        } else {
            1e-3
        };
    }
    if key.contains("bending_phase") || key.starts_with(".wavelength") {
        1e-5
    } else if key.contains("amplitude") || key.contains("sinusoidality") {
        1e-6
    } else {
        1e-5
    }
}

/// Every metric of `a` against `b`: the same keys, the same nulls, booleans and strings, and
/// numbers within [`tolerance`]. Returns how many numbers were compared and the largest relative
/// difference of the periods.
fn assert_close(a: &WaveMetrics, b: &WaveMetrics, rough: bool, what: &str) -> usize {
    let (fa, fb) = (flat(a), flat(b));
    assert_eq!(
        fa.iter().map(|x| &x.0).collect::<Vec<_>>(),
        fb.iter().map(|x| &x.0).collect::<Vec<_>>(),
        "{what}: keys"
    );
    let mut compared = 0;
    for ((k, x), (_, y)) in fa.iter().zip(&fb) {
        match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) if !k.ends_with(".firings") => {
                let tol = tolerance(k, rough);
                assert!(
                    (x - y).abs() <= tol * x.abs().max(1.0),
                    "{what}: {k}: online {x}, sampled {y}"
                );
                compared += 1;
            }
            _ => assert_eq!(x, y, "{what}: {k}"),
        }
    }
    compared
}

#[test]
fn online_metrics_agree_with_the_sampled_reference_locked_unlocked_and_lesioned() {
    for (what, sets, lesion, locked) in [
        ("locked (gap 0.07)", "coupling.gap=0.07", false, true),
        ("unlocked (gap 0.03)", "coupling.gap=0.03", false, false),
        (
            "lesioned (gap 0.07, pair 4 cut from pair 5)",
            "coupling.gap=0.07",
            true,
            false,
        ),
    ] {
        let m = model(&[sets]);
        let mut net = Network::from_model(&m).unwrap();
        if lesion {
            // The gap junctions between pairs 4 and 5 removed: the tail loses the head's rhythm.
            let ids = |names: [&str; 2]| -> Vec<usize> {
                names.iter().filter_map(|n| net.index_of(n)).collect()
            };
            let (four, five) = (ids(["V4", "D4"]), ids(["V5", "D5"]));
            let before = net.edges.len();
            net.edges.retain(|e| {
                let across = (four.contains(&e.from) && five.contains(&e.to))
                    || (five.contains(&e.from) && four.contains(&e.to));
                !across
            });
            assert!(
                net.edges.len() < before,
                "{what}: the lesion removes couplings"
            );
        }
        let on = online(&m, &net, Isa::detect());
        let (reference, traj) = sampled(&m, &net);
        // The observer only reads: the trajectory is bit for bit the sampled run's.
        let n = net.neurons.len();
        for k in 0..n {
            let bits = |s: &[f64]| s.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let column = &on.columns[k * traj.len()..(k + 1) * traj.len()];
            assert_eq!(bits(column), bits(traj.v(k)), "{what}: v of neuron {k}");
        }
        assert_eq!(on.stats.steps, traj.stats.steps, "{what}: steps");
        assert_eq!(on.stats.rejected_steps, traj.stats.rejected_steps);
        assert_eq!(on.metrics.all_locked, locked, "{what}: locking");
        let compared = assert_close(&on.metrics, &reference, false, what);
        assert!(compared > 100, "{what}: {compared} metrics compared");
        // The firing times themselves, one by one, against a fine reference: the sampled
        // detector on the same run sampled every 0.01 (its cubic's error, which falls as the
        // spacing to the fourth power, is then negligible). The online times are the closer.
        let opts = WaveOptions::default();
        let sys = NetworkSystem::new(&net);
        let mut fine_grid = sweep_grid(&m);
        fine_grid.samples = 200_001;
        let member = Member::new(&net, &net.initial_states(&m));
        let fine = solver_of(&m, &member, fine_grid)
            .solve_all(&[member])
            .pop()
            .unwrap()
            .expect("solves");
        let fine = Trajectory::from_samples(&net, &fine);
        let times_of = |traj: &Trajectory, k: usize| {
            let slope = |i: usize| sys.membrane_rate(k, &|j| traj.v(j)[i], traj.w(k)[i]);
            undulate_analysis::wave::crossings(
                &traj.t,
                traj.v(k),
                Some(&slope),
                opts.threshold,
                opts.hysteresis,
                reference.window[0],
            )
        };
        let (mut worst_online, mut worst_sampled): (f64, f64) = (0.0, 0.0);
        for (k, f) in on.firings.iter().enumerate() {
            assert_eq!(f.len(), reference.neurons[k].firings, "{what}: neuron {k}");
            let (want, coarse) = (times_of(&fine, k), times_of(&traj, k));
            assert_eq!(want.len(), f.len(), "{what}: neuron {k} on the fine grid");
            for ((a, b), c) in f.iter().zip(&want).zip(&coarse) {
                worst_online = worst_online.max((a - b).abs());
                worst_sampled = worst_sampled.max((c - b).abs());
            }
        }
        assert!(
            worst_online < 2e-5 && worst_online < worst_sampled,
            "{what}: firing times off by {worst_online:.2e} online, {worst_sampled:.2e} sampled"
        );
        let worst = worst_online;
        eprintln!("{what}: sampled firing times off by {worst_sampled:.2e}");
        eprintln!("{what}: {compared} metrics, firing times within {worst:.2e}");
    }
}

/// The lane detector (all lanes of a step at once, as the sweep runs it) finds, for every run of
/// an ensemble with more runs than lanes (so lanes are refilled mid-stream), the same firing
/// times, bit for bit, as one scalar detector per run fed that run's steps.
#[test]
fn the_lane_detector_gives_each_run_the_scalar_detectors_bits() {
    let m = model(&["simulation.t_end=400"]);
    let members: Vec<Member> = (0..11)
        .map(|i| {
            let mi = model(&[
                "simulation.t_end=400",
                &format!("coupling.gap={}", 0.02 + 0.005 * i as f64),
            ]);
            let net = Network::from_model(&mi).expect("network");
            Member::new(&net, &net.initial_states(&mi))
        })
        .collect();
    let solver = solver_of(&m, &members[0], sweep_grid(&m));
    let n = members[0].structure.neurons;
    let opts = WaveOptions::default();
    let times = sweep_grid(&m).times();
    let t_min = opts.window_start(times[0], times[times.len() - 1]);
    for isa in Isa::available() {
        let mut lanes = LaneFirings::new(isa, n, &opts, t_min);
        let mut scalar: Vec<OnlineFirings> = (0..members.len())
            .map(|_| OnlineFirings::new(n, &opts, t_min))
            .collect();
        let mut from_lanes = vec![Vec::new(); members.len()];
        let mut it = members.iter().cloned().enumerate();
        let lanes = std::cell::RefCell::new(&mut lanes);
        let mut on_isa = solver.clone();
        on_isa.isa = isa;
        on_isa.solve_stream(
            &mut || it.next(),
            Layout::Columns { width: n },
            Some(&mut |s| {
                lanes.borrow_mut().observe(s);
                for l in s.accepted_lanes() {
                    scalar[s.members[l]].observe(&s.lane(l));
                }
            }),
            |j, r| {
                r.expect("solves");
                let mut d = lanes.borrow_mut();
                from_lanes[j] = d.firings_of(j).expect("a lane held the run").to_vec();
                d.release(j);
                None
            },
        );
        let mut fired = 0;
        for (j, f) in from_lanes.iter().enumerate() {
            assert_eq!(f.len(), n);
            #[allow(clippy::needless_range_loop, reason = "`k` indexes both runs' neurons")]
            for k in 0..n {
                let (a, b) = (&f[k], &scalar[j].firings()[k]);
                assert_eq!(a.len(), b.len(), "{isa:?} run {j} neuron {k}");
                assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
                fired += a.len();
            }
        }
        assert!(fired > 100, "{isa:?}: {fired} firings");
    }
}

#[test]
fn online_metrics_are_the_same_bits_on_every_instruction_set_path() {
    for sets in ["coupling.gap=0.07", "coupling.gap=0.04"] {
        let m = model(&[sets, "simulation.t_end=1000"]);
        let net = Network::from_model(&m).unwrap();
        let base = online(&m, &net, Isa::Baseline);
        for isa in Isa::available() {
            let o = online(&m, &net, isa);
            let bits = |f: &[Vec<f64>]| {
                f.iter()
                    .map(|x| x.iter().map(|t| t.to_bits()).collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&o.firings), bits(&base.firings), "{sets} {isa:?}");
            assert_eq!(
                format!("{:?}", o.metrics),
                format!("{:?}", base.metrics),
                "{sets} {isa:?}"
            );
            assert_eq!(o.columns, base.columns, "{sets} {isa:?}");
        }
    }
}

#[test]
fn a_noisy_run_fed_step_by_step_agrees_with_its_samples() {
    use undulate_core::solver::noise::{NoiseSettings, solve_noisy};
    let m = model(&["coupling.gap=0.07", "simulation.t_end=1200"]);
    let net = Network::from_model(&m).unwrap();
    let sys = NetworkSystem::new(&net);
    let y0 = sys.pack(&net.initial_states(&m));
    let noise = NoiseSettings {
        strength: 0.02,
        dt: 0.01,
        neurons: vec![],
    };
    // Every step of the stochastic Heun scheme is a sample of the fine grid; the sweep measures
    // the same path on the 0.5 grid (every 50th step).
    let mut fine = undulate_core::grid_of(&m);
    fine.samples = 120_001;
    let s = solve_noisy(&sys, &y0, &fine, &noise, 11).unwrap();
    let traj = Trajectory::from_samples(&net, &s);
    let stride = 50;
    let coarse_len = (traj.len() - 1) / stride + 1;
    let mut columns = Vec::new();
    for k in 0..2 * net.neurons.len() {
        let col = if k < net.neurons.len() {
            traj.v(k)
        } else {
            traj.w(k - net.neurons.len())
        };
        columns.extend(col.iter().step_by(stride));
    }
    let t: Vec<f64> = traj.t.iter().copied().step_by(stride).collect();
    assert_eq!(t.len(), coarse_len);
    let names: Vec<String> = net.neurons.iter().map(|x| x.name.clone()).collect();
    let coarse = Trajectory::from_columns(t.clone(), names.clone(), columns, s.stats);
    let opts = WaveOptions::default();
    let reference = WaveMetrics::from_run(&coarse, &net, &m.muscles, &opts);
    // Online: every step, with the drift's slope at both ends.
    let n = net.neurons.len();
    let window = [opts.window_start(t[0], t[t.len() - 1]), t[t.len() - 1]];
    let mut det = OnlineFirings::new(n, &opts, window[0]);
    let rate = |k: usize, i: usize| sys.membrane_rate(k, &|j| traj.v(j)[i], traj.w(k)[i]);
    for i in 0..traj.len() - 1 {
        for k in 0..n {
            let (x0, x1) = (traj.v(k)[i], traj.v(k)[i + 1]);
            // The slope only matters around a crossing.
            let near = (x0 - opts.threshold).abs() < 1.0 || (x1 - opts.threshold).abs() < 1.0;
            let (m0, m1) = if near {
                (rate(k, i), rate(k, i + 1))
            } else {
                (f64::NAN, f64::NAN)
            };
            det.step_neuron(k, traj.t[i], traj.t[i + 1], x0, x1, m0, m1);
        }
    }
    let potentials = Potentials {
        t: &coarse.t,
        v: (0..n).map(|k| coarse.v(k)).collect(),
    };
    let on = WaveMetrics::from_firings_on(
        Isa::detect(),
        &names,
        det.firings(),
        window,
        &potentials,
        &net,
        &m.muscles,
        &opts,
    );
    let compared = assert_close(&on, &reference, true, "noisy");
    assert!(compared > 50, "{compared}");
}

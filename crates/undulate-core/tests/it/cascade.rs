//! The cascade (`solver.path = "cascade"`, the network integrated block by block along its
//! dependency graph) against the whole-system path at tight tolerances: on the paper's network,
//! a Keener network, a custom network and a lesioned one; the same bits on every
//! instruction-set path; which path ran, as `run.json` records it. (Against the SciPy
//! reference: `tests/it/reference.rs`.)

use undulate_core::isa::Isa;
use undulate_core::model::Method;
use undulate_core::solver::cascade::Cascade;
use undulate_core::solver::{Integrator, NativeIntegrator, Samples, SolvePath, SolverSettings};
use undulate_core::{Model, Network, grid_of, simulate, system::NetworkSystem};

fn model(toml: &str, sets: &[&str]) -> Model {
    Model::from_toml_str(toml, "test.toml", sets).expect("valid model")
}

fn dopri5(rtol: f64, atol: f64) -> SolverSettings {
    SolverSettings {
        method: Method::Dopri5,
        rtol,
        atol,
        ..SolverSettings::tight()
    }
}

/// The worst difference over every sample and component.
fn worst(a: &Samples, b: &Samples) -> f64 {
    assert_eq!(a.y.len(), b.y.len());
    a.y.iter()
        .zip(&b.y)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// The cascade at rtol 1e-11 against the whole system's DOPRI5 at rtol 1e-12 on `net`, with
/// the whole system's own deviation at rtol 1e-11 and the number of blocks. (DOPRI5's modes make it the reference for the Keener
/// neurons' corners too, where the native DOP853, which only lands on kinks, is off by 5e-3.)
fn cascade_against_whole(m: &Model, net: &Network) -> (f64, f64, usize, Samples) {
    let sys = NetworkSystem::new(net);
    let y0 = sys.pack(&net.initial_states(m));
    let grid = grid_of(m);
    let reference = NativeIntegrator
        .solve(&sys, &y0, &grid, &dopri5(1e-12, 1e-14))
        .unwrap();
    let whole = NativeIntegrator
        .solve(&sys, &y0, &grid, &dopri5(1e-11, 1e-13))
        .unwrap();
    let cascade = Cascade::new(net);
    let c = cascade.solve(&y0, &grid, &dopri5(1e-11, 1e-13)).unwrap();
    assert_eq!(c.stats.path, SolvePath::Cascade);
    let (d, d_whole) = (worst(&c, &reference), worst(&whole, &reference));
    eprintln!("cascade vs whole: {d:e}; whole at the cascade's tolerance: {d_whole:e}");
    (d, d_whole, cascade.blocks(), c)
}

const SHORT: &str = "[simulation]\nt_end = 300.0\nsamples = 3001\n";

#[test]
fn the_paper_network_agrees_with_the_whole_system() {
    let m = model(SHORT, &[]);
    let net = Network::from_model(&m).unwrap();
    let (d, _, blocks, _) = cascade_against_whole(&m, &net);
    // The head pair, then each body neuron alone.
    assert_eq!(blocks, 23);
    assert!(d < 1e-7, "cascade vs whole: {d:e}");
}

/// Body inhibition couples each pair both ways (a block per pair); Keener neurons add the
/// corners of their piecewise-linear f, which the blocks' modes switch on.
#[test]
fn a_keener_network_with_body_inhibition_agrees_with_the_whole_system() {
    let m = model(
        SHORT,
        &[
            "coupling.body_inhibition=-0.05",
            "neurons.head.model=keener",
            "neurons.body.model=keener",
        ],
    );
    let net = Network::from_model(&m).unwrap();
    let (d, d_whole, blocks, _) = cascade_against_whole(&m, &net);
    assert_eq!(blocks, 12);
    // This network is sensitive: the whole system at rtol 1e-11 is itself 2e-5 from its rtol
    // 1e-12 solve. The cascade at 1e-11 must be no further.
    assert!(
        d <= d_whole,
        "cascade vs whole: {d:e}, whole at 1e-11 {d_whole:e}"
    );
}

/// A custom network: a mutually inhibiting pair drives a rectified and a plain chain that meet
/// in one neuron, which drives a two-neuron ring; one neuron stands apart.
#[test]
fn a_custom_network_agrees_with_the_whole_system() {
    let mut toml = String::from(SHORT);
    toml.push_str("[network]\ntopology = \"custom\"\n[neurons.osc]\nalpha = 0.4\n");
    for (name, class) in [
        ("A", "osc"),
        ("B", "osc"),
        ("C", "body"),
        ("D", "body"),
        ("E", "body"),
        ("F", "body"),
        ("G", "body"),
        ("H", "osc"),
    ] {
        toml.push_str(&format!(
            "[[network.neurons]]\nname = \"{name}\"\nclass = \"{class}\"\n"
        ));
    }
    for (from, to, d, rectified) in [
        ("A", "B", -0.4, true),
        ("B", "A", -0.4, true),
        ("A", "C", 0.08, true),
        ("B", "D", 0.05, false),
        ("C", "E", 0.08, true),
        ("D", "E", 0.03, false),
        ("E", "F", 0.08, true),
        ("F", "G", 0.1, false),
        ("G", "F", 0.1, false),
    ] {
        toml.push_str(&format!(
            "[[network.edges]]\nfrom = \"{from}\"\nto = \"{to}\"\nD = {d}\nrectified = {rectified}\n"
        ));
    }
    toml.push_str("[initial]\nA = [1.0, 0.0]\nH = [-1.0, 0.2]\n");
    let m = model(&toml, &[]);
    let net = Network::from_model(&m).unwrap();
    let cascade = Cascade::new(&net);
    let blocks: Vec<Vec<usize>> = cascade.block_neurons().map(|b| b.to_vec()).collect();
    assert_eq!(
        blocks,
        vec![vec![0, 1], vec![2], vec![3], vec![4], vec![5, 6], vec![7]]
    );
    let (d, _, _, c) = cascade_against_whole(&m, &net);
    assert!(d < 1e-7, "cascade vs whole: {d:e}");
    // The chain moved (the comparison is not between two resting states).
    let e = net.index_of("G").unwrap();
    let span = (0..c.grid.samples).map(|i| c.state(i)[e]);
    let (lo, hi) = span.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    assert!(hi - lo > 1.0, "G stayed within [{lo}, {hi}]");
}

/// A lesion (the gap junctions into pair 6 cut) splits the chain: pairs 6 and below start a
/// second cascade of their own, which rests.
#[test]
fn a_lesioned_network_agrees_with_the_whole_system() {
    let m = model(SHORT, &[]);
    let mut net = Network::from_model(&m).unwrap();
    for e in &mut net.edges {
        if net.neurons[e.to].pair == Some(6)
            && e.role == undulate_core::coupling::EdgeRole::GapJunction
        {
            e.strength = 0.0;
        }
    }
    let (d, _, blocks, _) = cascade_against_whole(&m, &net);
    assert_eq!(blocks, 23);
    assert!(d < 1e-7, "cascade vs whole: {d:e}");
}

/// Every instruction-set path gives the cascade the same bits, on a network whose blocks are
/// not whole chunks.
#[test]
fn every_instruction_set_gives_the_cascade_the_same_bits() {
    let m = model(SHORT, &["coupling.body_inhibition=-0.05"]);
    let net = Network::from_model(&m).unwrap();
    let y0 = NetworkSystem::new(&net).pack(&net.initial_states(&m));
    let grid = grid_of(&m);
    let settings = dopri5(1e-7, 1e-9);
    let runs: Vec<Samples> = Isa::available()
        .into_iter()
        .map(|isa| {
            let c = Cascade::new(&net).with_isa(isa).unwrap();
            c.solve_with(isa, &y0, &grid, &settings).unwrap()
        })
        .collect();
    for r in &runs[1..] {
        assert_eq!(r.y, runs[0].y);
        assert_eq!(r.stats.rhs_evaluations, runs[0].stats.rhs_evaluations);
    }
}

/// `solver.path` picks the path, and the trajectory's stats (run.json's `solver.path`) say
/// which ran; a network of one block runs whole whatever the key says.
#[test]
fn the_model_key_chooses_the_path_and_the_stats_record_it() {
    let path = |sets: &[&str]| {
        let m = model(SHORT, sets);
        simulate(&m).unwrap().trajectory.stats.path
    };
    let dopri5 = "solver.method=dopri5";
    assert_eq!(path(&[dopri5, "solver.path=cascade"]), SolvePath::Cascade);
    assert_eq!(path(&[dopri5, "solver.path=whole"]), SolvePath::Whole);
    assert_eq!(path(&["solver.path=whole"]), SolvePath::Whole);
    // A ring: the tail coupled back to the head makes the chain one block.
    let ring = model(
        &format!(
            "{SHORT}[[network.edges]]\nfrom = \"V11\"\nto = \"V0\"\nD = 0.01\nrectified = false\n\
             [[network.edges]]\nfrom = \"D11\"\nto = \"D0\"\nD = 0.01\nrectified = false\n\
             [coupling]\nbody_inhibition = -0.05\n"
        ),
        &[dopri5, "solver.path=cascade"],
    );
    assert_eq!(
        Cascade::new(&Network::from_model(&ring).unwrap()).blocks(),
        1
    );
    assert_eq!(
        simulate(&ring).unwrap().trajectory.stats.path,
        SolvePath::Whole
    );
    // The cascade's name in outputs.
    let m = model(SHORT, &[dopri5, "solver.path=cascade"]);
    assert_eq!(
        simulate(&m).unwrap().integrator,
        "undulate native dopri5 cascade of 23 blocks"
    );
}

/// The cascade is DOPRI5's: another method with `solver.path = "cascade"` is refused, naming
/// the key.
#[test]
fn the_cascade_with_another_method_is_refused() {
    let err = Model::from_toml_str(SHORT, "t", &["solver.path=cascade"]).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("solver.path") && text.contains("dopri5"),
        "{text}"
    );
    let err = Model::from_toml_str(SHORT, "t", &["solver.path=sideways"]).unwrap_err();
    assert!(err.to_string().contains("solver.path"), "{err}");
}

/// `solver.path = "auto"` (the default) takes the cascade only for at least eight blocks of at
/// least 64 neurons, no two alike: not for a chain of four neurons of four time scales, nor the
/// paper's chain (whose body blocks are alike), nor with the default DOP853.
#[test]
fn auto_takes_the_cascade_only_for_many_large_distinct_blocks() {
    use undulate_core::coupling::{EdgeRole, Rectification};
    use undulate_core::network::{Edge, Neuron};
    let chain = |classes: usize| {
        let mut toml = format!("{SHORT}[network]\ntopology = \"custom\"\n");
        for c in 0..classes {
            toml.push_str(&format!(
                "[neurons.c{c}]\nepsilon = {}\nalpha = 0.4\n[[network.neurons]]\nname = \"N{c}\"\nclass = \"c{c}\"\n",
                0.08 * (1.0 + 0.37 * c as f64)
            ));
            if c > 0 {
                toml.push_str(&format!(
                    "[[network.edges]]\nfrom = \"N{}\"\nto = \"N{c}\"\nD = 0.02\n",
                    c - 1
                ));
            }
        }
        toml.push_str("[initial]\nN0 = [1.0, 0.0]\n");
        model(&toml, &["solver.method=dopri5"])
    };
    let path = |m: &Model| simulate(m).unwrap().trajectory.stats.path;
    assert_eq!(path(&chain(4)), SolvePath::Whole);
    assert_eq!(
        path(&model(SHORT, &["solver.method=dopri5"])),
        SolvePath::Whole
    );
    assert_eq!(path(&model(SHORT, &[])), SolvePath::Whole);
    // Rings of `m` neurons, each ring its own time scale, each driving the next.
    let rings = |count: usize, m: usize, distinct: bool| {
        let paper = Network::from_model(&model(SHORT, &[])).unwrap();
        let mut net = Network {
            neurons: Vec::new(),
            edges: Vec::new(),
        };
        for b in 0..count {
            for i in 0..m {
                let mut n: Neuron = paper.neurons[0].clone();
                n.name = format!("R{b}_{i}");
                if distinct {
                    n.params.epsilon *= 1.0 + 0.37 * b as f64;
                }
                net.neurons.push(n);
                let edge = |from, to, rectification| Edge {
                    from,
                    to,
                    strength: 0.05,
                    rectification,
                    role: EdgeRole::Custom,
                };
                net.edges
                    .push(edge(b * m + i, b * m + (i + 1) % m, Rectification::Plain));
                net.edges
                    .push(edge(b * m + (i + 1) % m, b * m + i, Rectification::Plain));
            }
            if b > 0 {
                net.edges.push(Edge {
                    from: (b - 1) * m,
                    to: b * m,
                    strength: 0.02,
                    rectification: Rectification::Rectified,
                    role: EdgeRole::Custom,
                });
            }
        }
        Cascade::new(&net)
    };
    let pays = undulate_core::solver::cascade::pays;
    assert!(pays(&rings(8, 64, true)));
    assert!(!pays(&rings(8, 64, false)));
    assert!(!pays(&rings(8, 16, true)));
    assert!(!pays(&rings(4, 64, true)));
}

//! Proprioceptive feedback on the elastic body (`[proprioception]`): zero gain changes nothing,
//! the sign convention (a bend excites the motor neurons of its own side in the sensing pair),
//! and the documented behaviour: with anterior same-side sensing, the head's wave reaches the
//! tail at a gap-junction strength too weak to carry it alone.

use undulate_body::mechanics::ClosedLoop;
use undulate_core::model::{Direction, Mechanics};
use undulate_core::network::Side;
use undulate_core::solver::OdeRhs;
use undulate_core::{Model, Network};

fn elastic(t_end: f64) -> Model {
    let mut m = Model::paper();
    m.body.mechanics = Mechanics::Elastic;
    m.simulation.t_end = t_end;
    m.simulation.samples = (t_end * 10.0) as usize + 1;
    m
}

#[test]
fn zero_gain_gives_the_same_bits_as_no_feedback() {
    let base = elastic(100.0);
    let mut off = base.clone();
    off.proprioception.reach = 3;
    off.proprioception.direction = Direction::Posterior;
    let a = undulate_body::simulate(&base).unwrap();
    let b = undulate_body::simulate(&off).unwrap();
    let (ta, tb) = (&a.run.trajectory, &b.run.trajectory);
    for k in 0..ta.neurons() {
        assert_eq!(ta.v(k), tb.v(k));
        assert_eq!(ta.w(k), tb.w(k));
    }
    let last = a.times().len() - 1;
    assert_eq!(
        a.body.as_ref().unwrap().angles(last),
        b.body.as_ref().unwrap().angles(last)
    );
    // ... and a small gain does change them.
    let mut on = base.clone();
    on.proprioception.gain = 1e-3;
    let c = undulate_body::simulate(&on).unwrap();
    assert_ne!(
        a.body.as_ref().unwrap().angles(last),
        c.body.as_ref().unwrap().angles(last)
    );
}

#[test]
fn a_bend_excites_its_own_side_in_the_sensing_pair() {
    // Body bent dorsally (clockwise: negative joint bends) around pair 3 only. With anterior
    // sensing (reach 1) pair 4 senses pair 3: its dorsal neuron gets +g |kappa_3|, its ventral
    // -g |kappa_3|; no other pair's neurons get anything.
    let mut m = elastic(10.0);
    let net = Network::from_model(&m).unwrap();
    let zero = ClosedLoop::new(&m, &net).unwrap();
    let g = 0.5;
    m.proprioception.gain = g;
    let sys = ClosedLoop::new(&m, &net).unwrap();
    let mut y = sys.initial_state(&net.initial_states(&m));
    let o = sys.body_offset() + net.pairs() + 2;
    // Segments 3 and 4 turn clockwise from segment 2: joints 3 and 4 bend by -0.1.
    for j in 0..12 {
        y[o + j] = match j {
            0..=2 => 0.0,
            3 => -0.1,
            _ => -0.2,
        };
    }
    let mut kappa = vec![0.0; 12];
    sys.curvatures(&y[o..], &mut kappa);
    assert!(kappa[3] < 0.0, "pair 3 bends dorsally: {kappa:?}");
    let (mut d0, mut d1) = (vec![0.0; sys.dim()], vec![0.0; sys.dim()]);
    zero.rhs(0.0, &y, &mut d0);
    sys.rhs(0.0, &y, &mut d1);
    for k in 0..12 {
        let v = net.find(k, Side::Ventral).unwrap();
        let d = net.find(k, Side::Dorsal).unwrap();
        let (dv, dd) = (d1[v] - d0[v], d1[d] - d0[d]);
        let expect = if k >= 1 { g * kappa[k - 1] } else { 0.0 };
        assert!((dv - expect).abs() < 1e-12, "pair {k}: V {dv} vs {expect}");
        assert!(
            (dd + expect).abs() < 1e-12,
            "pair {k}: D {dd} vs {}",
            -expect
        );
    }
    let d4 = net.find(4, Side::Dorsal).unwrap();
    assert!(d1[d4] - d0[d4] > 0.0, "the dorsal bend excites D4");
}

/// Upward crossings of 0 of pair `k`'s ventral neuron after `t_min`.
fn firings(r: &undulate_body::Simulated, k: usize, t_min: f64) -> usize {
    let t = r.times();
    let v = r
        .run
        .trajectory
        .v(r.run.network.find(k, Side::Ventral).unwrap());
    (1..v.len())
        .filter(|&i| t[i] > t_min && v[i - 1] < 0.0 && v[i] >= 0.0)
        .count()
}

#[test]
fn feedback_carries_the_wave_where_the_gap_junctions_alone_do_not() {
    // At coupling.gap = 0.02 the head's wave does not get past the head pair through the gap
    // junctions; with a small same-side (Wen-type) anterior feedback every pair fires.
    let mut m = elastic(400.0);
    m.coupling.gap = 0.02;
    let alone = undulate_body::simulate(&m).unwrap();
    m.proprioception.gain = 0.05;
    let fed = undulate_body::simulate(&m).unwrap();
    let head = firings(&fed, 0, 200.0);
    assert!(head >= 4, "the head CPG runs: {head} firings");
    for k in 1..12 {
        assert_eq!(
            firings(&alone, k, 200.0),
            0,
            "pair {k} fired without feedback"
        );
        let f = firings(&fed, k, 200.0);
        assert!(f >= 3, "pair {k}: {f} firings with feedback (head {head})");
    }
}

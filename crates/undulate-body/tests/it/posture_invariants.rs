//! Posture invariants on drives from a real simulation and on arbitrary drives.

use undulate_body::muscles::Muscles;
use undulate_body::posture::{Body, SKELETON_POINTS, frame_indices, skeletons};
use undulate_core::model::BodyConfig;
use undulate_core::{Model, simulate};

/// Arc length along the spline between parameters, by a fine polyline (independent of the
/// library's quadrature).
fn polyline_arc(p: &undulate_body::posture::Posture, a: f64, b: f64, steps: usize) -> f64 {
    let c = p.curve();
    let mut prev = c.point(a);
    let mut total = 0.0;
    for k in 1..=steps {
        let q = c.point(a + (b - a) * k as f64 / steps as f64);
        total += (q[0] - prev[0]).hypot(q[1] - prev[1]);
        prev = q;
    }
    total
}

fn check(body: &Body, drive: &[f64]) {
    let p = body.posture(drive).unwrap();
    let seg = body.length / body.segments as f64;
    assert_eq!(p.nodes.len(), body.segments + 1);
    assert_eq!(p.nodes[0], [0.0, 0.0], "head at the origin");
    for w in p.nodes.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        assert!(
            (l - seg).abs() < 1e-14 * body.length,
            "node spacing {l} vs {seg}"
        );
    }
    let sk = p.skeleton();
    assert_eq!(sk.points.len(), SKELETON_POINTS);
    assert_eq!(sk.head(), [0.0, 0.0]);
    // Equal spacing in arc length: measure each piece along the spline independently.
    let total_param = body.length;
    let params: Vec<f64> = (0..SKELETON_POINTS)
        .map(|k| p.curve().param_at_arc(sk.length * k as f64 / 48.0))
        .collect();
    let want = sk.length / 48.0;
    for k in 0..48 {
        let l = polyline_arc(&p, params[k], params[k + 1], 2000);
        assert!(
            (l - want).abs() < 1e-6 * body.length,
            "piece {k}: {l} vs {want}"
        );
        let pt = p.curve().point(params[k + 1]);
        assert!(
            (pt[0] - sk.points[k + 1][0]).abs() < 1e-12
                && (pt[1] - sk.points[k + 1][1]).abs() < 1e-12
        );
    }
    // the total also agrees with the independent measurement
    let total = polyline_arc(&p, 0.0, total_param, 200_000);
    assert!(
        (total - sk.length).abs() < 1e-6 * body.length,
        "{total} vs {}",
        sk.length
    );
    // The spline is at least as long as the chain of nodes, and the last point is the tail node.
    assert!(sk.length >= body.length - 1e-12);
    let tail = *p.nodes.last().unwrap();
    let last = *sk.points.last().unwrap();
    assert!((tail[0] - last[0]).abs() < 1e-12 && (tail[1] - last[1]).abs() < 1e-12);
}

#[test]
fn straight_for_zero_drive() {
    let body = Body::new(&BodyConfig::default(), 12).unwrap();
    let sk = body.posture(&[0.0; 12]).unwrap().skeleton();
    for (k, p) in sk.points.iter().enumerate() {
        assert!(
            (p[0] - k as f64 / 48.0).abs() < 1e-12 && p[1].abs() < 1e-15,
            "point {k}: {p:?}"
        );
    }
    assert!((sk.length - 1.0).abs() < 1e-12);
}

#[test]
fn invariants_on_arbitrary_drives() {
    let mut cfg = BodyConfig::default();
    for (pairs, segments, length) in [
        (12, 0, 1.0),
        (12, 30, 2.5),
        (6, 0, 1.0),
        (2, 0, 1.0),
        (1, 0, 1.0),
        (3, 7, 0.3),
    ] {
        cfg.segments = segments;
        cfg.length = length;
        let body = Body::new(&cfg, pairs).unwrap();
        for seed in 0..5u64 {
            // deterministic pseudo-random drives in [-1.5, 1.5]
            let mut x = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let drive: Vec<f64> = (0..pairs)
                .map(|_| {
                    x = x
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((x >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.5
                })
                .collect();
            check(&body, &drive);
        }
    }
}

#[test]
fn invariants_on_the_simulated_worm() {
    let mut model = Model::paper();
    model.simulation.t_end = 400.0;
    model.simulation.samples = 4001;
    let run = simulate(&model).unwrap();
    let m = Muscles::from_trajectory(&run.trajectory, &run.network, &model.muscles).unwrap();
    let body = Body::new(&model.body, m.pairs()).unwrap();
    for i in frame_indices(&m.t, 300.0, 400.0, 12.5) {
        check(&body, &m.at(i));
    }
    // the worm bends both ways over a cycle: the tail's y changes sign
    let frames = frame_indices(&m.t, 300.0, 400.0, 1.0);
    let sk = skeletons(&m, &body, &frames).unwrap();
    let ys: Vec<f64> = sk.iter().map(|s| s.points[24][1]).collect();
    assert!(
        ys.iter().any(|&y| y > 0.05) && ys.iter().any(|&y| y < -0.05),
        "{ys:?}"
    );
}

#[test]
fn remove_heading_keeps_head_and_shape() {
    let mut cfg = BodyConfig::default();
    let drive = [0.3, 0.8, -0.2, 0.5];
    let a = Body::new(&cfg, 4).unwrap().posture(&drive).unwrap();
    cfg.remove_heading = true;
    let b = Body::new(&cfg, 4).unwrap().posture(&drive).unwrap();
    assert_eq!(b.nodes[0], [0.0, 0.0]);
    assert!(b.angles.iter().sum::<f64>().abs() < 1e-14);
    // same shape: distances between nodes are preserved by the rotation
    let d = |p: &[[f64; 2]], i: usize, j: usize| (p[i][0] - p[j][0]).hypot(p[i][1] - p[j][1]);
    assert!((d(&a.nodes, 0, 4) - d(&b.nodes, 0, 4)).abs() < 1e-14);
}

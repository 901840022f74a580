//! Unit tests of the Lyapunov estimators and the delay machinery they share.

use super::benettin::*;
use super::rosenstein::*;
use crate::delay::*;

#[test]
fn orthonormalise_returns_growths() {
    let mut u = vec![3.0, 0.0, 0.0, 1.0, 2.0, 0.0];
    let r = orthonormalise(&mut u, 3, 2);
    assert!((r[0] - 3.0).abs() < 1e-15 && (r[1] - 2.0).abs() < 1e-15);
    assert_eq!(u, vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
}

/// The neighbour search as it was, a scan over every pair, for the tree to agree with.
fn brute_force_neighbours(x: &[f64], emb: usize, lag: usize, m: usize, tsep: usize) -> Vec<usize> {
    brute_force_beyond(x, emb, lag, m, tsep, 0.0)
}

/// The same among the points at least `min_dist` away.
fn brute_force_beyond(
    x: &[f64],
    emb: usize,
    lag: usize,
    m: usize,
    tsep: usize,
    min_dist: f64,
) -> Vec<usize> {
    (0..m)
        .map(|i| {
            let mut best = (f64::INFINITY, 0usize);
            for j in 0..m {
                if i.abs_diff(j) <= tsep {
                    continue;
                }
                let dd = dist(x, i, j, emb, lag);
                if dd >= min_dist && dd < best.0 {
                    best = (dd, j);
                }
            }
            best.1
        })
        .collect()
}

/// Reproducible uniform noise in [-0.5, 0.5) (xorshift64), for test series.
fn uniform_noise() -> impl FnMut() -> f64 {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

#[test]
fn the_tree_finds_the_neighbours_the_scan_finds() {
    // A noisy oscillation, a chaotic map, and a coarsely quantised series full of ties.
    let mut noise = uniform_noise();
    let sine: Vec<f64> = (0..3000)
        .map(|i| (i as f64 * 0.07).sin() + 0.05 * noise())
        .collect();
    let mut logistic = vec![0.1234];
    for _ in 0..2500 {
        let v = *logistic.last().unwrap();
        logistic.push(4.0 * v * (1.0 - v));
    }
    let quantised: Vec<f64> = sine.iter().map(|v| (v * 8.0).round() / 8.0).collect();
    for x in [&sine, &logistic, &quantised] {
        for (emb, lag, tsep) in [(1, 1, 0), (2, 1, 10), (3, 5, 90), (7, 2, 40)] {
            let m = embed_len(x.len(), emb, lag).unwrap();
            let tree: Vec<usize> = nearest_neighbours(x, emb, lag, m, tsep, 0..m, 0)
                .into_iter()
                .map(|(_, j)| j)
                .collect();
            assert_eq!(
                tree,
                brute_force_neighbours(x, emb, lag, m, tsep),
                "emb {emb} lag {lag} tsep {tsep}"
            );
            // Outside a ball too (estimate_series' pairs above the noise floor).
            let beyond: Vec<usize> = nearest_neighbours_beyond(x, emb, lag, m, tsep, 0.05, 0..m, 0)
                .into_iter()
                .map(|(_, j)| j)
                .collect();
            assert_eq!(
                beyond,
                brute_force_beyond(x, emb, lag, m, tsep, 0.05),
                "emb {emb} lag {lag} tsep {tsep}, beyond 0.05"
            );
        }
    }
    // Wider embeddings scan; the same answers either way.
    let m = embed_len(sine.len(), TREE_MAX_DIM + 1, 1).unwrap();
    let wide: Vec<usize> = nearest_neighbours(&sine, TREE_MAX_DIM + 1, 1, m, 5, 0..m, 0)
        .into_iter()
        .map(|(_, j)| j)
        .collect();
    assert_eq!(
        wide,
        brute_force_neighbours(&sine, TREE_MAX_DIM + 1, 1, m, 5)
    );
}

/// The tree's pruning by bounding boxes (a subtree wholly farther than the best so far, wholly
/// outside a radius, or wholly inside the excluded ball) drops no answer: on white noise, where
/// the ball of a large `min_dist` holds most points, and on a quantised sine full of ties.
#[test]
fn the_tree_finds_every_point_within_a_radius_and_beyond_a_ball_as_the_scan_does() {
    let mut noise = uniform_noise();
    let white: Vec<f64> = (0..2000).map(|_| noise()).collect();
    let quantised: Vec<f64> = (0..2000)
        .map(|i| ((i as f64 * 0.07).sin() * 4.0).round() / 4.0)
        .collect();
    for x in [&white, &quantised] {
        for (emb, lag, tsep) in [(2, 1, 3), (4, 2, 10), (8, 1, 20)] {
            let m = embed_len(x.len(), emb, lag).unwrap();
            let scale = (emb as f64).sqrt() * 0.29;
            for frac in [0.3, 1.0, 2.0] {
                let min_dist = frac * scale;
                let tree: Vec<(f64, usize)> =
                    nearest_neighbours_beyond(x, emb, lag, m, tsep, min_dist, 0..m, usize::MAX);
                let scan: Vec<(f64, usize)> = (0..m)
                    .map(|i| {
                        let mut best = (f64::INFINITY, usize::MAX);
                        for j in 0..m {
                            let d = dist(x, i, j, emb, lag);
                            if i.abs_diff(j) > tsep && d >= min_dist && d < best.0 {
                                best = (d, j);
                            }
                        }
                        best
                    })
                    .collect();
                assert_eq!(
                    tree, scan,
                    "emb {emb} lag {lag} tsep {tsep} beyond {min_dist}"
                );
            }
            let tree = DelayTree::new(x, emb, lag, m);
            for radius in [0.2 * scale, 0.6 * scale] {
                for i in (0..m).step_by(7) {
                    let mut found = Vec::new();
                    tree.within(i, radius, tsep, &mut found);
                    found.sort_by_key(|&(_, j)| j);
                    let scan: Vec<(f64, usize)> = (0..m)
                        .filter(|&j| i.abs_diff(j) > tsep)
                        .map(|j| (dist(x, i, j, emb, lag), j))
                        .filter(|&(d, _)| d <= radius)
                        .collect();
                    assert_eq!(found, scan, "emb {emb} lag {lag} point {i} within {radius}");
                }
            }
        }
    }
}

#[test]
fn constant_series_and_short_fits_are_errors() {
    let e = rosenstein(&[0.25; 500], 1.0, &RosensteinOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "the series is constant (every sample is 0.25): it has no divergence to measure"
    );
    let x: Vec<f64> = (0..500).map(|i| (i as f64 * 0.3).sin()).collect();
    for len in [0, 1] {
        let opts = RosensteinOptions {
            trajectory_len: len,
            ..Default::default()
        };
        let e = rosenstein(&x, 1.0, &opts).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("trajectory_len = {len} must be at least 2")),
            "{e}"
        );
    }
    // A series that repeats exactly: every neighbour sits on its point.
    let periodic: Vec<f64> = (0..600).map(|i| [0.0, 1.0, 3.0, 2.0][i % 4]).collect();
    let opts = RosensteinOptions {
        emb_dim: Some(2),
        lag: Some(1),
        min_tsep: Some(4),
        trajectory_len: 5,
        ..Default::default()
    };
    let e = rosenstein(&periodic, 1.0, &opts).unwrap_err().to_string();
    assert!(
        e.starts_with("every neighbour coincides with its point"),
        "{e}"
    );
}

#[test]
fn bad_inputs_are_errors() {
    assert!(rosenstein(&[1.0, f64::NAN, 2.0], 1.0, &RosensteinOptions::default()).is_err());
    assert!(rosenstein(&[1.0; 5], 1.0, &RosensteinOptions::default()).is_err());
    let opts = BenettinOptions {
        exponents: 4,
        ..Default::default()
    };
    assert!(
        benettin(
            &Lorenz::default(),
            &[1.0, 1.0, 1.0],
            &opts,
            &undulate_core::solver::CrateIntegrator
        )
        .is_err()
    );
}

#[test]
fn a_shifted_orbit_gives_aligned_dist_bit_for_bit() {
    // A sampled flow with a little noise, so that alignments land all over (-1, 1).
    let mut noise = uniform_noise();
    let x: Vec<f64> = (0..4000)
        .map(|i| (i as f64 * 0.05).sin() + 0.3 * (i as f64 * 0.131).cos() + 0.01 * noise())
        .collect();
    let (emb, lag, steps) = (4, 7, 40);
    let width = steps + (emb - 1) * lag;
    let mut checked = 0;
    for (i, j) in [
        (100, 1357),
        (250, 2903),
        (3000, 1200),
        (17, 3800),
        (500, 3950),
    ] {
        let tau = alignment(&x, i, j, emb, lag);
        if tau == 0.0 {
            continue;
        }
        let mut orbit = Vec::new();
        shifted_orbit(&x, j, tau, width.min(x.len() - j), &mut orbit);
        for k in 0..steps {
            if j + k + (emb - 1) * lag >= x.len() {
                break;
            }
            let along = aligned_dist_along(&x, i + k, &orbit, k, emb, lag);
            let direct = aligned_dist(&x, i + k, j + k, tau, emb, lag);
            assert_eq!(
                along.to_bits(),
                direct.to_bits(),
                "pair ({i}, {j}) step {k}"
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked} distances compared");
}

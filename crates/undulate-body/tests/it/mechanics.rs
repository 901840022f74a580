//! The elastic body (`undulate_body::mechanics`) against what is known without it: beam theory
//! for a static load, relaxation to straight, the energy balance, the kinematic posture in the
//! limit of vanishing drag, the open-loop resistive-force track of its own postures, and the
//! locked CPG crawling on agar at real speeds.

use undulate_body::locomotion::{Environment, Locomotion};
use undulate_body::mechanics::{DrivenRod, Rod};
use undulate_body::posture::{Body, frame_indices};
use undulate_core::model::{BodyConfig, Mechanics};
use undulate_core::solver::{Integrator, NativeIntegrator, SolverSettings, TimeGrid};
use undulate_core::{Model, model::EnvironmentConfig};

const L: f64 = 1e-3; // body length (m)

fn rod(n: usize, medium: f64) -> Rod {
    let mut m = Model::paper();
    m.environment.medium = medium;
    Rod::of_model(&m, n).unwrap()
}

fn settings() -> SolverSettings {
    SolverSettings {
        rtol: 1e-9,
        atol: 1e-12,
        ..SolverSettings::tight()
    }
}

/// The bending stiffness EI (N m^2) of a rod made by `Rod::of_model` at `L`.
fn ei(rod: &Rod) -> f64 {
    rod.stiffness * L.powi(3) / rod.segments as f64
}

#[test]
fn a_uniform_couple_bends_to_curvature_m_over_ei() {
    // Pure bending: equal and opposite moments at the ends give a uniform curvature M / EI at
    // any amplitude (the discrete rod's joints each carry the same moment). kappa L = 3 is a
    // half-closed arc.
    for medium in [0.0, 1.0] {
        let n = 24;
        let r = rod(n, medium);
        let m = 3.0 * ei(&r) / L;
        let sys = DrivenRod {
            rod: r,
            preferred: |_t: f64, p: &mut [f64]| p.fill(0.0),
            load: r.end_couple(m, L),
        };
        let y0 = vec![0.0; n + 2];
        let s = NativeIntegrator
            .solve(&sys, &y0, &TimeGrid::new(0.0, 200.0, 3), &settings())
            .unwrap();
        let y = s.state(2);
        let expect = m / ei(&r); // curvature (1/m)
        for j in 1..n {
            let kappa = (y[2 + j] - y[1 + j]) / (L / n as f64);
            assert!(
                (kappa / expect - 1.0).abs() < 1e-6,
                "medium {medium}, joint {j}: curvature {kappa} vs M/EI = {expect}"
            );
        }
    }
}

#[test]
fn without_drive_or_load_it_relaxes_to_straight_and_energy_only_falls() {
    for medium in [0.0, 0.3, 1.0] {
        let n = 12;
        let r = rod(n, medium);
        let sys = DrivenRod {
            rod: r,
            preferred: |_t: f64, p: &mut [f64]| p.fill(0.0),
            load: Vec::new(),
        };
        let mut y0 = vec![0.0; n + 2];
        for j in 0..n {
            y0[2 + j] = 1.2 * (0.9 * j as f64).sin() + 0.1 * j as f64;
        }
        let t_end = 60.0;
        let samples = 12001;
        let s = NativeIntegrator
            .solve(&sys, &y0, &TimeGrid::new(0.0, t_end, samples), &settings())
            .unwrap();
        let zero = vec![0.0; n - 1];
        let energy: Vec<f64> = (0..samples)
            .map(|i| r.energy(&s.state(i)[2..], &zero))
            .collect();
        let power: Vec<f64> = (0..samples)
            .map(|i| {
                let y = s.state(i);
                let mut dy = vec![0.0; n + 2];
                r.rates(&y[2..], &zero, &[], &mut dy);
                r.dissipation(&y[2..], &dy)
            })
            .collect();
        let dt = t_end / (samples - 1) as f64;
        let mut dissipated = 0.0;
        for i in 1..samples {
            assert!(power[i] >= 0.0, "negative dissipation {}", power[i]);
            // The integrator resolves each angle to rtol times its size (the rigid rotation
            // included), so bends below about 1e-5 of the start's are the solver's error:
            // checked down to 1e-10 of the starting energy.
            assert!(
                energy[i - 1] < 1e-10 * energy[0] || energy[i] <= energy[i - 1] * (1.0 + 1e-12),
                "medium {medium}: energy grew at sample {i}: {} -> {}",
                energy[i - 1],
                energy[i]
            );
            dissipated += 0.5 * dt * (power[i] + power[i - 1]);
            // What was stored is what was dissipated (trapezoid rule over the samples).
            if i == 200 {
                let lost = energy[0] - energy[i];
                assert!(
                    (dissipated / lost - 1.0).abs() < 2e-3,
                    "medium {medium}: dissipated {dissipated}, energy lost {lost}"
                );
            }
        }
        let last = s.state(samples - 1);
        let bend = (1..n)
            .map(|j| (last[2 + j] - last[1 + j]).abs())
            .fold(0.0, f64::max);
        println!(
            "medium {medium}: energy {:.3e} -> {:.3e}, largest bend {bend:.2e}",
            energy[0],
            energy[samples - 1]
        );
        assert!(bend < 1e-6, "medium {medium}: still bent by {bend} rad");
        assert!(energy[samples - 1] < 1e-10 * energy[0]);
    }
}

/// The kinematic body's preferred bends for the travelling drive `b_k = sin(w t - 2 pi k / P)`.
/// `rod` (of `segments` segments) bent towards `scale` times a travelling wave of drive over
/// `pairs` pairs at angular frequency `w`, joint `j` following pair `(j + 1) pairs / segments`.
fn driven_by_travelling_wave(
    rod: Rod,
    segments: usize,
    pairs: usize,
    w: f64,
    scale: f64,
) -> DrivenRod<impl Fn(f64, &mut [f64])> {
    DrivenRod {
        rod,
        preferred: move |t: f64, p: &mut [f64]| {
            let b = travelling_drive(t, pairs, w);
            for (j, x) in p.iter_mut().enumerate() {
                *x = scale * b[(j + 1) * pairs / segments];
            }
        },
        load: Vec::new(),
    }
}

fn travelling_drive(t: f64, pairs: usize, w: f64) -> Vec<f64> {
    (0..pairs)
        .map(|k| (w * t - std::f64::consts::TAU * k as f64 / pairs as f64).sin())
        .collect()
}

#[test]
fn vanishing_drag_reproduces_the_kinematic_posture() {
    // With drag a millionth of agar's and a fast tissue (E / eta = 1000 per second), the rod's
    // shape follows the muscles' preferred one with a lag of about w eta / E: the kinematic
    // body's shape (compared up to the rigid motion, which the kinematic body does not have).
    let pairs = 12;
    let body = Body::new(&BodyConfig::default(), pairs).unwrap();
    let scale = body.kappa * pairs as f64 / body.segments as f64;
    let w = std::f64::consts::PI; // a 2 s period
    let agar = Environment::from_medium(1.0);
    let env = Environment {
        c_tangential: agar.c_tangential * 1e-6,
        c_normal: agar.c_normal * 1e-6,
    };
    let i = std::f64::consts::PI * (40e-6f64).powi(4) / 4.0;
    let (e, eta) = (1e5, 100.0);
    let r = Rod::new(body.segments, env, e * i, eta * i, L);
    let sys = driven_by_travelling_wave(r, body.segments, pairs, w, scale);
    let y0 = vec![0.0; body.segments + 2];
    let grid = TimeGrid::new(0.0, 3.0, 31);
    let s = NativeIntegrator
        .solve(&sys, &y0, &grid, &settings())
        .unwrap();
    let lag = w * eta / e;
    let mut worst: f64 = 0.0;
    for i in 20..31 {
        let t = grid.time(i);
        let kin = Body::new(&BodyConfig::default(), pairs)
            .unwrap()
            .angles(&travelling_drive(t, pairs, w))
            .unwrap();
        let th = &s.state(i)[2..];
        for j in 1..body.segments {
            let a = th[j] - th[0];
            let b = kin[j] - kin[0];
            worst = worst.max((a - b).abs());
        }
    }
    // Each joint lags by at most about lag * (its amplitude, scale); the relative angle sums
    // the segments' joints.
    let bound = 2.0 * lag * scale * body.segments as f64;
    println!("largest shape difference {worst:.2e} rad (bound {bound:.2e})");
    assert!(worst < bound, "{worst} >= {bound}");
}

#[test]
fn its_track_is_the_open_loop_rft_track_of_its_own_postures() {
    // The rod balances drag against internal forces that sum to zero, so its rigid motion is
    // the one resistive force theory (undulate_body::locomotion) finds for its sequence of
    // shapes: the closed loop and the open loop agree on the same postures.
    let n = 24;
    let pairs = 12;
    let r = rod(n, 1.0);
    let w = std::f64::consts::PI;
    let scale = 0.5 * pairs as f64 / n as f64;
    let sys = driven_by_travelling_wave(r, n, pairs, w, scale);
    let frames = 401;
    let grid = TimeGrid::new(0.0, 8.0, frames);
    let s = NativeIntegrator
        .solve(&sys, &vec![0.0; n + 2], &grid, &settings())
        .unwrap();
    let ds = 1.0 / n as f64;
    let postures: Vec<Vec<[f64; 2]>> = (0..frames)
        .map(|i| {
            let th = &s.state(i)[2..];
            let mut p = vec![[0.0, 0.0]];
            for &a in th {
                let q = p[p.len() - 1];
                p.push([q[0] + ds * a.cos(), q[1] + ds * a.sin()]);
            }
            p
        })
        .collect();
    let times = grid.times();
    let env = Environment::from_medium(1.0);
    // From the first frame on: the open loop starts from the rod's own pose at t = 0.
    let open = Locomotion::solve(&postures, &times, &env).unwrap();
    let head = |i: usize| [s.state(i)[0], s.state(i)[1]];
    let d_rod = [
        head(frames - 1)[0] - head(0)[0],
        head(frames - 1)[1] - head(0)[1],
    ];
    let d_open = open.origins[frames - 1];
    let dist = d_rod[0].hypot(d_rod[1]);
    let diff = (d_rod[0] - d_open[0]).hypot(d_rod[1] - d_open[1]);
    println!(
        "head displacement: rod {d_rod:?}, open loop {d_open:?} (body lengths), difference {:.2} %",
        100.0 * diff / dist
    );
    assert!(dist > 0.05, "the rod should crawl: {dist}");
    assert!(diff < 0.02 * dist, "rod {d_rod:?} vs open loop {d_open:?}");
    assert!(open.headings[frames - 1].abs() < 0.1);
}

#[test]
fn locked_cpg_crawls_forward_on_agar_at_real_speeds() {
    let mut model = Model::paper();
    model.coupling.gap = 0.07;
    model.body.mechanics = Mechanics::Elastic;
    model.environment = EnvironmentConfig {
        medium: 1.0,
        ..EnvironmentConfig::default()
    };
    model.simulation.t_end = 1000.0;
    model.simulation.samples = 10001;
    let run = undulate_body::simulate(&model).unwrap();
    let period = 37.685;
    let frames = frame_indices(run.times(), 500.0, 500.0 + 12.0 * period, 0.0);
    let track = run.body.as_ref().unwrap().track(&frames).unwrap();
    let s = track.summary(
        model.body.length,
        model.body.length_mm,
        model.environment.seconds_per_unit,
        Some(period),
        None,
    );
    println!(
        "elastic body, agar: {:.4} mm/s, {:.4} body lengths/cycle, {} steps",
        s.speed_mm_per_s,
        s.speed_body_lengths_per_cycle.unwrap(),
        run.run.trajectory.stats.steps
    );
    assert!(
        (0.1..=0.3).contains(&s.speed_mm_per_s),
        "agar speed {} mm/s outside 0.1-0.3 (real crawlers)",
        s.speed_mm_per_s
    );
}

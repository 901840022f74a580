//! The paper's CPG, locked by its gap junctions (`coupling.gap = 0.07`), on agar: the body must
//! crawl forward (head first) at the speed of real crawlers, 0.1-0.3 mm/s (Fang-Yen et al. 2010
//! measured about 0.22 mm/s), at the documented time scale (`environment.seconds_per_unit`) and
//! body length (`body.length_mm`).

use undulate_body::locomotion::{Environment, Locomotion, of_run};
use undulate_body::posture::frame_indices;
use undulate_core::{Model, simulate};

fn crawl(medium: f64) -> (f64, f64, f64) {
    let mut model = Model::paper();
    model.coupling.gap = 0.07;
    model.environment.medium = medium;
    model.simulation.t_end = 1000.0;
    model.simulation.samples = 10001;
    let run = simulate(&model).unwrap();
    // Past the transient, over whole cycles of the paper's 37.7-unit period (6 cycles).
    let period = 37.685;
    let frames = frame_indices(&run.trajectory.t, 500.0, 500.0 + 12.0 * period, 0.0);
    let (track, sk) = of_run(&model, &run.network, &run.trajectory, &frames).unwrap();
    let s = track.summary(
        model.body.length,
        model.body.length_mm,
        model.environment.seconds_per_unit,
        Some(period),
        None,
    );
    // The same track from the solver called directly.
    let points: Vec<Vec<[f64; 2]>> = sk.iter().map(|s| s.points.clone()).collect();
    let again = Locomotion::solve(
        &points,
        &track.times,
        &Environment::from_config(&model.environment).unwrap(),
    )
    .unwrap();
    assert_eq!(again, track);
    println!(
        "medium {medium}: {:.4} mm/s, {:.4} body lengths/cycle, path {:.3} mm over {:.1} s",
        s.speed_mm_per_s,
        s.speed_body_lengths_per_cycle.unwrap(),
        s.path_mm,
        s.duration_s
    );
    (
        s.speed_mm_per_s,
        s.speed_body_lengths_per_cycle.unwrap(),
        s.path_mm,
    )
}

#[test]
fn locked_cpg_crawls_forward_on_agar_at_real_speeds() {
    let (agar, per_cycle, _) = crawl(1.0);
    assert!(
        (0.1..=0.3).contains(&agar),
        "agar speed {agar} mm/s outside 0.1-0.3 (real crawlers)"
    );
    assert!(per_cycle > 0.0);
    // In water the same gait slips much more: far slower.
    let (water, _, _) = crawl(0.0);
    assert!(water.abs() < 0.5 * agar, "water {water} vs agar {agar}");
}

//! Gait adaptation (docs/gait.md): the proprioceptive variant (`examples/gait-proprioception.toml`:
//! bistable motor neurons, each pair flipped by the stretch of its own bend, no head CPG) on
//! three media, water, half way and agar, through the sweep's closed-loop path.
//!
//! Fang-Yen et al. (2010) measured both frequency and wavelength falling as the drag rises
//! (about 1.7-2 Hz and 1.5 body lengths in buffer, 0.3-0.5 Hz and 0.65 on agar). In this variant
//! no neuron has a period of its own: each half-cycle lasts as long as the body takes to bend
//! from one switching curvature to the other, which grows with the drag, so both fall. The test
//! records that behaviour and that the rhythm needs the feedback; it fails if either trend stops
//! or weakens past the stated margins (then docs/gait.md must be re-stated).

use undulate_sweep::runner::compute_rows;
use undulate_sweep::spec::Spec;
use undulate_sweep::table::Cell;

fn f(row: &[(String, Cell)], key: &str) -> Option<f64> {
    row.iter().find(|c| c.0 == key).and_then(|c| c.1.as_f64())
}

/// The example's spec over `media`, with `extra` appended to its `set` list.
fn rows_of(media: &str, extra: &[&str]) -> Vec<Vec<(String, Cell)>> {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/gait-proprioception.toml"
    );
    let text = std::fs::read_to_string(file).unwrap();
    let (head, _) = text.split_once("[parameters]").unwrap();
    let mut head = head.trim_end().to_string();
    // The `set` list ends with its closing bracket; extra overrides go in before it.
    assert!(head.ends_with(']'), "the example's set list comes last");
    head.pop();
    for e in extra {
        head.push_str(&format!("    {e:?},\n"));
    }
    let text = format!("{head}]\n\n[parameters]\n\"environment.medium\" = [{media}]\n");
    let spec = Spec::parse(&text, "gait-proprioception.toml", None).unwrap();
    let n = media.split(',').count() as u64;
    compute_rows(&spec, &(0..n).collect::<Vec<_>>())
}

#[test]
fn the_proprioceptive_rhythm_slows_and_its_wave_shortens_with_drag() {
    let rows = rows_of("0.0, 0.5, 1.0", &[]);
    let mut freq = Vec::new();
    let mut lambda = Vec::new();
    for r in &rows {
        assert_eq!(f(r, "error"), None, "{r:?}");
        freq.push(f(r, "body_wave.frequency_hz").expect("a rhythm"));
        lambda.push(f(r, "body_wave.wavelength_body_lengths").expect("a travelling wave"));
        assert!(
            f(r, "locomotion.speed_mm_per_s").unwrap() > 0.0,
            "head first"
        );
        // Every pair takes part: the tail's bend is not far below the middle's.
        let mid = f(r, "body_wave.curvature_amplitude.6").unwrap();
        let tail = f(r, "body_wave.curvature_amplitude.10").unwrap();
        assert!(mid > 2.0 && tail > 0.5 * mid, "{mid} {tail}");
    }
    println!("frequency (Hz) {freq:?}, wavelength (body lengths) {lambda:?}");
    // The frequency falls at every step and by more than 25 % from water to agar (measured
    // 1.44, 1.15, 0.98 Hz: -32 %)...
    assert!(freq[0] > freq[1] && freq[1] > freq[2], "{freq:?}");
    assert!(freq[2] < 0.75 * freq[0], "{freq:?}");
    // ... and the wave shortens at every step, to less than half (1.58, 0.67, 0.62 body lengths).
    assert!(lambda[0] > lambda[1] && lambda[1] > lambda[2], "{lambda:?}");
    assert!(lambda[2] < 0.5 * lambda[0], "{lambda:?}");
    // Water's wave is near the measured 1.5 body lengths, agar's near 0.65.
    assert!((1.2..1.9).contains(&lambda[0]), "{lambda:?}");
    assert!((0.5..0.8).contains(&lambda[2]), "{lambda:?}");
}

#[test]
fn without_the_feedback_no_neuron_switches() {
    // No CPG anywhere: with the gain at zero every neuron keeps its initial state (the ventral
    // command) and the body has no rhythm, in water and on agar.
    for r in rows_of("0.0, 1.0", &["proprioception.gain=0"]) {
        assert_eq!(f(&r, "error"), None, "{r:?}");
        for i in 0..24 {
            assert_eq!(
                f(&r, &format!("neurons.{i}.firings")),
                Some(0.0),
                "neuron {i}"
            );
        }
        let amp = f(&r, "body_wave.curvature_amplitude.6").unwrap_or(0.0);
        assert!(
            f(&r, "body_wave.frequency_hz").is_none() || amp < 1e-3,
            "{r:?}"
        );
    }
}

//! Sweeps of elastic models (`body.mechanics = "elastic"`): every run goes through the closed
//! loop (neurons, muscles and body in one system), and its row is what `analyze` reports of
//! the same model: the wave metrics of the neurons, the `locomotion` object of the mechanical
//! track and the body's curvature wave, bit for bit. Lesions, noise replicates and both engines
//! work on it as on the network alone.

use undulate_analysis::report::{ReportOptions, analyze};
use undulate_core::output::Provenance;
use undulate_sweep::runner::compute_rows;
use undulate_sweep::spec::Spec;
use undulate_sweep::table::Cell;

const ELASTIC: &str = "set = [\"body.mechanics=\\\"elastic\\\"\", \"coupling.gap=0.07\", \
                       \"simulation.t_end=300\", \"simulation.samples=3001\"]\n";

fn cell<'a>(row: &'a [(String, Cell)], key: &str) -> &'a Cell {
    &row.iter()
        .find(|c| c.0 == key)
        .unwrap_or_else(|| panic!("no column {key}"))
        .1
}

#[test]
fn an_elastic_row_is_what_analyze_reports_of_the_same_model() {
    let text = format!("{ELASTIC}[parameters]\n\"environment.medium\" = [0.0, 1.0]\n");
    let spec = Spec::parse(&text, "elastic.toml", None).unwrap();
    let rows = compute_rows(&spec, &[0, 1]);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(*cell(row, "error"), Cell::Null, "{row:?}");
        let model = spec.run_model(&spec.run(i as u64)).unwrap();
        let sim = undulate_body::simulate(&model).unwrap();
        let opts = ReportOptions {
            lyapunov_time: 0.0,
            seconds_per_unit: model.environment.seconds_per_unit,
            ..ReportOptions::default()
        };
        let prov = Provenance::new(&model, "<default model>", &[]);
        let r = analyze(&model, prov, &sim, &opts).unwrap();
        let loco = r.locomotion.as_ref().expect("a locomotion record");
        let wave = r.body_wave.as_ref().expect("the body's wave");
        let f = |c: &Cell| c.as_f64();
        assert_eq!(f(cell(row, "period")), r.metrics.period);
        assert_eq!(
            f(cell(row, "wavelength_body_lengths")),
            r.metrics.wavelength_body_lengths
        );
        assert_eq!(
            f(cell(row, "locomotion.speed_mm_per_s")),
            Some(loco.summary.speed_mm_per_s)
        );
        assert_eq!(f(cell(row, "locomotion.slip")), loco.summary.slip);
        assert_eq!(
            f(cell(row, "locomotion.speed_body_lengths_per_cycle")),
            loco.summary.speed_body_lengths_per_cycle
        );
        assert_eq!(f(cell(row, "body_wave.frequency_hz")), wave.frequency_hz);
        assert_eq!(
            f(cell(row, "body_wave.wavelength_body_lengths")),
            wave.wavelength_body_lengths
        );
        for (k, a) in wave.curvature_amplitude.iter().enumerate() {
            assert_eq!(
                f(cell(row, &format!("body_wave.curvature_amplitude.{k}"))),
                Some(*a)
            );
        }
        assert!(wave.frequency_hz.is_some() && loco.summary.speed_mm_per_s.is_finite());
    }
    // The locked CPG's rhythm does not feel the body: the same period in water and on agar
    // (without feedback the neurons' equations do not see the body), to the integrator's
    // tolerance since the neurons share the step control with the body; the body moves
    // differently.
    let (p0, p1) = (
        cell(&rows[0], "period").as_f64().unwrap(),
        cell(&rows[1], "period").as_f64().unwrap(),
    );
    assert!((p0 - p1).abs() < 1e-6 * p0, "{p0} vs {p1}");
    assert_ne!(
        cell(&rows[0], "locomotion.speed_mm_per_s"),
        cell(&rows[1], "locomotion.speed_mm_per_s")
    );
}

#[test]
fn lesions_noise_and_engines_work_on_the_closed_loop() {
    let text = format!(
        "{ELASTIC}seed = 3\n[noise]\nstrength = 0.02\nreplicates = 2\n\
         [parameters]\n\"environment.medium\" = [1.0]\n\
         [[lesions]]\nname = \"cut\"\nremove_gap_below = 6\n"
    );
    let spec = Spec::parse(&text, "noisy.toml", None).unwrap();
    let all: Vec<u64> = (0..spec.total_runs()).collect();
    assert_eq!(all.len(), 4); // intact and lesioned, two replicates each
    let rows = compute_rows(&spec, &all);
    for r in &rows {
        assert_eq!(*cell(r, "error"), Cell::Null, "{r:?}");
        assert!(cell(r, "locomotion.speed_mm_per_s").as_f64().is_some());
    }
    // Reproducible from the seed; replicates differ.
    assert_eq!(rows, compute_rows(&spec, &all));
    assert_ne!(
        cell(&rows[0], "locomotion.path_mm"),
        cell(&rows[1], "locomotion.path_mm")
    );
    // Without noise, the single engine gives the ensemble engine's rows (both run the closed loop
    // one run at a time).
    let quiet = format!("{ELASTIC}[parameters]\n\"environment.medium\" = [0.5]\n");
    let a = Spec::parse(&quiet, "a.toml", None).unwrap();
    let b = Spec::parse(&format!("engine = \"single\"\n{quiet}"), "b.toml", None).unwrap();
    assert_eq!(compute_rows(&a, &[0]), compute_rows(&b, &[0]));
    // The Lyapunov exponent is the whole closed loop's (finite-difference tangents).
    let lyap = Spec::parse(
        &format!("{quiet}[metrics]\nlyapunov = true\n"),
        "l.toml",
        None,
    );
    let row = &compute_rows(&lyap.unwrap(), &[0])[0];
    assert!(
        cell(row, "lyapunov_max")
            .as_f64()
            .is_some_and(f64::is_finite),
        "{row:?}"
    );
}

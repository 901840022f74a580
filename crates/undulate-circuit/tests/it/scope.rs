//! The Tektronix reader on the shared recordings, and their period against the simulated
//! breadboard.

use crate::external;
use undulate_circuit::experiments::compare;
use undulate_circuit::scope::{CLIP_VOLTS, parse_tektronix, read_tektronix};
use undulate_core::model::CircuitConfig;

#[test]
fn reads_the_shared_recordings() {
    let Some((a, b)) = external::oscilloscope() else {
        return;
    };
    for (p, ch) in [(a, "CH1"), (b, "CH2")] {
        let tr = read_tektronix(&p).unwrap();
        assert_eq!(tr.rows, 2500, "{}", p.display());
        assert_eq!(tr.record_length, Some(2500));
        assert_eq!(tr.sample_interval, Some(1e-3));
        assert!((tr.time_step() - 1e-3).abs() < 1e-12);
        assert_eq!(tr.source, ch);
        // The off-screen samples are excluded, every kept sample is on screen.
        assert!(tr.clipped > 0);
        assert_eq!(tr.t.len() + tr.clipped, 2500);
        assert!(tr.v.iter().all(|v| v.abs() < CLIP_VOLTS - 1e-9));
        // Counted independently of the reader: rows whose fifth field is -25.6.
        let text = std::fs::read_to_string(&p).unwrap();
        let clipped = text
            .lines()
            .filter(|l| {
                l.split(',')
                    .nth(4)
                    .map(|f| f.trim().parse::<f64>().ok() == Some(-25.6))
                    .unwrap_or(false)
            })
            .count();
        assert_eq!(tr.clipped, clipped);
        assert_eq!(
            tr.header.len(),
            15,
            "the 18 header rows hold 15 name,value pairs"
        );
    }
}

#[test]
fn malformed_rows_are_one_line_errors_with_the_line() {
    let e = parse_tektronix("Record Length,2,,0.0,1.0,\nx,,,0.001,abc,\n", "bad.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "bad.csv:2: volts `abc` (field 5) is not a number");
    let e = parse_tektronix("Record Length,3,,0.0,1.0,\n,,,0.001,2.0,\n", "short.csv")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "short.csv:1: Record Length says 3 samples, the file has 2"
    );
    let e = parse_tektronix("a,b\n", "narrow.csv")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("narrow.csv:1: expected at least 5"), "{e}");
}

#[test]
fn measured_period_matches_the_simulated_breadboard() {
    let Some((a, b)) = external::oscilloscope() else {
        return;
    };
    let (ch1, ch2) = (read_tektronix(&a).unwrap(), read_tektronix(&b).unwrap());
    let r = compare(&CircuitConfig::default(), &ch1, Some(&ch2), 10e6, None).unwrap();
    eprintln!(
        "measured period {:.4} s (CH2 {:.4} s), lag {:.4} s; simulated {:.4} s, lag {:.4} s; period differs by {:+.2}%",
        r.measured.period_s,
        r.measured.ch2.unwrap().period_s,
        r.measured.lag_s.unwrap(),
        r.simulated.period_s,
        r.simulated.lag_s.unwrap(),
        100.0 * r.period_rel_diff
    );
    assert!(r.measured.ch1.cycles >= 3);
    assert!(
        r.period_rel_diff.abs() < 0.15,
        "simulated breadboard period off by {:.1}%",
        100.0 * r.period_rel_diff
    );
    // Both channels share one period (one-way coupling locks the driven neuron to the driver).
    let (p1, p2) = (r.measured.ch1.period_s, r.measured.ch2.unwrap().period_s);
    assert!((p1 / p2 - 1.0).abs() < 0.01, "CH1 {p1} s vs CH2 {p2} s");
}

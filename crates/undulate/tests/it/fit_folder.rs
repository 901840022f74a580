//! A fit's output folder belongs to one spec: another spec's fit is refused without `--force`
//! (and replaced whole with it), a damaged checkpoint is a one-line error naming the file, and
//! specs a fit cannot run well (an integer key free, a NaN in a trace, a missing channel file, a
//! budget too large) are refused at once.

use crate::support::{entries, fit, one_line, write};
use std::path::Path;

/// A small metric fit: two generations of four candidates on a short run.
fn spec(value: f64) -> String {
    format!(
        "seed = 3\nset = [\"simulation.t_end=300\", \"network.pairs=4\"]\n\
         [[free]]\nkey = \"coupling.gap\"\nmin = 0.03\nmax = 0.08\n\
         [[target]]\nmetric = \"period\"\nvalue = {value}\nuncertainty = 0.5\n\
         [optimizer]\ngenerations = 2\npopulation = 4\n"
    )
}

fn fingerprint_in(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let v = v.get("checkpoint").unwrap_or(&v);
    v["spec_fingerprint"].as_str().unwrap().to_string()
}

#[test]
fn another_specs_fit_is_refused_without_force_and_replaced_whole_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.toml", &spec(37.0));
    let b = write(dir.path(), "b.toml", &spec(30.0));
    let out = dir.path().join("fit");
    let (ok, err) = fit(&a, &out, &[]);
    assert!(ok, "{err}");
    let all = ["fit.checkpoint.json", "fit.json", "fit.png", "model.toml"];
    assert_eq!(entries(&out), all);
    let a_json = std::fs::read(out.join("fit.json")).unwrap();
    let a_fp = fingerprint_in(&out.join("fit.json"));
    // The same spec again: its own folder.
    let (ok, err) = fit(&a, &out, &[]);
    assert!(ok, "{err}");
    // Another spec, finished or stopped early: refused, the folder untouched.
    for extra in [&[][..], &["--stop-after", "1"][..], &["--resume"][..]] {
        let (ok, err) = fit(&b, &out, extra);
        assert!(!ok, "{extra:?} replaced another spec's fit");
        one_line(&err, &["another spec", "a.toml", "--force"]);
        assert_eq!(entries(&out), all);
        assert_eq!(std::fs::read(out.join("fit.json")).unwrap(), a_json);
    }
    // With --force and --stop-after: the old spec's results are gone, the checkpoint is b's.
    let (ok, err) = fit(&b, &out, &["--force", "--stop-after", "1"]);
    assert!(ok, "{err}");
    assert_eq!(entries(&out), ["fit.checkpoint.json"]);
    let b_fp = fingerprint_in(&out.join("fit.checkpoint.json"));
    assert_ne!(a_fp, b_fp);
    // Now the folder is b's: a is refused, b resumes to the end.
    let (ok, err) = fit(&a, &out, &[]);
    assert!(!ok);
    one_line(&err, &["another spec", "b.toml"]);
    let (ok, err) = fit(&b, &out, &["--resume"]);
    assert!(ok, "{err}");
    assert_eq!(entries(&out), all);
    assert_eq!(fingerprint_in(&out.join("fit.json")), b_fp);
}

/// FNV-1a, as the checkpoint's checksum (undulate_core::fingerprint).
fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

#[test]
fn a_damaged_checkpoint_is_a_one_line_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.toml", &spec(37.0));
    let out = dir.path().join("fit");
    let (ok, err) = fit(&a, &out, &["--stop-after", "1"]);
    assert!(ok, "{err}");
    let ck = out.join("fit.checkpoint.json");
    let good = std::fs::read_to_string(&ck).unwrap();
    assert!(good.starts_with("{\"fnv1a\":\""), "{good:.80}");
    // The body with one objective changed, with its checksum recomputed as an editor would.
    let body_at = good.find(",\"checkpoint\":").unwrap() + ",\"checkpoint\":".len();
    let body = &good[body_at..good.trim_end().len() - 1];
    let v: serde_json::Value = serde_json::from_str(body).unwrap();
    let f0 = v["evaluations"][0][1].as_f64().unwrap();
    let edited = body.replacen(&format!("{f0:?}"), "-1e300", 1);
    assert_ne!(edited, body, "{f0:?} not found in {body:.200}");
    let rehashed = format!(
        "{{\"fnv1a\":\"{}\",\"checkpoint\":{edited}}}\n",
        fnv1a_hex(edited.as_bytes())
    );
    let cases: Vec<(&str, String, &str)> = vec![
        ("empty", String::new(), "empty"),
        ("truncated", good[..good.len() / 2].to_string(), "damaged"),
        (
            "edited objective",
            good.replacen(&format!("{f0:?}"), "-1e300", 1),
            "checksum",
        ),
        ("edited, checksum redone", rehashed, "-1e300"),
        ("old layout", body.to_string(), "no checksum"),
        ("not JSON", "hello\n".into(), "damaged"),
    ];
    for (what, text, want) in cases {
        std::fs::write(&ck, &text).unwrap();
        let (ok, err) = fit(&a, &out, &["--resume"]);
        assert!(!ok, "{what}: accepted");
        one_line(&err, &["fit.checkpoint.json", want]);
        // Without --resume the folder's owner cannot be told: refused, unless --force.
        let (ok, err) = fit(&a, &out, &["--stop-after", "1"]);
        assert!(!ok, "{what}: run over a damaged checkpoint");
        one_line(&err, &["cannot be told", "--force"]);
    }
    let (ok, err) = fit(&a, &out, &["--force", "--stop-after", "1"]);
    assert!(ok, "{err}");
    let (ok, err) = fit(&a, &out, &["--resume"]);
    assert!(ok, "{err}");
}

#[test]
fn specs_a_fit_cannot_run_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fit");
    let base = spec(37.0);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            base.replace(
                "key = \"coupling.gap\"\nmin = 0.03\nmax = 0.08",
                "key = \"network.pairs\"\nmin = 2\nmax = 8",
            ),
            vec!["network.pairs", "whole-number key"],
        ),
        (
            base.replace("population = 4", "population = 100000000"),
            vec!["optimizer.population = 100000000", "between 2 and 1000"],
        ),
        (
            base.replace("generations = 2", "generations = 1000000000"),
            vec!["optimizer.generations = 1000000000", "between 1 and"],
        ),
        (
            base.replace(
                "generations = 2\npopulation = 4",
                "generations = 100000\npopulation = 1000",
            ),
            vec!["100000 x 1000", "at most 1000000"],
        ),
    ];
    for (text, wants) in cases {
        let s = write(dir.path(), "bad.toml", &text);
        let t0 = std::time::Instant::now();
        let (ok, err) = fit(&s, &out, &[]);
        assert!(!ok, "accepted: {text}");
        one_line(&err, &wants);
        assert!(err.contains("bad.toml"), "{err}");
        assert!(t0.elapsed().as_secs() < 30, "{:?}", t0.elapsed());
    }
    // A trace with a NaN sample.
    let mut csv = String::from("t,v\n");
    for i in 0..50 {
        let v = if i == 17 {
            "NaN".to_string()
        } else {
            format!("{}", (i as f64 * 0.1).sin())
        };
        csv.push_str(&format!("{},{v}\n", i as f64));
    }
    write(dir.path(), "trace.csv", &csv);
    let s = write(
        dir.path(),
        "bad.toml",
        &base.replace(
            "metric = \"period\"\nvalue = 37\nuncertainty = 0.5",
            "trace = \"trace.csv\"\ncolumn = \"v\"\nchannel = \"V0_v\"\nuncertainty = 0.1",
        ),
    );
    let (ok, err) = fit(&s, &out, &[]);
    assert!(!ok, "a NaN in a trace target was accepted");
    one_line(&err, &["trace.csv:19", "not a finite number"]);
    // A circuit fit whose channel file is missing.
    let s = write(
        dir.path(),
        "bad.toml",
        "[circuit]\nch1 = \"no-such-ch1.csv\"\n[[free]]\nkey = \"CH2.c2\"\ntolerance = 0.2\n\
         [[target]]\nmetric = \"lag_s\"\nvalue = -0.07\nuncertainty = 0.005\n",
    );
    let (ok, err) = fit(&s, &out, &[]);
    assert!(!ok, "a missing channel file was accepted");
    one_line(&err, &["circuit.ch1", "no-such-ch1.csv"]);
    assert!(!out.exists(), "a refused spec wrote {:?}", entries(&out));
}

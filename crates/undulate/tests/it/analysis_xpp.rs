//! `undulate export ode` run by XPPAUT agrees with undulate's own solve. Skips (with a note) when
//! xppaut is absent, unless UNDULATE_REQUIRE_EXTERNAL=1.

use crate::external;
use crate::support::undulate;
use std::process::Command;

fn read_rows(text: &str, sep: char, skip_header: bool) -> Vec<Vec<f64>> {
    text.lines()
        .skip(usize::from(skip_header))
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(sep)
                .filter(|s| !s.is_empty())
                .map(|s| s.trim().parse().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn xppaut_trajectory_matches_undulate() {
    if !external::on_path("xppaut") {
        external::missing("xppaut", "not on PATH; apt-get install xppaut");
        return;
    }
    // The paper's network (cubic), and a piecewise-linear (Keener) one with body inhibition and
    // plain diffusion, to exercise every term the exporter writes.
    // Measured: 3.6e-7 (cubic) and 6.5e-6 (piecewise linear: CVODE steps over the knees).
    // And a Morris-Lecar chain (potentials of tens of mV; measured 1.4e-5).
    let cases: [(&[&str], f64); 3] = [
        (&[], 2e-6),
        (
            &[
                "network.pairs=4",
                "neurons.head.model=morris_lecar",
                "neurons.body.model=morris_lecar",
                "neurons.body.morris_lecar.i_app=60",
                "coupling.head_inhibition=-0.02",
                "coupling.gap=0.03",
                "coupling.body_inhibition=-0.002",
                "initial.V0=[-20.0,0.1]",
                "initial.D0=[10.0,0.3]",
            ],
            1e-4,
        ),
        (
            &[
                "neurons.head.model=keener",
                "neurons.body.model=keener",
                "neurons.head.alpha=0.4",
                "coupling.body_inhibition=-0.05",
                "coupling.rectified=false",
                "coupling.gap=0.1",
            ],
            2e-5,
        ),
    ];
    for (sets, tol) in cases {
        let dir = tempfile::tempdir().unwrap();
        let mut common = vec![
            "--set".to_string(),
            "simulation.t_end=400".into(),
            "--set".into(),
            "simulation.samples=4001".into(),
        ];
        for s in sets {
            common.push("--set".into());
            common.push(s.to_string());
        }
        let ode = dir.path().join("model.ode");
        let o = undulate()
            .args(["export", "ode", "-o", ode.to_str().unwrap()])
            .args(&common)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let sim = dir.path().join("sim");
        let o = undulate()
            .args([
                "simulate",
                "-o",
                sim.to_str().unwrap(),
                "--set",
                "solver.rtol=1e-11",
                "--set",
                "solver.atol=1e-12",
            ])
            .args(&common)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let x = Command::new("xppaut")
            .arg("model.ode")
            .arg("-silent")
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(
            x.status.success(),
            "xppaut failed: {}",
            String::from_utf8_lossy(&x.stderr)
        );
        let xpp = read_rows(
            &std::fs::read_to_string(dir.path().join("output.dat")).unwrap(),
            ' ',
            false,
        );
        let ours = read_rows(
            &std::fs::read_to_string(sim.join("trajectory.csv")).unwrap(),
            ',',
            true,
        );
        assert_eq!(xpp.len(), ours.len(), "rows");
        let mut worst: f64 = 0.0;
        let mut range: f64 = 0.0;
        for (a, b) in xpp.iter().zip(&ours) {
            assert_eq!(a.len(), b.len(), "columns");
            assert!((a[0] - b[0]).abs() < 1e-4, "times {} {}", a[0], b[0]);
            for (p, q) in a[1..].iter().zip(&b[1..]) {
                worst = worst.max((p - q).abs());
                range = range.max(q.abs());
            }
        }
        println!("{sets:?}: max |xppaut - undulate| = {worst:.2e} over t in [0, 400]");
        // XPPAUT (CVODE, tol 1e-10) prints single-precision numbers: agreement to these levels over
        // 10 head cycles, with steep spikes, means the same equations.
        assert!(
            range > 1.0 && worst < tol,
            "{sets:?}: max difference {worst} (tolerance {tol})"
        );
    }
}

//! `undulate render`: the files, their sizes and provenance (a short run, sparse video frames).

use crate::external;
use crate::support::{run, undulate};
use std::path::Path;

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is a PNG", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    (
        u32::from_be_bytes([b[16], b[17], b[18], b[19]]),
        u32::from_be_bytes([b[20], b[21], b[22], b[23]]),
    )
}

#[test]
fn render_writes_every_figure_and_the_video() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = run(&[
        "render",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "simulation.t_end=240",
        "--set",
        "simulation.samples=2401",
        "--frame-step",
        "8",
        "--size",
        "320x200",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&out.join("dashboard.png")), (1600, 1100));
    assert_eq!(png_size(&out.join("nullclines.png")), (1400, 820));
    // provenance in the PNG's text chunks and the SVG's comment
    let png = std::fs::read(out.join("dashboard.png")).unwrap();
    assert!(
        png.windows(8).any(|w| w == b"undulate"),
        "PNG names undulate"
    );
    let svg = std::fs::read_to_string(out.join("dashboard.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("undulate") && svg.contains("simulation.t_end=240")
    );
    let gif = std::fs::read(out.join("worm.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    assert_eq!(
        (
            u16::from_le_bytes([gif[6], gif[7]]),
            u16::from_le_bytes([gif[8], gif[9]])
        ),
        (320, 200)
    );
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("render.json")).unwrap()).unwrap();
    assert_eq!(record["program"], "undulate");
    assert_eq!(record["video_frames"], 31); // t = 0, 8, ..., 240
    let has_ffmpeg = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join("ffmpeg").is_file()))
        .unwrap_or(false);
    if has_ffmpeg {
        let mp4 = std::fs::read(out.join("worm.mp4")).unwrap();
        assert_eq!(&mp4[4..8], b"ftyp", "an MP4 container");
    } else {
        assert!(String::from_utf8_lossy(&o.stderr).contains("ffmpeg is not on PATH"));
        assert!(!out.join("worm.mp4").exists());
        assert!(
            !external::required(),
            "ffmpeg is required (UNDULATE_REQUIRE_EXTERNAL=1) but not on PATH"
        );
        eprintln!("SKIPPED the MP4 check: ffmpeg not on PATH");
    }
    // no temporary files left behind
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.starts_with('.'), "left over {name}");
    }
}

#[test]
fn render_without_ffmpeg_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let o = undulate()
        .args([
            "render",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "simulation.t_end=100",
            "--set",
            "simulation.samples=1001",
            "--frame-step",
            "20",
            "--size",
            "160x100",
        ])
        .env("PATH", dir.path()) // nothing on PATH
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("ffmpeg is not on PATH, so worm.mp4 was not written")
    );
    assert!(out.join("worm.gif").exists() && !out.join("worm.mp4").exists());
}

#[test]
fn bad_arguments_are_one_line_errors() {
    let o = run(&["render", "--set", "body.width=2"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("body.width"), "{err}");
    let o = run(&["render", "--size", "641x400"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("even"));
}

#[test]
fn same_inputs_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = dir.path().join(name);
        let o = run(&[
            "render",
            "--out",
            out.to_str().unwrap(),
            "--set",
            "simulation.t_end=100",
            "--set",
            "simulation.samples=1001",
            "--frame-step",
            "20",
            "--size",
            "160x100",
            "--no-mp4",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (a, b) = (run("a"), run("b"));
    for f in [
        "dashboard.png",
        "dashboard.svg",
        "nullclines.png",
        "worm.gif",
    ] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between identical runs"
        );
    }
}

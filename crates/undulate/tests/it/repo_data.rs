//! A clone of the repository on its own has the data its tests read: every test reads its data
//! from `data/` (each file's licence and origin in data/README.md), except the unlicensed
//! oscilloscope recordings, which are looked up beside the checkout and skipped where absent.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn tests_read_the_shared_folder_only_for_the_oscilloscope_recordings() {
    let mut files = Vec::new();
    for c in std::fs::read_dir(root().join("crates")).unwrap().flatten() {
        rust_files(&c.path().join("tests"), &mut files);
        rust_files(&c.path().join("src"), &mut files);
    }
    rust_files(&root().join("tests"), &mut files);
    assert!(files.len() > 20, "{} files", files.len());
    let needle = ["../../..", "/shared"].concat();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (i, line) in text.lines().enumerate() {
            if !line.contains(&needle) {
                continue;
            }
            // The one permitted use: the oscilloscope helper, which skips where the files are
            // absent and fails when UNDULATE_REQUIRE_EXTERNAL=1.
            let helper = text.contains("fn oscilloscope()")
                && text.contains("UNDULATE_REQUIRE_EXTERNAL")
                && text.contains("data/oscilloscope");
            assert!(
                helper,
                "{}:{}: reads the folder beside the checkout: {}",
                f.display(),
                i + 1,
                line.trim()
            );
        }
    }
}

#[test]
fn the_data_folder_has_every_file_the_tests_read_and_says_where_each_is_from() {
    let data = root().join("data");
    let readme = std::fs::read_to_string(data.join("README.md")).expect("data/README.md");
    for (file, licence) in [
        ("wcon/wcon_schema.json", "wcon/LICENSE.md"),
        (
            "wcon/conformance/minimal.wcon",
            "wcon/conformance/LICENSE.md",
        ),
        (
            "eigenworms/master_eigen_worms_N2.csv",
            "eigenworms/master_eigen_worms_N2.LICENSE.txt",
        ),
        (
            "eigenworms/master_eigen_worms_N2.mat",
            "eigenworms/master_eigen_worms_N2.LICENSE.txt",
        ),
        ("reference/trajectory_reference.csv", "reference/README.md"),
        (
            "reference/muscle_input_reference.csv",
            "reference/README.md",
        ),
        ("reference/muscle_reference.csv", "reference/README.md"),
        ("reference/generate.py", "reference/README.md"),
    ] {
        assert!(data.join(file).is_file(), "data/{file} is missing");
        assert!(data.join(licence).is_file(), "data/{licence} is missing");
        assert!(
            readme.contains(licence),
            "data/README.md does not cite {licence}"
        );
    }
    assert!(
        !data.join("oscilloscope").exists(),
        "the oscilloscope recordings carry no licence"
    );
    // Every top-level entry of data/ is described.
    for e in std::fs::read_dir(&data).unwrap().flatten() {
        let name = e.file_name().into_string().unwrap();
        if name != "README.md" {
            assert!(
                readme.contains(&format!("`{name}/")),
                "data/README.md does not describe {name}"
            );
        }
    }
}

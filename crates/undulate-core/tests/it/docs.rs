//! The model-file reference (docs/model-file.md) lists every key the code knows.

#[test]
fn model_file_reference_lists_every_key() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/model-file.md");
    let text = std::fs::read_to_string(&path).expect("docs/model-file.md");
    let missing: Vec<&str> = undulate_core::model::all_docs()
        .into_iter()
        .map(|(k, _)| k)
        .filter(|k| !text.contains(&format!("| `{k}` |")))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/model-file.md lacks {missing:?}; regenerate its table with `cargo run --release -p undulate-core --features examples --example key_reference`"
    );
}

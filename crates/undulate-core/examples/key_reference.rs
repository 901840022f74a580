//! Prints the model-file key reference as a Markdown table (the body of docs/model-file.md's
//! reference section): `cargo run --release -p undulate-core --features examples --example key_reference`.

fn main() {
    let defaults = undulate_core::Model::paper().to_table();
    println!("| key | default | meaning |\n|---|---|---|");
    for (key, doc) in undulate_core::model::all_docs() {
        let mut v: Option<&toml::Value> = None;
        let mut parts = key.split('.');
        if let Some(first) = parts.next() {
            v = defaults.get(first);
            for p in parts {
                v = v.and_then(|x| x.as_table()).and_then(|t| t.get(p));
            }
        }
        let default = match v {
            Some(toml::Value::Table(_)) | None => String::new(),
            Some(x) => format!("`{x}`"),
        };
        println!("| `{key}` | {default} | {} |", doc.replace('|', "\\|"));
    }
}

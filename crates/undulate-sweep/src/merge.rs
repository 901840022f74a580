//! `sweep merge`: the outputs of the shards of one sweep joined into one file, rows in run order.
//!
//! Inputs are Parquet or CSV (read with the types their sidecar records), written through the
//! same [`crate::store`] output and [`crate::table::RowSink`] as a sweep's own output, with the
//! columns in the canonical order of the parameters the inputs record.

use crate::error::SweepError;
use crate::schedule::Shard;
use crate::store::{Output, input_meta, recorded_columns};
use crate::table::{Cell, Format, Kind, ParquetChunks, Table, union_schema};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeSummary {
    /// Rows written.
    pub rows: u64,
    /// Runs of the sweep that no input holds.
    pub missing: u64,
}

/// Joins the outputs of the shards of one sweep into `out` (rows in run order). Inputs must come
/// from the same spec and together hold every run of it; a run found in two inputs, a shard or
/// run missing, a truncated input and a cell of the wrong type are errors naming the file, and
/// no output is written.
pub fn merge(inputs: &[PathBuf], out: &Path, format: Format) -> Result<MergeSummary, SweepError> {
    merge_inputs(inputs, out, format, false)
}

/// [`merge`], but runs of the sweep in no input are only counted in [`MergeSummary::missing`]
/// (`sweep merge --allow-missing`).
pub fn merge_allowing_missing(
    inputs: &[PathBuf],
    out: &Path,
    format: Format,
) -> Result<MergeSummary, SweepError> {
    merge_inputs(inputs, out, format, true)
}

fn merge_inputs(
    inputs: &[PathBuf],
    out: &Path,
    format: Format,
    allow_missing: bool,
) -> Result<MergeSummary, SweepError> {
    if inputs.is_empty() {
        return Err(SweepError::NoInputs);
    }
    refuse_output_among_inputs(inputs, out)?;
    let metas = same_sweep_metas(inputs)?;
    let fp = &metas[0]["spec_fingerprint"];
    let params = recorded_parameters(&metas[0]);
    let total = metas[0]["total_runs"].as_u64().unwrap_or(0);
    check_shards(inputs, &metas, allow_missing)?;
    let mut csv_tables = read_csv_inputs(inputs, &metas)?;
    let (all_columns, schemas) = input_schemas(inputs, &csv_tables, &metas)?;
    check_column_types(inputs, &schemas)?;
    let schema = merged_schema(all_columns, &schemas, &params);
    let run_col = schema
        .iter()
        .position(|c| c.0 == "run")
        .ok_or(SweepError::NoRunColumn)?;

    let run_of = |r: &Vec<Cell>| match r[run_col] {
        Cell::U64(x) => Some(x),
        Cell::I64(x) if x >= 0 => Some(x as u64),
        _ => None,
    };
    sort_csv_tables_by_run(&mut csv_tables);
    let meta = serde_json::json!({
        "provenance": metas[0]["provenance"],
        "spec_fingerprint": fp,
        "spec": metas[0]["spec"],
        "total_runs": total,
        "shard": null,
        "merged_from": inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "parameters": params,
        "integrator": metas[0]["integrator"],
    });
    // A k-way merge on `run`, memory holding one chunk per input, for inputs in run order (as
    // sweeps write them). A Parquet input found out of order is read whole and sorted instead,
    // and the merge starts again (the output is only committed at the end).
    let mut whole = vec![false; inputs.len()];
    let (sink, rows, per_input) = loop {
        match merge_pass(
            inputs,
            &csv_tables,
            &whole,
            &schema,
            &run_of,
            out,
            format,
            &meta,
        )? {
            Pass::Done(sink, rows, per_input) => break (sink, rows, per_input),
            Pass::Unsorted(i) => whole[i] = true,
        }
    };
    check_row_counts(inputs, &metas, &per_input)?;
    if !allow_missing && rows < total {
        return Err(SweepError::MissingRuns { rows, total });
    }
    sink.finish()?;
    Ok(MergeSummary {
        rows,
        missing: total.saturating_sub(rows),
    })
}

/// Refuses an output that is one of the inputs (or shares its sidecar): the output replaces its
/// file only at the end, but an input read while it is replaced, or replaced by the merge of
/// itself, would be lost.
fn refuse_output_among_inputs(inputs: &[PathBuf], out: &Path) -> Result<(), SweepError> {
    let out_sidecar = crate::store::sidecar(out);
    for p in inputs {
        if same_file(p, out) || same_file(&crate::store::sidecar(p), &out_sidecar) {
            return Err(SweepError::OutputIsInput {
                path: out.to_path_buf(),
                input: p.clone(),
            });
        }
    }
    Ok(())
}

/// The sidecar metadata of every input, checked to record the same spec fingerprint as the
/// first.
fn same_sweep_metas(inputs: &[PathBuf]) -> Result<Vec<serde_json::Value>, SweepError> {
    let metas: Vec<serde_json::Value> = inputs
        .iter()
        .map(|p| input_meta(p))
        .collect::<Result<_, _>>()?;
    let fp = &metas[0]["spec_fingerprint"];
    for (p, m) in inputs.iter().zip(&metas) {
        if &m["spec_fingerprint"] != fp {
            return Err(SweepError::OtherSweep {
                path: p.clone(),
                fingerprint: m["spec_fingerprint"].clone(),
                first_fingerprint: fp.clone(),
                first: inputs[0].clone(),
            });
        }
    }
    Ok(metas)
}

/// The sweep's parameter names, in the order the metadata records them.
fn recorded_parameters(meta: &serde_json::Value) -> Vec<String> {
    meta["parameters"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

/// Shards of one sweep: none twice, and (unless `allow_missing`) every one of them there.
fn check_shards(
    inputs: &[PathBuf],
    metas: &[serde_json::Value],
    allow_missing: bool,
) -> Result<(), SweepError> {
    let shards: Vec<Option<Shard>> = metas
        .iter()
        .map(|m| m["shard"].as_str().and_then(|s| s.parse().ok()))
        .collect();
    for (i, s) in shards.iter().enumerate() {
        if let Some(s) = s
            && let Some(j) = shards[..i].iter().position(|t| t == &Some(*s))
        {
            return Err(SweepError::DuplicateShard {
                shard: *s,
                first: inputs[j].clone(),
                second: inputs[i].clone(),
            });
        }
    }
    if !allow_missing
        && let Some(Some(first)) = shards.first()
        && shards.iter().all(|s| s.is_some_and(|s| s.n == first.n))
    {
        let missing: Vec<String> = (1..=first.n)
            .filter(|k| !shards.iter().any(|s| s.is_some_and(|s| s.k == *k)))
            .take(20)
            .map(|k| format!("{k}/{}", first.n))
            .collect();
        if !missing.is_empty() {
            return Err(SweepError::MissingShards {
                missing,
                present: shards.iter().flatten().map(|s| s.to_string()).collect(),
            });
        }
    }
    Ok(())
}

/// CSV inputs: the whole table (read once, with the types their sidecar records), checked to
/// end with a newline (every line undulate writes does: a file that does not was cut short).
/// `None` for the Parquet inputs.
fn read_csv_inputs(
    inputs: &[PathBuf],
    metas: &[serde_json::Value],
) -> Result<Vec<Option<Table>>, SweepError> {
    let mut csv_tables: Vec<Option<Table>> = Vec::with_capacity(inputs.len());
    for (p, m) in inputs.iter().zip(metas) {
        if !crate::table::is_csv(p) {
            csv_tables.push(None);
            continue;
        }
        let cols = recorded_columns(m);
        let t = Table::read_csv(p, cols.as_deref())?;
        let bytes = undulate_core::input::read_bytes(p, u64::MAX).map_err(|e| SweepError::Io {
            action: "",
            path: p.clone(),
            source: e.into_io(),
        })?;
        if bytes.last().is_some_and(|&b| b != b'\n') {
            return Err(SweepError::TruncatedCsv { path: p.clone() });
        }
        csv_tables.push(Some(t));
    }
    Ok(csv_tables)
}

/// A list of columns with their types.
type Columns = Vec<(String, Kind)>;

/// Every input's columns, and per input those whose type it tells: in a CSV without recorded
/// types, a column without any value says nothing of its type.
fn input_schemas(
    inputs: &[PathBuf],
    csv_tables: &[Option<Table>],
    metas: &[serde_json::Value],
) -> Result<(Columns, Vec<Columns>), SweepError> {
    let mut all_columns: Columns = Vec::new();
    let mut schemas: Vec<Columns> = Vec::with_capacity(inputs.len());
    for ((p, t), m) in inputs.iter().zip(csv_tables).zip(metas) {
        let s = match t {
            Some(t) => {
                all_columns.extend(t.columns.iter().cloned());
                let recorded = recorded_columns(m).is_some();
                t.columns
                    .iter()
                    .enumerate()
                    .filter(|(j, c)| {
                        recorded
                            || crate::table::fixed_kind(&c.0).is_some()
                            || t.rows.iter().any(|r| r[*j] != Cell::Null)
                    })
                    .map(|(_, c)| c.clone())
                    .collect()
            }
            None => Table::read_schema(p)?.0,
        };
        schemas.push(s);
    }
    Ok((all_columns, schemas))
}

/// A column's type is the same in every input (integers widen to floats): a column that is a
/// number in one input and a word in another is an error.
fn check_column_types(inputs: &[PathBuf], schemas: &[Columns]) -> Result<(), SweepError> {
    for (i, s) in schemas.iter().enumerate() {
        for (name, kind) in s {
            for (j, other) in schemas[..i].iter().enumerate() {
                if let Some((_, k)) = other.iter().find(|c| &c.0 == name)
                    && k != kind
                    && (*k == Kind::Str
                        || *kind == Kind::Str
                        || *k == Kind::Bool
                        || *kind == Kind::Bool)
                {
                    return Err(SweepError::ColumnType {
                        column: name.clone(),
                        first_kind: *k,
                        first: inputs[j].clone(),
                        kind: *kind,
                        path: inputs[i].clone(),
                    });
                }
            }
        }
    }
    Ok(())
}

/// The output's columns: the union of the inputs' typed columns and (last) the columns no input
/// gives a type, in the canonical order of `params`.
fn merged_schema(all_columns: Columns, schemas: &[Columns], params: &[String]) -> Columns {
    let untyped: Columns = all_columns
        .into_iter()
        .filter(|c| !schemas.iter().flatten().any(|d| d.0 == c.0))
        .collect();
    union_schema(
        schemas
            .iter()
            .map(|s| s.as_slice())
            .chain(std::iter::once(untyped.as_slice())),
        params,
    )
}

/// CSV inputs are whole in memory: in run order from the start (a stable sort keeps a
/// duplicated run's rows side by side, where the merge finds them; rows without a run come
/// first, where it refuses them).
fn sort_csv_tables_by_run(csv_tables: &mut [Option<Table>]) {
    for t in csv_tables.iter_mut().flatten() {
        let col = t.columns.iter().position(|c| c.0 == "run");
        if let Some(col) = col {
            t.rows.sort_by_key(|r| match r[col] {
                Cell::U64(x) => Some(x),
                Cell::I64(x) if x >= 0 => Some(x as u64),
                _ => None,
            });
        }
    }
}

/// Each input holds as many rows as its sidecar records (where it records a count).
fn check_row_counts(
    inputs: &[PathBuf],
    metas: &[serde_json::Value],
    per_input: &[u64],
) -> Result<(), SweepError> {
    for ((p, m), n) in inputs.iter().zip(metas).zip(per_input) {
        if let Some(want) = m["runs_in_file"].as_u64()
            && *n != want
        {
            return Err(SweepError::RowCount {
                path: p.clone(),
                rows: *n,
                recorded: want,
            });
        }
    }
    Ok(())
}

/// How one merge pass ended.
enum Pass {
    /// Every row written: the output (not yet finished), rows in all and from each input.
    Done(Output, u64, Vec<u64>),
    /// This input's rows are out of run order.
    Unsorted(usize),
}

/// One k-way merge of `inputs` (CSV ones from `csv_tables`; Parquet ones read chunk by chunk, or
/// whole and sorted where `whole` says) into a new output.
#[allow(clippy::too_many_arguments)]
fn merge_pass(
    inputs: &[PathBuf],
    csv_tables: &[Option<Table>],
    whole: &[bool],
    schema: &[(String, Kind)],
    run_of: &dyn Fn(&Vec<Cell>) -> Option<u64>,
    out: &Path,
    format: Format,
    meta: &serde_json::Value,
) -> Result<Pass, SweepError> {
    struct Cursor {
        chunks: Box<dyn Iterator<Item = Result<Table, crate::table::TableError>>>,
        rows: std::collections::VecDeque<Vec<Cell>>,
        /// The run of the last row taken from this input.
        last: Option<u64>,
    }
    let mut cursors: Vec<Cursor> = Vec::new();
    for (i, (p, t)) in inputs.iter().zip(csv_tables).enumerate() {
        let chunks: Box<dyn Iterator<Item = _>> = if let Some(t) = t {
            Box::new(std::iter::once(Ok(t.clone())))
        } else {
            let mut m = BTreeMap::new();
            let chunks = ParquetChunks::open(p, &mut m)?;
            if whole[i] {
                let mut all = Table {
                    columns: schema.to_vec(),
                    rows: Vec::new(),
                };
                for t in chunks {
                    let mut t = t?;
                    t.conform(schema);
                    all.rows.extend(t.rows);
                }
                all.rows.sort_by_key(|r| run_of(r));
                Box::new(std::iter::once(Ok(all)))
            } else {
                Box::new(chunks)
            }
        };
        cursors.push(Cursor {
            chunks,
            rows: Default::default(),
            last: None,
        });
    }
    let mut sink = Output::create(out, format, schema, meta)?;
    let mut per_input = vec![0u64; inputs.len()];
    let mut pending = Table {
        columns: schema.to_vec(),
        rows: Vec::new(),
    };
    let mut rows = 0u64;
    let mut last: Option<(u64, usize)> = None;
    loop {
        for (ci, c) in cursors.iter_mut().enumerate() {
            while c.rows.is_empty() {
                match c.chunks.next() {
                    None => break,
                    Some(t) => {
                        let mut t = t?;
                        t.conform(schema);
                        c.rows.extend(t.rows);
                    }
                }
            }
            if let Some(r) = c.rows.front() {
                let Some(run) = run_of(r) else {
                    return Err(SweepError::RowWithoutRun {
                        path: inputs[ci].clone(),
                    });
                };
                if c.last.is_some_and(|l| run < l) {
                    return Ok(Pass::Unsorted(ci));
                }
            }
        }
        let best = cursors
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.rows.front().and_then(run_of).map(|r| (r, i)))
            .min();
        let Some((run, i)) = best else { break };
        if let Some((prev, pi)) = last
            && prev == run
        {
            return Err(SweepError::DuplicateRun {
                run,
                first: inputs[pi].clone(),
                second: inputs[i].clone(),
            });
        }
        last = Some((run, i));
        cursors[i].last = Some(run);
        per_input[i] += 1;
        pending
            .rows
            .push(cursors[i].rows.pop_front().expect("front exists"));
        rows += 1;
        if pending.rows.len() >= 4096 {
            sink.write(&pending)?;
            pending.rows.clear();
        }
    }
    sink.write(&pending)?;
    Ok(Pass::Done(sink, rows, per_input))
}

/// Whether `a` and `b` name the same file (the same device and inode where the system tells;
/// else the same canonical path).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shard file holding `runs` in the given order.
    fn shard(dir: &Path, name: &str, k: u64, runs: &[u64]) -> PathBuf {
        let p = dir.join(name);
        let columns = vec![("run".to_string(), Kind::U64), ("x".to_string(), Kind::F64)];
        let meta = serde_json::json!({
            "spec_fingerprint": "f00d",
            "total_runs": 6,
            "shard": format!("{k}/2"),
            "runs_in_file": runs.len(),
            "parameters": ["x"],
        });
        let mut o = Output::create(&p, Format::Parquet, &columns, &meta).unwrap();
        let t = Table {
            columns,
            rows: runs
                .iter()
                .map(|&r| vec![Cell::U64(r), Cell::F64(r as f64 / 10.0)])
                .collect(),
        };
        o.write(&t).unwrap();
        o.finish().unwrap();
        p
    }

    #[test]
    fn rows_come_out_in_run_order_whatever_the_order_of_the_shards_rows() {
        let dir = tempfile::tempdir().unwrap();
        let a = shard(dir.path(), "a.parquet", 1, &[4, 0, 2]);
        let b = shard(dir.path(), "b.parquet", 2, &[5, 3, 1]);
        let out = dir.path().join("m.parquet");
        let s = merge(&[a.clone(), b.clone()], &out, Format::Parquet).unwrap();
        assert_eq!(s.rows, 6);
        let (t, _) = Table::read(&out).unwrap();
        let run = t.column("run").unwrap();
        let x = t.column("x").unwrap();
        let runs: Vec<Cell> = t.rows.iter().map(|r| r[run].clone()).collect();
        assert_eq!(runs, (0..6).map(Cell::U64).collect::<Vec<_>>());
        // Each row keeps its own values.
        for r in &t.rows {
            let Cell::U64(k) = r[run] else { panic!() };
            assert_eq!(r[x], Cell::F64(k as f64 / 10.0));
        }
        // A run twice, out of order in one shard, is still found.
        let c = shard(dir.path(), "c.parquet", 2, &[5, 3, 4]);
        let e = merge(
            &[a.clone(), c],
            &dir.path().join("n.parquet"),
            Format::Parquet,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("run 4 is in both"), "{e}");
        assert!(!dir.path().join("n.parquet").exists());
    }

    #[test]
    fn an_output_that_is_one_of_the_inputs_is_refused_before_anything_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let a = shard(dir.path(), "a.parquet", 1, &[0, 2, 4]);
        let b = shard(dir.path(), "b.parquet", 2, &[1, 3, 5]);
        let before = std::fs::read(&a).unwrap();
        // The same file under another name too.
        let alias = dir.path().join("sub/../a.parquet");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        for out in [a.clone(), alias] {
            let e = merge(&[a.clone(), b.clone()], &out, Format::Parquet).unwrap_err();
            assert!(matches!(e, SweepError::OutputIsInput { .. }), "{e}");
            assert!(e.to_string().contains("a.parquet"), "{e}");
        }
        assert_eq!(std::fs::read(&a).unwrap(), before);
        #[cfg(unix)]
        {
            let link = dir.path().join("link.parquet");
            std::os::unix::fs::symlink(&b, &link).unwrap();
            assert!(matches!(
                merge(&[a.clone(), b.clone()], &link, Format::Parquet),
                Err(SweepError::OutputIsInput { .. })
            ));
        }
    }
}

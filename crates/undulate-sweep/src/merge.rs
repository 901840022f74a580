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
    let params: Vec<String> = metas[0]["parameters"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let total = metas[0]["total_runs"].as_u64().unwrap_or(0);
    // Shards of one sweep: every one of them must be there.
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
    // CSV inputs: the whole table (read once, with the types their sidecar records), checked to
    // end with a newline (every line undulate writes does: a file that does not was cut short).
    let mut csv_tables: Vec<Option<Table>> = Vec::with_capacity(inputs.len());
    for (p, m) in inputs.iter().zip(&metas) {
        if !crate::table::is_csv(p) {
            csv_tables.push(None);
            continue;
        }
        let cols = recorded_columns(m);
        let t = Table::read_csv(p, cols.as_deref())?;
        let bytes = std::fs::read(p).map_err(|source| SweepError::Io {
            action: "",
            path: p.clone(),
            source,
        })?;
        if bytes.last().is_some_and(|&b| b != b'\n') {
            return Err(SweepError::TruncatedCsv { path: p.clone() });
        }
        csv_tables.push(Some(t));
    }
    // Every input's columns, and those whose type it tells: in a CSV without recorded types, a
    // column without any value says nothing of its type.
    let mut all_columns: Vec<(String, Kind)> = Vec::new();
    let mut schemas: Vec<Vec<(String, Kind)>> = Vec::with_capacity(inputs.len());
    for ((p, t), m) in inputs.iter().zip(&csv_tables).zip(&metas) {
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
    // A column's type is the same in every input (integers widen to floats): a column that is
    // a number in one input and a word in another is an error.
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
    let untyped: Vec<(String, Kind)> = all_columns
        .into_iter()
        .filter(|c| !schemas.iter().flatten().any(|d| d.0 == c.0))
        .collect();
    let schema = union_schema(
        schemas
            .iter()
            .map(|s| s.as_slice())
            .chain(std::iter::once(untyped.as_slice())),
        &params,
    );
    let run_col = schema
        .iter()
        .position(|c| c.0 == "run")
        .ok_or(SweepError::NoRunColumn)?;

    // A k-way merge on `run`: every input is in run order; memory holds one chunk per input.
    struct Cursor {
        chunks: Box<dyn Iterator<Item = Result<Table, crate::table::TableError>>>,
        rows: std::collections::VecDeque<Vec<Cell>>,
    }
    let mut cursors: Vec<Cursor> = Vec::new();
    for (p, t) in inputs.iter().zip(csv_tables) {
        let chunks: Box<dyn Iterator<Item = _>> = if let Some(t) = t {
            Box::new(std::iter::once(Ok(t)))
        } else {
            let mut m = BTreeMap::new();
            Box::new(ParquetChunks::open(p, &mut m)?)
        };
        cursors.push(Cursor {
            chunks,
            rows: Default::default(),
        });
    }
    let run_of = |r: &Vec<Cell>| match r[run_col] {
        Cell::U64(x) => Some(x),
        Cell::I64(x) if x >= 0 => Some(x as u64),
        _ => None,
    };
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
    let mut sink = Output::create(out, format, &schema, &meta)?;
    let mut per_input = vec![0u64; inputs.len()];
    let mut pending = Table {
        columns: schema.clone(),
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
                        t.conform(&schema);
                        c.rows.extend(t.rows);
                    }
                }
            }
            if let Some(r) = c.rows.front()
                && run_of(r).is_none()
            {
                return Err(SweepError::RowWithoutRun {
                    path: inputs[ci].clone(),
                });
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
    for ((p, m), n) in inputs.iter().zip(&metas).zip(&per_input) {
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
    if !allow_missing && rows < total {
        return Err(SweepError::MissingRuns { rows, total });
    }
    sink.finish()?;
    Ok(MergeSummary {
        rows,
        missing: total.saturating_sub(rows),
    })
}

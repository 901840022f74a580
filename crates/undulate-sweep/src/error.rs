//! Why a sweep, a resume or a merge stopped: [`SweepError`], one variant per cause, each carrying
//! the file, key and value at fault. Its `Display` is the one line the CLI prints (and the text
//! of `undulate.SweepError` in Python).
//!
//! A run that fails (its model does not build, its integrator gives up) is not a `SweepError`:
//! it is a row with an `error` cell, and the sweep goes on.

use crate::table::TableError;
use std::path::PathBuf;
use undulate_core::output::OutputError;

/// A sweep or merge error: one line, naming what is at fault.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec has more runs than `--max-runs` allows.
    #[error(
        "{origin}: {total} runs is more than the {max} runs a sweep may have (--max-runs; the default is {default}); shrink the grid or raise --max-runs",
        default = crate::schedule::DEFAULT_MAX_RUNS
    )]
    TooManyRuns {
        /// The spec file.
        origin: String,
        /// Its runs, all shards together.
        total: u64,
        /// The limit.
        max: u64,
    },
    /// A worker count outside 1 to `max` ([`crate::runner::MAX_THREADS`]).
    #[error("threads {threads}: must be between 1 and {max}")]
    Threads {
        /// The count asked for.
        threads: usize,
        /// The most there may be.
        max: usize,
    },
    /// `--out` names a folder.
    #[error("--out {}: is a folder; name a results file (e.g. {})", out.display(), out.join("results.parquet").display())]
    OutIsFolder {
        /// The `--out` given.
        out: PathBuf,
    },
    /// Another process holds the output's lock.
    #[error("{} is being written by another sweep ({}, holding {}); wait for it to finish or use another --out", out.display(), if holder.is_empty() { "a process that has not yet said who it is" } else { holder }, lock.display())]
    Locked {
        /// The output.
        out: PathBuf,
        /// What the lock file says of its holder (process id and command line), maybe empty.
        holder: String,
        /// The lock file.
        lock: PathBuf,
    },
    /// A file-system operation on a sweep's file or folder failed (`cannot lock`, `cannot
    /// create`, `cannot remove`, or none when `action` is empty).
    #[error("{action}{}: {source}", path.display())]
    Io {
        /// What was being done, with a trailing space (`"cannot lock "`), or empty.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An output could not be written (atomic file, sidecar, manifest).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A results table could not be read or written.
    #[error(transparent)]
    Table(#[from] TableError),
    /// `--out` exists and is not a sweep's results file.
    #[error("{} exists and is not a sweep's results ({reason}); use --force to replace it, or another --out", out.display())]
    NotResults {
        /// The output.
        out: PathBuf,
        /// Why its metadata could not be read.
        reason: Box<SweepError>,
    },
    /// `--out` is the finished result of another spec or shard.
    #[error(
        "{} holds the finished results of {} (spec fingerprint {have_fingerprint}, shard {have_shard}), not of this one (spec fingerprint {fingerprint}, shard {shard}); use --force to replace it, or another --out",
        out.display(),
        if *same_spec { "another shard of this sweep" } else { "another sweep" }
    )]
    FinishedOther {
        /// The output.
        out: PathBuf,
        /// Whether it is of this spec (and so of another shard).
        same_spec: bool,
        /// Its recorded fingerprint, as JSON.
        have_fingerprint: serde_json::Value,
        /// Its recorded shard, as JSON.
        have_shard: serde_json::Value,
        /// This spec's fingerprint.
        fingerprint: String,
        /// This shard.
        shard: crate::schedule::Shard,
    },
    /// `OUT.parts` has no readable manifest.
    #[error("{} exists but has no readable manifest.json; remove it to start over", parts.display())]
    NoManifest {
        /// The parts folder.
        parts: PathBuf,
    },
    /// `OUT.parts` holds batches of another spec or shard.
    #[error("{} holds batches of another sweep or shard ({have}), not of this one ({want}); use the same spec and --shard to resume, or remove it to start over", parts.display())]
    OtherBatches {
        /// The parts folder.
        parts: PathBuf,
        /// Its manifest.
        have: serde_json::Value,
        /// This sweep's.
        want: serde_json::Value,
    },
    /// A results file without sweep metadata (neither inside nor in a sidecar).
    #[error("{}: no sweep metadata (and {}: {source})", path.display(), sidecar.display())]
    NoMetadata {
        /// The results file.
        path: PathBuf,
        /// Its sidecar.
        sidecar: PathBuf,
        /// Why the sidecar could not be read.
        source: std::io::Error,
    },
    /// Sweep metadata that is not JSON.
    #[error("{}: unreadable sweep metadata: {source}", path.display())]
    BadMetadata {
        /// The results file.
        path: PathBuf,
        /// The JSON error.
        source: serde_json::Error,
    },
    /// A `sweep merge` whose output is one of its inputs.
    #[error("merge: --out {} is the input {} (or shares its sidecar): write the merge to a new file", path.display(), input.display())]
    OutputIsInput {
        /// The output.
        path: PathBuf,
        /// The input it is.
        input: PathBuf,
    },
    /// `sweep merge` without inputs.
    #[error("merge: no input files")]
    NoInputs,
    /// A merge input of another spec.
    #[error("{}: from another sweep (spec fingerprint {fingerprint} vs {first_fingerprint} of {})", path.display(), first.display())]
    OtherSweep {
        /// The input.
        path: PathBuf,
        /// Its fingerprint, as JSON.
        fingerprint: serde_json::Value,
        /// The first input's.
        first_fingerprint: serde_json::Value,
        /// The first input.
        first: PathBuf,
    },
    /// One shard in two merge inputs.
    #[error("shard {shard} is in both {} and {} (duplicated shard?)", first.display(), second.display())]
    DuplicateShard {
        /// The shard.
        shard: crate::schedule::Shard,
        /// The input that has it first.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// Shards of the sweep that no merge input holds.
    #[error(
        "merge: shard{} {} of the sweep {} missing (the inputs are shards {}); add {}, or use --allow-missing to merge what is there",
        if missing.len() > 1 { "s" } else { "" },
        missing.join(", "),
        if missing.len() > 1 { "are" } else { "is" },
        present.join(", "),
        if missing.len() > 1 { "them" } else { "it" }
    )]
    MissingShards {
        /// The missing shards (`K/N`, at most 20).
        missing: Vec<String>,
        /// The shards given.
        present: Vec<String>,
    },
    /// A CSV input whose last line is cut.
    #[error("{}: the last line does not end with a newline (a truncated file?)", path.display())]
    TruncatedCsv {
        /// The input.
        path: PathBuf,
    },
    /// A column of different types in two merge inputs.
    #[error("column {column} is {} in {} but {} in {}", first_kind.name(), first.display(), kind.name(), path.display())]
    ColumnType {
        /// The column.
        column: String,
        /// Its type in `first`.
        first_kind: crate::table::Kind,
        /// The input where it has that type.
        first: PathBuf,
        /// Its type in `path`.
        kind: crate::table::Kind,
        /// The input where it has this one.
        path: PathBuf,
    },
    /// Merge inputs without a `run` column.
    #[error("merge: the inputs have no `run` column")]
    NoRunColumn,
    /// A row whose `run` is null or negative.
    #[error("{}: a row without a run index", path.display())]
    RowWithoutRun {
        /// The input.
        path: PathBuf,
    },
    /// One run in two merge inputs.
    #[error("run {run} is in both {} and {} (duplicated shard?)", first.display(), second.display())]
    DuplicateRun {
        /// The run.
        run: u64,
        /// The input that has it first.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// An input with fewer (or more) rows than its metadata says.
    #[error("{}: holds {rows} rows, but its metadata says {recorded} (a truncated file?)", path.display())]
    RowCount {
        /// The input.
        path: PathBuf,
        /// Rows found.
        rows: u64,
        /// Rows recorded.
        recorded: u64,
    },
    /// Runs of the sweep that no merge input holds.
    #[error(
        "merge: the inputs hold {rows} of the sweep's {total} runs ({} missing: a shard missing or unfinished?); add it, or use --allow-missing to merge what is there",
        total - rows
    )]
    MissingRuns {
        /// Rows found.
        rows: u64,
        /// The sweep's runs.
        total: u64,
    },
}

//! A sweep's files: the output and its sidecar, the folder of finished batches, its manifest, and
//! the lock that keeps a second writer out.
//!
//! * `OUT.parts/batch-NNNNNNNN.parquet`: each finished batch, written atomically (temporary file,
//!   fsync, rename) the moment its last row arrives. A rerun of the same command skips the
//!   batches whose file exists, so after Ctrl-C or `kill -9` nothing finished is lost and nothing
//!   is computed twice.
//! * `OUT.parts/manifest.json`: the spec's fingerprint, shard, runs and batch size; resuming with
//!   another spec or shard is refused.
//! * `OUT`: the batches joined (streaming, one chunk in memory) through a [`RowSink`], then
//!   `OUT.parts` is removed. Its metadata (program, spec and its fingerprint, shard, integrator)
//!   is inside a Parquet file under [`META_KEY`] and in the sidecar `OUT.json`, which for a CSV
//!   output also records the column types.
//! * `OUT.lock`: an advisory lock held while any of these is written.

use crate::ensemble::LANES;
use crate::error::SweepError;
use crate::rows::{Row, RowSchema, is_failure};
use crate::schedule::Shard;
use crate::spec::{Engine, Spec};
use crate::table::{Cell, Format, Kind, ParquetChunks, RowSink, Table, create_sink};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The metadata key under which undulate stores its JSON in Parquet files (and the sidecar
/// `OUT.json` holds the same).
pub const META_KEY: &str = "undulate.sweep";

fn with_suffix(out: &Path, suffix: &str) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// The folder of finished batches beside `out`.
pub fn parts_dir(out: &Path) -> PathBuf {
    with_suffix(out, ".parts")
}

/// The sidecar JSON beside an output (`OUT.json`): the same metadata as inside the Parquet file.
pub fn sidecar(out: &Path) -> PathBuf {
    with_suffix(out, ".json")
}

/// The lock file beside an output (`OUT.lock`).
pub fn lock_path(out: &Path) -> PathBuf {
    with_suffix(out, ".lock")
}

/// The file of batch `b` in the parts folder.
pub(crate) fn batch_path(parts: &Path, b: u64) -> PathBuf {
    parts.join(format!("batch-{b:08}.parquet"))
}

/// The manifest of a shard's batches: what a resume must match.
pub(crate) fn manifest(spec: &Spec, shard: Shard) -> serde_json::Value {
    serde_json::json!({
        "fingerprint": spec.fingerprint(),
        "shard": shard.to_string(),
        "runs": shard.len(spec.total_runs()),
        "batch": spec.batch,
    })
}

/// Opens `OUT.parts` for `spec`'s `shard`: creates it with its manifest, or checks that the one
/// there is of this spec and shard and removes the temporary files of interrupted writes.
pub(crate) fn open_parts(spec: &Spec, shard: Shard, parts: &Path) -> Result<(), SweepError> {
    let want = manifest(spec, shard);
    let manifest_path = parts.join("manifest.json");
    if !parts.exists() {
        std::fs::create_dir_all(parts).map_err(|source| SweepError::Io {
            action: "cannot create ",
            path: parts.to_path_buf(),
            source,
        })?;
        undulate_core::output::write_json(&manifest_path, &want)?;
        return Ok(());
    }
    let have: serde_json::Value = std::fs::read_to_string(&manifest_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| SweepError::NoManifest {
            parts: parts.to_path_buf(),
        })?;
    if have != want {
        return Err(SweepError::OtherBatches {
            parts: parts.to_path_buf(),
            have,
            want,
        });
    }
    // Leftovers of writes that were interrupted (never renamed into place).
    for e in std::fs::read_dir(parts)
        .map_err(|source| SweepError::Io {
            action: "",
            path: parts.to_path_buf(),
            source,
        })?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with('.') && name.ends_with(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
    Ok(())
}

/// Removes the parts folder once its batches are joined.
pub(crate) fn remove_parts(parts: &Path) -> Result<(), SweepError> {
    std::fs::remove_dir_all(parts).map_err(|source| SweepError::Io {
        action: "cannot remove ",
        path: parts.to_path_buf(),
        source,
    })
}

/// Writes batch `b`'s rows (in run order) into the parts folder; returns how many failed.
pub(crate) fn write_batch(
    parts: &Path,
    b: u64,
    schema: &RowSchema,
    rows: Vec<Row>,
) -> Result<u64, SweepError> {
    let failed = rows.iter().filter(|r| is_failure(r)).count() as u64;
    let table = schema.table(rows);
    let mut sink = create_sink(&batch_path(parts, b), Format::Parquet, &table.columns, &[])?;
    sink.write(&table)?;
    sink.finish()?;
    Ok(failed)
}

/// The integrator name recorded in outputs.
pub fn integrator_name(spec: &Spec) -> String {
    match spec.engine {
        Engine::Ensemble => {
            format!("undulate ensemble dopri5 x{LANES} (stochastic Heun for noisy runs)")
        }
        Engine::Single => "the model's [solver] (stochastic Heun for noisy runs)".to_string(),
    }
}

/// The metadata of a sweep's output.
pub(crate) fn metadata(
    spec: &Spec,
    provenance: &serde_json::Value,
    shard: Option<Shard>,
    runs_in_file: u64,
) -> serde_json::Value {
    serde_json::json!({
        "provenance": provenance,
        "spec_fingerprint": spec.fingerprint(),
        "spec": spec.text,
        "total_runs": spec.total_runs(),
        "shard": shard.map(|s| s.to_string()),
        "runs_in_file": runs_in_file,
        "parameters": spec.parameter_keys(),
        "integrator": integrator_name(spec),
    })
}

/// An output being written: its sink, and what its sidecar will say.
pub(crate) struct Output {
    sink: Box<dyn RowSink>,
    out: PathBuf,
    sidecar: serde_json::Value,
}

impl Output {
    /// Starts `out` with these columns and metadata.
    pub(crate) fn create(
        out: &Path,
        format: Format,
        columns: &[(String, Kind)],
        meta: &serde_json::Value,
    ) -> Result<Output, SweepError> {
        let text = serde_json::to_string(meta).unwrap_or_default();
        let sink = create_sink(out, format, columns, &[(META_KEY.to_string(), text)])?;
        let mut sidecar = meta.clone();
        if format == Format::Csv {
            sidecar["columns"] = columns
                .iter()
                .map(|(n, k)| serde_json::json!([n, k.name()]))
                .collect();
        }
        Ok(Output {
            sink,
            out: out.to_path_buf(),
            sidecar,
        })
    }

    /// Appends rows.
    pub(crate) fn write(&mut self, rows: &Table) -> Result<(), SweepError> {
        Ok(self.sink.write(rows)?)
    }

    /// Renames the output into place, then writes its sidecar.
    pub(crate) fn finish(self) -> Result<(), SweepError> {
        self.sink.finish()?;
        undulate_core::output::write_json(&sidecar(&self.out), &self.sidecar)?;
        Ok(())
    }
}

/// Joins Parquet batch files (already in run order, disjoint) into `out`; returns the number of
/// rows with an error.
pub(crate) fn join(
    files: &[PathBuf],
    out: &Path,
    format: Format,
    schema: &RowSchema,
    meta: &serde_json::Value,
) -> Result<u64, SweepError> {
    let columns: Vec<Vec<(String, Kind)>> = files
        .iter()
        .map(|f| Table::read_schema(f).map(|s| s.0))
        .collect::<Result<_, _>>()?;
    let columns = schema.union(columns.iter().map(|s| s.as_slice()));
    let mut output = Output::create(out, format, &columns, meta)?;
    let mut failed = 0;
    for f in files {
        let mut m = BTreeMap::new();
        for chunk in ParquetChunks::open(f, &mut m)? {
            let chunk = chunk?;
            if let Some(j) = chunk.column("error") {
                failed += chunk.rows.iter().filter(|r| r[j] != Cell::Null).count() as u64;
            }
            output.write(&chunk)?;
        }
    }
    output.finish()?;
    Ok(failed)
}

/// The sweep metadata of a results file: inside a Parquet file (an unreadable one is an error
/// about that file), else in its sidecar `OUT.json`.
pub(crate) fn input_meta(path: &Path) -> Result<serde_json::Value, SweepError> {
    let inside = if crate::table::is_csv(path) {
        None
    } else {
        let (_, m) = Table::read_schema(path)?;
        m.get(META_KEY).cloned()
    };
    let text = match inside {
        Some(t) => t,
        None => {
            std::fs::read_to_string(sidecar(path)).map_err(|source| SweepError::NoMetadata {
                path: path.to_path_buf(),
                sidecar: sidecar(path),
                source,
            })?
        }
    };
    serde_json::from_str(&text).map_err(|source| SweepError::BadMetadata {
        path: path.to_path_buf(),
        source,
    })
}

/// The column types a CSV's sidecar records (`columns`), if it does.
pub(crate) fn recorded_columns(meta: &serde_json::Value) -> Option<Vec<(String, Kind)>> {
    meta["columns"]
        .as_array()?
        .iter()
        .map(|c| {
            let name = c.get(0)?.as_str()?;
            Some((name.to_string(), Kind::from_name(c.get(1)?.as_str()?)?))
        })
        .collect()
}

/// Whether `out` holds the finished result of `spec`'s `shard`: `Ok(true)` when it does,
/// `Ok(false)` when `out` does not exist, an error naming what it holds otherwise.
pub(crate) fn finished_here(spec: &Spec, shard: Shard, out: &Path) -> Result<bool, SweepError> {
    match std::fs::metadata(out) {
        Err(_) => return Ok(false),
        Ok(m) if m.is_dir() => {
            return Err(SweepError::OutIsFolder {
                out: out.to_path_buf(),
            });
        }
        Ok(_) => {}
    }
    let meta = input_meta(out).map_err(|e| SweepError::NotResults {
        out: out.to_path_buf(),
        reason: Box::new(e),
    })?;
    let fingerprint = spec.fingerprint();
    let same_spec = meta["spec_fingerprint"].as_str() == Some(fingerprint.as_str());
    let same_shard = meta["shard"].as_str() == Some(shard.to_string().as_str());
    if same_spec && same_shard {
        return Ok(true);
    }
    Err(SweepError::FinishedOther {
        out: out.to_path_buf(),
        same_spec,
        have_fingerprint: meta["spec_fingerprint"].clone(),
        have_shard: meta["shard"].clone(),
        fingerprint,
        shard,
    })
}

/// The lock file this process holds, for [`remove_held_lock`].
fn held() -> &'static std::sync::Mutex<Option<PathBuf>> {
    static HELD: std::sync::OnceLock<std::sync::Mutex<Option<PathBuf>>> =
        std::sync::OnceLock::new();
    HELD.get_or_init(Default::default)
}

/// Removes the lock file this process holds, if any (for a signal handler about to end the
/// process; the lock itself ends with the process).
pub fn remove_held_lock() {
    let h = held().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = h.as_ref() {
        let _ = std::fs::remove_file(p);
    }
}

/// An advisory lock (`flock`) on `OUT.lock`, held while a sweep writes `OUT`, its batches and
/// its sidecar: a second sweep on the same output fails at once instead of racing. The kernel
/// releases it when the process ends, however it ends; the file itself is removed on drop and
/// the text in it (the holder's process id and command line) is only for the error message.
pub(crate) struct OutLock {
    path: PathBuf,
    _file: std::fs::File,
    /// When it was taken: temporary files older than this are a killed writer's.
    pub(crate) since: std::time::SystemTime,
}

impl OutLock {
    pub(crate) fn acquire(out: &Path) -> Result<OutLock, SweepError> {
        use std::io::Write;
        let path = lock_path(out);
        let io = |source: std::io::Error| SweepError::Io {
            action: "cannot lock ",
            path: path.clone(),
            source,
        };
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let holder = std::fs::read_to_string(&path).unwrap_or_default();
                    return Err(SweepError::Locked {
                        out: out.to_path_buf(),
                        holder: holder.trim().to_string(),
                        lock: path.clone(),
                    });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            // The holder before us removes the file as it finishes: if it did so after we opened
            // it, we hold a lock on a removed file, and must lock the one now at `path`.
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                let mine = file.metadata().map_err(io)?;
                match std::fs::metadata(&path) {
                    Ok(now) if now.ino() == mine.ino() && now.dev() == mine.dev() => {}
                    _ => continue,
                }
            }
            let since = std::time::SystemTime::now();
            let who = format!(
                "process {}: {}",
                std::process::id(),
                std::env::args().collect::<Vec<_>>().join(" ")
            );
            file.set_len(0).map_err(io)?;
            file.write_all(who.as_bytes()).map_err(io)?;
            *held().lock().unwrap_or_else(|e| e.into_inner()) = Some(path.clone());
            return Ok(OutLock {
                path,
                _file: file,
                since,
            });
        }
    }
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // Removed while still locked; the file is closed (and unlocked) right after.
        let _ = std::fs::remove_file(&self.path);
        *held().lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

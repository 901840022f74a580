//! Writing results: atomically (temporary file, then rename) and with provenance.

use crate::model::Model;
use crate::trajectory::Trajectory;
use npyz::WriterBuilder;
use serde::Serialize;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct OutputError {
    /// The destination.
    pub path: PathBuf,
    /// The OS error.
    pub source: std::io::Error,
}

/// Writes a file atomically: the content goes to a temporary file in the same folder, which is
/// renamed over `path` only when complete, so a failure (or a kill) never leaves a half-written
/// output.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let err = |source| OutputError {
        path: path.to_path_buf(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(
            ".{}.",
            path.file_name().and_then(|s| s.to_str()).unwrap_or("out")
        ))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(err)?;
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        write(&mut w).map_err(err)?;
        w.flush().map_err(err)?;
    }
    // Temporary files are created 0600; an output should have the usual permissions.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(err)?;
    }
    tmp.as_file().sync_all().map_err(err)?;
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// The prefix of the staging folders [`OutputSet`] makes in its destination:
/// `.undulate-run.<pid>.<random>.tmp`.
const STAGING_PREFIX: &str = ".undulate-run.";

/// Temporary files that earlier versions wrote straight into the destination (with
/// [`write_atomic`]'s naming, `.NAME.XXXXXX.tmp`); a run now writes them inside its staging
/// folder, so any found beside the outputs were left by a killed run.
const LEGACY_TEMPORARIES: [&str; 3] = ["trajectory.csv", "trajectory.npz", "run.json"];

/// Staging folders of runs in progress in this process, removed by [`remove_pending_outputs`]
/// when the process is interrupted.
static PENDING: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A run's output files, committed together into a destination folder.
///
/// Every file is written into a staging folder inside the destination (same file system), each
/// one fsynced; [`OutputSet::commit`] then removes the destination's old descriptor (the file
/// that describes the others, `run.json`), moves the other files in, and moves the new
/// descriptor in last, fsyncing the folder after each step. So at every moment, whatever fails or
/// kills the process: a descriptor in the destination describes the files beside it (it is the
/// old one with the old files, or the new one with the new files, or there is none); no file in
/// the destination is half-written. An interrupted run leaves either its staging folder, which
/// [`remove_pending_outputs`] removes on SIGINT/SIGTERM and the next [`OutputSet::begin`] in that
/// destination removes after a kill -9, or new data files without a descriptor.
pub struct OutputSet {
    dest: PathBuf,
    staging: Option<tempfile::TempDir>,
}

impl OutputSet {
    /// Creates the destination (and its parents) and a staging folder inside it, after removing
    /// the staging folders of processes that no longer exist and stale temporary files.
    pub fn begin(dest: &Path) -> Result<OutputSet, OutputError> {
        let err = |source| OutputError {
            path: dest.to_path_buf(),
            source,
        };
        std::fs::create_dir_all(dest).map_err(err)?;
        remove_stale(dest);
        let staging = tempfile::Builder::new()
            .prefix(&format!("{STAGING_PREFIX}{}.", std::process::id()))
            .suffix(".tmp")
            .tempdir_in(dest)
            .map_err(err)?;
        lock_pending().push(staging.path().to_path_buf());
        Ok(OutputSet {
            dest: dest.to_path_buf(),
            staging: Some(staging),
        })
    }

    /// Where to write the file `name` of this set (inside the staging folder).
    pub fn path(&self, name: &str) -> PathBuf {
        match &self.staging {
            Some(s) => s.path().join(name),
            None => self.dest.join(name),
        }
    }

    /// Where `name` will be once committed.
    pub fn destination(&self, name: &str) -> PathBuf {
        self.dest.join(name)
    }

    /// Moves `files` and then `descriptor` (all already written to [`OutputSet::path`]) into the
    /// destination, in the order described on [`OutputSet`].
    pub fn commit(mut self, files: &[&str], descriptor: &str) -> Result<(), OutputError> {
        let Some(staging) = self.staging.take() else {
            return Ok(());
        };
        let at = |path: PathBuf| move |source| OutputError { path, source };
        let stage = staging.path().to_path_buf();
        sync_dir(&stage).map_err(at(stage.clone()))?;
        let old = self.dest.join(descriptor);
        match std::fs::remove_file(&old) {
            Ok(()) => sync_dir(&self.dest).map_err(at(self.dest.clone()))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(at(old)(e)),
        }
        for name in files.iter().chain(std::iter::once(&descriptor)) {
            let to = self.dest.join(name);
            std::fs::rename(stage.join(name), &to).map_err(at(to.clone()))?;
            sync_dir(&self.dest).map_err(at(self.dest.clone()))?;
        }
        lock_pending().retain(|p| *p != stage);
        staging.close().map_err(at(stage))?;
        Ok(())
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if let Some(s) = self.staging.take() {
            let p = s.path().to_path_buf();
            lock_pending().retain(|x| *x != p);
            drop(s); // TempDir removes the folder and whatever was written into it
        }
    }
}

fn lock_pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes the staging folders of this process's runs in progress: for a signal handler, just
/// before the process ends (their files would otherwise outlive it).
pub fn remove_pending_outputs() {
    let pending = std::mem::take(&mut *lock_pending());
    for p in pending {
        let _ = std::fs::remove_dir_all(p);
    }
}

/// Removes, in `dest`, staging folders whose process is gone (where `/proc` tells; elsewhere
/// none) and the temporary files that runs of earlier versions left beside their outputs.
fn remove_stale(dest: &Path) {
    let Ok(entries) = std::fs::read_dir(dest) else {
        return;
    };
    let proc = Path::new("/proc/self").exists();
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else {
            continue;
        };
        let Some(rest) = name.strip_suffix(".tmp") else {
            continue;
        };
        if let Some(rest) = rest.strip_prefix(STAGING_PREFIX) {
            let pid = rest.split('.').next().and_then(|p| p.parse::<u32>().ok());
            let alive = |pid: u32| Path::new(&format!("/proc/{pid}")).exists();
            if let Some(pid) = pid
                && proc
                && pid != std::process::id()
                && !alive(pid)
                && e.file_type().is_ok_and(|t| t.is_dir())
            {
                let _ = std::fs::remove_dir_all(e.path());
            }
        } else if LEGACY_TEMPORARIES.iter().any(|f| {
            rest.strip_prefix(&format!(".{f}."))
                .is_some_and(|r| !r.is_empty() && !r.contains('.'))
        }) && e.file_type().is_ok_and(|t| t.is_file())
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Makes a folder's entries (creations, renames, removals) durable.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        std::fs::File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        Ok(())
    }
}

/// Formats a float so that it reads back to the same bits (shortest round-trip form).
pub fn fmt_float(x: f64) -> String {
    let mut s = format!("{x:?}");
    if s.ends_with(".0") {
        s.truncate(s.len() - 2);
    }
    s
}

/// Writes `trajectory.csv`: header `t,V0_v,V0_w,...`, one row per sample, round-trip floats.
pub fn write_csv(path: &Path, traj: &Trajectory) -> Result<(), OutputError> {
    write_atomic(path, |w| {
        writeln!(w, "{}", traj.header().join(","))?;
        let mut line = String::new();
        for i in 0..traj.len() {
            line.clear();
            for (j, x) in traj.row(i).iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                line.push_str(&fmt_float(*x));
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    })
}

/// Writes `trajectory.npz`: `t` (samples), `states` (samples x 2n, columns in CSV header order
/// without `t`) and `columns` (the names), readable by `numpy.load`.
pub fn write_npz(path: &Path, traj: &Trajectory) -> Result<(), OutputError> {
    // Every entry carries the same fixed zip timestamp (1980-01-01, the format's epoch) instead of
    // the time of writing, so that the same run gives the same bytes.
    let entry = || {
        npyz::zip::write::FileOptions::default().last_modified_time(npyz::zip::DateTime::default())
    };
    write_atomic(path, |w| {
        let mut buf = std::io::Cursor::new(Vec::new());
        {
            let mut npz = npyz::npz::NpzWriter::new(&mut buf);
            let mut t = npz
                .array("t", entry())?
                .default_dtype()
                .shape(&[traj.len() as u64])
                .begin_nd()?;
            t.extend(traj.t.iter().copied())?;
            t.finish()?;
            let cols = 2 * traj.neurons();
            let mut s = npz
                .array("states", entry())?
                .default_dtype()
                .shape(&[traj.len() as u64, cols as u64])
                .begin_nd()?;
            for i in 0..traj.len() {
                s.extend(traj.row(i)[1..].iter().copied())?;
            }
            s.finish()?;
            let names: Vec<String> = traj.header()[1..].to_vec();
            let width = names.iter().map(|n| n.len()).max().unwrap_or(1);
            let type_str: npyz::TypeStr = format!("<U{width}")
                .parse()
                .map_err(|e: npyz::ParseTypeStrError| std::io::Error::other(e.to_string()))?;
            let dtype = npyz::DType::Plain(type_str);
            let mut c = npz
                .array("columns", entry())?
                .dtype(dtype)
                .shape(&[names.len() as u64])
                .begin_nd()?;
            for n in &names {
                c.push(&n.chars().collect::<Vec<char>>())?;
            }
            c.finish()?;
        }
        w.write_all(&buf.into_inner())
    })
}

/// Who made an output: recorded in every file undulate writes.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance {
    /// Always `"undulate"`.
    pub program: &'static str,
    /// undulate's version.
    pub version: &'static str,
    /// Where the model came from (a path, or `<default model>`).
    pub model_source: String,
    /// The `--set` overrides applied.
    pub overrides: Vec<String>,
    /// FNV-1a fingerprint of the resolved model's TOML.
    pub model_fingerprint: String,
}

impl Provenance {
    /// Provenance of a model loaded from `source` with `overrides`.
    pub fn new(model: &Model, source: &str, overrides: &[String]) -> Self {
        Provenance {
            program: "undulate",
            version: crate::VERSION,
            model_source: source.to_string(),
            overrides: overrides.to_vec(),
            model_fingerprint: model.fingerprint(),
        }
    }
}

/// Writes pretty JSON atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), OutputError> {
    write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}

//! The WCON reader: a file as the spec means it, in seconds and millimetres.
//!
//! [`read_path`] (and [`read_str`] for text in memory) does what `WCON_format.md` asks of a
//! reader, so that every tracker's file reads the same:
//!
//! * **units**: every spelling the spec allows ([`super::units`]); times become seconds and
//!   `x`, `y`, `cx`, `cy`, `ox`, `oy`, `px`, `py` millimetres; other quantities with a unit
//!   (in `metadata`, custom `@...` blocks and data records) their standard unit, except inside
//!   `metadata.settings`, non-`@` keys of custom blocks and `units` itself, as the spec says;
//! * **origins**: with `ox`/`oy`, every position at that time (`x`, `y`, `cx`, `cy`, `px`, `py`)
//!   is relative to the origin and is returned absolute; without them, centroids and spines are
//!   already absolute (the `offset_*` conformance files, which all hold the same points);
//! * **records split over entries**: each worm's records (by `id`; numeric ids are their
//!   decimal text) are merged and sorted by time; a time given twice for one worm (which the
//!   spec says should not happen) keeps its first record, with a note if they differ;
//! * **several files**: a `files` block's `prev`/`next` chunks are read (beside the file, or in
//!   the same archive) and merged; a `.zip` archive's one file is read, or with several, the
//!   chain from the first, and any `.wcon` file left unread is an error;
//! * **missing values**: `null` stays `None`.
//!
//! Files the spec forbids give a [`WconError`] naming the file and the field at fault.

use super::units::{Dimension, Unit, UnitError};
use serde_json::{Map, Value};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The most WCON text one read takes in, over all its chunks (uncompressed: a guard against zip
/// bombs), on a machine with the memory for it: 2 GiB.
pub const MAX_TEXT_BYTES: u64 = 2 << 30;

/// About how many bytes of memory a byte of WCON text takes while it is parsed and merged (the
/// JSON tree, then the points): the text one read takes in is at most the machine's available
/// memory over this ([`undulate_core::input::memory_limit`]).
pub const MEMORY_PER_TEXT_BYTE: u64 = 16;

/// The most chunks one `files` chain may link.
pub const MAX_CHUNKS: usize = 10_000;

/// Why a WCON file could not be read. `Display` is one line naming the file (and the field).
#[derive(Debug, thiserror::Error)]
pub enum WconError {
    /// The file (or a linked chunk) could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        reason: String,
    },
    /// Not JSON.
    #[error("{file}: not valid JSON: {reason}")]
    Json {
        /// The file.
        file: String,
        /// The JSON parser's message (with line and column).
        reason: String,
    },
    /// A zip archive that cannot be opened or holds no (or unlinked) WCON files.
    #[error("{file}: {reason}")]
    Archive {
        /// The archive.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A field the spec forbids or that breaks its rules.
    #[error("{file}: {message}")]
    Field {
        /// The file (`archive.zip!inner.wcon` inside archives).
        file: String,
        /// Where, as a path into the document: `data[2].x[5]`, `units.t`.
        field: String,
        /// The whole message, starting with the field.
        message: String,
    },
}

/// A structural fault before the file's name is known: the field and the message.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fault {
    pub field: String,
    pub message: String,
}

impl Fault {
    fn new(field: impl Into<String>, message: impl Into<String>) -> Fault {
        Fault {
            field: field.into(),
            message: message.into(),
        }
    }
    fn at(field: &str, reason: impl std::fmt::Display) -> Fault {
        Fault::new(field, format!("{field}: {reason}"))
    }
    fn in_file(self, file: &str) -> WconError {
        WconError::Field {
            file: file.to_string(),
            field: self.field,
            message: self.message,
        }
    }
}

/// A value as errors quote it: JSON, clipped when long.
fn show(v: &Value) -> String {
    undulate_core::model::clip(&v.to_string()).into_owned()
}

/// One worm: all its records merged, in time order, in seconds and millimetres.
#[derive(Debug, Clone, PartialEq)]
pub struct Worm {
    /// The worm's id (numeric ids as their decimal text).
    pub id: String,
    /// Times, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// Per time, the x coordinates of the spine, absolute (origin applied), mm.
    pub x: Vec<Vec<Option<f64>>>,
    /// Per time, the y coordinates, mm.
    pub y: Vec<Vec<Option<f64>>>,
    /// Per time, the centroid (absolute), if the file gives it.
    pub cx: Option<Vec<Option<f64>>>,
    /// Per time, the centroid's y.
    pub cy: Option<Vec<Option<f64>>>,
    /// Per time, the perimeter's x (absolute), if given point by point.
    pub px: Option<Vec<Vec<Option<f64>>>>,
    /// Per time, the perimeter's y.
    pub py: Option<Vec<Vec<Option<f64>>>>,
    /// Per time, `head` ("L", "R", "?"), `None` where not given.
    pub head: Vec<Option<String>>,
    /// Per time, `ventral` ("CW", "CCW", "?").
    pub ventral: Vec<Option<String>>,
    /// Custom `@...` data of the records, converted: per-time arrays merged in time order,
    /// constants kept once.
    pub custom: Map<String, Value>,
}

/// A WCON file (or chain of chunks) as the spec means it.
#[derive(Debug, Clone, PartialEq)]
pub struct WconFile {
    /// The worms, in order of first appearance.
    pub worms: Vec<Worm>,
    /// The units the values now have (`t`: `"s"`, `x`: `"mm"`, ...); a quantity whose unit the
    /// reader does not know keeps its unit string and its values.
    pub units: Map<String, Value>,
    /// `metadata`, its quantities converted (not `settings`).
    pub metadata: Option<Value>,
    /// Top-level custom `@...` blocks, converted.
    pub custom: Map<String, Value>,
    /// The files read, in order (one unless chunks were linked).
    pub files: Vec<String>,
    /// What the reader dropped or could not interpret (custom data it could not merge).
    pub notes: Vec<String>,
}

impl WconFile {
    /// The reader's JSON: `{"worms": [{"id", "t", "x", "y"}]}`, missing values as `null`.
    pub fn to_json(&self) -> Value {
        let num = |v: &Option<f64>| v.map_or(Value::Null, Value::from);
        let rows = |a: &Vec<Vec<Option<f64>>>| {
            Value::Array(
                a.iter()
                    .map(|r| Value::Array(r.iter().map(num).collect()))
                    .collect(),
            )
        };
        let worms: Vec<Value> = self
            .worms
            .iter()
            .map(|w| {
                serde_json::json!({
                    "id": w.id,
                    "t": w.t,
                    "x": rows(&w.x),
                    "y": rows(&w.y),
                })
            })
            .collect();
        serde_json::json!({ "worms": worms })
    }

    /// Time records over all worms.
    pub fn records(&self) -> usize {
        self.worms.iter().map(|w| w.t.len()).sum()
    }
}

/// Reads a WCON file: `.wcon`/`.json` text, or a `.zip` archive of `.wcon` files.
pub fn read_path(path: &Path) -> Result<WconFile, WconError> {
    read_path_within(
        path,
        undulate_core::input::memory_limit(MAX_TEXT_BYTES, MEMORY_PER_TEXT_BYTE),
    )
}

/// [`read_path`], taking in at most `limit` bytes of text over all chunks (uncompressed);
/// more is refused before it is read where the sizes are known (a file's length, a zip entry's
/// declared size), and as soon as it is reached otherwise.
pub fn read_path_within(path: &Path, limit: u64) -> Result<WconFile, WconError> {
    let name = path.display().to_string();
    let is_zip = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("zip"));
    let mut source = if is_zip {
        Source::zip(path, limit)?
    } else {
        Source::Dir {
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            left: Budget::new(limit),
        }
    };
    let first = if is_zip {
        source.first_entry()?
    } else {
        path.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| name.clone())
    };
    let mut reader = Reader::default();
    let text = if is_zip {
        source.load(&first, &name)?
    } else {
        source.read_file(path)?
    };
    let display_first = if is_zip {
        format!("{name}!{first}")
    } else {
        name.clone()
    };
    reader.chain(&mut source, &first, display_first, text, &name)?;
    if let Source::Zip { names, .. } = &source {
        let unread: Vec<&String> = names
            .iter()
            .filter(|n| !reader.visited.contains_key(n.as_str()))
            .collect();
        if !unread.is_empty() {
            return Err(WconError::Archive {
                file: name,
                reason: format!(
                    "holds WCON files that {first} does not link through `files`: {}",
                    undulate_core::model::clip(
                        &unread
                            .iter()
                            .map(|s| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                ),
            });
        }
    }
    reader.finish()
}

/// Reads WCON text held in memory (`origin` names it in errors). A `files` block is not
/// followed (there is no folder to look in).
pub fn read_str(text: &str, origin: &str) -> Result<WconFile, WconError> {
    let mut reader = Reader::default();
    let doc = parse_json(text, origin)?;
    reader.add(doc, origin)?;
    reader.finish()
}

fn parse_json(text: &str, origin: &str) -> Result<Value, WconError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    serde_json::from_str(text).map_err(|e| WconError::Json {
        file: origin.to_string(),
        reason: e.to_string(),
    })
}

/// Where the chunks come from, and how much text may still be taken in (`left` bytes).
enum Source {
    Dir {
        dir: std::path::PathBuf,
        left: Budget,
    },
    Zip {
        archive: zip::ZipArchive<std::io::BufReader<std::fs::File>>,
        names: Vec<String>,
        left: Budget,
    },
}

/// The text a read may still take in, of its whole budget.
#[derive(Debug, Clone, Copy)]
struct Budget {
    left: u64,
    total: u64,
}

impl Budget {
    fn new(total: u64) -> Self {
        Budget { left: total, total }
    }
}

/// The refusal of text past the read's budget.
fn too_much(file: String, what: &str, limit: u64) -> WconError {
    WconError::Io {
        file,
        reason: format!(
            "{what}: more WCON text in all than the {limit} bytes one read may take in (at most \
             {MAX_TEXT_BYTES}, and 1/{MEMORY_PER_TEXT_BYTE} of this machine's available memory)"
        ),
    }
}

impl Source {
    fn zip(path: &Path, limit: u64) -> Result<Source, WconError> {
        let name = path.display().to_string();
        undulate_core::input::check_file(path, u64::MAX).map_err(|e| WconError::Io {
            file: name.clone(),
            reason: e.reason,
        })?;
        let f = std::fs::File::open(path).map_err(|e| WconError::Io {
            file: name.clone(),
            reason: e.to_string(),
        })?;
        let archive =
            zip::ZipArchive::new(std::io::BufReader::new(f)).map_err(|e| WconError::Archive {
                file: name.clone(),
                reason: format!("not a readable zip archive: {e}"),
            })?;
        let mut names: Vec<String> = Vec::with_capacity(archive.len());
        for n in archive.file_names() {
            let n = n.map_err(|e| WconError::Archive {
                file: name.clone(),
                reason: format!("an entry's name is unreadable: {e}"),
            })?;
            if !n.ends_with('/') {
                names.push(n.into_owned());
            }
        }
        names.sort();
        if names.is_empty() {
            return Err(WconError::Archive {
                file: name,
                reason: "the archive holds no files".into(),
            });
        }
        // Every later message names the entry it is about, and a message is one line: a name
        // with a line break or another control character is refused here, once, quoted.
        if let Some(bad) = names.iter().find(|n| n.chars().any(char::is_control)) {
            return Err(WconError::Archive {
                file: name,
                reason: format!(
                    "an entry's name holds a control character: {}",
                    undulate_core::model::clip(&bad.escape_debug().to_string())
                ),
            });
        }
        if let Some(bad) = names
            .iter()
            .find(|n| !n.to_ascii_lowercase().ends_with(".wcon"))
        {
            return Err(WconError::Archive {
                file: name,
                reason: format!(
                    "{}: files in a WCON archive must end in .wcon",
                    undulate_core::model::clip(bad)
                ),
            });
        }
        Ok(Source::Zip {
            archive,
            names,
            left: Budget::new(limit),
        })
    }

    /// The text of a chunk file (not in an archive), counted against the budget.
    fn read_file(&mut self, path: &Path) -> Result<String, WconError> {
        let shown = path.display().to_string();
        let left = match self {
            Source::Dir { left, .. } | Source::Zip { left, .. } => left,
        };
        let text = undulate_core::input::read_text(path, left.left).map_err(|e| {
            if e.kind == undulate_core::input::InputErrorKind::TooLarge {
                too_much(shown.clone(), &e.reason, left.total)
            } else {
                WconError::Io {
                    file: shown.clone(),
                    reason: e.reason,
                }
            }
        })?;
        left.left -= text.len() as u64;
        Ok(text)
    }

    fn first_entry(&self) -> Result<String, WconError> {
        match self {
            Source::Zip { names, .. } => Ok(names[0].clone()),
            Source::Dir { .. } => unreachable!("only archives have entries"),
        }
    }

    /// The text of chunk `name` (`archive` names the archive in errors).
    fn load(&mut self, name: &str, archive_name: &str) -> Result<String, WconError> {
        use std::io::Read as _;
        match self {
            Source::Dir { dir, .. } => {
                let p = dir.join(name);
                self.read_file(&p)
            }
            Source::Zip { archive, left, .. } => {
                let shown = format!("{archive_name}!{name}");
                let entry = archive.by_name(name).map_err(|e| WconError::Archive {
                    file: shown.clone(),
                    reason: format!("cannot open: {e}"),
                })?;
                // The declared size first (nothing is inflated for a bomb that says what it
                // is), then the inflated bytes themselves (a declared size may lie).
                let declared = entry.size();
                if declared > left.left {
                    return Err(too_much(
                        shown,
                        &format!("expands to {declared} bytes"),
                        left.total,
                    ));
                }
                let mut bytes = Vec::new();
                entry
                    .take(left.left + 1)
                    .read_to_end(&mut bytes)
                    .map_err(|e| WconError::Io {
                        file: shown.clone(),
                        reason: e.to_string(),
                    })?;
                if bytes.len() as u64 > left.left {
                    return Err(too_much(
                        shown,
                        "expands past its declared size",
                        left.total,
                    ));
                }
                left.left -= bytes.len() as u64;
                String::from_utf8(bytes).map_err(|e| WconError::Io {
                    file: shown,
                    reason: format!(
                        "not UTF-8 text (invalid byte at offset {})",
                        e.utf8_error().valid_up_to()
                    ),
                })
            }
        }
    }

    fn shown(&self, name: &str, archive_name: &str) -> String {
        match self {
            Source::Dir { dir, .. } => dir.join(name).display().to_string(),
            Source::Zip { .. } => format!("{archive_name}!{name}"),
        }
    }
}

/// One time point of one worm, in standard units, before merging.
#[derive(Debug, Clone, PartialEq)]
#[allow(
    clippy::type_complexity,
    reason = "x and y coordinates side by side, as WCON lays them out"
)]
struct Point {
    t: f64,
    x: Vec<Option<f64>>,
    y: Vec<Option<f64>>,
    c: Option<(Option<f64>, Option<f64>)>,
    p: Option<(Vec<Option<f64>>, Vec<Option<f64>>)>,
    head: Option<String>,
    ventral: Option<String>,
    custom: Map<String, Value>,
}

#[derive(Default)]
struct Reader {
    /// Chunk name -> shown name, of every chunk read.
    visited: HashMap<String, String>,
    files: Vec<String>,
    order: Vec<String>,
    /// id -> (points, where each came from).
    worms: HashMap<String, Vec<(Point, String)>>,
    /// id -> custom constants, and keys that conflicted.
    constants: HashMap<String, Map<String, Value>>,
    units: Map<String, Value>,
    metadata: Option<Value>,
    custom: Map<String, Value>,
    notes: Vec<String>,
}

impl Reader {
    /// Reads chunk `first` and every chunk its `files` block links, breadth first.
    fn chain(
        &mut self,
        source: &mut Source,
        first: &str,
        first_shown: String,
        text: String,
        archive_name: &str,
    ) -> Result<(), WconError> {
        let mut queue =
            std::collections::VecDeque::from([(first.to_string(), first_shown, Some(text))]);
        self.visited.insert(first.to_string(), String::new());
        while let Some((name, shown, text)) = queue.pop_front() {
            let text = match text {
                Some(t) => t,
                None => source.load(&name, archive_name)?,
            };
            let doc = parse_json(&text, &shown)?;
            drop(text);
            let links = links(&doc, &name).map_err(|f| f.in_file(&shown))?;
            self.add(doc, &shown)?;
            for l in links {
                if self.visited.contains_key(&l) {
                    continue;
                }
                if self.visited.len() >= MAX_CHUNKS {
                    return Err(WconError::Archive {
                        file: shown,
                        reason: format!("`files` links more than {MAX_CHUNKS} chunks"),
                    });
                }
                let s = source.shown(&l, archive_name);
                self.visited.insert(l.clone(), s.clone());
                queue.push_back((l, s, None));
            }
        }
        Ok(())
    }

    /// Adds one parsed document.
    fn add(&mut self, doc: Value, file: &str) -> Result<(), WconError> {
        self.files.push(file.to_string());
        let Value::Object(mut top) = doc else {
            return Err(Fault::new("", "the top level must be a JSON object").in_file(file));
        };
        let units = match top.remove("units") {
            Some(Value::Object(u)) => u,
            Some(v) => {
                return Err(
                    Fault::at("units", format!("must be an object, found {}", show(&v)))
                        .in_file(file),
                );
            }
            None => return Err(Fault::new("units", "units is required").in_file(file)),
        };
        let table = UnitTable::new(&units).map_err(|f| f.in_file(file))?;
        for (k, u) in &table.units {
            let std = Value::String(u.dimension.standard_unit());
            self.units.entry(k.clone()).or_insert(std);
        }
        for (k, raw) in &table.unknown {
            self.units
                .entry(k.clone())
                .or_insert(Value::String(raw.clone()));
        }
        let data = match top.remove("data") {
            Some(Value::Array(a)) => a,
            Some(o @ Value::Object(_)) => vec![o],
            Some(v) => {
                return Err(Fault::at(
                    "data",
                    format!(
                        "must be a record or an array of records, found {}",
                        show(&v)
                    ),
                )
                .in_file(file));
            }
            None => return Err(Fault::new("data", "data is required").in_file(file)),
        };
        if !data.is_empty() {
            for q in ["t", "x", "y"] {
                if !table.units.contains_key(q) && !table.unknown.contains_key(q) {
                    return Err(Fault::new(
                        format!("units.{q}"),
                        format!("units.{q} is required when there is data"),
                    )
                    .in_file(file));
                }
            }
        }
        if let Some(mut m) = top.remove("metadata") {
            table
                .convert_metadata(&mut m, "metadata")
                .map_err(|f| f.in_file(file))?;
            if self.metadata.is_none() {
                self.metadata = Some(m);
            }
        }
        for (k, mut v) in top {
            if k.starts_with('@') {
                table
                    .convert_custom(&mut v, &k)
                    .map_err(|f| f.in_file(file))?;
                self.custom.entry(k).or_insert(v);
            }
        }
        for (i, r) in data.into_iter().enumerate() {
            let raw = raw_record(i, &r).map_err(|f| f.in_file(file))?;
            self.add_record(i, raw, &r, &table, file)?;
        }
        Ok(())
    }

    /// Adds record `i` of `file` (read by [`raw_record`]): its values converted to standard
    /// units and shifted by its origin, its custom data split into per-time values and the
    /// worm's constants, its points appended to its worm's.
    fn add_record(
        &mut self,
        i: usize,
        raw: RawRecord,
        record: &Value,
        table: &UnitTable,
        file: &str,
    ) -> Result<(), WconError> {
        let ctx = RecordContext { i, table, file };
        let ut = ctx.need("t", Dimension::TIME)?;
        let ux = ctx.need("x", Dimension::LENGTH)?;
        let uy = ctx.need("y", Dimension::LENGTH)?;
        let origin = ctx.origin(&raw)?;
        let ucx = if raw.centroid.is_some() {
            Some((
                ctx.need("cx", Dimension::LENGTH)?,
                ctx.need("cy", Dimension::LENGTH)?,
            ))
        } else {
            None
        };
        let upx = if raw.perimeter.is_some() {
            Some((
                ctx.need("px", Dimension::LENGTH)?,
                ctx.need("py", Dimension::LENGTH)?,
            ))
        } else {
            None
        };
        let per_time = self.record_custom(&ctx, &raw, record)?;
        let units = PointUnits {
            t: ut,
            x: ux,
            y: uy,
            centroid: ucx,
            perimeter: upx,
        };
        let points = ctx.points(&raw, &units, origin.as_deref(), per_time)?;
        if !self.worms.contains_key(&raw.id) {
            self.order.push(raw.id.clone());
        }
        let whence = format!("{file} data[{i}]");
        self.worms
            .entry(raw.id)
            .or_default()
            .extend(points.into_iter().map(|p| (p, whence.clone())));
        Ok(())
    }

    /// Custom data of the record, converted, then split into per-time values (returned, one map
    /// per time) and constants (kept as the worm's, the first record's where they differ).
    fn record_custom(
        &mut self,
        ctx: &RecordContext<'_>,
        raw: &RawRecord,
        record: &Value,
    ) -> Result<Vec<Map<String, Value>>, WconError> {
        let (table, file) = (ctx.table, ctx.file);
        let at = |f: &str| ctx.at(f);
        let n = raw.t.len();
        let mut per_time: Vec<Map<String, Value>> = vec![Map::new(); n];
        let Value::Object(obj) = record else {
            unreachable!("raw_record accepted an object")
        };
        for (k, v) in obj.iter().filter(|(k, _)| k.starts_with('@')) {
            let mut v = v.clone();
            table
                .convert_custom(&mut v, &at(k))
                .map_err(|f| f.in_file(file))?;
            match split_per_time(v, n) {
                Ok(parts) => {
                    for (j, p) in parts.into_iter().enumerate() {
                        per_time[j].insert(k.clone(), p);
                    }
                }
                Err(constant) => {
                    let c = self.constants.entry(raw.id.clone()).or_default();
                    match c.get(k) {
                        Some(old) if *old != constant => {
                            self.notes.push(format!(
                                "{file}: {}: differs from an earlier record of worm {:?}; kept the first",
                                at(k),
                                raw.id
                            ));
                        }
                        Some(_) => {}
                        None => {
                            c.insert(k.clone(), constant);
                        }
                    }
                }
            }
        }
        Ok(per_time)
    }

    fn finish(mut self) -> Result<WconFile, WconError> {
        let mut worms = Vec::with_capacity(self.order.len());
        for id in &self.order {
            let mut pts = self.worms.remove(id).unwrap_or_default();
            pts.sort_by(|a, b| a.0.t.total_cmp(&b.0.t));
            let mut kept: Vec<(Point, String)> = Vec::with_capacity(pts.len());
            for (p, w) in pts {
                if let Some((last, lw)) = kept.last()
                    && last.t == p.t
                {
                    if *last != p {
                        // The spec says a time "should not" be given twice for one worm: a
                        // recommendation, not a rule; the first record stands.
                        self.notes.push(format!(
                            "worm {:?} has two different records at t = {} s ({lw} and {w}); kept the first",
                            undulate_core::model::clip(id),
                            p.t
                        ));
                    }
                    continue;
                }
                kept.push((p, w));
            }
            let any_c = kept.iter().any(|(p, _)| p.c.is_some());
            let any_p = kept.iter().any(|(p, _)| p.p.is_some());
            let mut custom = self.constants.remove(id).unwrap_or_default();
            let keys: Vec<String> = {
                let mut ks: Vec<String> = kept
                    .iter()
                    .flat_map(|(p, _)| p.custom.keys().cloned())
                    .collect();
                ks.sort();
                ks.dedup();
                ks
            };
            for k in keys {
                let vals: Vec<Value> = kept
                    .iter()
                    .map(|(p, _)| p.custom.get(&k).cloned().unwrap_or(Value::Null))
                    .collect();
                custom.insert(k, join_per_time(vals));
            }
            let w = Worm {
                id: id.clone(),
                t: kept.iter().map(|(p, _)| p.t).collect(),
                cx: any_c.then(|| kept.iter().map(|(p, _)| p.c.and_then(|c| c.0)).collect()),
                cy: any_c.then(|| kept.iter().map(|(p, _)| p.c.and_then(|c| c.1)).collect()),
                px: any_p.then(|| {
                    kept.iter()
                        .map(|(p, _)| p.p.as_ref().map(|p| p.0.clone()).unwrap_or_default())
                        .collect()
                }),
                py: any_p.then(|| {
                    kept.iter()
                        .map(|(p, _)| p.p.as_ref().map(|p| p.1.clone()).unwrap_or_default())
                        .collect()
                }),
                head: kept.iter().map(|(p, _)| p.head.clone()).collect(),
                ventral: kept.iter().map(|(p, _)| p.ventral.clone()).collect(),
                x: Vec::new(),
                y: Vec::new(),
                custom,
            };
            let (x, y) = kept.into_iter().map(|(p, _)| (p.x, p.y)).unzip();
            worms.push(Worm { x, y, ..w });
        }
        Ok(WconFile {
            worms,
            units: self.units,
            metadata: self.metadata,
            custom: self.custom,
            files: self.files,
            notes: self.notes,
        })
    }
}

/// Record `i` of `file`, with the file's units: where its values are, and their conversion.
struct RecordContext<'a> {
    i: usize,
    table: &'a UnitTable,
    file: &'a str,
}

/// The units of a record's values: time and spine always, centroid and perimeter where the
/// record has them.
struct PointUnits<'a> {
    t: &'a Unit,
    x: &'a Unit,
    y: &'a Unit,
    centroid: Option<(&'a Unit, &'a Unit)>,
    perimeter: Option<(&'a Unit, &'a Unit)>,
}

/// A value shifted by its origin offset: unshifted where the record has no origin, missing
/// where either is.
fn shift(v: Option<f64>, o: Option<Option<f64>>) -> Option<f64> {
    match o {
        None => v,
        Some(o) => match (v, o) {
            (Some(v), Some(o)) => Some(v + o),
            _ => None,
        },
    }
}

impl<'a> RecordContext<'a> {
    /// Where field `f` of the record is, for errors.
    fn at(&self, f: &str) -> String {
        format!("data[{}].{f}", self.i)
    }

    /// The unit of quantity `q` (an error where the file gives none).
    fn need(&self, q: &str, d: Dimension) -> Result<&'a Unit, WconError> {
        self.table.get(q, d).map_err(|f| f.in_file(self.file))
    }

    /// `v` (in `u`, at `field`) in standard units; a value that overflows is an error.
    fn conv(&self, u: &Unit, v: Option<f64>, field: &str) -> Result<Option<f64>, WconError> {
        match v {
            None => Ok(None),
            Some(v) => {
                let s = u.to_standard(v);
                if s.is_finite() {
                    Ok(Some(s))
                } else {
                    Err(Fault::at(
                        field,
                        format!(
                            "{} is out of range once converted",
                            undulate_core::output::fmt_float(v)
                        ),
                    )
                    .in_file(self.file))
                }
            }
        }
    }

    /// The record's origin per time, in standard units (`None` where it has none).
    #[allow(
        clippy::type_complexity,
        reason = "x and y coordinates side by side, as WCON lays them out"
    )]
    fn origin(
        &self,
        raw: &RawRecord,
    ) -> Result<Option<Vec<(Option<f64>, Option<f64>)>>, WconError> {
        let at = |f: &str| self.at(f);
        let n = raw.t.len();
        Ok(match &raw.origin {
            Some((ox, oy)) => {
                let uox = self.need("ox", Dimension::LENGTH)?;
                let uoy = self.need("oy", Dimension::LENGTH)?;
                let mut o = Vec::with_capacity(n);
                for j in 0..n {
                    o.push((
                        self.conv(uox, ox[j], &format!("{}[{j}]", at("ox")))?,
                        self.conv(uoy, oy[j], &format!("{}[{j}]", at("oy")))?,
                    ));
                }
                Some(o)
            }
            None => None,
        })
    }

    /// The record's points, one per time: every value in standard units, positions shifted by
    /// the origin, with the time's custom data.
    fn points(
        &self,
        raw: &RawRecord,
        units: &PointUnits<'_>,
        origin: Option<&[(Option<f64>, Option<f64>)]>,
        per_time: Vec<Map<String, Value>>,
    ) -> Result<Vec<Point>, WconError> {
        let at = |f: &str| self.at(f);
        let conv = |u: &Unit, v: Option<f64>, field: &str| self.conv(u, v, field);
        let (ut, ux, uy) = (units.t, units.x, units.y);
        let n = raw.t.len();
        let mut points = Vec::with_capacity(n);
        for (j, custom) in per_time.into_iter().enumerate() {
            let o = origin.map(|o| o[j]);
            let t = conv(ut, Some(raw.t[j]), &format!("{}[{j}]", at("t")))?.unwrap_or(f64::NAN);
            let mut xs = Vec::with_capacity(raw.x[j].len());
            for (k, v) in raw.x[j].iter().enumerate() {
                xs.push(shift(
                    conv(ux, *v, &format!("{}[{j}][{k}]", at("x")))?,
                    o.map(|o| o.0),
                ));
            }
            let mut ys = Vec::with_capacity(raw.y[j].len());
            for (k, v) in raw.y[j].iter().enumerate() {
                ys.push(shift(
                    conv(uy, *v, &format!("{}[{j}][{k}]", at("y")))?,
                    o.map(|o| o.1),
                ));
            }
            let c = match (&raw.centroid, units.centroid) {
                (Some((cx, cy)), Some((ucx, ucy))) => Some((
                    shift(conv(ucx, cx[j], &at("cx"))?, o.map(|o| o.0)),
                    shift(conv(ucy, cy[j], &at("cy"))?, o.map(|o| o.1)),
                )),
                _ => None,
            };
            let p = match (&raw.perimeter, units.perimeter) {
                (Some((px, py)), Some((upx, upy))) => {
                    let mut a = Vec::new();
                    for v in &px[j] {
                        a.push(shift(conv(upx, *v, &at("px"))?, o.map(|o| o.0)));
                    }
                    let mut b = Vec::new();
                    for v in &py[j] {
                        b.push(shift(conv(upy, *v, &at("py"))?, o.map(|o| o.1)));
                    }
                    Some((a, b))
                }
                _ => None,
            };
            points.push(Point {
                t,
                x: xs,
                y: ys,
                c,
                p,
                head: raw.head[j].clone(),
                ventral: raw.ventral[j].clone(),
                custom,
            });
        }
        Ok(points)
    }
}

/// The chunk names a document's `files` block links (`prev` and `next`). With `current` (the
/// spec's form) they are file names; with `this` (the older form some archives use, e.g.
/// `"this": "_0", "next": ["_1"]`) each replaces the last `this` in the name of the file being
/// read, `name`.
fn links(doc: &Value, name: &str) -> Result<Vec<String>, Fault> {
    let Some(files) = doc.get("files") else {
        return Ok(Vec::new());
    };
    let Value::Object(f) = files else {
        return Err(Fault::at(
            "files",
            format!("must be an object, found {}", show(files)),
        ));
    };
    let mut out = Vec::new();
    for key in ["prev", "next"] {
        match f.get(key) {
            None | Some(Value::Null) => {}
            Some(Value::String(s)) => out.push(s.clone()),
            Some(Value::Array(a)) => {
                for (j, v) in a.iter().enumerate() {
                    match v {
                        Value::String(s) => out.push(s.clone()),
                        other => {
                            return Err(Fault::at(
                                &format!("files.{key}[{j}]"),
                                format!("must be a file name, found {}", show(other)),
                            ));
                        }
                    }
                }
            }
            Some(other) => {
                return Err(Fault::at(
                    &format!("files.{key}"),
                    format!(
                        "must be a file name or an array of them, found {}",
                        show(other)
                    ),
                ));
            }
        }
    }
    if let Some(Value::String(this)) = f.get("this")
        && !this.is_empty()
        && !f.contains_key("current")
    {
        let Some(k) = name.rfind(this.as_str()) else {
            return Err(Fault::at(
                "files.this",
                format!(
                    "{} is not part of the file's name {name:?}",
                    show(&Value::String(this.clone()))
                ),
            ));
        };
        out = out
            .into_iter()
            .map(|l| format!("{}{l}{}", &name[..k], &name[k + this.len()..]))
            .collect();
    }
    for name in &out {
        // Chunks are siblings: no folders, no way out of the folder or archive.
        if name.is_empty() || name.contains('/') || name.contains('\\') || name == ".." {
            return Err(Fault::at(
                "files",
                format!(
                    "{}: a linked file must be a plain file name",
                    show(&Value::String(name.clone()))
                ),
            ));
        }
    }
    Ok(out)
}

/// A record's per-time custom value: `Ok` with one value per time (an array of `n` entries, or
/// an object of such arrays), `Err` with the value itself when it is a constant.
fn split_per_time(v: Value, n: usize) -> Result<Vec<Value>, Value> {
    match v {
        Value::Array(a) if a.len() == n => Ok(a),
        Value::Object(o)
            if !o.is_empty()
                && o.values()
                    .all(|v| v.as_array().is_some_and(|a| a.len() == n)) =>
        {
            let mut parts = vec![Map::new(); n];
            for (k, v) in o {
                let Value::Array(a) = v else { unreachable!() };
                for (j, e) in a.into_iter().enumerate() {
                    parts[j].insert(k.clone(), e);
                }
            }
            Ok(parts.into_iter().map(Value::Object).collect())
        }
        other => Err(other),
    }
}

/// The inverse of [`split_per_time`] over the merged times.
fn join_per_time(vals: Vec<Value>) -> Value {
    if vals.iter().all(|v| v.is_object()) {
        let mut keys: Vec<String> = vals
            .iter()
            .flat_map(|v| v.as_object().unwrap().keys().cloned())
            .collect();
        keys.sort();
        keys.dedup();
        let mut out = Map::new();
        for k in keys {
            out.insert(
                k.clone(),
                Value::Array(
                    vals.iter()
                        .map(|v| v.get(&k).cloned().unwrap_or(Value::Null))
                        .collect(),
                ),
            );
        }
        Value::Object(out)
    } else {
        Value::Array(vals)
    }
}

/// The `units` block, parsed.
struct UnitTable {
    units: BTreeMap<String, Unit>,
    /// Quantities whose unit string the reader does not know: kept as they are.
    unknown: BTreeMap<String, String>,
    /// Why each unknown one was not understood.
    why: BTreeMap<String, UnitError>,
}

/// Quantities the reader must interpret, and what they measure.
const REQUIRED_DIMENSIONS: [(&str, Dimension); 9] = [
    ("t", Dimension::TIME),
    ("x", Dimension::LENGTH),
    ("y", Dimension::LENGTH),
    ("cx", Dimension::LENGTH),
    ("cy", Dimension::LENGTH),
    ("ox", Dimension::LENGTH),
    ("oy", Dimension::LENGTH),
    ("px", Dimension::LENGTH),
    ("py", Dimension::LENGTH),
];

impl UnitTable {
    fn new(units: &Map<String, Value>) -> Result<UnitTable, Fault> {
        let mut t = UnitTable {
            units: BTreeMap::new(),
            unknown: BTreeMap::new(),
            why: BTreeMap::new(),
        };
        for (k, v) in units {
            if k.starts_with('@') {
                // Units of a custom block's own keys are not quantities of this file.
                continue;
            }
            let Value::String(s) = v else {
                return Err(Fault::at(
                    &format!("units.{k}"),
                    format!("must be a unit string, found {}", show(v)),
                ));
            };
            match Unit::parse(s) {
                Ok(u) => {
                    if let Some((_, d)) = REQUIRED_DIMENSIONS.iter().find(|(q, _)| q == k)
                        && u.dimension != *d
                    {
                        return Err(Fault::at(
                            &format!("units.{k}"),
                            format!(
                                "{}: is {}, but {k} must be {}",
                                show(v),
                                u.dimension.describe(),
                                d.describe()
                            ),
                        ));
                    }
                    t.units.insert(k.clone(), u);
                }
                Err(e) if REQUIRED_DIMENSIONS.iter().any(|(q, _)| q == k) => {
                    return Err(Fault::at(
                        &format!("units.{k}"),
                        format!("{}: {e}", show(v)),
                    ));
                }
                Err(e) => {
                    t.unknown.insert(k.clone(), s.clone());
                    t.why.insert(k.clone(), e);
                }
            }
        }
        Ok(t)
    }

    /// The unit of `q`, which must be given (and, for the required quantities, be known).
    fn get(&self, q: &str, _d: Dimension) -> Result<&Unit, Fault> {
        self.units.get(q).ok_or_else(|| match self.why.get(q) {
            Some(why) => Fault::at(&format!("units.{q}"), why),
            None => Fault::new(
                format!("units.{q}"),
                format!("units.{q} is required since the data uses {q}"),
            ),
        })
    }

    /// Converts the numbers of `v` (a number, or arrays of them, nested) from `q`'s unit.
    fn convert_value(&self, q: &str, v: &mut Value, at: &str) -> Result<(), Fault> {
        let Some(u) = self.units.get(q) else {
            return Ok(());
        };
        match v {
            Value::Number(n) => {
                if let Some(x) = n.as_f64() {
                    let s = u.to_standard(x);
                    *v = serde_json::Number::from_f64(s)
                        .map(Value::Number)
                        .ok_or_else(|| {
                            Fault::at(
                                at,
                                format!(
                                    "{} is out of range once converted",
                                    undulate_core::output::fmt_float(x)
                                ),
                            )
                        })?;
                }
            }
            Value::Array(a) => {
                for (j, e) in a.iter_mut().enumerate() {
                    self.convert_value(q, e, &format!("{at}[{j}]"))?;
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// A custom block: keys with units convert, `@` keys are custom blocks again, other keys
    /// are opaque.
    fn convert_custom(&self, v: &mut Value, at: &str) -> Result<(), Fault> {
        match v {
            Value::Object(o) => {
                for (k, e) in o.iter_mut() {
                    let here = format!("{at}.{k}");
                    if k.starts_with('@') {
                        self.convert_custom(e, &here)?;
                    } else {
                        self.convert_value(k, e, &here)?;
                    }
                }
            }
            Value::Array(a) => {
                for (j, e) in a.iter_mut().enumerate() {
                    if e.is_object() {
                        self.convert_custom(e, &format!("{at}[{j}]"))?;
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// `metadata`: its fields (and those of its objects: lab, arena, software, ...) convert,
    /// `settings` does not, custom blocks as [`Self::convert_custom`].
    fn convert_metadata(&self, v: &mut Value, at: &str) -> Result<(), Fault> {
        match v {
            Value::Object(o) => {
                for (k, e) in o.iter_mut() {
                    let here = format!("{at}.{k}");
                    if k == "settings" {
                        continue;
                    } else if k.starts_with('@') {
                        self.convert_custom(e, &here)?;
                    } else if self.units.contains_key(k) {
                        self.convert_value(k, e, &here)?;
                    } else if e.is_object() || e.is_array() {
                        self.convert_metadata(e, &here)?;
                    }
                }
            }
            Value::Array(a) => {
                for (j, e) in a.iter_mut().enumerate() {
                    self.convert_metadata(e, &format!("{at}[{j}]"))?;
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// A data record as written, in the file's units: the shapes checked.
#[derive(Debug, Clone, PartialEq)]
#[allow(
    clippy::type_complexity,
    reason = "x and y coordinates side by side, as WCON lays them out"
)]
pub(crate) struct RawRecord {
    pub id: String,
    pub t: Vec<f64>,
    /// Whether `t` was an array.
    pub arrayed: bool,
    pub x: Vec<Vec<Option<f64>>>,
    pub y: Vec<Vec<Option<f64>>>,
    pub origin: Option<(Vec<Option<f64>>, Vec<Option<f64>>)>,
    pub centroid: Option<(Vec<Option<f64>>, Vec<Option<f64>>)>,
    pub perimeter: Option<(Vec<Vec<Option<f64>>>, Vec<Vec<Option<f64>>>)>,
    pub head: Vec<Option<String>>,
    pub ventral: Vec<Option<String>>,
}

fn number(v: &Value, at: &str) -> Result<Option<f64>, Fault> {
    match v {
        Value::Number(n) => n
            .as_f64()
            .filter(|x| x.is_finite())
            .map(Some)
            .ok_or_else(|| Fault::at(at, "not a finite number")),
        Value::Null => Ok(None),
        other => Err(Fault::new(
            at,
            format!("{at}: expected a number, found {}", show(other)),
        )),
    }
}

fn numbers(v: &Value, at: &str) -> Result<Vec<Option<f64>>, Fault> {
    match v {
        Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(j, x)| number(x, &format!("{at}[{j}]")))
            .collect(),
        other => Ok(vec![number(other, at)?]),
    }
}

/// Checks and reads a record's required and known fields (in the file's units).
pub(crate) fn raw_record(i: usize, r: &Value) -> Result<RawRecord, Fault> {
    let at = |f: &str| format!("data[{i}].{f}");
    let Value::Object(o) = r else {
        return Err(Fault::new(
            format!("data[{i}]"),
            format!("data[{i}] must be an object"),
        ));
    };
    let get = |f: &str| {
        o.get(f)
            .ok_or_else(|| Fault::new(at(f), format!("{} is required", at(f))))
    };
    let id = record_id(get("id")?, &at("id"))?;
    let (t, arrayed) = record_times(get("t")?, &at("t"))?;
    if t.is_empty() {
        return Err(Fault::new(
            at("t"),
            format!("{} is required and must not be empty", at("t")),
        ));
    }
    let fields = RecordFields {
        i,
        o,
        n: t.len(),
        arrayed,
    };
    let x = fields.spines("x", get("x")?)?;
    let y = fields.spines("y", get("y")?)?;
    same_point_counts(i, ("x", &x), ("y", &y))?;
    let origin = fields.pair("ox", "oy")?;
    let centroid = fields.pair("cx", "cy")?;
    let perimeter = fields.perimeter()?;
    Ok(RawRecord {
        id,
        t,
        arrayed,
        x,
        y,
        origin,
        centroid,
        perimeter,
        head: fields.labels("head")?,
        ventral: fields.labels("ventral")?,
    })
}

/// A record's `id` (at `at`): a string, or a number as written.
fn record_id(v: &Value, at: &str) -> Result<String, Fault> {
    match v {
        Value::String(s) => Ok(s.clone()),
        Value::Number(n) => Ok(n.to_string()),
        other => Err(Fault::new(
            at,
            format!(
                "{} must be single-valued (a string or number), found {}",
                at,
                show(other)
            ),
        )),
    }
}

/// A record's times `t` (at `at`), and whether they were an array (a single number is one
/// time); a null time is an error.
fn record_times(v: &Value, at: &str) -> Result<(Vec<f64>, bool), Fault> {
    Ok(match v {
        Value::Array(a) => (
            a.iter()
                .enumerate()
                .map(|(j, x)| {
                    let f = format!("{}[{j}]", at);
                    number(x, &f)?.ok_or_else(|| Fault::at(&f, "a time must be a number, not null"))
                })
                .collect::<Result<Vec<_>, _>>()?,
            true,
        ),
        other => (
            vec![
                number(other, at)?
                    .ok_or_else(|| Fault::at(at, "a time must be a number, not null"))?,
            ],
            false,
        ),
    })
}

/// Per time `j`, the two coordinate lists `a` and `b` of record `i` have as many points.
fn same_point_counts(
    i: usize,
    (an, a): (&str, &[Vec<Option<f64>>]),
    (bn, b): (&str, &[Vec<Option<f64>>]),
) -> Result<(), Fault> {
    for (j, (aj, bj)) in a.iter().zip(b).enumerate() {
        if aj.len() != bj.len() {
            return Err(Fault::new(
                format!("data[{i}]"),
                format!(
                    "data[{i}]: {an}[{j}] has {} points but {bn}[{j}] has {}",
                    aj.len(),
                    bj.len()
                ),
            ));
        }
    }
    Ok(())
}

/// The fields of record `i` (its object `o`, with `n` times, `arrayed` where `t` was an array),
/// read one by one.
struct RecordFields<'a> {
    i: usize,
    o: &'a Map<String, Value>,
    n: usize,
    arrayed: bool,
}

impl RecordFields<'_> {
    /// Where field `f` is, for errors.
    fn at(&self, f: &str) -> String {
        format!("data[{}].{f}", self.i)
    }

    /// Per-time values: arrays of arrays (or of single numbers), one entry per time.
    fn spines(&self, f: &str, v: &Value) -> Result<Vec<Vec<Option<f64>>>, Fault> {
        let (at, n) = (|f: &str| self.at(f), self.n);
        if !self.arrayed {
            return Ok(vec![numbers(v, &at(f))?]);
        }
        let Value::Array(a) = v else {
            return Err(Fault::new(
                at(f),
                format!(
                    "{} must be an array with one entry per time, since t is arrayed",
                    at(f)
                ),
            ));
        };
        if n == 1 && a.len() != 1 && a.iter().all(|e| e.is_number() || e.is_null()) {
            // One time, its spine written without the outer array.
            return Ok(vec![numbers(v, &at(f))?]);
        }
        if a.len() != n {
            return Err(Fault::new(
                at(f),
                format!("{} has {} entries for {} times", at(f), a.len(), n),
            ));
        }
        a.iter()
            .enumerate()
            .map(|(j, e)| numbers(e, &format!("{}[{j}]", at(f))))
            .collect()
    }

    /// One value per time.
    fn scalars(&self, f: &str, v: &Value) -> Result<Vec<Option<f64>>, Fault> {
        let vals = numbers(v, &self.at(f))?;
        if vals.len() != self.n {
            return Err(Fault::new(
                self.at(f),
                format!(
                    "{} has {} entries for {} times",
                    self.at(f),
                    vals.len(),
                    self.n
                ),
            ));
        }
        Ok(vals)
    }

    /// Two per-time coordinates given together (`ox` and `oy`, `cx` and `cy`), or neither.
    #[allow(
        clippy::type_complexity,
        reason = "x and y coordinates side by side, as WCON lays them out"
    )]
    fn pair(
        &self,
        a: &str,
        b: &str,
    ) -> Result<Option<(Vec<Option<f64>>, Vec<Option<f64>>)>, Fault> {
        let i = self.i;
        match (self.o.get(a), self.o.get(b)) {
            (None, None) => Ok(None),
            (Some(va), Some(vb)) => Ok(Some((self.scalars(a, va)?, self.scalars(b, vb)?))),
            (Some(_), None) | (None, Some(_)) => Err(Fault::new(
                format!("data[{i}]"),
                format!("data[{i}]: {a} and {b} must be given together"),
            )),
        }
    }

    /// The perimeter `px`, `py` (given together, or neither), as many points in each per time.
    #[allow(
        clippy::type_complexity,
        reason = "x and y coordinates side by side, as WCON lays them out"
    )]
    fn perimeter(&self) -> Result<Option<(Vec<Vec<Option<f64>>>, Vec<Vec<Option<f64>>>)>, Fault> {
        let i = self.i;
        Ok(match (self.o.get("px"), self.o.get("py")) {
            (None, None) => None,
            (Some(a), Some(b)) => {
                let (a, b) = (self.spines("px", a)?, self.spines("py", b)?);
                same_point_counts(i, ("px", &a), ("py", &b))?;
                Some((a, b))
            }
            _ => {
                return Err(Fault::new(
                    format!("data[{i}]"),
                    format!("data[{i}]: px and py must be given together"),
                ));
            }
        })
    }

    /// A label per time (`head`, `ventral`): absent or null, one string for every time, or an
    /// array of one per time.
    fn labels(&self, f: &str) -> Result<Vec<Option<String>>, Fault> {
        let n = self.n;
        match self.o.get(f) {
            None | Some(Value::Null) => Ok(vec![None; n]),
            Some(Value::String(s)) => Ok(vec![Some(s.clone()); n]),
            Some(Value::Array(a)) if a.len() == n => a
                .iter()
                .enumerate()
                .map(|(j, v)| match v {
                    Value::String(s) => Ok(Some(s.clone())),
                    Value::Null => Ok(None),
                    other => Err(Fault::at(
                        &format!("{}[{j}]", self.at(f)),
                        format!("must be a string, found {}", show(other)),
                    )),
                })
                .collect(),
            Some(other) => Err(Fault::at(
                &self.at(f),
                format!(
                    "must be a string or an array of one per time, found {}",
                    show(other)
                ),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"{"units": {"t": "s", "x": "mm", "y": "mm"}, "data": [{"id": "1", "t": [0], "x": [1], "y": [1]}]}"#;

    fn zip_of(path: &Path, files: &[(&str, &[u8])]) {
        use std::io::Write as _;
        let f = std::fs::File::create(path).unwrap();
        let mut z = zip::ZipWriter::new(f);
        for (name, bytes) in files {
            z.start_file(*name, zip::write::SimpleFileOptions::default())
                .unwrap();
            z.write_all(bytes).unwrap();
        }
        z.finish().unwrap();
    }

    #[test]
    fn an_entry_name_with_a_line_break_is_refused_on_one_line() {
        let d = tempfile::tempdir().unwrap();
        let z = d.path().join("names.zip");
        zip_of(
            &z,
            &[("a.wcon", OK.as_bytes()), ("b\nc.wcon", OK.as_bytes())],
        );
        let e = read_path(&z).unwrap_err().to_string();
        assert!(
            e.contains("names.zip")
                && e.contains("control character")
                && e.contains("b\\nc.wcon")
                && !e.contains('\n'),
            "{e}"
        );
    }

    #[test]
    fn text_past_the_budget_is_refused_before_it_is_inflated_or_read() {
        let d = tempfile::tempdir().unwrap();
        // One entry of a megabyte of spaces: a few kB compressed.
        let mut big = OK.as_bytes().to_vec();
        big.extend(std::iter::repeat_n(b' ', 1 << 20));
        let bomb = d.path().join("bomb.zip");
        zip_of(&bomb, &[("a.wcon", &big)]);
        assert!(std::fs::metadata(&bomb).unwrap().len() < 100_000);
        let e = read_path_within(&bomb, 100_000).unwrap_err().to_string();
        assert!(
            e.contains("bomb.zip!a.wcon") && e.contains("expands to 1048") && !e.contains('\n'),
            "{e}"
        );
        assert!(read_path_within(&bomb, 2 << 20).is_ok());
        // The budget is over all chunks: two entries of 60 kB each within 100 kB refuse the
        // second.
        let mut half = OK.replace("\"data\"", "\"files\": {\"current\": \"a.wcon\", \"next\": [\"b.wcon\"], \"prev\": []}, \"data\"").into_bytes();
        half.extend(std::iter::repeat_n(b' ', 60_000));
        let mut second = OK.replace("\"t\": [0]", "\"t\": [1]").replace("\"data\"", "\"files\": {\"current\": \"b.wcon\", \"next\": [], \"prev\": [\"a.wcon\"]}, \"data\"").into_bytes();
        second.extend(std::iter::repeat_n(b' ', 60_000));
        let two = d.path().join("two.zip");
        zip_of(&two, &[("a.wcon", &half), ("b.wcon", &second)]);
        let e = read_path_within(&two, 100_000).unwrap_err().to_string();
        assert!(
            e.contains("two.zip!b.wcon") && e.contains("100000 bytes"),
            "{e}"
        );
        assert!(read_path_within(&two, 200_000).is_ok());
        // A plain file past the budget, a FIFO and a folder.
        let plain = d.path().join("big.wcon");
        std::fs::write(&plain, &big).unwrap();
        let e = read_path_within(&plain, 100_000).unwrap_err().to_string();
        assert!(e.contains("big.wcon") && e.contains("may take in"), "{e}");
        let e = read_path(d.path()).unwrap_err().to_string();
        assert!(e.contains("folder"), "{e}");
        #[cfg(unix)]
        {
            let fifo = d.path().join("f.wcon");
            if std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .is_ok_and(|s| s.success())
            {
                let e = read_path(&fifo).unwrap_err().to_string();
                assert!(e.contains("not a regular file"), "{e}");
                let z = d.path().join("f.zip");
                std::process::Command::new("mkfifo")
                    .arg(&z)
                    .status()
                    .unwrap();
                let e = read_path(&z).unwrap_err().to_string();
                assert!(e.contains("not a regular file"), "{e}");
            }
        }
    }
}

//! WCON (Worm tracker Commons Object Notation): the JSON format real worm trackers write.
//!
//! undulate writes one data record (`id` `"1"`) holding the whole run:
//!
//! ```json
//! {
//!   "units": {"t": "s", "x": "mm", "y": "mm"},
//!   "metadata": {"software": {"name": "undulate", "version": "...", "featureID": "@undulate", ...}, ...},
//!   "@undulate": {"model_source": "...", "model_fingerprint": "...", ...},
//!   "data": [{"id": "1", "t": [...], "x": [[49 values], ...], "y": [[...], ...], "head": "L", "ventral": "CCW"}]
//! }
//! ```
//!
//! Model time is mapped to seconds by a time scale (seconds per model time unit) and lengths to
//! millimetres by a length scale (millimetres per body length; default 1, so 1 body length =
//! 1 mm, the size of an adult *C. elegans*). `head: "L"` says the first point of each skeleton is
//! the head; `ventral: "CCW"` that the ventral side is counter-clockwise from it (a ventral
//! contraction turns the body counter-clockwise, see [`crate::posture`]).
//!
//! Two readers share one set of structural checks ([`read`]):
//!
//! * [`read_path`] / [`read_str`], **the WCON reader**: a file as the spec means it (units
//!   normalised to seconds and millimetres, origins applied, each worm's records merged in time
//!   order, chunks and zip archives, `null` kept as `None`), with a typed [`WconError`];
//! * [`Wcon::parse`], the document as written (file units, one entry per data record, `null` as
//!   NaN), which is what [`Wcon::to_json`] writes back.
//!
//! Both enforce the spec's rules that the JSON schema cannot state: if `t` is arrayed, `x` and
//! `y` are arrays with one entry per time, and the i-th entries of `x` and `y` have the same
//! length.

pub mod read;
pub mod units;

pub use read::{WconError, WconFile, Worm, read_path, read_str};

use crate::BodyError;
use crate::posture::Skeleton;
use serde_json::{Map, Value, json};

/// How model units map to WCON's physical units.
#[derive(Debug, Clone, PartialEq)]
pub struct WconScale {
    /// Seconds per model time unit.
    pub seconds_per_time_unit: f64,
    /// Millimetres per body length.
    pub mm_per_body_length: f64,
}

impl Default for WconScale {
    /// 1 time unit = 0.05 s (the paper's head period of 37.7 units becomes 1.9 s, a crawling
    /// worm's) and 1 body length = 1 mm.
    fn default() -> Self {
        WconScale {
            seconds_per_time_unit: 0.05,
            mm_per_body_length: 1.0,
        }
    }
}

/// Decimal places kept for coordinates in millimetres (1e-7 mm = 0.1 nm, far below any
/// tracker's resolution; keeps files small).
pub const COORDINATE_DECIMALS: i32 = 7;

/// One data record: one worm over a series of times.
#[derive(Debug, Clone, PartialEq)]
pub struct WconRecord {
    /// The worm's id (a string in the files undulate writes).
    pub id: String,
    /// Times, in the file's `t` unit.
    pub t: Vec<f64>,
    /// Per time, the x coordinates of the skeleton (missing values as NaN).
    pub x: Vec<Vec<f64>>,
    /// Per time, the y coordinates of the skeleton.
    pub y: Vec<Vec<f64>>,
    /// `head` ("L", "R", "?"), if given single-valued.
    pub head: Option<String>,
    /// `ventral` ("CW", "CCW", "?"), if given single-valued.
    pub ventral: Option<String>,
}

/// A WCON document.
#[derive(Debug, Clone, PartialEq)]
pub struct Wcon {
    /// `units`: quantity name to unit string.
    pub units: Map<String, Value>,
    /// `metadata`, as given.
    pub metadata: Option<Value>,
    /// Other top-level entries (custom `@...` blocks), as given.
    pub extra: Map<String, Value>,
    /// `data`, normalised to an array of records.
    pub data: Vec<WconRecord>,
}

fn round_to(x: f64, decimals: i32) -> f64 {
    let f = 10f64.powi(decimals);
    let r = (x * f).round() / f;
    if r == 0.0 { 0.0 } else { r } // no "-0.0" in files
}

impl Wcon {
    /// A WCON document of skeletons at model times `t` (same length as `skeletons`), scaled by
    /// `scale` from a body of length `body_length`. `metadata` and `custom` (the `@undulate`
    /// block) are added as given.
    pub fn from_skeletons(
        t: &[f64],
        skeletons: &[Skeleton],
        body_length: f64,
        scale: &WconScale,
        metadata: Value,
        custom: Value,
    ) -> Result<Wcon, BodyError> {
        if t.len() != skeletons.len() {
            return Err(BodyError::Shape(format!(
                "{} times for {} skeletons",
                t.len(),
                skeletons.len()
            )));
        }
        if t.is_empty() {
            return Err(BodyError::Shape("no frames to export".into()));
        }
        for (name, v) in [
            ("seconds per time unit", scale.seconds_per_time_unit),
            ("mm per body length", scale.mm_per_body_length),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(BodyError::Config {
                    key: "wcon scale",
                    value: v.to_string(),
                    reason: format!("{name} must be positive and finite"),
                });
            }
        }
        let k = scale.mm_per_body_length / body_length;
        let conv = |v: Vec<f64>| {
            v.into_iter()
                .map(|c| round_to(c * k, COORDINATE_DECIMALS))
                .collect::<Vec<f64>>()
        };
        let record = WconRecord {
            id: "1".into(),
            t: t.iter().map(|&x| x * scale.seconds_per_time_unit).collect(),
            x: skeletons.iter().map(|s| conv(s.x())).collect(),
            y: skeletons.iter().map(|s| conv(s.y())).collect(),
            head: Some("L".into()),
            ventral: Some("CCW".into()),
        };
        let mut units = Map::new();
        for (q, u) in [("t", "s"), ("x", "mm"), ("y", "mm")] {
            units.insert(q.into(), Value::String(u.into()));
        }
        let mut extra = Map::new();
        extra.insert("@undulate".into(), custom);
        Ok(Wcon {
            units,
            metadata: Some(metadata),
            extra,
            data: vec![record],
        })
    }

    /// The document as JSON.
    pub fn to_json(&self) -> Value {
        let mut top = Map::new();
        top.insert("units".into(), Value::Object(self.units.clone()));
        if let Some(m) = &self.metadata {
            top.insert("metadata".into(), m.clone());
        }
        for (k, v) in &self.extra {
            top.insert(k.clone(), v.clone());
        }
        let num = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        let data: Vec<Value> = self
            .data
            .iter()
            .map(|r| {
                let mut o = Map::new();
                o.insert("id".into(), Value::String(r.id.clone()));
                o.insert(
                    "t".into(),
                    Value::Array(r.t.iter().map(|&x| num(x)).collect()),
                );
                let nested = |a: &Vec<Vec<f64>>| {
                    Value::Array(
                        a.iter()
                            .map(|row| Value::Array(row.iter().map(|&x| num(x)).collect()))
                            .collect(),
                    )
                };
                o.insert("x".into(), nested(&r.x));
                o.insert("y".into(), nested(&r.y));
                if let Some(h) = &r.head {
                    o.insert("head".into(), Value::String(h.clone()));
                }
                if let Some(v) = &r.ventral {
                    o.insert("ventral".into(), Value::String(v.clone()));
                }
                Value::Object(o)
            })
            .collect();
        top.insert("data".into(), Value::Array(data));
        Value::Object(top)
    }

    /// The document as compact JSON text (one line; WCON files are large), with `units` first
    /// and `data` last, as in the spec's examples.
    pub fn to_json_string(&self) -> String {
        let Value::Object(mut top) = self.to_json() else {
            unreachable!("to_json builds an object")
        };
        let mut out = String::from("{");
        let mut first = true;
        let mut put = |out: &mut String, k: &str, v: &Value| {
            if !first {
                out.push(',');
            }
            first = false;
            out.push_str(&Value::String(k.to_string()).to_string());
            out.push(':');
            out.push_str(&v.to_string());
        };
        for k in ["units", "metadata"] {
            if let Some(v) = top.remove(k) {
                put(&mut out, k, &v);
            }
        }
        let data = top.remove("data");
        for (k, v) in &top {
            put(&mut out, k, v);
        }
        if let Some(v) = data {
            put(&mut out, "data", &v);
        }
        out.push('}');
        out
    }

    /// Reads a WCON document, checking the spec's structural rules. Errors name the record and
    /// field.
    pub fn parse(text: &str) -> Result<Wcon, BodyError> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| BodyError::Wcon(format!("not valid JSON: {e}")))?;
        Wcon::from_json(v)
    }

    /// Reads a WCON document from parsed JSON.
    pub fn from_json(v: Value) -> Result<Wcon, BodyError> {
        let bad = |m: String| BodyError::Wcon(m);
        let Value::Object(mut top) = v else {
            return Err(bad("the top level must be a JSON object".into()));
        };
        let units = match top.remove("units") {
            Some(Value::Object(u)) => u,
            Some(_) => return Err(bad("`units` must be an object".into())),
            None => return Err(bad("`units` is required".into())),
        };
        for (q, u) in &units {
            if !u.is_string() {
                return Err(bad(format!("units.{q} must be a string")));
            }
        }
        let data = match top.remove("data") {
            Some(Value::Array(a)) => a,
            Some(o @ Value::Object(_)) => vec![o],
            Some(_) => return Err(bad("`data` must be a record or an array of records".into())),
            None => return Err(bad("`data` is required".into())),
        };
        if !data.is_empty() {
            for q in ["t", "x", "y"] {
                if !units.contains_key(q) {
                    return Err(bad(format!("units.{q} is required when there is data")));
                }
            }
        }
        let metadata = top.remove("metadata");
        let records = data
            .into_iter()
            .enumerate()
            .map(|(i, r)| parse_record(i, r))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Wcon {
            units,
            metadata,
            extra: top,
            data: records,
        })
    }
}

/// A record as [`Wcon`] holds it: the reader's structural checks ([`read`]), missing values as
/// NaN, in the file's units.
fn parse_record(i: usize, r: Value) -> Result<WconRecord, BodyError> {
    let raw = read::raw_record(i, &r).map_err(|f| BodyError::Wcon(f.message))?;
    let nan = |v: Vec<Vec<Option<f64>>>| -> Vec<Vec<f64>> {
        v.into_iter()
            .map(|row| row.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
            .collect()
    };
    let single = |f: &str| r.get(f).and_then(|v| v.as_str()).map(str::to_string);
    Ok(WconRecord {
        head: single("head"),
        ventral: single("ventral"),
        id: raw.id,
        t: raw.t,
        x: nan(raw.x),
        y: nan(raw.y),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_exports_its_frames_with_provenance_and_refuses_bad_options() {
        let mut model = undulate_core::Model::paper();
        model.simulation.t_end = 100.0;
        model.simulation.samples = 1001;
        let run = crate::simulate(&model).unwrap();
        let p = undulate_core::output::Provenance::new(&model, "<test>", &[]);
        let opts = WconExport {
            frame_step: 2.0,
            from: Some(50.0),
            ..WconExport::default()
        };
        let doc = export_run(&model, &p, &run, &opts).unwrap();
        let rec = &doc.data[0];
        assert_eq!(rec.t.len(), 26);
        assert!((rec.t[0] - 2.5).abs() < 1e-12, "{}", rec.t[0]);
        assert_eq!(rec.x[0].len(), crate::posture::SKELETON_POINTS);
        let text = doc.to_json_string();
        assert!(text.contains("\"model_source\":\"<test>\""), "{text:.300}");
        let bad = WconExport {
            frame_step: 0.0,
            ..WconExport::default()
        };
        let e = export_run(&model, &p, &run, &bad).unwrap_err();
        assert_eq!(e.to_string(), "frame_step = 0: must be a positive number");
        let none = WconExport {
            from: Some(500.0),
            ..WconExport::default()
        };
        let e = export_run(&model, &p, &run, &none).unwrap_err();
        assert!(e.to_string().contains("no samples of the run"), "{e}");
    }

    #[test]
    fn reads_the_specs_examples() {
        let w = Wcon::parse(
            r#"{"units":{"t":"seconds","x":"mm","y":"mm"},"metadata":{"strain":"N2"},
            "data":[{"id":"1","t":0.0,"x":[17.2,17.3],"y":[2,2.8]},{"id":1,"t":0.3,"x":[16.4,16.9],"y":[1.8,2.4]}]}"#,
        )
        .unwrap();
        assert_eq!(w.data.len(), 2);
        assert_eq!(w.data[1].id, "1");
        assert_eq!(w.data[1].x, vec![vec![16.4, 16.9]]);
        let w = Wcon::parse(
            r#"{"units":{"t":"s","x":"mm","y":"mm"},"data":{"id":1,"t":[1.3,1.4],"x":[[12.15,13.01],[12.09,null]],"y":[[2.34,2.74],[2.37,2.76]]}}"#,
        )
        .unwrap();
        assert_eq!(w.data[0].t, vec![1.3, 1.4]);
        assert!(w.data[0].x[1][1].is_nan());
    }

    #[test]
    fn enforces_the_rules_the_schema_cannot() {
        let e = Wcon::parse(r#"{"units":{"t":"s","x":"mm","y":"mm"},"data":[{"id":"1","t":[1,2],"x":[[1,2],[3]],"y":[[1,2],[3,4]]}]}"#).unwrap_err();
        assert_eq!(
            e.to_string(),
            "WCON: data[0]: x[1] has 1 points but y[1] has 2"
        );
        let e = Wcon::parse(r#"{"units":{"t":"s","x":"mm","y":"mm"},"data":[{"id":"1","t":[1,2],"x":[[1,2]],"y":[[1,2]]}]}"#).unwrap_err();
        assert!(
            e.to_string()
                .contains("data[0].x has 1 entries for 2 times"),
            "{e}"
        );
        let e = Wcon::parse(r#"{"units":{"t":"s"},"data":[{"id":"1","t":1,"x":1,"y":1}]}"#)
            .unwrap_err();
        assert!(e.to_string().contains("units.x is required"), "{e}");
        let e = Wcon::parse(
            r#"{"units":{"t":"s","x":"mm","y":"mm"},"data":[{"id":["a"],"t":1,"x":1,"y":1}]}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("single-valued"), "{e}");
    }
}

/// What [`export_run`] takes of a run. `Default` gives `undulate export wcon`'s defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct WconExport {
    /// Time and length scales.
    pub scale: WconScale,
    /// Model time between exported frames.
    pub frame_step: f64,
    /// First exported time (model units; `None`: the run's start).
    pub from: Option<f64>,
    /// Last exported time (`None`: the run's end).
    pub to: Option<f64>,
    /// Write the moving worm: each skeleton placed in the lab by resistive force theory in the
    /// model's `[environment]` ([`crate::locomotion`], solved at every sample of the span, the
    /// pose at the first exported frame the identity). `false`: the head at the origin.
    pub track: bool,
}

impl Default for WconExport {
    fn default() -> Self {
        WconExport {
            scale: WconScale::default(),
            frame_step: 1.0,
            from: None,
            to: None,
            track: false,
        }
    }
}

/// The WCON document of a run of `model`: the 49-point skeletons every `frame_step` from `from`
/// to `to`, with undulate's `metadata` (software, protocol) and `@undulate` provenance (the model's
/// source, overrides, fingerprint and TOML, the scales). The document of `undulate export wcon`.
pub fn export_run(
    model: &undulate_core::Model,
    provenance: &undulate_core::output::Provenance,
    sim: &crate::Simulated,
    opts: &WconExport,
) -> Result<Wcon, BodyError> {
    let traj = &sim.run.trajectory;
    for (key, v) in [
        ("seconds_per_time_unit", opts.scale.seconds_per_time_unit),
        ("mm_per_body_length", opts.scale.mm_per_body_length),
        ("frame_step", opts.frame_step),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(BodyError::Config {
                key,
                value: v.to_string(),
                reason: "must be a positive number".into(),
            });
        }
    }
    let t = &traj.t;
    if t.is_empty() {
        return Err(BodyError::Shape("the run has no samples".into()));
    }
    let from = opts.from.unwrap_or(t[0]);
    let to = opts.to.unwrap_or(t[t.len() - 1]);
    let frames = crate::posture::frame_indices(t, from, to, opts.frame_step);
    if frames.is_empty() {
        return Err(BodyError::Shape(format!(
            "from {from} to {to}: no samples of the run (t = {} .. {}) in that span",
            t[0],
            t[t.len() - 1]
        )));
    }
    let times: Vec<f64> = frames.iter().map(|&i| t[i]).collect();
    // The elastic body's skeletons are always where it crawled: its position is part of its
    // state. The kinematic body's are placed by resistive force theory with `track`.
    let world = opts.track || sim.body.is_some();
    let sk = if world {
        // Every sample of the span, so the track resolves the posture's rate of change finely.
        let all: Vec<usize> = (frames[0]..=frames[frames.len() - 1]).collect();
        if all.len() < 2 {
            return Err(BodyError::Shape(
                "a moving worm needs at least 2 samples in the exported span".into(),
            ));
        }
        let (track, sk) = sim.motion(model, &all)?;
        frames
            .iter()
            .map(|&i| {
                let f = i - frames[0];
                crate::posture::Skeleton {
                    points: track.place(f, &sk[f].points),
                    length: sk[f].length,
                }
            })
            .collect()
    } else {
        sim.motion(model, &frames)?.1
    };
    let placement = match (sim.body.is_some(), world) {
        (true, _) => "the elastic body's own position and posture (closed loop in [environment])",
        (false, true) => {
            "moving by resistive force theory in [environment] (head at the origin at the first frame)"
        }
        (false, false) => "head fixed at the origin",
    };
    let scale = &opts.scale;
    let p = provenance;
    let metadata = json!({
        "software": {
            "name": "undulate",
            "version": p.version,
            "featureID": "@undulate",
            "settings": {"model_source": p.model_source, "overrides": p.overrides, "model_fingerprint": p.model_fingerprint},
        },
        "protocol": [
            format!("simulated by undulate {}: the minimal reaction-diffusion CPG model of C. elegans undulation (Singhvi, Hastings, Magnes, Zhang)", p.version),
            format!("model {} with overrides [{}]; {placement}; 49 skeleton points equally spaced in arc length, head first", p.model_source, p.overrides.join(" ")),
        ],
    });
    let custom = json!({
        "program": p.program,
        "version": p.version,
        "model_source": p.model_source,
        "overrides": p.overrides,
        "model_fingerprint": p.model_fingerprint,
        "model_toml": model.to_toml(),
        "seconds_per_time_unit": scale.seconds_per_time_unit,
        "mm_per_body_length": scale.mm_per_body_length,
        "frame_step_time_units": opts.frame_step,
        "skeleton_points": crate::posture::SKELETON_POINTS,
        "track": world,
        "body_mechanics": if sim.body.is_some() { "elastic" } else { "kinematic" },
    });
    Wcon::from_skeletons(&times, &sk, model.body.length, scale, metadata, custom)
}

//! `POST /api/sweep`: a one- or two-parameter grid over the request's model, run by the sweep
//! runner's row engine ([`undulate_sweep::runner::compute_rows`], the rows `undulate sweep`
//! writes) with progress as server-sent events, and drawn at the end as `undulate sweep plot`
//! draws it ([`undulate_sweep::plot::plot_bytes`]).
//!
//! The request is turned into a sweep spec (`set` = the request's overrides, `[parameters]` =
//! its axes) and parsed by [`undulate_sweep::spec::Spec::parse`], so axes are written and refused
//! exactly as in a spec file. The spec never has a `model` key: the model travels as text and no
//! file is read. Everything is checked before the stream starts (422): the spec, the size
//! against [`crate::Limits::max_sweep_runs`] by [`undulate_sweep::runner::check`] (the command
//! line's message), and every run's model against the limits.
//!
//! Events: `start` (the axes and the run count), `progress` (runs done and their cells), then
//! `done` (with the `sweep plot` heat map as a base64 PNG) or `error`. A newer sweep from the same
//! page, or the client going away (the event stream is dropped), raises the cancel flag, which
//! the row loop checks between chunks.

use crate::AppState;
use crate::error::ApiError;
use crate::pool::Ticket;
use crate::request::{parse_body, resolve};
use axum::body::Bytes;
use axum::extract::State;
use axum::extract::rejection::BytesRejection;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use base64::Engine as _;
use serde::Deserialize;
use serde_json::json;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use tokio_stream::StreamExt as _;
use undulate_core::model::SpecModel;
use undulate_sweep::spec::Spec;
use undulate_sweep::table::{Cell, Table};

/// Where a sweep request's spec comes from, in errors.
pub const SWEEP_ORIGIN: &str = "<sweep request>";

/// The body of `POST /api/sweep`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// Overrides of every run, as `--set`.
    #[serde(default)]
    pub set: serde_json::Map<String, serde_json::Value>,
    /// A whole model file instead of the server's start model.
    #[serde(default)]
    pub toml: Option<String>,
    /// The page's id: a newer sweep with the same one cancels this one.
    #[serde(default)]
    pub session: Option<String>,
    /// One or two axes, as `[parameters]` of a spec: `"KEY": [values]` or
    /// `"KEY": {"from": a, "to": b, "step": s}`; the first is x.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// The metric column to draw (default `all_locked`).
    #[serde(default)]
    pub metric: Option<String>,
}

/// Why a sweep request could not be written as a spec. `Display` is one line; as an answer it is
/// a 422.
#[derive(Debug, thiserror::Error)]
pub enum SweepRequestError {
    /// An axis whose values TOML cannot hold (a `null`, a mixed list).
    #[error("{}: parameters.{key:?}: {value}: {source}", SWEEP_ORIGIN)]
    Parameter {
        /// The swept key.
        key: String,
        /// Its values as sent.
        value: serde_json::Value,
        /// Why TOML cannot hold them.
        source: toml::ser::Error,
    },
    /// The spec could not be written as TOML.
    #[error(transparent)]
    Spec(toml::ser::Error),
}

impl From<SweepRequestError> for ApiError {
    fn from(e: SweepRequestError) -> ApiError {
        ApiError::unprocessable(e.to_string())
    }
}

/// The spec text of a request (no `model` key: the model is set from text afterwards).
pub fn spec_text(req: &SweepRequest, sets: &[String]) -> Result<String, SweepRequestError> {
    let mut root = toml::Table::new();
    root.insert(
        "set".into(),
        toml::Value::Array(sets.iter().cloned().map(toml::Value::String).collect()),
    );
    let mut params = toml::Table::new();
    for (k, v) in &req.parameters {
        let value = toml::Value::try_from(v).map_err(|source| SweepRequestError::Parameter {
            key: k.clone(),
            value: v.clone(),
            source,
        })?;
        params.insert(k.clone(), value);
    }
    root.insert("parameters".into(), toml::Value::Table(params));
    toml::to_string(&root).map_err(SweepRequestError::Spec)
}

/// A checked sweep, ready to run.
pub struct Prepared {
    /// The spec.
    pub spec: Spec,
    /// The swept keys (x, then y).
    pub keys: Vec<String>,
    /// The metric drawn.
    pub metric: String,
}

/// Builds and checks the sweep of a request, before any work; the error is one line.
pub fn prepare(state: &AppState, req: &SweepRequest) -> Result<Prepared, ApiError> {
    let model_req = crate::request::ModelRequest {
        set: req.set.clone(),
        toml: req.toml.clone(),
    };
    let base = resolve(state, &model_req)?;
    if req.parameters.is_empty() || req.parameters.len() > 2 {
        return Err(ApiError::unprocessable(format!(
            "{SWEEP_ORIGIN}: parameters: give one or two swept keys, not {}",
            req.parameters.len()
        )));
    }
    let text = spec_text(req, &base.sets)?;
    let mut spec = Spec::parse(&text, SWEEP_ORIGIN, None)
        .map_err(|e| ApiError::unprocessable(e.to_string()))?;
    spec.model = SpecModel {
        path: Some(PathBuf::from(&base.source)),
        text: match &req.toml {
            Some(t) => t.clone(),
            None => state.base.text.clone(),
        },
    };
    let opts = undulate_sweep::runner::Options {
        out: PathBuf::from("undulate-serve-sweep.parquet"),
        format: undulate_sweep::runner::Format::Parquet,
        shard: undulate_sweep::runner::Shard::default(),
        provenance: serde_json::Value::Null,
        max_batches: None,
        cancel: None,
        force: false,
        max_runs: state.limits.max_sweep_runs,
    };
    undulate_sweep::runner::check(&spec, &opts)
        .map_err(|e| ApiError::unprocessable(e.to_string()))?;
    for i in 0..spec.total_runs() {
        let point = spec.run(i);
        let model = spec
            .run_model(&point)
            .map_err(|e| ApiError::unprocessable(format!("{SWEEP_ORIGIN}: run {i}: {e}")))?;
        let sets: Vec<String> = spec
            .fixed
            .iter()
            .cloned()
            .chain(point.sets(&spec))
            .collect();
        state
            .limits
            .check_model(&model, &base.source, &sets)
            .map_err(|e| ApiError::unprocessable(format!("{SWEEP_ORIGIN}: run {i}: {e}")))?;
    }
    Ok(Prepared {
        keys: spec.parameter_keys(),
        metric: req.metric.clone().unwrap_or_else(|| "all_locked".into()),
        spec,
    })
}

/// A table cell as JSON (non-finite floats as null).
fn cell_json(c: &Cell) -> serde_json::Value {
    match c {
        Cell::Null => serde_json::Value::Null,
        Cell::F64(x) if x.is_finite() => json!(x),
        Cell::F64(_) => serde_json::Value::Null,
        Cell::I64(i) => json!(i),
        Cell::U64(u) => json!(u),
        Cell::Bool(b) => json!(b),
        Cell::Str(s) => json!(s),
    }
}

/// The page's cell of one run: its swept values, the metric, its `--set` overrides and its
/// error, if it failed.
fn run_cell(p: &Prepared, index: u64, row: &[(String, Cell)]) -> serde_json::Value {
    let get = |name: &str| row.iter().find(|(k, _)| k == name).map(|(_, c)| c);
    let point = p.spec.run(index);
    let coords: Vec<serde_json::Value> = p
        .keys
        .iter()
        .map(|k| get(k).map_or(serde_json::Value::Null, cell_json))
        .collect();
    json!({
        "run": index,
        "x": coords.first(),
        "y": coords.get(1),
        "value": get(&p.metric).map_or(serde_json::Value::Null, cell_json),
        "sets": point.sets(&p.spec),
        "error": get("error").map(cell_json),
    })
}

fn axis_values(spec: &Spec, i: usize) -> Vec<serde_json::Value> {
    spec.axes.get(i).map_or_else(Vec::new, |a| {
        a.values
            .iter()
            .map(|v| v.as_f64().map_or(serde_json::Value::Null, |x| json!(x)))
            .collect()
    })
}

/// The `sweep plot` figure of the rows as PNG bytes (drawn in memory by undulate-render).
fn plot_png(p: &Prepared, table: &Table) -> Result<Vec<u8>, undulate_sweep::plot::PlotError> {
    let spec = undulate_sweep::plot::PlotSpec {
        metric: p.metric.clone(),
        x: p.keys[0].clone(),
        y: p.keys.get(1).cloned(),
        by: None,
        size: (720, 540),
    };
    undulate_sweep::plot::plot_bytes(table, &spec, undulate_render::chart::Format::Png)
}

/// Runs a prepared sweep, sending events through `send` (which answers false once the client
/// is gone); stops between chunks when the ticket is cancelled.
fn run_sweep(p: &Prepared, ticket: &Ticket, send: &dyn Fn(&str, serde_json::Value) -> bool) {
    let start = Instant::now();
    let total = p.spec.total_runs();
    let go = send(
        "start",
        json!({
            "runs": total,
            "keys": p.keys,
            "metric": p.metric,
            "x_values": axis_values(&p.spec, 0),
            "y_values": axis_values(&p.spec, 1),
        }),
    );
    if !go {
        ticket.cancel();
        return;
    }
    let chunk = (total / 20).clamp(8, 64);
    let mut table = Table::default();
    let mut done = 0u64;
    while done < total {
        if ticket.cancelled() {
            send("error", json!({ "error": crate::error::SUPERSEDED }));
            return;
        }
        let indices: Vec<u64> = (done..(done + chunk).min(total)).collect();
        let rows = undulate_sweep::runner::compute_rows(&p.spec, &indices);
        let cells: Vec<serde_json::Value> = indices
            .iter()
            .zip(&rows)
            .map(|(&i, row)| run_cell(p, i, row))
            .collect();
        if done == 0 && !rows.iter().any(|r| r.iter().any(|(k, _)| *k == p.metric)) {
            let mut t = Table::default();
            for r in &rows {
                t.push_row(r.clone());
            }
            let why = plot_png(p, &t)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            send(
                "error",
                json!({ "error": format!("{SWEEP_ORIGIN}: metric {:?}: {why}", p.metric) }),
            );
            return;
        }
        for r in rows {
            table.push_row(r);
        }
        done += indices.len() as u64;
        if !send(
            "progress",
            json!({ "done": done, "total": total, "cells": cells }),
        ) {
            ticket.cancel();
            return;
        }
    }
    let png = plot_png(p, &table)
        .map(|b| base64::engine::general_purpose::STANDARD.encode(b))
        .ok();
    send(
        "done",
        json!({
            "done": done,
            "total": total,
            "wall_s": start.elapsed().as_secs_f64(),
            "png_base64": png,
        }),
    );
}

/// `POST /api/sweep`.
pub async fn sweep_route(
    State(state): State<Arc<AppState>>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let req: SweepRequest = parse_body(&state, body)?;
    let st = state.clone();
    let prepared = tokio::task::spawn_blocking(move || prepare(&st, &req).map(|p| (p, req)))
        .await
        .map_err(|e| ApiError::internal(&e.to_string()))??;
    let (prepared, req) = prepared;
    let ticket = state.pool.ticket(
        req.session
            .as_deref()
            .map(|s| format!("sweep:{s}"))
            .as_deref(),
    );
    let (tx, rx) = tokio::sync::mpsc::channel::<Event>(64);
    let sweeps = state.sweeps.clone();
    let t = ticket.clone();
    let st = state.clone();
    tokio::spawn(async move {
        let Ok(permit) = sweeps.acquire_owned().await else {
            return;
        };
        if t.cancelled() {
            st.pool.release(&t);
            return;
        }
        let t2 = t.clone();
        let _ = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let send = |name: &str, data: serde_json::Value| {
                tx.blocking_send(Event::default().event(name).data(data.to_string()))
                    .is_ok()
            };
            run_sweep(&prepared, &t2, &send);
        })
        .await;
        st.pool.release(&t);
    });
    // The guard lives in the stream: when the client goes away the stream is dropped, and the
    // flag stops the row loop.
    let guard = ticket.cancel_on_drop();
    let stream = tokio_stream::wrappers::ReceiverStream::new(rx).map(move |e| {
        let _ = &guard;
        Ok::<_, std::convert::Infallible>(e)
    });
    Ok(Sse::new(stream)
        .keep_alive(KeepAlive::default())
        .into_response())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(json: &str) -> SweepRequest {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn an_axis_toml_cannot_hold_is_a_422_naming_the_key() {
        let req = request(r#"{"parameters": {"coupling.gap": [0.1, null]}}"#);
        let e = spec_text(&req, &[]).unwrap_err();
        let SweepRequestError::Parameter { key, value, source } = &e else {
            panic!("{e:?}")
        };
        assert_eq!(key, "coupling.gap");
        assert_eq!(value, &json!([0.1, null]));
        assert_eq!(
            e.to_string(),
            format!("<sweep request>: parameters.\"coupling.gap\": [0.1,null]: {source}")
        );
        let answer = ApiError::from(e);
        assert_eq!(answer.status, axum::http::StatusCode::UNPROCESSABLE_ENTITY);

        let ok = request(r#"{"parameters": {"coupling.gap": [0.1, 0.2]}}"#);
        let text = spec_text(&ok, &["network.pairs=6".into()]).unwrap();
        let spec = Spec::parse(&text, SWEEP_ORIGIN, None).unwrap();
        assert_eq!(spec.total_runs(), 2);
        assert_eq!(spec.fixed, ["network.pairs=6"]);
    }
}

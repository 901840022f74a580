//! The JSON API: `GET /api/model`, `POST /api/simulate`, `POST /api/export/{kind}` and
//! `POST /api/sweep` (in [`crate::sweep`]). Every error answers `{"error": "<one line>"}`.

use crate::AppState;
use crate::draw::{self, View};
use crate::error::ApiError;
use crate::pool::Ticket;
use crate::request::{ModelRequest, Resolved, parse_body, resolve};
use axum::Router;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use serde_json::json;
use std::sync::Arc;
use std::time::Instant;
use tokio_stream::StreamExt as _;
use undulate_core::progress::{Phase, Progress};

/// The body of `simulate` and `export`: the model (see [`ModelRequest`]), the page's session and
/// what to draw ([`View`]; each field optional).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Overrides, as `--set`.
    #[serde(default)]
    pub set: serde_json::Map<String, serde_json::Value>,
    /// A whole model file instead of the server's start model.
    #[serde(default)]
    pub toml: Option<String>,
    /// The page's id: a newer request with the same one cancels this one.
    #[serde(default)]
    pub session: Option<String>,
    /// See [`View::frame_step`].
    #[serde(default)]
    pub frame_step: Option<f64>,
    /// See [`View::window`].
    #[serde(default)]
    pub window: Option<f64>,
    /// See [`View::lyapunov_time`].
    #[serde(default)]
    pub lyapunov_time: Option<f64>,
    /// Answer in two parts as they are ready (newline-delimited JSON): the drawing right after
    /// the solve, then the metrics (the page draws the worm without waiting for the analysis).
    #[serde(default)]
    pub stream: bool,
}

impl SimulateRequest {
    /// The model part.
    pub fn model(&self) -> ModelRequest {
        ModelRequest {
            set: self.set.clone(),
            toml: self.toml.clone(),
        }
    }

    /// The view, defaults filled in.
    pub fn view(&self) -> View {
        let d = View::default();
        View {
            frame_step: self.frame_step.unwrap_or(d.frame_step),
            window: self.window.unwrap_or(d.window),
            lyapunov_time: self.lyapunov_time.unwrap_or(d.lyapunov_time),
        }
    }
}

/// Watches a job's solve ([`Progress`]): stops it once its ticket is cancelled (a newer request
/// of the page, a client gone) or past the server's time budget
/// ([`crate::limits::Limits::max_solve_seconds`]), and hands the progress to `report` (the
/// streamed answer's progress lines).
pub struct Watch<'a> {
    ticket: &'a Ticket,
    deadline: Instant,
    budget: f64,
    report: Option<&'a (dyn Fn(Phase, f64, f64) + Sync)>,
}

impl<'a> Watch<'a> {
    /// A watch of `ticket` with `state`'s time budget from now.
    pub fn new(state: &AppState, ticket: &'a Ticket) -> Self {
        let budget = state.limits.max_solve_seconds;
        Watch {
            ticket,
            deadline: Instant::now() + std::time::Duration::from_secs_f64(budget),
            budget,
            report: None,
        }
    }

    /// Also reports the progress to `report`.
    pub fn reporting(mut self, report: &'a (dyn Fn(Phase, f64, f64) + Sync)) -> Self {
        self.report = Some(report);
        self
    }

    fn past_budget(&self) -> bool {
        Instant::now() >= self.deadline
    }
}

impl Progress for Watch<'_> {
    fn update(&self, phase: Phase, done: f64, total: f64) -> std::ops::ControlFlow<()> {
        if self.ticket.cancelled() || self.past_budget() {
            return std::ops::ControlFlow::Break(());
        }
        if let Some(report) = self.report {
            report(phase, done, total);
        }
        std::ops::ControlFlow::Continue(())
    }
}

/// Solves a resolved model, whatever its body ([`undulate_body::simulate()`]); the errors as
/// `PyModel._simulate` and the command line word them. A solve stopped by `watch` is 409
/// cancelled when its ticket was, else 422 naming the time budget it passed.
pub fn simulate(r: &Resolved, watch: &Watch) -> Result<undulate_body::Simulated, ApiError> {
    use undulate_core::SimulateError;
    use undulate_core::solver::SolveError;
    undulate_body::simulate_observed(&r.model, watch).map_err(|e| match e {
        undulate_body::BodyError::Simulate(SimulateError::Model(v)) => {
            ApiError::unprocessable(format!("simulating {}: {v}", r.source))
        }
        undulate_body::BodyError::Simulate(SimulateError::Solve(SolveError::Stopped { t })) => {
            if watch.ticket.cancelled() {
                ApiError::cancelled()
            } else {
                ApiError::unprocessable(format!(
                    "simulating {}: stopped at t = {t}: past this server's time budget of {} s \
                     for one solve (see docs/serve.md)",
                    r.source, watch.budget
                ))
            }
        }
        e => ApiError::unprocessable(format!("simulating {}: {e}", r.source)),
    })
}

fn json_response(text: String) -> Response {
    let mut r = (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        )],
        text,
    )
        .into_response();
    r.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

/// The twelve keys the page has controls for (docs/serve.md): a choice for `body.mechanics`,
/// sliders for the others.
pub const CONTROLS: [&str; 12] = [
    "coupling.gap",
    "coupling.head_inhibition",
    "coupling.body_inhibition",
    "coupling.drive",
    "neurons.head.alpha",
    "neurons.body.alpha",
    "network.pairs",
    "body.kappa",
    "muscles.sigma",
    "simulation.t_end",
    "body.mechanics",
    "environment.medium",
];

async fn model(State(state): State<Arc<AppState>>) -> Result<Response, ApiError> {
    let r = resolve(&state, &ModelRequest::default())?;
    let keys: Vec<serde_json::Value> = undulate_core::model::all_docs()
        .into_iter()
        .map(|(k, d)| json!({ "key": k, "doc": d }))
        .collect();
    let body = json!({
        "program": "undulate",
        "version": undulate_core::VERSION,
        "source": r.source,
        "fingerprint": r.model.fingerprint(),
        "toml": r.model.to_toml(),
        "model": r.model,
        "keys": keys,
        "controls": CONTROLS,
        "view": View::default(),
        "limits": state.limits,
        "workers": state.pool.workers(),
    });
    Ok(json_response(body.to_string()))
}

/// The connection of a request, when it came through [`crate::serve`].
pub fn peer_of(ext: &axum::http::Extensions) -> Option<crate::peer::Peer> {
    ext.get::<axum::extract::ConnectInfo<crate::peer::Peer>>()
        .map(|c| c.0)
}

/// The drawing part of a simulate answer: everything but the metrics, serialised straight to
/// text (the frames are tens of thousands of numbers: no intermediate JSON tree).
#[derive(serde::Serialize)]
struct DrawingPart<'a> {
    source: &'a str,
    overrides: &'a [String],
    fingerprint: String,
    model_toml: String,
    model: &'a undulate_core::Model,
    solver: undulate_core::solver::SolveStats,
    view: &'a View,
    drawing: draw::Drawing,
}

fn drawing_part<'a>(
    r: &'a Resolved,
    sim: &undulate_body::Simulated,
    view: &'a View,
) -> Result<DrawingPart<'a>, ApiError> {
    let run = &sim.run;
    Ok(DrawingPart {
        source: &r.source,
        overrides: &r.sets,
        fingerprint: r.model.fingerprint(),
        model_toml: r.model.to_toml(),
        model: &r.model,
        solver: run.trajectory.stats,
        view,
        drawing: draw::drawing(&r.model, sim, view)
            .map_err(|e| ApiError::unprocessable(e.to_string()))?,
    })
}

/// `{"a": 1}` and `{"b": 2}` as `{"a": 1, "b": 2}` (two JSON objects' texts joined).
fn join_objects(a: String, b: &str) -> String {
    let mut s = a;
    s.truncate(s.trim_end().len() - 1); // the closing brace
    s.push(',');
    s.push_str(&b.trim_start()[1..]);
    s
}

fn to_text(v: &impl serde::Serialize) -> Result<String, ApiError> {
    serde_json::to_string(v).map_err(|e| ApiError::internal(&e.to_string()))
}

/// The metrics part: `analyze` of the run, as `analyze --json` with the view's Lyapunov time.
fn metrics_part(
    r: &Resolved,
    run: &undulate_body::Simulated,
    view: &View,
) -> Result<serde_json::Map<String, serde_json::Value>, ApiError> {
    let opts = undulate_analysis::report::ReportOptions {
        lyapunov_time: view.lyapunov_time,
        ..Default::default()
    };
    let report = undulate_analysis::report::analyze(&r.model, r.provenance(), run, &opts)
        .map_err(|e| ApiError::unprocessable(e.to_string()))?;
    let mut m = serde_json::Map::new();
    m.insert("metrics".into(), json!(report));
    m.insert("notes".into(), json!(report.notes));
    Ok(m)
}

fn ms(a: Instant, b: Instant) -> f64 {
    (b - a).as_secs_f64() * 1e3
}

async fn simulate_route(
    State(state): State<Arc<AppState>>,
    ext: axum::http::Extensions,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let received = Instant::now();
    let req: SimulateRequest = parse_body(&state, body)?;
    let r = resolve(&state, &req.model())?;
    let view = req.view();
    state.limits.check_view(&r.model, &view)?;
    let ticket = state.pool.ticket(req.session.as_deref());
    if req.stream {
        return Ok(simulate_streamed(state.clone(), r, view, ticket, received));
    }
    let _guard = ticket.cancel_on_drop();
    let st = state.clone();
    let job = state.pool.run(&ticket, move |t: &Ticket| {
        let started = Instant::now();
        let run = simulate(&r, &Watch::new(&st, t))?;
        let solved = Instant::now();
        t.check()?;
        let first = to_text(&drawing_part(&r, &run, &view)?)?;
        let drawn = Instant::now();
        t.check()?;
        let mut second = metrics_part(&r, &run, &view)?;
        let analysed = Instant::now();
        // A page that changed during the analysis wants the newer answer, not this one.
        t.check()?;
        second.insert(
            "timing_ms".into(),
            json!({
                "queued": ms(received, started),
                "solve": ms(started, solved),
                "draw": ms(solved, drawn),
                "analyze": ms(drawn, analysed),
            }),
        );
        Ok(join_objects(first, &to_text(&second)?))
    });
    let text = crate::peer::unless_gone(job, peer_of(&ext), &ticket).await?;
    Ok(json_response(text))
}

/// `simulate` with `"stream": true`: newline-delimited JSON, the drawing part (`"part":
/// "drawing"`) as soon as the solve is drawn, then the metrics part (`"part": "metrics"`), or a
/// line `{"error", "status"}` where a plain answer would have had that status. The client closing
/// the stream cancels the job.
fn simulate_streamed(
    state: Arc<AppState>,
    r: Resolved,
    view: View,
    ticket: Ticket,
    received: Instant,
) -> Response {
    let (tx, rx) = tokio::sync::mpsc::channel::<String>(4);
    let t = ticket.clone();
    let tx_err = tx.clone();
    let st = state.clone();
    tokio::spawn(async move {
        let result = state
            .pool
            .run(&t, move |t: &Ticket| {
                let send = |text: String, name: &str| {
                    let mut line = join_objects(text, &json!({ "part": name }).to_string());
                    line.push('\n');
                    if tx.blocking_send(line).is_err() {
                        t.cancel();
                        return Err(ApiError::cancelled());
                    }
                    Ok(())
                };
                let started = Instant::now();
                // Progress lines at most every 100 ms, dropped while the client is behind, and
                // after the solve one at its end (however short the solve was), so that a
                // client's bar always fills.
                let progress_line = |phase: Phase, done: f64, total: f64| {
                    json!({
                        "part": "progress", "phase": phase.name(), "done": done, "total": total,
                    })
                    .to_string()
                        + "\n"
                };
                let last = std::sync::Mutex::new((Instant::now(), None));
                let progress = |phase: Phase, done: f64, total: f64| {
                    let Ok(mut last) = last.lock() else { return };
                    last.1 = Some((phase, total));
                    if last.0.elapsed().as_millis() < 100 {
                        return;
                    }
                    last.0 = Instant::now();
                    let _ = tx.try_send(progress_line(phase, done, total));
                };
                let watch = Watch::new(&st, t).reporting(&progress);
                let run = simulate(&r, &watch)?;
                let end = last.lock().ok().and_then(|l| l.1);
                if let Some((phase, total)) = end
                    && tx
                        .blocking_send(progress_line(phase, total, total))
                        .is_err()
                {
                    t.cancel();
                    return Err(ApiError::cancelled());
                }
                let solved = Instant::now();
                t.check()?;
                let first = to_text(&drawing_part(&r, &run, &view)?)?;
                let drawn = Instant::now();
                let timing = json!({ "timing_ms": {
                    "queued": ms(received, started),
                    "solve": ms(started, solved),
                    "draw": ms(solved, drawn),
                }});
                send(join_objects(first, &timing.to_string()), "drawing")?;
                t.check()?;
                let mut second = metrics_part(&r, &run, &view)?;
                second.insert(
                    "timing_ms".into(),
                    json!({ "analyze": ms(drawn, Instant::now()) }),
                );
                t.check()?;
                send(to_text(&second)?, "metrics")
            })
            .await;
        if let Err(e) = result {
            let line = json!({ "error": e.message, "status": e.status.as_u16() }).to_string();
            let _ = tx_err.send(line + "\n").await;
        }
    });
    let guard = ticket.cancel_on_drop();
    let stream = tokio_stream::wrappers::ReceiverStream::new(rx).map(move |line| {
        let _ = &guard;
        Ok::<_, std::convert::Infallible>(line)
    });
    let mut resp = axum::body::Body::from_stream(stream).into_response();
    let h = resp.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/x-ndjson"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    resp
}

/// A file the library writes (a path), read back from a private temporary folder.
fn via_file<E: std::fmt::Display>(
    name: &str,
    write: impl FnOnce(&std::path::Path) -> Result<(), E>,
) -> Result<Vec<u8>, ApiError> {
    let dir = tempfile::tempdir()
        .map_err(|e| ApiError::internal(&format!("cannot make a temporary folder: {e}")))?;
    let path = dir.path().join(name);
    write(&path).map_err(|e| ApiError::unprocessable(e.to_string()))?;
    std::fs::read(&path).map_err(|e| ApiError::internal(&format!("reading back {name}: {e}")))
}

/// Width and height of the GIF, as `undulate render --size` defaults to.
pub const GIF_SIZE: (u32, u32) = (640, 400);
/// Frames per second of the GIF, as `undulate render --fps` defaults to.
pub const GIF_FPS: u32 = 25;

/// The bytes of an export: the model (`toml`), the trajectory (`csv`), WCON (`wcon`) or the
/// moving worm over the view's frames (`gif`).
fn export_bytes(
    state: &AppState,
    kind: &str,
    r: &Resolved,
    view: &View,
    t: &Ticket,
) -> Result<Vec<u8>, ApiError> {
    if kind == "toml" {
        return Ok(r.model.to_toml().into_bytes());
    }
    let sim = simulate(r, &Watch::new(state, t))?;
    let run = &sim.run;
    t.check()?;
    match kind {
        "csv" => via_file("trajectory.csv", |p| {
            undulate_core::output::write_csv(p, &run.trajectory)
        }),
        "wcon" => {
            let doc = undulate_body::wcon::export_run(
                &r.model,
                &r.provenance(),
                &sim,
                &undulate_body::wcon::WconExport::default(),
            )
            .map_err(|e| ApiError::unprocessable(e.to_string()))?;
            let mut text = doc.to_json_string();
            text.push('\n');
            Ok(text.into_bytes())
        }
        "gif" => {
            use undulate_render::video::{WormView, draw_worm_frame, write_video};
            let traj = &run.trajectory;
            let frames = draw::frames_of(&traj.t, view);
            let (sk, _) = draw::skeletons_as_drawn(&r.model, &sim, &frames)
                .map_err(|e| ApiError::unprocessable(e.to_string()))?;
            let width = draw::body_width(&r.model);
            let (w, h) = GIF_SIZE;
            let wv = WormView::fit(&sk, width, w, h);
            via_file("worm.gif", |p| {
                write_video(
                    p,
                    w,
                    h,
                    GIF_FPS,
                    sk.len(),
                    None,
                    &Watch::new(state, t),
                    |i| {
                        if t.cancelled() {
                            return Err(undulate_render::RenderError::Input("cancelled".into()));
                        }
                        draw_worm_frame(
                            &wv,
                            &sk[i],
                            width,
                            &format!("t = {:.0}", traj.t[frames[i]]),
                        )
                    },
                )
                .map(|_| ())
            })
        }
        _ => unreachable!("checked by the route"),
    }
}

async fn export_route(
    State(state): State<Arc<AppState>>,
    Path(kind): Path<String>,
    ext: axum::http::Extensions,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let (file, mime) = match kind.as_str() {
        "toml" => ("model.toml", "application/toml"),
        "csv" => ("trajectory.csv", "text/csv"),
        "wcon" => ("worm.wcon", "application/json"),
        "gif" => ("worm.gif", "image/gif"),
        other => {
            return Err(ApiError::not_found(&format!(
                "/api/export/{} (use toml, csv, wcon or gif)",
                undulate_core::model::clip(other)
            )));
        }
    };
    let req: SimulateRequest = parse_body(&state, body)?;
    let r = resolve(&state, &req.model())?;
    let view = req.view();
    if kind == "gif" {
        state.limits.check_view(&r.model, &view)?;
    }
    let ticket = state.pool.ticket(None);
    let _guard = ticket.cancel_on_drop();
    let kind2 = kind.clone();
    let st = state.clone();
    let job = state.pool.run(&ticket, move |t: &Ticket| {
        export_bytes(&st, &kind2, &r, &view, t)
    });
    let bytes = crate::peer::unless_gone(job, peer_of(&ext), &ticket).await?;
    Ok((
        [
            (header::CONTENT_TYPE, mime.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{file}\""),
            ),
            (header::CACHE_CONTROL, "no-store".to_string()),
        ],
        bytes,
    )
        .into_response())
}

async fn api_fallback(uri: axum::http::Uri) -> ApiError {
    ApiError::not_found(&undulate_core::model::clip(uri.path()))
}

/// Refuses a request whose declared length is over the limit before reading any of it (413);
/// one without a length is cut at the limit as it is read ([`parse_body`]).
async fn refuse_declared_too_large(
    State(limit): State<usize>,
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if declared.is_some_and(|n| n > limit as u64) {
        return ApiError::too_large(limit).into_response();
    }
    next.run(req).await
}

/// The API routes, with the body limit.
pub fn routes(state: Arc<AppState>) -> Router {
    let limit = state.limits.max_body_bytes;
    Router::new()
        .route("/api/model", get(model))
        .route("/api/simulate", post(simulate_route))
        .route("/api/export/{kind}", post(export_route))
        .route("/api/sweep", post(crate::sweep::sweep_route))
        .route("/api/{*rest}", get(api_fallback).post(api_fallback))
        .layer(DefaultBodyLimit::max(limit))
        .layer(axum::middleware::from_fn_with_state(
            limit,
            refuse_declared_too_large,
        ))
        .with_state(state)
}

//! `undulate serve`: the model live in the browser. Starts the HTTP server of `undulate-serve`
//! (the page and its JSON API; docs/serve.md) on `--host:--port` and prints
//! `serving http://HOST:PORT/` as the first line of standard output (the port the system gave
//! for `--port 0`; with `?token=...` when requests need the token: beyond loopback, or with
//! `--token`).

use anyhow::{Context, Result};
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `serve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (TOML) the page starts from. Without it, the embedded default: the paper's
    /// 12-pair network.
    #[arg(value_name = "MODEL.toml")]
    pub model: Option<PathBuf>,
    /// Address to listen on (127.0.0.1: this machine only; 0.0.0.0 for every interface).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Port to listen on (0: any free port; the line printed says which).
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
    /// Solves at a time (0: one per core).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub workers: usize,
    /// A token every request must carry (`?token=` in the URL printed, which sets a cookie for
    /// the page, or `Authorization: token ...`). Beyond loopback one is required, and drawn at
    /// random when not given.
    #[arg(long, value_name = "TOKEN")]
    pub token: Option<String>,
}

/// Runs `serve` until the process is stopped.
pub fn run(args: Args) -> Result<()> {
    let base = match &args.model {
        Some(p) => undulate_serve::BaseModel::load(p)?,
        None => undulate_serve::BaseModel::default_model(),
    };
    let state =
        undulate_serve::AppState::new(base, undulate_serve::Limits::default(), args.workers);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the server's runtime")?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind((args.host.as_str(), args.port))
            .await
            .with_context(|| format!("cannot listen on {}:{}", args.host, args.port))?;
        let addr = listener
            .local_addr()
            .context("cannot read the address listened on")?;
        let guard = undulate_serve::guard::Guard::new(addr, args.token)?;
        if guard.beyond_loopback() {
            eprintln!(
                "warning: serving {} beyond this machine: the server has no authentication but \
                 its token, over plain HTTP, so anyone who can read the URL or the traffic can \
                 run models here (--host 127.0.0.1 serves this machine only)",
                addr.ip()
            );
        }
        {
            let mut out = std::io::stdout().lock();
            writeln!(out, "serving {}", guard.url())?;
            out.flush()?;
        }
        undulate_serve::serve_guarded(listener, state, guard)
            .await
            .context("the server stopped")
    })
}

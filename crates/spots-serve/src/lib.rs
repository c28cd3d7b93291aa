//! # spots-serve
//!
//! The operator station of semi-autonomous teleoperation (docs/serve.md): a robot's client
//! proposes a scene, SPOTS simulates its candidates on a bounded pool of workers, an
//! operator picks one of the returned poses on the web page (or nudges one, which is
//! simulated before it is accepted), and the robot's client receives the choice.
//!
//! `spots-cli serve` runs it; embedders call [`Config::check`], then [`serve`] with a bound
//! listener. Everything the server holds lives in its [`AppState`]: no global state.
//!
//! ```no_run
//! # async fn demo() -> Result<(), Box<dyn std::error::Error>> {
//! let config = spots_serve::Config::default();
//! config.check()?;
//! let listener = tokio::net::TcpListener::bind(config.addr).await?;
//! spots_serve::serve(config, listener, std::future::pending()).await?;
//! # Ok(()) }
//! ```

mod api;
mod auth;
mod conn;
mod error;
mod geometry;
mod guard;
pub mod live;
pub mod openapi;
mod store;
mod web;
mod worker;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

pub use error::{ApiError, ConfigError};
pub use store::AppState;
pub use web::{NOTICE, page_built};

/// Bounds of the server's limits (docs/serve.md, "Limits").
pub mod limits {
    /// Smallest `--max-body`, bytes.
    pub const MIN_BODY: usize = 1024;
    /// Largest `--max-body`, bytes (the scene format's own file limit).
    pub const MAX_BODY: usize = 64 * 1024 * 1024;
    /// Largest `--workers`.
    pub const MAX_WORKERS: usize = 16;
    /// Largest `--queue`.
    pub const MAX_QUEUE: usize = 1024;
    /// Largest `--keep`.
    pub const MAX_KEEP: usize = 10_000;
    /// Longest `GET /choice?wait=S`, seconds.
    pub const MAX_WAIT_S: u64 = 300;
    /// Most poses a proposal may return (`options.samples`).
    pub const MAX_SAMPLES: usize = 64;
    /// Longest instruction, characters.
    pub const MAX_INSTRUCTION: usize = spots_core::limits::MAX_INSTRUCTION_CHARS;
    /// Most event streams and long polls open at once; more get 429.
    pub const MAX_WATCHERS: usize = 256;
    /// Most tested candidates one `GET /tested` page holds.
    pub const MAX_TESTED_PAGE: usize = 5000;
    /// Longest `Config::header_timeout` and `Config::body_timeout`, seconds.
    pub const MAX_TIMEOUT_S: u64 = 600;
    /// Most connections open at once; more are closed as they are accepted.
    pub const MAX_CONNECTIONS: usize = 512;
    /// Most connections one peer address holds at once.
    pub const MAX_CONNECTIONS_PER_PEER: usize = 128;
    /// Most `--allowed-host` names.
    pub const MAX_ALLOWED_HOSTS: usize = 64;
}

/// How the server runs.
#[derive(Clone, Debug)]
pub struct Config {
    /// Where it listens (default `127.0.0.1:8088`).
    pub addr: SocketAddr,
    /// The bearer token every `/v1` request must carry; required off loopback.
    pub token: Option<String>,
    /// Host names the server answers besides its bound address and `localhost`
    /// (`--allowed-host`, for a reverse proxy or a DNS name); any other `Host` gets 421.
    pub allowed_hosts: Vec<String>,
    /// The only directory whose files submitted scenes may name; `None`: no files at all.
    pub assets: Option<PathBuf>,
    /// Largest request body, bytes.
    pub max_body: usize,
    /// Proposals simulated at once.
    pub workers: usize,
    /// Proposals that may wait for a worker; more get 429.
    pub queue: usize,
    /// Proposals remembered; past it the oldest finished one is forgotten.
    pub keep: usize,
    /// Rayon threads of the physics (default: all cores), shared by the workers.
    pub threads: Option<usize>,
    /// Writes each proposal's MCAP recording (`<id>.mcap`) here, with the choice.
    pub record: Option<PathBuf>,
    /// Streams every finished proposal live to Foxglove on this address.
    pub foxglove: Option<SocketAddr>,
    /// The LLM reasoner's limits, for `"reasoner": "llm"` (from the environment otherwise).
    pub llm: spots_reason::LlmOptions,
    /// Longest wait for a request's headers once a connection is open or idle (10 s).
    pub header_timeout: std::time::Duration,
    /// Longest wait for a request's whole body (60 s).
    pub body_timeout: std::time::Duration,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8088)),
            token: None,
            allowed_hosts: Vec::new(),
            assets: None,
            max_body: 16 * 1024 * 1024,
            workers: 1,
            queue: 16,
            keep: 256,
            threads: None,
            record: None,
            foxglove: None,
            llm: spots_reason::LlmOptions::default(),
            header_timeout: std::time::Duration::from_secs(10),
            body_timeout: std::time::Duration::from_secs(60),
        }
    }
}

impl Config {
    /// Checks every limit and the security rules before anything starts.
    ///
    /// # Errors
    /// [`ConfigError`] naming the flag: a non-loopback address without a token, a limit out
    /// of its bounds, an `--assets` or `--record` that is not a directory.
    pub fn check(&self) -> Result<(), ConfigError> {
        let bad = |flag: &str, message: String| ConfigError {
            flag: flag.to_owned(),
            message,
        };
        if !self.addr.ip().is_loopback() && self.token.as_deref().is_none_or(str::is_empty) {
            return Err(bad(
                "--addr",
                format!(
                    "{} is not a loopback address: give --token (or SPOTS_TOKEN) so that \
                     only holders of the token can use the server",
                    self.addr.ip()
                ),
            ));
        }
        if let Some(t) = &self.token
            && (t.len() < 8
                || t.len() > 512
                || !t
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_' | '~')))
        {
            return Err(bad(
                "--token",
                "must be 8 to 512 characters of A-Z, a-z, 0-9, `-`, `.`, `_` and `~` (they \
                 pass through a URL as they are)"
                    .to_owned(),
            ));
        }
        if self.allowed_hosts.len() > limits::MAX_ALLOWED_HOSTS {
            return Err(bad(
                "--allowed-host",
                format!(
                    "{} names; the most is {}",
                    self.allowed_hosts.len(),
                    limits::MAX_ALLOWED_HOSTS
                ),
            ));
        }
        for h in &self.allowed_hosts {
            let ok = !h.is_empty()
                && h.len() <= 253
                && h.split('.').all(|l| {
                    !l.is_empty()
                        && l.len() <= 63
                        && l.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
                });
            if !ok {
                return Err(bad(
                    "--allowed-host",
                    format!(
                        "{h:?} is not a host name (letters, digits, `-` and `.`; no scheme, \
                         port or path: any port is answered)"
                    ),
                ));
            }
        }
        let range = |flag: &str, v: usize, lo: usize, hi: usize| {
            if v < lo || v > hi {
                Err(bad(flag, format!("{v} is out of range {lo} to {hi}")))
            } else {
                Ok(())
            }
        };
        range(
            "--max-body",
            self.max_body,
            limits::MIN_BODY,
            limits::MAX_BODY,
        )?;
        range("--workers", self.workers, 1, limits::MAX_WORKERS)?;
        range("--queue", self.queue, 0, limits::MAX_QUEUE)?;
        range("--keep", self.keep, 1, limits::MAX_KEEP)?;
        if self.keep < self.queue + self.workers {
            return Err(bad(
                "--keep",
                format!(
                    "{} is less than --queue + --workers ({}): a waiting proposal could be forgotten",
                    self.keep,
                    self.queue + self.workers
                ),
            ));
        }
        if let Some(f) = self.foxglove
            && !f.ip().is_loopback()
        {
            return Err(bad(
                "--foxglove",
                format!(
                    "{}: the Foxglove WebSocket has no authentication, so it binds loopback                      addresses only (reach it from elsewhere through an SSH tunnel)",
                    f.ip()
                ),
            ));
        }
        for (what, t) in [
            ("header_timeout", self.header_timeout),
            ("body_timeout", self.body_timeout),
        ] {
            if t.is_zero() || t.as_secs() > limits::MAX_TIMEOUT_S {
                return Err(bad(
                    what,
                    format!("{t:?} is out of range (0, {} s]", limits::MAX_TIMEOUT_S),
                ));
            }
        }
        if self.threads == Some(0) {
            return Err(bad("--threads", "must be at least 1".to_owned()));
        }
        for (flag, dir) in [("--assets", &self.assets), ("--record", &self.record)] {
            if let Some(d) = dir
                && !d.is_dir()
            {
                return Err(bad(flag, format!("{}: not a directory", d.display())));
            }
        }
        Ok(())
    }
}

/// Serves the API, the page and (with [`Config::foxglove`]) the live stream on `listener`
/// until `shutdown` completes; then cancels running work and returns.
///
/// Each connection's request headers must arrive within [`Config::header_timeout`] and
/// its bodies within [`Config::body_timeout`]; at most [`limits::MAX_CONNECTIONS`] are open
/// at once.
///
/// # Errors
/// A configuration the workers or the Foxglove server cannot start with, or a failing
/// listener.
pub async fn serve(
    config: Config,
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), ConfigError> {
    config.check()?;
    let addr = listener.local_addr().map_err(|e| ConfigError {
        flag: "--addr".to_owned(),
        message: e.to_string(),
    })?;
    let live = match config.foxglove {
        Some(a) => Some(live::Live::start(a).await.map_err(|message| ConfigError {
            flag: "--foxglove".to_owned(),
            message,
        })?),
        None => None,
    };
    let state = AppState::start(config, live, addr)?;
    let app = router(Arc::clone(&state));
    tracing::info!(%addr, "listening");
    let served = accept_loop(listener, app, &state, shutdown).await;
    // Joining the workers blocks, and an LLM reasoner owns a runtime of its own that must
    // not be dropped on an async thread: both off the async threads.
    let st = Arc::clone(&state);
    let _ = tokio::task::spawn_blocking(move || st.shutdown()).await;
    served.map_err(|e| ConfigError {
        flag: "--addr".to_owned(),
        message: e.to_string(),
    })
}

/// Accepts connections until `shutdown`, each served by hyper with the header read
/// timeout; then lets the open ones finish (streams and long polls end at shutdown).
async fn accept_loop(
    listener: tokio::net::TcpListener,
    app: axum::Router,
    state: &AppState,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let slots = Arc::new(tokio::sync::Semaphore::new(limits::MAX_CONNECTIONS));
    let peers = conn::Peers::default();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(state.config.header_timeout);
    tokio::pin!(shutdown);
    loop {
        let (stream, peer) = tokio::select! {
            r = listener.accept() => match r {
                Ok(x) => x,
                // A failed accept (out of descriptors, a reset) is the one connection's.
                Err(e) => {
                    tracing::warn!("accept: {e}");
                    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let Ok(slot) = Arc::clone(&slots).try_acquire_owned() else {
            tracing::warn!(%peer, "refused: {} connections are open", limits::MAX_CONNECTIONS);
            drop(stream);
            continue;
        };
        let Some(peer_slot) = peers.take(peer.ip(), limits::MAX_CONNECTIONS_PER_PEER) else {
            tracing::warn!(
                %peer,
                "refused: this peer holds {} connections",
                limits::MAX_CONNECTIONS_PER_PEER
            );
            drop(stream);
            continue;
        };
        let service = hyper_util::service::TowerToHyperService::new(app.clone());
        let io = TokioIo::new(conn::WriteTimeout::new(stream, conn::WRITE_TIMEOUT));
        let conn = graceful.watch(http.serve_connection(io, service));
        tokio::spawn(async move {
            if let Err(e) = conn.await {
                tracing::debug!(%peer, "connection: {e}");
            }
            drop((slot, peer_slot));
        });
    }
    drop(listener);
    // Cancel the work and end the streams and long polls first, so the drain is quick.
    state.begin_shutdown();
    // What still runs after the streams ended gets a few seconds.
    let _ = tokio::time::timeout(std::time::Duration::from_secs(5), graceful.shutdown()).await;
    Ok(())
}

/// The whole HTTP application over `state`: `/v1` (behind the token, when set), the page,
/// body limits and request logging.
pub fn router(state: Arc<AppState>) -> axum::Router {
    use axum::routing::{get, post};
    let v1 = axum::Router::new()
        .route("/health", get(api::health))
        .route("/openapi.json", get(api::openapi))
        .route("/proposals", get(api::list).post(api::propose))
        .route("/proposals/{id}", get(api::state).delete(api::cancel))
        .route("/proposals/{id}/geometry", get(api::geometry))
        .route("/proposals/{id}/events", get(api::events))
        .route("/proposals/{id}/instruction", post(api::instruct))
        .route(
            "/proposals/{id}/choice",
            get(api::wait_choice).post(api::choose),
        )
        .route("/proposals/{id}/tested", get(api::tested))
        .fallback(api::not_found)
        .method_not_allowed_fallback(api::method_not_allowed)
        .route_layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state),
            auth::require_token,
        ));
    axum::Router::new()
        .nest("/v1", v1)
        .merge(web::routes())
        .layer(axum::extract::DefaultBodyLimit::max(state.config.max_body))
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(
            state.config.body_timeout,
        ))
        .layer(axum::middleware::from_fn_with_state(
            Arc::clone(&state),
            guard::check,
        ))
        .layer(
            tower_http::trace::TraceLayer::new_for_http()
                // The path only: a query may hold `access_token`.
                .make_span_with(|req: &axum::http::Request<_>| {
                    tracing::info_span!("request", method = %req.method(), path = %req.uri().path())
                })
                .on_response(
                    tower_http::trace::DefaultOnResponse::new().level(tracing::Level::INFO),
                ),
        )
        .with_state(state)
}

//! The `/v1` handlers (docs/serve.md, "Endpoints").

use std::convert::Infallible;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream::Stream;
use spots_client::{
    Choice, ChoiceRequest, ChoiceSource, Created, Health, InstructionRequest, ProposalList,
    ProposalState, Status,
};

use crate::store::{AppState, Inner, Proposal, lock, now_ms};
use crate::{ApiError, limits};

type Shared = State<Arc<AppState>>;

/// One open event stream or long poll, counted against [`limits::MAX_WATCHERS`].
struct Watcher(Arc<AtomicUsize>);

impl Watcher {
    fn new(state: &AppState) -> Result<Self, ApiError> {
        let n = state.watchers.fetch_add(1, Ordering::SeqCst);
        let w = Self(Arc::clone(&state.watchers));
        if n >= limits::MAX_WATCHERS {
            return Err(ApiError::busy(
                format!(
                    "{} event streams and long polls are open, the most this server keeps",
                    limits::MAX_WATCHERS
                ),
                1,
            ));
        }
        Ok(w)
    }
}

impl Drop for Watcher {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A permit for a re-ranking or a pose check (as many at once as there are workers); it
/// moves into the blocking work and is released when that ends, even if the client left.
fn extra_permit(state: &AppState) -> Result<tokio::sync::OwnedSemaphorePermit, ApiError> {
    Arc::clone(&state.extra).try_acquire_owned().map_err(|_| {
        ApiError::busy(
            "as many re-rankings and pose checks are running as the server has workers; try again",
            1,
        )
    })
}

/// A request's body, which must be `Content-Type: application/json` (415 otherwise); over
/// `--max-body` is 413.
pub(crate) struct JsonBody(Bytes);

impl axum::extract::FromRequest<Arc<AppState>> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(
        req: axum::extract::Request,
        state: &Arc<AppState>,
    ) -> Result<Self, ApiError> {
        if !crate::guard::is_json(req.headers()) {
            let got = req
                .headers()
                .get(axum::http::header::CONTENT_TYPE)
                .and_then(|v| v.to_str().ok());
            return Err(ApiError::unsupported_media(got));
        }
        // The whole body within the timeout (the body layer's timer restarts on every chunk).
        let b: Result<Bytes, BytesRejection> =
            tokio::time::timeout(state.config.body_timeout, Bytes::from_request(req, state))
                .await
                .map_err(|_| ApiError::body_timeout(state.config.body_timeout))?;
        b.map(Self).map_err(|r| {
            if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::too_large(state.config.max_body)
            } else {
                ApiError::bad_input("(body)", r.body_text())
            }
        })
    }
}

/// Parses a JSON body strictly (an object, no unknown fields, no duplicate keys), naming
/// the field.
fn parse<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| ApiError::bad_input("(body)", "is not UTF-8 text"))?;
    let parsed: Result<spots_client::object_only::Object<T>, _> =
        spots_core::load::parse_json(text);
    parsed.map(|o| o.0).map_err(|e| {
        let field = if e.field.starts_with('(') {
            "(body)".to_owned()
        } else {
            e.field.clone()
        };
        ApiError::bad_input(field, e.message)
    })
}

/// `GET /v1/health`.
pub(crate) async fn health(State(state): Shared) -> Json<Health> {
    Json(Health {
        status: "ok".to_owned(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        backends: spots_physics::backend_names()
            .into_iter()
            .map(str::to_owned)
            .collect(),
        queued: state.queued.load(Ordering::SeqCst),
        running: state.running(),
    })
}

/// `GET /v1/openapi.json`.
pub(crate) async fn openapi() -> Response {
    (
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        crate::openapi::json(),
    )
        .into_response()
}

/// Unknown `/v1` paths.
pub(crate) async fn not_found(uri: axum::extract::OriginalUri) -> ApiError {
    ApiError::not_found(format!("no endpoint {} (docs/serve.md)", uri.path()))
}

/// `GET /v1/proposals`.
pub(crate) async fn list(State(state): Shared) -> Json<ProposalList> {
    Json(ProposalList {
        proposals: state.list().iter().map(|p| p.summary()).collect(),
    })
}

/// `POST /v1/proposals`'s body as the server reads it: the scene stays text (it is parsed
/// once, straight into the scene format, whose counts are bounded while parsing), never a
/// `serde_json::Value` tree ([`ProposalRequest`] is the same on the wire).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ProposalIn {
    scene: Box<serde_json::value::RawValue>,
    #[serde(default, deserialize_with = "spots_client::object_only::only")]
    options: spots_client::ProposalOptions,
}

/// Unknown methods on a known `/v1` path.
pub(crate) async fn method_not_allowed(
    method: axum::http::Method,
    uri: axum::extract::OriginalUri,
) -> ApiError {
    ApiError::method_not_allowed(format!(
        "{method} is not allowed on {} (docs/serve.md)",
        uri.path()
    ))
}

/// Checks a request's scene and options and makes the proposal (not yet queued).
fn make_proposal(state: &AppState, req: ProposalIn) -> Result<Proposal, ApiError> {
    let o = &req.options;
    let backend = o.backend.clone().unwrap_or_else(|| "rapier".to_owned());
    if spots_physics::backend_by_name(&backend).is_none() {
        return Err(ApiError::bad_input(
            "options.backend",
            format!(
                "unknown backend {backend:?}; this server has: {}",
                spots_physics::backend_names().join(", ")
            ),
        ));
    }
    if let Some(n) = o.samples
        && !(1..=limits::MAX_SAMPLES).contains(&n)
    {
        return Err(ApiError::bad_input(
            "options.samples",
            format!("{n} is out of range 1 to {}", limits::MAX_SAMPLES),
        ));
    }
    if let Some(i) = &o.instruction
        && i.chars().count() > limits::MAX_INSTRUCTION
    {
        return Err(ApiError::bad_input(
            "options.instruction",
            format!("longer than {} characters", limits::MAX_INSTRUCTION),
        ));
    }
    if let Some(r) = &o.reasoner
        && spots_reason::scene::ReasonerKind::parse(r).is_none()
    {
        return Err(ApiError::bad_input(
            "options.reasoner",
            format!("expected embedded, llm, llm-strict or none, got {r:?}"),
        ));
    }
    // The scene, parsed and checked as a scene file is, with its fields under `scene.`.
    let text = req.scene.get();
    // Files only inside --assets, checked before anything reads the file system.
    let assets = match (&state.assets, &o.scene_dir) {
        (Some(a), Some(d)) => Some(
            a.within(std::path::Path::new(d))
                .map_err(|m| ApiError::bad_input("options.scene_dir", m))?,
        ),
        (None, Some(_)) => {
            return Err(ApiError::bad_input(
                "options.scene_dir",
                "this server takes no files (it was started without --assets)",
            ));
        }
        (a, None) => a.clone(),
    };
    let src = spots_core::confine::parse_confined(text, assets.as_ref())
        .map_err(|e| ApiError::scene(&e))?;
    let reasoner = match &o.reasoner {
        Some(r) => r.clone(),
        None => match spots_reason::scene::default_kind(&src.scene) {
            spots_reason::scene::ReasonerKind::Embedded => "embedded".to_owned(),
            _ => "none".to_owned(),
        },
    };
    let target = if src.scene.target.label.trim().is_empty() {
        src.scene.target.name.clone()
    } else {
        src.scene.target.label.clone()
    };
    let instruction = o
        .instruction
        .clone()
        .unwrap_or_else(|| src.scene.instruction.clone());
    Ok(Proposal {
        id: AppState::new_id()?,
        created_ms: now_ms(),
        target,
        src,
        options: req.options,
        backend,
        reasoner,
        cancel: Arc::new(AtomicBool::new(false)),
        removed: AtomicBool::new(false),
        candidates: AtomicUsize::new(0),
        simulated: AtomicUsize::new(0),
        inner: std::sync::Mutex::new(Inner {
            status: Status::Queued,
            instruction,
            revision: 0,
            result: None,
            run: None,
            error: None,
            choice: None,
            geometry: None,
        }),
        tick: tokio::sync::watch::Sender::new(0),
        busy: tokio::sync::Mutex::new(()),
    })
}

/// `POST /v1/proposals`.
pub(crate) async fn propose(
    State(state): Shared,
    JsonBody(bytes): JsonBody,
) -> Result<(StatusCode, Json<Created>), ApiError> {
    // A full queue is refused before the scene is parsed (the queue decides again below).
    if state.queued.load(Ordering::SeqCst) >= state.config.queue
        && state.running() >= state.config.workers
    {
        return Err(ApiError::busy(
            format!(
                "{} proposals are waiting, the most this server queues (spots-cli serve --queue); try again later",
                state.config.queue
            ),
            state.retry_after(),
        ));
    }
    let req: ProposalIn = parse(&bytes)?;
    // Parsing and validating a scene may read its meshes: off the async threads.
    let st = Arc::clone(&state);
    let p = tokio::task::spawn_blocking(move || make_proposal(&st, req))
        .await
        .map_err(|e| ApiError::runtime(format!("checking the proposal: {e}")))??;
    let p = Arc::new(p);
    state.submit(Arc::clone(&p))?;
    tracing::info!(id = %p.id, target = %p.target, backend = %p.backend, "proposed");
    Ok((StatusCode::ACCEPTED, Json(Created { id: p.id.clone() })))
}

/// `GET /v1/proposals/{id}`.
pub(crate) async fn state(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Json<ProposalState>, ApiError> {
    Ok(Json(state.get(&id)?.state()))
}

/// `GET /v1/proposals/{id}/geometry`.
pub(crate) async fn geometry(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let p = state.get(&id)?;
    let g = lock(&p.inner).geometry.clone();
    match g {
        Some(g) => Ok(Json(g.as_ref().clone()).into_response()),
        None => Err(ApiError::conflict(format!(
            "proposal {id:?} has no geometry yet: its scene is not prepared"
        ))),
    }
}

/// `DELETE /v1/proposals/{id}`.
pub(crate) async fn cancel(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Json<ProposalState>, ApiError> {
    let p = state.remove(&id)?;
    tracing::info!(id = %id, "cancelled");
    Ok(Json(p.state()))
}

/// `GET /v1/proposals/{id}/events`: `state` on every revision, `progress` in between, and
/// a last `deleted` when the proposal is deleted or forgotten.
pub(crate) async fn events(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let p = state.get(&id)?;
    let watcher = Watcher::new(&state)?;
    let rx = p.tick.subscribe();
    let closing = state.closing.subscribe();
    let start = Stream0 {
        p,
        rx,
        closing,
        rev: None,
        prog: None,
        done: false,
        _watcher: watcher,
    };
    let stream = futures_util::stream::unfold(start, |mut st| async move {
        if st.done || *st.closing.borrow() {
            return None;
        }
        loop {
            let s = st.p.state();
            if st.rev != Some(s.revision) {
                let ev = Event::default().event("state").json_data(&s).ok()?;
                st.rev = Some(s.revision);
                st.prog = Some(s.progress);
                return Some((Ok(ev), st));
            }
            if st.p.removed.load(Ordering::SeqCst) {
                // Deleted or forgotten: say so, and end the stream.
                let ev = Event::default()
                    .event("deleted")
                    .json_data(serde_json::json!({"id": s.id}))
                    .ok()?;
                st.done = true;
                return Some((Ok(ev), st));
            }
            if st.prog != Some(s.progress) {
                let ev = Event::default()
                    .event("progress")
                    .json_data(s.progress)
                    .ok()?;
                st.prog = Some(s.progress);
                return Some((Ok(ev), st));
            }
            tokio::select! {
                r = st.rx.changed() => if r.is_err() { return None },
                _ = st.closing.changed() => return None,
            }
            // Coalesce bursts of progress: at most about 20 events a second.
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}

/// What an event stream keeps between events.
struct Stream0 {
    p: Arc<Proposal>,
    rx: tokio::sync::watch::Receiver<u64>,
    closing: tokio::sync::watch::Receiver<bool>,
    /// The last revision and progress sent.
    rev: Option<u64>,
    prog: Option<spots_client::Progress>,
    done: bool,
    _watcher: Watcher,
}

/// Takes the finished run of `p`, or 409.
fn finished_run(p: &Proposal) -> Result<Arc<spots_core::VerifyRun>, ApiError> {
    let i = lock(&p.inner);
    match (&i.run, i.status) {
        (Some(r), Status::Done) => Ok(Arc::clone(r)),
        (_, s) => Err(ApiError::conflict(format!(
            "proposal {} is {}: it has no result yet",
            p.id,
            serde_json::to_value(s)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_default()
        ))),
    }
}

/// `POST /v1/proposals/{id}/instruction`.
pub(crate) async fn instruct(
    State(state): Shared,
    Path(id): Path<String>,
    JsonBody(bytes): JsonBody,
) -> Result<Json<ProposalState>, ApiError> {
    let p = state.get(&id)?;
    let req: InstructionRequest = parse(&bytes)?;
    if req.instruction.chars().count() > limits::MAX_INSTRUCTION {
        return Err(ApiError::bad_input(
            "instruction",
            format!("longer than {} characters", limits::MAX_INSTRUCTION),
        ));
    }
    let _busy = p.busy.lock().await;
    let run = finished_run(&p)?;
    if lock(&p.inner).choice.is_some() {
        return Err(ApiError::conflict("the operator has chosen already"));
    }
    let kind = if p.reasoner == "none" {
        "embedded".to_owned()
    } else {
        p.reasoner.clone()
    };
    let permit = extra_permit(&state)?;
    let st = Arc::clone(&state);
    let pp = Arc::clone(&p);
    let text = req.instruction.clone();
    let result = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let chooser = st
            .chooser(&kind)
            .map_err(ApiError::runtime)?
            .ok_or_else(|| ApiError::runtime("no reasoner"))?;
        let backend = spots_physics::backend_by_name(&pp.backend)
            .ok_or_else(|| ApiError::runtime("backend gone"))?;
        st.pool
            .install(|| {
                spots_core::pipeline::rerank(&run, &pp.src, backend.as_ref(), chooser, &text)
            })
            .map_err(|e| match e {
                // The instruction is fine; the proposal's scene is what cannot be re-ranked
                // (no receptacles, say): a conflict with the proposal, not bad input.
                spots_core::SpotsError::Scene(s) => ApiError::conflict(format!(
                    "this proposal cannot be re-ranked: scene.{}: {}",
                    s.field, s.message
                )),
                e => ApiError::of(&e),
            })
            .map(|r| (run, r))
    })
    .await
    .map_err(|e| ApiError::runtime(format!("re-ranking: {e}")))??;
    let (run, mut result) = result;
    let value =
        crate::store::result_value(&mut result).map_err(|e| ApiError::runtime(e.to_string()))?;
    let new_run = Arc::new(spots_core::VerifyRun {
        result,
        rollouts: run.rollouts.clone(),
        scene: run.scene.clone(),
    });
    p.update(|i| {
        i.instruction = req.instruction.clone();
        i.result = Some(Arc::new(value));
        i.run = Some(new_run);
    });
    tracing::info!(id = %id, "re-ranked");
    Ok(Json(p.state()))
}

/// The receptacle a returned candidate is in: the reasoner's when it is near it, else the
/// object it stands on.
fn receptacle(
    run: &spots_core::VerifyRun,
    c: &spots_core::pipeline::ReturnedCandidate,
) -> Option<String> {
    if c.reasonableness > 0.5
        && let Some(r) = &run.result.reasoning
    {
        return Some(r.chosen.clone());
    }
    run.result
        .tested
        .get(c.index)
        .and_then(|t| t.candidate.support.clone())
}

/// `POST /v1/proposals/{id}/choice`.
pub(crate) async fn choose(
    State(state): Shared,
    Path(id): Path<String>,
    JsonBody(bytes): JsonBody,
) -> Result<Json<Choice>, ApiError> {
    let p = state.get(&id)?;
    let req: ChoiceRequest = parse(&bytes)?;
    let _busy = p.busy.lock().await;
    let run = finished_run(&p)?;
    {
        let i = lock(&p.inner);
        if i.choice.is_some() {
            return Err(ApiError::conflict(
                "the operator has chosen already: a proposal is chosen once",
            ));
        }
        // An index means the list the operator saw: refuse it after a re-ranking.
        if let Some(r) = req.revision
            && r != i.revision
        {
            return Err(ApiError::conflict(format!(
                "the poses changed (revision {} now, {r} seen): choose again from the new list",
                i.revision
            )));
        }
    }
    let choice = match (req.index, req.pose) {
        (Some(k), None) => {
            let c = run.result.candidates.get(k).ok_or_else(|| {
                ApiError::bad_input(
                    "index",
                    format!(
                        "{k} is out of range: the result has {} candidates",
                        run.result.candidates.len()
                    ),
                )
            })?;
            make_choice(
                ChoiceSource::Candidate,
                Some(k),
                c.position,
                c.quaternion,
                c.stability,
                receptacle(&run, c),
            )
        }
        (None, Some(pose)) => {
            let st = Arc::clone(&state);
            let pp = Arc::clone(&p);
            let r = Arc::clone(&run);
            let permit = extra_permit(&state)?;
            let check = tokio::task::spawn_blocking(move || {
                let _permit = permit;
                let backend = spots_physics::backend_by_name(&pp.backend)
                    .ok_or_else(|| ApiError::runtime("backend gone"))?;
                st.pool
                    .install(|| {
                        spots_core::pipeline::check_pose(
                            &r,
                            backend.as_ref(),
                            pose.position,
                            pose.quaternion,
                        )
                    })
                    .map_err(|e| match e {
                        spots_core::SpotsError::Scene(s) => ApiError::bad_input(s.field, s.message),
                        e => ApiError::of(&e),
                    })
            })
            .await
            .map_err(|e| ApiError::runtime(format!("verifying the pose: {e}")))??;
            if !check.stable {
                return Err(ApiError::rejected(format!(
                    "the pose is not stable: {}",
                    check.reason
                )));
            }
            make_choice(
                ChoiceSource::Pose,
                None,
                pose.position,
                pose.quaternion,
                check.stability,
                None,
            )
        }
        _ => {
            return Err(ApiError::bad_input(
                "(body)",
                "give exactly one of `index` and `pose`",
            ));
        }
    };
    p.update(|i| i.choice = Some(choice.clone()));
    tracing::info!(id = %id, source = ?choice.source, index = ?choice.index, "chosen");
    let st = Arc::clone(&state);
    let c = choice.clone();
    let pp = Arc::clone(&p);
    // The recording with the choice, off the async threads.
    tokio::task::spawn_blocking(move || crate::live::finished(&st, &pp, &run, Some(&c)));
    Ok(Json(choice))
}

fn make_choice(
    source: ChoiceSource,
    index: Option<usize>,
    position: [f64; 3],
    q: [f64; 4],
    stability: f64,
    receptacle: Option<String>,
) -> Choice {
    let n = q
        .iter()
        .map(|v| v * v)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let q = q.map(|v| v / n);
    Choice {
        source,
        index,
        position,
        quaternion: q,
        quaternion_order: "wxyz".to_owned(),
        quaternion_xyzw: [q[1], q[2], q[3], q[0]],
        stability,
        receptacle,
        chosen_ms: now_ms(),
    }
}

/// 410 for a proposal that is done without a stable pose, its ends counted.
fn no_pose(id: &str, stats: &spots_core::pipeline::Stats) -> ApiError {
    let ends: std::collections::BTreeMap<String, usize> = stats
        .ends
        .iter()
        .map(|(k, n)| {
            let name = serde_json::to_value(k)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_else(|| format!("{k:?}"));
            (name, *n)
        })
        .collect();
    let counted = ends
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    let dropped = if stats.dropped > 0 {
        format!(
            "; {} stable, all {} dropped at confirmation",
            stats.stable, stats.dropped
        )
    } else {
        String::new()
    };
    ApiError::no_pose(
        format!(
            "proposal {id} is done with no stable pose: of {} candidates tested, {counted}{dropped}",
            stats.tested
        ),
        ends,
    )
}

/// `?offset=&limit=` of `GET /tested`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PageQuery {
    offset: Option<usize>,
    limit: Option<usize>,
    #[allow(dead_code)]
    access_token: Option<String>,
}

/// One page of `GET /v1/proposals/{id}/tested`, serialised straight from the run.
#[derive(serde::Serialize)]
struct TestedOut<'a> {
    revision: u64,
    total: usize,
    offset: usize,
    items: &'a [spots_core::pipeline::TestedCandidate],
}

/// `GET /v1/proposals/{id}/tested?offset=K&limit=N`: the tested candidates `K..K+N` of a
/// done proposal, with the revision they belong to.
pub(crate) async fn tested(
    State(state): Shared,
    Path(id): Path<String>,
    q: Result<Query<PageQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::bad_input("(query)", e.body_text()))?;
    let limit = q.limit.unwrap_or(1000);
    if !(1..=limits::MAX_TESTED_PAGE).contains(&limit) {
        return Err(ApiError::bad_input(
            "limit",
            format!("{limit} is out of range 1 to {}", limits::MAX_TESTED_PAGE),
        ));
    }
    let offset = q.offset.unwrap_or(0);
    if offset > spots_core::limits::MAX_CANDIDATES {
        return Err(ApiError::bad_input(
            "offset",
            format!(
                "{offset} is past the most candidates a query has ({})",
                spots_core::limits::MAX_CANDIDATES
            ),
        ));
    }
    let p = state.get(&id)?;
    let (run, revision) = {
        let i = lock(&p.inner);
        match (&i.run, i.status) {
            (Some(r), Status::Done) => (Arc::clone(r), i.revision),
            _ => return Err(ApiError::conflict(format!("proposal {id} is not done"))),
        }
    };
    let all = &run.result.tested;
    let offset = offset.min(all.len());
    let end = offset.saturating_add(limit).min(all.len());
    let page = TestedOut {
        revision,
        total: all.len(),
        offset,
        items: &all[offset..end],
    };
    let body = serde_json::to_vec(&page).map_err(|e| ApiError::runtime(e.to_string()))?;
    Ok((
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        body,
    )
        .into_response())
}

/// `?wait=S` of the robot's long poll.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct WaitQuery {
    wait: Option<f64>,
    #[allow(dead_code)]
    access_token: Option<String>,
}

/// `GET /v1/proposals/{id}/choice?wait=S`: 200 with the choice, 204 when the wait ran out,
/// 410 when the proposal failed or was cancelled.
pub(crate) async fn wait_choice(
    State(state): Shared,
    Path(id): Path<String>,
    q: Result<Query<WaitQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::bad_input("wait", e.body_text()))?;
    let wait = q.wait.unwrap_or(30.0);
    if !wait.is_finite() || !(0.0..=limits::MAX_WAIT_S as f64).contains(&wait) {
        return Err(ApiError::bad_input(
            "wait",
            format!("{wait} is out of range 0 to {} seconds", limits::MAX_WAIT_S),
        ));
    }
    let p = state.get(&id)?;
    let _watcher = Watcher::new(&state)?;
    let mut rx = p.tick.subscribe();
    let mut closing = state.closing.subscribe();
    let deadline = tokio::time::Instant::now() + Duration::from_secs_f64(wait);
    loop {
        {
            let i = lock(&p.inner);
            if let Some(c) = &i.choice {
                return Ok(Json(c.clone()).into_response());
            }
            if matches!(i.status, Status::Failed | Status::Cancelled) {
                return Err(ApiError::gone(format!(
                    "proposal {id} ended without a choice"
                )));
            }
            if i.status == Status::Done
                && let Some(run) = &i.run
                && run.result.candidates.is_empty()
            {
                return Err(no_pose(&id, &run.result.stats));
            }
        }
        if p.removed.load(Ordering::SeqCst) {
            return Err(ApiError::gone(format!(
                "proposal {id} was deleted or forgotten without a choice"
            )));
        }
        if *closing.borrow() {
            return Ok(StatusCode::NO_CONTENT.into_response());
        }
        tokio::select! {
            r = tokio::time::timeout_at(deadline, rx.changed()) => match r {
                Ok(Ok(())) => {}
                Ok(Err(_)) | Err(_) => return Ok(StatusCode::NO_CONTENT.into_response()),
            },
            _ = closing.changed() => return Ok(StatusCode::NO_CONTENT.into_response()),
        }
    }
}

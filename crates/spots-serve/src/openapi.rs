//! The OpenAPI 3.1 description of `/v1`, generated from the wire types of `spots-client`
//! (utoipa). Served at `GET /v1/openapi.json`; `docs/openapi.json` is this text, checked by
//! a test (`SPOTS_BLESS=1` rewrites it).
//!
//! The functions below only carry the paths' descriptions; the handlers are in `api.rs`.

#![allow(dead_code)]

use spots_client::{
    Choice, ChoiceRequest, ChoiceSource, Created, ErrorBody, ErrorInfo, Health, InstructionRequest,
    PoseIn, Progress, ProposalList, ProposalOptions, ProposalRequest, ProposalState,
    ProposalSummary, Status,
};
use utoipa::OpenApi;

#[utoipa::path(get, path = "/v1/health", responses((status = 200, body = Health)))]
fn health() {}

#[utoipa::path(get, path = "/v1/proposals", responses((status = 200, body = ProposalList)))]
fn list() {}

#[utoipa::path(post, path = "/v1/proposals", request_body = ProposalRequest, responses(
    (status = 202, description = "queued; the work runs on the server's pool", body = Created),
    (status = 400, description = "a bad scene or option; `field` names it", body = ErrorBody),
    (status = 401, body = ErrorBody), (status = 413, body = ErrorBody),
    (status = 429, description = "the queue is full; see `Retry-After`", body = ErrorBody),
))]
fn propose() {}

#[utoipa::path(get, path = "/v1/proposals/{id}", params(("id" = String, Path)), responses(
    (status = 200, body = ProposalState), (status = 404, body = ErrorBody),
))]
fn state() {}

#[utoipa::path(delete, path = "/v1/proposals/{id}", params(("id" = String, Path)), responses(
    (status = 200, description = "cancelled and forgotten", body = ProposalState),
    (status = 404, body = ErrorBody),
))]
fn cancel() {}

#[utoipa::path(get, path = "/v1/proposals/{id}/geometry", params(("id" = String, Path)), responses(
    (status = 200, description = "the scene's convex parts as triangle meshes (docs/serve.md)", body = Object),
    (status = 404, body = ErrorBody),
))]
fn geometry() {}

#[utoipa::path(get, path = "/v1/proposals/{id}/events", params(("id" = String, Path)), responses(
    (status = 200, description = "text/event-stream: `state` events (a ProposalState) on every revision, `progress` events (a Progress) in between, and a last `deleted` event ({\"id\"}) when the proposal is deleted or forgotten", content_type = "text/event-stream"),
    (status = 404, body = ErrorBody),
))]
fn events() {}

#[utoipa::path(post, path = "/v1/proposals/{id}/instruction", params(("id" = String, Path)),
    request_body = InstructionRequest, responses(
    (status = 200, description = "re-ranked without re-simulating", body = ProposalState),
    (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
    (status = 409, description = "not done yet, or already chosen", body = ErrorBody),
))]
fn instruct() {}

#[utoipa::path(post, path = "/v1/proposals/{id}/choice", params(("id" = String, Path)),
    request_body = ChoiceRequest, responses(
    (status = 200, body = Choice), (status = 400, body = ErrorBody),
    (status = 404, body = ErrorBody),
    (status = 409, description = "not done yet, or already chosen", body = ErrorBody),
    (status = 422, description = "a nudged pose that is not stable", body = ErrorBody),
))]
fn choose() {}

#[utoipa::path(get, path = "/v1/proposals/{id}/choice", params(("id" = String, Path),
    ("wait" = Option<f64>, Query, description = "seconds to wait, 0 to 300 (default 30)")), responses(
    (status = 200, body = Choice),
    (status = 204, description = "the wait ran out before the operator chose"),
    (status = 404, body = ErrorBody),
    (status = 410, description = "the proposal failed or was cancelled", body = ErrorBody),
))]
fn wait_choice() {}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "SPOTS operator station",
        description = "docs/serve.md. Quaternions are [w, x, y, z] (scalar first); choices also carry quaternion_xyzw (ROS order)."
    ),
    paths(
        health,
        list,
        propose,
        state,
        cancel,
        geometry,
        events,
        instruct,
        choose,
        wait_choice
    ),
    components(schemas(
        Choice,
        ChoiceRequest,
        ChoiceSource,
        Created,
        ErrorBody,
        ErrorInfo,
        Health,
        InstructionRequest,
        PoseIn,
        Progress,
        ProposalList,
        ProposalOptions,
        ProposalRequest,
        ProposalState,
        ProposalSummary,
        Status
    ))
)]
struct Doc;

/// The OpenAPI description as pretty JSON.
pub fn json() -> String {
    let mut doc = Doc::openapi();
    doc.info.version = "1".to_owned();
    doc.to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

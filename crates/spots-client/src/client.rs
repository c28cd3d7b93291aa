//! The HTTP client: [`AsyncClient`] over reqwest, and [`Client`], the same calls blocking.

use std::time::{Duration, Instant};

use reqwest::StatusCode;

use crate::types::{
    Choice, ChoiceRequest, Created, ErrorBody, Health, InstructionRequest, PoseIn, ProposalOptions,
    ProposalRequest, ProposalState, TestedPage,
};

/// The longest single long-poll for a choice, seconds (the server's bound is 300).
const POLL_SLICE_S: u64 = 30;

/// What went wrong talking to the server.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The server answered with an error (docs/serve.md, "Errors").
    #[error("HTTP {status} {code}{}: {message}", field.as_deref().map(|f| format!(" ({f})")).unwrap_or_default())]
    Server {
        /// The HTTP status.
        status: u16,
        /// The error code (`bad_input`, `busy`, ...).
        code: String,
        /// The JSON path of the bad field, when one is to blame.
        field: Option<String>,
        /// The server's message.
        message: String,
        /// Seconds to wait before retrying (429).
        retry_after: Option<u64>,
    },
    /// The request could not be made or its answer not read.
    #[error("request to {url}: {source}")]
    Transport {
        /// The URL.
        url: String,
        /// The cause.
        #[source]
        source: reqwest::Error,
    },
    /// A wait ran out.
    #[error("timed out after {0:?}")]
    Timeout(Duration),
    /// The base URL is not a URL, or the blocking client's runtime could not start.
    #[error("{0}")]
    Setup(String),
    /// The proposal is done and none of its candidates was stable (410 `no_stable_pose`):
    /// there is no pose to wait for, and none will come.
    #[error("no stable pose: {message}")]
    NoStablePose {
        /// The server's message (the proposal, and how its rollouts ended).
        message: String,
        /// The tested candidates counted by end reason (`fell`, `still_moving`, ...).
        ends: std::collections::BTreeMap<String, usize>,
    },
    /// A proposal ended without a result or choice (failed or cancelled).
    #[error("proposal {id} ended {status}: {message}")]
    Ended {
        /// The proposal.
        id: String,
        /// `failed` or `cancelled`.
        status: String,
        /// Why.
        message: String,
    },
}

/// The async client. Cheap to clone; share one per server.
#[derive(Clone, Debug)]
pub struct AsyncClient {
    base: String,
    token: Option<String>,
    http: reqwest::Client,
}

impl AsyncClient {
    /// A client for the server at `base` (`http://127.0.0.1:8088`); every request times out
    /// after 10 s, long-polls after their wait plus 10 s.
    ///
    /// # Errors
    /// [`ClientError::Setup`] for a base that is not an `http` or `https` URL.
    pub fn new(base: &str) -> Result<Self, ClientError> {
        let base = base.trim_end_matches('/').to_owned();
        if !(base.starts_with("http://") || base.starts_with("https://")) {
            return Err(ClientError::Setup(format!(
                "{base:?}: expected an http:// or https:// URL"
            )));
        }
        let http = reqwest::Client::builder()
            .connect_timeout(Duration::from_secs(10))
            .build()
            .map_err(|e| ClientError::Setup(format!("building the HTTP client: {e}")))?;
        Ok(Self {
            base,
            token: None,
            http,
        })
    }

    /// Sends `Authorization: Bearer TOKEN` with every request (`spots-cli serve --token`).
    #[must_use]
    pub fn with_token(mut self, token: impl Into<String>) -> Self {
        self.token = Some(token.into());
        self
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    async fn send(
        &self,
        req: reqwest::RequestBuilder,
        url: &str,
        timeout: Duration,
    ) -> Result<reqwest::Response, ClientError> {
        let req = match &self.token {
            Some(t) => req.bearer_auth(t),
            None => req,
        };
        let transport = |source| ClientError::Transport {
            url: url.to_owned(),
            source,
        };
        let resp = req.timeout(timeout).send().await.map_err(transport)?;
        if resp.status().is_success() {
            return Ok(resp);
        }
        let status = resp.status().as_u16();
        let retry_after = resp
            .headers()
            .get(reqwest::header::RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse().ok());
        let text = resp.text().await.map_err(transport)?;
        Err(match serde_json::from_str::<ErrorBody>(&text) {
            Ok(b) if b.error.code == "no_stable_pose" => ClientError::NoStablePose {
                message: b.error.message,
                ends: b.error.ends.unwrap_or_default(),
            },
            Ok(b) => ClientError::Server {
                status,
                code: b.error.code,
                field: b.error.field,
                message: b.error.message,
                retry_after,
            },
            Err(_) => ClientError::Server {
                status,
                code: "http".to_owned(),
                field: None,
                message: text.chars().take(500).collect(),
                retry_after,
            },
        })
    }

    async fn json<T: serde::de::DeserializeOwned>(
        &self,
        resp: reqwest::Response,
        url: &str,
    ) -> Result<T, ClientError> {
        resp.json().await.map_err(|source| ClientError::Transport {
            url: url.to_owned(),
            source,
        })
    }

    const T: Duration = Duration::from_secs(10);

    /// `GET /v1/health`.
    ///
    /// # Errors
    /// Transport or server errors.
    pub async fn health(&self) -> Result<Health, ClientError> {
        let url = self.url("/v1/health");
        let r = self.send(self.http.get(&url), &url, Self::T).await?;
        self.json(r, &url).await
    }

    /// Proposes `scene` (format v1, as JSON) and returns the proposal's id. A full queue
    /// (429) is retried up to three times, after the server's `Retry-After` (at most 10 s).
    ///
    /// # Errors
    /// [`ClientError::Server`] with status 400 and the field for a bad scene or option.
    pub async fn propose(
        &self,
        scene: &serde_json::Value,
        options: &ProposalOptions,
    ) -> Result<String, ClientError> {
        let url = self.url("/v1/proposals");
        let body = ProposalRequest {
            scene: scene.clone(),
            options: options.clone(),
        };
        let mut tries = 0;
        loop {
            match self
                .send(self.http.post(&url).json(&body), &url, Self::T)
                .await
            {
                Ok(r) => return Ok(self.json::<Created>(r, &url).await?.id),
                Err(ClientError::Server {
                    status: 429,
                    retry_after,
                    ..
                }) if tries < 3 => {
                    tries += 1;
                    tokio::time::sleep(Duration::from_secs(retry_after.unwrap_or(1).min(10))).await;
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// `GET /v1/proposals/{id}`.
    ///
    /// # Errors
    /// Transport or server errors (404 for an unknown id).
    pub async fn state(&self, id: &str) -> Result<ProposalState, ClientError> {
        let url = self.url(&format!("/v1/proposals/{id}"));
        let r = self.send(self.http.get(&url), &url, Self::T).await?;
        self.json(r, &url).await
    }

    /// Polls until the proposal is `done` (every 100 ms) and returns its state.
    ///
    /// # Errors
    /// [`ClientError::Ended`] when it failed or was cancelled, [`ClientError::Timeout`].
    pub async fn wait_done(
        &self,
        id: &str,
        timeout: Duration,
    ) -> Result<ProposalState, ClientError> {
        let start = Instant::now();
        loop {
            let s = self.state(id).await?;
            if s.status.is_final() {
                return match s.status {
                    crate::Status::Done => Ok(s),
                    other => Err(ClientError::Ended {
                        id: id.to_owned(),
                        status: format!("{other:?}").to_lowercase(),
                        message: s.error.map(|e| e.message).unwrap_or_default(),
                    }),
                };
            }
            if start.elapsed() >= timeout {
                return Err(ClientError::Timeout(timeout));
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// `POST /v1/proposals/{id}/instruction`: re-ranks for a new instruction; returns the
    /// new state.
    ///
    /// # Errors
    /// 409 before the proposal is done.
    pub async fn instruct(
        &self,
        id: &str,
        instruction: &str,
    ) -> Result<ProposalState, ClientError> {
        let url = self.url(&format!("/v1/proposals/{id}/instruction"));
        let body = InstructionRequest {
            instruction: instruction.to_owned(),
        };
        let r = self
            .send(
                self.http.post(&url).json(&body),
                &url,
                Duration::from_secs(60),
            )
            .await?;
        self.json(r, &url).await
    }

    /// Chooses returned candidate `index` (what the page does when the operator confirms).
    ///
    /// # Errors
    /// 409 when already chosen or not done, 400 for an index out of range.
    pub async fn choose(&self, id: &str, index: usize) -> Result<Choice, ClientError> {
        self.post_choice(
            id,
            &ChoiceRequest {
                index: Some(index),
                pose: None,
                revision: None,
            },
        )
        .await
    }

    /// Chooses a pose of one's own (position in metres, quaternion `[w, x, y, z]`); the
    /// server simulates it first.
    ///
    /// # Errors
    /// 422 when the pose is not stable.
    pub async fn choose_pose(
        &self,
        id: &str,
        position: [f64; 3],
        quaternion: [f64; 4],
    ) -> Result<Choice, ClientError> {
        self.post_choice(
            id,
            &ChoiceRequest {
                index: None,
                pose: Some(PoseIn {
                    position,
                    quaternion,
                }),
                revision: None,
            },
        )
        .await
    }

    async fn post_choice(&self, id: &str, body: &ChoiceRequest) -> Result<Choice, ClientError> {
        let url = self.url(&format!("/v1/proposals/{id}/choice"));
        let r = self
            .send(
                self.http.post(&url).json(body),
                &url,
                Duration::from_secs(60),
            )
            .await?;
        self.json(r, &url).await
    }

    /// Waits until the operator has chosen (long polls of at most 30 s each) and returns
    /// the choice. A busy server (429) is asked again after its `Retry-After`, within
    /// `timeout`.
    ///
    /// # Errors
    /// [`ClientError::Timeout`] when nothing was chosen within `timeout`;
    /// [`ClientError::NoStablePose`] when the proposal is done without a stable pose; 404
    /// or 410 when the proposal is gone.
    pub async fn wait_for_choice(
        &self,
        id: &str,
        timeout: Duration,
    ) -> Result<Choice, ClientError> {
        let start = Instant::now();
        loop {
            let left = timeout.saturating_sub(start.elapsed());
            let wait = left.as_secs().min(POLL_SLICE_S);
            let url = self.url(&format!("/v1/proposals/{id}/choice?wait={wait}"));
            let r = match self
                .send(
                    self.http.get(&url),
                    &url,
                    Duration::from_secs(wait) + Self::T,
                )
                .await
            {
                Ok(r) => r,
                Err(ClientError::Server {
                    status: 429,
                    retry_after,
                    ..
                }) => {
                    let left = timeout.saturating_sub(start.elapsed());
                    if left.is_zero() {
                        return Err(ClientError::Timeout(timeout));
                    }
                    let pause = Duration::from_secs(retry_after.unwrap_or(1).max(1)).min(left);
                    tokio::time::sleep(pause).await;
                    continue;
                }
                Err(e) => return Err(e),
            };
            if r.status() == StatusCode::OK {
                return self.json(r, &url).await;
            }
            if start.elapsed() >= timeout || wait == 0 {
                return Err(ClientError::Timeout(timeout));
            }
        }
    }

    /// `GET /v1/proposals/{id}/tested?offset=&limit=`: one page of the tested candidates
    /// of a done proposal (`limit` 1 to 5000).
    ///
    /// # Errors
    /// 409 before the proposal is done, 400 for a limit out of range.
    pub async fn tested(
        &self,
        id: &str,
        offset: usize,
        limit: usize,
    ) -> Result<TestedPage, ClientError> {
        let url = self.url(&format!(
            "/v1/proposals/{id}/tested?offset={offset}&limit={limit}"
        ));
        let r = self.send(self.http.get(&url), &url, Self::T).await?;
        self.json(r, &url).await
    }

    /// `DELETE /v1/proposals/{id}`: cancels and forgets it.
    ///
    /// # Errors
    /// 404 for an unknown id.
    pub async fn cancel(&self, id: &str) -> Result<(), ClientError> {
        let url = self.url(&format!("/v1/proposals/{id}"));
        self.send(self.http.delete(&url), &url, Self::T).await?;
        Ok(())
    }
}

/// The blocking client: [`AsyncClient`]'s calls on a runtime of its own. Do not call it from
/// inside an async runtime (use [`AsyncClient`] there).
#[derive(Debug)]
pub struct Client {
    inner: AsyncClient,
    rt: tokio::runtime::Runtime,
}

impl Client {
    /// A client for the server at `base` (`http://127.0.0.1:8088`).
    ///
    /// # Errors
    /// As [`AsyncClient::new`], or a runtime that cannot start.
    pub fn new(base: &str) -> Result<Self, ClientError> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| ClientError::Setup(format!("starting the client's runtime: {e}")))?;
        Ok(Self {
            inner: AsyncClient::new(base)?,
            rt,
        })
    }

    /// Sends `Authorization: Bearer TOKEN` with every request.
    #[must_use]
    pub fn with_token(mut self, token: impl Into<String>) -> Self {
        self.inner = self.inner.with_token(token);
        self
    }

    /// See [`AsyncClient::health`].
    ///
    /// # Errors
    /// As there.
    pub fn health(&self) -> Result<Health, ClientError> {
        self.rt.block_on(self.inner.health())
    }

    /// See [`AsyncClient::propose`].
    ///
    /// # Errors
    /// As there.
    pub fn propose(
        &self,
        scene: &serde_json::Value,
        options: &ProposalOptions,
    ) -> Result<String, ClientError> {
        self.rt.block_on(self.inner.propose(scene, options))
    }

    /// See [`AsyncClient::state`].
    ///
    /// # Errors
    /// As there.
    pub fn state(&self, id: &str) -> Result<ProposalState, ClientError> {
        self.rt.block_on(self.inner.state(id))
    }

    /// See [`AsyncClient::wait_done`].
    ///
    /// # Errors
    /// As there.
    pub fn wait_done(&self, id: &str, timeout: Duration) -> Result<ProposalState, ClientError> {
        self.rt.block_on(self.inner.wait_done(id, timeout))
    }

    /// See [`AsyncClient::instruct`].
    ///
    /// # Errors
    /// As there.
    pub fn instruct(&self, id: &str, instruction: &str) -> Result<ProposalState, ClientError> {
        self.rt.block_on(self.inner.instruct(id, instruction))
    }

    /// See [`AsyncClient::choose`].
    ///
    /// # Errors
    /// As there.
    pub fn choose(&self, id: &str, index: usize) -> Result<Choice, ClientError> {
        self.rt.block_on(self.inner.choose(id, index))
    }

    /// See [`AsyncClient::choose_pose`].
    ///
    /// # Errors
    /// As there.
    pub fn choose_pose(
        &self,
        id: &str,
        position: [f64; 3],
        quaternion: [f64; 4],
    ) -> Result<Choice, ClientError> {
        self.rt
            .block_on(self.inner.choose_pose(id, position, quaternion))
    }

    /// See [`AsyncClient::wait_for_choice`].
    ///
    /// # Errors
    /// As there.
    pub fn wait_for_choice(&self, id: &str, timeout: Duration) -> Result<Choice, ClientError> {
        self.rt.block_on(self.inner.wait_for_choice(id, timeout))
    }

    /// See [`AsyncClient::tested`].
    ///
    /// # Errors
    /// As there.
    pub fn tested(&self, id: &str, offset: usize, limit: usize) -> Result<TestedPage, ClientError> {
        self.rt.block_on(self.inner.tested(id, offset, limit))
    }

    /// See [`AsyncClient::cancel`].
    ///
    /// # Errors
    /// As there.
    pub fn cancel(&self, id: &str) -> Result<(), ClientError> {
        self.rt.block_on(self.inner.cancel(id))
    }
}

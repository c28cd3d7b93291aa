//! The LLM reasoner: chat completions against any OpenAI-compatible endpoint (OpenAI,
//! Ollama, vLLM, llama.cpp's server), with structured output, tolerant parsing, name
//! checking, retries and a time budget.
//!
//! Everything that comes from the endpoint enters through [`LlmReasoner::receive`] (the
//! body, read chunk by chunk up to [`MAX_REPLY_BYTES`]), and each layer of it is decoded in
//! one place (the envelope in `completion_from`, the model's JSON in `parse`); the API key
//! is removed right there, so no warning, error, ranking field or recording can echo it.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::time::{Duration, Instant, SystemTime};

use serde_json::{Value, json};

use crate::embedded::described_text;
use crate::{RankedReceptacle, Ranking, ReasonError, ReasonQuery, Reasoner, TokenUsage};

/// Default endpoint when `OPENAI_BASE_URL` is not set.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";

/// The most bytes read of one reply body (1 MiB). A successful reply past it is rejected
/// ([`ReasonError::LlmReply`]) without being parsed; an error reply is cut there. The body is
/// read chunk by chunk, so a larger one is never held in memory.
pub const MAX_REPLY_BYTES: usize = 1 << 20;

/// The longest request timeout or total budget accepted, in seconds (one hour).
pub const MAX_LLM_SECONDS: f64 = 3600.0;

/// Environment variable of the per-request timeout in seconds ([`LlmConfig::request_timeout`]).
pub const TIMEOUT_ENV: &str = "SPOTS_LLM_TIMEOUT";

/// Environment variable of the total budget per query in seconds ([`LlmConfig::total_budget`]).
pub const BUDGET_ENV: &str = "SPOTS_LLM_BUDGET";

/// Environment variable that turns on the two-step (summarise, then place) prompt:
/// [`LlmConfig::summarize`].
pub const SUMMARIZE_ENV: &str = "SPOTS_LLM_SUMMARIZE";

/// The longest summary kept from the first step, in characters.
const MAX_SUMMARY_CHARS: usize = 2000;
/// Summaries kept per reasoner (one per distinct set of receptacles); the cache is emptied
/// when full.
const MAX_SUMMARIES: usize = 256;

const SUMMARY_PROMPT: &str = "You help a robot tidy a home. Each receptacle below already \
holds some objects. For each receptacle, say in a few words what kind of object belongs there, \
as a general rule that also covers objects not listed (e.g. \"breakfast foods\", \"light-coloured \
clothes\"). Reply with one line per receptacle, \"<name>: <rule>\", and nothing else.";

/// How many `{`/`[` positions of a reply are tried as the start of its JSON; bounds the
/// parsing work on a reply full of brackets.
const MAX_JSON_STARTS: usize = 64;

/// Longest wait a `Retry-After` header is taken at (longer ones saturate here; any of them
/// is past every budget).
const MAX_RETRY_AFTER_S: f64 = 1e9;

const SYSTEM_PROMPT: &str = "You help a robot put an object away. Rank every receptacle by how \
well the object fits there, best first, following the instruction if any. Reply with JSON \
only: {\"ranking\":[{\"name\":\"<receptacle name>\",\"score\":<0 to 1>,\"reason\":\"<a few \
words>\"}]}, each given name exactly once.";

/// Configuration of [`LlmReasoner`]. Its `Debug` output never shows the API key.
#[derive(Clone)]
pub struct LlmConfig {
    /// Base URL up to and including the API version, e.g. `https://api.openai.com/v1` or
    /// `http://127.0.0.1:11434/v1`; `/chat/completions` is appended.
    pub base_url: String,
    /// Bearer token; `None` for endpoints that need none (a local Ollama).
    pub api_key: Option<String>,
    /// Model name, e.g. `gpt-4o-mini` or `llama3.1:8b`.
    pub model: String,
    /// Limit for one HTTP request (connect, send, and read the reply).
    pub request_timeout: Duration,
    /// Limit for everything one query does: all requests, retries and back-off sleeps.
    pub total_budget: Duration,
    /// Retries after a 429, a 5xx, a timeout or a connection error (so at most
    /// `max_retries + 1` requests per round).
    pub max_retries: u32,
    /// First back-off delay; doubled on each retry and jittered by ±50 %.
    pub backoff: Duration,
    /// Sampling temperature (0 for the most repeatable answers).
    pub temperature: f64,
    /// Cap on completion tokens.
    pub max_tokens: u32,
    /// Ask for `response_format: json_schema`. When the endpoint rejects it (HTTP 400) the
    /// request is repeated once without it, and the reply is parsed tolerantly.
    pub structured_output: bool,
    /// TidyBot's two-step prompt: when receptacles hold objects, first ask the model to
    /// summarise what each holds into a rule, then rank with those rules in the prompt. The
    /// summary of one set of receptacles is asked once and reused by later queries on the
    /// same receptacles. Off by default; `SPOTS_LLM_SUMMARIZE=1` or `--llm-summarize`.
    pub summarize: bool,
}

impl std::fmt::Debug for LlmConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmConfig")
            .field("base_url", &self.base_url)
            .field("api_key", &self.api_key.as_ref().map(|_| "<redacted>"))
            .field("model", &self.model)
            .field("request_timeout", &self.request_timeout)
            .field("total_budget", &self.total_budget)
            .field("max_retries", &self.max_retries)
            .field("backoff", &self.backoff)
            .field("temperature", &self.temperature)
            .field("max_tokens", &self.max_tokens)
            .field("structured_output", &self.structured_output)
            .field("summarize", &self.summarize)
            .finish()
    }
}

impl LlmConfig {
    /// A configuration with the defaults: 30 s per request, 90 s in all, 3 retries from
    /// 0.5 s back-off, temperature 0, 400 completion tokens, structured output on.
    pub fn new(base_url: impl Into<String>, model: impl Into<String>) -> Self {
        Self {
            base_url: base_url.into(),
            api_key: None,
            model: model.into(),
            request_timeout: Duration::from_secs(30),
            total_budget: Duration::from_secs(90),
            max_retries: 3,
            backoff: Duration::from_millis(500),
            temperature: 0.0,
            max_tokens: 400,
            structured_output: true,
            summarize: false,
        }
    }

    /// Sets the API key (builder style).
    #[must_use]
    pub fn with_api_key(mut self, key: impl Into<String>) -> Self {
        let key = key.into();
        self.api_key = (!key.is_empty()).then_some(key);
        self
    }

    /// Sets the limit for one HTTP request (builder style). [`LlmReasoner::new`] refuses a
    /// zero one or one past [`MAX_LLM_SECONDS`].
    #[must_use]
    pub fn with_request_timeout(mut self, timeout: Duration) -> Self {
        self.request_timeout = timeout;
        self
    }

    /// Sets the limit for everything one query does (builder style). [`LlmReasoner::new`]
    /// refuses a zero one or one past [`MAX_LLM_SECONDS`].
    #[must_use]
    pub fn with_total_budget(mut self, budget: Duration) -> Self {
        self.total_budget = budget;
        self
    }

    /// Checks a number of seconds given for a timeout or a budget: finite, above zero and
    /// at most [`MAX_LLM_SECONDS`].
    ///
    /// # Errors
    /// What is wrong with it, for the caller to prefix with the option's name.
    pub fn checked_seconds(secs: f64) -> Result<Duration, String> {
        if secs.is_finite() && secs > 0.0 && secs <= MAX_LLM_SECONDS {
            Duration::try_from_secs_f64(secs).map_err(|e| e.to_string())
        } else {
            Err(format!(
                "expected a number of seconds above 0 and at most {MAX_LLM_SECONDS}, got {secs}"
            ))
        }
    }

    /// Reads `OPENAI_BASE_URL` (default [`DEFAULT_BASE_URL`]), `OPENAI_API_KEY` (optional),
    /// `SPOTS_LLM_MODEL` (required), `SPOTS_LLM_TIMEOUT` and `SPOTS_LLM_BUDGET` (optional,
    /// seconds, see [`LlmConfig::checked_seconds`]); the rest are the defaults of
    /// [`LlmConfig::new`]. A variable set to blanks counts as unset.
    ///
    /// # Errors
    /// [`ReasonError::LlmConfig`], naming the variable, when `SPOTS_LLM_MODEL` is unset or
    /// empty, or `SPOTS_LLM_TIMEOUT` or `SPOTS_LLM_BUDGET` is not a valid number of seconds.
    pub fn from_env() -> Result<Self, ReasonError> {
        let get = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
        let model = get("SPOTS_LLM_MODEL").ok_or_else(|| {
            ReasonError::LlmConfig(
                "SPOTS_LLM_MODEL is not set; set it to the model name, e.g. gpt-4o-mini".into(),
            )
        })?;
        let base = get("OPENAI_BASE_URL").unwrap_or_else(|| DEFAULT_BASE_URL.to_owned());
        let mut config = Self::new(base, model);
        if let Some(key) = get("OPENAI_API_KEY") {
            config = config.with_api_key(key);
        }
        let seconds = |var: &str| -> Result<Option<Duration>, ReasonError> {
            let Some(text) = get(var) else {
                return Ok(None);
            };
            text.trim()
                .parse::<f64>()
                .map_err(|_| {
                    format!(
                        "expected a number of seconds above 0 and at most {MAX_LLM_SECONDS}, \
                         got {}",
                        excerpt_n(text.trim(), 100)
                    )
                })
                .and_then(Self::checked_seconds)
                .map(Some)
                .map_err(|why| ReasonError::LlmConfig(format!("{var}: {why}")))
        };
        if let Some(t) = seconds(TIMEOUT_ENV)? {
            config.request_timeout = t;
        }
        if let Some(b) = seconds(BUDGET_ENV)? {
            config.total_budget = b;
        }
        if let Some(v) = get(SUMMARIZE_ENV) {
            config.summarize = match v.trim().to_lowercase().as_str() {
                "1" | "true" | "yes" | "on" => true,
                "0" | "false" | "no" | "off" => false,
                _ => {
                    return Err(ReasonError::LlmConfig(format!(
                        "{SUMMARIZE_ENV}: expected 1 or 0 (true/false), got {}",
                        excerpt_n(v.trim(), 100)
                    )));
                }
            };
        }
        Ok(config)
    }

    /// Checks the limits that [`LlmReasoner::new`] relies on.
    fn validate(&self) -> Result<(), ReasonError> {
        for (what, d) in [
            ("request_timeout", self.request_timeout),
            ("total_budget", self.total_budget),
        ] {
            Self::checked_seconds(d.as_secs_f64())
                .map_err(|why| ReasonError::LlmConfig(format!("{what}: {why}")))?;
        }
        if !self.temperature.is_finite() {
            return Err(ReasonError::LlmConfig(format!(
                "temperature: expected a finite number, got {}",
                self.temperature
            )));
        }
        Ok(())
    }

    fn endpoint(&self) -> String {
        format!("{}/chat/completions", self.base_url.trim_end_matches('/'))
    }

    /// Removes the API key from a text that may echo it (an error body, say).
    fn redact(&self, text: &str) -> String {
        match &self.api_key {
            Some(k) if !k.is_empty() => text.replace(k.as_str(), "<redacted>"),
            _ => text.to_owned(),
        }
    }
}

/// Overrides of an [`LlmConfig`] read from the environment: what `--llm-timeout` and
/// `--llm-budget` (CLI) or `llm_timeout=` and `llm_budget=` (Python) set. `None` keeps the
/// environment's value or the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LlmOptions {
    /// Overrides [`LlmConfig::request_timeout`].
    pub request_timeout: Option<Duration>,
    /// Overrides [`LlmConfig::total_budget`].
    pub total_budget: Option<Duration>,
    /// Overrides [`LlmConfig::summarize`].
    pub summarize: Option<bool>,
}

impl LlmOptions {
    /// Options from seconds, each checked with [`LlmConfig::checked_seconds`].
    ///
    /// # Errors
    /// `(which, why)`: `which` is 0 for the timeout and 1 for the budget, for the caller to
    /// name its own option.
    pub fn from_secs(timeout: Option<f64>, budget: Option<f64>) -> Result<Self, (usize, String)> {
        let check = |i: usize, v: Option<f64>| {
            v.map(LlmConfig::checked_seconds)
                .transpose()
                .map_err(|why| (i, why))
        };
        Ok(Self {
            request_timeout: check(0, timeout)?,
            total_budget: check(1, budget)?,
            summarize: None,
        })
    }

    /// `config` with these overrides applied.
    #[must_use]
    pub fn apply(&self, mut config: LlmConfig) -> LlmConfig {
        if let Some(t) = self.request_timeout {
            config.request_timeout = t;
        }
        if let Some(b) = self.total_budget {
            config.total_budget = b;
        }
        if let Some(s) = self.summarize {
            config.summarize = s;
        }
        config
    }
}

/// How long a `Retry-After` value asks to wait: delta-seconds (an integer, or a decimal as
/// some servers send) or an HTTP date (then the time from `now` until it, zero when past).
/// `None` for anything else (negative, NaN, infinite or garbage), which leaves the usual
/// back-off. Huge waits saturate at 10⁹ s; the caller compares the wait with what is left of
/// the budget, so nothing here can overflow or panic.
fn parse_retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let v = value.trim();
    if v.is_empty() || v.len() > 64 {
        return None;
    }
    if let Ok(secs) = v.parse::<f64>() {
        return (secs.is_finite() && secs >= 0.0)
            .then(|| Duration::try_from_secs_f64(secs.min(MAX_RETRY_AFTER_S)).ok())
            .flatten();
    }
    let when = httpdate::parse_http_date(v).ok()?;
    Some(when.duration_since(now).unwrap_or(Duration::ZERO))
}

/// Builds the prompt's user message for a query: the target, the instruction and one line per
/// receptacle with its contents. Kept short (a few hundred tokens for a shelf scene).
pub fn build_prompt(query: &ReasonQuery) -> String {
    let mut p = String::new();
    let _ = writeln!(
        p,
        "Object: {}",
        described_text(&query.target.label, &query.target.attributes)
    );
    let instruction = query.instruction.trim();
    if !instruction.is_empty() {
        let _ = writeln!(p, "Instruction: {instruction}");
    }
    p.push_str(&receptacle_lines(query, false));
    p
}

/// "Receptacles:" and one line per receptacle with what it holds; `say_empty` adds "holds
/// nothing yet" to the empty ones.
fn receptacle_lines(query: &ReasonQuery, say_empty: bool) -> String {
    let mut p = String::from("Receptacles:\n");
    for r in &query.receptacles {
        let _ = write!(
            p,
            "- {}: {}",
            r.name,
            described_text(&r.label, &r.attributes)
        );
        if !r.contents.is_empty() {
            let contents: Vec<String> = r
                .contents
                .iter()
                .map(|c| described_text(&c.label, &c.attributes))
                .collect();
            let _ = write!(p, "; holds {}", contents.join(", "));
        } else if say_empty {
            p.push_str("; holds nothing yet");
        }
        p.push('\n');
    }
    p
}

/// The `response_format` asked for: a flat JSON Schema (no `$ref`) whose names are an enum of
/// the query's receptacle names.
fn response_format(query: &ReasonQuery) -> Value {
    let names: Vec<&str> = query.receptacles.iter().map(|r| r.name.as_str()).collect();
    json!({
        "type": "json_schema",
        "json_schema": {
            "name": "receptacle_ranking",
            "strict": true,
            "schema": {
                "type": "object",
                "properties": {
                    "ranking": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "name": {"type": "string", "enum": names},
                                "score": {"type": "number"},
                                "reason": {"type": "string"}
                            },
                            "required": ["name", "score", "reason"],
                            "additionalProperties": false
                        }
                    }
                },
                "required": ["ranking"],
                "additionalProperties": false
            }
        }
    })
}

/// One entry of a parsed reply.
#[derive(Debug, Clone, PartialEq)]
struct ReplyEntry {
    name: String,
    score: Option<f64>,
    reason: String,
}

/// Extracts the first JSON value from a model's text: the whole text, a fenced code block, or
/// the first `{`/`[` onward with trailing text ignored.
fn extract_json(text: &str) -> Option<Value> {
    let t = text.trim();
    if let Ok(v) = serde_json::from_str::<Value>(t) {
        return Some(v);
    }
    if let Some(start) = t.find("```") {
        let after = &t[start + 3..];
        let body_start = after.find('\n').map_or(0, |i| i + 1);
        let body = &after[body_start..];
        let end = body.find("```").unwrap_or(body.len());
        if let Ok(v) = serde_json::from_str::<Value>(body[..end].trim()) {
            return Some(v);
        }
    }
    // Each try parses at most to the end of the text (and nests at most 128 deep, serde_json's
    // limit), so a bounded number of tries bounds the work.
    for (i, _) in t
        .char_indices()
        .filter(|&(_, c)| c == '{' || c == '[')
        .take(MAX_JSON_STARTS)
    {
        let mut stream = serde_json::Deserializer::from_str(&t[i..]).into_iter::<Value>();
        if let Some(Ok(v)) = stream.next() {
            return Some(v);
        }
    }
    None
}

/// Parses a model's reply text into `(name, score, reason)` triples, in the model's order.
///
/// Accepts `{"ranking": [...]}` (or any object with one array field), a bare array, entries
/// as objects (`name`/`receptacle`, `score`, `reason`/`rationale`) or plain strings, inside
/// code fences or followed by other text.
///
/// # Errors
/// [`ReasonError::LlmReply`] when no ranking can be found.
pub fn parse_reply(text: &str) -> Result<Vec<(String, Option<f64>, String)>, ReasonError> {
    Ok(parse_entries(text)?
        .into_iter()
        .map(|e| (e.name, e.score, e.reason))
        .collect())
}

fn parse_entries(text: &str) -> Result<Vec<ReplyEntry>, ReasonError> {
    let bad = |why: &str| ReasonError::LlmReply(format!("{why}: {}", excerpt(text)));
    let value = extract_json(text).ok_or_else(|| bad("no JSON found"))?;
    let list = match &value {
        Value::Array(a) => a.clone(),
        Value::Object(o) => {
            let arr = ["ranking", "ranked", "receptacles", "order"]
                .iter()
                .find_map(|k| o.get(*k).and_then(Value::as_array))
                .or_else(|| o.values().find_map(Value::as_array));
            arr.cloned()
                .ok_or_else(|| bad("no ranking array in the JSON"))?
        }
        _ => return Err(bad("the JSON is not an object or array")),
    };
    let mut out = Vec::with_capacity(list.len());
    for item in list {
        let entry = match item {
            Value::String(s) => ReplyEntry {
                name: s,
                score: None,
                reason: String::new(),
            },
            Value::Object(o) => {
                let name = ["name", "receptacle", "id"]
                    .iter()
                    .find_map(|k| o.get(*k).and_then(Value::as_str))
                    .ok_or_else(|| bad("a ranking entry has no name"))?;
                let reason = ["reason", "rationale", "why"]
                    .iter()
                    .find_map(|k| o.get(*k).and_then(Value::as_str))
                    .unwrap_or_default();
                ReplyEntry {
                    name: name.to_owned(),
                    score: o
                        .get("score")
                        .and_then(Value::as_f64)
                        .filter(|s| s.is_finite()),
                    reason: reason.to_owned(),
                }
            }
            _ => return Err(bad("a ranking entry is neither a name nor an object")),
        };
        out.push(entry);
    }
    if out.is_empty() {
        return Err(bad("the ranking is empty"));
    }
    Ok(out)
}

fn excerpt(text: &str) -> String {
    excerpt_n(text, 200)
}

/// `text` quoted, cut to `n` characters.
fn excerpt_n(text: &str, n: usize) -> String {
    let t: String = text.chars().take(n).collect();
    if t.len() < text.len() {
        format!("{t:?}…")
    } else {
        format!("{t:?}")
    }
}

/// Names quoted and cut, at most five of them: for messages about a model's names.
fn name_list(names: &[String]) -> String {
    let mut s = names
        .iter()
        .take(5)
        .map(|u| excerpt_n(u, 100))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > 5 {
        let _ = write!(s, " and {} more", names.len() - 5);
    }
    s
}

/// Turns parsed entries into a ranking of every receptacle, or names the unknown ones.
fn to_ranked(
    query: &ReasonQuery,
    entries: &[ReplyEntry],
    warnings: &mut Vec<String>,
) -> Result<Vec<RankedReceptacle>, Vec<String>> {
    let known: HashSet<&str> = query.receptacles.iter().map(|r| r.name.as_str()).collect();
    let unknown: Vec<String> = entries
        .iter()
        .filter(|e| !known.contains(e.name.trim()))
        .map(|e| e.name.clone())
        .collect();
    if !unknown.is_empty() {
        return Err(unknown);
    }
    let n = entries.len() as f64;
    let all_scored = entries.iter().all(|e| e.score.is_some());
    let mut seen = HashSet::new();
    let mut twice = Vec::new();
    let mut ranked = Vec::with_capacity(query.receptacles.len());
    for (i, e) in entries.iter().enumerate() {
        let name = e.name.trim();
        if !seen.insert(name.to_owned()) {
            if !twice.iter().any(|t| t == name) {
                twice.push(name.to_owned());
            }
            continue;
        }
        // The model's scores when it gave them all, else scores from its order.
        let score = match (all_scored, e.score) {
            (true, Some(s)) => s,
            _ => 1.0 - i as f64 / n,
        };
        ranked.push(RankedReceptacle {
            name: name.to_owned(),
            score,
            rationale: e.reason.clone(),
        });
    }
    if !twice.is_empty() {
        warnings.push(format!(
            "the model named {} more than once; the first place counts",
            name_list(&twice)
        ));
    }
    let floor = ranked.iter().map(|r| r.score).fold(f64::INFINITY, f64::min);
    let floor = if floor.is_finite() { floor } else { 0.0 };
    for r in &query.receptacles {
        if !seen.contains(r.name.as_str()) {
            warnings.push(format!("the model left out {:?}; ranked it last", r.name));
            ranked.push(RankedReceptacle {
                name: r.name.clone(),
                score: floor - 1.0,
                rationale: "not ranked by the model".to_owned(),
            });
        }
    }
    Ok(ranked)
}

/// What one chat completion returned.
struct Completion {
    content: String,
    usage: TokenUsage,
}

/// Ranks receptacles by asking an LLM. See [`LlmConfig`] for the knobs.
///
/// [`Reasoner::rank`] blocks on the reasoner's own single-threaded tokio runtime (on a helper
/// thread when called from inside another runtime); async callers use
/// [`LlmReasoner::rank_async`].
pub struct LlmReasoner {
    config: LlmConfig,
    name: String,
    client: reqwest::Client,
    runtime: tokio::runtime::Runtime,
    /// Summaries of the first step, by receptacle set (see [`LlmConfig::summarize`]).
    summaries: std::sync::Mutex<std::collections::HashMap<String, String>>,
}

impl std::fmt::Debug for LlmReasoner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmReasoner")
            .field("name", &self.name)
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl LlmReasoner {
    /// A reasoner for `config`.
    ///
    /// # Errors
    /// [`ReasonError::LlmConfig`] when the model name is empty, the base URL is not http(s),
    /// or the HTTP client or runtime cannot be built.
    pub fn new(config: LlmConfig) -> Result<Self, ReasonError> {
        if config.model.trim().is_empty() {
            return Err(ReasonError::LlmConfig("the model name is empty".into()));
        }
        config.validate()?;
        let base = config.base_url.trim();
        if !(base.starts_with("http://") || base.starts_with("https://")) {
            return Err(ReasonError::LlmConfig(format!(
                "base URL {base:?} does not start with http:// or https://"
            )));
        }
        let client = build_client(&config)?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| ReasonError::LlmConfig(format!("tokio runtime: {e}")))?;
        Ok(Self {
            name: format!("llm:{}", config.model),
            config,
            client,
            runtime,
            summaries: std::sync::Mutex::new(std::collections::HashMap::new()),
        })
    }

    /// [`LlmReasoner::new`] with [`LlmConfig::from_env`].
    ///
    /// # Errors
    /// As those two.
    pub fn from_env() -> Result<Self, ReasonError> {
        Self::new(LlmConfig::from_env()?)
    }

    /// The configuration.
    pub fn config(&self) -> &LlmConfig {
        &self.config
    }

    /// Ranks asynchronously, on the caller's runtime (with an HTTP client of its own, since
    /// connections do not move between runtimes).
    ///
    /// # Errors
    /// As [`Reasoner::rank`].
    pub async fn rank_async(&self, query: &ReasonQuery) -> Result<Ranking, ReasonError> {
        let client = build_client(&self.config)?;
        self.rank_with(&client, query).await
    }

    async fn rank_with(
        &self,
        client: &reqwest::Client,
        query: &ReasonQuery,
    ) -> Result<Ranking, ReasonError> {
        query.validate()?;
        let budget = self.config.total_budget;
        let deadline = Instant::now() + budget;
        match tokio::time::timeout(budget, self.converse(client, query, deadline)).await {
            Ok(result) => result,
            Err(_) => Err(ReasonError::LlmBudget {
                budget_s: budget.as_secs_f64(),
                message: "waiting for the endpoint".into(),
            }),
        }
    }

    /// The conversation: ask; if the reply is unusable or names an unknown receptacle, say so
    /// and ask once more; then give up.
    async fn converse(
        &self,
        client: &reqwest::Client,
        query: &ReasonQuery,
        deadline: Instant,
    ) -> Result<Ranking, ReasonError> {
        let mut tokens = TokenUsage::default();
        let mut steps = Vec::new();
        let mut summary_prompt = None;
        let mut user = build_prompt(query);
        if self.config.summarize && query.receptacles.iter().any(|r| !r.contents.is_empty()) {
            let (summary, prompt, step) = self.summarize(client, query, deadline).await?;
            tokens += step.tokens;
            steps.push(step);
            user =
                format!("Rules of this home, from what the receptacles hold:\n{summary}\n{user}");
            summary_prompt = prompt;
        }
        let mut messages = vec![
            json!({"role": "system", "content": SYSTEM_PROMPT}),
            json!({"role": "user", "content": user}),
        ];
        let mut warnings = Vec::new();
        let mut structured = self.config.structured_output;
        let mut last_problem = String::new();
        for round in 0..2 {
            let completion = self
                .complete(
                    client,
                    query,
                    &messages,
                    &mut structured,
                    &mut warnings,
                    deadline,
                )
                .await?;
            tokens += completion.usage;
            // Steps are reported when there was a first step.
            if !steps.is_empty() {
                match steps
                    .iter_mut()
                    .find(|s: &&mut crate::StepTokens| s.step == "place")
                {
                    Some(s) => s.tokens += completion.usage,
                    None => steps.push(crate::StepTokens {
                        step: "place".into(),
                        tokens: completion.usage,
                        cached: false,
                    }),
                }
            }
            let problem = match self.parse(&completion.content) {
                Ok(entries) => match to_ranked(query, &entries, &mut warnings) {
                    Ok(ranked) => {
                        let mut ranking = Ranking::new(self.name.clone(), ranked);
                        ranking.tokens = tokens;
                        ranking.steps = steps;
                        ranking.prompt = Some(match &summary_prompt {
                            Some(first) => format!("{first}\n\n---\n\n{SYSTEM_PROMPT}\n\n{user}"),
                            None => format!("{SYSTEM_PROMPT}\n\n{user}"),
                        });
                        ranking.reply = Some(completion.content);
                        if round > 0 {
                            warnings.push(format!(
                                "the first reply was rejected ({last_problem}); the second was used"
                            ));
                        }
                        ranking.warnings = warnings;
                        return Ok(ranking);
                    }
                    Err(unknown) => format!(
                        "it named {} which {} not among the receptacles",
                        name_list(&unknown),
                        if unknown.len() == 1 { "is" } else { "are" }
                    ),
                },
                Err(e) => e.to_string(),
            };
            let names: Vec<&str> = query.receptacles.iter().map(|r| r.name.as_str()).collect();
            messages.push(json!({"role": "assistant", "content": completion.content}));
            messages.push(json!({"role": "user", "content": format!(
                "That reply was not usable: {problem}. Use only these names: {}. Reply with the JSON only.",
                names.join(", ")
            )}));
            last_problem = problem;
        }
        Err(ReasonError::LlmReply(format!(
            "rejected twice; last problem: {last_problem}"
        )))
    }

    /// The first step of the two-step prompt: the rules of the receptacles' contents, from
    /// the cache or asked for. Returns the summary, the prompt sent (`None` when cached) and
    /// the step's tokens.
    async fn summarize(
        &self,
        client: &reqwest::Client,
        query: &ReasonQuery,
        deadline: Instant,
    ) -> Result<(String, Option<String>, crate::StepTokens), ReasonError> {
        let key = serde_json::to_string(&query.receptacles).unwrap_or_default();
        let cached = self
            .summaries
            .lock()
            .ok()
            .and_then(|c| c.get(&key).cloned());
        if let Some(summary) = cached {
            return Ok((
                summary,
                None,
                crate::StepTokens {
                    step: "summarize".into(),
                    tokens: TokenUsage::default(),
                    cached: true,
                },
            ));
        }
        let user = receptacle_lines(query, true);
        let messages = vec![
            json!({"role": "system", "content": SUMMARY_PROMPT}),
            json!({"role": "user", "content": user}),
        ];
        let mut warnings = Vec::new();
        let completion = self
            .complete(
                client,
                query,
                &messages,
                &mut false,
                &mut warnings,
                deadline,
            )
            .await?;
        let summary: String = completion
            .content
            .trim()
            .chars()
            .take(MAX_SUMMARY_CHARS)
            .collect();
        if summary.is_empty() {
            return Err(ReasonError::LlmReply(
                "the summary (first step) is empty".into(),
            ));
        }
        if let Ok(mut c) = self.summaries.lock() {
            if c.len() >= MAX_SUMMARIES {
                c.clear();
            }
            c.insert(key, summary.clone());
        }
        Ok((
            summary,
            Some(format!("{SUMMARY_PROMPT}\n\n{user}")),
            crate::StepTokens {
                step: "summarize".into(),
                tokens: completion.usage,
                cached: false,
            },
        ))
    }

    /// One chat completion, with retries on 429, 5xx, timeouts and connection errors.
    async fn complete(
        &self,
        client: &reqwest::Client,
        query: &ReasonQuery,
        messages: &[Value],
        structured: &mut bool,
        warnings: &mut Vec<String>,
        deadline: Instant,
    ) -> Result<Completion, ReasonError> {
        let url = self.config.endpoint();
        let mut attempts = 0u32;
        let mut failures = 0u32;
        loop {
            let mut body = json!({
                "model": self.config.model,
                "messages": messages,
                "temperature": self.config.temperature,
                "max_tokens": self.config.max_tokens,
            });
            if *structured {
                body["response_format"] = response_format(query);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(self.budget_error("before a request"));
            }
            let mut req = client
                .post(&url)
                .timeout(self.config.request_timeout.min(left))
                .header("content-type", "application/json")
                .body(body.to_string());
            if let Some(key) = &self.config.api_key {
                req = req.bearer_auth(key);
            }
            attempts += 1;
            let retryable = match req.send().await {
                Ok(resp) => {
                    let status = resp.status();
                    let retry_after = resp
                        .headers()
                        .get(reqwest::header::RETRY_AFTER)
                        .and_then(|v| v.to_str().ok())
                        .and_then(|v| parse_retry_after(v, SystemTime::now()));
                    let (text, complete) = match self.receive(resp).await {
                        Ok(body) => body,
                        Err(msg) => {
                            failures += 1;
                            self.back_off(failures, None, deadline, attempts, &msg)
                                .await?;
                            continue;
                        }
                    };
                    if status.is_success() {
                        if !complete {
                            return Err(ReasonError::LlmReply(format!(
                                "the endpoint's answer is larger than the cap of \
                                 {MAX_REPLY_BYTES} bytes; not parsed"
                            )));
                        }
                        return self.completion_from(&text);
                    }
                    let msg = format!("HTTP {status}: {}", excerpt(&text));
                    if status.as_u16() == 400 && *structured {
                        // Endpoints without json_schema support reject the request; ask
                        // again without it and parse the reply tolerantly.
                        *structured = false;
                        warnings.push(format!(
                            "the endpoint rejected response_format ({msg}); asked without it"
                        ));
                        continue;
                    }
                    if status.as_u16() == 429 || status.is_server_error() {
                        Some((msg, retry_after))
                    } else {
                        return Err(ReasonError::LlmTransport {
                            attempts,
                            message: msg,
                        });
                    }
                }
                Err(e) => {
                    let msg = self.describe(&e);
                    if e.is_timeout() || e.is_connect() || e.is_request() {
                        Some((msg, None))
                    } else {
                        return Err(ReasonError::LlmTransport {
                            attempts,
                            message: msg,
                        });
                    }
                }
            };
            if let Some((msg, retry_after)) = retryable {
                failures += 1;
                self.back_off(failures, retry_after, deadline, attempts, &msg)
                    .await?;
            }
        }
    }

    /// Sleeps before retry number `failures`, or fails when retries or time are used up.
    async fn back_off(
        &self,
        failures: u32,
        retry_after: Option<Duration>,
        deadline: Instant,
        attempts: u32,
        msg: &str,
    ) -> Result<(), ReasonError> {
        if failures > self.config.max_retries {
            return Err(ReasonError::LlmTransport {
                attempts,
                message: msg.to_owned(),
            });
        }
        // In f64 seconds, so no back-off or retry count can overflow a Duration.
        let doublings = failures.saturating_sub(1).min(40) as i32;
        let exp = self.config.backoff.as_secs_f64() * 2f64.powi(doublings) * (0.5 + jitter());
        let delay = retry_after.unwrap_or_else(|| {
            Duration::try_from_secs_f64(exp.min(MAX_RETRY_AFTER_S)).unwrap_or(Duration::ZERO)
        });
        let left = deadline.saturating_duration_since(Instant::now());
        if delay >= left {
            let asked = if retry_after.is_some() {
                format!(
                    "the endpoint asked (Retry-After) for a wait of {:.1} s, more than the \
                     {:.1} s left",
                    delay.as_secs_f64(),
                    left.as_secs_f64()
                )
            } else {
                format!("{:.1} s left", left.as_secs_f64())
            };
            return Err(self.budget_error(&format!("retrying after {msg}: {asked}")));
        }
        tokio::time::sleep(delay).await;
        Ok(())
    }

    /// Reads a reply body, chunk by chunk, up to [`MAX_REPLY_BYTES`]; this is where every
    /// byte from the endpoint enters, and where the API key is removed from it. Returns the
    /// text (lossy UTF-8, redacted) and whether it is all of the body (`false`: cut at the
    /// cap, the rest unread).
    ///
    /// # Errors
    /// The transport failure, described and redacted.
    async fn receive(&self, mut resp: reqwest::Response) -> Result<(String, bool), String> {
        let cap = MAX_REPLY_BYTES;
        let announced = resp.content_length().unwrap_or(0);
        let mut buf: Vec<u8> = Vec::new();
        let mut complete = usize::try_from(announced).is_ok_and(|n| n <= cap);
        if complete {
            loop {
                match resp.chunk().await {
                    Ok(Some(chunk)) => {
                        let room = cap - buf.len();
                        if chunk.len() > room {
                            buf.extend_from_slice(&chunk[..room]);
                            complete = false;
                            break;
                        }
                        buf.extend_from_slice(&chunk);
                    }
                    Ok(None) => break,
                    Err(e) => return Err(self.describe(&e)),
                }
            }
        }
        Ok((self.config.redact(&String::from_utf8_lossy(&buf)), complete))
    }

    /// [`parse_entries`] on the model's text, with the key removed from the names and reasons
    /// it decodes (JSON escapes could spell it out where the raw text did not).
    fn parse(&self, content: &str) -> Result<Vec<ReplyEntry>, ReasonError> {
        let mut entries = parse_entries(content)?;
        for e in &mut entries {
            e.name = self.config.redact(&e.name);
            e.reason = self.config.redact(&e.reason);
        }
        Ok(entries)
    }

    fn budget_error(&self, message: &str) -> ReasonError {
        ReasonError::LlmBudget {
            budget_s: self.config.total_budget.as_secs_f64(),
            message: message.to_owned(),
        }
    }

    fn describe(&self, e: &reqwest::Error) -> String {
        // reqwest errors show the URL, which never holds the key; redact anyway.
        let mut msg = e.to_string();
        let mut source = std::error::Error::source(e);
        while let Some(s) = source {
            let _ = write!(msg, ": {s}");
            source = s.source();
        }
        self.config.redact(&msg)
    }

    /// The completion in a (redacted) successful answer; the content is redacted again once
    /// decoded, since JSON escapes could spell out the key.
    fn completion_from(&self, text: &str) -> Result<Completion, ReasonError> {
        let v: Value = serde_json::from_str(text).map_err(|e| {
            ReasonError::LlmReply(format!(
                "the endpoint's answer is not JSON ({e}): {}",
                excerpt(text)
            ))
        })?;
        let content = v
            .pointer("/choices/0/message/content")
            .and_then(Value::as_str)
            .ok_or_else(|| {
                ReasonError::LlmReply(format!(
                    "no choices[0].message.content in the answer: {}",
                    excerpt(text)
                ))
            })?;
        let count = |k: &str| v.pointer(k).and_then(Value::as_u64).unwrap_or(0);
        Ok(Completion {
            content: self.config.redact(content),
            usage: TokenUsage {
                prompt: count("/usage/prompt_tokens"),
                completion: count("/usage/completion_tokens"),
            },
        })
    }
}

fn build_client(config: &LlmConfig) -> Result<reqwest::Client, ReasonError> {
    let mut builder = reqwest::Client::builder()
        .connect_timeout(config.request_timeout)
        .user_agent(concat!("spots-reason/", env!("CARGO_PKG_VERSION")));
    if is_loopback(&config.base_url) {
        builder = builder.no_proxy();
    }
    builder
        .build()
        .map_err(|e| ReasonError::LlmConfig(format!("HTTP client: {e}")))
}

fn is_loopback(url: &str) -> bool {
    let rest = url
        .trim()
        .trim_start_matches("http://")
        .trim_start_matches("https://");
    rest.starts_with("127.") || rest.starts_with("localhost") || rest.starts_with("[::1]")
}

/// A number in [0, 1) that differs between calls, for back-off jitter.
fn jitter() -> f64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0),
    );
    (h.finish() >> 11) as f64 / (1u64 << 53) as f64
}

impl Reasoner for LlmReasoner {
    fn name(&self) -> &str {
        &self.name
    }

    fn rank(&self, query: &ReasonQuery) -> Result<Ranking, ReasonError> {
        if tokio::runtime::Handle::try_current().is_ok() {
            // Inside someone else's runtime a nested block_on would panic: use a helper thread.
            std::thread::scope(|s| {
                s.spawn(|| self.runtime.block_on(self.rank_with(&self.client, query)))
                    .join()
                    .unwrap_or_else(|_| {
                        Err(ReasonError::LlmTransport {
                            attempts: 0,
                            message: "the request thread panicked".into(),
                        })
                    })
            })
        } else {
            self.runtime.block_on(self.rank_with(&self.client, query))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ObjectDesc, Receptacle};

    fn query() -> ReasonQuery {
        ReasonQuery {
            id: None,
            target: ObjectDesc::new("book"),
            receptacles: vec![
                Receptacle::new("shelf", "bookshelf"),
                Receptacle::new("desk", "desk"),
            ],
            instruction: String::new(),
        }
    }

    #[test]
    fn parses_fenced_and_trailing_text() {
        let fenced = "Here you go:\n```json\n{\"ranking\":[{\"name\":\"a\",\"score\":0.9,\"reason\":\"x\"}]}\n```\nDone.";
        assert_eq!(parse_reply(fenced).unwrap_or_default()[0].0, "a");
        let trailing = "{\"ranking\": [\"b\", \"a\"]} I hope this helps {";
        let names: Vec<String> = parse_reply(trailing)
            .unwrap_or_default()
            .into_iter()
            .map(|e| e.0)
            .collect();
        assert_eq!(names, ["b", "a"]);
        let bare = "[{\"receptacle\": \"a\", \"rationale\": \"fits\"}]";
        assert_eq!(parse_reply(bare).unwrap_or_default()[0].2, "fits");
        assert!(matches!(
            parse_reply("I think the shelf."),
            Err(ReasonError::LlmReply(_))
        ));
    }

    #[test]
    fn missing_names_are_ranked_last_with_a_warning() {
        let q = query();
        let mut warnings = Vec::new();
        let entries = parse_entries("[\"desk\"]").unwrap_or_default();
        let ranked = to_ranked(&q, &entries, &mut warnings).unwrap_or_default();
        assert_eq!(ranked.len(), 2);
        assert_eq!(ranked[0].name, "desk");
        assert_eq!(ranked[1].name, "shelf");
        assert!(warnings[0].contains("left out"));
        let unknown = to_ranked(
            &q,
            &parse_entries("[\"sofa\"]").unwrap_or_default(),
            &mut warnings,
        );
        assert_eq!(unknown.err(), Some(vec!["sofa".to_owned()]));
    }

    #[test]
    fn schema_is_flat_and_lists_the_names() {
        let rf = response_format(&query());
        let text = rf.to_string();
        assert!(!text.contains("$ref") && !text.contains("$defs"));
        assert_eq!(
            rf.pointer("/json_schema/schema/properties/ranking/items/properties/name/enum"),
            Some(&json!(["shelf", "desk"]))
        );
    }

    #[test]
    fn debug_never_shows_the_key() {
        let c = LlmConfig::new("http://127.0.0.1:1/v1", "m").with_api_key("sk-secret-123");
        assert!(!format!("{c:?}").contains("sk-secret-123"));
        assert!(format!("{c:?}").contains("<redacted>"));
        assert_eq!(c.redact("echo sk-secret-123!"), "echo <redacted>!");
    }

    #[test]
    fn retry_after_is_parsed_without_panicking() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        let p = |v: &str| parse_retry_after(v, now);
        assert_eq!(p("5"), Some(Duration::from_secs(5)));
        assert_eq!(p(" 0.25 "), Some(Duration::from_millis(250)));
        assert_eq!(p("0"), Some(Duration::ZERO));
        // Huge waits saturate instead of panicking in Duration::from_secs_f64.
        let max = Duration::from_secs_f64(MAX_RETRY_AFTER_S);
        for huge in [
            "1e18",
            "1e20",
            "1e308",
            "99999999999999999999999999999",
            "18446744073709551616",
        ] {
            assert_eq!(p(huge), Some(max), "{huge}");
        }
        for bad in [
            "-1", "-1e20", "NaN", "nan", "inf", "-inf", "", "soon", "1s", "0x10", "1e", "--",
        ] {
            assert_eq!(p(bad), None, "{bad:?}");
        }
        assert_eq!(p(&"9".repeat(10_000)), None, "overlong values are ignored");
        // HTTP dates: the time until then, zero when past.
        let later = httpdate::fmt_http_date(now + Duration::from_secs(120));
        assert_eq!(p(&later), Some(Duration::from_secs(120)));
        assert_eq!(p("Sun, 06 Nov 1994 08:49:37 GMT"), Some(Duration::ZERO));
        assert_eq!(p("Sunday, 06-Nov-94 08:49:37 GMT"), Some(Duration::ZERO));
        assert_eq!(p("Sun Nov  6 08:49:37 1994"), Some(Duration::ZERO));
        assert!(
            p("Fri, 31 Dec 9999 23:59:59 GMT").is_some_and(|d| d > Duration::from_secs(1 << 30))
        );
        assert_eq!(p("Fri, 32 Dec 9999 23:59:59 GMT"), None);
    }

    #[test]
    fn a_reply_of_brackets_is_parsed_in_bounded_time() {
        for text in [
            "[".repeat(MAX_REPLY_BYTES),
            "{".repeat(MAX_REPLY_BYTES),
            "a [".repeat(MAX_REPLY_BYTES / 3),
            format!("[{}", "\"[1,".repeat(MAX_REPLY_BYTES / 4)),
        ] {
            let start = Instant::now();
            let r = parse_reply(&text);
            assert!(matches!(r, Err(ReasonError::LlmReply(_))));
            assert!(
                r.err().is_some_and(|e| e.to_string().len() < 400),
                "the message quotes an excerpt only"
            );
            // Unbounded, this took minutes; bounded it is milliseconds (seconds unoptimised).
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "{:?}",
                start.elapsed()
            );
        }
    }

    #[test]
    fn many_unknown_or_repeated_names_make_short_messages() {
        let q = query();
        let names: Vec<String> = (0..10_000).map(|i| format!("nope{i}")).collect();
        let list = name_list(&names);
        assert!(
            list.contains("\"nope4\"") && list.contains("9995 more"),
            "{list}"
        );
        assert!(!list.contains("nope5\""));
        let long = "x".repeat(1 << 16);
        assert!(name_list(&[long]).len() < 120);
        let mut warnings = Vec::new();
        let reply = serde_json::to_string(&vec!["desk"; 5000]).unwrap_or_default();
        let entries = parse_entries(&reply).unwrap_or_default();
        assert!(to_ranked(&q, &entries, &mut warnings).is_ok());
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(
            warnings[0].contains("\"desk\" more than once"),
            "{warnings:?}"
        );
    }

    #[test]
    fn seconds_are_checked() {
        assert_eq!(
            LlmConfig::checked_seconds(2.5),
            Ok(Duration::from_millis(2500))
        );
        assert_eq!(
            LlmConfig::checked_seconds(MAX_LLM_SECONDS),
            Ok(Duration::from_secs(3600))
        );
        for bad in [
            0.0,
            -1.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            3600.5,
            1e20,
        ] {
            let e = LlmConfig::checked_seconds(bad).expect_err("refused");
            assert!(e.contains("at most 3600"), "{e}");
        }
        let o = LlmOptions::from_secs(Some(1.0), None).unwrap_or_default();
        assert_eq!(o.request_timeout, Some(Duration::from_secs(1)));
        assert_eq!(o.total_budget, None);
        assert_eq!(
            LlmOptions::from_secs(Some(1.0), Some(-2.0))
                .err()
                .map(|e| e.0),
            Some(1)
        );
        assert_eq!(
            LlmOptions::from_secs(Some(f64::NAN), None)
                .err()
                .map(|e| e.0),
            Some(0)
        );
        let c = o.apply(LlmConfig::new("http://127.0.0.1:1/v1", "m"));
        assert_eq!(c.request_timeout, Duration::from_secs(1));
        assert_eq!(c.total_budget, Duration::from_secs(90));
    }

    #[test]
    fn reasoner_refuses_limits_out_of_range() {
        let base = || LlmConfig::new("http://127.0.0.1:1/v1", "m");
        assert!(LlmReasoner::new(base().with_request_timeout(Duration::from_secs(5))).is_ok());
        for c in [
            base().with_request_timeout(Duration::ZERO),
            base().with_total_budget(Duration::ZERO),
            base().with_total_budget(Duration::MAX),
            base().with_request_timeout(Duration::from_secs(100_000)),
        ] {
            let e = LlmReasoner::new(c).expect_err("refused");
            assert!(matches!(e, ReasonError::LlmConfig(_)), "{e}");
        }
        let mut c = base();
        c.temperature = f64::NAN;
        assert!(LlmReasoner::new(c).is_err());
    }

    #[test]
    fn prompt_is_short() {
        let p = build_prompt(&query());
        assert!(p.contains("- shelf: bookshelf"));
        assert!(p.len() + SYSTEM_PROMPT.len() < 800, "{p}");
    }
}

//! The LLM reasoner against an in-process fake OpenAI-compatible server on 127.0.0.1.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use spots_reason::{
    FallbackReasoner, LlmConfig, LlmReasoner, ObjectDesc, RankedReceptacle, Ranking, ReasonError,
    ReasonQuery, Reasoner, Receptacle,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

const KEY: &str = "sk-test-key-do-not-leak";

/// One scripted answer of the fake server.
#[derive(Clone)]
enum Answer {
    /// Status, extra headers, body.
    Http(u16, Vec<(&'static str, String)>, String),
    /// Wait, then answer.
    Slow(Duration, Box<Answer>),
    /// Status 200 and `n` bytes of `[` with no content-length, written in chunks until done
    /// or the client hangs up; then the connection closes.
    Stream(usize),
}

fn chat(content: &str, prompt_tokens: u64, completion_tokens: u64) -> Answer {
    let body = json!({
        "id": "x", "object": "chat.completion",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens, "total_tokens": prompt_tokens + completion_tokens}
    });
    Answer::Http(200, vec![], body.to_string())
}

fn status(code: u16) -> Answer {
    Answer::Http(
        code,
        vec![],
        json!({"error": {"message": format!("fake {code}")}}).to_string(),
    )
}

/// A received request: path, headers (lowercase names) and JSON body.
#[derive(Debug, Clone)]
struct Received {
    path: String,
    headers: Vec<(String, String)>,
    body: Value,
}

struct FakeServer {
    base_url: String,
    received: Arc<Mutex<Vec<Received>>>,
    _runtime: tokio::runtime::Runtime,
}

impl FakeServer {
    /// Serves `script` in order, one answer per request; past its end, 500s.
    fn start(script: Vec<Answer>) -> Self {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .expect("runtime");
        let listener = runtime
            .block_on(TcpListener::bind("127.0.0.1:0"))
            .expect("bind 127.0.0.1:0");
        let addr = listener.local_addr().expect("addr");
        let received = Arc::new(Mutex::new(Vec::new()));
        let script = Arc::new(Mutex::new(script.into_iter()));
        let rec = Arc::clone(&received);
        runtime.spawn(async move {
            // Bounded: a test makes a handful of requests at most.
            for _ in 0..64 {
                let Ok((mut sock, _)) = listener.accept().await else {
                    return;
                };
                let rec = Arc::clone(&rec);
                let script = Arc::clone(&script);
                tokio::spawn(async move {
                    // Keep-alive: serve requests on this connection until it closes.
                    loop {
                        let Some(req) = read_request(&mut sock).await else {
                            return;
                        };
                        rec.lock().expect("lock").push(req);
                        let answer = script
                            .lock()
                            .expect("lock")
                            .next()
                            .unwrap_or_else(|| status(500));
                        if write_answer(&mut sock, answer).await.is_err() {
                            return;
                        }
                    }
                });
            }
        });
        Self {
            base_url: format!("http://{addr}/v1"),
            received,
            _runtime: runtime,
        }
    }

    fn requests(&self) -> Vec<Received> {
        self.received.lock().expect("lock").clone()
    }
}

async fn read_request(sock: &mut tokio::net::TcpStream) -> Option<Received> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    let head_end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        let n = sock.read(&mut chunk).await.ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).to_string();
    let mut lines = head.split("\r\n");
    let request_line = lines.next()?;
    let path = request_line.split_whitespace().nth(1)?.to_owned();
    assert!(
        request_line.starts_with("POST "),
        "not a POST: {request_line}"
    );
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_lowercase(), v.trim().to_owned()))
        .collect();
    let len: usize = headers
        .iter()
        .find(|(k, _)| k == "content-length")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    let mut body = buf[head_end + 4..].to_vec();
    while body.len() < len {
        let n = sock.read(&mut chunk).await.ok()?;
        if n == 0 {
            return None;
        }
        body.extend_from_slice(&chunk[..n]);
    }
    let body = serde_json::from_slice(&body).unwrap_or(Value::Null);
    Some(Received {
        path,
        headers,
        body,
    })
}

async fn write_answer(sock: &mut tokio::net::TcpStream, answer: Answer) -> std::io::Result<()> {
    let mut answer = answer;
    while let Answer::Slow(d, inner) = answer {
        tokio::time::sleep(d).await;
        answer = *inner;
    }
    if let Answer::Stream(n) = answer {
        sock.write_all(
            b"HTTP/1.1 200 X\r\ncontent-type: application/json\r\nconnection: close\r\n\r\n",
        )
        .await?;
        let chunk = vec![b'['; 64 * 1024];
        let mut sent = 0;
        while sent < n {
            let k = chunk.len().min(n - sent);
            sock.write_all(&chunk[..k]).await?;
            sent += k;
        }
        sock.flush().await?;
        // Close, so the client sees the end of the body.
        return Err(std::io::Error::other("stream done"));
    }
    let Answer::Http(code, headers, body) = answer else {
        return Ok(());
    };
    let mut out = format!(
        "HTTP/1.1 {code} X\r\ncontent-type: application/json\r\ncontent-length: {}\r\n",
        body.len()
    );
    for (k, v) in headers {
        out.push_str(&format!("{k}: {v}\r\n"));
    }
    out.push_str("\r\n");
    out.push_str(&body);
    sock.write_all(out.as_bytes()).await?;
    sock.flush().await
}

fn query() -> ReasonQuery {
    ReasonQuery {
        id: None,
        target: ObjectDesc::new("book").with("genre", "novel"),
        receptacles: vec![
            Receptacle::new("lower", "shelf tier").holding(ObjectDesc::new("book")),
            Receptacle::new("upper", "shelf tier").holding(ObjectDesc::new("wine glass")),
        ],
        instruction: "put it with similar things".into(),
    }
}

fn config(server: &FakeServer) -> LlmConfig {
    let mut c = LlmConfig::new(&server.base_url, "fake-model").with_api_key(KEY);
    c.request_timeout = Duration::from_millis(400);
    c.total_budget = Duration::from_secs(5);
    c.backoff = Duration::from_millis(20);
    c.max_retries = 2;
    c
}

const GOOD: &str = r#"{"ranking":[{"name":"lower","score":0.9,"reason":"other books"},{"name":"upper","score":0.1,"reason":"glasses"}]}"#;

fn assert_request_shape(r: &Received) {
    assert_eq!(r.path, "/v1/chat/completions");
    let auth = r
        .headers
        .iter()
        .find(|(k, _)| k == "authorization")
        .map(|(_, v)| v.as_str());
    assert_eq!(auth, Some(format!("Bearer {KEY}").as_str()));
    assert_eq!(r.body["model"], "fake-model");
    let messages = r.body["messages"].as_array().expect("messages");
    assert_eq!(messages[0]["role"], "system");
    assert_eq!(messages[1]["role"], "user");
    let user = messages[1]["content"].as_str().expect("user content");
    assert!(user.contains("- lower: shelf tier; holds book"), "{user}");
    assert!(
        user.contains("Instruction: put it with similar things"),
        "{user}"
    );
    let rf = &r.body["response_format"];
    assert_eq!(rf["type"], "json_schema");
    assert_eq!(
        rf["json_schema"]["schema"]["properties"]["ranking"]["items"]["properties"]["name"]["enum"],
        json!(["lower", "upper"])
    );
    assert!(!rf.to_string().contains("$ref"), "schema must be flat");
}

fn assert_good(r: &Ranking) {
    let names: Vec<&str> = r.ranked.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["lower", "upper"]);
    assert_eq!(r.ranked[0].rationale, "other books");
    assert_eq!(r.reasoner, "llm:fake-model");
}

#[test]
fn good_reply_is_ranked_and_tokens_are_counted() {
    let server = FakeServer::start(vec![chat(GOOD, 120, 30)]);
    let llm = LlmReasoner::new(config(&server)).expect("reasoner");
    let r = llm.rank(&query()).expect("rank");
    assert_good(&r);
    assert_eq!((r.tokens.prompt, r.tokens.completion), (120, 30));
    assert_eq!(r.reply.as_deref(), Some(GOOD));
    assert!(
        r.prompt
            .as_deref()
            .is_some_and(|p| p.contains("Object: book (genre: novel)"))
    );
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    assert_request_shape(&reqs[0]);
}

#[test]
fn fenced_reply_with_trailing_text_is_parsed() {
    let reply = format!("Sure!\n```json\n{GOOD}\n```\nLet me know if you need more.");
    let server = FakeServer::start(vec![chat(&reply, 100, 40)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
}

#[test]
fn malformed_reply_is_asked_again_then_fails_clearly() {
    let server = FakeServer::start(vec![
        chat("The lower tier, obviously.", 100, 5),
        chat("Still no JSON, sorry.", 130, 5),
    ]);
    let err = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(matches!(err, ReasonError::LlmReply(_)), "{err}");
    assert!(err.to_string().contains("rejected twice"), "{err}");
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    // The second request carries the first reply and the complaint.
    let msgs = reqs[1].body["messages"].as_array().expect("messages");
    assert_eq!(msgs.len(), 4);
    assert_eq!(msgs[2]["role"], "assistant");
    assert!(
        msgs[3]["content"]
            .as_str()
            .is_some_and(|c| c.contains("lower, upper"))
    );
}

#[test]
fn hallucinated_name_is_rejected_and_the_second_answer_used() {
    let bad = r#"{"ranking":[{"name":"kitchen drawer","score":0.9,"reason":"?"},{"name":"lower","score":0.5,"reason":""}]}"#;
    let server = FakeServer::start(vec![chat(bad, 100, 20), chat(GOOD, 150, 30)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
    assert_eq!((r.tokens.prompt, r.tokens.completion), (250, 50));
    assert!(
        r.warnings.iter().any(|w| w.contains("kitchen drawer")),
        "{:?}",
        r.warnings
    );
    let complaint = server.requests()[1].body["messages"][3]["content"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    assert!(complaint.contains("\"kitchen drawer\""), "{complaint}");
}

#[test]
fn hallucinated_twice_is_a_clear_error() {
    let bad = r#"{"ranking":[{"name":"sofa","score":0.9,"reason":"?"}]}"#;
    let server = FakeServer::start(vec![chat(bad, 100, 20), chat(bad, 100, 20)]);
    let err = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    let msg = err.to_string();
    assert!(
        msg.contains("\"sofa\"") && msg.contains("not among the receptacles"),
        "{msg}"
    );
}

#[test]
fn slow_server_times_out_per_request_and_is_retried() {
    let server = FakeServer::start(vec![
        Answer::Slow(Duration::from_millis(1500), Box::new(chat(GOOD, 1, 1))),
        chat(GOOD, 100, 30),
    ]);
    let start = Instant::now();
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
    // One 400 ms timeout plus a short back-off, far less than the slow answer's 1.5 s.
    assert!(
        start.elapsed() < Duration::from_millis(1400),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(server.requests().len(), 2);
}

#[test]
fn total_budget_bounds_a_server_that_never_answers_in_time() {
    let slow = || Answer::Slow(Duration::from_secs(3), Box::new(chat(GOOD, 1, 1)));
    let server = FakeServer::start(vec![slow(), slow(), slow(), slow()]);
    let mut c = config(&server);
    c.request_timeout = Duration::from_millis(300);
    c.total_budget = Duration::from_millis(700);
    c.max_retries = 10;
    let start = Instant::now();
    let err = LlmReasoner::new(c)
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(matches!(err, ReasonError::LlmBudget { .. }), "{err}");
    assert!(
        start.elapsed() < Duration::from_millis(1500),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn too_many_requests_then_good_is_retried_with_retry_after() {
    let server = FakeServer::start(vec![
        Answer::Http(
            429,
            vec![("retry-after", "0.05".into())],
            json!({"error": "slow down"}).to_string(),
        ),
        chat(GOOD, 100, 30),
    ]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
    assert_eq!(server.requests().len(), 2);
}

#[test]
fn server_error_is_retried_then_reported_without_the_key() {
    let leak = Answer::Http(
        500,
        vec![],
        format!("internal error, your key {KEY} is fine"),
    );
    let server = FakeServer::start(vec![leak.clone(), leak.clone(), leak]);
    let llm = LlmReasoner::new(config(&server)).expect("reasoner");
    let err = llm.rank(&query()).expect_err("must fail");
    let msg = err.to_string();
    assert!(
        matches!(err, ReasonError::LlmTransport { attempts: 3, .. }),
        "{msg}"
    );
    assert!(msg.contains("500"), "{msg}");
    assert!(!msg.contains(KEY), "key leaked into the error: {msg}");
    assert!(!format!("{err:?}").contains(KEY));
    assert!(!format!("{llm:?}").contains(KEY));
    assert_eq!(server.requests().len(), 3);
}

#[test]
fn unauthorised_is_not_retried() {
    let server = FakeServer::start(vec![status(401), chat(GOOD, 1, 1)]);
    let err = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(err.to_string().contains("401"), "{err}");
    assert_eq!(server.requests().len(), 1);
}

#[test]
fn endpoint_without_json_schema_support_is_asked_without_it() {
    let server = FakeServer::start(vec![status(400), chat(GOOD, 90, 30)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
    let reqs = server.requests();
    assert!(reqs[0].body.get("response_format").is_some());
    assert!(reqs[1].body.get("response_format").is_none());
    assert!(r.warnings.iter().any(|w| w.contains("response_format")));
}

#[test]
fn connection_refused_is_retried_then_fails() {
    // Bind and drop a listener to get a port nothing listens on.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("port");
    let mut c = LlmConfig::new(format!("http://127.0.0.1:{port}/v1"), "m");
    c.backoff = Duration::from_millis(10);
    c.max_retries = 2;
    let err = LlmReasoner::new(c)
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(
        matches!(err, ReasonError::LlmTransport { attempts: 3, .. }),
        "{err}"
    );
}

/// A stand-in for the embedded reasoner, so this test needs no model.
struct Fixed;

impl Reasoner for Fixed {
    fn name(&self) -> &str {
        "fixed"
    }
    fn rank(&self, q: &ReasonQuery) -> Result<Ranking, ReasonError> {
        Ok(Ranking::new(
            "fixed",
            q.receptacles
                .iter()
                .map(|r| RankedReceptacle {
                    name: r.name.clone(),
                    score: 0.0,
                    rationale: String::new(),
                })
                .collect(),
        ))
    }
}

#[test]
fn failed_llm_falls_back_with_a_warning_unless_strict() {
    let server = FakeServer::start(vec![
        status(500),
        status(500),
        status(500),
        status(500),
        status(500),
        status(500),
    ]);
    let mut c = config(&server);
    c.max_retries = 0;
    let fallback = FallbackReasoner::new(
        Box::new(LlmReasoner::new(c.clone()).expect("reasoner")),
        Box::new(Fixed),
    );
    let r = fallback.rank(&query()).expect("fallback answers");
    assert_eq!(r.reasoner, "fixed");
    assert!(
        r.warnings[0].contains("llm:fake-model failed") && r.warnings[0].contains("fixed"),
        "{:?}",
        r.warnings
    );
    assert!(!r.warnings[0].contains(KEY));
    let strict = FallbackReasoner::new(
        Box::new(LlmReasoner::new(c).expect("reasoner")),
        Box::new(Fixed),
    )
    .strict(true);
    assert!(strict.rank(&query()).is_err());
}

#[test]
fn invalid_query_is_refused_before_any_request() {
    let server = FakeServer::start(vec![chat(GOOD, 1, 1)]);
    let mut q = query();
    q.receptacles[1].name = "lower".into();
    let err = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&q)
        .expect_err("must fail");
    assert!(err.to_string().contains("receptacles[1].name"), "{err}");
    assert!(server.requests().is_empty());
}

#[test]
fn rank_async_and_rank_inside_a_runtime_work() {
    let server = FakeServer::start(vec![chat(GOOD, 10, 5), chat(GOOD, 10, 5)]);
    let llm = LlmReasoner::new(config(&server)).expect("reasoner");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("rt");
    rt.block_on(async {
        let r = llm.rank_async(&query()).await.expect("async rank");
        assert_good(&r);
        // The blocking interface must not panic inside a runtime either.
        let r = llm.rank(&query()).expect("blocking rank in a runtime");
        assert_good(&r);
    });
}

#[test]
fn config_from_env_requires_a_model_and_hides_the_key() {
    // Only this test touches these variables.
    // SAFETY-free: std::env::set_var is unsafe in edition 2024, so read through a child process instead.
    let exe = std::env::current_exe().expect("exe");
    let out = std::process::Command::new(exe)
        .args(["--exact", "env_child", "--nocapture", "--include-ignored"])
        .env("SPOTS_ENV_CHILD", "1")
        .env("OPENAI_BASE_URL", "http://127.0.0.1:9/v1")
        .env("OPENAI_API_KEY", KEY)
        .env("SPOTS_LLM_MODEL", "child-model")
        .output()
        .expect("child");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("ENV-OK"), "{text}");
    assert!(!text.contains(KEY), "{text}");
}

/// Runs only as the child of the test above (it is ignored otherwise).
#[test]
#[ignore = "child process of config_from_env_requires_a_model_and_hides_the_key"]
fn env_child() {
    if std::env::var_os("SPOTS_ENV_CHILD").is_none() {
        return;
    }
    let c = LlmConfig::from_env().expect("from_env");
    assert_eq!(c.model, "child-model");
    assert_eq!(c.base_url, "http://127.0.0.1:9/v1");
    assert_eq!(c.api_key.as_deref(), Some(KEY));
    println!("ENV-OK {c:?}");
}

fn retry_after(value: &str) -> Answer {
    Answer::Http(
        429,
        vec![("retry-after", value.to_owned())],
        json!({"error": "slow down"}).to_string(),
    )
}

#[test]
fn huge_retry_after_ends_the_query_at_once_within_the_budget() {
    for value in [
        "1e20",
        "1e308",
        "99999999999999999999999999",
        "Fri, 31 Dec 9999 23:59:59 GMT",
    ] {
        let server = FakeServer::start(vec![retry_after(value), chat(GOOD, 1, 1)]);
        let mut c = config(&server);
        c.total_budget = Duration::from_secs(3);
        let start = Instant::now();
        let err = LlmReasoner::new(c.clone())
            .expect("reasoner")
            .rank(&query())
            .expect_err("must fail");
        assert!(
            matches!(err, ReasonError::LlmBudget { .. }),
            "{value}: {err}"
        );
        assert!(err.to_string().contains("Retry-After"), "{err}");
        assert!(
            start.elapsed() < Duration::from_secs(2),
            "{:?}",
            start.elapsed()
        );
        assert_eq!(server.requests().len(), 1, "no retry past the budget");
        // Non-strict: the fallback answers.
        let server = FakeServer::start(vec![retry_after(value)]);
        let fb = FallbackReasoner::new(
            Box::new(LlmReasoner::new(config(&server)).expect("reasoner")),
            Box::new(Fixed),
        );
        let r = fb.rank(&query()).expect("fallback answers");
        assert_eq!(r.reasoner, "fixed");
    }
}

#[test]
fn unusable_retry_after_values_fall_back_to_the_usual_back_off() {
    for value in [
        "-5",
        "NaN",
        "inf",
        "soon",
        "",
        "1e",
        "Fri, 32 Dec 2024 00:00:00 GMT",
    ] {
        let server = FakeServer::start(vec![retry_after(value), chat(GOOD, 1, 1)]);
        let r = LlmReasoner::new(config(&server))
            .expect("reasoner")
            .rank(&query())
            .unwrap_or_else(|e| panic!("{value:?}: {e}"));
        assert_good(&r);
        assert_eq!(server.requests().len(), 2);
    }
    // A date in the past means now.
    let server = FakeServer::start(vec![
        retry_after("Sun, 06 Nov 1994 08:49:37 GMT"),
        chat(GOOD, 1, 1),
    ]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
}

#[test]
fn oversized_reply_is_rejected_before_parsing() {
    // 10 MB of `[`, announced by content-length: refused without reading it.
    let big = "[".repeat(10 << 20);
    let server = FakeServer::start(vec![Answer::Http(200, vec![], big)]);
    let start = Instant::now();
    let err = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(matches!(err, ReasonError::LlmReply(_)), "{err}");
    assert!(
        err.to_string()
            .contains(&format!("cap of {} bytes", spots_reason::MAX_REPLY_BYTES)),
        "{err}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(3),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(
        server.requests().len(),
        1,
        "an oversized reply is not retried"
    );
}

#[test]
fn oversized_streamed_reply_is_cut_at_the_cap_without_reading_the_rest() {
    // 512 MiB with no content-length: reading it all (let alone parsing) would take far
    // longer than the bound, and the client stops at the cap.
    let mut c;
    let server = FakeServer::start(vec![Answer::Stream(512 << 20)]);
    c = config(&server);
    c.request_timeout = Duration::from_secs(20);
    c.total_budget = Duration::from_secs(30);
    let start = Instant::now();
    let err = LlmReasoner::new(c)
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(err.to_string().contains("cap of"), "{err}");
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn reply_just_under_the_cap_is_used() {
    let pad = "x".repeat(spots_reason::MAX_REPLY_BYTES - 2000);
    let reply = json!({"ranking": [
        {"name": "lower", "score": 0.9, "reason": pad},
        {"name": "upper", "score": 0.1, "reason": "glasses"}
    ]})
    .to_string();
    let server = FakeServer::start(vec![chat(&reply, 1, 1)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_eq!(r.ranked[0].name, "lower");
    assert_eq!(r.ranked[0].rationale.len(), pad.len());
}

#[test]
fn oversized_error_body_is_cut_and_retried() {
    let huge = format!("{KEY} {}", "e".repeat(3 << 20));
    let server = FakeServer::start(vec![Answer::Http(500, vec![], huge), chat(GOOD, 1, 1)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert_good(&r);
}

/// Every string of a ranking that came from the endpoint.
fn all_text(r: &Ranking) -> String {
    let mut t = format!("{r:?}");
    t.push_str(&serde_json::to_string(r).unwrap_or_default());
    t
}

#[test]
fn the_key_echoed_in_a_usable_reply_is_redacted_everywhere() {
    // In the model's names (one unknown, then rejected), in rationales, and spelt with JSON
    // escapes in the envelope and in the model's own JSON.
    let escaped_key: String = KEY
        .chars()
        .map(|c| format!("\\u{:04x}", c as u32))
        .collect();
    let named = json!({"ranking": [
        {"name": format!("{KEY} drawer"), "score": 0.9, "reason": "?"},
        {"name": "lower", "score": 0.5, "reason": ""}
    ]})
    .to_string();
    let good_with_key = format!(
        r#"{{"ranking":[{{"name":"lower","score":0.9,"reason":"books, says {KEY}"}},{{"name":"upper","score":0.1,"reason":"key {escaped_key}"}}]}}"#
    );
    let server = FakeServer::start(vec![chat(&named, 1, 1), chat(&good_with_key, 1, 1)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    let text = all_text(&r);
    assert!(!text.contains(KEY), "key leaked: {text}");
    assert!(
        r.ranked[0].rationale.contains("<redacted>"),
        "{:?}",
        r.ranked
    );
    assert!(
        r.ranked[1].rationale.contains("<redacted>"),
        "{:?}",
        r.ranked
    );
    assert!(
        r.warnings.iter().any(|w| w.contains("<redacted> drawer")),
        "{:?}",
        r.warnings
    );
    // The correction sent back to the endpoint carries the redacted text too.
    let second = server.requests()[1].body.to_string();
    assert!(!second.contains(KEY), "{second}");

    // The envelope spelling the key with escapes.
    let body = format!(
        r#"{{"choices":[{{"message":{{"content":"{{\"ranking\":[\"lower\",\"upper\"]}} -- {escaped_key}"}}}}]}}"#
    );
    let server = FakeServer::start(vec![Answer::Http(200, vec![], body)]);
    let r = LlmReasoner::new(config(&server))
        .expect("reasoner")
        .rank(&query())
        .expect("rank");
    assert!(!all_text(&r).contains(KEY), "{r:?}");
    assert!(
        r.reply.as_deref().is_some_and(|t| t.contains("<redacted>")),
        "{r:?}"
    );
}

#[test]
fn the_key_echoed_in_an_unusable_reply_is_redacted_from_errors_and_warnings() {
    let unusable = format!("I cannot answer, key {KEY}");
    let answers = [
        // Unusable content, twice.
        vec![chat(&unusable, 1, 1), chat(&unusable, 1, 1)],
        // Not JSON at all.
        vec![Answer::Http(200, vec![], unusable.clone())],
        // JSON without choices.
        vec![Answer::Http(
            200,
            vec![],
            json!({"note": unusable}).to_string(),
        )],
        // Unknown names, twice.
        vec![
            chat(&json!([format!("{KEY}")]).to_string(), 1, 1),
            chat(&json!([format!("the {KEY}")]).to_string(), 1, 1),
        ],
        // A 400 echoing it, then unusable.
        vec![
            Answer::Http(400, vec![], unusable.clone()),
            chat(&unusable, 1, 1),
            chat(&unusable, 1, 1),
        ],
    ];
    for script in answers {
        let server = FakeServer::start(script.clone());
        let err = LlmReasoner::new(config(&server))
            .expect("reasoner")
            .rank(&query())
            .expect_err("must fail");
        let msg = format!("{err} {err:?}");
        assert!(!msg.contains(KEY), "key leaked: {msg}");
        assert!(msg.contains("<redacted>"), "{msg}");
        let server = FakeServer::start(script);
        let r = FallbackReasoner::new(
            Box::new(LlmReasoner::new(config(&server)).expect("reasoner")),
            Box::new(Fixed),
        )
        .rank(&query())
        .expect("fallback");
        assert!(!all_text(&r).contains(KEY), "{r:?}");
        for req in server.requests().iter().skip(1) {
            // Only the header carries the key, never a message body.
            assert!(!req.body.to_string().contains(KEY), "{}", req.body);
        }
    }
}

#[test]
fn budget_and_timeout_builders_bound_the_query() {
    let slow = || Answer::Slow(Duration::from_secs(3), Box::new(chat(GOOD, 1, 1)));
    let server = FakeServer::start(vec![slow(), slow(), slow()]);
    let c = LlmConfig::new(&server.base_url, "fake-model")
        .with_request_timeout(Duration::from_millis(200))
        .with_total_budget(Duration::from_millis(600));
    assert_eq!(c.request_timeout, Duration::from_millis(200));
    let start = Instant::now();
    let err = LlmReasoner::new(c)
        .expect("reasoner")
        .rank(&query())
        .expect_err("must fail");
    assert!(matches!(err, ReasonError::LlmBudget { .. }), "{err}");
    assert!(
        start.elapsed() < Duration::from_millis(1500),
        "{:?}",
        start.elapsed()
    );
}

/// Runs this test binary's `env_report` child with `vars` set (and the LLM variables not
/// named cleared), and returns what it printed.
fn run_env_child(vars: &[(&str, &str)]) -> String {
    let exe = std::env::current_exe().expect("exe");
    let mut cmd = std::process::Command::new(exe);
    cmd.args(["--exact", "env_report", "--nocapture", "--include-ignored"])
        .env("SPOTS_ENV_CHILD", "1");
    for k in [
        "OPENAI_BASE_URL",
        "OPENAI_API_KEY",
        "SPOTS_LLM_MODEL",
        "SPOTS_LLM_TIMEOUT",
        "SPOTS_LLM_BUDGET",
    ] {
        cmd.env_remove(k);
    }
    cmd.envs(vars.iter().copied());
    let out = cmd.output().expect("child");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    text.lines()
        .find_map(|l| l.strip_prefix("REPORT "))
        .unwrap_or_else(|| panic!("no report: {text}"))
        .to_owned()
}

#[test]
fn timeout_and_budget_are_read_from_the_environment_and_checked() {
    let m = ("SPOTS_LLM_MODEL", "m");
    assert_eq!(run_env_child(&[m]), "ok 30 90");
    assert_eq!(
        run_env_child(&[m, ("SPOTS_LLM_TIMEOUT", "2.5"), ("SPOTS_LLM_BUDGET", " 7 ")]),
        "ok 2.5 7"
    );
    assert_eq!(run_env_child(&[m, ("SPOTS_LLM_BUDGET", "  ")]), "ok 30 90");
    for (var, value) in [
        ("SPOTS_LLM_TIMEOUT", "abc"),
        ("SPOTS_LLM_TIMEOUT", "NaN"),
        ("SPOTS_LLM_TIMEOUT", "0"),
        ("SPOTS_LLM_BUDGET", "-1"),
        ("SPOTS_LLM_BUDGET", "1e20"),
        ("SPOTS_LLM_BUDGET", "inf"),
        ("SPOTS_LLM_BUDGET", "3601"),
    ] {
        let r = run_env_child(&[m, (var, value)]);
        assert!(
            r.starts_with("err LLM configuration: ") && r.contains(var) && r.contains("3600"),
            "{var}={value}: {r}"
        );
    }
    let long = "9x".repeat(5000);
    let r = run_env_child(&[m, ("SPOTS_LLM_TIMEOUT", &long)]);
    assert!(r.len() < 300, "the value is cut in the message: {r}");
    assert!(run_env_child(&[]).contains("SPOTS_LLM_MODEL is not set"));
}

/// Runs only as the child of the test above (it is ignored otherwise).
#[test]
#[ignore = "child process of timeout_and_budget_are_read_from_the_environment_and_checked"]
fn env_report() {
    if std::env::var_os("SPOTS_ENV_CHILD").is_none() {
        return;
    }
    match LlmConfig::from_env() {
        Ok(c) => println!(
            "REPORT ok {} {}",
            c.request_timeout.as_secs_f64(),
            c.total_budget.as_secs_f64()
        ),
        Err(e) => println!("REPORT err {e}"),
    }
}

#[test]
fn two_step_prompt_summarises_once_then_places_and_reports_both_steps() {
    let summary = "lower: books\nupper: glassware";
    let server = FakeServer::start(vec![
        chat(summary, 30, 10),
        chat(GOOD, 50, 20),
        chat(GOOD, 52, 21),
    ]);
    let mut c = config(&server);
    c.summarize = true;
    let r = LlmReasoner::new(c).expect("reasoner");
    let first = r.rank(&query()).expect("ranks");
    assert_eq!(first.ranked[0].name, "lower");
    assert_eq!(first.tokens.prompt, 80);
    assert_eq!(first.tokens.completion, 30);
    let steps: Vec<(&str, u64, bool)> = first
        .steps
        .iter()
        .map(|s| (s.step.as_str(), s.tokens.total(), s.cached))
        .collect();
    assert_eq!(steps, [("summarize", 40, false), ("place", 70, false)]);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    // Step 1 asks for rules from the contents, without the ranking schema.
    let sys = reqs[0].body["messages"][0]["content"]
        .as_str()
        .expect("system");
    assert!(sys.contains("what kind of object belongs there"), "{sys}");
    let u1 = reqs[0].body["messages"][1]["content"]
        .as_str()
        .expect("user");
    assert!(u1.contains("- lower: shelf tier; holds book"), "{u1}");
    assert!(reqs[0].body.get("response_format").is_none());
    // Step 2 places the target with the rules in its prompt.
    let u2 = reqs[1].body["messages"][1]["content"]
        .as_str()
        .expect("user");
    assert!(
        u2.contains("Rules of this home") && u2.contains(summary),
        "{u2}"
    );
    assert!(u2.contains("Object: book (genre: novel)"), "{u2}");
    let prompt = first.prompt.as_deref().expect("prompt");
    assert!(
        prompt.contains("what kind of object belongs there")
            && prompt.contains("Rules of this home")
    );
    // The same receptacles again: the summary is reused, only the placement is asked.
    let again = r.rank(&query()).expect("ranks");
    assert_eq!(server.requests().len(), 3);
    let steps: Vec<(&str, u64, bool)> = again
        .steps
        .iter()
        .map(|s| (s.step.as_str(), s.tokens.total(), s.cached))
        .collect();
    assert_eq!(steps, [("summarize", 0, true), ("place", 73, false)]);
    // Without contents there is nothing to summarise: one request, no steps.
    let server = FakeServer::start(vec![chat(GOOD, 5, 5)]);
    let mut c = config(&server);
    c.summarize = true;
    let r = LlmReasoner::new(c).expect("reasoner");
    let mut q = query();
    for rec in &mut q.receptacles {
        rec.contents.clear();
    }
    let plain = r.rank(&q).expect("ranks");
    assert_eq!(server.requests().len(), 1);
    assert!(plain.steps.is_empty());
}

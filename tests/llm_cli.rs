//! `spots-cli verify --reasoner llm` and `spots-cli reason` end to end, against an in-process
//! fake OpenAI-compatible server on 127.0.0.1 (port 0).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Serves each scripted (status, body) once per request, records request bodies.
fn fake_server(script: Vec<(u16, String)>) -> (String, Arc<Mutex<Vec<String>>>) {
    fake_server_with_headers(
        script
            .into_iter()
            .map(|(status, body)| (status, String::new(), body))
            .collect(),
    )
}

/// As [`fake_server`], with extra header lines (each ending in `\r\n`) per answer.
fn fake_server_with_headers(
    script: Vec<(u16, String, String)>,
) -> (String, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind");
    let url = format!("http://{}/v1", listener.local_addr().expect("addr"));
    let seen = Arc::new(Mutex::new(Vec::new()));
    let seen2 = Arc::clone(&seen);
    std::thread::spawn(move || {
        for ((status, headers, body), stream) in script.into_iter().zip(listener.incoming()) {
            let Ok(mut s) = stream else { return };
            let mut r = BufReader::new(s.try_clone().expect("clone"));
            let mut len = 0usize;
            loop {
                let mut line = String::new();
                if r.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    len = v.trim().parse().unwrap_or(0);
                }
            }
            let mut req = vec![0; len];
            let _ = r.read_exact(&mut req);
            seen2
                .lock()
                .expect("lock")
                .push(String::from_utf8_lossy(&req).into_owned());
            let resp = format!(
                "HTTP/1.1 {status} X\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n{headers}\r\n{body}",
                body.len()
            );
            let _ = s.write_all(resp.as_bytes());
        }
    });
    (url, seen)
}

fn chat(content: &str) -> String {
    serde_json::json!({
        "id": "x", "object": "chat.completion", "model": "fake",
        "choices": [{"index": 0, "finish_reason": "stop",
                     "message": {"role": "assistant", "content": content}}],
        "usage": {"prompt_tokens": 321, "completion_tokens": 45, "total_tokens": 366}
    })
    .to_string()
}

fn verify_llm(url: &str, extra: &[&str]) -> (std::process::Output, Option<serde_json::Value>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.json");
    let o = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args([
            "verify",
            "assets/scenes/category_shelf.json",
            "--quiet",
            "--json",
        ])
        .arg(&out)
        .args(extra)
        .current_dir(root())
        .env("OPENAI_BASE_URL", url)
        .env("OPENAI_API_KEY", "sk-secret-test-key")
        .env("SPOTS_LLM_MODEL", "fake-model")
        .output()
        .expect("runs");
    let v = std::fs::read(&out)
        .ok()
        .map(|b| serde_json::from_slice(&b).expect("json"));
    (o, v)
}

#[test]
fn verify_with_llm_records_prompt_reply_and_tokens() {
    let reply = r#"{"ranking": [{"name": "middle_tier", "score": 0.9, "reason": "red like the drinks"},
        {"name": "bottom_tier", "score": 0.3, "reason": "fruit"}, {"name": "top_tier", "score": 0.1, "reason": "glass"}]}"#;
    let (url, seen) = fake_server(vec![(200, chat(reply))]);
    let (o, v) = verify_llm(&url, &["--reasoner", "llm-strict"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = v.expect("output written");
    let r = &v["reasoning"];
    assert_eq!(r["chosen"], "middle_tier");
    assert!(r["reasoner"].as_str().expect("name").starts_with("llm"));
    assert_eq!(r["tokens"], serde_json::json!([321, 45]));
    assert!(r["prompt"].as_str().expect("prompt").contains("strawberry"));
    assert!(r["reply"].as_str().expect("reply").contains("middle_tier"));
    let req = &seen.lock().expect("lock")[0];
    assert!(
        req.contains("fake-model") && req.contains("response_format"),
        "{req}"
    );
    let all = format!(
        "{}{}{v}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!all.contains("sk-secret-test-key"), "the API key leaked");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("chose \"middle_tier\""), "{stdout}");
}

#[test]
fn failing_llm_falls_back_to_embedded_with_a_warning() {
    let script = (0..8)
        .map(|_| (500, "{\"error\": \"boom\"}".to_owned()))
        .collect();
    let (url, _) = fake_server(script);
    let (o, v) = verify_llm(&url, &["--reasoner", "llm"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = v.expect("output written");
    assert_eq!(v["reasoning"]["chosen"], "middle_tier");
    let warnings = v["reasoning"]["warnings"].as_array().expect("warnings");
    assert!(!warnings.is_empty(), "the fallback is visible");
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning"));
}

#[test]
fn strict_llm_failure_is_a_runtime_error() {
    let script = (0..8).map(|_| (500, "{}".to_owned())).collect();
    let (url, _) = fake_server(script);
    let (o, v) = verify_llm(&url, &["--reasoner", "llm-strict"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(v.is_none(), "no output on failure");
}

#[test]
fn reason_answers_queries_in_order() {
    let o = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args(["reason", "assets/queries/category_shelf_color.json"])
        .current_dir(root())
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["ranked"].as_array().expect("ranked").len() >= 2);

    let dir = tempfile::tempdir().expect("tempdir");
    let q: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("assets/queries/category_shelf_color.json"))
            .expect("q"),
    )
    .expect("json");
    let arr = dir.path().join("many.json");
    std::fs::write(&arr, serde_json::json!([q, q]).to_string()).expect("write");
    let o = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args(["reason", arr.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v.as_array().expect("array").len(), 2);
    assert_eq!(v[0], v[1], "deterministic");

    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{"target": {"label": "x"}, "receptacles": [], "instruction": ""}"#,
    )
    .expect("write");
    let o = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args(["reason", bad.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const KEY: &str = "sk-secret-test-key";

/// `spots-cli ARGS` in the checkout with the fake endpoint's variables (the key included),
/// `unset` removed from the environment.
fn cli(url: &str, args: &[&str], unset: &[&str]) -> (std::process::Output, std::time::Duration) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_spots-cli"));
    cmd.args(args)
        .current_dir(root())
        .env("OPENAI_BASE_URL", url)
        .env("OPENAI_API_KEY", KEY)
        .env("SPOTS_LLM_MODEL", "fake-model")
        .env_remove("SPOTS_LLM_TIMEOUT")
        .env_remove("SPOTS_LLM_BUDGET");
    for k in unset {
        cmd.env_remove(k);
    }
    let start = std::time::Instant::now();
    let o = cmd.output().expect("runs");
    (o, start.elapsed())
}

fn text(o: &std::process::Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `verify` of the category shelf with `extra`, writing `--json` and `--record` into a fresh
/// folder; returns the output, the JSON text and the MCAP bytes (empty when not written).
fn verify_outputs(
    url: &str,
    extra: &[&str],
    unset: &[&str],
) -> (std::process::Output, String, Vec<u8>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("out.json");
    let mcap = dir.path().join("run.mcap");
    let mut args = vec![
        "verify",
        "assets/scenes/category_shelf.json",
        "--quiet",
        "--json",
        json.to_str().expect("utf-8"),
        "--record",
        mcap.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    let (o, _) = cli(url, &args, unset);
    let j = std::fs::read_to_string(&json).unwrap_or_default();
    let m = std::fs::read(&mcap).unwrap_or_default();
    (o, j, m)
}

fn contains(haystack: &[u8], needle: &str) -> bool {
    haystack
        .windows(needle.len())
        .any(|w| w == needle.as_bytes())
}

#[test]
fn retry_after_1e20_falls_back_or_fails_cleanly_within_the_budget() {
    let script = || {
        (0..8)
            .map(|_| (429, "retry-after: 1e20\r\n".to_owned(), "{}".to_owned()))
            .collect()
    };
    // Non-strict: falls back to the embedded reasoner (this used to panic, exit 101).
    let (url, _) = fake_server_with_headers(script());
    let (o, j, _) = verify_outputs(&url, &["--reasoner", "llm", "--llm-budget", "2"], &[]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("warning") && err.contains("Retry-After"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_str(&j).expect("json written");
    assert_eq!(v["reasoning"]["reasoner"], "embedded");
    // Strict: a clean runtime error, at once (the wait is past the budget).
    let (url, seen) = fake_server_with_headers(script());
    let (o, took) = cli(
        &url,
        &[
            "verify",
            "assets/scenes/category_shelf.json",
            "--quiet",
            "--reasoner",
            "llm-strict",
            "--llm-budget",
            "2",
        ],
        &[],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("budget of 2.0 s") && err.contains("Retry-After"),
        "{err}"
    );
    assert!(took < std::time::Duration::from_secs(30), "{took:?}");
    assert_eq!(
        seen.lock().expect("lock").len(),
        1,
        "no retry past the budget"
    );
    // `reason` too.
    let (url, _) = fake_server_with_headers(script());
    let (o, _) = cli(
        &url,
        &[
            "reason",
            "assets/queries/category_shelf_color.json",
            "--reasoner",
            "llm-strict",
            "--llm-budget",
            "2",
        ],
        &[],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let (url, _) = fake_server_with_headers(script());
    let (o, _) = cli(
        &url,
        &[
            "reason",
            "assets/queries/category_shelf_color.json",
            "--reasoner",
            "llm",
        ],
        &[],
    );
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("\"embedded\""), "{out}");
}

#[test]
fn missing_model_falls_back_unless_strict() {
    // Nothing listens: the LLM must not even be tried.
    let url = "http://127.0.0.1:9/v1";
    let unset = ["SPOTS_LLM_MODEL"];
    let (o, j, _) = verify_outputs(url, &["--reasoner", "llm"], &unset);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("warning") && err.contains("SPOTS_LLM_MODEL"),
        "{err}"
    );
    let v: serde_json::Value = serde_json::from_str(&j).expect("json written");
    assert_eq!(v["reasoning"]["chosen"], "middle_tier");
    assert_eq!(v["reasoning"]["reasoner"], "embedded");
    let w = v["reasoning"]["warnings"].to_string();
    assert!(w.contains("SPOTS_LLM_MODEL is not set"), "{w}");

    let (o, _) = cli(
        url,
        &[
            "verify",
            "assets/scenes/category_shelf.json",
            "--quiet",
            "--reasoner",
            "llm-strict",
        ],
        &unset,
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("SPOTS_LLM_MODEL"), "{err}");

    let q = "assets/queries/category_shelf_color.json";
    let (o, _) = cli(url, &["reason", q, "--reasoner", "llm"], &unset);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("SPOTS_LLM_MODEL is not set"), "{out}");
    let (o, _) = cli(url, &["reason", q, "--reasoner", "llm-strict"], &unset);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);

    // An invalid SPOTS_LLM_BUDGET is a configuration error like a missing model.
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_spots-cli"));
    let o = cmd
        .args(["reason", q, "--reasoner", "llm-strict"])
        .current_dir(root())
        .env("OPENAI_BASE_URL", url)
        .env("SPOTS_LLM_MODEL", "m")
        .env("SPOTS_LLM_BUDGET", "nan")
        .output()
        .expect("runs");
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("SPOTS_LLM_BUDGET"), "{err}");
}

#[test]
fn bad_llm_limits_are_bad_input_naming_the_flag() {
    let url = "http://127.0.0.1:9/v1";
    for (flag, value) in [
        ("--llm-timeout", "-1"),
        ("--llm-timeout", "0"),
        ("--llm-timeout", "nan"),
        ("--llm-budget", "inf"),
        ("--llm-budget", "1e20"),
        ("--llm-budget", "3601"),
        ("--llm-budget", "abc"),
    ] {
        for cmd in ["verify", "reason"] {
            let file = if cmd == "verify" {
                "assets/scenes/category_shelf.json"
            } else {
                "assets/queries/category_shelf_color.json"
            };
            let (o, _) = cli(url, &[cmd, file, "--reasoner", "llm", flag, value], &[]);
            let (_, err) = text(&o);
            assert_eq!(o.status.code(), Some(2), "{cmd} {flag} {value}: {err}");
            assert!(err.contains(flag), "{cmd} {flag} {value}: {err}");
        }
    }
}

#[test]
fn a_reply_past_the_byte_cap_falls_back_quickly() {
    let (url, _) = fake_server(vec![(200, "[".repeat(10 << 20))]);
    let (o, took) = cli(
        &url,
        &[
            "verify",
            "assets/scenes/category_shelf.json",
            "--quiet",
            "--reasoner",
            "llm",
        ],
        &[],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("cap of 1048576 bytes"), "{err}");
    assert!(took < std::time::Duration::from_secs(30), "{took:?}");
}

#[test]
fn the_key_echoed_by_the_endpoint_never_leaks() {
    let unusable = chat(&format!("I cannot answer, key {KEY}"));
    // An unusable reply, twice: the fallback's warning quotes it.
    let (url, _) = fake_server(vec![(200, unusable.clone()), (200, unusable.clone())]);
    let (o, j, m) = verify_outputs(&url, &["--reasoner", "llm"], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for (what, t) in [("stdout", &out), ("stderr", &err), ("--json", &j)] {
        assert!(!t.contains(KEY), "the key leaked into {what}: {t}");
    }
    assert!(!contains(&m, KEY), "the key leaked into the MCAP recording");
    assert!(err.contains("<redacted>"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&j).expect("json");
    assert!(
        v["reasoning"]["warnings"]
            .to_string()
            .contains("<redacted>")
    );
    assert!(
        contains(&m, "<redacted>"),
        "the warning is recorded, redacted"
    );

    // Used replies: a receptacle name with the key (rejected), then rationales with it.
    let named = chat(&format!(r#"{{"ranking": ["{KEY}", "middle_tier"]}}"#));
    let good = chat(&format!(
        r#"{{"ranking": [{{"name": "middle_tier", "score": 0.9, "reason": "red, {KEY}"}},
            {{"name": "bottom_tier", "score": 0.3, "reason": "x"}}, {{"name": "top_tier", "score": 0.1, "reason": "y"}}]}}"#
    ));
    let (url, _) = fake_server(vec![(200, named.clone()), (200, good.clone())]);
    let (o, j, m) = verify_outputs(&url, &["--reasoner", "llm-strict"], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for (what, t) in [("stdout", &out), ("stderr", &err), ("--json", &j)] {
        assert!(!t.contains(KEY), "the key leaked into {what}: {t}");
    }
    assert!(!contains(&m, KEY), "the key leaked into the MCAP recording");
    assert!(out.contains("red, <redacted>"), "{out}");
    let v: serde_json::Value = serde_json::from_str(&j).expect("json");
    assert_eq!(v["reasoning"]["chosen"], "middle_tier");
    assert!(v["reasoning"]["reply"].to_string().contains("<redacted>"));

    // `reason`'s stdout, for an unusable reply (non-strict) and for used ones.
    let q = "assets/queries/category_shelf_color.json";
    let (url, _) = fake_server(vec![(200, unusable.clone()), (200, unusable)]);
    let (o, _) = cli(&url, &["reason", q, "--reasoner", "llm"], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!out.contains(KEY) && !err.contains(KEY), "{out}{err}");
    assert!(out.contains("<redacted>"), "{out}");
    let (url, _) = fake_server(vec![(200, named), (200, good)]);
    let (o, _) = cli(&url, &["reason", q, "--reasoner", "llm-strict"], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!out.contains(KEY) && !err.contains(KEY), "{out}{err}");
    assert!(out.contains("red, <redacted>"), "{out}");

    // A strict failure's error message.
    let bad_name = chat(&format!(r#"["{KEY}"]"#));
    let (url, _) = fake_server(vec![(200, bad_name.clone()), (200, bad_name)]);
    let (o, _) = cli(&url, &["reason", q, "--reasoner", "llm-strict"], &[]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!out.contains(KEY) && !err.contains(KEY), "{out}{err}");
    assert!(err.contains("<redacted>"), "{err}");
}

/// `spots-cli serve` with the fake endpoint's variables; returns the child, its base URL and
/// everything it writes to standard error (collected by a thread).
fn serve_llm(url: &str, record: &Path) -> (std::process::Child, String, Arc<Mutex<String>>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spots-cli"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--assets",
            "assets",
            "--record",
        ])
        .arg(record)
        .current_dir(root())
        .env("OPENAI_BASE_URL", url)
        .env("OPENAI_API_KEY", KEY)
        .env("SPOTS_LLM_MODEL", "fake-model")
        .env("SPOTS_LOG", "debug")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("serve starts");
    let err = child.stderr.take().expect("stderr");
    let log = Arc::new(Mutex::new(String::new()));
    let (tx, rx) = std::sync::mpsc::channel();
    let log2 = Arc::clone(&log);
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            if let Some(a) = line.strip_prefix("listening on ") {
                let _ = tx.send(a.to_owned());
            }
            let mut l = log2.lock().expect("lock");
            l.push_str(&line);
            l.push('\n');
        }
    });
    let base = rx
        .recv_timeout(std::time::Duration::from_secs(30))
        .expect("the server says where it listens");
    (child, base, log)
}

#[test]
fn serve_never_leaks_the_key() {
    let good = chat(&format!(
        r#"{{"ranking": [{{"name": "middle_tier", "score": 0.9, "reason": "red, {KEY}"}},
            {{"name": "bottom_tier", "score": 0.3, "reason": "x"}}, {{"name": "top_tier", "score": 0.1, "reason": "y"}}]}}"#
    ));
    // The proposal, then a re-ranking.
    let (url, _) = fake_server(vec![(200, good.clone()), (200, good)]);
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut child, base, log) = serve_llm(&url, dir.path());
    let scene: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("assets/scenes/category_shelf.json")).expect("scene"),
    )
    .expect("json");
    let c = spots_client::Client::new(&base).expect("client");
    let opts = spots_client::ProposalOptions {
        reasoner: Some("llm-strict".to_owned()),
        ..Default::default()
    };
    let id = c.propose(&scene, &opts).expect("propose");
    let st = c
        .wait_done(&id, std::time::Duration::from_secs(120))
        .expect("done");
    let again = c.instruct(&id, "sort by colour").expect("re-rank");
    let choice = c.choose(&id, 0).expect("choose");
    let record = dir.path().join(format!("{id}.mcap"));
    let t0 = std::time::Instant::now();
    while !std::fs::read(&record).is_ok_and(|b| contains(&b, "/choice")) {
        assert!(t0.elapsed().as_secs() < 30, "no recording with the choice");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SIGTERM: a clean shutdown, its log complete.
    #[allow(unsafe_code)]
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let status = child.wait().expect("exits");
    assert!(
        status.success(),
        "{status:?}: {}",
        log.lock().expect("lock")
    );
    let states = serde_json::to_string(&(&st, &again, &choice)).expect("json");
    assert!(
        states.contains("<redacted>"),
        "the reasoner's reply is in the state, redacted"
    );
    assert!(
        !states.contains(KEY),
        "the key leaked into an answer: {states}"
    );
    let log = log.lock().expect("lock").clone();
    assert!(log.contains("chosen"), "{log}");
    assert!(!log.contains(KEY), "the key leaked into the log: {log}");
    let mcap = std::fs::read(&record).expect("recording");
    assert!(!contains(&mcap, KEY), "the key leaked into the recording");
}

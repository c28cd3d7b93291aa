//! The operator station's request guard and what it tells a robot (issue #28): no other
//! web page may write, only this server's `Host` names are answered, tokens as browsers and
//! proxies send them, unguessable ids, a proposal without a stable pose answers 410, a busy
//! server is asked again, and every error is JSON.

mod common;

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};
use spots_client::{Client, ClientError, Status};
use spots_serve::Config;

fn h(k: &'static str, v: &str) -> (&'static str, String) {
    (k, v.to_owned())
}

fn choice_body() -> Vec<u8> {
    br#"{"index": 0}"#.to_vec()
}

#[test]
fn cross_site_and_text_plain_writes_are_refused() {
    let s = Server::start(config());
    let (c, id, _) = done_box(&s);
    let path = format!("/v1/proposals/{id}/choice");
    let host = s.base.trim_start_matches("http://").to_owned();
    // What a page on another origin can send without a preflight: text/plain.
    let (code, _, b) = s.raw_with(
        "POST",
        &path,
        &[
            h("content-type", "text/plain"),
            h("origin", "http://evil.example"),
        ],
        Some(choice_body()),
    );
    assert_eq!(code, 403, "{b}");
    assert_eq!(b["error"]["code"], "forbidden");
    // Same origin, but text/plain: 415.
    let own = format!("http://{host}");
    let (code, _, b) = s.raw_with(
        "POST",
        &path,
        &[h("content-type", "text/plain"), h("origin", &own)],
        Some(choice_body()),
    );
    assert_eq!(code, 415, "{b}");
    assert_eq!(b["error"]["code"], "unsupported_media_type");
    // No content type at all, from a client that is not a browser: 415 too.
    let (code, _, _) = s.raw_with("POST", &path, &[], Some(choice_body()));
    assert_eq!(code, 415);
    // JSON from another origin, another port of this host, or a sandboxed page: 403.
    for origin in [
        "http://evil.example",
        "http://127.0.0.1:1",
        "http://localhost:1",
        "null",
    ] {
        let (code, _, b) = s.raw_with(
            "POST",
            &path,
            &[h("content-type", "application/json"), h("origin", origin)],
            Some(choice_body()),
        );
        assert_eq!(code, 403, "{origin}: {b}");
    }
    // Sec-Fetch-Site without an Origin (a browser's GET or DELETE).
    for site in ["cross-site", "same-site"] {
        let (code, _, _) = s.raw_with(
            "DELETE",
            &format!("/v1/proposals/{id}"),
            &[h("sec-fetch-site", site)],
            None,
        );
        assert_eq!(code, 403, "{site}");
    }
    // None of it chose or deleted anything.
    let st = c.state(&id).expect("state");
    assert!(st.choice.is_none());
    assert_eq!(st.status, Status::Done);
    // The page itself (same origin, JSON) and a robot's client (no Origin) still work.
    let (code, _, b) = s.raw_with(
        "POST",
        &path,
        &[
            h("content-type", "application/json; charset=utf-8"),
            h("origin", &own),
            h("sec-fetch-site", "same-origin"),
        ],
        Some(choice_body()),
    );
    assert_eq!(code, 200, "{b}");
    assert_eq!(
        c.state(&id).expect("state").choice.expect("chosen").index,
        Some(0)
    );
}

#[test]
fn only_this_servers_host_names_are_answered() {
    let s = Server::start(Config {
        allowed_hosts: vec!["spots.lab.example".to_owned()],
        ..config()
    });
    let port = s.base.rsplit(':').next().expect("port").to_owned();
    for (host, want) in [
        (format!("127.0.0.1:{port}"), 200),
        (format!("localhost:{port}"), 200),
        ("spots.lab.example".to_owned(), 200),
        ("SPOTS.lab.example:443".to_owned(), 200),
        (format!("rebound.evil.example:{port}"), 421),
        (format!("10.1.2.3:{port}"), 421),
    ] {
        for path in ["/v1/health", "/"] {
            let (code, _, b) = s.raw_with("GET", path, &[h("host", &host)], None);
            assert_eq!(code, want, "{host} {path}: {b}");
            if want == 421 {
                assert_eq!(b["error"]["code"], "wrong_host");
            }
        }
    }
    // A page served under an allowed name (behind a proxy) may write.
    let (_, id, _) = done_box(&s);
    let (code, _, b) = s.raw_with(
        "POST",
        &format!("/v1/proposals/{id}/choice"),
        &[
            h("host", "spots.lab.example"),
            h("origin", "https://spots.lab.example"),
            h("content-type", "application/json"),
        ],
        Some(choice_body()),
    );
    assert_eq!(code, 200, "{b}");
    // Names are checked at start.
    let bad = Config {
        allowed_hosts: vec!["http://spots.lab".to_owned()],
        ..config()
    };
    assert_eq!(bad.check().expect_err("scheme").flag, "--allowed-host");
}

#[test]
fn tokens_work_encoded_in_any_scheme_case_and_401_says_bearer() {
    let token = "abc~def-123.x_y";
    let s = Server::start(Config {
        token: Some(token.to_owned()),
        ..config()
    });
    let (code, headers, b) = s.raw_with("GET", "/v1/health", &[], None);
    assert_eq!(code, 401, "{b}");
    assert!(
        headers["www-authenticate"]
            .to_str()
            .expect("text")
            .starts_with("Bearer"),
        "{headers:?}"
    );
    for auth in [
        format!("Bearer {token}"),
        format!("bearer {token}"),
        format!("BEARER {token}"),
    ] {
        let (code, _, b) = s.raw_with("GET", "/v1/health", &[h("authorization", &auth)], None);
        assert_eq!(code, 200, "{auth}: {b}");
    }
    // As the page's EventSource sends it: `~` percent-encoded.
    for q in ["abc%7Edef-123.x_y", "abc~def-123.x_y"] {
        let (code, _, b) = s.raw_with("GET", &format!("/v1/health?access_token={q}"), &[], None);
        assert_eq!(code, 200, "{q}: {b}");
    }
    let (code, _, _) = s.raw_with("GET", "/v1/health?access_token=abc%7Edef", &[], None);
    assert_eq!(code, 401);
}

#[test]
fn proposal_ids_are_128_random_bits() {
    let s = Server::start(config());
    let c = s.client();
    let ids: Vec<String> = (0..3)
        .map(|_| {
            c.propose(&scene("tests/scenes/box_on_plane.json"), &no_reasoner())
                .expect("propose")
        })
        .collect();
    for id in &ids {
        assert_eq!(id.len(), 33, "{id}");
        assert!(
            id.starts_with('p') && id[1..].chars().all(|c| c.is_ascii_hexdigit()),
            "{id}"
        );
    }
    assert!(ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2]);
    // Nothing sequential is found.
    for guess in ["p1", "p2", "p3"] {
        let (code, _, _) = s.raw("GET", &format!("/v1/proposals/{guess}"), None, None);
        assert_eq!(code, 404);
    }
}

#[test]
fn a_proposal_without_a_stable_pose_answers_the_robot_410_with_its_ends() {
    let s = Server::start(config());
    let c = s.client();
    // The floor tilted past any friction angle the scene could have: every candidate slides.
    let sc = tilt_floor(scene("tests/scenes/box_on_plane.json"), 60.0);
    let id = c.propose(&sc, &no_reasoner()).expect("propose");
    let st = c.wait_done(&id, Duration::from_secs(60)).expect("done");
    let result = st.result.expect("result");
    assert_eq!(
        result["candidates"].as_array().map(Vec::len),
        Some(0),
        "{result}"
    );
    let (code, _, b) = s.raw(
        "GET",
        &format!("/v1/proposals/{id}/choice?wait=5"),
        None,
        None,
    );
    assert_eq!(code, 410, "{b}");
    assert_eq!(b["error"]["code"], "no_stable_pose");
    let ends = b["error"]["ends"].as_object().expect("ends");
    let counted: u64 = ends.values().filter_map(Value::as_u64).sum();
    assert_eq!(Some(counted), result["stats"]["tested"].as_u64(), "{b}");
    // The client says so at once, not after its timeout.
    let t0 = Instant::now();
    match c.wait_for_choice(&id, Duration::from_secs(20)) {
        Err(ClientError::NoStablePose { ends, message }) => {
            assert!(!ends.is_empty() && message.contains(&id), "{message}");
        }
        other => panic!("expected NoStablePose, got {other:?}"),
    }
    assert!(t0.elapsed() < Duration::from_secs(5));
}

/// `sc` with its floor (the first object, a box) turned `deg` degrees about x
/// (quaternion `[w, x, y, z]`).
fn tilt_floor(mut sc: Value, deg: f64) -> Value {
    let half = deg.to_radians() / 2.0;
    sc["objects"][0]["pose"]["quaternion"] = json!([half.cos(), half.sin(), 0.0, 0.0]);
    sc
}

#[test]
fn tested_candidates_are_paged_and_bounded() {
    let s = Server::start(config());
    let (c, id, st) = done_box(&s);
    let total = st.result.as_ref().expect("result")["stats"]["tested"]
        .as_u64()
        .expect("count") as usize;
    let mut items = Vec::new();
    let mut offset = 0;
    while offset < total {
        let page = c.tested(&id, offset, 2).expect("page");
        assert_eq!(
            (page.total, page.offset, page.revision),
            (total, offset, st.revision)
        );
        assert!(!page.items.is_empty() && page.items.len() <= 2);
        offset += page.items.len();
        items.extend(page.items);
    }
    assert_eq!(items.len(), total);
    for (k, t) in items.iter().enumerate() {
        assert_eq!(t["index"].as_u64(), Some(k as u64));
    }
    for bad in ["limit=0", "limit=5001", "limit=x", "what=1"] {
        let (code, _, b) = s.raw(
            "GET",
            &format!("/v1/proposals/{id}/tested?{bad}"),
            None,
            None,
        );
        assert_eq!(code, 400, "{bad}: {b}");
    }
    let past = c.tested(&id, total + 10, 5).expect("past the end");
    assert!(past.items.is_empty());
}

#[test]
fn every_error_is_json_404_and_405_included() {
    let s = Server::start(config());
    for (method, path, want) in [
        ("GET", "/v1/no-such-endpoint", 404),
        ("PUT", "/v1/health", 405),
        ("DELETE", "/v1/proposals", 405),
        ("GET", "/no-such-page-file.js", 404),
        ("POST", "/", 405),
    ] {
        let body = (method == "POST").then(|| b"{}".to_vec());
        let (code, _, b) = s.raw(method, path, body, None);
        assert_eq!(code, want, "{method} {path}: {b}");
        assert!(b["error"]["code"].is_string(), "{method} {path}: {b}");
    }
}

/// Writes `head` on a raw connection and returns what the server answers before it closes
/// (or `timeout` passes).
fn raw_exchange(base: &str, head: &str, timeout: Duration) -> (String, Duration) {
    let addr = base.trim_start_matches("http://");
    let mut sock = std::net::TcpStream::connect(addr).expect("connect");
    sock.set_read_timeout(Some(timeout)).expect("timeout");
    sock.write_all(head.as_bytes()).expect("write");
    let t0 = Instant::now();
    let mut out = Vec::new();
    let _ = sock.read_to_end(&mut out);
    (String::from_utf8_lossy(&out).into_owned(), t0.elapsed())
}

#[test]
fn slow_and_oversized_requests_are_cut_off() {
    let s = Server::start(Config {
        header_timeout: Duration::from_millis(500),
        body_timeout: Duration::from_millis(500),
        ..config()
    });
    let host = s.base.trim_start_matches("http://").to_owned();
    // Headers that never end: the connection is closed after the header timeout.
    let (_, took) = raw_exchange(
        &s.base,
        &format!("GET /v1/health HTTP/1.1\r\nHost: {host}\r\nX-Slow: "),
        Duration::from_secs(10),
    );
    assert!(took < Duration::from_secs(5), "{took:?}");
    // A Content-Length past --max-body: 413 before any of the body is sent.
    let (answer, took) = raw_exchange(
        &s.base,
        &format!(
            "POST /v1/proposals HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n\
             Content-Length: 1000000000\r\nConnection: close\r\n\r\n"
        ),
        Duration::from_secs(10),
    );
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");
    assert!(took < Duration::from_secs(2), "{took:?}");
    // A body that stops half-way: refused after the body timeout, not held open.
    let (answer, took) = raw_exchange(
        &s.base,
        &format!(
            "POST /v1/proposals HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n\
             Content-Length: 100\r\nConnection: close\r\n\r\n{{\"scene\": "
        ),
        Duration::from_secs(10),
    );
    assert!(took < Duration::from_secs(5), "{took:?}: {answer}");
    assert!(!answer.starts_with("HTTP/1.1 2"), "{answer}");
}

/// A fake server on 127.0.0.1 that answers the first `busy` long polls with 429 and then
/// with a choice.
fn busy_then_choice(busy: usize) -> (String, std::thread::JoinHandle<usize>) {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let base = format!("http://{}", l.local_addr().expect("addr"));
    let t = std::thread::spawn(move || {
        let choice = json!({
            "source": "candidate", "index": 0, "position": [0.0, 0.0, 0.1],
            "quaternion": [1.0, 0.0, 0.0, 0.0], "quaternion_order": "wxyz",
            "quaternion_xyzw": [0.0, 0.0, 0.0, 1.0], "stability": 1.0,
            "receptacle": null, "chosen_ms": 0
        })
        .to_string();
        let busy_body = r#"{"error": {"code": "busy", "message": "busy"}}"#;
        for k in 0..=busy {
            let (mut sock, _) = l.accept().expect("accept");
            let mut buf = [0u8; 4096];
            let _ = sock.read(&mut buf);
            let (status, extra, body) = if k < busy {
                ("429 Too Many Requests", "Retry-After: 1\r\n", busy_body)
            } else {
                ("200 OK", "", choice.as_str())
            };
            let _ = write!(
                sock,
                "HTTP/1.1 {status}\r\n{extra}Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
                body.len()
            );
        }
        busy + 1
    });
    (base, t)
}

#[test]
fn wait_for_choice_asks_again_after_a_429() {
    let (base, server) = busy_then_choice(2);
    let c = Client::new(&base).expect("client");
    let t0 = Instant::now();
    let choice = c
        .wait_for_choice("p0", Duration::from_secs(20))
        .expect("a choice after two 429s");
    assert_eq!(choice.index, Some(0));
    assert_eq!(server.join().expect("server"), 3);
    // It waited the Retry-After each time.
    assert!(t0.elapsed() >= Duration::from_secs(2), "{:?}", t0.elapsed());
    // Within its timeout: a server that stays busy is a timeout, not a hang.
    let (base, _server) = busy_then_choice(100);
    let c = Client::new(&base).expect("client");
    let t0 = Instant::now();
    match c.wait_for_choice("p0", Duration::from_secs(2)) {
        Err(ClientError::Timeout(_)) => {}
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(t0.elapsed() < Duration::from_secs(6));
}

#[test]
fn bodies_and_their_parts_are_json_objects_only() {
    let s = Server::start(config());
    let (_, id, _) = done_box(&s);
    let sc = scene("tests/scenes/box_on_plane.json");
    for (path, body, field) in [
        (
            "/v1/proposals".to_owned(),
            json!({"scene": sc, "options": [null, null]}),
            "options",
        ),
        ("/v1/proposals".to_owned(), json!([sc, {}]), "(body)"),
        (
            format!("/v1/proposals/{id}/choice"),
            json!({"pose": [[0.0, 0.0, 0.1], [1.0, 0.0, 0.0, 0.0]]}),
            "pose",
        ),
        (
            format!("/v1/proposals/{id}/instruction"),
            json!(["sort by colour"]),
            "(body)",
        ),
    ] {
        let (code, _, b) = s.raw("POST", &path, Some(body.to_string().into_bytes()), None);
        assert_eq!(code, 400, "{path} {body}: {b}");
        assert_eq!(b["error"]["field"], field, "{path}: {b}");
    }
}

#[test]
fn no_page_may_frame_the_station_and_connections_are_bounded() {
    let s = Server::start(Config {
        body_timeout: Duration::from_millis(500),
        ..config()
    });
    for path in ["/", "/v1/health"] {
        let (_, headers, _) = s.raw("GET", path, None, None);
        assert_eq!(headers["x-frame-options"], "DENY", "{path}");
        assert_eq!(
            headers["content-security-policy"], "frame-ancestors 'none'",
            "{path}"
        );
    }
    // A body dribbled a byte at a time: the whole body has its timeout, not each chunk.
    let addr = s.base.trim_start_matches("http://").to_owned();
    let mut sock = std::net::TcpStream::connect(&addr).expect("connect");
    sock.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let head = format!(
        "POST /v1/proposals HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: 20\r\nConnection: close\r\n\r\n"
    );
    sock.write_all(head.as_bytes()).expect("write");
    let t0 = Instant::now();
    for _ in 0..8 {
        std::thread::sleep(Duration::from_millis(200));
        if sock.write_all(b" ").is_err() {
            break;
        }
    }
    let mut answer = String::new();
    let _ = sock.read_to_string(&mut answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(t0.elapsed() < Duration::from_secs(3), "{:?}", t0.elapsed());
    // One peer holds at most MAX_CONNECTIONS_PER_PEER connections: the next is closed.
    let held: Vec<_> = (0..spots_serve::limits::MAX_CONNECTIONS_PER_PEER)
        .map(|_| std::net::TcpStream::connect(&addr).expect("connect"))
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let (answer, _) = raw_exchange(
        &s.base,
        &format!("GET /v1/health HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"),
        Duration::from_secs(5),
    );
    assert!(answer.is_empty(), "{answer}");
    drop(held);
    std::thread::sleep(Duration::from_millis(300));
    let (code, _, _) = s.raw("GET", "/v1/health", None, None);
    assert_eq!(code, 200);
}

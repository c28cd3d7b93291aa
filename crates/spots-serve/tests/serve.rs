//! In-process tests of every endpoint of the operator station, its errors and its limits,
//! through the real HTTP stack on 127.0.0.1 and the Rust client (spots-client).

mod common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};
use spots_client::{Client, ClientError, ProposalOptions, Status};
use spots_serve::Config;

#[test]
fn propose_wait_choose_round_trip() {
    let s = Server::start(config());
    let (c, id, st) = done_box(&s);
    assert_eq!(st.status, Status::Done);
    let result = st.result.expect("result");
    let cands = result["candidates"].as_array().expect("candidates").clone();
    assert!(!cands.is_empty());
    assert!(
        st.progress.simulated >= 1 && st.progress.candidates >= 1,
        "{:?}",
        st.progress
    );
    // The result is what `verify --json` gives, without `tested`, which is paged.
    for k in ["candidates", "stats", "params", "spots_version"] {
        assert!(result.get(k).is_some(), "{k}");
    }
    assert!(result.get("tested").is_none());
    // Geometry: the floor and the block's parts.
    let (code, _, g) = s.raw("GET", &format!("/v1/proposals/{id}/geometry"), None, None);
    assert_eq!(code, 200);
    assert_eq!(g["bodies"][0]["kind"], "fixed");
    assert!(
        !g["target"]["parts"][0]["triangles"]
            .as_array()
            .expect("tris")
            .is_empty()
    );
    // The robot waits; the operator chooses candidate 1; the robot gets exactly it.
    let waiter = waiting_robot(&s, &id);
    std::thread::sleep(Duration::from_millis(200));
    // An index chosen from a list the state has moved past is refused.
    let stale =
        serde_json::to_vec(&json!({"index": 1, "revision": st.revision + 1000})).expect("json");
    let (code, _, b) = s.raw(
        "POST",
        &format!("/v1/proposals/{id}/choice"),
        Some(stale),
        None,
    );
    assert_eq!(code, 409, "{b}");
    let chosen = c.choose(&id, 1).expect("choose");
    let got = waiter.join().expect("join").expect("choice");
    assert_eq!(got, chosen);
    assert_eq!(got.index, Some(1));
    let want: Vec<f64> = cands[1]["position"]
        .as_array()
        .expect("pos")
        .iter()
        .map(|v| v.as_f64().expect("f64"))
        .collect();
    assert_eq!(got.position.to_vec(), want);
    let q = got.quaternion;
    assert_eq!(got.quaternion_xyzw, [q[1], q[2], q[3], q[0]]);
    assert_eq!(got.quaternion_order, "wxyz");
    // Chosen once.
    let (status, code, _, _) = server_error(c.choose(&id, 0).expect_err("second choice"));
    assert_eq!((status, code.as_str()), (409, "conflict"));
    // A long poll after the choice answers at once.
    let again = c
        .wait_for_choice(&id, Duration::from_secs(1))
        .expect("again");
    assert_eq!(again, chosen);
}

#[test]
fn long_poll_times_out_with_204_and_bounds_its_wait() {
    let s = Server::start(config());
    let c = s.client();
    let id = c
        .propose(&scene("tests/scenes/box_on_plane.json"), &no_reasoner())
        .expect("propose");
    let (code, _, _) = s.raw(
        "GET",
        &format!("/v1/proposals/{id}/choice?wait=0.2"),
        None,
        None,
    );
    assert_eq!(code, 204);
    let (code, _, body) = s.raw(
        "GET",
        &format!("/v1/proposals/{id}/choice?wait=301"),
        None,
        None,
    );
    assert_eq!(code, 400, "{body}");
    assert_eq!(body["error"]["field"], "wait");
    let (code, _, _) = s.raw(
        "GET",
        &format!("/v1/proposals/{id}/choice?wait=nan"),
        None,
        None,
    );
    assert_eq!(code, 400);
    assert!(matches!(
        c.wait_for_choice(&id, Duration::from_millis(300)),
        Err(ClientError::Timeout(_))
    ));
}

#[test]
fn bad_scenes_and_options_name_the_field() {
    let s = Server::start(config());
    let c = s.client();
    let mut bad = scene("tests/scenes/box_on_plane.json");
    bad["objects"][0]["geometry"]["size"] = json!([2.0, -2.0, 0.1]);
    let (status, code, field, message) =
        server_error(c.propose(&bad, &no_reasoner()).expect_err("negative size"));
    assert_eq!((status, code.as_str()), (400, "bad_input"));
    assert_eq!(
        field.as_deref(),
        Some("scene.objects[0].geometry.size[1]"),
        "{message}"
    );
    let ok = scene("tests/scenes/box_on_plane.json");
    for (opts, want) in [
        (json!({"backend": "bullet"}), "options.backend"),
        (json!({"samples": 0}), "options.samples"),
        (json!({"reasoner": "oracle"}), "options.reasoner"),
        (json!({"seeed": 1}), "options.seeed"),
        (json!({"seed": "one"}), "options.seed"),
        (json!({"scene_dir": "../tests"}), "options.scene_dir"),
        (json!({"scene_dir": "no-such-folder"}), "options.scene_dir"),
    ] {
        let body = serde_json::to_vec(&json!({"scene": ok, "options": opts})).expect("json");
        let (code, _, b) = s.raw("POST", "/v1/proposals", Some(body), None);
        assert_eq!(code, 400, "{opts}: {b}");
        assert_eq!(b["error"]["field"], want, "{b}");
    }
    for body in [&b"{not json"[..], b"[]", b"{}"] {
        let (code, _, b) = s.raw("POST", "/v1/proposals", Some(body.to_vec()), None);
        assert_eq!(code, 400, "{b}");
        assert_eq!(b["error"]["code"], "bad_input");
    }
    // Nothing was stored.
    let (_, _, list) = s.raw("GET", "/v1/proposals", None, None);
    assert_eq!(list["proposals"].as_array().expect("list").len(), 0);
}

#[test]
fn unknown_proposals_and_endpoints_are_404() {
    let s = Server::start(config());
    for (m, p) in [
        ("GET", "/v1/proposals/p999"),
        ("GET", "/v1/proposals/p999/geometry"),
        ("GET", "/v1/proposals/p999/choice?wait=0"),
        ("DELETE", "/v1/proposals/p999"),
        ("GET", "/v1/nothing"),
    ] {
        let (code, _, b) = s.raw(m, p, None, None);
        assert_eq!(code, 404, "{m} {p}: {b}");
        assert_eq!(b["error"]["code"], "not_found");
    }
}

#[test]
fn a_token_is_required_when_set() {
    let s = Server::start(Config {
        token: Some("s3cret-token".to_owned()),
        ..config()
    });
    let (code, _, b) = s.raw("GET", "/v1/health", None, None);
    assert_eq!(code, 401, "{b}");
    assert_eq!(b["error"]["code"], "unauthorized");
    let (code, _, _) = s.raw("GET", "/v1/health", None, Some("wrong-token"));
    assert_eq!(code, 401);
    let (code, _, _) = s.raw("GET", "/v1/health", None, Some("s3cret-token"));
    assert_eq!(code, 200);
    let (code, _, _) = s.raw("GET", "/v1/health?access_token=s3cret-token", None, None);
    assert_eq!(code, 200);
    // The page itself holds no data and loads without it.
    let (code, _, _) = s.raw("GET", "/", None, None);
    assert_eq!(code, 200);
    let c = s.client().with_token("s3cret-token");
    assert_eq!(c.health().expect("health").status, "ok");
}

#[test]
fn off_loopback_needs_a_token_and_limits_are_bounded() {
    let mut c = Config {
        addr: "0.0.0.0:8088".parse().expect("addr"),
        ..Config::default()
    };
    assert_eq!(c.check().expect_err("no token").flag, "--addr");
    c.token = Some("long-enough-token".to_owned());
    assert!(c.check().is_ok());
    for (k, bad) in [
        (
            "--max-body",
            Config {
                max_body: 10,
                ..Config::default()
            },
        ),
        (
            "--max-body",
            Config {
                max_body: 1 << 40,
                ..Config::default()
            },
        ),
        (
            "--workers",
            Config {
                workers: 0,
                ..Config::default()
            },
        ),
        (
            "--queue",
            Config {
                queue: 5000,
                ..Config::default()
            },
        ),
        (
            "--keep",
            Config {
                keep: 2,
                queue: 16,
                ..Config::default()
            },
        ),
        (
            "--token",
            Config {
                token: Some("short".to_owned()),
                ..Config::default()
            },
        ),
        (
            "--foxglove",
            Config {
                foxglove: Some("0.0.0.0:8765".parse().expect("a")),
                ..Config::default()
            },
        ),
        (
            "--assets",
            Config {
                assets: Some(PathBuf::from("/nonexistent/dir")),
                ..Config::default()
            },
        ),
    ] {
        assert_eq!(bad.check().expect_err(k).flag, k);
    }
}

#[test]
fn bodies_over_the_limit_are_413() {
    let s = Server::start(Config {
        max_body: 2048,
        ..config()
    });
    let big = serde_json::to_vec(&json!({"scene": {"version": 1, "pad": "x".repeat(4096)}}))
        .expect("json");
    let (code, _, b) = s.raw("POST", "/v1/proposals", Some(big), None);
    assert_eq!(code, 413, "{b}");
    assert_eq!(b["error"]["code"], "too_large");
}

fn wait_status(c: &Client, id: &str, want: Status) {
    let t0 = Instant::now();
    while c.state(id).expect("state").status != want {
        assert!(t0.elapsed() < Duration::from_secs(60), "never {want:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A query that runs for a second or more on two threads.
fn slow() -> (Value, ProposalOptions) {
    (
        scene("assets/scenes/dish_rack_large.json"),
        ProposalOptions {
            exhaustive: Some(true),
            reasoner: Some("none".to_owned()),
            // Its mesh is `../meshes/plate.obj`, from assets/scenes.
            scene_dir: Some("scenes".to_owned()),
            ..ProposalOptions::default()
        },
    )
}

#[test]
fn a_full_queue_is_429_with_retry_after_and_cancel_stops_work() {
    let s = Server::start(Config {
        workers: 1,
        queue: 1,
        keep: 4,
        ..config()
    });
    let c = s.client();
    let (sc, opts) = slow();
    let first = c.propose(&sc, &opts).expect("first");
    wait_status(&c, &first, Status::Running);
    let second = c.propose(&sc, &opts).expect("second (queued)");
    assert_eq!(c.state(&second).expect("state").status, Status::Queued);
    let body = serde_json::to_vec(&json!({"scene": sc, "options": opts})).expect("json");
    let (code, headers, b) = s.raw("POST", "/v1/proposals", Some(body), None);
    assert_eq!(code, 429, "{b}");
    assert_eq!(b["error"]["code"], "busy");
    let retry: u64 = headers["retry-after"]
        .to_str()
        .expect("ascii")
        .parse()
        .expect("secs");
    assert!((1..=60).contains(&retry));
    // Cancel both: the running one stops within one rollout per worker.
    let t0 = Instant::now();
    c.cancel(&first).expect("cancel first");
    c.cancel(&second).expect("cancel second");
    while c.health().expect("health").running > 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "cancel did not stop the work"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let stopped = t0.elapsed();
    assert!(stopped < Duration::from_secs(5), "{stopped:?}");
    let (code, _, _) = s.raw("GET", &format!("/v1/proposals/{first}"), None, None);
    assert_eq!(code, 404);
    // The queue has room again.
    let next = c
        .propose(&scene("tests/scenes/box_on_plane.json"), &no_reasoner())
        .expect("next");
    c.wait_done(&next, Duration::from_secs(60)).expect("done");
}

#[test]
fn a_waiting_robot_hears_of_a_cancel_as_410() {
    let s = Server::start(config());
    let c = s.client();
    let (sc, opts) = slow();
    let id = c.propose(&sc, &opts).expect("propose");
    let waiter = waiting_robot(&s, &id);
    std::thread::sleep(Duration::from_millis(300));
    c.cancel(&id).expect("cancel");
    let (status, code, _, _) = server_error(waiter.join().expect("join").expect_err("gone"));
    assert!(
        matches!((status, code.as_str()), (410, "gone") | (404, "not_found")),
        "{status} {code}"
    );
}

#[test]
fn nudged_poses_are_simulated_before_they_are_accepted() {
    let s = Server::start(config());
    let (c, id, st) = done_box(&s);
    let r = st.result.expect("result");
    let p0: Vec<f64> = r["candidates"][0]["position"]
        .as_array()
        .expect("p")
        .iter()
        .map(|v| v.as_f64().expect("f"))
        .collect();
    // Sunk 3 cm into the floor: interpenetrating, refused.
    let e = c
        .choose_pose(&id, [p0[0], p0[1], p0[2] - 0.03], [1.0, 0.0, 0.0, 0.0])
        .expect_err("sunk");
    let (status, code, _, message) = server_error(e);
    assert_eq!((status, code.as_str()), (422, "rejected"), "{message}");
    assert!(message.contains("interpenetrates"), "{message}");
    // 3 cm in the air: the robot would drop it, refused.
    let (status, _, _, message) = server_error(
        c.choose_pose(&id, [p0[0], p0[1], p0[2] + 0.03], [1.0, 0.0, 0.0, 0.0])
            .expect_err("floating"),
    );
    assert_eq!(status, 422, "{message}");
    assert!(message.contains("floats"), "{message}");
    // Beside the floor: nothing below it.
    let (status, _, _, message) = server_error(
        c.choose_pose(&id, [5.0, 5.0, 0.06], [1.0, 0.0, 0.0, 0.0])
            .expect_err("no support"),
    );
    assert_eq!(status, 422, "{message}");
    assert!(message.contains("nothing is below"), "{message}");
    // Balanced on an edge (45 degrees about x): it falls over, refused.
    let h = std::f64::consts::FRAC_PI_8.cos();
    let k = std::f64::consts::FRAC_PI_8.sin();
    let e = c
        .choose_pose(&id, [0.1, 0.1, 0.0708], [h, k, 0.0, 0.0])
        .expect_err("on its edge");
    let (status, _, _, message) = server_error(e);
    assert_eq!(status, 422, "{message}");
    // Not a unit quaternion: bad input.
    let (status, _, field, _) = server_error(
        c.choose_pose(&id, [0.1, 0.1, 0.06], [2.0, 0.0, 0.0, 0.0])
            .expect_err("norm"),
    );
    assert_eq!((status, field.as_deref()), (400, Some("pose.quaternion")));
    // Flat, a little to the side of candidate 0: accepted, at exactly that pose.
    let want = [p0[0] + 0.05, p0[1], p0[2]];
    let ch = c
        .choose_pose(&id, want, [1.0, 0.0, 0.0, 0.0])
        .expect("flat is stable");
    assert_eq!(ch.position, want);
    assert_eq!(ch.source, spots_client::ChoiceSource::Pose);
    assert!(ch.stability > 0.0);
}

#[test]
fn an_instruction_reranks_without_resimulating() {
    let s = Server::start(config());
    let c = s.client();
    let id = c
        .propose(
            &scene("assets/scenes/category_shelf.json"),
            &ProposalOptions::default(),
        )
        .expect("propose");
    let before = c.wait_done(&id, Duration::from_secs(120)).expect("done");
    let r0 = before.result.expect("result");
    let chosen0 = r0["reasoning"]["chosen"]
        .as_str()
        .expect("chosen")
        .to_owned();
    let steps0 = r0["stats"]["steps"].clone();
    // Other criteria until the choice moves.
    let labels = [
        "sort by shape",
        "strawberries go on the top tier",
        "strawberries go on the bottom tier",
    ];
    let mut moved = None;
    for l in &labels {
        let after = c.instruct(&id, l).expect("instruct");
        let r = after.result.expect("result");
        assert_eq!(
            r["stats"]["steps"], steps0,
            "re-ranking must not re-simulate"
        );
        assert_eq!(after.instruction, *l);
        assert!(after.revision > before.revision);
        if r["reasoning"]["chosen"] != chosen0 {
            moved = Some(r);
            break;
        }
    }
    assert!(
        moved.is_some(),
        "no instruction moved the choice from {chosen0} ({labels:?})"
    );
    c.choose(&id, 0).expect("choose");
    let (status, code, _, _) =
        server_error(c.instruct(&id, "sort by colour").expect_err("after choice"));
    assert_eq!((status, code.as_str()), (409, "conflict"));
}

#[test]
fn files_only_inside_assets() {
    let s = Server::start(config());
    let c = s.client();
    let mut sc = scene("tests/scenes/box_on_plane.json");
    for (path, why) in [("../Cargo.toml.obj", "out of"), ("/etc/passwd.obj", "")] {
        sc["target"]["geometry"] = json!({"type": "mesh", "file": path});
        let (status, _, field, message) =
            server_error(c.propose(&sc, &no_reasoner()).expect_err(path));
        assert_eq!(status, 400, "{message}");
        assert_eq!(
            field.as_deref(),
            Some("scene.target.geometry.file"),
            "{message}"
        );
        assert!(message.contains(why), "{message}");
        assert!(
            !message.contains(&*repo().canonicalize().expect("c").to_string_lossy()),
            "{message}"
        );
    }
    // The shipped rack names `../meshes/plate.obj`: refused from --assets itself, fine
    // from its own folder.
    let rack = scene("assets/scenes/dish_rack_small.json");
    let (status, _, _, message) =
        server_error(c.propose(&rack, &no_reasoner()).expect_err("from assets/"));
    assert_eq!(status, 400, "{message}");
    let opts = ProposalOptions {
        scene_dir: Some("scenes".to_owned()),
        ..no_reasoner()
    };
    c.propose(&rack, &opts).expect("from assets/scenes");
    // Without --assets, no file at all; inline meshes are fine.
    let s = Server::start(Config {
        assets: None,
        ..config()
    });
    let c = s.client();
    sc["target"]["geometry"] = json!({"type": "mesh", "file": "meshes/plate.obj"});
    let (status, _, _, message) =
        server_error(c.propose(&sc, &no_reasoner()).expect_err("no files"));
    assert_eq!(status, 400);
    assert!(message.contains("inline"), "{message}");
    sc["target"]["geometry"] = json!({
        "type": "mesh",
        "vertices": [[0,0,0],[0.1,0,0],[0,0.1,0],[0.1,0.1,0],[0,0,0.05],[0.1,0,0.05],[0,0.1,0.05],[0.1,0.1,0.05]],
        "faces": [[0,2,1],[1,2,3],[4,5,6],[5,7,6],[0,1,5],[0,5,4],[2,6,7],[2,7,3],[0,4,6],[0,6,2],[1,3,7],[1,7,5]]
    });
    let id = c.propose(&sc, &no_reasoner()).expect("inline mesh");
    c.wait_done(&id, Duration::from_secs(60)).expect("done");
}

#[test]
fn events_stream_states_and_the_list_shows_proposals() {
    let s = Server::start(config());
    let (_, id, _) = done_box(&s);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("rt");
    let text = rt.block_on(async {
        let mut resp = reqwest::get(format!("{}/v1/proposals/{id}/events", s.base))
            .await
            .expect("sse");
        assert_eq!(resp.headers()["content-type"], "text/event-stream");
        let mut got = String::new();
        while !got.contains("\n\n") {
            let chunk = tokio::time::timeout(Duration::from_secs(10), resp.chunk())
                .await
                .expect("in time")
                .expect("chunk")
                .expect("some");
            got.push_str(&String::from_utf8_lossy(&chunk));
        }
        got
    });
    assert!(text.starts_with("event: state\ndata: "), "{text}");
    let data = text.trim_start_matches("event: state\ndata: ").trim();
    let st: spots_client::ProposalState = serde_json::from_str(data).expect("a state");
    assert_eq!(st.status, Status::Done);
    let (_, _, list) = s.raw("GET", "/v1/proposals", None, None);
    assert_eq!(list["proposals"][0]["id"], id.as_str());
    assert_eq!(list["proposals"][0]["target"], "wooden block");
}

#[test]
fn the_record_dir_gets_each_proposal_with_its_choice() {
    let dir = tempfile::tempdir().expect("tmp");
    let s = Server::start(Config {
        record: Some(dir.path().to_path_buf()),
        ..config()
    });
    let (c, id, _) = done_box(&s);
    c.choose(&id, 0).expect("choose");
    let path = dir.path().join(format!("{id}.mcap"));
    let t0 = Instant::now();
    loop {
        if let Ok(b) = std::fs::read(&path)
            && b.windows(7).any(|w| w == b"/choice")
        {
            assert!(b.windows(8).any(|w| w == b"/rollout"));
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no recording with the choice"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn the_openapi_description_is_the_docs_copy() {
    let text = spots_serve::openapi::json();
    let doc: Value = serde_json::from_str(&text).expect("json");
    assert_eq!(
        doc["openapi"].as_str().map(|v| v.starts_with("3.1")),
        Some(true)
    );
    for p in [
        "/v1/proposals",
        "/v1/proposals/{id}/choice",
        "/v1/proposals/{id}/instruction",
    ] {
        assert!(doc["paths"].get(p).is_some(), "{p}");
    }
    let file = repo().join("docs/openapi.json");
    if std::env::var_os("SPOTS_BLESS").is_some() {
        std::fs::write(&file, format!("{text}\n")).expect("bless");
    }
    let kept = std::fs::read_to_string(&file).expect("docs/openapi.json (SPOTS_BLESS=1 writes it)");
    assert!(
        kept.trim_end() == text.trim_end(),
        "docs/openapi.json is stale: SPOTS_BLESS=1 cargo test --release -p spots-serve --test serve openapi"
    );
}

#[test]
fn foxglove_sees_finished_proposals_live() {
    use futures_util::StreamExt;
    use tokio_tungstenite::tungstenite::client::IntoClientRequest;
    // A free port for the Foxglove server (the API's is chosen by the listener).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("free port")
        .port();
    let s = Server::start(Config {
        foxglove: Some(format!("127.0.0.1:{port}").parse().expect("addr")),
        ..config()
    });
    done_box(&s);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("rt");
    let topics = rt.block_on(async {
        let mut req = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .expect("request");
        req.headers_mut().insert(
            "sec-websocket-protocol",
            "foxglove.sdk.v1".parse().expect("header"),
        );
        let (mut ws, _) = tokio_tungstenite::connect_async(req)
            .await
            .expect("connect");
        let mut topics = Vec::new();
        while !topics.iter().any(|t: &String| t == "/result") {
            let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
                .await
                .expect("a message in time")
                .expect("open")
                .expect("message");
            if let Ok(text) = msg.to_text()
                && let Ok(v) = serde_json::from_str::<Value>(text)
                && v["op"] == "advertise"
            {
                for ch in v["channels"].as_array().into_iter().flatten() {
                    topics.extend(ch["topic"].as_str().map(str::to_owned));
                }
            }
        }
        topics
    });
    for t in ["/scene", "/candidates", "/rollouts", "/result"] {
        assert!(
            topics.iter().any(|x| x == t),
            "{t} not advertised: {topics:?}"
        );
    }
}

#[test]
fn shutdown_ends_streams_and_long_polls_at_once() {
    let s = Server::start(config());
    let (_, id, _) = done_box(&s);
    // A page's event stream and a robot's 300 s long poll, both open.
    let base = s.base.clone();
    let id2 = id.clone();
    let poll = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("rt");
        rt.block_on(async {
            let sse = reqwest::get(format!("{base}/v1/proposals/{id2}/events"))
                .await
                .expect("sse");
            let lp = reqwest::get(format!("{base}/v1/proposals/{id2}/choice?wait=300")).await;
            (
                sse.status().as_u16(),
                lp.map(|r| r.status().as_u16()).unwrap_or(0),
            )
        })
    });
    std::thread::sleep(Duration::from_millis(500));
    let t0 = Instant::now();
    drop(s);
    let stopped = t0.elapsed();
    assert!(
        stopped < Duration::from_secs(10),
        "shutdown took {stopped:?}"
    );
    let (sse, lp) = poll.join().expect("join");
    assert_eq!(sse, 200);
    assert!(lp == 204 || lp == 0, "{lp}");
}

#[test]
fn the_page_serves_its_notices() {
    let s = Server::start(config());
    let (code, headers, body) = s.raw("GET", "/licenses", None, None);
    assert_eq!(code, 200);
    assert!(
        headers["content-type"]
            .to_str()
            .expect("text")
            .starts_with("text/plain"),
        "{headers:?}"
    );
    let text = body.as_str().expect("text");
    for want in [
        "Apache License, Version 2.0",
        "three 0.",
        "Housekeep",
        "all-MiniLM-L6-v2",
    ] {
        assert!(text.contains(want), "{want} is not in /licenses");
    }
    assert_eq!(text, spots_serve::NOTICE);
}

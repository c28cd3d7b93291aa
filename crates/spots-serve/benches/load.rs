//! Load benchmark of the operator station (a bench command, not a timed test):
//! `cargo bench -p spots-serve --bench load`.
//!
//! `SPOTS_LOAD_CLIENTS` robots (default 32) at once each propose a small scene
//! (tests/scenes/box_on_plane.json, no reasoner), wait for its result, and long-poll for the
//! operator's choice; a scripted operator chooses candidate `k mod n` of robot `k`'s as soon
//! as it is done, so a choice delivered to the wrong robot shows.
//! `SPOTS_LOAD_ROUNDS` (default 2) rounds of that. It reports throughput, the p50 and p99
//! latency from proposal to result and from proposal to the robot holding the choice, and
//! checks that no proposal is lost or answered twice. Then the bounds: four 240,000-object
//! scenes at once, a 15 MiB label and a body over `--max-body` must be refused at once (their
//! time and the peak memory they cost are printed), and one large proposal's state, tested
//! page and memory are measured. Everything is on 127.0.0.1 and bounded: the whole run stops
//! after 300 s.

use std::collections::HashSet;
use std::path::Path;
use std::time::{Duration, Instant};

use spots_client::{AsyncClient, ProposalOptions};

fn env_usize(name: &str, default: usize, max: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
        .clamp(1, max)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

struct Outcome {
    id: String,
    to_result: f64,
    to_choice: f64,
    /// The robot got exactly the index its operator chose.
    right: bool,
}

async fn robot(c: AsyncClient, scene: serde_json::Value, k: usize) -> Result<Outcome, String> {
    let opts = ProposalOptions {
        reasoner: Some("none".to_owned()),
        ..ProposalOptions::default()
    };
    let t0 = Instant::now();
    let id = c.propose(&scene, &opts).await.map_err(|e| e.to_string())?;
    let operator = {
        let c = c.clone();
        let id = id.clone();
        // The scripted operator: once the result is there, choose candidate `k` modulo
        // their number, so that a robot given another's choice would notice.
        tokio::spawn(async move {
            let st = c.wait_done(&id, Duration::from_secs(120)).await?;
            let done = t0.elapsed().as_secs_f64();
            let n = st
                .result
                .as_ref()
                .and_then(|r| r["candidates"].as_array().map(Vec::len))
                .unwrap_or(1)
                .max(1);
            c.choose(&id, k % n).await.map(|_| (done, k % n))
        })
    };
    let choice = c
        .wait_for_choice(&id, Duration::from_secs(120))
        .await
        .map_err(|e| e.to_string())?;
    let to_choice = t0.elapsed().as_secs_f64();
    let (to_result, want) = operator
        .await
        .map_err(|e| e.to_string())?
        .map_err(|e| e.to_string())?;
    Ok(Outcome {
        id,
        to_result,
        to_choice,
        right: choice.index == Some(want),
    })
}

/// The process's resident and peak resident memory, MiB (Linux `/proc/self/status`).
fn rss_mib() -> (f64, f64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The bounds phase: hostile bodies refused at once, with the memory they cost, and what
/// one large done proposal holds.
async fn bounds(base: &str, c: &AsyncClient, repo: &Path) {
    let http = reqwest::Client::new();
    let post = |body: Vec<u8>| {
        let http = http.clone();
        let url = format!("{base}/v1/proposals");
        async move {
            let t0 = Instant::now();
            let r = http
                .post(url)
                .header("content-type", "application/json")
                .body(body)
                .send()
                .await
                .map_err(|e| e.to_string())?;
            let status = r.status().as_u16();
            let _ = r.bytes().await;
            Ok::<_, String>((status, t0.elapsed().as_secs_f64()))
        }
    };
    // 240,000 objects (about 12 MB), four at once: refused while parsing.
    let object = r#"{"name":"o","fixed":true,"geometry":{"type":"box","size":[0.1,0.1,0.1]}},"#;
    let mut many = String::from(r#"{"scene":{"version":1,"objects":["#);
    many.push_str(&object.repeat(240_000));
    many.pop();
    many.push_str(r#"],"target":{"name":"t","geometry":{"type":"box","size":[0.1,0.1,0.1]}}}}"#);
    let (_, hwm0) = rss_mib();
    let tasks: Vec<_> = (0..4)
        .map(|_| tokio::spawn(post(many.clone().into_bytes())))
        .collect();
    let mut worst = 0.0f64;
    for t in tasks {
        let (status, secs) = t.await.expect("join").expect("post");
        assert_eq!(status, 400, "240k objects must be refused");
        worst = worst.max(secs);
    }
    let (_, hwm1) = rss_mib();
    println!(
        "bounds: 4 x 240,000 objects ({:.1} MB each) at once: 400 in at most {worst:.3} s; peak memory +{:.0} MiB (bodies included)",
        many.len() as f64 / 1e6,
        hwm1 - hwm0
    );
    // A 15 MiB label.
    let label = format!(
        r#"{{"scene":{{"version":1,"objects":[],"target":{{"name":"t","label":"{}","geometry":{{"type":"box","size":[0.1,0.1,0.1]}}}}}}}}"#,
        "x".repeat(15 << 20)
    );
    let (status, secs) = post(label.into_bytes()).await.expect("post");
    println!("bounds: a 15 MiB label: {status} in {secs:.3} s");
    assert_eq!(status, 400);
    // A Content-Length past --max-body: answered before any of the body is sent.
    let (answer, secs) = {
        use tokio::io::{AsyncReadExt, AsyncWriteExt};
        let addr = base.trim_start_matches("http://");
        let t0 = Instant::now();
        let mut sock = tokio::net::TcpStream::connect(addr).await.expect("connect");
        let head = format!(
            "POST /v1/proposals HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
            65u64 << 20
        );
        sock.write_all(head.as_bytes()).await.expect("write");
        let mut buf = vec![0u8; 512];
        let n = sock.read(&mut buf).await.unwrap_or(0);
        (
            String::from_utf8_lossy(&buf[..n]).into_owned(),
            t0.elapsed().as_secs_f64(),
        )
    };
    let status = answer.split(' ').nth(1).unwrap_or("?").to_owned();
    println!(
        "bounds: Content-Length 65 MiB (over the 64 MiB --max-body), no body sent: {status} in {secs:.3} s"
    );
    assert_eq!(status, "413");
    // One large done proposal: the state, an event and its memory.
    let text = std::fs::read_to_string(repo.join("assets/scenes/category_shelf.json"))
        .expect("category_shelf.json");
    let scene: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let opts = ProposalOptions {
        reasoner: Some("none".to_owned()),
        exhaustive: Some(true),
        ..ProposalOptions::default()
    };
    let (rss0, _) = rss_mib();
    let id = c.propose(&scene, &opts).await.expect("propose");
    let st = c
        .wait_done(&id, Duration::from_secs(120))
        .await
        .expect("done");
    let (rss1, _) = rss_mib();
    let state_bytes = serde_json::to_vec(&st).map_or(0, |v| v.len());
    let tested = st
        .result
        .as_ref()
        .and_then(|r| r["stats"]["tested"].as_u64())
        .unwrap_or(0);
    let simulated = st
        .result
        .as_ref()
        .and_then(|r| r["stats"]["simulated"].as_u64())
        .unwrap_or(0);
    let page = c.tested(&id, 0, 5000).await.expect("page");
    let page_bytes = serde_json::to_vec(&page).map_or(0, |v| v.len());
    println!(
        "bounds: category_shelf --exhaustive ({tested} tested, {simulated} simulated): state {:.1} kB; a page of {} tested {:.1} kB; the process grew {:.1} MiB",
        state_bytes as f64 / 1e3,
        page.items.len(),
        page_bytes as f64 / 1e3,
        rss1 - rss0
    );
}

fn main() {
    let clients = env_usize("SPOTS_LOAD_CLIENTS", 32, 256);
    let rounds = env_usize("SPOTS_LOAD_ROUNDS", 2, 100);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(repo.join("tests/scenes/box_on_plane.json"))
        .expect("tests/scenes/box_on_plane.json");
    let scene: serde_json::Value = serde_json::from_str(&text).expect("scene JSON");
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    rt.block_on(async move {
        let config = spots_serve::Config {
            addr: "127.0.0.1:0".parse().expect("addr"),
            queue: clients,
            keep: clients * rounds + 16,
            // The most a server takes, so that the bounds phase's 240k objects are read.
            max_body: spots_serve::limits::MAX_BODY,
            ..spots_serve::Config::default()
        };
        let listener = tokio::net::TcpListener::bind(config.addr)
            .await
            .expect("bind");
        let base = format!("http://{}", listener.local_addr().expect("addr"));
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let server = tokio::spawn(spots_serve::serve(config, listener, async {
            let _ = stopped.await;
        }));
        let c = AsyncClient::new(&base).expect("client");
        let t0 = Instant::now();
        let mut outcomes = Vec::new();
        let mut failures = Vec::new();
        for _ in 0..rounds {
            let tasks: Vec<_> = (0..clients)
                .map(|k| tokio::spawn(robot(c.clone(), scene.clone(), k)))
                .collect();
            for t in tasks {
                match tokio::time::timeout(Duration::from_secs(300), t).await {
                    Ok(Ok(Ok(o))) => outcomes.push(o),
                    Ok(Ok(Err(e))) => failures.push(e),
                    Ok(Err(e)) => failures.push(e.to_string()),
                    Err(_) => failures.push("timed out".to_owned()),
                }
            }
        }
        let wall = t0.elapsed().as_secs_f64();
        bounds(&base, &c, &repo).await;
        let _ = stop.send(());
        let _ = server.await;
        let total = clients * rounds;
        let ids: HashSet<&str> = outcomes.iter().map(|o| o.id.as_str()).collect();
        let mut res: Vec<f64> = outcomes.iter().map(|o| o.to_result).collect();
        let mut cho: Vec<f64> = outcomes.iter().map(|o| o.to_choice).collect();
        res.sort_by(f64::total_cmp);
        cho.sort_by(f64::total_cmp);
        let wrong = outcomes.iter().filter(|o| !o.right).count();
        println!(
            "load: {clients} concurrent clients x {rounds} rounds = {total} proposals on 127.0.0.1"
        );
        println!(
            "  completed {} , failed {}, distinct ids {}, wrong choice {}",
            outcomes.len(),
            failures.len(),
            ids.len(),
            wrong
        );
        println!(
            "  lost {} , answered twice {}",
            total - outcomes.len(),
            outcomes.len() - ids.len()
        );
        println!(
            "  wall {wall:.2} s, throughput {:.1} proposals/s",
            outcomes.len() as f64 / wall
        );
        println!(
            "  proposal -> result: p50 {:.3} s, p99 {:.3} s",
            percentile(&res, 0.5),
            percentile(&res, 0.99)
        );
        println!(
            "  proposal -> choice at the robot: p50 {:.3} s, p99 {:.3} s",
            percentile(&cho, 0.5),
            percentile(&cho, 0.99)
        );
        for f in failures.iter().take(5) {
            println!("  failure: {f}");
        }
        assert!(
            failures.is_empty() && ids.len() == total && wrong == 0,
            "proposals lost, failed or answered wrongly"
        );
    });
}

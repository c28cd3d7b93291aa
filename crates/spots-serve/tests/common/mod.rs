//! What the operator station's tests share: a server on 127.0.0.1 for the length of a
//! test, raw requests, and the scenes.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::Value;
use spots_client::{Client, ClientError, ProposalOptions};
use spots_serve::Config;

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn scene(rel: &str) -> Value {
    let text = std::fs::read_to_string(repo().join(rel)).expect("scene file");
    serde_json::from_str(&text).expect("scene JSON")
}

/// A server on 127.0.0.1 (an ephemeral port) for the length of a test.
pub struct Server {
    pub base: String,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    pub fn start(mut config: Config) -> Self {
        config.addr = "127.0.0.1:0".parse().expect("addr");
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let (addr_tx, addr_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("runtime");
            rt.block_on(async move {
                let l = tokio::net::TcpListener::bind(config.addr)
                    .await
                    .expect("bind");
                addr_tx.send(l.local_addr().expect("addr")).expect("send");
                spots_serve::serve(config, l, async {
                    let _ = rx.await;
                })
                .await
                .expect("serve");
            });
        });
        let addr = addr_rx.recv().expect("address");
        Self {
            base: format!("http://{addr}"),
            stop: Some(tx),
            thread: Some(thread),
        }
    }

    pub fn client(&self) -> Client {
        Client::new(&self.base).expect("client")
    }

    /// A raw request: (status, headers, body).
    pub fn raw(
        &self,
        method: &str,
        path: &str,
        body: Option<Vec<u8>>,
        token: Option<&str>,
    ) -> (u16, reqwest::header::HeaderMap, Value) {
        let mut headers = vec![];
        if body.is_some() {
            headers.push(("content-type", "application/json".to_owned()));
        }
        if let Some(t) = token {
            headers.push(("authorization", format!("Bearer {t}")));
        }
        self.raw_with(method, path, &headers, body)
    }

    /// A raw request with these headers only: (status, headers, body).
    pub fn raw_with(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, String)],
        body: Option<Vec<u8>>,
    ) -> (u16, reqwest::header::HeaderMap, Value) {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("rt");
        rt.block_on(async {
            let c = reqwest::Client::new();
            let url = format!("{}{path}", self.base);
            let mut r = c.request(method.parse().expect("method"), &url);
            for (k, v) in headers {
                r = r.header(*k, v);
            }
            if let Some(b) = body {
                r = r.body(b);
            }
            let resp = r.send().await.expect("send");
            let status = resp.status().as_u16();
            let headers = resp.headers().clone();
            let text = resp.text().await.expect("text");
            (
                status,
                headers,
                serde_json::from_str(&text).unwrap_or(Value::String(text)),
            )
        })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

pub fn config() -> Config {
    Config {
        assets: Some(repo().join("assets")),
        threads: Some(2),
        ..Config::default()
    }
}

pub fn no_reasoner() -> ProposalOptions {
    ProposalOptions {
        reasoner: Some("none".to_owned()),
        ..ProposalOptions::default()
    }
}

/// A client of `s` and a finished proposal of the block on the floor (no reasoner).
pub fn done_box(s: &Server) -> (Client, String, spots_client::ProposalState) {
    let c = s.client();
    let id = c
        .propose(&scene("tests/scenes/box_on_plane.json"), &no_reasoner())
        .expect("propose");
    let st = c.wait_done(&id, Duration::from_secs(60)).expect("done");
    (c, id, st)
}

/// A robot on a thread of its own, long-polling for the choice of `id` (30 s at most).
pub fn waiting_robot(
    s: &Server,
    id: &str,
) -> std::thread::JoinHandle<Result<spots_client::Choice, ClientError>> {
    let (base, id) = (s.base.clone(), id.to_owned());
    std::thread::spawn(move || {
        Client::new(&base)
            .expect("client")
            .wait_for_choice(&id, Duration::from_secs(30))
    })
}

pub fn server_error(e: ClientError) -> (u16, String, Option<String>, String) {
    match e {
        ClientError::Server {
            status,
            code,
            field,
            message,
            ..
        } => (status, code, field, message),
        other => panic!("expected a server error, got {other}"),
    }
}

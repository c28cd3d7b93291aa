//! DELETE stops a proposal in its preparation, not only between rollouts (#28): a heavy
//! convex decomposition no longer holds the worker after its proposal is deleted, and the
//! decompositions that parry cannot stop, left to finish on threads of their own, are
//! bounded: past the number of workers, workers wait for one to end. (Its own file: this
//! process ends with the test, and the threads with it.)

mod common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::json;
use spots_client::Status;

/// A torus of `n` × `n / 2` quads (radii 0.2 and 0.05 m) as inline vertices and faces.
fn torus(n: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = n / 2;
    let tau = std::f64::consts::TAU;
    let mut v = Vec::new();
    for i in 0..n {
        let a = tau * i as f64 / n as f64;
        for j in 0..m {
            let b = tau * j as f64 / m as f64;
            let r = 0.2 + 0.05 * b.cos();
            v.push([r * a.cos(), r * a.sin(), 0.05 * b.sin()]);
        }
    }
    let at = |i: usize, j: usize| ((i % n) * m + j % m) as u32;
    let mut f = Vec::new();
    for i in 0..n {
        for j in 0..m {
            f.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            f.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    (v, f)
}

/// Proposes `heavy`, waits until its preparation runs, and deletes it.
fn propose_and_delete(c: &spots_client::Client, heavy: &serde_json::Value) {
    let id = c.propose(heavy, &no_reasoner()).expect("propose");
    let t0 = Instant::now();
    while c.state(&id).expect("state").status != Status::Running {
        assert!(t0.elapsed() < Duration::from_secs(30), "never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    c.cancel(&id).expect("delete");
}

#[test]
fn delete_frees_the_worker_in_the_middle_of_a_decomposition() {
    let s = Server::start(config());
    let c = s.client();
    let (vertices, faces) = torus(96);
    // Tens of seconds of VHACD at its highest resolution (a minute and more on 2 cores).
    let heavy = json!({
        "version": 1,
        "objects": [
            {"name": "floor", "fixed": true, "pose": {"position": [0, 0, -0.05]},
             "geometry": {"type": "box", "size": [2, 2, 0.1]}},
            {"name": "ring", "fixed": true, "pose": {"position": [0, 0, 0.2]},
             "geometry": {"type": "mesh", "vertices": vertices, "faces": faces,
                          "collision": {"method": "decompose", "resolution": 512,
                                        "concavity": 0.0001, "max_parts": 1024}}}
        ],
        "target": {"name": "cube", "geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
                   "orientations": [{"name": "flat"}]},
        "candidates": {"points": [[0.5, 0.5, 0.0]]}
    });
    propose_and_delete(&c, &heavy);
    // The one worker takes the next proposal at once, not after the decomposition.
    let t1 = Instant::now();
    let (_, _, st) = done_box(&s);
    assert_eq!(st.status, Status::Done);
    let took = t1.elapsed();
    assert!(
        took < Duration::from_secs(10),
        "the next proposal waited {took:?} behind a deleted one"
    );
    // A second one deleted too: now two decompositions run in the background, more than the
    // one worker, so the next proposal waits for one of them to end (the decompositions
    // take a minute and more here; the test ends first).
    propose_and_delete(&c, &heavy);
    let id = c
        .propose(&scene("tests/scenes/box_on_plane.json"), &no_reasoner())
        .expect("propose");
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(c.state(&id).expect("state").status, Status::Queued);
}

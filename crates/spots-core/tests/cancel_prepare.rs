//! Cancelling a query while it is being prepared (#28): the flag of `VerifyOptions::cancel`
//! stops a heavy convex decomposition (and every other preparation step), not only the
//! rollouts.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde_json::json;
use spots_core::physics::{PhysicsBackend, PhysicsWorld};
use spots_core::pipeline::{VerifyOptions, verify_observed};
use spots_core::prepare::PreparedScene;
use spots_core::{BackendError, SceneSource, SpotsError};

/// A backend that never gets to simulate: the tests stop in the preparation.
struct NoPhysics;

impl PhysicsBackend for NoPhysics {
    fn name(&self) -> &'static str {
        "none"
    }
    fn build_world(&self, _: &PreparedScene) -> Result<Box<dyn PhysicsWorld>, BackendError> {
        Err(BackendError::new("none", "this test builds no world"))
    }
}

/// A torus (major radius 0.2 m, minor 0.05 m) of `n` × `n / 2` quads, as inline vertices and
/// faces: concave, so VHACD has to split it.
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

/// A scene whose fixed environment holds a dense torus decomposed at VHACD's highest
/// resolution: tens of seconds of preparation.
fn heavy_scene() -> SceneSource {
    let (vertices, faces) = torus(96);
    let text = json!({
        "objects": [
            {"name": "floor", "geometry": {"type": "box", "size": [2, 2, 0.1]}},
            {"name": "ring", "pose": {"position": [0, 0, 0.2]},
             "geometry": {"type": "mesh", "vertices": vertices, "faces": faces,
                          "collision": {"method": "decompose", "resolution": 512,
                                        "concavity": 0.0001, "max_parts": 1024}}}
        ],
        "target": {"geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
                   "orientations": [{}]},
        "candidates": {"points": [[0.5, 0.5, 0.1]]}
    })
    .to_string();
    spots_core::confine::parse_confined(&text, None).expect("the scene is valid")
}

#[test]
fn a_cancel_stops_a_heavy_decomposition() {
    let src = heavy_scene();
    let flag = Arc::new(AtomicBool::new(false));
    let opts = VerifyOptions {
        cancel: Some(flag.clone()),
        ..VerifyOptions::default()
    };
    let t0 = Instant::now();
    let run = std::thread::spawn(move || {
        let r = verify_observed(&src, &NoPhysics, &opts, &|_| {}, &|_| {});
        (r.map(|_| ()), Instant::now())
    });
    std::thread::sleep(Duration::from_millis(100));
    let set = Instant::now();
    flag.store(true, Ordering::Relaxed);
    let (r, done) = run.join().expect("the verify thread");
    let stopped = done.saturating_duration_since(set);
    eprintln!(
        "cancelled after {:?}; returned {stopped:?} after the flag was set",
        set - t0
    );
    assert!(matches!(r, Err(SpotsError::Cancelled)), "{r:?}");
    assert!(stopped < Duration::from_secs(2), "took {stopped:?} to stop");
}

#[test]
fn a_flag_set_before_the_start_stops_at_once() {
    let src = heavy_scene();
    let opts = VerifyOptions {
        cancel: Some(Arc::new(AtomicBool::new(true))),
        ..VerifyOptions::default()
    };
    let t = Instant::now();
    let r = spots_core::pipeline::Query::prepare(&src, &NoPhysics, &opts);
    assert!(matches!(r, Err(SpotsError::Cancelled)), "{r:?}");
    assert!(t.elapsed() < Duration::from_secs(2));
}

/// What the cancel saves: the same preparation, uncancelled (113 s in release on a busy
/// 2-core machine). Run with `--ignored` to see that the test above would fail without a
/// cancel that reaches the decomposition.
#[test]
#[ignore = "slow: runs the whole decomposition"]
fn the_heavy_decomposition_runs_long_uncancelled() {
    let src = heavy_scene();
    let t = Instant::now();
    let r = PreparedScene::new(&src);
    eprintln!("uncancelled preparation: {:?}", t.elapsed());
    r.expect("prepares");
    assert!(t.elapsed() > Duration::from_secs(2), "{:?}", t.elapsed());
}

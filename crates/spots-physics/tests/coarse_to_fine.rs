//! Coarse to fine (`params.search`): on a dish rack it simulates at most half the placed
//! candidates and returns only simulated, confirmed poses; `exhaustive` simulates them all;
//! the result does not depend on the thread count; small queries are simulated whole; a
//! reasonable receptacle the coarse pass stepped over is filled in; and a scene with nothing
//! stable is simulated whole, so "nothing stable" is never the coarse pass's guess.

mod common;
use common::comparable;

use std::path::{Path, PathBuf};

use spots_core::pipeline::{VerifyOptions, VerifyRun};
use spots_core::stability::EndReason;
use spots_physics::RapierBackend;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(path: &Path, opts: &VerifyOptions, threads: usize) -> VerifyRun {
    let src = spots_core::load_scene(path).expect("scene loads");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(|| spots_core::verify(&src, &RapierBackend::default(), opts, &|_| {}))
        .expect("verify runs")
}

fn placed(r: &VerifyRun) -> usize {
    r.result
        .tested
        .iter()
        .filter(|t| !matches!(t.end, EndReason::Blocked | EndReason::NoSupport))
        .count()
}

fn skipped(r: &VerifyRun) -> usize {
    r.result
        .tested
        .iter()
        .filter(|t| t.end == EndReason::Skipped)
        .count()
}

#[test]
fn a_dish_rack_needs_at_most_half_the_rollouts_and_returns_only_simulated_poses() {
    let path = root().join("assets/scenes/dish_rack_medium.json");
    let fine = run(&path, &VerifyOptions::default(), 2);
    let all = run(
        &path,
        &VerifyOptions {
            exhaustive: Some(true),
            ..VerifyOptions::default()
        },
        2,
    );
    assert_eq!(
        placed(&fine),
        placed(&all),
        "placement does not depend on it"
    );
    assert_eq!(skipped(&all), 0);
    assert_eq!(all.result.stats.simulated, placed(&all));
    assert!(all.result.params.search.exhaustive);
    let (s, n) = (fine.result.stats.simulated, placed(&fine));
    assert!(
        2 * s <= n,
        "coarse to fine simulated {s} of {n} placed candidates"
    );
    assert_eq!(s + skipped(&fine), n);
    assert!(!fine.result.params.search.exhaustive);
    assert_eq!(fine.result.candidates.len(), 10);
    for c in fine.result.candidates.iter().chain(&fine.result.modes) {
        let t = &fine.result.tested[c.index];
        assert!(t.stable && t.end.is_stable() && t.start.is_some(), "{c:?}");
        assert_eq!(fine.rollouts[c.index].end, t.end);
    }
    for t in fine
        .result
        .tested
        .iter()
        .filter(|t| t.end == EndReason::Skipped)
    {
        assert!(!t.stable && t.start.is_none() && t.steps == 0);
        assert_eq!((t.density, t.weight), (0.0, 0.0));
    }
    // Where both simulated a candidate, they agree: same seeds, same kicks. (Coarse to fine
    // runs in lanes, `exhaustive` alone: a trajectory can differ by a millimetre and a rollout
    // end a sample earlier or later, not in its verdict here.)
    for (a, b) in fine.result.tested.iter().zip(&all.result.tested) {
        if a.end != EndReason::Skipped {
            assert_eq!((a.stable, a.end, a.start), (b.stable, b.end, b.start));
        }
    }
}

#[test]
fn coarse_to_fine_does_not_depend_on_the_thread_count() {
    let path = root().join("assets/scenes/dish_rack_small.json");
    let one = run(&path, &VerifyOptions::default(), 1);
    let three = run(&path, &VerifyOptions::default(), 3);
    assert!(skipped(&one) > 0);
    assert_eq!(comparable(&one.result), comparable(&three.result));
}

/// A 2 m floor tilted `slope_deg` about y, and an `n` × `n` grid of candidate points 2 cm
/// apart centred 20 cm above the floor's centre, for a 3 cm box; `params` as given.
fn floor(dir: &Path, n: usize, slope_deg: f64, params: &str) -> PathBuf {
    let far = (n - 1) as f64 * 0.01;
    let text = format!(
        r#"{{"version": 1,
"objects": [{{"name": "floor", "geometry": {{"type": "box", "size": [2, 2, 0.1]}},
  "pose": {{"position": [0, 0, -0.05], "rpy_deg": [0, {slope_deg}, 0]}}}}],
"target": {{"geometry": {{"type": "box", "size": [0.03, 0.03, 0.03]}}, "friction": 0.3,
  "orientations": [{{"name": "flat"}}]}},
"candidates": {{"grid": {{"min": [-{far}, -{far}, 0.2], "max": [{far}, {far}, 0.2], "spacing": 0.02}}}},
"params": {params}}}"#
    );
    let p = dir.join("scene.json");
    std::fs::write(&p, text).expect("write");
    p
}

#[test]
fn small_queries_are_simulated_whole() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = floor(dir.path(), 7, 0.0, r#"{"samples": 3, "modes": 1}"#);
    let r = run(&p, &VerifyOptions::default(), 2);
    assert_eq!(placed(&r), 49, "fewer than the default min_candidates, 64");
    assert_eq!(skipped(&r), 0);
    assert_eq!(r.result.stats.simulated, 49);
}

#[test]
fn nothing_stable_in_the_coarse_pass_means_everything_is_simulated() {
    let dir = tempfile::tempdir().expect("tempdir");
    // 40° with friction 0.3 (tan 40° = 0.84 > 0.3): every box slides.
    let p = floor(
        dir.path(),
        8,
        40.0,
        r#"{"samples": 3, "modes": 1, "search": {"min_candidates": 1}}"#,
    );
    let r = run(&p, &VerifyOptions::default(), 2);
    assert_eq!(placed(&r), 64);
    assert_eq!(r.result.stats.stable, 0);
    assert_eq!(skipped(&r), 0, "every placed candidate was simulated");
}

#[test]
fn a_reasonable_receptacle_the_coarse_pass_stepped_over_is_filled_in() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = floor(
        dir.path(),
        9,
        0.0,
        r#"{"samples": 1, "modes": 1, "receptacle_radius": 0.001}"#,
    );
    // Candidate (1, 1), at (-0.06, -0.06), lies between the coarse pass's (0, 0), (0, 3),
    // (3, 0) and (3, 3): a region around it alone holds no coarse candidate.
    let region = spots_core::rewards::Reasonableness::Region {
        name: "spot".into(),
        pose: spots_core::geometry::to_ppose(&spots_core::math::Pose::new(
            spots_core::math::DVec3::new(-0.06, -0.06, 0.2),
            spots_core::math::DQuat::IDENTITY,
        )),
        half_extents: [0.005, 0.005, 0.01],
    };
    let opts = VerifyOptions {
        reasonable: Some(region),
        ..VerifyOptions::default()
    };
    let r = run(&p, &opts, 2);
    assert_eq!(placed(&r), 81);
    assert!(skipped(&r) > 0);
    let inside = 9 + 1; // row-major: i * 9 + j for (1, 1)
    assert!(r.result.tested[inside].stable);
    assert!(r.result.stats.restricted_to_receptacle);
    assert_eq!(r.result.candidates.len(), 1);
    assert_eq!(r.result.candidates[0].index, inside);
}

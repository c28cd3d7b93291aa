//! Lanes (`params.lanes`, `LaneSim`): several rollouts in one rapier world. A lane alone must be
//! exactly a rollout alone; lanes must not touch each other (eight targets started in the same
//! place run as if each were alone); a group of lanes must give the verdicts the rollouts give
//! alone; and a query with lanes must not depend on the thread count.

use std::path::{Path, PathBuf};

use spots_core::math::Pose;
use spots_core::physics::{PhysicsBackend, PhysicsWorld};
use spots_core::pipeline::{Query, VerifyOptions};
use spots_core::rollout::{self, Kick, Rollout, Schedule};
use spots_core::scene::Params;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A placed pose of a query: candidate index, start pose, verdict.
type Placed = (usize, Pose, bool);

/// The rack's world, its parameters and up to 8 stable and 8 unstable placed poses (with
/// their candidate indices) from a query of it.
fn rack() -> (Box<dyn PhysicsWorld>, Query, Vec<Placed>) {
    let backend = spots_physics::RapierBackend::default();
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
    let opts = VerifyOptions::default();
    let run = spots_core::verify(&src, &backend, &opts, &|_| {}).expect("verify runs");
    let placed: Vec<Placed> = run
        .result
        .tested
        .iter()
        .filter_map(|t| Some((t.candidate.index, t.start?.to_pose(), t.stable)))
        .collect();
    let mut poses: Vec<_> = placed.iter().filter(|p| p.2).take(8).copied().collect();
    poses.extend(placed.iter().filter(|p| !p.2).take(8));
    assert_eq!(poses.len(), 16, "8 stable and 8 unstable placed poses");
    let query = Query::prepare(&src, &backend, &opts).expect("prepares");
    let world = backend.build_world(query.scene()).expect("world");
    (world, query, poses)
}

fn alone(
    world: &dyn PhysicsWorld,
    p: &Params,
    query: &Query,
    start: &Pose,
    kicks: &[Kick],
) -> Rollout {
    let sched = Schedule::new(world.timestep(), p);
    let mut sim = world.new_sim().expect("sim");
    rollout::run_one(
        sim.as_mut(),
        start,
        kicks,
        &sched,
        p,
        &query.scene().symmetry,
    )
    .expect("rollout runs")
}

fn in_lanes(
    world: &dyn PhysicsWorld,
    p: &Params,
    query: &Query,
    jobs: &[(Pose, Vec<Kick>)],
) -> Vec<Rollout> {
    let sched = Schedule::new(world.timestep(), p);
    let mut sim = world
        .new_lanes()
        .expect("lanes")
        .expect("rapier runs lanes on a scene without loose objects");
    rollout::run_lanes(
        sim.as_mut(),
        jobs,
        &sched,
        p,
        &query.scene().symmetry,
        &|| {},
        &|| false,
    )
    .expect("lanes run")
}

/// The first rollout's job (start, kicks) of each pose.
fn first_rollouts(p: &Params, sched: &Schedule, poses: &[Placed]) -> Vec<(Pose, Vec<Kick>)> {
    poses
        .iter()
        .map(|(index, start, _)| (*start, rollout::kicks(p.seed, *index, p, sched)))
        .collect()
}

fn end_position(r: &Rollout) -> [f64; 3] {
    r.trajectory.last().expect("a trajectory").pose.position
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn a_lane_alone_is_a_rollout_alone_exactly() {
    let (world, query, poses) = rack();
    let p = query.params();
    let sched = Schedule::new(world.timestep(), p);
    for (index, start, _) in &poses {
        let kicks = rollout::kicks(p.seed, *index, p, &sched);
        let want = alone(world.as_ref(), p, &query, start, &kicks);
        let got = in_lanes(world.as_ref(), p, &query, &[(*start, kicks)]);
        assert_eq!(got, [want], "candidate {index}");
    }
}

#[test]
fn lanes_do_not_touch_each_other() {
    // Eight targets started in one place would be thrown apart if they touched.
    let (world, query, poses) = rack();
    let p = query.params();
    let sched = Schedule::new(world.timestep(), p);
    for (index, start, stable) in [poses[0], poses[8]] {
        let kicks = rollout::kicks(p.seed, index, p, &sched);
        let want = alone(world.as_ref(), p, &query, &start, &kicks);
        assert_eq!(want.stable, stable);
        let jobs = vec![(start, kicks); 8];
        for got in in_lanes(world.as_ref(), p, &query, &jobs) {
            assert_eq!(got.end, want.end, "candidate {index}");
            let d = distance(end_position(&got), end_position(&want));
            assert!(d < 1e-3, "candidate {index}: {d} m from the rollout alone");
        }
    }
}

#[test]
fn lanes_give_the_verdicts_of_rollouts_alone() {
    let (world, query, poses) = rack();
    let p = query.params();
    let sched = Schedule::new(world.timestep(), p);
    let jobs = first_rollouts(p, &sched, &poses);
    let got = in_lanes(world.as_ref(), p, &query, &jobs);
    assert_eq!(got.len(), jobs.len());
    for ((index, start, stable), got) in poses.iter().zip(&got) {
        let want = alone(
            world.as_ref(),
            p,
            &query,
            start,
            &rollout::kicks(p.seed, *index, p, &sched),
        );
        assert_eq!(got.stable, *stable, "candidate {index}");
        assert_eq!(got.end, want.end, "candidate {index}");
        assert_eq!(got.start, want.start, "candidate {index}");
        if got.stable {
            let d = distance(end_position(got), end_position(&want));
            assert!(d < 5e-3, "candidate {index}: {d} m from the rollout alone");
        }
    }

    // Confirmations in lanes: the verdicts of the same confirmations alone.
    let todo: Vec<(usize, Pose)> = poses.iter().map(|(i, s, _)| (*i, *s)).collect();
    let lanes = rollout::confirmation_rollouts(world.as_ref(), &todo, p, &query.scene().symmetry)
        .expect("confirmations run");
    let mut one = p.clone();
    one.lanes = 1;
    let single =
        rollout::confirmation_rollouts(world.as_ref(), &todo, &one, &query.scene().symmetry)
            .expect("confirmations run");
    for ((index, _), (a, b)) in todo.iter().zip(lanes.iter().zip(&single)) {
        assert_eq!(a.len(), p.confirmations);
        let ends = |rs: &[Rollout]| rs.iter().map(|r| r.end).collect::<Vec<_>>();
        assert_eq!(ends(a), ends(b), "candidate {index}");
    }

    // Over several chunks of poses (lane groups never span two), the verdicts keep their
    // order and are the verdicts alone.
    let many: Vec<(usize, Pose)> = todo
        .iter()
        .copied()
        .cycle()
        .take(2 * rollout::CONFIRM_CHUNK + 3)
        .collect();
    let verdicts = rollout::confirm_all(world.as_ref(), &many, p, &query.scene().symmetry)
        .expect("confirmations run");
    let want: Vec<bool> = single
        .iter()
        .map(|rs| rs.iter().all(|r| r.stable))
        .cycle()
        .take(many.len())
        .collect();
    assert_eq!(verdicts, want);
}

#[test]
fn rollouts_in_lanes_come_back_in_their_candidates_places() {
    // Every candidate of the rack, placed or not, through `run_all` with and without lanes.
    let backend = spots_physics::RapierBackend::default();
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
    let query = Query::prepare(&src, &backend, &VerifyOptions::default()).expect("prepares");
    let scene = query.scene();
    let cands = spots_core::candidates::generate(scene, &src.scene.candidates).expect("cands");
    let placements: Vec<_> = cands
        .iter()
        .map(|c| spots_core::candidates::place(scene, c))
        .collect();
    let world = backend.build_world(scene).expect("world");
    let p = query.params();
    let run = |lanes: usize| {
        let count = std::sync::atomic::AtomicUsize::new(0);
        let bump = || {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let rs = rollout::run_all(
            world.as_ref(),
            &cands,
            &placements,
            p,
            &scene.symmetry,
            lanes,
            &bump,
            &|| false,
        )
        .expect("rollouts run");
        (rs, count.into_inner())
    };
    let ((lanes, n_lanes), (alone, n_alone)) = (run(8), run(1));
    assert_eq!((n_lanes, n_alone), (cands.len(), cands.len()), "progress");
    assert_eq!(lanes.len(), cands.len());
    let mut agree = 0;
    for (i, (a, b)) in lanes.iter().zip(&alone).enumerate() {
        assert_eq!(a.start, b.start, "candidate {i}");
        if a.start.is_none() {
            assert_eq!(a, b, "candidate {i}");
        }
        agree += usize::from(a.stable == b.stable && a.end == b.end);
    }
    let placed = alone.iter().filter(|r| r.start.is_some()).count();
    assert!(placed > 300, "{placed} placed");
    // Lanes change no more than a borderline verdict here and there.
    assert!(
        agree * 100 >= 99 * cands.len(),
        "{agree} of {} agree",
        cands.len()
    );
}

#[test]
fn lanes_stop_when_cancelled() {
    let (world, query, poses) = rack();
    let p = query.params();
    let sched = Schedule::new(world.timestep(), p);
    let jobs = first_rollouts(p, &sched, &poses);
    let mut sim = world.new_lanes().expect("lanes").expect("lanes");
    let samples = std::sync::atomic::AtomicUsize::new(0);
    let e = rollout::run_lanes(
        sim.as_mut(),
        &jobs,
        &sched,
        p,
        &query.scene().symmetry,
        &|| {},
        &|| samples.fetch_add(1, std::sync::atomic::Ordering::Relaxed) >= 3,
    )
    .expect_err("cancelled");
    assert!(e.to_string().contains("cancelled"), "{e}");
    assert_eq!(samples.into_inner(), 4, "asked before every sample");
}

#[test]
fn a_query_with_lanes_does_not_depend_on_the_thread_count() {
    let backend = spots_physics::RapierBackend::default();
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
    assert_eq!(src.scene.params.lanes, 8, "lanes are on by default");
    let result = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let run = pool
            .install(|| spots_core::verify(&src, &backend, &VerifyOptions::default(), &|_| {}))
            .expect("verify runs");
        (
            run.rollouts,
            run.result.candidates,
            run.result.stats.confirmed,
        )
    };
    let (one, three) = (result(1), result(3));
    assert_eq!(one.0, three.0, "rollouts");
    assert_eq!(one.1, three.1, "returned candidates");
    assert_eq!(one.2, three.2, "confirmed");
}

#[test]
fn lanes_need_a_world_without_loose_objects() {
    let scene = |loose: &str| {
        format!(
            r#"{{"version": 1,
                "objects": [{{"name": "ground", "fixed": true, "pose": {{"position": [0, 0, -0.05]}},
                              "geometry": {{"type": "box", "size": [2, 2, 0.1]}}}}{loose}],
                "target": {{"name": "cube", "geometry": {{"type": "box", "size": [0.1, 0.1, 0.1]}},
                            "density": 600.0, "orientations": [{{"name": "flat"}}]}},
                "candidates": {{"points": [[0, 0, 0]]}}}}"#
        )
    };
    let loose = r#", {"name": "ball", "fixed": false, "pose": {"position": [0.5, 0, 0.05]},
                      "density": 500.0, "geometry": {"type": "sphere", "radius": 0.05}}"#;
    let backend = spots_physics::RapierBackend::default();
    for (text, lanes) in [(scene(""), true), (scene(loose), false)] {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("scene.json");
        std::fs::write(&file, &text).expect("write");
        let src = spots_core::load_scene(&file).expect("scene loads");
        let query = Query::prepare(&src, &backend, &VerifyOptions::default()).expect("prepares");
        let world = backend.build_world(query.scene()).expect("world");
        assert_eq!(
            world.new_lanes().expect("no error").is_some(),
            lanes,
            "{text}"
        );
    }
}

#[test]
fn lanes_out_of_bounds_are_refused_naming_the_field() {
    for bad in [0, rollout::MAX_LANES + 1] {
        let text = format!(
            r#"{{"version": 1,
                "objects": [{{"name": "ground", "fixed": true,
                              "geometry": {{"type": "box", "size": [2, 2, 0.1]}}}}],
                "target": {{"name": "cube", "geometry": {{"type": "box", "size": [0.1, 0.1, 0.1]}},
                            "density": 600.0, "orientations": [{{"name": "flat"}}]}},
                "candidates": {{"points": [[0, 0, 0.05]]}},
                "params": {{"lanes": {bad}}}}}"#
        );
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("scene.json");
        std::fs::write(&file, &text).expect("write");
        let e = spots_core::load_scene(&file).expect_err("refused");
        let msg = e.to_string();
        assert!(
            msg.contains("params.lanes") && msg.contains("[1, 64]"),
            "{msg}"
        );
    }
}

#[cfg(feature = "mujoco")]
#[test]
fn mujoco_runs_each_rollout_alone() {
    let backend = spots_physics::MujocoBackend;
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
    let query = Query::prepare(&src, &backend, &VerifyOptions::default()).expect("prepares");
    let world = backend.build_world(query.scene()).expect("world");
    assert!(world.new_lanes().expect("no error").is_none());
}

#[test]
fn a_target_whose_state_goes_non_finite_ends_diverged() {
    // rapier puts a body whose state went non-finite back at its last finite pose, at rest,
    // and disables it: read as it is, that rollout would end at rest, judged stable.
    let (world, query, poses) = rack();
    let p = query.params();
    let sched = Schedule::new(world.timestep(), p);
    let (index, start, stable) = poses[0];
    assert!(stable);
    let bad = vec![Kick {
        at_sample: 0,
        dv: spots_core::math::DVec3::NAN,
        dw: spots_core::math::DVec3::ZERO,
    }];
    let alone_bad = alone(world.as_ref(), p, &query, &start, &bad);
    assert_eq!(alone_bad.end, spots_core::stability::EndReason::Diverged);
    assert!(!alone_bad.stable);
    // In lanes, only that lane diverges.
    let kicks = rollout::kicks(p.seed, index, p, &sched);
    let want = alone(world.as_ref(), p, &query, &start, &kicks);
    let got = in_lanes(world.as_ref(), p, &query, &[(start, bad), (start, kicks)]);
    assert_eq!(got[0].end, spots_core::stability::EndReason::Diverged);
    assert_eq!(got[1].end, want.end);
    assert!(got[1].stable);
}

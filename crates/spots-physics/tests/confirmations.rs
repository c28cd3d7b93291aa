//! Confirmation rollouts settle each pose once and carry on from a copy of the settled state
//! (`TargetSim::snapshot`): every confirmation must be identical, bit for bit, to the same
//! rollout simulated from the start, on both engines, for stable and unstable poses alike, and
//! on an articulated MJCF world (held arm, loose plate, keyframe) under MuJoCo.

use std::path::{Path, PathBuf};

use spots_core::math::Pose;
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::{Query, VerifyOptions};
use spots_core::rollout::{self, Schedule};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every rollout of `confirmation_rollouts` against `run_one` from the start, on poses of
/// the scene that the search placed (up to 8 stable and 8 unstable ones, at least
/// `min_each` of each).
fn confirmations_match_rollouts_from_the_start(
    backend: &dyn PhysicsBackend,
    scene: &Path,
    min_each: usize,
) {
    let src = spots_core::load_scene(scene).expect("scene loads");
    let opts = VerifyOptions::default();
    let run = spots_core::verify(&src, backend, &opts, &|_| {}).expect("verify runs");
    let placed: Vec<(usize, Pose, bool)> = run
        .result
        .tested
        .iter()
        .filter_map(|t| Some((t.candidate.index, t.start?.to_pose(), t.stable)))
        .collect();
    let stable: Vec<_> = placed.iter().filter(|p| p.2).take(8).collect();
    let unstable: Vec<_> = placed.iter().filter(|p| !p.2).take(8).collect();
    assert!(
        stable.len() >= min_each.max(1) && unstable.len() >= min_each,
        "{} stable, {} unstable",
        stable.len(),
        unstable.len()
    );
    let todo: Vec<(usize, Pose)> = stable
        .iter()
        .chain(&unstable)
        .map(|(i, p, _)| (*i, *p))
        .collect();

    let query = Query::prepare(&src, backend, &opts).expect("prepares");
    // Lanes simulate each confirmation from the start (tests/lanes.rs); alone, a pose is
    // settled once.
    let mut p = query.params().clone();
    p.lanes = 1;
    let world = backend.build_world(query.scene()).expect("world");
    let symmetry = &query.scene().symmetry;
    let shared = rollout::confirmation_rollouts(world.as_ref(), &todo, &p, symmetry)
        .expect("confirmations run");
    assert_eq!(shared.len(), todo.len());

    let sched = Schedule::new(world.timestep(), &p);
    let mut sim = world.new_sim().expect("sim");
    let mut failed_while_settling = 0;
    for ((index, start), got) in todo.iter().zip(&shared) {
        assert_eq!(got.len(), p.confirmations);
        for (j, got) in got.iter().enumerate() {
            let kicks = rollout::confirmation_kicks(p.seed, *index, j, &p, &sched);
            let want = rollout::run_one(sim.as_mut(), start, &kicks, &sched, &p, symmetry)
                .expect("rollout runs");
            assert_eq!(
                got,
                &want,
                "{}: candidate {index}, confirmation {j}",
                backend.name()
            );
        }
        failed_while_settling += usize::from(got[0].trajectory.len() <= sched.settle_samples);
    }
    // The poses that passed their first rollout carry on past settling.
    assert!(
        failed_while_settling < todo.len(),
        "{failed_while_settling}"
    );

    // Over several chunks of poses, the verdicts keep their order.
    let many: Vec<(usize, Pose)> = todo
        .iter()
        .copied()
        .cycle()
        .take(2 * rollout::CONFIRM_CHUNK + 3)
        .collect();
    let verdicts = rollout::confirm_all(world.as_ref(), &many, &p, symmetry).expect("runs");
    let want: Vec<bool> = shared
        .iter()
        .map(|rs| rs.iter().all(|r| r.stable))
        .cycle()
        .take(many.len())
        .collect();
    assert_eq!(verdicts, want);
}

#[test]
fn rapier_confirmations_carry_on_from_the_settled_state_exactly() {
    confirmations_match_rollouts_from_the_start(
        &spots_physics::RapierBackend::default(),
        &root().join("assets/scenes/dish_rack_medium.json"),
        4,
    );
}

#[cfg(feature = "mujoco")]
#[test]
fn mujoco_confirmations_carry_on_from_the_settled_state_exactly() {
    confirmations_match_rollouts_from_the_start(
        &spots_physics::MujocoBackend,
        &root().join("assets/scenes/dish_rack_medium.json"),
        4,
    );
}

/// `assets/mjcf/arm_world.xml` (an arm held at its keyframe with actuators, a tendon and an
/// equality constraint, a loose plate) in a temporary directory, with placeholders for the
/// visual meshes the repository lacks (as `mujoco_articulated.rs` does), and a scene that
/// places a 5 cm cube on its table.
#[cfg(feature = "mujoco")]
fn arm_world() -> (tempfile::TempDir, PathBuf) {
    let mjcf = root().join("assets/mjcf");
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::create_dir_all(d.join("parts")).expect("mkdir");
    std::fs::create_dir_all(d.join("arm_meshes")).expect("mkdir");
    std::fs::copy(mjcf.join("arm_world.xml"), d.join("arm_world.xml")).expect("copy");
    std::fs::copy(mjcf.join("parts/arm.xml"), d.join("parts/arm.xml")).expect("copy");
    let tetrahedron = "v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\n\
                       f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    for m in [
        "shoulder_visual.obj",
        "upperarm_visual.obj",
        "forearm_visual.obj",
    ] {
        std::fs::write(d.join("arm_meshes").join(m), tetrahedron).expect("write");
    }
    let scene = d.join("scene.json");
    std::fs::write(
        &scene,
        r#"{"version": 1, "mjcf": {"file": "arm_world.xml", "keyframe": "turned"},
            "target": {"name": "block", "geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
                       "density": 600.0, "orientations": [{"name": "flat"}]},
            "candidates": {"on": ["table"], "spacing": 0.1},
            "params": {"seed": 0}}"#,
    )
    .expect("write");
    (dir, scene)
}

#[cfg(feature = "mujoco")]
#[test]
fn mujoco_confirmations_on_an_articulated_world_carry_on_exactly() {
    let (_dir, scene) = arm_world();
    confirmations_match_rollouts_from_the_start(&spots_physics::MujocoBackend, &scene, 0);
}

#[test]
fn a_snapshot_is_only_restored_on_a_sim_of_its_own_world() {
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
    let backend = spots_physics::RapierBackend::default();
    let query = Query::prepare(&src, &backend, &VerifyOptions::default()).expect("prepares");
    let a = backend.build_world(query.scene()).expect("world");
    let b = backend.build_world(query.scene()).expect("world");
    let mut sa = a.new_sim().expect("sim");
    let mut sb = b.new_sim().expect("sim");
    assert!(sa.snapshot().is_none(), "nothing to copy before a reset");
    let pose = Pose::new(
        spots_core::math::DVec3::new(0.0, 0.0, 1.0),
        Default::default(),
    );
    sa.reset(&pose);
    sa.step(3).expect("steps");
    let snap = sa.snapshot().expect("a rapier sim copies its state");
    assert!(!sb.restore(&snap), "another world's snapshot");
    let at = sa.target_state();
    sa.step(5).expect("steps");
    assert!(sa.restore(&snap));
    assert_eq!(sa.target_state(), at);
}

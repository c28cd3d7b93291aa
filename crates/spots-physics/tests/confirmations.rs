//! Confirmation rollouts settle each pose once and carry on from a copy of the settled state
//! (`TargetSim::snapshot`): every confirmation must be identical, bit for bit, to the same
//! rollout simulated from the start, on both engines, for stable and unstable poses alike.

use std::path::{Path, PathBuf};

use spots_core::math::Pose;
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::{Query, VerifyOptions};
use spots_core::rollout::{self, Schedule};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every rollout of `confirmation_rollouts` against `run_one` from the start, on poses of the
/// dish rack that the search placed (stable and unstable ones).
fn confirmations_match_rollouts_from_the_start(backend: &dyn PhysicsBackend) {
    let src = spots_core::load_scene(&root().join("assets/scenes/dish_rack_medium.json"))
        .expect("scene loads");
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
        stable.len() >= 4 && unstable.len() >= 4,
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
    let p = query.params().clone();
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
}

#[test]
fn rapier_confirmations_carry_on_from_the_settled_state_exactly() {
    confirmations_match_rollouts_from_the_start(&spots_physics::RapierBackend::default());
}

#[cfg(feature = "mujoco")]
#[test]
fn mujoco_confirmations_carry_on_from_the_settled_state_exactly() {
    confirmations_match_rollouts_from_the_start(&spots_physics::MujocoBackend);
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

//! MuJoCo backend benchmarks: rollouts per second on the shipped `dish_rack_medium` scene
//! (600 candidates, 332 placed; plates and a rack of convex hulls), with the rapier
//! backend's rollouts of the same candidates as the baseline of the same run; the same
//! rollouts counted in physics steps (`steps_*`: the per-step cost of each engine, since
//! they end rollouts at different steps); and the full `verify` of the scene.
//!
//! `cargo bench -p spots-physics --features mujoco --bench mujoco`

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use spots_core::candidates::{self, Placement};
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::VerifyOptions;
use spots_core::prepare::PreparedScene;
use spots_core::rollout;
use spots_physics::{MujocoBackend, RapierBackend};

fn scene() -> spots_core::SceneSource {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/dish_rack_medium.json");
    spots_core::load_scene(&p).expect("scene")
}

fn bench(c: &mut Criterion) {
    let src = scene();
    let prepared = PreparedScene::new(&src).expect("prepare");
    let cands = candidates::generate(&prepared, &src.scene.candidates).expect("candidates");
    let placements: Vec<Placement> = cands
        .iter()
        .map(|c| candidates::place(&prepared, c))
        .collect();
    let placed = placements
        .iter()
        .filter(|p| matches!(p, Placement::Placed(_)))
        .count();
    let mujoco = MujocoBackend.build_world(&prepared).expect("mujoco world");
    let rapier = RapierBackend::default()
        .build_world(&prepared)
        .expect("rapier world");

    // Each rollout alone (`lanes` 1): the engines step for step.
    let run = |world: &dyn spots_core::physics::PhysicsWorld| {
        rollout::run_all(
            world,
            &cands,
            &placements,
            &prepared.params,
            &prepared.symmetry,
            1,
            &|| {},
            &|| false,
        )
        .expect("rollouts")
    };
    let mut g = c.benchmark_group("mujoco");
    g.sample_size(10);
    g.throughput(Throughput::Elements(placed as u64));
    for (name, world) in [
        ("rollouts_dish_rack_medium", &mujoco),
        ("rapier_baseline_rollouts_dish_rack_medium", &rapier),
    ] {
        g.bench_function(name, |b| b.iter(|| run(world.as_ref())));
    }
    // The same rollouts with physics steps as the unit: the engines end rollouts at
    // different steps (early exit), so this is the per-step cost, engine against engine.
    for (name, world) in [
        ("steps_dish_rack_medium", &mujoco),
        ("rapier_baseline_steps_dish_rack_medium", &rapier),
    ] {
        let steps: usize = run(world.as_ref()).iter().map(|r| r.steps).sum();
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(name, |b| b.iter(|| run(world.as_ref())));
    }
    g.throughput(Throughput::Elements(cands.len() as u64));
    g.bench_function("verify_dish_rack_medium", |b| {
        b.iter(|| {
            spots_core::verify(&src, &MujocoBackend, &VerifyOptions::default(), &|_| {})
                .expect("verify")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

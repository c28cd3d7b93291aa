//! MuJoCo backend benchmarks: rollouts per second on the shipped `dish_rack_medium` scene
//! (600 candidates, 332 placed; plates and a rack of convex hulls), with the rapier
//! backend's rollouts of the same candidates as the baseline of the same run; the same
//! rollouts counted in physics steps (`steps_*`: the per-step cost of each engine, since
//! they end rollouts at different steps); and the full `verify` of the scene. The
//! `mesh_heavy` group is the same rack with every part a convex hull (an inline mesh) and a
//! plate of 32 convex hulls (wedges of a dish): MuJoCo's steps against rapier's, each
//! rollout alone, and rapier's in lanes.
//!
//! `cargo bench -p spots-physics --features mujoco --bench mujoco`

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use spots_core::candidates::{self, Candidate, Placement};
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::VerifyOptions;
use spots_core::prepare::PreparedScene;
use spots_core::rollout;
use spots_physics::{MujocoBackend, RapierBackend};

fn scene_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/dish_rack_medium.json")
}

/// The scene prepared, its candidates and where each is placed.
fn setup(src: &spots_core::SceneSource) -> (PreparedScene, Vec<Candidate>, Vec<Placement>) {
    let prepared = PreparedScene::new(src).expect("prepare");
    let cands = candidates::generate(&prepared, &src.scene.candidates).expect("candidates");
    let placements = cands
        .iter()
        .map(|c| candidates::place(&prepared, c))
        .collect();
    (prepared, cands, placements)
}

fn bench(c: &mut Criterion) {
    let src = spots_core::load_scene(&scene_path()).expect("scene");
    let (prepared, cands, placements) = setup(&src);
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

/// `dish_rack_medium` with every rack and table part a convex hull (an inline mesh of its
/// box's corners) and the plate a compound of 32 hull wedges (0.12 m radius, 12 mm thick at
/// the centre, 3 mm at the rim), written into `dir`.
fn mesh_heavy_scene(dir: &Path) -> std::path::PathBuf {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene_path()).expect("scene")).expect("json");
    let hull = |vertices: Vec<[f64; 3]>, faces: Vec<[usize; 3]>| serde_json::json!({"type": "mesh", "vertices": vertices, "faces": faces});
    let cube_faces = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    for object in v["objects"].as_array_mut().expect("objects") {
        for part in object["geometry"]["parts"].as_array_mut().expect("parts") {
            let size: Vec<f64> =
                serde_json::from_value(part["geometry"]["size"].clone()).expect("box");
            let corners: Vec<[f64; 3]> = (0..8)
                .map(|i| {
                    std::array::from_fn(|k| {
                        if i >> k & 1 == 1 {
                            size[k] / 2.0
                        } else {
                            -size[k] / 2.0
                        }
                    })
                })
                .collect();
            part["geometry"] = hull(corners, cube_faces.clone());
        }
    }
    let n = 32;
    let (r, centre, rim) = (0.12, 0.006, 0.0015);
    let wedges: Vec<serde_json::Value> = (0..n)
        .map(|k| {
            let a = |j: usize| (j as f64) * std::f64::consts::TAU / n as f64;
            let (a0, a1) = (a(k), a(k + 1));
            let vertices = vec![
                [0.0, 0.0, centre],
                [r * a0.cos(), r * a0.sin(), rim],
                [r * a1.cos(), r * a1.sin(), rim],
                [0.0, 0.0, -centre],
                [r * a0.cos(), r * a0.sin(), -rim],
                [r * a1.cos(), r * a1.sin(), -rim],
            ];
            let faces = vec![
                [0, 1, 2],
                [3, 5, 4],
                [0, 3, 4],
                [0, 4, 1],
                [1, 4, 5],
                [1, 5, 2],
                [2, 5, 3],
                [2, 3, 0],
            ];
            serde_json::json!({"geometry": hull(vertices, faces)})
        })
        .collect();
    v["target"]["geometry"] = serde_json::json!({"type": "compound", "parts": wedges});
    let file = dir.join("mesh_heavy.json");
    std::fs::write(&file, serde_json::to_string(&v).expect("json")).expect("write");
    file
}

fn mesh_heavy(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let src = spots_core::load_scene(&mesh_heavy_scene(dir.path())).expect("mesh-heavy scene");
    let (prepared, cands, mut placements) = setup(&src);
    assert_eq!(prepared.target.parts.len(), 32, "a plate of 32 hulls");
    // The first 64 placed candidates.
    let mut kept = 0;
    for p in &mut placements {
        if matches!(p, Placement::Placed(_)) {
            kept += 1;
            if kept > 64 {
                *p = Placement::Blocked;
            }
        }
    }
    let mujoco = MujocoBackend.build_world(&prepared).expect("mujoco world");
    let rapier = RapierBackend::default()
        .build_world(&prepared)
        .expect("rapier world");
    let run = |world: &dyn spots_core::physics::PhysicsWorld, lanes: usize| {
        rollout::run_all(
            world,
            &cands,
            &placements,
            &prepared.params,
            &prepared.symmetry,
            lanes,
            &|| {},
            &|| false,
        )
        .expect("rollouts")
    };
    let mut g = c.benchmark_group("mesh_heavy");
    g.sample_size(10);
    for (name, world, lanes) in [
        ("mujoco_steps", &mujoco, 1),
        ("rapier_steps", &rapier, 1),
        ("rapier_steps_in_lanes", &rapier, 8),
    ] {
        let rs = run(world.as_ref(), lanes);
        let steps: usize = rs.iter().map(|r| r.steps).sum();
        let stable = rs.iter().filter(|r| r.stable).count();
        eprintln!(
            "mesh_heavy/{name}: {steps} steps, {stable} of {} placed stable",
            kept.min(64)
        );
        g.throughput(Throughput::Elements(steps as u64));
        g.bench_function(name, |b| b.iter(|| run(world.as_ref(), lanes)));
    }
    g.finish();
}

criterion_group!(benches, bench, mesh_heavy);
criterion_main!(benches);

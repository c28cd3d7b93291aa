//! Rapier backend benchmarks: rollouts per second, the full `verify` of the shipped
//! `dish_rack_medium` scene (600 candidates), and coarse to fine against every candidate
//! (`search/{rack}/coarse_to_fine` against `search/{rack}/exhaustive`, no reasoner, on the
//! three shipped dish racks; the baseline is the exhaustive run of the same rack).
//!
//! `cargo bench -p spots-physics --bench rapier`

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use spots_core::candidates::{self, Placement};
use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::VerifyOptions;
use spots_core::prepare::PreparedScene;
use spots_core::rollout;
use spots_physics::RapierBackend;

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
    let world = RapierBackend::default()
        .build_world(&prepared)
        .expect("world");

    let mut g = c.benchmark_group("rapier");
    g.sample_size(10);
    g.throughput(Throughput::Elements(placed as u64));
    g.bench_function("rollouts_dish_rack_medium", |b| {
        b.iter(|| {
            rollout::run_all(
                world.as_ref(),
                &cands,
                &placements,
                &prepared.params,
                &prepared.symmetry,
                &|| {},
                &|| false,
            )
            .expect("rollouts")
        })
    });
    g.throughput(Throughput::Elements(cands.len() as u64));
    g.bench_function("verify_dish_rack_medium", |b| {
        b.iter(|| {
            spots_core::verify(
                &src,
                &RapierBackend::default(),
                &VerifyOptions::default(),
                &|_| {},
            )
            .expect("verify")
        })
    });
    g.finish();

    let mut g = c.benchmark_group("search");
    g.sample_size(10);
    for rack in ["small", "medium", "large"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../assets/scenes/dish_rack_{rack}.json"));
        let src = spots_core::load_scene(&p).expect("scene");
        for (name, exhaustive) in [("exhaustive", true), ("coarse_to_fine", false)] {
            let opts = VerifyOptions {
                exhaustive: Some(exhaustive),
                ..VerifyOptions::default()
            };
            let run = spots_core::verify(&src, &RapierBackend::default(), &opts, &|_| {})
                .expect("verify");
            eprintln!(
                "search/{rack}/{name}: {} of {} candidates simulated",
                run.result.stats.simulated, run.result.stats.tested
            );
            g.bench_function(format!("{rack}/{name}"), |b| {
                b.iter(|| {
                    spots_core::verify(&src, &RapierBackend::default(), &opts, &|_| {})
                        .expect("verify")
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

//! Shards compose exactly: for 1, 2 and 7 shards, on two scenes and both backends, the
//! combined result equals a single exhaustive `verify`, apart from timing statistics; partials
//! survive a JSON round trip bit for bit; and partials that do not make up one query are
//! refused with the field named.

mod common;
use common::comparable;

use std::path::{Path, PathBuf};

use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::{Query, VerifyOptions};
use spots_core::shard::{Partial, Shard};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn backends() -> Vec<Box<dyn PhysicsBackend>> {
    spots_physics::backend_names()
        .into_iter()
        .map(|n| spots_physics::backend_by_name(n).expect("listed backend"))
        .collect()
}

#[test]
fn any_sharding_gives_the_single_verify_result() {
    // Shards simulate every candidate: they equal an exhaustive verify.
    let opts = VerifyOptions {
        seed: Some(3),
        exhaustive: Some(true),
        ..VerifyOptions::default()
    };
    let scenes = [
        root().join("assets/scenes/dish_rack_small.json"),
        root().join("assets/scenes/bookshelf_two_tier.json"),
    ];
    let backends = backends();
    // Both engines in the workspace's test run (spots-cli turns the mujoco feature on).
    assert_eq!(backends.len(), if cfg!(feature = "mujoco") { 2 } else { 1 });
    for path in &scenes {
        let src = spots_core::load_scene(path).expect("scene");
        for backend in &backends {
            let single = spots_core::verify(&src, backend.as_ref(), &opts, &|_| {})
                .expect("verify")
                .result;
            assert!(
                single.stats.stable > 0,
                "{}: nothing stable",
                path.display()
            );
            let want = comparable(&single);
            let query = Query::prepare(&src, backend.as_ref(), &opts).expect("prepare");
            for n in [1, 2, 7] {
                // Shards in reverse order, through JSON: order and transport do not matter.
                let parts: Vec<Partial> = (1..=n)
                    .rev()
                    .map(|k| {
                        let p = query
                            .shard(Shard::new(k, n).unwrap(), &|_| {}, None)
                            .expect("shard");
                        let back = Partial::from_json(&p.to_json().unwrap(), None).unwrap();
                        assert_eq!(back, p, "JSON round trip is exact");
                        back
                    })
                    .collect();
                let combined = query.combine(&parts, &opts).expect("combine");
                assert_eq!(
                    comparable(&combined),
                    want,
                    "{} on {}: {n} shards differ from one verify",
                    path.display(),
                    backend.name()
                );
            }
            // Chosen indices rather than shards compose the same way.
            let total = query.candidates().len();
            let (a, b): (Vec<usize>, Vec<usize>) = (0..total).partition(|i| i % 3 == 0);
            let parts = [
                query.partial(&b, &|_| {}, None).unwrap(),
                query.partial(&a, &|_| {}, None).unwrap(),
            ];
            assert_eq!(comparable(&query.combine(&parts, &opts).unwrap()), want);
        }
    }
}

#[test]
fn partials_that_are_not_one_query_are_refused() {
    let path = root().join("tests/scenes/box_on_edge.json");
    let src = spots_core::load_scene(&path).expect("scene");
    let backend = spots_physics::RapierBackend::default();
    let opts = VerifyOptions::default();
    let query = Query::prepare(&src, &backend, &opts).unwrap();
    let shard = |k, n| {
        query
            .shard(Shard::new(k, n).unwrap(), &|_| {}, None)
            .unwrap()
    };
    let err = |parts: &[Partial]| {
        let e = query.combine(parts, &opts).expect_err("refused");
        assert!(e.is_bad_input(), "{e}");
        e.to_string()
    };

    // A shard missing: the candidates and the shard are named.
    let e = err(&[shard(1, 3), shard(3, 3)]);
    assert!(
        e.contains("in no partial") && e.contains("shards missing: 2/3"),
        "{e}"
    );
    // A candidate twice.
    let e = err(&[shard(1, 2), shard(2, 2), shard(1, 2)]);
    assert!(e.contains("partials[2].rollouts[0].index"), "{e}");
    assert!(e.contains("also in partials[0]"), "{e}");
    // Another seed is another query.
    let other = Query::prepare(
        &src,
        &backend,
        &VerifyOptions {
            seed: Some(99),
            ..VerifyOptions::default()
        },
    )
    .unwrap();
    let foreign = other
        .shard(Shard::new(1, 1).unwrap(), &|_| {}, None)
        .unwrap();
    let e = err(&[foreign]);
    assert!(
        e.contains("partials[0].fingerprint") && e.contains("seed 99"),
        "{e}"
    );
    // An index out of range, and a partial from a file is named by its file.
    let mut p = shard(1, 1);
    p.rollouts[0].index = 10_000;
    p.source = Some(PathBuf::from("part-1.json"));
    let e = err(&[p]);
    assert!(e.starts_with("part-1.json: rollouts[0].index"), "{e}");
    // Asking for a candidate that does not exist.
    let e = query.partial(&[0, 5000], &|_| {}, None).unwrap_err();
    assert!(
        e.is_bad_input() && e.to_string().contains("candidate 5000"),
        "{e}"
    );
}

#[test]
fn a_cancelled_shard_stops() {
    let path = root().join("assets/scenes/dish_rack_small.json");
    let src = spots_core::load_scene(&path).expect("scene");
    let backend = spots_physics::RapierBackend::default();
    let query = Query::prepare(&src, &backend, &VerifyOptions::default()).unwrap();
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let e = query
        .shard(Shard::new(1, 1).unwrap(), &|_| {}, Some(&cancel))
        .unwrap_err();
    assert!(matches!(e, spots_core::SpotsError::Cancelled), "{e}");
}

//! The examples benchmark (`spots_reason::examples_benchmark`) on a small seeded subset: it
//! is reproducible, and examples plus a held-out household prior beat chance and the labels
//! alone. The full figures are in docs/reasoning.md.

mod common;

use spots_reason::{examples_benchmark, examples_scenarios};

#[test]
fn examples_benchmark_is_reproducible_and_beats_the_baselines() {
    let path = common::repo().join("../shared/datasets/housekeep-dev.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!("SKIPPED: {} is absent", path.display());
        return;
    };
    let Some(r) = common::reasoner() else { return };
    let a = examples_scenarios(&text, "dev", 7, 10).expect("scenarios");
    let b = examples_scenarios(&text, "dev", 7, 10).expect("scenarios");
    assert_eq!(
        serde_json::to_string(&a).ok(),
        serde_json::to_string(&b).ok()
    );
    assert_eq!(a.len(), 20);
    for s in &a {
        assert!((2..=5).contains(&s.receptacles.len()), "{}", s.room);
        assert!(
            s.receptacles
                .iter()
                .all(|r| (2..=4).contains(&r.contents.len()))
        );
        assert!((4..=8).contains(&s.held_out.len()));
        // No held-out object is also an example.
        for (t, right) in &s.held_out {
            assert!(!right.is_empty());
            assert!(
                s.receptacles
                    .iter()
                    .all(|r| r.contents.iter().all(|c| &c.label != t))
            );
        }
    }
    let report = examples_benchmark(&text, "dev", r, 7, 10).expect("benchmark");
    let acc = |v: &str| {
        report
            .scores
            .iter()
            .find(|s| s.variant.starts_with(v))
            .map(|s| s.accuracy)
            .expect(v)
    };
    eprintln!("{report:#?}");
    let full = acc("examples + prior from the other half");
    assert!(
        full > report.chance + 0.2,
        "{full} vs chance {}",
        report.chance
    );
    assert!(full > acc("labels only"), "{full}");
    assert!(acc("examples + prior + instruction") >= full - 0.02);
}

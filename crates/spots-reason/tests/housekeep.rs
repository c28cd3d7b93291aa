//! The embedded reasoner on Housekeep's human annotations (`shared/datasets/housekeep-dev.json`).

mod common;

use std::path::PathBuf;

use spots_reason::{
    HouseholdPrior, HousekeepOptions, RankedReceptacle, Ranking, ReasonError, ReasonQuery,
    Reasoner, housekeep_map, housekeep_map_folds,
};

fn dataset() -> Option<PathBuf> {
    let path = common::repo().join("../shared/datasets/housekeep-dev.json");
    if path.is_file() {
        Some(path)
    } else {
        eprintln!("SKIPPED: {} is absent", path.display());
        None
    }
}

/// The embedded reasoner without its household prior measures 0.744 on the full dev file
/// (see docs/reasoning.md); the floor leaves room for small numeric differences between
/// machines, not for regressions.
const MAP_FLOOR: f64 = 0.72;

/// Issue #11's bar for the reasoner with a household prior, scored on objects the prior has
/// not seen (5-fold cross-validation by object); it measures 0.861.
const MAP_WITH_PRIOR_FLOOR: f64 = 0.85;

/// Chance level for this metric: receptacles in alphabetical order (no knowledge at all).
struct Alphabetical;

impl Reasoner for Alphabetical {
    fn name(&self) -> &str {
        "alphabetical"
    }
    fn rank(&self, q: &ReasonQuery) -> Result<Ranking, ReasonError> {
        Ok(Ranking::new(
            "alphabetical",
            q.receptacles
                .iter()
                .map(|r| RankedReceptacle {
                    name: r.name.clone(),
                    score: 0.0,
                    rationale: String::new(),
                })
                .collect(),
        ))
    }
}

#[test]
fn housekeep_map_is_above_the_floor() {
    let (Some(path), Some(reasoner)) = (dataset(), common::reasoner()) else {
        return;
    };
    // The built-in prior was made from this file: scored as shipped it would be scored on
    // what it memorised. Without the prior here; with it, cross-validated, below.
    let plain = reasoner.with_household(None);
    let report = housekeep_map(&path, &plain).expect("housekeep runs");
    eprintln!(
        "housekeep mAP {:.4} over {} pairs ({} objects) in {:.1} s",
        report.map, report.pairs, report.objects, report.seconds
    );
    assert!(report.pairs > 1000, "{} pairs", report.pairs);
    assert!(
        report.map >= MAP_FLOOR,
        "mAP {:.4} fell below {MAP_FLOOR}",
        report.map
    );
    let chance = housekeep_map(&path, &Alphabetical).expect("baseline runs");
    eprintln!("alphabetical baseline mAP {:.4}", chance.map);
    assert!(
        report.map > chance.map + 0.15,
        "mAP {:.4} is not clearly above the alphabetical baseline {:.4}",
        report.map,
        chance.map
    );
}

#[test]
fn household_prior_generalises_to_objects_it_has_not_seen() {
    let (Some(path), Some(reasoner)) = (dataset(), common::reasoner()) else {
        return;
    };
    let text = std::fs::read_to_string(&path).expect("read");
    let own = reasoner.with_household(Some(
        HouseholdPrior::from_housekeep(&text, "housekeep-dev.json").expect("prior"),
    ));
    let report =
        housekeep_map_folds(&path, &own, 5, &HousekeepOptions::default()).expect("folds run");
    eprintln!(
        "housekeep mAP with a household prior, 5-fold by object: {:.4} over {} pairs",
        report.map, report.pairs
    );
    assert!(
        report.map >= MAP_WITH_PRIOR_FLOOR,
        "mAP {:.4} fell below {MAP_WITH_PRIOR_FLOOR}",
        report.map
    );
    // The built-in table is this file's (scripts/make-household-prior.py): same objects.
    let builtin = reasoner
        .household()
        .expect("the default reasoner has the built-in prior");
    assert_eq!(
        builtin.objects().len(),
        HouseholdPrior::from_housekeep(&text, "x")
            .expect("prior")
            .objects()
            .len()
    );
    assert!(housekeep_map_folds(&path, &own, 1, &HousekeepOptions::default()).is_err());
}

/// The precomputed question embeddings of the built-in prior are what the installed model
/// computes (else the reasoner would silently compute them itself, slowly).
#[test]
fn shipped_question_embeddings_match_the_model() {
    let Some(reasoner) = common::reasoner() else {
        return;
    };
    let bytes = std::fs::read(common::repo().join("assets/reasoning/household-questions.f32"))
        .expect("household-questions.f32");
    let table = HouseholdPrior::builtin().expect("built-in prior");
    let dim = spots_reason::EMBEDDING_DIM;
    assert_eq!(
        bytes.len(),
        table.objects().len() * dim * 4,
        "one embedding per object"
    );
    for (o, chunk) in table.objects().iter().zip(bytes.chunks_exact(dim * 4)) {
        let shipped: Vec<f32> = chunk
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let fresh = reasoner
            .embedder()
            .embed(&spots_reason::EmbeddedReasoner::prior_question(o))
            .expect("embeds");
        let cos = spots_reason::cosine(&shipped, &fresh);
        assert!(
            cos > 1.0 - 1e-4,
            "{o}: cosine {cos}; rerun cargo run -p spots-reason --release --example household_embeddings"
        );
    }
}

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

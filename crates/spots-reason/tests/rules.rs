//! Rules from the household's examples and from instructions (issue #11): the failure kinds
//! of the issue as regression tests, and the hand-written development set
//! `tests/data/rules-dev.json` as a floor.

mod common;

use std::collections::BTreeMap;

use serde::Deserialize;
use spots_reason::{ObjectDesc, ReasonQuery, Reasoner, Receptacle};

#[derive(Deserialize)]
struct Dev {
    scenarios: Vec<Scenario>,
}

#[derive(Deserialize)]
struct Scenario {
    kind: String,
    #[serde(default)]
    instruction: String,
    receptacles: Vec<Receptacle>,
    held_out: Vec<Held>,
}

#[derive(Deserialize)]
struct Held {
    target: ObjectDesc,
    answer: String,
}

fn dev() -> Dev {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rules-dev.json");
    serde_json::from_str(&std::fs::read_to_string(&path).expect("rules-dev.json")).expect("parses")
}

fn query(s: &Scenario, target: &ObjectDesc, instruction: &str) -> ReasonQuery {
    ReasonQuery {
        id: None,
        target: target.clone(),
        receptacles: s.receptacles.clone(),
        instruction: instruction.to_owned(),
    }
}

/// Receptacles as (label, contents labels); the name is the label with `_` for spaces.
type Recs<'a> = &'a [(&'a str, &'a [&'a str])];

/// The best receptacle for `target` among `recs`.
fn best(r: &dyn Reasoner, recs: Recs<'_>, target: &str, instruction: &str) -> String {
    let q = ReasonQuery {
        id: None,
        target: ObjectDesc::new(target),
        receptacles: recs
            .iter()
            .map(|(name, contents)| {
                contents
                    .iter()
                    .fold(Receptacle::new(name.replace(' ', "_"), *name), |r, c| {
                        r.holding(ObjectDesc::new(*c))
                    })
            })
            .collect(),
        instruction: instruction.to_owned(),
    };
    let ranking = r.rank(&q).expect("ranks");
    ranking.ranked[0].name.clone()
}

#[test]
fn contents_outweigh_the_receptacle_label() {
    let Some(r) = common::reasoner() else { return };
    let cases: [(Recs<'_>, &str, &str); 4] = [
        (
            &[
                ("top rack", &["granola", "bagels"]),
                ("cardboard box", &["Yukon Gold potato", "sweet potato"]),
            ],
            "Cheerios",
            "top_rack",
        ),
        (
            &[
                ("big bowl", &["tangerine", "pear"]),
                ("fridge", &["water", "orange juice"]),
            ],
            "grapes",
            "big_bowl",
        ),
        (
            &[
                ("top shelf", &["paprika", "cumin"]),
                ("bottom shelf", &["brown rice", "oats"]),
            ],
            "garlic powder",
            "top_shelf",
        ),
        (
            &[
                ("desk", &["smartphone", "Chromecast"]),
                ("ottoman", &["toys"]),
            ],
            "Nintendo Switch",
            "desk",
        ),
    ];
    for (recs, target, want) in cases {
        assert_eq!(best(r, recs, target, ""), want, "{target}");
    }
}

#[test]
fn a_shared_word_does_not_outweigh_the_set() {
    let Some(r) = common::reasoner() else { return };
    let recs: Recs<'_> = &[
        ("drawer", &["spoon", "knife"]),
        (
            "trash can",
            &["compostable fork", "paper napkin", "banana peel"],
        ),
    ];
    assert_eq!(best(r, recs, "fork", ""), "drawer");
}

#[test]
fn an_attribute_rule_is_learned_from_the_contents() {
    let Some(r) = common::reasoner() else { return };
    let d = dev();
    let s = d
        .scenarios
        .iter()
        .find(|s| s.kind == "attribute rule")
        .expect("an attribute scenario");
    for h in &s.held_out {
        let ranking = r.rank(&query(s, &h.target, "")).expect("ranks");
        assert_eq!(
            ranking.ranked[0].name, h.answer,
            "{:?}: {:?}",
            h.target, ranking.ranked
        );
        assert!(
            ranking.ranked[0]
                .rationale
                .contains("rule from the contents"),
            "{}",
            ranking.ranked[0].rationale
        );
    }
}

#[test]
fn an_instruction_is_applied_per_object() {
    let Some(r) = common::reasoner() else { return };
    let recs: Recs<'_> = &[("basket", &[]), ("drawer", &[])];
    let i = "put clothes in the basket and toys in the drawer";
    assert_eq!(best(r, recs, "shirt", i), "basket");
    assert_eq!(best(r, recs, "teddy bear", i), "drawer");
    // The rationale says which rule applied.
    let q = ReasonQuery {
        id: None,
        target: ObjectDesc::new("wooden toy train"),
        receptacles: vec![
            Receptacle::new("basket", "basket"),
            Receptacle::new("drawer", "drawer"),
        ],
        instruction: i.into(),
    };
    let ranking = r.rank(&q).expect("ranks");
    assert_eq!(ranking.ranked[0].name, "drawer");
    assert!(
        ranking.ranked[0].rationale.contains("toys in the drawer"),
        "{}",
        ranking.ranked[0].rationale
    );
}

#[test]
fn a_criterion_word_without_attributes_keeps_the_instruction() {
    let Some(r) = common::reasoner() else { return };
    let recs: Recs<'_> = &[("hamper", &[]), ("basket", &[])];
    let i = "Light-colored clothes in the hamper, dark ones in the basket";
    assert_eq!(best(r, recs, "white shirt", i), "hamper");
    assert_eq!(best(r, recs, "black jeans", i), "basket");
    assert_eq!(best(r, recs, "navy sweater", i), "basket");
}

/// Accuracy per kind and overall on the development set; with and without instructions.
#[test]
fn development_set_floor() {
    let Some(r) = common::reasoner() else { return };
    let d = dev();
    let mut per_kind: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut scenario_acc = Vec::new();
    for s in &d.scenarios {
        let mut ok = 0;
        for h in &s.held_out {
            let ranking = r.rank(&query(s, &h.target, &s.instruction)).expect("ranks");
            let hit = ranking.ranked[0].name == h.answer;
            if !hit {
                eprintln!(
                    "miss [{}] {:?} -> {} (want {})",
                    s.kind, h.target.label, ranking.ranked[0].name, h.answer
                );
            }
            ok += usize::from(hit);
            let e = per_kind.entry(s.kind.as_str()).or_default();
            e.0 += usize::from(hit);
            e.1 += 1;
        }
        scenario_acc.push(ok as f64 / s.held_out.len() as f64);
    }
    let mean = scenario_acc.iter().sum::<f64>() / scenario_acc.len() as f64;
    for (k, (ok, n)) in &per_kind {
        eprintln!("{k:>36}: {ok}/{n}");
    }
    eprintln!("rules-dev accuracy (mean over scenarios): {mean:.3}");
    assert!(mean >= 0.85, "rules-dev accuracy {mean:.3}");
}

/// On the development scenarios that have an instruction, the instruction helps: accuracy
/// with it is higher than with it removed, and never lower on any scenario.
#[test]
fn instructions_help_and_never_hurt_on_the_development_set() {
    let Some(r) = common::reasoner() else { return };
    let d = dev();
    let (mut with, mut without, mut n) = (0usize, 0usize, 0usize);
    for s in d.scenarios.iter().filter(|s| !s.instruction.is_empty()) {
        let (mut w, mut wo) = (0, 0);
        for h in &s.held_out {
            let a = r.rank(&query(s, &h.target, &s.instruction)).expect("ranks");
            let b = r.rank(&query(s, &h.target, "")).expect("ranks");
            w += usize::from(a.ranked[0].name == h.answer);
            wo += usize::from(b.ranked[0].name == h.answer);
        }
        assert!(
            w >= wo,
            "{:?}: {w} right with the instruction, {wo} without",
            s.instruction
        );
        with += w;
        without += wo;
        n += s.held_out.len();
    }
    eprintln!("with instructions {with}/{n}, without {without}/{n}");
    assert!(
        n > 0 && with > without,
        "with {with}, without {without} of {n}"
    );
}

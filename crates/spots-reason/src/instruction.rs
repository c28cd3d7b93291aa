//! Instructions read as per-object rules: "put clothes in the basket and toys in the drawer",
//! "light-coloured clothes in the hamper, dark ones in the basket", "everything else on the
//! shelf".
//!
//! [`placement_rules`] splits an instruction into clauses and keeps those that name one of the
//! query's receptacles after a preposition ("in", "on", "into", ...). What comes before the
//! preposition, less the verbs around it, is what the rule is about. The reasoner then applies
//! the one rule that matches the target (see `docs/reasoning.md`).

use crate::Receptacle;
use crate::criteria::normalise;

/// A rule of an instruction: objects like `what` go in receptacle `receptacle`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlacementRule {
    /// What the rule is about, e.g. `light colored clothes`; `None` for "everything else".
    pub what: Option<String>,
    /// Index of the receptacle in the query.
    pub receptacle: usize,
    /// The clause it was read from, as written (trimmed).
    pub clause: String,
}

/// Prepositions that introduce the place of a rule.
const PREPOSITIONS: &[&str] = &[
    "in", "on", "into", "onto", "inside", "to", "at", "under", "beside", "next to", "with",
];
/// Words stripped from the start of what a rule is about.
const LEADING: &[&str] = &[
    "please", "put", "place", "keep", "store", "move", "leave", "set", "stack", "hang", "sort",
    "all", "any", "the", "my", "our", "your", "then", "also", "and",
];
/// Words stripped from the end of what a rule is about.
const TRAILING: &[&str] = &[
    "go", "goes", "belong", "belongs", "should", "must", "can", "are", "is", "be", "get", "kept",
    "stored", "placed", "put", "always", "all",
];
/// The words of [`TRAILING`] that need a verb after them.
const MODALS: &[&str] = &["should", "must", "can"];
/// Phrases that make a rule the default for every object no other rule matches.
const REST: &[&str] = &[
    "everything else",
    "anything else",
    "the rest",
    "rest",
    "others",
    "the others",
    "other things",
    "everything",
    "anything",
];

/// The per-object rules of `instruction` over `receptacles`, in the order written. Empty when
/// no clause names a receptacle (then the instruction is a preference, such as "sort by
/// colour", or a hint, such as "put it with the fruit").
///
/// ```
/// use spots_reason::{Receptacle, placement_rules};
/// let recs = [Receptacle::new("basket", "basket"), Receptacle::new("drawer", "drawer")];
/// let rules = placement_rules("Put clothes in the basket and toys in the drawer", &recs);
/// assert_eq!(rules.len(), 2);
/// assert_eq!(rules[0].what.as_deref(), Some("clothes"));
/// assert_eq!(rules[1].receptacle, 1);
/// ```
pub fn placement_rules(instruction: &str, receptacles: &[Receptacle]) -> Vec<PlacementRule> {
    let mut rules: Vec<PlacementRule> = Vec::new();
    // A piece without a receptacle is carried into the next one: "salt and pepper go in the
    // cabinet" is one rule, not two.
    let mut carry = String::new();
    for piece in pieces(instruction) {
        let text = if carry.is_empty() {
            piece.clone()
        } else {
            format!("{carry} and {piece}")
        };
        match rule_in(&text, receptacles) {
            Some((what, receptacle)) => {
                carry.clear();
                let what = resolve(&what, rules.last().and_then(|r| r.what.as_deref()));
                rules.push(PlacementRule {
                    what,
                    receptacle,
                    clause: text.trim().to_owned(),
                });
            }
            None => carry = text,
        }
    }
    rules
}

/// Clauses split at sentence and list punctuation and at the word "and".
fn pieces(instruction: &str) -> Vec<String> {
    instruction
        .split(['.', ';', ',', ':', '!', '?', '\n'])
        .flat_map(|s| {
            let lower = format!(" {} ", s.to_lowercase());
            lower
                .split(" and ")
                .map(|p| p.trim().to_owned())
                .collect::<Vec<_>>()
        })
        .filter(|p| !p.is_empty())
        .collect()
}

/// The first receptacle named after a preposition in `clause`, and the words before it.
fn rule_in(clause: &str, receptacles: &[Receptacle]) -> Option<(String, usize)> {
    let words = tokens(clause);
    let text = format!(" {} ", words.join(" "));
    // Receptacle names match with their hyphens as spaces (as `normalise` writes them); the
    // subject keeps them until its leading verbs are stripped. Both texts have the same byte
    // offsets.
    let spaced = text.replace('-', " ");
    // Every mention of a receptacle that follows a preposition is a candidate; the longest
    // phrase wins ("top shelf" over "shelf"), then the earliest. A label shared by several
    // receptacles names none of them.
    let mut candidates: Vec<(usize, usize, usize)> = Vec::new(); // (phrase length, position, receptacle)
    for (i, r) in receptacles.iter().enumerate() {
        let mut phrases = vec![normalise(&r.name), normalise(&r.label)];
        phrases.dedup();
        for (k, p) in phrases.iter().enumerate() {
            if p.is_empty() {
                continue;
            }
            let shared = k == 1
                && receptacles
                    .iter()
                    .filter(|o| normalise(&o.label) == *p)
                    .count()
                    > 1;
            if shared {
                continue;
            }
            let needle = format!(" {p} ");
            let mut from = 0;
            while let Some(off) = spaced[from..].find(&needle) {
                candidates.push((p.split_whitespace().count(), from + off, i));
                from += off + 1;
            }
        }
    }
    candidates.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    candidates
        .into_iter()
        .find_map(|(_, at, receptacle)| subject_before(&text[..at]).map(|w| (w, receptacle)))
}

/// What a rule is about, from the words before its receptacle: they must end with a
/// preposition (and maybe an article and one more word); the subject is what precedes it,
/// less the verbs around it.
fn subject_before(text: &str) -> Option<String> {
    let mut before: Vec<&str> = text.split_whitespace().collect();
    while before
        .last()
        .is_some_and(|w| matches!(*w, "the" | "a" | "an" | "my" | "our" | "your"))
    {
        before.pop();
    }
    let prep_at = (0..before.len()).rev().find(|&j| {
        PREPOSITIONS.contains(&before[j])
            || (j > 0
                && PREPOSITIONS.contains(&format!("{} {}", before[j - 1], before[j]).as_str()))
    })?;
    // Only one word may sit between the preposition and the receptacle.
    if before.len() - prep_at > 2 {
        return None;
    }
    let mut what: Vec<&str> = before[..prep_at].to_vec();
    if what.last() == Some(&"next") {
        what.pop();
    }
    while what.first().is_some_and(|w| LEADING.contains(w)) {
        what.remove(0);
    }
    // A modal ends the subject only before a verb ("books can go on the shelf"): right before
    // the preposition it is part of the name ("the tomato soup can in the cabinet").
    let mut verb_stripped = false;
    while let Some(w) = what.last().filter(|w| TRAILING.contains(w)) {
        if MODALS.contains(w) && !verb_stripped {
            break;
        }
        verb_stripped = true;
        what.pop();
    }
    if what.is_empty() {
        return None;
    }
    // Hyphens only kept a word whole for the stripping above: "the set-top box" is about a
    // "set top box", not a "top box" to be set somewhere.
    Some(what.join(" ").replace('-', " "))
}

/// "ones" takes the noun of the rule before ("dark ones" after "light clothes" is "dark
/// clothes"); "everything else" and the like make a default rule (`None`).
fn resolve(what: &str, previous: Option<&str>) -> Option<String> {
    if REST.contains(&what) {
        return None;
    }
    let words: Vec<&str> = what.split_whitespace().collect();
    if let (Some(last), Some(prev)) = (words.last(), previous)
        && matches!(*last, "ones" | "one")
        && let Some(noun) = prev.split_whitespace().last()
    {
        let mut w: Vec<&str> = words[..words.len() - 1].to_vec();
        w.push(noun);
        return Some(w.join(" "));
    }
    Some(what.to_owned())
}

/// Lowercase words; punctuation becomes spaces, apart from a hyphen inside a word.
fn tokens(s: &str) -> Vec<String> {
    let chars: Vec<char> = s.to_lowercase().chars().collect();
    let alnum = |i: Option<&char>| i.is_some_and(|c| c.is_alphanumeric());
    chars
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            // A hyphen inside a word stays ("set-top box" is not "set" and "top box").
            let inner_hyphen =
                c == '-' && i > 0 && alnum(chars.get(i - 1)) && alnum(chars.get(i + 1));
            if c.is_alphanumeric() || c == '\'' || inner_hyphen {
                c
            } else {
                ' '
            }
        })
        .collect::<String>()
        .split_whitespace()
        .map(str::to_owned)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recs(names: &[(&str, &str)]) -> Vec<Receptacle> {
        names.iter().map(|(n, l)| Receptacle::new(*n, *l)).collect()
    }

    fn read(instruction: &str, r: &[Receptacle]) -> Vec<(Option<String>, usize)> {
        placement_rules(instruction, r)
            .into_iter()
            .map(|p| (p.what, p.receptacle))
            .collect()
    }

    #[test]
    fn reads_pairs_ellipsis_and_defaults() {
        let r = recs(&[
            ("hamper", "hamper"),
            ("basket", "laundry basket"),
            ("shelf", "shelf"),
        ]);
        assert_eq!(
            read(
                "Light-coloured clothes in the hamper, dark ones in the laundry basket",
                &r
            ),
            [
                (Some("light coloured clothes".to_owned()), 0),
                (Some("dark clothes".to_owned()), 1)
            ]
        );
        assert_eq!(
            read(
                "put socks in the basket and everything else on the shelf",
                &r
            ),
            [(Some("socks".to_owned()), 1), (None, 2)]
        );
        assert_eq!(
            read("Salt and pepper go on the shelf.", &r),
            [(Some("salt and pepper".to_owned()), 2)]
        );
    }

    #[test]
    fn a_hyphenated_word_is_not_a_verb() {
        // "set" leads a rule as a verb ("set the cups on the table"), not inside "set-top".
        let r = recs(&[("cabinet", "bottom cabinet"), ("console", "console table")]);
        assert_eq!(
            read(
                "Put the spatula in the bottom cabinet; the set-top box and the speaker in \
                 the console table. Set the cups on the console-table.",
                &r
            ),
            [
                (Some("spatula".to_owned()), 0),
                (Some("set top box and the speaker".to_owned()), 1),
                (Some("cups".to_owned()), 1),
            ]
        );
    }

    #[test]
    fn a_modal_needs_a_verb() {
        let r = recs(&[("cabinet", "bottom cabinet"), ("shelf", "shelf")]);
        assert_eq!(
            read(
                "Put the tomato soup can in the bottom cabinet; books can go on the shelf, \
                 pens should be kept on the shelf",
                &r
            ),
            [
                (Some("tomato soup can".to_owned()), 0),
                (Some("books".to_owned()), 1),
                (Some("pens".to_owned()), 1),
            ]
        );
    }

    #[test]
    fn names_and_shared_labels() {
        let r = recs(&[("top_shelf", "shelf"), ("bottom_shelf", "shelf")]);
        assert_eq!(
            read("spices go on the top shelf", &r),
            [(Some("spices".to_owned()), 0)]
        );
        // "the shelf" could be either: no rule.
        assert!(read("spices go on the shelf", &r).is_empty());
    }

    #[test]
    fn preferences_and_hints_are_not_rules() {
        let r = recs(&[("a", "bowl"), ("b", "box")]);
        assert!(read("sort by colour", &r).is_empty());
        assert!(read("put it with the fruit", &r).is_empty());
        // A receptacle word that is not the place of anything.
        assert!(read("the bowl is pretty", &r).is_empty());
        assert!(read("", &r).is_empty());
    }
}

//! The embedded reasoner: offline, deterministic, nothing to configure. A receptacle's score
//! has up to five parts (`docs/reasoning.md`, "How the embedded reasoner works"):
//!
//! 1. its label: the fit of "Where do you keep the {target}?" to "In the {room}, on or in
//!    the {receptacle}." (all-MiniLM-L6-v2 embeddings), plus a storage prior;
//! 2. the household prior ([`HouseholdPrior`]): other households' votes for objects like the
//!    target, where it knows every receptacle;
//! 3. rules from examples: the target against the centroid of what the receptacle holds,
//!    and attributes on which the contents agree (colours compared in OKLab);
//! 4. the instruction's per-object rules ([`crate::placement_rules`]);
//! 5. otherwise a criterion the instruction names ("sort by colour"), or its relatedness.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use crate::colour;
use crate::criteria::{CRITERIA, Criterion, criteria_in, normalise};
use crate::embed::Embedder;
use crate::household::{HouseholdPrior, PriorState};
use crate::instruction::{PlacementRule, placement_rules};
use crate::{
    ObjectDesc, RankedReceptacle, Ranking, ReasonError, ReasonQuery, Reasoner, Receptacle,
};

/// Name reported in [`Ranking::reasoner`].
pub const EMBEDDED_NAME: &str = "embedded";

/// Weight of a receptacle's own label against its contents when it has contents: the
/// household's own examples decide, the label breaks near-ties.
const LABEL_WEIGHT: f64 = 0.05;
/// Weight of the storage prior: how much a receptacle looks like a place to keep things.
const STORAGE_WEIGHT: f64 = 0.3;
/// The text a receptacle is compared with for the storage prior.
const STORAGE_PROBE: &str = "furniture for storing things";
/// Attribute keys that say which room a receptacle is in.
const ROOM_KEYS: &[&str] = &["room", "location"];
/// How many of the contents most like the target a rationale names.
const CONTENT_NAMED: usize = 2;
/// Weight of the instruction's relatedness when it names no criterion.
const INSTRUCTION_WEIGHT: f64 = 0.5;
/// Weight of plain relatedness when a criterion decides (it only breaks near-ties).
const TIEBREAK_WEIGHT: f64 = 0.1;
/// What an applicable rule of the instruction adds to its receptacle's score: enough to
/// decide, since the user said so.
const RULE_BONUS: f64 = 1.0;
/// How well a rule's subject must match the target (embedding similarity of the two texts,
/// plus or minus [`LIGHTNESS_WEIGHT`]) for the rule to apply when no rule for another
/// receptacle competes with it.
const RULE_MIN_MATCH: f64 = 0.35;
/// The same when rules for other receptacles compete: the best must then also lead the
/// best of those by [`RULE_MARGIN`].
const RULE_MIN_MATCH_RIVALLED: f64 = 0.2;
/// How far the best rule must lead the best rule for another receptacle.
const RULE_MARGIN: f64 = 0.05;
/// The lead over the best rule for another receptacle at which a rule gets its whole
/// [`RULE_BONUS`]; below it, the bonus is in proportion.
const RULE_FULL_MARGIN: f64 = 0.2;
/// What agreeing (or disagreeing) on light versus dark adds to (or takes from) a rule's match.
const LIGHTNESS_WEIGHT: f64 = 0.3;
/// Weight of an attribute rule learned from the contents (a similarity difference in [-1, 1]).
const ATTRIBUTE_WEIGHT: f64 = 1.0;
/// How much more alike an attribute's values must be within the receptacles than across
/// them for the attribute to be a rule; the rule's strength grows to 1 at twice this.
const ATTRIBUTE_MARGIN: f64 = 0.15;

/// Weight of the household prior (a vote share in [0, 1]) for a receptacle without
/// examples.
const PRIOR_WEIGHT: f64 = 3.0;
/// The same for a receptacle with examples, when the examples do not decide (see
/// [`DECISIVE_LEAD`]): the household's own examples weigh more than other households' votes.
const PRIOR_WEIGHT_WITH_EXAMPLES: f64 = 1.0;
/// The lead (in rule score) of the best receptacle's examples over the next at which the
/// examples decide alone and the prior no longer counts; below it the prior counts in
/// proportion.
const DECISIVE_LEAD: f64 = 0.2;

/// The default reasoner: sentence embeddings plus attribute matching. See the module docs.
///
/// It owns its model and an embedding cache, so repeated labels cost nothing; it is
/// `Send + Sync` and can be shared between threads.
#[derive(Debug, Clone)]
pub struct EmbeddedReasoner {
    embedder: Arc<Embedder>,
    prior: Option<Arc<PriorState>>,
}

impl EmbeddedReasoner {
    /// Loads the model from the default location (see [`crate::find_model_dir`]), with the
    /// built-in household prior ([`HouseholdPrior::builtin`]).
    ///
    /// # Errors
    /// [`ReasonError::ModelMissing`], naming the install command, when the files are absent.
    pub fn new() -> Result<Self, ReasonError> {
        Self::with_embedder(Embedder::from_default_location()?)
    }

    /// Loads the model from a folder holding `model.safetensors`, `tokenizer.json` and
    /// `config.json`, with the built-in household prior.
    ///
    /// # Errors
    /// As [`Embedder::load`].
    pub fn from_dir(dir: &Path) -> Result<Self, ReasonError> {
        Self::with_embedder(Embedder::load(dir)?)
    }

    /// Wraps an already loaded embedder, with the built-in household prior.
    ///
    /// # Errors
    /// [`ReasonError::Json`] if the built-in prior is malformed (a build error, checked by
    /// the crate's tests).
    pub fn with_embedder(embedder: Embedder) -> Result<Self, ReasonError> {
        Ok(Self {
            embedder: Arc::new(embedder),
            prior: Some(Arc::new(PriorState::builtin()?)),
        })
    }

    /// The same reasoner (sharing its model and cache) with another household prior, or
    /// none: `with_household(None)` ranks by the labels and contents alone.
    #[must_use]
    pub fn with_household(&self, prior: Option<HouseholdPrior>) -> Self {
        Self {
            embedder: Arc::clone(&self.embedder),
            prior: prior.map(|p| Arc::new(PriorState::new(Arc::new(p)))),
        }
    }

    /// The question ("Where do you keep the {object}?") the household prior embeds for an
    /// object, as `examples/household_embeddings.rs` writes it.
    pub fn prior_question(object: &str) -> String {
        question(object)
    }

    /// The household prior in use, if any.
    pub fn household(&self) -> Option<&HouseholdPrior> {
        self.prior.as_deref().map(|p| p.table.as_ref())
    }

    /// The embedder (and its cache) this reasoner uses.
    pub fn embedder(&self) -> &Embedder {
        &self.embedder
    }

    /// The similarity of the target to each object of the household prior (cosine of their
    /// "Where do you keep ..." questions), when the prior knows every receptacle of the query.
    fn prior_similarities(
        &self,
        target_text: &str,
        query: &ReasonQuery,
    ) -> Result<Option<(&PriorState, Vec<f64>)>, ReasonError> {
        let Some(state) = self.prior.as_deref() else {
            return Ok(None);
        };
        if !query
            .receptacles
            .iter()
            .all(|r| state.table.knows(room_of(r), &r.label))
        {
            return Ok(None);
        }
        let questions = match state.questions.get() {
            Some(q) => q,
            None => {
                let objects = state.table.objects();
                let first = match objects.first() {
                    Some(o) => self.embedder.embed(&question(o))?,
                    None => return Ok(None),
                };
                let q = match state.shipped_questions(&first) {
                    Some(q) => q,
                    None => {
                        let mut q = Vec::with_capacity(objects.len());
                        for o in objects {
                            q.push(self.embedder.embed(&question(o))?);
                        }
                        q
                    }
                };
                state.questions.get_or_init(|| q)
            }
        };
        let t = self.embedder.embed(&question(target_text))?;
        Ok(Some((
            state,
            questions.iter().map(|q| crate::cosine(&t, q)).collect(),
        )))
    }

    /// Semantic relatedness of `target` to receptacle `r`, with a rationale.
    fn relatedness(
        &self,
        target_text: &str,
        r: &Receptacle,
        prior: Option<&(&PriorState, Vec<f64>)>,
    ) -> Result<(f64, f64, String), ReasonError> {
        let place = receptacle_text(r);
        let fit = self
            .embedder
            .similarity(&question(target_text), &answer(&place, room_of(r)))?;
        let storage = self.embedder.similarity(&place, STORAGE_PROBE)?;
        let label = fit + STORAGE_WEIGHT * storage;
        let mut label_why = format!(
            "{target_text:?} kept in {:?}: {fit:.2}; storage {storage:.2}",
            r.label
        );
        let mut vote = 0.0;
        if let Some((p, nearest)) =
            prior.and_then(|(state, sims)| state.table.prior(sims, room_of(r), &r.label))
        {
            vote = p;
            label_why.push_str(&format!("; household votes {p:.2} (nearest: {nearest:?})"));
        }
        if r.contents.is_empty() {
            return Ok((label + PRIOR_WEIGHT * vote, 0.0, label_why));
        }
        // The rule of a receptacle is what its contents have in common: the mean direction
        // of their "Where do you keep the ...?" embeddings. The target is scored against that
        // mean (cosine with the normalised centroid), so one item sharing a word with the
        // target weighs less than the whole set, and a tight set of examples is a sharp rule.
        let target_q = self.embedder.embed(&question(target_text))?;
        let mut centroid = vec![0.0f64; target_q.len()];
        let mut sims = Vec::with_capacity(r.contents.len());
        let texts: Vec<String> = r.contents.iter().map(object_text).collect();
        // A word the target shares with one example, and not with the rest of the set, is
        // not evidence of the rule: "fork" and "compostable fork" differ in exactly what puts
        // the latter in the bin. Such an example counts by its other words, or not at all
        // when it has none ("crackers" for a "lobster cracker tool").
        let mut rule_texts: Vec<(String, &String)> = texts
            .iter()
            .filter_map(|t| without_lone_shared_words(target_text, t, &texts).map(|r| (r, t)))
            .collect();
        if rule_texts.is_empty() {
            rule_texts = texts.iter().map(|t| (t.clone(), t)).collect();
        }
        for (rule_text, text) in &rule_texts {
            let e = self.embedder.embed(&question(rule_text))?;
            for (m, x) in centroid.iter_mut().zip(e.iter()) {
                *m += f64::from(*x);
            }
            sims.push((crate::cosine(&target_q, &e), (*text).clone()));
        }
        let norm = centroid
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        let contents = target_q
            .iter()
            .zip(&centroid)
            .map(|(t, m)| f64::from(*t) * m)
            .sum::<f64>()
            / norm;
        sims.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
        let like: Vec<&str> = sims
            .iter()
            .take(CONTENT_NAMED)
            .map(|s| s.1.as_str())
            .collect();
        let score = LABEL_WEIGHT * label + (1.0 - LABEL_WEIGHT) * contents;
        Ok((
            score,
            vote,
            format!(
                "{target_text:?} fits what {:?} holds (like {}): {contents:.2}; {label_why}",
                r.name,
                like.join(", ")
            ),
        ))
    }

    /// How well receptacle `r` matches the target's value `value` for criterion `c`: the best
    /// and mean similarity over the values of `r` and of its contents. `None` when neither `r`
    /// nor its contents have a value for `c`.
    fn criterion_match(
        &self,
        c: &Criterion,
        value: &str,
        r: &Receptacle,
    ) -> Result<Option<(f64, String)>, ReasonError> {
        let mut sources: Vec<(&str, &str)> = Vec::new();
        if let Some(v) = c.value_in(&r.attributes) {
            sources.push((r.label.as_str(), v));
        }
        for o in &r.contents {
            if let Some(v) = c.value_in(&o.attributes) {
                sources.push((o.label.as_str(), v));
            }
        }
        if sources.is_empty() {
            return Ok(None);
        }
        let mut best = (f64::NEG_INFINITY, "", "");
        let mut sum = 0.0;
        for (who, v) in &sources {
            let s = self.value_similarity(Some(c), value, v)?;
            sum += s;
            if s > best.0 {
                best = (s, who, v);
            }
        }
        let mean = sum / sources.len() as f64;
        let score = 0.75 * best.0 + 0.25 * mean;
        let how = if best.0 >= 1.0 { "matches" } else { "closest" };
        Ok(Some((
            score,
            format!("{} {how}: {} ({}) {:.2}", c.name, best.2, best.1, best.0),
        )))
    }

    /// 1 for equal values (after normalising), otherwise their embeddings' cosine similarity
    /// scaled below the exact matches.
    /// Colours (for the `color` criterion) are compared as colours when both values name
    /// one ([`crate::colour`]).
    fn value_similarity(
        &self,
        c: Option<&Criterion>,
        a: &str,
        b: &str,
    ) -> Result<f64, ReasonError> {
        if normalise(a) == normalise(b) {
            return Ok(1.0);
        }
        if c.is_some_and(|c| c.name == "color")
            && let (Some(x), Some(y)) = (colour::parse(a), colour::parse(b))
        {
            return Ok(0.9 * colour::similarity(&x, &y));
        }
        Ok(0.9 * self.embedder.similarity(&normalise(a), &normalise(b))?)
    }

    /// The attributes on which the contents of each receptacle agree and the receptacles
    /// differ, as rules: for each, per receptacle, the score it adds (how much better the
    /// target's value matches this receptacle's values than the average receptacle's) and why.
    #[allow(clippy::type_complexity)]
    fn attribute_rules(
        &self,
        query: &ReasonQuery,
    ) -> Result<Vec<Vec<Option<(f64, String)>>>, ReasonError> {
        let mut out = Vec::new();
        let colour_c = CRITERIA.iter().find(|c| c.name == "color");
        // A colour word leading a label ("black jeans") is a colour attribute the object did
        // not spell out.
        let mut target_attrs = query.target.attributes.clone();
        if let Some(c) = colour_c
            && c.value_in(&target_attrs).is_none()
            && let Some(v) = label_colour(&query.target.label)
        {
            target_attrs.insert("color".to_owned(), v);
        }
        for (key, value) in &target_attrs {
            let k = normalise(key);
            if ROOM_KEYS.contains(&k.as_str()) || value.trim().is_empty() {
                continue;
            }
            let criterion = CRITERIA.iter().find(|c| c.keys.contains(&k.as_str()));
            let value_of = |o: &ObjectDesc| -> Option<String> {
                let attrs = &o.attributes;
                match criterion {
                    Some(c) if c.name == "color" => c
                        .value_in(attrs)
                        .map(str::to_owned)
                        .or_else(|| label_colour(&o.label)),
                    Some(c) => c.value_in(attrs).map(str::to_owned),
                    None => attrs
                        .iter()
                        .find(|(ak, v)| normalise(ak) == k && !v.trim().is_empty())
                        .map(|(_, v)| v.clone()),
                }
            };
            let values: Vec<Vec<String>> = query
                .receptacles
                .iter()
                .map(|r| r.contents.iter().filter_map(value_of).collect())
                .collect();
            if values.iter().filter(|v| !v.is_empty()).count() < 2
                || !values.iter().any(|v| v.len() >= 2)
            {
                continue;
            }
            // Colours may split by hue or by lightness alone ("light clothes here, dark
            // there"): the reading that separates the receptacles better is the rule.
            let is_colour = criterion.is_some_and(|c| c.name == "color");
            let lightness = |a: &str, b: &str| -> Option<f64> {
                if normalise(a) == normalise(b) {
                    return Some(1.0);
                }
                Some(0.9 * colour::lightness_similarity(&colour::parse(a)?, &colour::parse(b)?))
            };
            let mut full = |a: &str, b: &str| self.value_similarity(criterion, a, b);
            let (gap_full, nw, na) = separation(&values, &mut full)?;
            let mut by_lightness = None;
            if is_colour && values.iter().flatten().all(|v| colour::parse(v).is_some()) {
                let mut l = |a: &str, b: &str| Ok(lightness(a, b).unwrap_or(0.0));
                let (gap, _, _) = separation(&values, &mut l)?;
                if gap > gap_full && lightness(value, value).is_some() {
                    by_lightness = Some(gap);
                }
            }
            let gap = by_lightness.unwrap_or(gap_full);
            if nw == 0 || na == 0 || gap < ATTRIBUTE_MARGIN {
                continue;
            }
            let strength = (gap / (2.0 * ATTRIBUTE_MARGIN)).min(1.0);
            let mut matches = Vec::with_capacity(values.len());
            for v in &values {
                let mut sum = 0.0;
                for x in v {
                    sum += match by_lightness {
                        Some(_) => lightness(value, x).unwrap_or(0.0),
                        None => self.value_similarity(criterion, value, x)?,
                    };
                }
                matches.push((!v.is_empty()).then(|| sum / v.len() as f64));
            }
            let known: Vec<f64> = matches.iter().flatten().copied().collect();
            let mean = known.iter().sum::<f64>() / known.len() as f64;
            let name = match (criterion, by_lightness) {
                (_, Some(_)) => "lightness".to_owned(),
                (Some(c), None) => c.name.to_owned(),
                (None, None) => k.clone(),
            };
            out.push(
                matches
                    .iter()
                    .zip(&values)
                    .map(|(m, v)| {
                        m.map(|m| {
                            (
                                ATTRIBUTE_WEIGHT * strength * (m - mean),
                                format!(
                                    "{name} rule from the contents: {value} vs {} ({m:.2})",
                                    v.join(", ")
                                ),
                            )
                        })
                    })
                    .collect(),
            );
        }
        Ok(out)
    }

    /// The rule of the instruction that applies to `target`, with its match: the specific
    /// rule that matches it best, if it matches well enough and clearly better than the
    /// next; otherwise the default rule ("everything else ..."), if any.
    fn applicable_rule(
        &self,
        target: &ObjectDesc,
        rules: &[PlacementRule],
    ) -> Result<Option<(usize, f64, f64)>, ReasonError> {
        let text = described_text(&target.label, &target.attributes);
        let lightness = target_lightness(target);
        let mut scored = Vec::new();
        for (k, r) in rules.iter().enumerate() {
            let Some(what) = &r.what else { continue };
            let mut m = self.embedder.similarity(what, &text)?;
            if let (Some(light), Some(wants)) = (lightness, wanted_lightness(what)) {
                m += if light == wants {
                    LIGHTNESS_WEIGHT
                } else {
                    -LIGHTNESS_WEIGHT
                };
            }
            scored.push((m, k));
        }
        scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        if let Some(&(m, k)) = scored.first() {
            // Rules to the same receptacle do not compete.
            let rival = scored
                .iter()
                .skip(1)
                .find(|s| rules[s.1].receptacle != rules[k].receptacle)
                .map_or(f64::NEG_INFINITY, |s| s.0);
            let applies = if rival == f64::NEG_INFINITY {
                m >= RULE_MIN_MATCH
            } else {
                m >= RULE_MIN_MATCH_RIVALLED && m - rival >= RULE_MARGIN
            };
            if applies {
                // A close call between rules is a weak one: the bonus grows with the lead.
                let confidence = if rival == f64::NEG_INFINITY {
                    1.0
                } else {
                    ((m - rival) / RULE_FULL_MARGIN).min(1.0)
                };
                return Ok(Some((k, m, confidence)));
            }
        }
        Ok(rules
            .iter()
            .position(|r| r.what.is_none())
            .map(|k| (k, 0.0, 1.0)))
    }
}

/// The question side of the fit between an object and a place. all-MiniLM-L6-v2 was trained
/// on question-answer pairs among others, and a question/answer pair ranks places better than
/// comparing the bare labels (see `docs/reasoning.md`).
fn question(target: &str) -> String {
    format!("Where do you keep the {target}?")
}

/// The answer side: the place, in its room when the receptacle says which.
fn answer(place: &str, room: Option<&str>) -> String {
    match room {
        Some(room) => format!("In the {room}, on or in the {place}."),
        None => format!("On or in the {place}."),
    }
}

/// The receptacle's room, from a `room` or `location` attribute.
fn room_of(r: &Receptacle) -> Option<&str> {
    r.attributes
        .iter()
        .find(|(k, v)| ROOM_KEYS.contains(&normalise(k).as_str()) && !v.trim().is_empty())
        .map(|(_, v)| v.trim())
}

/// Attribute keys that say *what* an object is (its category or genre), so their values
/// belong in the text that is embedded: a "book (fairy tale)". Appearance (colour, shape, ...)
/// is left to the criteria, since it would dilute the relatedness of labels.
fn is_identity_key(key: &str) -> bool {
    let key = normalise(key);
    CRITERIA
        .iter()
        .filter(|c| c.name == "category" || c.name == "genre")
        .any(|c| c.keys.contains(&key.as_str()))
}

/// The text embedded for an object: its label, then its category/genre values, e.g.
/// `book (fairy tale)`.
pub(crate) fn object_text(o: &ObjectDesc) -> String {
    identity_text(&o.label, &o.attributes)
}

/// The text embedded for a receptacle: its label and category/genre values.
pub(crate) fn receptacle_text(r: &Receptacle) -> String {
    identity_text(&r.label, &r.attributes)
}

fn identity_text(label: &str, attributes: &BTreeMap<String, String>) -> String {
    let values: Vec<&str> = attributes
        .iter()
        .filter(|(k, _)| is_identity_key(k))
        .map(|(_, v)| v.trim())
        .filter(|v| !v.is_empty())
        .collect();
    if values.is_empty() {
        label.trim().to_owned()
    } else {
        format!("{} ({})", label.trim(), values.join(", "))
    }
}

/// An object with all its attributes, for prompts: `apple (color: red, shape: sphere)`.
pub(crate) fn described_text(label: &str, attributes: &BTreeMap<String, String>) -> String {
    if attributes.is_empty() {
        return label.trim().to_owned();
    }
    let attrs: Vec<String> = attributes
        .iter()
        .map(|(k, v)| format!("{}: {}", k.trim(), v.trim()))
        .collect();
    format!("{} ({})", label.trim(), attrs.join(", "))
}

impl Reasoner for EmbeddedReasoner {
    fn name(&self) -> &str {
        EMBEDDED_NAME
    }

    fn rank(&self, query: &ReasonQuery) -> Result<Ranking, ReasonError> {
        query.validate()?;
        let target_text = object_text(&query.target);
        let mut warnings = Vec::new();

        let prior = self.prior_similarities(&target_text, query)?;
        let mut scored = Vec::with_capacity(query.receptacles.len());
        for r in &query.receptacles {
            scored.push(self.relatedness(&target_text, r, prior.as_ref())?);
        }
        // Where the receptacles hold examples, the household's own rule decides when it is
        // clear; other households' votes (the prior) weigh in as the examples' lead between
        // the two best receptacles shrinks below `DECISIVE_LEAD`.
        let mut with_examples: Vec<f64> = query
            .receptacles
            .iter()
            .zip(&scored)
            .filter(|(r, _)| !r.contents.is_empty())
            .map(|(_, s)| s.0)
            .collect();
        with_examples.sort_by(|a, b| b.total_cmp(a));
        let lead = match with_examples.as_slice() {
            [a, b, ..] => a - b,
            _ => 0.0,
        };
        let prior_weight = PRIOR_WEIGHT_WITH_EXAMPLES * (1.0 - (lead / DECISIVE_LEAD).min(1.0));
        let related: Vec<(f64, String)> = scored
            .into_iter()
            .map(|(score, vote, why)| (score + prior_weight * vote, why))
            .collect();

        // Per-object rules of the instruction ("clothes in the basket, toys in the drawer"):
        // the one that matches the target decides. When the instruction has such rules, its
        // criterion words ("light-colored clothes in the hamper") are part of them, not a
        // request to sort everything by that criterion.
        let mut rules = placement_rules(&query.instruction, &query.receptacles);
        let has_rules = !rules.is_empty();
        // A rule that only names what its receptacle already holds ("put the granola and the
        // bagels on the top rack", when they are there) adds nothing to the examples, which
        // already count: it is dropped rather than counted twice.
        rules.retain(|rule| !restates_contents(rule, &query.receptacles[rule.receptacle]));
        let applied = self.applicable_rule(&query.target, &rules)?;
        if !rules.is_empty() && applied.is_none() {
            warnings.push(format!(
                "no rule of the instruction matches {:?}; ranking without it",
                query.target.label
            ));
        }

        // Criteria named by the instruction, each with the target's value for it. A target
        // without a value is compared by its label (a "banana" is close to "yellow").
        let mut active: Vec<(&Criterion, String)> = Vec::new();
        let named = if !has_rules {
            criteria_in(&query.instruction)
        } else {
            Vec::new()
        };
        for c in named {
            let value = match c.value_in(&query.target.attributes) {
                Some(v) => v.to_owned(),
                None => {
                    warnings.push(format!(
                        "the instruction asks for {} but the target has no {} attribute; \
                         comparing its label {:?} instead",
                        c.name, c.name, query.target.label
                    ));
                    query.target.label.clone()
                }
            };
            active.push((c, value));
        }

        let mut per_criterion: Vec<Vec<Option<(f64, String)>>> = Vec::new();
        for (c, value) in &active {
            let mut matches = Vec::with_capacity(query.receptacles.len());
            for r in &query.receptacles {
                matches.push(self.criterion_match(c, value, r)?);
            }
            if matches.iter().all(Option::is_none) {
                warnings.push(format!(
                    "the instruction asks for {} but no receptacle or content has a {} \
                     attribute; ranking by relatedness",
                    c.name, c.name
                ));
            } else {
                per_criterion.push(matches);
            }
        }

        // Rules of the household's examples: attributes on which each receptacle's contents
        // agree and the receptacles differ ("light clothes here, dark ones there"); not when
        // the instruction says which attribute to sort by.
        let attribute_rules = if per_criterion.is_empty() {
            self.attribute_rules(query)?
        } else {
            Vec::new()
        };

        let instruction = query.instruction.trim();
        let use_instruction = active.is_empty() && !has_rules && !instruction.is_empty();

        let mut entries = Vec::with_capacity(query.receptacles.len());
        for (i, r) in query.receptacles.iter().enumerate() {
            let (rel, rel_why) = &related[i];
            let (score, rationale) = if per_criterion.is_empty() {
                if use_instruction {
                    let full = full_receptacle_text(r);
                    let s = self.embedder.similarity(instruction, &full)?;
                    (
                        rel + INSTRUCTION_WEIGHT * s,
                        format!("{rel_why}; instruction ~ {:?}: {s:.2}", r.label),
                    )
                } else {
                    (*rel, rel_why.clone())
                }
            } else {
                let mut sum = 0.0;
                let mut why = Vec::new();
                for matches in &per_criterion {
                    match &matches[i] {
                        Some((s, w)) => {
                            sum += s;
                            why.push(w.clone());
                        }
                        None => why.push("no value for the criterion".to_owned()),
                    }
                }
                let crit = sum / per_criterion.len() as f64;
                (
                    crit + TIEBREAK_WEIGHT * rel,
                    format!("{}; {rel_why}", why.join("; ")),
                )
            };
            let (mut score, mut rationale) = (score, rationale);
            for rule in &attribute_rules {
                if let Some((bonus, why)) = &rule[i] {
                    score += bonus;
                    rationale = format!("{why}; {rationale}");
                }
            }
            if let Some((k, m, confidence)) = applied
                && rules[k].receptacle == i
            {
                score += RULE_BONUS * confidence;
                rationale = format!(
                    "instruction rule {:?} applies ({m:.2}); {rationale}",
                    rules[k].clause
                );
            }
            entries.push(RankedReceptacle {
                name: r.name.clone(),
                // Rounded so that last-bit differences between machines cannot reorder ties.
                score: (score * 1e6).round() / 1e6,
                rationale,
            });
        }
        let mut ranking = Ranking::new(EMBEDDED_NAME, entries);
        ranking.warnings = warnings;
        Ok(ranking)
    }
}

/// Whether every item a rule names is already among its receptacle's contents.
fn restates_contents(rule: &PlacementRule, r: &Receptacle) -> bool {
    let Some(what) = &rule.what else { return false };
    // Compared as the rule parser sees text: lowercase alphanumeric words.
    let words = |t: &str| -> Vec<String> {
        t.to_lowercase()
            .split(|c: char| !c.is_alphanumeric() && c != '\'')
            .filter(|w| !w.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let held: Vec<Vec<String>> = r.contents.iter().map(|c| words(&c.label)).collect();
    let all = words(what);
    // Items are separated by "and"; an item is a content label, after an article.
    let mut items: Vec<Vec<String>> = vec![Vec::new()];
    for w in all {
        if w == "and" {
            items.push(Vec::new());
        } else if let Some(last) = items.last_mut()
            && !(last.is_empty() && matches!(w.as_str(), "the" | "a" | "an"))
        {
            last.push(w);
        }
    }
    // A label that itself holds "and" ("salt and pepper") spans several items: join runs.
    let mut i = 0;
    while i < items.len() {
        let found = (i..items.len()).rev().find(|&j| {
            let joined: Vec<String> = items[i..=j].join(&"and".to_owned());
            held.contains(&joined)
        });
        match found {
            Some(j) => i = j + 1,
            None => return false,
        }
    }
    true
}

/// How much more alike values are within the receptacles than across them (mean pairwise
/// similarity within minus across), with the counts of pairs within and across.
fn separation(
    values: &[Vec<String>],
    sim: &mut dyn FnMut(&str, &str) -> Result<f64, ReasonError>,
) -> Result<(f64, usize, usize), ReasonError> {
    let (mut within, mut nw, mut across, mut na) = (0.0, 0usize, 0.0, 0usize);
    for (i, vi) in values.iter().enumerate() {
        for (a, x) in vi.iter().enumerate() {
            for y in &vi[a + 1..] {
                within += sim(x, y)?;
                nw += 1;
            }
            for vj in &values[i + 1..] {
                for y in vj {
                    across += sim(x, y)?;
                    na += 1;
                }
            }
        }
    }
    Ok((
        within / nw.max(1) as f64 - across / na.max(1) as f64,
        nw,
        na,
    ))
}

/// `example` without its head noun when it shares it with `target` and the other examples
/// of its receptacle (`all`) mostly lack it: `example` itself when it shares none, `None` when nothing
/// would be left.
fn without_lone_shared_words(target: &str, example: &str, all: &[String]) -> Option<String> {
    let stem = |w: &str| {
        let w = w.to_lowercase();
        match w.strip_suffix('s') {
            Some(s) if s.len() >= 3 => s.to_owned(),
            _ => w,
        }
    };
    let split = |t: &str| -> Vec<String> {
        t.split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .map(|w| w.to_owned())
            .collect()
    };
    let target_words: Vec<String> = split(target).iter().map(|w| stem(w)).collect();
    let others: Vec<Vec<String>> = all
        .iter()
        .filter(|o| o.as_str() != example)
        .map(|o| split(o).iter().map(|w| stem(w)).collect())
        .collect();
    let lone = |w: &str| {
        let w = stem(w);
        target_words.contains(&w)
            && 2 * others.iter().filter(|o| o.contains(&w)).count() < others.len()
    };
    // Only the example's head noun (its last word) is discounted: a shared modifier ("dirty"
    // of "dirty plate" for a "dirty fork") is a property the rule may be about.
    let words = split(example);
    let last = words.len().saturating_sub(1);
    // The example is the same kind of thing when the shared word is the target's head too
    // and the example adds nothing to it ("batteries" for "AA batteries"); it is another
    // kind when it adds a modifier the target lacks ("compostable fork" for "fork") or when
    // the shared word is not what the target is ("crackers" for a "lobster cracker tool").
    let target_head = target_words.last().cloned().unwrap_or_default();
    let adds = words.iter().any(|w| !target_words.contains(&stem(w)));
    let other_kind = |w: &str| stem(w) != target_head || adds;
    let kept: Vec<&str> = words
        .iter()
        .enumerate()
        .filter(|(i, w)| *i != last || !(lone(w) && other_kind(w)))
        .map(|(_, w)| w.as_str())
        .collect();
    if others.is_empty() || kept.len() == words.len() {
        Some(example.to_owned())
    } else if kept.is_empty() {
        None
    } else {
        Some(kept.join(" "))
    }
}

/// Whether the target is light (`Some(true)`) or dark, from its colour attribute or a colour
/// word in its label ("black socks").
fn target_lightness(target: &ObjectDesc) -> Option<bool> {
    let colour_criterion = CRITERIA.iter().find(|c| c.name == "color")?;
    let value = colour_criterion
        .value_in(&target.attributes)
        .map(str::to_owned)
        .or_else(|| label_colour(&target.label))?;
    colour::parse(&value).map(|c| colour::is_light(&c))
}

/// The colour a label starts with: its first two words ("light blue shirt") or first word
/// ("black socks"), if they name a colour and something follows them.
fn label_colour(label: &str) -> Option<String> {
    let words: Vec<&str> = label.split_whitespace().collect();
    [2, 1]
        .into_iter()
        .filter(|&n| words.len() > n)
        .map(|n| words[..n].join(" "))
        .find(|w| colour::parse(w).is_some())
}

/// Whether a rule asks for light (`Some(true)`) or dark things.
fn wanted_lightness(what: &str) -> Option<bool> {
    let w: Vec<&str> = what.split_whitespace().collect();
    if w.iter()
        .any(|x| matches!(*x, "light" | "pale" | "pastel" | "white" | "whites"))
    {
        Some(true)
    } else if w
        .iter()
        .any(|x| matches!(*x, "dark" | "darks" | "deep" | "black"))
    {
        Some(false)
    } else {
        None
    }
}

/// A receptacle with its contents, for comparing with an instruction.
fn full_receptacle_text(r: &Receptacle) -> String {
    let base = receptacle_text(r);
    if r.contents.is_empty() {
        return base;
    }
    let contents: Vec<String> = r.contents.iter().map(object_text).collect();
    format!("{base} with {}", contents.join(", "))
}

//! The embedded reasoner: offline, deterministic, nothing to configure.
//!
//! * An instruction that names a criterion (colour, shape, material, genre, category,
//!   property, flavour, size, texture) makes it compare the target's value for that
//!   criterion with the values of each receptacle and of its contents.
//! * Otherwise it ranks by semantic relatedness: the cosine similarity of all-MiniLM-L6-v2
//!   sentence embeddings of the target and of each receptacle and its contents.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use crate::criteria::{CRITERIA, Criterion, criteria_in, normalise};
use crate::embed::Embedder;
use crate::household::{HouseholdPrior, PriorState};
use crate::{
    ObjectDesc, RankedReceptacle, Ranking, ReasonError, ReasonQuery, Reasoner, Receptacle,
};

/// Name reported in [`Ranking::reasoner`].
pub const EMBEDDED_NAME: &str = "embedded";

/// Weight of a receptacle's own label against its contents when it has contents.
const LABEL_WEIGHT: f64 = 0.4;
/// Weight of the storage prior: how much a receptacle looks like a place to keep things.
const STORAGE_WEIGHT: f64 = 0.3;
/// The text a receptacle is compared with for the storage prior.
const STORAGE_PROBE: &str = "furniture for storing things";
/// Attribute keys that say which room a receptacle is in.
const ROOM_KEYS: &[&str] = &["room", "location"];
/// How many of the most similar contents are averaged.
const CONTENT_TOP_K: usize = 2;
/// Weight of the instruction's relatedness when it names no criterion.
const INSTRUCTION_WEIGHT: f64 = 0.5;
/// Weight of plain relatedness when a criterion decides (it only breaks near-ties).
const TIEBREAK_WEIGHT: f64 = 0.1;
/// Weight of the household prior (a vote share in [0, 1]) in a receptacle's label score.
const PRIOR_WEIGHT: f64 = 3.0;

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
            prior: Some(Arc::new(PriorState::new(Arc::new(
                HouseholdPrior::builtin()?,
            )))),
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
                let mut q = Vec::with_capacity(state.table.objects().len());
                for o in state.table.objects() {
                    q.push(self.embedder.embed(&question(o))?);
                }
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
    ) -> Result<(f64, String), ReasonError> {
        let place = receptacle_text(r);
        let fit = self
            .embedder
            .similarity(&question(target_text), &answer(&place, room_of(r)))?;
        let storage = self.embedder.similarity(&place, STORAGE_PROBE)?;
        let mut label = fit + STORAGE_WEIGHT * storage;
        let mut label_why = format!(
            "{target_text:?} kept in {:?}: {fit:.2}; storage {storage:.2}",
            r.label
        );
        if let Some((p, nearest)) =
            prior.and_then(|(state, sims)| state.table.prior(sims, room_of(r), &r.label))
        {
            label += PRIOR_WEIGHT * p;
            label_why.push_str(&format!("; household votes {p:.2} (nearest: {nearest:?})"));
        }
        if r.contents.is_empty() {
            return Ok((label, label_why));
        }
        let mut sims = Vec::with_capacity(r.contents.len());
        for c in &r.contents {
            let text = object_text(c);
            sims.push((self.embedder.similarity(target_text, &text)?, text));
        }
        sims.sort_by(|a, b| b.0.total_cmp(&a.0).then_with(|| a.1.cmp(&b.1)));
        // The contents most like the target decide (the mean of the best two), so one odd
        // item does not drag a tier down and a large tier is not favoured.
        let top = &sims[..sims.len().min(CONTENT_TOP_K)];
        let contents = top.iter().map(|s| s.0).sum::<f64>() / top.len() as f64;
        let best = &sims[0];
        let score = LABEL_WEIGHT * label + (1.0 - LABEL_WEIGHT) * contents;
        Ok((
            score,
            format!("{label_why}; closest content {:?}: {:.2}", best.1, best.0),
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
            let s = self.value_similarity(value, v)?;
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
    fn value_similarity(&self, a: &str, b: &str) -> Result<f64, ReasonError> {
        if normalise(a) == normalise(b) {
            return Ok(1.0);
        }
        Ok(0.9 * self.embedder.similarity(&normalise(a), &normalise(b))?)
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
        let mut related = Vec::with_capacity(query.receptacles.len());
        for r in &query.receptacles {
            related.push(self.relatedness(&target_text, r, prior.as_ref())?);
        }

        // Criteria named by the instruction, each with the target's value for it. A target
        // without a value is compared by its label (a "banana" is close to "yellow").
        let mut active: Vec<(&Criterion, String)> = Vec::new();
        for c in criteria_in(&query.instruction) {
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

        let instruction = query.instruction.trim();
        let use_instruction = active.is_empty() && !instruction.is_empty();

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

/// A receptacle with its contents, for comparing with an instruction.
fn full_receptacle_text(r: &Receptacle) -> String {
    let base = receptacle_text(r);
    if r.contents.is_empty() {
        return base;
    }
    let contents: Vec<String> = r.contents.iter().map(object_text).collect();
    format!("{base} with {}", contents.join(", "))
}

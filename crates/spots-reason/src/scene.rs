//! Glue to the placement pipeline: any [`Reasoner`] as a
//! [`spots_core::reasoning::ReceptacleChooser`], and the reasoner a name selects.

use std::sync::Arc;

use spots_core::reasoning::{
    ObjectInfo, RankedInfo, ReasoningRecord, ReceptacleChooser, ReceptacleInfo, SharedChooser,
};

use crate::{
    EmbeddedReasoner, FallbackReasoner, LlmConfig, LlmOptions, LlmReasoner, ObjectDesc,
    ReasonError, ReasonQuery, Reasoner, Receptacle,
};

/// Adapts a [`Reasoner`] to the pipeline's [`ReceptacleChooser`].
pub struct ChooserAdapter<R>(pub R);

impl<R: Reasoner> ReceptacleChooser for ChooserAdapter<R> {
    fn choose(
        &self,
        target: &ObjectInfo,
        receptacles: &[ReceptacleInfo],
        instruction: &str,
    ) -> Result<ReasoningRecord, String> {
        let query = query_from(target, receptacles, instruction);
        let ranking = self.0.rank(&query).map_err(|e| e.to_string())?;
        let best = ranking
            .ranked
            .first()
            .ok_or_else(|| "the reasoner ranked no receptacle".to_owned())?;
        Ok(ReasoningRecord {
            reasoner: ranking.reasoner.clone(),
            instruction: instruction.to_owned(),
            chosen: best.name.clone(),
            rationale: best.rationale.clone(),
            ranking: ranking
                .ranked
                .iter()
                .map(|r| RankedInfo {
                    name: r.name.clone(),
                    score: r.score,
                    rationale: r.rationale.clone(),
                })
                .collect(),
            prompt: ranking.prompt.clone(),
            reply: ranking.reply.clone(),
            tokens: [ranking.tokens.prompt, ranking.tokens.completion],
            warnings: ranking.warnings.clone(),
        })
    }
}

/// The reasoning query for a target, the scene's receptacles and an instruction.
pub fn query_from(
    target: &ObjectInfo,
    receptacles: &[ReceptacleInfo],
    instruction: &str,
) -> ReasonQuery {
    let desc = |o: &ObjectInfo| ObjectDesc {
        label: o.label.clone(),
        attributes: o.attributes.clone(),
    };
    ReasonQuery {
        id: None,
        target: desc(target),
        receptacles: receptacles
            .iter()
            .map(|r| Receptacle {
                name: r.name.clone(),
                label: r.label.clone(),
                attributes: r.attributes.clone(),
                contents: r.contents.iter().map(desc).collect(),
            })
            .collect(),
        instruction: instruction.to_owned(),
    }
}

/// Which reasoner a run uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReasonerKind {
    /// The embedded offline reasoner (default).
    Embedded,
    /// The OpenAI-compatible LLM reasoner (configured from the environment), falling back
    /// to the embedded one with a warning unless `strict`.
    Llm {
        /// Fail instead of falling back.
        strict: bool,
    },
    /// No reasoning (`r_r = 0`).
    None,
}

impl ReasonerKind {
    /// Parses `embedded`, `llm`, `llm-strict` or `none`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "embedded" => Some(Self::Embedded),
            "llm" => Some(Self::Llm { strict: false }),
            "llm-strict" => Some(Self::Llm { strict: true }),
            "none" => Some(Self::None),
            _ => None,
        }
    }
}

/// The reasoner `verify` uses when none is named: the embedded one when the scene declares
/// receptacles (objects with `receptacle: true`, or `regions`), else none.
pub fn default_kind(scene: &spots_core::Scene) -> ReasonerKind {
    let has_receptacles = scene
        .objects
        .iter()
        .any(|o| o.receptacle || !o.regions.is_empty());
    if has_receptacles {
        ReasonerKind::Embedded
    } else {
        ReasonerKind::None
    }
}

/// Builds the chooser for a kind (`None` for [`ReasonerKind::None`]). Models load once here.
///
/// # Errors
/// As [`chooser_with`].
pub fn chooser(kind: ReasonerKind) -> Result<Option<SharedChooser>, ReasonError> {
    chooser_with(kind, &LlmOptions::default())
}

/// [`chooser`] with overrides of the LLM configuration (`--llm-timeout`, `--llm-budget`).
///
/// # Errors
/// As [`reasoner`].
pub fn chooser_with(
    kind: ReasonerKind,
    llm: &LlmOptions,
) -> Result<Option<SharedChooser>, ReasonError> {
    Ok(reasoner(kind, llm)?.map(|r| Arc::new(ChooserAdapter(r)) as SharedChooser))
}

/// The reasoner a kind names (`None` for [`ReasonerKind::None`]); models load once here.
///
/// For [`ReasonerKind::Llm`] the configuration is [`LlmConfig::from_env`] with `llm` applied.
/// When that configuration is missing or invalid (no `SPOTS_LLM_MODEL`, say), the non-strict
/// kind answers with the embedded reasoner and a warning in every ranking, like any other
/// failure of the LLM; the strict kind returns the error.
///
/// # Errors
/// A missing embedded model, or (strict only) an LLM configuration error.
pub fn reasoner(
    kind: ReasonerKind,
    llm: &LlmOptions,
) -> Result<Option<Box<dyn Reasoner>>, ReasonError> {
    Ok(match kind {
        ReasonerKind::None => None,
        ReasonerKind::Embedded => Some(Box::new(EmbeddedReasoner::new()?)),
        ReasonerKind::Llm { strict } => {
            let built = LlmConfig::from_env()
                .map(|c| llm.apply(c))
                .and_then(LlmReasoner::new);
            let fb = match built {
                Ok(r) => FallbackReasoner::new(Box::new(r), Box::new(EmbeddedReasoner::new()?))
                    .strict(strict),
                Err(e) if strict => return Err(e),
                Err(e) => {
                    FallbackReasoner::unavailable("llm", &e, Box::new(EmbeddedReasoner::new()?))
                }
            };
            Some(Box::new(fb))
        }
    })
}

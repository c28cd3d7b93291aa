//! A reasoner that falls back to another when the first fails.

use crate::{Ranking, ReasonError, ReasonQuery, Reasoner};

/// Tries `primary`; when it fails (and the failure is not an invalid query) answers with
/// `fallback` and says so in [`Ranking::warnings`]. In strict mode the failure is returned.
///
/// The usual pairing is an [`crate::LlmReasoner`] with an [`crate::EmbeddedReasoner`], so a
/// failed LLM never stops a run.
pub struct FallbackReasoner {
    primary: Box<dyn Reasoner>,
    fallback: Box<dyn Reasoner>,
    strict: bool,
    name: String,
}

impl std::fmt::Debug for FallbackReasoner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FallbackReasoner")
            .field("name", &self.name)
            .field("strict", &self.strict)
            .finish_non_exhaustive()
    }
}

impl FallbackReasoner {
    /// `primary`, falling back to `fallback`.
    pub fn new(primary: Box<dyn Reasoner>, fallback: Box<dyn Reasoner>) -> Self {
        let name = format!("{} (fallback: {})", primary.name(), fallback.name());
        Self {
            primary,
            fallback,
            strict: false,
            name,
        }
    }

    /// A fallback whose primary could not even be built (no `SPOTS_LLM_MODEL`, say): every
    /// query is answered by `fallback`, with the same warning as any other failure of the
    /// primary, naming `primary_name` and `error`. A strict caller returns `error` instead of
    /// building this.
    pub fn unavailable(
        primary_name: impl Into<String>,
        error: &ReasonError,
        fallback: Box<dyn Reasoner>,
    ) -> Self {
        let message = match error {
            ReasonError::LlmConfig(m) => m.clone(),
            other => other.to_string(),
        };
        Self::new(
            Box::new(Unavailable {
                name: primary_name.into(),
                message,
            }),
            fallback,
        )
    }

    /// When `strict`, a failure of the primary is returned instead of falling back.
    #[must_use]
    pub fn strict(mut self, strict: bool) -> Self {
        self.strict = strict;
        self
    }
}

impl Reasoner for FallbackReasoner {
    fn name(&self) -> &str {
        &self.name
    }

    fn rank(&self, query: &ReasonQuery) -> Result<Ranking, ReasonError> {
        match self.primary.rank(query) {
            Ok(r) => Ok(r),
            Err(e @ ReasonError::InvalidQuery { .. }) => Err(e),
            Err(e) if self.strict => Err(e),
            Err(e) => {
                let mut r = self.fallback.rank(query)?;
                r.warnings.insert(
                    0,
                    format!(
                        "{} failed ({e}); answered by {} instead",
                        self.primary.name(),
                        self.fallback.name()
                    ),
                );
                Ok(r)
            }
        }
    }
}

/// A reasoner that could not be configured: every query fails with the reason.
struct Unavailable {
    name: String,
    message: String,
}

impl Reasoner for Unavailable {
    fn name(&self) -> &str {
        &self.name
    }

    fn rank(&self, query: &ReasonQuery) -> Result<Ranking, ReasonError> {
        query.validate()?;
        Err(ReasonError::LlmConfig(self.message.clone()))
    }
}

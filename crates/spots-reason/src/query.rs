//! The query format: the object to place, the receptacles to choose from, and the instruction.
//!
//! Queries are plain serde structs; [`ReasonQuery::validate`] checks them once, at the edge.
//! The JSON Schema in `docs/query.schema.json` is generated from these types by
//! [`query_file_schema`].

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::ReasonError;

/// A labelled object with free-form attributes, e.g. `{"label": "apple", "attributes": {"color": "red"}}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// What the object is, in a few words ("book", "glass cup", "potato chips").
    #[schemars(length(min = 1))]
    pub label: String,
    /// Attribute name to value, e.g. `color: red`, `genre: fairy tale`, `shape: round`.
    /// Keys are matched case-insensitively and with synonyms (`colour` = `color`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub attributes: BTreeMap<String, String>,
}

impl ObjectDesc {
    /// An object with a label and no attributes.
    pub fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            attributes: BTreeMap::new(),
        }
    }

    /// Adds one attribute (builder style).
    #[must_use]
    pub fn with(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.attributes.insert(key.into(), value.into());
        self
    }
}

/// A place an object can go: a whole object (a desk) or a named region of one (a shelf's tier).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Receptacle {
    /// Unique name within the query, used in rankings ("shelf_tier_1").
    #[schemars(length(min = 1))]
    pub name: String,
    /// What the receptacle is ("bookshelf tier", "desk").
    #[schemars(length(min = 1))]
    pub label: String,
    /// Attribute name to value, e.g. `genre: novel` for a tier reserved for novels.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub attributes: BTreeMap<String, String>,
    /// The objects already resting in or on it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contents: Vec<ObjectDesc>,
}

impl Receptacle {
    /// A receptacle with a name and label, no attributes and nothing in it.
    pub fn new(name: impl Into<String>, label: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            label: label.into(),
            attributes: BTreeMap::new(),
            contents: Vec::new(),
        }
    }

    /// Adds one attribute (builder style).
    #[must_use]
    pub fn with(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.attributes.insert(key.into(), value.into());
        self
    }

    /// Adds one object to its contents (builder style).
    #[must_use]
    pub fn holding(mut self, object: ObjectDesc) -> Self {
        self.contents.push(object);
        self
    }
}

/// One reasoning question: where does `target` belong among `receptacles`, given `instruction`?
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReasonQuery {
    /// An optional name for the query, echoed in its answer ([`crate::Ranking::id`]) so that
    /// answers to a file of queries can be matched to them; printable, 1 to 256 characters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(length(min = 1, max = 256))]
    pub id: Option<String>,
    /// The object to place.
    pub target: ObjectDesc,
    /// The candidate receptacles; at least one, names unique.
    #[schemars(length(min = 1))]
    pub receptacles: Vec<Receptacle>,
    /// The user's instruction, e.g. "sort by colour"; empty means "where it belongs".
    #[serde(default)]
    pub instruction: String,
}

impl ReasonQuery {
    /// Checks the query and returns the first problem, naming its field path.
    ///
    /// # Errors
    /// [`ReasonError::InvalidQuery`] when the `id` is empty, longer than 256 characters or
    /// holds a control character, when the receptacle list is empty, a name is empty or
    /// duplicated, a label is empty, or an attribute key is empty. The error's `path` is e.g.
    /// `receptacles[2].name`.
    pub fn validate(&self) -> Result<(), ReasonError> {
        if let Some(id) = &self.id {
            check_id(id)?;
        }
        check_object(&self.target, "target")?;
        if self.receptacles.is_empty() {
            return Err(ReasonError::invalid(
                "receptacles",
                "at least one receptacle is required",
            ));
        }
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, r) in self.receptacles.iter().enumerate() {
            let at = format!("receptacles[{i}]");
            if r.name.trim().is_empty() {
                return Err(ReasonError::invalid(format!("{at}.name"), "name is empty"));
            }
            if let Some(first) = seen.insert(r.name.as_str(), i) {
                return Err(ReasonError::invalid(
                    format!("{at}.name"),
                    format!(
                        "duplicate name {:?}, already used by receptacles[{first}].name",
                        r.name
                    ),
                ));
            }
            if r.label.trim().is_empty() {
                return Err(ReasonError::invalid(
                    format!("{at}.label"),
                    "label is empty",
                ));
            }
            check_attributes(&r.attributes, &format!("{at}.attributes"))?;
            for (k, c) in r.contents.iter().enumerate() {
                check_object(c, &format!("{at}.contents[{k}]"))?;
            }
        }
        Ok(())
    }

    /// The receptacle with this name, if any.
    pub fn receptacle(&self, name: &str) -> Option<&Receptacle> {
        self.receptacles.iter().find(|r| r.name == name)
    }
}

/// The longest query `id`, in characters.
pub const MAX_ID_CHARS: usize = 256;

fn check_id(id: &str) -> Result<(), ReasonError> {
    if id.trim().is_empty() {
        return Err(ReasonError::invalid("id", "id is empty"));
    }
    let n = id.chars().count();
    if n > MAX_ID_CHARS {
        return Err(ReasonError::invalid(
            "id",
            format!("id is {n} characters long; at most {MAX_ID_CHARS} are allowed"),
        ));
    }
    if id.chars().any(char::is_control) {
        return Err(ReasonError::invalid(
            "id",
            "id holds a control character; use printable text",
        ));
    }
    Ok(())
}

fn check_object(o: &ObjectDesc, at: &str) -> Result<(), ReasonError> {
    if o.label.trim().is_empty() {
        return Err(ReasonError::invalid(
            format!("{at}.label"),
            "label is empty",
        ));
    }
    check_attributes(&o.attributes, &format!("{at}.attributes"))
}

fn check_attributes(attrs: &BTreeMap<String, String>, at: &str) -> Result<(), ReasonError> {
    if attrs.keys().any(|k| k.trim().is_empty()) {
        return Err(ReasonError::invalid(at, "attribute name is empty"));
    }
    Ok(())
}

/// The content of a query file: one query, or an array of them answered in order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
#[schemars(title = "SPOTS reasoning query file")]
pub enum QueryFile {
    /// A single query.
    One(ReasonQuery),
    /// Several queries, answered in the same order.
    Many(Vec<ReasonQuery>),
}

impl QueryFile {
    /// The queries it holds, in order.
    pub fn into_queries(self) -> Vec<ReasonQuery> {
        match self {
            Self::One(q) => vec![q],
            Self::Many(qs) => qs,
        }
    }
}

/// Parses a query file's text (one query or an array) and validates every query.
///
/// The text is parsed straight into the query types, as strictly as a scene file:
/// duplicate keys, non-string variant tags and arrays where an object belongs are refused.
///
/// # Errors
/// [`ReasonError::QueryFile`], naming `origin`, the field path (prefixed with `[i].` for arrays),
/// and the line and column, when the text is not a query or an array of them, or when a
/// query fails [`ReasonQuery::validate`].
pub fn parse_queries(text: &str, origin: &Path) -> Result<Vec<ReasonQuery>, ReasonError> {
    let json = |field: String, message: String| ReasonError::QueryFile {
        path: origin.to_path_buf(),
        field,
        message,
    };
    let located = |e: spots_core::SceneError| json(e.field, e.message);
    // Parse by shape so that errors name the real problem (an untagged enum only says
    // "did not match any variant").
    let many = text.trim_start().starts_with('[');
    let queries = if many {
        spots_core::load::parse_format::<Vec<ReasonQuery>>(text).map_err(located)?
    } else {
        vec![spots_core::load::parse_format::<ReasonQuery>(text).map_err(located)?]
    };
    for (i, q) in queries.iter().enumerate() {
        q.validate().map_err(|e| match e {
            ReasonError::InvalidQuery { path, message } => {
                let field = if many { format!("[{i}].{path}") } else { path };
                let at = spots_core::json::locate(text, &field);
                let e = spots_core::SceneError::new(field, message).at(at);
                json(e.field, e.message)
            }
            other => other,
        })?;
    }
    Ok(queries)
}

/// Reads and validates a query file (one query or an array of them).
///
/// # Errors
/// [`ReasonError::QueryFile`] when the file cannot be read or is larger than
/// [`spots_core::limits::MAX_FILE_BYTES`], otherwise as [`parse_queries`].
pub fn load_queries(path: &Path) -> Result<Vec<ReasonQuery>, ReasonError> {
    let text = spots_core::load::read_text(path).map_err(|e| ReasonError::QueryFile {
        path: path.to_path_buf(),
        field: e.field,
        message: e.message,
    })?;
    parse_queries(&text, path)
}

/// The JSON Schema of a query file, as checked in at `docs/query.schema.json`.
pub fn query_file_schema() -> serde_json::Value {
    let schema = schemars::schema_for!(QueryFile);
    schema.to_value()
}

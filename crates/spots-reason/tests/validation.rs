//! Query validation names the offending field.

use std::path::Path;

use spots_reason::{ObjectDesc, ReasonError, ReasonQuery, Receptacle, parse_queries};

fn base() -> ReasonQuery {
    ReasonQuery {
        id: None,
        target: ObjectDesc::new("apple"),
        receptacles: vec![
            Receptacle::new("a", "shelf tier"),
            Receptacle::new("b", "shelf tier"),
            Receptacle::new("c", "shelf tier").holding(ObjectDesc::new("banana")),
        ],
        instruction: String::new(),
    }
}

fn path_of(q: &ReasonQuery) -> String {
    match q.validate() {
        Err(ReasonError::InvalidQuery { path, .. }) => path,
        other => panic!("expected an invalid query, got {other:?}"),
    }
}

#[test]
fn a_good_query_validates() {
    assert!(base().validate().is_ok());
}

#[test]
fn empty_receptacle_list_is_refused() {
    let mut q = base();
    q.receptacles.clear();
    assert_eq!(path_of(&q), "receptacles");
}

#[test]
fn duplicate_name_names_both_places() {
    let mut q = base();
    q.receptacles[2].name = "a".into();
    assert_eq!(path_of(&q), "receptacles[2].name");
    let msg = q
        .validate()
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(msg.contains("receptacles[0].name"), "{msg}");
}

#[test]
fn empty_labels_and_names_are_refused() {
    let mut q = base();
    q.target.label = " ".into();
    assert_eq!(path_of(&q), "target.label");
    let mut q = base();
    q.receptacles[1].label.clear();
    assert_eq!(path_of(&q), "receptacles[1].label");
    let mut q = base();
    q.receptacles[1].name.clear();
    assert_eq!(path_of(&q), "receptacles[1].name");
    let mut q = base();
    q.receptacles[2].contents[0].label.clear();
    assert_eq!(path_of(&q), "receptacles[2].contents[0].label");
}

#[test]
fn files_hold_one_query_or_an_array_and_errors_say_where() {
    let one = r#"{"target": {"label": "book"}, "receptacles": [{"name": "s", "label": "shelf"}]}"#;
    let qs = parse_queries(one, Path::new("one.json")).expect("one query");
    assert_eq!(qs.len(), 1);
    assert_eq!(qs[0].instruction, "", "instruction defaults to empty");
    let many = format!("[{one}, {one}]");
    assert_eq!(
        parse_queries(&many, Path::new("m.json"))
            .expect("two")
            .len(),
        2
    );

    let dup = r#"[{"target": {"label": "book"}, "receptacles": [{"name": "s", "label": "shelf"}]},
                  {"target": {"label": "book"}, "receptacles": [{"name": "s", "label": "shelf"}, {"name": "s", "label": "desk"}]}]"#;
    let err = parse_queries(dup, Path::new("d.json")).expect_err("duplicate");
    assert!(err.to_string().contains("[1].receptacles[1].name"), "{err}");

    let unknown = r#"{"target": {"label": "book", "colour": "red"}, "receptacles": []}"#;
    let err = parse_queries(unknown, Path::new("u.json")).expect_err("unknown field");
    assert!(err.to_string().contains("unknown field `colour`"), "{err}");
    assert!(err.to_string().contains("u.json"), "{err}");
}

#[test]
fn query_files_are_parsed_as_strictly_as_scenes_and_errors_say_where() {
    let q = |body: &str| {
        parse_queries(body, Path::new("q.json"))
            .expect_err(body)
            .to_string()
    };
    // Duplicate keys, also in attributes (a `Value` parse kept the last silently).
    let e = q(
        r#"{"target": {"label": "book", "label": "mug"}, "receptacles": [{"name": "s", "label": "shelf"}]}"#,
    );
    assert!(
        e.contains("q.json") && e.contains("target.label") && e.contains("duplicate key"),
        "{e}"
    );
    let e = q(
        r#"{"target": {"label": "book", "attributes": {"genre": "a", "genre": "b"}}, "receptacles": [{"name": "s", "label": "shelf"}]}"#,
    );
    assert!(
        e.contains("target.attributes.genre") && e.contains("line 1 column"),
        "{e}"
    );
    // An array where an object belongs.
    let e = q(r#"{"target": [], "receptacles": [{"name": "s", "label": "shelf"}]}"#);
    assert!(e.contains("target") && e.contains("found an array"), "{e}");
    let e = q(r#"{"target": {"label": "book"}, "receptacles": [[]]}"#);
    assert!(
        e.contains("receptacles[0]") && e.contains("found an array"),
        "{e}"
    );
    // Type errors name the field, line and column.
    let e = q("{\"target\": {\"label\": 3},\n \"receptacles\": []}");
    assert!(
        e.contains("target.label") && e.contains("line 1 column"),
        "{e}"
    );
    // Validation errors name the file, the field and the position.
    let e = q(
        "[{\"target\": {\"label\": \"book\"},\n  \"receptacles\": [{\"name\": \"s\", \"label\": \"\"}]}]",
    );
    assert!(
        e.contains("q.json")
            && e.contains("[0].receptacles[0].label")
            && e.contains("line 2 column"),
        "{e}"
    );
    // A long value is not echoed whole.
    let e = q(&format!(
        r#"{{"target": {{"label": 1, "x": "{}"}}, "receptacles": []}}"#,
        "y".repeat(1 << 20)
    ));
    assert!(e.len() < 1000, "{}", e.len());
}

#[test]
fn errors_in_an_array_of_queries_name_the_index_line_and_column() {
    let q = |body: &str| {
        parse_queries(body, Path::new("many.json"))
            .expect_err(body)
            .to_string()
    };
    let ok = r#"{"target": {"label": "apple"}, "receptacles": [{"name": "a", "label": "bowl"}]}"#;
    // Unknown field, wrong type, missing field, each in the second query on line 3.
    for (bad, field, what) in [
        (
            r#"{"target": {"label": "pear", "colr": "x"}, "receptacles": [{"name": "a", "label": "bowl"}]}"#,
            "[1].target.colr",
            "unknown field",
        ),
        (
            r#"{"target": {"label": 3}, "receptacles": [{"name": "a", "label": "bowl"}]}"#,
            "[1].target.label",
            "invalid type",
        ),
        (
            r#"{"target": {"label": "x"}}"#,
            "[1]",
            "missing field `receptacles`",
        ),
        (
            r#"{"id": "", "target": {"label": "x"}, "receptacles": [{"name": "a", "label": "bowl"}]}"#,
            "[1].id",
            "id is empty",
        ),
    ] {
        let e = q(&format!("[\n {ok},\n {bad}\n]"));
        assert!(
            e.contains("many.json")
                && e.contains(field)
                && e.contains(what)
                && e.contains("line 3"),
            "{e}"
        );
    }
}

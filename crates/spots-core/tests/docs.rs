//! The documentation covers the scene format: every field name of its JSON Schema appears in
//! `docs/scene-format.md` (as `` `name` `` or a dotted path ending in it), and the docs name no
//! paths of the machine they were written on.

use std::collections::BTreeSet;
use std::path::Path;

fn docs_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs")
}

/// Every property name anywhere in the schema.
fn property_names(v: &serde_json::Value, out: &mut BTreeSet<String>) {
    match v {
        serde_json::Value::Object(m) => {
            if let Some(serde_json::Value::Object(props)) = m.get("properties") {
                out.extend(props.keys().cloned());
            }
            for x in m.values() {
                property_names(x, out);
            }
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| property_names(x, out)),
        _ => {}
    }
}

#[test]
fn scene_format_doc_names_every_field_of_the_schema() {
    let doc = std::fs::read_to_string(docs_dir().join("scene-format.md")).expect("scene-format.md");
    let schema: serde_json::Value =
        serde_json::from_str(&spots_core::schema::scene_schema_json()).expect("schema");
    let mut names = BTreeSet::new();
    property_names(&schema, &mut names);
    assert!(names.contains("mjcf") && names.contains("keyframe") && names.contains("multiccd"));
    let missing: Vec<_> = names
        .iter()
        .filter(|n| {
            let plain = format!("`{n}`");
            let dotted = format!(".{n}`");
            let field = format!("`{n}:");
            let quoted = format!("\"{n}\":");
            let prefix = format!("`{n}.");
            ![plain, dotted, field, quoted, prefix]
                .iter()
                .any(|form| doc.contains(form.as_str()))
        })
        .collect();
    assert!(missing.is_empty(), "undocumented scene fields: {missing:?}");
    for section in ["## MJCF worlds", "## MuJoCo settings", "`mjcf_body`"] {
        assert!(doc.contains(section), "scene-format.md lacks {section}");
    }
}

#[test]
fn docs_name_no_machine_paths() {
    let mut files: Vec<_> = std::fs::read_dir(docs_dir())
        .expect("docs/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    let root = docs_dir().join("..");
    files.extend(["README.md", "ARCHITECTURE.md"].map(|f| root.join(f)));
    assert!(files.len() > 5);
    for f in files {
        let text = std::fs::read_to_string(&f).expect("readable");
        for (i, line) in text.lines().enumerate() {
            for bad in ["/work/", "/home/", "/root/", "/Users/", "C:\\Users"] {
                assert!(
                    !line.contains(bad),
                    "{}:{}: a machine path ({bad}): {line}",
                    f.display(),
                    i + 1
                );
            }
        }
    }
}

#[test]
fn readme_and_architecture_list_every_crate() {
    let root = docs_dir().join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let arch = std::fs::read_to_string(root.join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let crates: Vec<_> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .filter_map(Result::ok)
        .filter(|e| e.path().join("Cargo.toml").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(crates.len() >= 7, "{crates:?}");
    for c in crates {
        let name = format!("`crates/{c}`");
        assert!(
            readme
                .lines()
                .any(|l| l.starts_with("| ") && l.contains(&name)),
            "README.md's layout table lacks {name}"
        );
        assert!(arch.contains(&name), "ARCHITECTURE.md lacks {name}");
    }
}

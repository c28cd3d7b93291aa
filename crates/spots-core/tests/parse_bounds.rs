//! Bounded work while parsing (#28): a list past its count limit is refused while it is read,
//! naming its JSON path and the limit; free-text strings have length limits.

use std::time::{Duration, Instant};

use serde_json::{Value, json};
use spots_core::SceneError;
use spots_core::confine::parse_confined;
use spots_core::limits as l;
use spots_core::load::{from_scene, parse_scene};

fn boxed() -> Value {
    json!({"type": "box", "size": [0.1, 0.1, 0.1]})
}

/// A scene with one fixed box and a box target, `edit` applied to its JSON.
fn scene(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = json!({
        "objects": [{"name": "thing", "geometry": boxed()}],
        "target": {"geometry": boxed(), "orientations": [{}]},
        "candidates": {"points": [[0.0, 0.0, 0.5]]}
    });
    edit(&mut v);
    v.to_string()
}

/// `text` with the first `"@"` (a JSON string) replaced by `n` copies of `item`, comma-separated:
/// a big scene without building a `Value` of it.
fn with_many(text: &str, item: &str, n: usize) -> String {
    let list = vec![item; n].join(",");
    text.replacen("\"@\"", &format!("[{list}]"), 1)
}

/// Parses `text` (as the server does, `parse_confined`), expecting a refusal at `field`;
/// prints how long it took.
fn refused(text: &str, field: &str, what: &str) -> SceneError {
    assert!(
        (text.len() as u64) < l::MAX_FILE_BYTES,
        "{what}: the text must pass the size limit"
    );
    let t = Instant::now();
    let e = parse_confined(text, None).expect_err("refused");
    let took = t.elapsed();
    eprintln!(
        "{what}: {} MB refused in {took:?}: {e}",
        text.len() / 1_000_000
    );
    assert_eq!(e.field, field, "{e}");
    // Not a timing test, only a bound far above the figure (about 0.05 s in release).
    assert!(took < Duration::from_secs(20), "{what} took {took:?}");
    e
}

#[test]
fn too_many_objects_are_refused_while_parsing() {
    let text = scene(|v| v["objects"] = json!("@"));
    let one = r#"{"name":"o","geometry":{"type":"box","size":[1,1,1]}}"#;
    let e = refused(&with_many(&text, one, 240_000), "objects", "240000 objects");
    assert!(e.message.contains("more than 10000 objects"), "{e}");
    assert!(e.message.contains("MAX_OBJECTS"), "{e}");
    // At the limit itself the count passes parsing (the names repeat: validation refuses).
    let e = parse_confined(&with_many(&text, one, l::MAX_OBJECTS), None).expect_err("names");
    assert_eq!(e.field, "objects[1].name", "{e}");
}

#[test]
fn a_five_million_vertex_mesh_is_refused_at_its_vertices() {
    let text = scene(|v| {
        v["target"]["geometry"] = json!({"type": "mesh", "vertices": "@", "faces": [[0, 1, 2]]});
    });
    let e = refused(
        &with_many(&text, "[0,0,0]", 5_000_000),
        "target.geometry.vertices",
        "5M vertices",
    );
    for part in [
        "more than 200000 vertices",
        "MAX_MESH_VERTICES",
        "simplify",
        "compound",
    ] {
        assert!(e.message.contains(part), "{part:?} missing: {e}");
    }
}

#[test]
fn nested_lists_name_their_path() {
    // Faces of a mesh inside a compound, inside the second object.
    let text = scene(|v| {
        v["objects"].as_array_mut().expect("objects").push(
            json!({"name": "b", "geometry": {"type": "compound", "parts": [
                {"geometry": boxed()},
                {"geometry": {"type": "mesh", "vertices": [[0, 0, 0]], "faces": "@"}}
            ]}}),
        );
    });
    let e = refused(
        &with_many(&text, "[0,1,2]", l::MAX_MESH_TRIANGLES + 1),
        "objects[1].geometry.parts[1].geometry.faces",
        "faces",
    );
    assert!(e.message.contains("MAX_MESH_TRIANGLES"), "{e}");
    let text = scene(|v| v["candidates"]["points"] = json!("@"));
    let e = refused(
        &with_many(&text, "[0,0,0]", l::MAX_CANDIDATES + 1),
        "candidates.points",
        "points",
    );
    assert!(e.message.contains("MAX_CANDIDATES"), "{e}");
    let text = scene(|v| v["candidates"]["yaw_deg"] = json!("@"));
    refused(
        &with_many(&text, "0", l::MAX_CANDIDATES + 1),
        "candidates.yaw_deg",
        "yaws",
    );
    let text = scene(|v| v["target"]["orientations"] = json!("@"));
    refused(
        &with_many(&text, "{}", l::MAX_CANDIDATES + 1),
        "target.orientations",
        "orientations",
    );
    let text = scene(|v| v["objects"][0]["regions"] = json!("@"));
    let region = r#"{"name":"r","size":[1,1,1]}"#;
    let e = refused(
        &with_many(&text, region, l::MAX_REGIONS + 1),
        "objects[0].regions",
        "regions",
    );
    assert!(e.message.contains("MAX_REGIONS"), "{e}");
    let text = scene(|v| {
        v["objects"][0]["geometry"] = json!({"type": "compound", "parts": "@"});
    });
    let part = r#"{"geometry":{"type":"sphere","radius":0.1}}"#;
    refused(
        &with_many(&text, part, l::MAX_PARTS + 1),
        "objects[0].geometry.parts",
        "parts",
    );
    let text = scene(|v| {
        v["target"]["geometry"] = json!({"type": "urdf", "file": "a.urdf", "package_dirs": "@"});
    });
    let e = refused(
        &with_many(&text, "\"d\"", l::MAX_PACKAGE_DIRS + 1),
        "target.geometry.package_dirs",
        "package_dirs",
    );
    assert!(e.message.contains("MAX_PACKAGE_DIRS"), "{e}");
}

#[test]
fn maps_are_bounded_while_parsing() {
    let attrs: serde_json::Map<String, Value> = (0..=l::MAX_ATTRIBUTES)
        .map(|i| (format!("a{i}"), json!("v")))
        .collect();
    let text = scene(|v| v["objects"][0]["attributes"] = Value::Object(attrs));
    let e = refused(&text, "objects[0].attributes", "attributes");
    assert!(e.message.contains("MAX_ATTRIBUTES"), "{e}");
    let joints: serde_json::Map<String, Value> = (0..=l::MAX_JOINT_POSITIONS)
        .map(|i| (format!("j{i}"), json!(0.0)))
        .collect();
    let text = scene(|v| {
        v["target"]["geometry"] =
            json!({"type": "urdf", "file": "a.urdf", "joint_positions": Value::Object(joints)});
    });
    let e = refused(&text, "target.geometry.joint_positions", "joints");
    assert!(e.message.contains("MAX_JOINT_POSITIONS"), "{e}");
}

#[test]
fn geometry_errors_name_the_field_inside_it() {
    let e = parse_scene(&scene(|v| {
        v["objects"][0]["geometry"]["size"] = json!([1, "x", 1])
    }))
    .expect_err("refused");
    assert_eq!(e.field, "objects[0].geometry.size[1]", "{e}");
    for (g, field, says) in [
        (
            json!({"size": [1, 1, 1]}),
            "target.geometry",
            "missing field `type`",
        ),
        (
            json!({"type": "cone"}),
            "target.geometry",
            "unknown variant `cone`",
        ),
        (
            json!({"type": "sphere"}),
            "target.geometry",
            "missing field `radius`",
        ),
        (
            json!({"type": "sphere", "radius": 1, "size": [1, 1, 1]}),
            "target.geometry",
            "unknown field `size`, expected `radius`",
        ),
        (
            json!({"type": "box", "size": [1, 1, 1], "colour": "red"}),
            "target.geometry",
            "unknown field `colour`",
        ),
        (
            json!({"type": "urdf"}),
            "target.geometry",
            "missing field `file`",
        ),
        (
            json!({"type": "compound", "parts": 3}),
            "target.geometry.parts",
            "expected a sequence",
        ),
    ] {
        let e = parse_scene(&scene(|v| v["target"]["geometry"] = g)).expect_err("refused");
        assert_eq!(e.field, field, "{e}");
        assert!(e.message.contains(says), "{says:?} missing: {e}");
    }
    // Every variant still reads (and writes back) as before.
    for g in [
        json!({"type": "cylinder", "radius": 0.1, "length": 0.2}),
        json!({"type": "capsule", "radius": 0.1, "length": 0.2}),
        json!({"type": "mesh", "file": "m.obj", "scale": [2, 2, 2],
               "collision": {"method": "decompose", "resolution": 32}}),
        json!({"type": "mesh", "vertices": [[0, 0, 0]], "faces": [[0, 0, 0]], "file": null}),
        json!({"type": "compound", "parts": [{"geometry": boxed()}]}),
        json!({"type": "urdf", "file": "a.urdf", "package_dirs": ["p"],
               "joint_positions": {"j": 0.5}}),
        json!({"type": "mjcf_body", "body": "b"}),
    ] {
        let s = parse_scene(&scene(|v| v["target"]["geometry"] = g.clone())).expect("parses");
        let back = serde_json::to_value(&s.target.geometry).expect("serializes");
        let again: spots_core::scene::Geometry = serde_json::from_value(back).expect("reads back");
        assert_eq!(again, s.target.geometry);
    }
}

#[test]
fn long_strings_are_refused_naming_field_length_and_limit() {
    let big = "x".repeat(15 << 20);
    let text = scene(|v| v["objects"][0]["label"] = json!(big));
    let e = parse_confined(&text, None).expect_err("refused");
    assert_eq!(e.field, "objects[0].label", "{e}");
    assert!(
        e.message.contains(&format!("{} characters", 15 << 20)),
        "{e}"
    );
    assert!(
        e.message.contains("256") && e.message.contains("MAX_LABEL_CHARS"),
        "{e}"
    );
    assert!(
        e.message.len() < 300,
        "the error echoes the label: {}",
        e.message.len()
    );
    let long = |n: usize| "é".repeat(n);
    type Edit<'a> = Box<dyn Fn(&mut Value) + 'a>;
    let cases: Vec<(Edit, &str, &str)> = vec![
        (
            Box::new(|v| v["objects"][0]["name"] = json!(long(257))),
            "objects[0].name",
            "MAX_NAME_CHARS",
        ),
        (
            Box::new(|v| v["target"]["label"] = json!(long(257))),
            "target.label",
            "MAX_LABEL_CHARS",
        ),
        (
            Box::new(|v| v["target"]["attributes"] = json!({"colour": long(1025)})),
            "target.attributes.colour",
            "MAX_ATTRIBUTE_CHARS",
        ),
        (
            Box::new(|v| v["objects"][0]["attributes"] = json!({long(257): "red"})),
            "objects[0].attributes.",
            "MAX_NAME_CHARS",
        ),
        (
            Box::new(|v| v["instruction"] = json!(long(2001))),
            "instruction",
            "MAX_INSTRUCTION_CHARS",
        ),
        (
            Box::new(|v| {
                v["objects"][0]["regions"] =
                    json!([{"name": "r", "label": long(257), "size": [1, 1, 1]}]);
            }),
            "objects[0].regions[0].label",
            "MAX_LABEL_CHARS",
        ),
        (
            Box::new(|v| v["target"]["orientations"] = json!([{"name": long(257)}])),
            "target.orientations[0].name",
            "MAX_NAME_CHARS",
        ),
        (
            Box::new(|v| v["candidates"] = json!({"on": [long(257)]})),
            "candidates.on[0]",
            "MAX_NAME_CHARS",
        ),
    ];
    for (edit, field, limit) in cases {
        let e = parse_confined(&scene(edit), None).expect_err("refused");
        assert!(e.field.starts_with(field), "{field}: {e}");
        assert!(e.message.contains(limit), "{limit}: {e}");
    }
    // Paths (a scene from a file: a server's scene names its files inside its assets).
    let text = scene(|v| {
        v["objects"][0]["geometry"] =
            json!({"type": "mesh", "file": format!("{}.obj", "d/".repeat(2100))});
    });
    let e = from_scene(parse_scene(&text).expect("parses"), ".").expect_err("refused");
    assert_eq!(e.field, "objects[0].geometry.file", "{e}");
    assert!(e.message.contains("MAX_PATH_CHARS"), "{e}");
    // At the limits (counted in characters, not bytes), the strings pass.
    let ok = scene(|v| {
        v["objects"][0]["name"] = json!(long(256));
        v["objects"][0]["label"] = json!(long(256));
        v["objects"][0]["attributes"] = json!({long(256): long(1024)});
        v["instruction"] = json!(long(2000));
    });
    parse_confined(&ok, None).expect("at the limits");
}

#[test]
fn scenes_built_in_code_are_counted_too() {
    let mut s = parse_scene(&scene(|_| {})).expect("parses");
    let region: spots_core::scene::RegionSpec =
        serde_json::from_value(json!({"name": "r", "size": [1, 1, 1]})).expect("region");
    s.objects[0].regions = vec![region; l::MAX_REGIONS + 1];
    let e = from_scene(s.clone(), ".").expect_err("refused");
    assert_eq!(e.field, "objects[0].regions", "{e}");
    s.objects[0].regions.clear();
    s.objects[0].attributes = (0..=l::MAX_ATTRIBUTES)
        .map(|i| (format!("a{i}"), "v".to_owned()))
        .collect();
    let e = from_scene(s, ".").expect_err("refused");
    assert_eq!(e.field, "objects[0].attributes", "{e}");
}

#[test]
fn the_hand_written_geometry_parse_keeps_the_schema() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scene.schema.json"),
    )
    .expect("docs/scene.schema.json");
    let now = spots_core::schema::scene_schema_json();
    let diff = now.lines().zip(doc.lines()).find(|(a, b)| a != b);
    assert!(diff.is_none() && now == doc, "the schema changed: {diff:?}");
}

/// The geometry as serde's derive read it before `bounded` (internally tagged, buffered).
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum DerivedGeometry {
    Box {
        size: [f64; 3],
    },
    Sphere {
        radius: f64,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Capsule {
        radius: f64,
        length: f64,
    },
    Mesh {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        file: Option<std::path::PathBuf>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        vertices: Option<Vec<[f64; 3]>>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        faces: Option<Vec<[u32; 3]>>,
        #[serde(default = "unit")]
        scale: [f64; 3],
        #[serde(default)]
        collision: spots_core::scene::MeshCollision,
    },
    Compound {
        parts: Vec<DerivedPart>,
    },
    Urdf {
        file: std::path::PathBuf,
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        package_dirs: Vec<std::path::PathBuf>,
        #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
        joint_positions: std::collections::BTreeMap<String, f64>,
    },
    MjcfBody {
        body: String,
    },
}

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct DerivedPart {
    #[serde(default)]
    pose: spots_core::scene::PoseSpec,
    geometry: DerivedGeometry,
}

fn unit() -> [f64; 3] {
    [1.0; 3]
}

/// Every `geometry` value anywhere in `v`.
fn geometries<'a>(v: &'a Value, out: &mut Vec<&'a Value>) {
    match v {
        Value::Object(m) => {
            if let Some(g) = m.get("geometry") {
                out.push(g);
            }
            m.values().for_each(|x| geometries(x, out));
        }
        Value::Array(a) => a.iter().for_each(|x| geometries(x, out)),
        _ => {}
    }
}

#[test]
fn shipped_scenes_read_as_serde_derive_read_them() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut checked = 0;
    for dir in ["assets/scenes", "tests/scenes"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        for e in entries.filter_map(Result::ok) {
            let path = e.path();
            if path.extension().is_none_or(|x| x != "json") {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("scene");
            let Ok(v) = serde_json::from_str::<Value>(&text) else {
                continue;
            };
            let mut gs = Vec::new();
            geometries(&v, &mut gs);
            for g in gs {
                let derived = serde_json::from_value::<DerivedGeometry>(g.clone());
                let ours = serde_json::from_value::<spots_core::scene::Geometry>(g.clone());
                match (derived, ours) {
                    (Ok(d), Ok(o)) => assert_eq!(
                        serde_json::to_value(&d).expect("json"),
                        serde_json::to_value(&o).expect("json"),
                        "{}",
                        path.display()
                    ),
                    (Err(_), Err(_)) => {}
                    (d, o) => panic!(
                        "{}: derive {:?}, ours {:?}",
                        path.display(),
                        d.err(),
                        o.err()
                    ),
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 20, "only {checked} geometries");
}

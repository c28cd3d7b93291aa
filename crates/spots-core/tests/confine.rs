//! Confinement (#14): a scene sent to the server reads files of its assets folder only, and
//! its errors name the field but never the folder's absolute path.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use spots_core::SceneError;
use spots_core::confine::{AssetsDir, confine_scene, parse_confined};
use spots_core::load::parse_scene;

fn repo_assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

/// A scene with one fixed object of geometry `object` and a target of geometry `target`.
fn scene_json(object: Value, target: Value) -> String {
    json!({
        "objects": [{"name": "thing", "geometry": object}],
        "target": {"geometry": target, "orientations": [{}]},
        "candidates": {"points": [[0.0, 0.0, 0.5]]}
    })
    .to_string()
}

fn boxed() -> Value {
    json!({"type": "box", "size": [0.1, 0.1, 0.1]})
}

/// A closed tetrahedron, inline.
fn inline_mesh() -> Value {
    json!({"type": "mesh",
           "vertices": [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
           "faces": [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]})
}

fn mesh(file: &str) -> Value {
    json!({"type": "mesh", "file": file})
}

/// `confine_scene` on `text`.
fn confine(text: &str, assets: Option<&AssetsDir>) -> Result<(), SceneError> {
    confine_scene(&parse_scene(text).expect("scene parses"), assets)
}

/// The error of a refused scene: at `field`, its text free of every path in `secret`.
fn refused(text: &str, assets: Option<&AssetsDir>, field: &str, secret: &[&Path]) -> String {
    let e = confine(text, assets).expect_err("the scene must be refused");
    assert_eq!(e.field, field, "{e}");
    let shown = e.to_string();
    for s in secret.iter().copied().chain(assets.map(AssetsDir::path)) {
        assert!(
            !shown.contains(&*s.to_string_lossy()),
            "the error names {}: {shown}",
            s.display()
        );
    }
    e.message
}

/// An assets folder and a folder beside it (outside it), with a real mesh in each.
struct Dirs {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    outside: PathBuf,
    assets: AssetsDir,
}

fn dirs() -> Dirs {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = tmp.path().join("assets");
    let outside = tmp.path().join("outside");
    for d in [&root, &outside] {
        std::fs::create_dir_all(d).expect("mkdir");
        std::fs::copy(repo_assets().join("meshes/plate.obj"), d.join("plate.obj")).expect("copy");
    }
    let assets = AssetsDir::new(&root).expect("assets dir");
    Dirs {
        _tmp: tmp,
        root,
        outside,
        assets,
    }
}

#[test]
fn confine_an_absolute_path_is_refused() {
    let d = dirs();
    let abs = d.outside.join("plate.obj");
    let text = scene_json(mesh(&abs.to_string_lossy()), boxed());
    let m = refused(
        &text,
        Some(&d.assets),
        "objects[0].geometry.file",
        &[&d.outside],
    );
    assert!(m.contains("an absolute path"), "{m}");
    assert!(m.contains("only inside --assets"), "{m}");
    // Even one that points inside the folder.
    let inside = d.assets.path().join("plate.obj");
    let text = scene_json(boxed(), mesh(&inside.to_string_lossy()));
    refused(&text, Some(&d.assets), "target.geometry.file", &[]);
}

#[test]
fn confine_a_dotdot_that_climbs_out_of_the_folder_is_refused() {
    let d = dirs();
    std::fs::create_dir(d.root.join("a")).expect("mkdir");
    for p in [
        "../outside/plate.obj",
        "a/../../outside/plate.obj",
        "../etc/passwd",
    ] {
        let text = scene_json(boxed(), mesh(p));
        let m = refused(&text, Some(&d.assets), "target.geometry.file", &[]);
        assert!(
            m.contains(&format!("`{p}`")) && m.contains("a path out of the assets directory"),
            "{m}"
        );
    }
    // Paths that stay inside, `..` or not, are fine.
    for p in ["./plate.obj", "a/../plate.obj"] {
        confine(&scene_json(boxed(), mesh(p)), Some(&d.assets)).expect(p);
    }
}

#[test]
fn confine_within_a_scene_folder_paths_start_there_and_still_stay_inside() {
    let d = dirs();
    std::fs::create_dir(d.root.join("scenes")).expect("mkdir");
    let scenes = d
        .assets
        .within(Path::new("scenes"))
        .expect("scenes is inside");
    assert_eq!(scenes.scene_dir(), d.assets.path().join("scenes"));
    // A scene kept in scenes/ names its mesh as ../plate.obj, and it loads.
    let src = parse_confined(&scene_json(boxed(), mesh("../plate.obj")), Some(&scenes))
        .expect("../plate.obj from scenes/ is inside");
    assert_eq!(src.base_dir, d.assets.path().join("scenes"));
    // One level more is out.
    let m = refused(
        &scene_json(boxed(), mesh("../../outside/plate.obj")),
        Some(&scenes),
        "target.geometry.file",
        &[&d.outside],
    );
    assert!(m.contains("a path out of the assets directory"), "{m}");
    // The folder itself must be inside, relative, without `..`, and exist.
    for bad in ["..", "../outside", "/tmp", "missing", "plate.obj"] {
        let e = d.assets.within(Path::new(bad)).expect_err(bad);
        assert!(!e.contains(&*d.assets.path().to_string_lossy()), "{e}");
    }
}

#[cfg(unix)]
#[test]
fn confine_a_link_out_of_the_folder_is_refused_and_reads_as_a_missing_file() {
    use std::os::unix::fs::symlink;
    let d = dirs();
    symlink(d.outside.join("plate.obj"), d.root.join("link.obj")).expect("symlink");
    symlink(&d.outside, d.root.join("linked_dir")).expect("symlink");
    // A link that stays inside is fine.
    symlink(d.root.join("plate.obj"), d.root.join("inner.obj")).expect("symlink");
    confine(&scene_json(mesh("inner.obj"), boxed()), Some(&d.assets)).expect("a link inside");
    let link = refused(
        &scene_json(mesh("link.obj"), boxed()),
        Some(&d.assets),
        "objects[0].geometry.file",
        &[&d.outside],
    );
    refused(
        &scene_json(mesh("linked_dir/plate.obj"), boxed()),
        Some(&d.assets),
        "objects[0].geometry.file",
        &[&d.outside],
    );
    // Whether the file outside exists is not told: a missing file reads the same.
    let missing = refused(
        &scene_json(mesh("nothing.obj"), boxed()),
        Some(&d.assets),
        "objects[0].geometry.file",
        &[],
    );
    assert_eq!(link.replace("link.obj", "nothing.obj"), missing);
}

#[test]
fn confine_relative_files_inside_are_accepted_and_the_scene_loads() {
    let assets = AssetsDir::new(repo_assets()).expect("assets");
    let compound = json!({"type": "compound", "parts": [
        {"geometry": boxed()},
        {"geometry": mesh("meshes/plate.obj")}
    ]});
    let text = scene_json(compound, mesh("meshes/plate.obj"));
    let src = parse_confined(&text, Some(&assets)).expect("a mesh inside the assets");
    assert_eq!(src.base_dir, assets.path());
    // The shipped URDF package, named relative to the assets folder.
    let mut cabinet: Value = serde_json::from_str(
        &std::fs::read_to_string(repo_assets().join("scenes/cabinet_urdf.json")).expect("read"),
    )
    .expect("json");
    let g = "/objects/1/geometry";
    assert_eq!(cabinet.pointer(&format!("{g}/type")), Some(&json!("urdf")));
    let mut set = |key: &str, v: Value| {
        if let Some(x) = cabinet.pointer_mut(g) {
            x[key] = v;
        }
        cabinet.to_string()
    };
    let text = set("file", json!("urdf/cabinet_description/urdf/cabinet.urdf"));
    parse_confined(&text, Some(&assets)).expect("the cabinet URDF");
    let text = set("package_dirs", json!(["urdf"]));
    parse_confined(&text, Some(&assets)).expect("with package_dirs");
    // As written for the CLI, relative to assets/scenes, it leaves the folder.
    let text = set(
        "file",
        json!("../urdf/cabinet_description/urdf/cabinet.urdf"),
    );
    let e = parse_confined(&text, Some(&assets)).expect_err("`..`");
    assert_eq!(e.field, "objects[1].geometry.file");
    assert!(e.message.contains(" at line "), "located: {e}");
    // A part of a compound is named by its own field.
    let compound = json!({"type": "compound", "parts": [
        {"geometry": boxed()}, {"geometry": mesh("meshes/none.obj")}
    ]});
    refused(
        &scene_json(compound, boxed()),
        Some(&assets),
        "objects[0].geometry.parts[1].geometry.file",
        &[],
    );
}

#[test]
fn confine_package_dirs_must_be_folders_inside() {
    let assets = AssetsDir::new(repo_assets()).expect("assets");
    let urdf = |dirs: Value| {
        scene_json(
            json!({"type": "urdf", "file": "urdf/cabinet_description/urdf/cabinet.urdf",
                   "package_dirs": dirs}),
            boxed(),
        )
    };
    let m = refused(
        &urdf(json!(["urdf", "../.."])),
        Some(&assets),
        "objects[0].geometry.package_dirs[1]",
        &[],
    );
    assert!(m.contains("out of the assets directory"), "{m}");
    refused(
        &urdf(json!(["/usr/share"])),
        Some(&assets),
        "objects[0].geometry.package_dirs[0]",
        &[],
    );
    refused(
        &urdf(json!(["meshes/plate.obj"])),
        Some(&assets),
        "objects[0].geometry.package_dirs[0]",
        &[],
    );
}

fn write_urdf(path: &Path, mesh: &str) {
    let text = format!(
        r#"<?xml version="1.0"?>
<robot name="r">
  <link name="base">
    <collision><geometry><mesh filename="{mesh}"/></geometry></collision>
  </link>
</robot>
"#
    );
    std::fs::write(path, text).expect("write urdf");
}

#[test]
fn confine_a_urdf_mesh_outside_is_refused() {
    let d = dirs();
    let outside = d.outside.join("plate.obj");
    let urdf = scene_json(json!({"type": "urdf", "file": "r.urdf"}), boxed());
    for reference in [
        format!("file://{}", outside.display()),
        "../outside/plate.obj".to_owned(),
    ] {
        write_urdf(&d.root.join("r.urdf"), &reference);
        let m = refused(
            &urdf,
            Some(&d.assets),
            "objects[0].geometry.file",
            &[&d.outside],
        );
        assert!(m.contains("`r.urdf`: link \"base\""), "{m}");
    }
    // The same URDF with the mesh inside passes.
    write_urdf(&d.root.join("r.urdf"), "plate.obj");
    confine(&urdf, Some(&d.assets)).expect("a mesh beside the URDF");
    write_urdf(
        &d.root.join("r.urdf"),
        &format!("file://{}", d.assets.path().join("plate.obj").display()),
    );
    confine(&urdf, Some(&d.assets)).expect("file:// inside the folder");
    // A mesh that is nowhere is refused too, without listing the places tried.
    write_urdf(&d.root.join("r.urdf"), "package://nowhere/none.obj");
    let m = refused(&urdf, Some(&d.assets), "objects[0].geometry.file", &[]);
    assert!(m.contains("package_dirs"), "{m}");
}

/// The loader looks for `package://NAME/` in the folders above the URDF, past the assets
/// folder: a package folder that holds the assets folder is found, and its files are read.
#[test]
fn confine_a_package_found_above_the_assets_folder_is_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let pkg = tmp.path().join("secret_pkg");
    let root = pkg.join("assets");
    std::fs::create_dir_all(&root).expect("mkdir");
    std::fs::copy(
        repo_assets().join("meshes/plate.obj"),
        pkg.join("plate.obj"),
    )
    .expect("copy");
    write_urdf(&root.join("r.urdf"), "package://secret_pkg/plate.obj");
    let assets = AssetsDir::new(&root).expect("assets");
    // Without the check, the loader reads the file outside the assets folder.
    let g: spots_core::scene::Geometry =
        serde_json::from_value(json!({"type": "urdf", "file": "r.urdf"})).expect("geometry");
    let parts = spots_core::geometry::convex_parts(
        &g,
        "objects[0].geometry",
        assets.path(),
        &mut spots_core::geometry::MeshCache::default(),
    )
    .expect("the loader finds the package above the folder");
    assert!(!parts.is_empty());
    let text = scene_json(json!({"type": "urdf", "file": "r.urdf"}), boxed());
    refused(&text, Some(&assets), "objects[0].geometry.file", &[&pkg]);
    // A package inside the folder is found first, and passes.
    let inner = root.join("secret_pkg");
    std::fs::create_dir(&inner).expect("mkdir");
    std::fs::copy(
        repo_assets().join("meshes/plate.obj"),
        inner.join("plate.obj"),
    )
    .expect("copy");
    let text = scene_json(
        json!({"type": "urdf", "file": "r.urdf", "package_dirs": ["."]}),
        boxed(),
    );
    confine(&text, Some(&assets)).expect("the package inside, through package_dirs");
}

#[test]
fn confine_an_mjcf_include_outside_is_refused() {
    let d = dirs();
    let world =
        |body: &str| format!("<mujoco><compiler meshdir=\"m\"/>{body}<worldbody/></mujoco>");
    std::fs::write(d.outside.join("inc.xml"), "<mujoco/>").expect("write");
    let text = scene_json(boxed(), boxed());
    let mut v: Value = serde_json::from_str(&text).expect("json");
    v["objects"] = json!([]);
    v["mjcf"] = json!({"file": "world.xml"});
    let text = v.to_string();
    let check = |body: &str| {
        std::fs::write(d.root.join("world.xml"), world(body)).expect("write");
        confine(&text, Some(&d.assets))
    };
    for body in [
        r#"<include file="../outside/inc.xml"/>"#,
        r#"<asset><mesh name="p" file="../outside/plate.obj"/></asset>"#,
        r#"<compiler meshdir="../outside"/><asset><mesh name="p" file="plate.obj"/></asset>"#,
        r#"<asset><texture name="t" type="cube" fileback="../outside/plate.obj"/></asset>"#,
    ] {
        std::fs::write(d.root.join("world.xml"), world(body)).expect("write");
        let m = refused(&text, Some(&d.assets), "mjcf.file", &[&d.outside]);
        assert!(m.contains("`world.xml`"), "{m}");
    }
    let abs = format!(
        r#"<include file="{}"/>"#,
        d.outside.join("inc.xml").display()
    );
    std::fs::write(d.root.join("world.xml"), world(&abs)).expect("write");
    let m = refused(&text, Some(&d.assets), "mjcf.file", &[&d.outside]);
    assert!(m.contains("an absolute path"), "{m}");
    // An included file inside that includes one outside.
    std::fs::create_dir(d.root.join("parts")).expect("mkdir");
    std::fs::write(
        d.root.join("parts/a.xml"),
        r#"<mujoco><include file="../../outside/inc.xml"/></mujoco>"#,
    )
    .expect("write");
    let inner = r#"<include file="parts/a.xml"/>"#;
    std::fs::write(d.root.join("world.xml"), world(inner)).expect("write");
    let m = refused(&text, Some(&d.assets), "mjcf.file", &[&d.outside]);
    assert!(m.contains("parts/a.xml"), "{m}");
    // Inside, all is well (a missing file is MuJoCo's to report).
    std::fs::write(d.root.join("parts/a.xml"), "<mujoco/>").expect("write");
    check(inner).expect("an include inside");
    check(r#"<asset><mesh name="p" file="plate.obj"/><mesh name="q" file="gone.obj"/></asset>"#)
        .expect("meshes inside");
    // Includes nest at most 16 deep.
    for i in 0..20 {
        let next = format!(r#"<mujoco><include file="n{}.xml"/></mujoco>"#, i + 1);
        std::fs::write(d.root.join(format!("parts/n{i}.xml")), next).expect("write");
    }
    std::fs::write(d.root.join("parts/n20.xml"), "<mujoco/>").expect("write");
    let m = check(r#"<include file="parts/n0.xml"/>"#).expect_err("too deep");
    assert!(m.message.contains("deeper than 16"), "{m}");
    std::fs::write(d.root.join("parts/n15.xml"), "<mujoco/>").expect("write");
    check(r#"<include file="parts/n0.xml"/>"#).expect("16 deep");
}

#[test]
fn confine_the_shipped_mjcf_worlds_pass() {
    let assets = AssetsDir::new(repo_assets()).expect("assets");
    for file in ["mjcf/shelf_world.xml", "mjcf/arm_world.xml"] {
        let mut v: Value = serde_json::from_str(&scene_json(boxed(), boxed())).expect("json");
        v["objects"] = json!([]);
        v["mjcf"] = json!({ "file": file });
        confine(&v.to_string(), Some(&assets)).expect(file);
    }
}

#[cfg(unix)]
#[test]
fn confine_a_gltf_buffer_linked_out_is_refused() {
    let d = dirs();
    std::fs::write(d.outside.join("buf.bin"), [0u8; 16]).expect("write");
    std::os::unix::fs::symlink(d.outside.join("buf.bin"), d.root.join("buf.bin")).expect("symlink");
    let gltf = json!({"asset": {"version": "2.0"},
                      "buffers": [{"uri": "buf.bin", "byteLength": 16}]});
    std::fs::write(d.root.join("m.gltf"), gltf.to_string()).expect("write");
    let m = refused(
        &scene_json(boxed(), mesh("m.gltf")),
        Some(&d.assets),
        "target.geometry.file",
        &[&d.outside],
    );
    assert!(m.contains("glTF buffer `buf.bin`"), "{m}");
    std::fs::remove_file(d.root.join("buf.bin")).expect("rm");
    std::fs::write(d.root.join("buf.bin"), [0u8; 16]).expect("write");
    confine(&scene_json(boxed(), mesh("m.gltf")), Some(&d.assets)).expect("buffer inside");
}

#[test]
fn confine_without_an_assets_folder_no_file_is_taken_and_inline_meshes_are() {
    let no_files = "this server takes no files: inline the mesh (`vertices` and `faces`), or \
                    start the server with --assets DIR";
    let cases = [
        (
            scene_json(mesh("meshes/plate.obj"), boxed()),
            "objects[0].geometry.file",
        ),
        (
            scene_json(boxed(), mesh("/etc/passwd")),
            "target.geometry.file",
        ),
        (
            scene_json(json!({"type": "urdf", "file": "r.urdf"}), boxed()),
            "objects[0].geometry.file",
        ),
    ];
    for (text, field) in &cases {
        let m = refused(text, None, field, &[]);
        assert!(m.contains(no_files), "{m}");
    }
    let mut v: Value = serde_json::from_str(&scene_json(boxed(), boxed())).expect("json");
    v["objects"] = json!([]);
    v["mjcf"] = json!({"file": "world.xml"});
    let m = refused(&v.to_string(), None, "mjcf.file", &[]);
    assert!(m.contains(no_files), "{m}");
    let src = parse_confined(&scene_json(inline_mesh(), inline_mesh()), None)
        .expect("inline meshes need no files");
    assert_eq!(src.scene.objects.len(), 1);
}

#[test]
fn confine_the_assets_folder_is_canonical_and_redacted() {
    let d = dirs();
    let dotted = d.root.join("../assets");
    let a = AssetsDir::new(&dotted).expect("assets");
    assert_eq!(a, d.assets);
    assert!(a.path().is_absolute() && !a.path().ends_with(".."));
    let m = format!("{}/x.obj: cannot read", a.path().display());
    assert_eq!(a.redact(&m), "<assets>/x.obj: cannot read");
    assert!(AssetsDir::new(d.root.join("plate.obj")).is_err());
    assert!(AssetsDir::new(d.root.join("missing")).is_err());
    assert!(AssetsDir::new("/").is_err());
}

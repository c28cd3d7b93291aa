//! MJCF worlds: a scene whose environment is an MJCF file the project writes itself
//! (`assets/mjcf/shelf_world.xml`: a shelf made of boxes, a mug made of 14 convex mesh
//! pieces, includes, a mesh directory, default classes, degrees and a visual-only geom).
#![cfg(feature = "mujoco")]

use std::path::{Path, PathBuf};

use spots_core::SpotsError;
use spots_core::pipeline::VerifyRun;
use spots_core::prepare::PreparedScene;
use spots_physics::{MujocoBackend, RapierBackend};

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/mjcf")
        .join(name)
}

fn verify(name: &str) -> VerifyRun {
    let src = spots_core::load_scene(&asset(name)).expect("scene loads");
    spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {}).expect("verify runs")
}

/// Tops of the shelf's three boards (tier centres at 0.01, 0.36, 0.71 m, 10 mm half thickness).
const TIER_TOPS: [f64; 3] = [0.02, 0.37, 0.72];

#[test]
fn the_world_is_read_back_as_convex_parts() {
    let src = spots_core::load_scene(&asset("mug_on_shelf.json")).expect("scene loads");
    let scene = PreparedScene::with_backend(&src, &MujocoBackend).expect("prepares");
    let names: Vec<&str> = scene.fixed.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(
        names,
        ["world", "shelf"],
        "the floor is the world body's geom"
    );
    let shelf = &scene.fixed[1];
    // Six boards; the visual-only label card is not a collision part.
    assert_eq!(shelf.parts.len(), 6);
    // The default class's friction was applied.
    assert!((shelf.friction - 0.7).abs() < 1e-12, "{}", shelf.friction);
    // euler="0 0 30" in degrees: the shelf is turned 30 degrees about z.
    let yaw = shelf
        .pose
        .rotation
        .to_euler(glam::EulerRot::ZYX)
        .0
        .to_degrees();
    assert!((yaw - 30.0).abs() < 1e-6, "yaw {yaw}");
    // The mug: 14 convex mesh pieces (base, 12 wall segments, handle), its mass from the file.
    assert_eq!(scene.target.parts.len(), 14);
    assert!(scene.target.mass.mass > 0.05 && scene.target.mass.mass < 0.1);
    assert!(scene.loose.is_empty());
    assert_eq!(
        scene.mjcf.as_ref().and_then(|m| m.target_body.as_deref()),
        Some("mug")
    );
}

#[test]
fn mug_from_the_file_stands_on_every_tier() {
    let run = verify("mug_on_shelf.json");
    let r = &run.result;
    let stable: Vec<_> = r.tested.iter().filter(|t| t.stable).collect();
    assert!(
        stable.len() >= 10,
        "{} stable of {}",
        stable.len(),
        r.tested.len()
    );
    for tier in TIER_TOPS {
        assert!(
            stable
                .iter()
                .any(|t| t.start.is_some_and(|s| (s.position[2] - tier).abs() < 0.01)),
            "no stable mug on the tier at {tier} m"
        );
    }
    // Placement did not see the visual label card: the bottom tier under it has candidates.
    assert!(stable.iter().any(|t| {
        t.start.is_some_and(|s| {
            (s.position[2] - TIER_TOPS[0]).abs() < 0.01
                && s.position[0].abs() < 0.1
                && s.position[1].abs() < 0.1
        })
    }));
    // Edge candidates exist that fall off (the verdicts are not all one way).
    assert!(stable.len() < r.stats.simulated, "every candidate stable");
}

#[test]
fn a_target_given_as_usual_is_attached_to_the_file() {
    let run = verify("box_on_shelf.json");
    let r = &run.result;
    assert!(
        r.stats.stable >= 10,
        "{} stable of {}",
        r.stats.stable,
        r.stats.tested
    );
    // The file's mug is a loose body now, standing on the floor.
    assert_eq!(run.scene.loose.len(), 1);
    assert_eq!(run.scene.loose[0].name, "mug");
}

#[test]
fn rapier_refuses_an_mjcf_world_as_bad_input() {
    let src = spots_core::load_scene(&asset("mug_on_shelf.json")).expect("scene loads");
    let e = spots_core::verify(
        &src,
        &RapierBackend::default(),
        &Default::default(),
        &|_| {},
    )
    .expect_err("rapier cannot read MJCF");
    assert!(matches!(e, SpotsError::Scene(_)), "{e}");
    assert!(e.is_bad_input());
    assert!(e.to_string().contains("use the mujoco backend"), "{e}");
}

#[test]
fn bad_mjcf_is_reported_with_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let xml = dir.path().join("broken.xml");
    std::fs::write(
        &xml,
        "<mujoco><worldbody><geom type=\"box\"/></wrongtag></mujoco>",
    )
    .expect("write");
    let scene = dir.path().join("s.json");
    std::fs::write(
        &scene,
        r#"{"mjcf": {"file": "broken.xml"}, "target": {"geometry": {"type": "sphere", "radius": 0.02},
            "orientations": [{}]}, "candidates": {"points": [[0, 0, 0]]}}"#,
    )
    .expect("write");
    let src = spots_core::load_scene(&scene).expect("the scene itself is valid");
    let e = spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {})
        .expect_err("broken MJCF");
    assert!(e.is_bad_input(), "{e}");
    assert!(e.to_string().contains("broken.xml"), "{e}");
}

#[test]
fn mjcf_scenes_are_validated_at_load() {
    let dir = tempfile::tempdir().expect("tempdir");
    let write = |body: &str| {
        let p = dir.path().join("s.json");
        std::fs::write(&p, body).expect("write");
        p
    };
    // An absolute path: the world's includes and meshes stay beside it.
    let world = serde_json::to_string(&asset("shelf_world.xml")).expect("path");
    // mjcf_body without an MJCF environment
    let p = write(
        r#"{"objects": [], "target": {"geometry": {"type": "mjcf_body", "body": "mug"},
            "orientations": [{}]}, "candidates": {"points": [[0, 0, 0]]}}"#,
    );
    let e = spots_core::load_scene(&p).expect_err("no mjcf");
    assert_eq!(e.field, "target.geometry");
    // a mass beside an mjcf_body
    let p = write(&format!(
        r#"{{"mjcf": {{"file": {world}}}, "target": {{"geometry": {{"type": "mjcf_body", "body": "mug"}},
            "mass": 1.0, "orientations": [{{}}]}}, "candidates": {{"points": [[0, 0, 0]]}}}}"#
    ));
    let e = spots_core::load_scene(&p).expect_err("mass given");
    assert_eq!(e.field, "target.mass");
    // a missing file
    let p = write(
        r#"{"mjcf": {"file": "nope.xml"}, "target": {"geometry": {"type": "sphere", "radius": 0.02},
            "orientations": [{}]}, "candidates": {"points": [[0, 0, 0]]}}"#,
    );
    let e = spots_core::load_scene(&p).expect_err("missing file");
    assert_eq!(e.field, "mjcf.file");
    // an unknown body
    let p = write(&format!(
        r#"{{"mjcf": {{"file": {world}}}, "target": {{"geometry": {{"type": "mjcf_body", "body": "cup"}},
            "orientations": [{{}}]}}, "candidates": {{"points": [[0, 0, 0]]}}}}"#
    ));
    let src = spots_core::load_scene(&p).expect("valid until compiled");
    let e = PreparedScene::with_backend(&src, &MujocoBackend).expect_err("no body cup");
    assert_eq!(e.field, "target.geometry.body");
    assert!(e.message.contains("cup"), "{}", e.message);
}

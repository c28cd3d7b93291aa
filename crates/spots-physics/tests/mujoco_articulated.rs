//! Articulated MJCF worlds: `assets/mjcf/arm_world.xml`, built like the authors' kitchen and
//! bookshelf scenes (a UR5e-like arm with hinge, ball and slide joints, actuators, a tendon,
//! an equality constraint and sensors, on a fixed table beside a fixed dish rack, a cabinet
//! with a drawer, a loose plate, a keyframe). Its visual-only meshes are not in the
//! repository (as some of the authors' are not in theirs): each test copies the world into a
//! temporary directory and writes placeholder meshes there.
#![cfg(feature = "mujoco")]

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;
use spots_core::math::DVec3;
use spots_core::pipeline::VerifyRun;
use spots_core::prepare::PreparedScene;
use spots_physics::MujocoBackend;
use spots_physics::mujoco::compile;

/// The arm's bodies, base first (the base has no joint: it is welded to the world).
const ARM: [&str; 8] = [
    "base",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_link",
    "camera",
    "finger_left",
    "finger_right",
];

/// The visual-only meshes `arm_world.xml` needs and the repository lacks.
const MISSING_MESHES: [&str; 3] = [
    "shoulder_visual.obj",
    "upperarm_visual.obj",
    "forearm_visual.obj",
];

fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/mjcf")
        .join(name)
}

/// A tetrahedron 1 cm across: a stand-in for a missing visual mesh.
const PLACEHOLDER_OBJ: &str = "# placeholder for a missing visual mesh\n\
    v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\n\
    f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

/// The world copied into a temporary directory, with placeholders for the missing meshes.
fn world_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir_all(dir.path().join("parts")).expect("mkdir");
    std::fs::create_dir_all(dir.path().join("arm_meshes")).expect("mkdir");
    std::fs::copy(asset("arm_world.xml"), dir.path().join("arm_world.xml")).expect("copy");
    std::fs::copy(asset("parts/arm.xml"), dir.path().join("parts/arm.xml")).expect("copy");
    for m in MISSING_MESHES {
        std::fs::write(dir.path().join("arm_meshes").join(m), PLACEHOLDER_OBJ).expect("write");
    }
    dir
}

/// A scene in `dir` on `arm_world.xml`: a 5 cm wooden cube placed on `on`.
fn scene(dir: &Path, keyframe: Option<&str>, on: &str, spacing: f64) -> PathBuf {
    let key = keyframe.map_or_else(String::new, |k| format!(r#", "keyframe": "{k}""#));
    let text = format!(
        r#"{{"version": 1, "mjcf": {{"file": "arm_world.xml"{key}}},
            "target": {{"name": "block", "geometry": {{"type": "box", "size": [0.05, 0.05, 0.05]}},
                       "density": 600.0, "orientations": [{{"name": "flat"}}]}},
            "candidates": {{"on": ["{on}"], "spacing": {spacing}}},
            "params": {{"seed": 0}}}}"#
    );
    let p = dir.join("scene.json");
    std::fs::write(&p, text).expect("write");
    p
}

fn prepare(p: &Path) -> PreparedScene {
    let src = spots_core::load_scene(p).expect("scene loads");
    PreparedScene::with_backend(&src, &MujocoBackend).expect("prepares")
}

fn verify(p: &Path) -> VerifyRun {
    let src = spots_core::load_scene(p).expect("scene loads");
    spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {}).expect("verify runs")
}

fn fixed_position(scene: &PreparedScene, name: &str) -> DVec3 {
    scene
        .fixed
        .iter()
        .find(|b| b.name == name)
        .unwrap_or_else(|| panic!("no fixed body {name}"))
        .pose
        .position
}

fn close(a: DVec3, b: [f64; 3], tol: f64) -> bool {
    (a - DVec3::from_array(b)).length() < tol
}

#[test]
fn the_articulated_world_loads_with_the_arm_fixed() {
    let dir = world_dir();
    let scene = prepare(&scene(dir.path(), None, "table", 0.1));
    let names: Vec<&str> = scene.fixed.iter().map(|b| b.name.as_str()).collect();
    for n in ARM
        .iter()
        .chain(&["world", "table", "rack", "cabinet", "drawer"])
    {
        assert!(
            names.contains(n),
            "{n} not among the fixed bodies {names:?}"
        );
    }
    assert!(scene.fixed.iter().all(|b| b.fixed));
    // The loose plate stays dynamic.
    let loose: Vec<&str> = scene.loose.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(loose, ["plate"]);
    // qpos0: the upper arm and forearm lie along +x, one metre up.
    assert!(close(
        fixed_position(&scene, "forearm_link"),
        [0.4, 0.0, 1.0],
        1e-9
    ));
    assert!(close(
        fixed_position(&scene, "wrist_link"),
        [0.7, 0.0, 1.0],
        1e-9
    ));
    assert!(close(
        fixed_position(&scene, "drawer"),
        [-0.8, 0.9, 0.3],
        1e-9
    ));
}

#[test]
fn a_target_is_verified_on_the_table_next_to_the_arm() {
    let dir = world_dir();
    let run = verify(&scene(dir.path(), None, "table", 0.1));
    let r = &run.result;
    assert!(
        r.stats.stable >= 10,
        "{} stable of {}",
        r.stats.stable,
        r.stats.tested
    );
    let table_top = 0.8;
    let stable: Vec<_> = r.tested.iter().filter(|t| t.stable).collect();
    // On the table top, or on the loose plate (2 cm thick) lying on it.
    for t in &stable {
        let s = t.start.expect("start pose");
        let z = s.position[2] - table_top - 0.025;
        assert!(
            z.abs() < 0.01 || (z - 0.03).abs() < 0.01,
            "a stable block neither on the table nor on the plate: {s:?}"
        );
    }
    // Next to the arm's base (at the origin, on the table).
    assert!(
        stable.iter().any(|t| t
            .start
            .is_some_and(|s| { s.position[0].hypot(s.position[1]) < 0.3 })),
        "no stable block next to the arm"
    );
}

/// The simulated model has no joints left but the plate's and the target's, and a rollout
/// leaves every arm body exactly where placement saw it.
#[test]
fn the_arm_does_not_move_during_a_rollout() {
    let dir = world_dir();
    let scene = prepare(&scene(dir.path(), None, "table", 0.1));
    let c = compile(&scene).expect("compiles");
    let m = &c.model;
    assert_eq!(
        m.jnt_type().len(),
        2,
        "only the plate's and the target's free joints"
    );
    assert!(
        m.jnt_type().iter().all(|t| *t == MjtJoint::mjJNT_FREE),
        "{:?}",
        m.jnt_type()
    );
    assert_eq!(
        m.actuator_trntype().len(),
        0,
        "the arm's actuators went with its joints"
    );
    assert_eq!(m.eq_type().len(), 0);
    assert_eq!(m.tendon_adr().len(), 0);
    assert_eq!(m.sensor_type().len(), 0);
    let ids: Vec<usize> = ARM
        .iter()
        .map(|n| m.name_to_id(MjtObjBase::mjOBJ_BODY, n).expect("arm body"))
        .collect();
    let mut data = MjData::try_new(m).expect("data");
    data.forward();
    for (n, b) in ARM.iter().zip(&ids) {
        let p = DVec3::from_array(data.xpos()[*b]);
        assert!(
            close(p, fixed_position(&scene, n).to_array(), 1e-9),
            "{n} at {p} in the simulation, {} in placement",
            fixed_position(&scene, n)
        );
    }
    let before: Vec<([f64; 3], [f64; 4])> = ids
        .iter()
        .map(|b| (data.xpos()[*b], data.xquat()[*b]))
        .collect();
    // Push the arm with the target (it starts above the forearm and falls onto it).
    let t = c.target_body;
    let j = usize::try_from(m.body_jntadr()[t]).expect("joint");
    let q = usize::try_from(m.jnt_qposadr()[j]).expect("qpos");
    data.qpos_mut()[q..q + 3].copy_from_slice(&[0.5, 0.0, 1.2]);
    for _ in 0..1000 {
        data.step();
    }
    let z = data.xpos()[t][2];
    assert!(z > 1.0 && z < 1.1, "the block rests on the forearm: z {z}");
    for ((n, b), (p, r)) in ARM.iter().zip(&ids).zip(&before) {
        assert_eq!(data.xpos()[*b], *p, "{n} moved");
        assert_eq!(data.xquat()[*b], *r, "{n} turned");
    }
}

#[test]
fn a_keyframe_poses_the_arm_and_the_loose_bodies() {
    let dir = world_dir();
    let scene = prepare(&scene(dir.path(), Some("turned"), "table", 0.1));
    // The arm turned a quarter turn about z and the shoulder lifted 0.3 rad.
    let (s, c) = (0.3f64.sin(), 0.3f64.cos());
    let forearm = [0.0, 0.4 * c, 1.0 - 0.4 * s];
    assert!(
        close(fixed_position(&scene, "forearm_link"), forearm, 1e-9),
        "{}",
        fixed_position(&scene, "forearm_link")
    );
    assert!(close(
        fixed_position(&scene, "drawer"),
        [-0.8, 0.7, 0.3],
        1e-9
    ));
    assert_eq!(scene.loose.len(), 1);
    assert!(close(
        scene.loose[0].pose.position,
        [0.4, -0.35, 0.82],
        1e-9
    ));
    // The simulation holds the same configuration, and the plate starts at the keyframe.
    let c = compile(&scene).expect("compiles");
    let m = &c.model;
    let mut data = MjData::try_new(m).expect("data");
    data.forward();
    let b = m
        .name_to_id(MjtObjBase::mjOBJ_BODY, "forearm_link")
        .expect("forearm");
    assert!(close(DVec3::from_array(data.xpos()[b]), forearm, 1e-9));
    let plate = m
        .name_to_id(MjtObjBase::mjOBJ_BODY, "plate")
        .expect("plate");
    assert!(close(
        DVec3::from_array(data.xpos()[plate]),
        [0.4, -0.35, 0.82],
        1e-9
    ));
    assert_eq!(m.key_time().len(), 0, "keyframes are not simulated");
    // Placement agrees with the simulation: blocks still stand on the table.
    let run = verify(&scene_path_with_key(dir.path()));
    assert!(run.result.stats.stable >= 10, "{}", run.result.stats.stable);
}

fn scene_path_with_key(dir: &Path) -> PathBuf {
    scene(dir, Some("turned"), "table", 0.1)
}

#[test]
fn a_bad_keyframe_is_an_error_naming_the_field() {
    let dir = world_dir();
    let src = spots_core::load_scene(&scene(dir.path(), Some("nope"), "table", 0.1))
        .expect("valid until the file is read");
    let e = PreparedScene::with_backend(&src, &MujocoBackend).expect_err("no keyframe nope");
    assert_eq!(e.field, "mjcf.keyframe");
    assert!(e.message.contains("\"nope\""), "{}", e.message);
    assert!(e.message.contains("\"turned\""), "{}", e.message);
    let e = spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {})
        .expect_err("no keyframe nope");
    assert!(e.is_bad_input(), "{e}");
    // An empty name is refused at load.
    let e = spots_core::load_scene(&scene(dir.path(), Some(" "), "table", 0.1))
        .expect_err("empty keyframe");
    assert_eq!(e.field, "mjcf.keyframe");
}

/// The upper arm is a box with a flat top at z = 1.04 m: a block placed on it stands (the
/// arm is fixed, so its weight does not swing it down).
#[test]
fn a_target_on_an_arm_link_is_stable() {
    let dir = world_dir();
    let run = verify(&scene(dir.path(), None, "upper_arm_link", 0.04));
    let r = &run.result;
    let stable: Vec<_> = r.tested.iter().filter(|t| t.stable).collect();
    assert!(
        stable.len() >= 3,
        "{} stable of {}",
        stable.len(),
        r.tested.len()
    );
    for t in &stable {
        let s = t.start.expect("start pose");
        assert!((s.position[2] - 1.065).abs() < 0.01, "{s:?}");
        assert_eq!(t.candidate.support.as_deref(), Some("upper_arm_link"));
    }
}

/// Without the placeholders, the error names every missing file, with its full path.
#[test]
fn missing_meshes_are_named_in_the_error() {
    let dir = world_dir();
    for m in MISSING_MESHES {
        std::fs::remove_file(dir.path().join("arm_meshes").join(m)).expect("rm");
    }
    let src = spots_core::load_scene(&scene(dir.path(), None, "table", 0.1)).expect("loads");
    let e = PreparedScene::with_backend(&src, &MujocoBackend).expect_err("meshes missing");
    assert_eq!(e.field, "mjcf.file");
    assert!(e.message.contains("arm_world.xml"), "{}", e.message);
    for m in MISSING_MESHES {
        let path = dir.path().join("arm_meshes").join(m);
        assert!(
            e.message.contains(&path.display().to_string()),
            "{} not named in: {}",
            path.display(),
            e.message
        );
    }
}

/// A free body nested in an articulated one is refused, naming the body (MuJoCo itself
/// refuses a free joint below the top level).
#[test]
fn a_free_body_inside_an_arm_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("arm_world.xml"),
        r#"<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
             <body name="link" pos="0 0 0.5"><joint type="hinge"/><geom type="box" size="0.1 0.1 0.1"/>
               <body name="ball" pos="0.3 0 0"><freejoint/><geom type="sphere" size="0.05"/></body>
             </body></worldbody></mujoco>"#,
    )
    .expect("write");
    let src = spots_core::load_scene(&scene(dir.path(), None, "link", 0.1)).expect("loads");
    let e = PreparedScene::with_backend(&src, &MujocoBackend).expect_err("nested free body");
    assert_eq!(e.field, "mjcf.file");
    assert!(e.message.contains("'ball'"), "{}", e.message);
}

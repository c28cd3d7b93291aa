//! One compile of an MJCF world (#16 section 2): the file is parsed and compiled while the
//! scene is prepared, its visual-only elements discarded first (unless `mjcf.keep_visual`),
//! and the world is built from that model without reading the file again.
#![cfg(feature = "mujoco")]

use std::path::Path;

use spots_core::SceneSource;
use spots_core::physics::PhysicsBackend;
use spots_core::prepare::PreparedScene;
use spots_physics::MujocoBackend;
use spots_physics::mujoco::{CompiledScene, compile};

/// A table with visual-only ornaments (a sphere and a mesh), a loose crate whose inertia is
/// partly a visual-only lid's (no `<inertial>`: the lid's mass counts, so it must stay), a
/// loose bowl with an explicit `<inertial>` and a visual-only rim (which carries no mass
/// that counts), and everything physics never needs: a procedural texture, a material, a
/// light and two cameras, one of them used by a sensor.
const WORLD: &str = r#"<mujoco model="strip test">
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="1 1 1" rgb2="0 0 0"/>
    <material name="grid" texture="grid"/>
    <mesh name="deco" file="deco.obj"/>
  </asset>
  <worldbody>
    <light pos="0 0 3"/>
    <camera name="overview" pos="0 -2 1"/>
    <geom name="floor" type="plane" size="1 1 0.1" material="grid"/>
    <body name="table" pos="0 0 0.4">
      <geom type="box" size="0.4 0.3 0.02"/>
      <geom name="ornament" type="sphere" size="0.05" pos="0 0 0.3" contype="0"
            conaffinity="0" material="grid"/>
      <geom name="deco" type="mesh" mesh="deco" pos="0.2 0 0.3" contype="0" conaffinity="0"/>
    </body>
    <body name="crate" pos="0.3 0.2 0.47">
      <freejoint/>
      <camera name="wrist" pos="0 0 0.2"/>
      <geom type="box" size="0.05 0.05 0.05" density="500"/>
      <geom name="lid" type="sphere" size="0.04" pos="0.01 0 0.06" contype="0"
            conaffinity="0" density="2000"/>
    </body>
    <body name="bowl" pos="-0.3 -0.2 0.45">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.3" diaginertia="0.0002 0.0002 0.0003"/>
      <geom type="box" size="0.03 0.03 0.03"/>
      <geom name="rim" type="sphere" size="0.035" contype="0" conaffinity="0"
            material="grid"/>
    </body>
  </worldbody>
  <sensor>
    <framepos objtype="camera" objname="wrist"/>
  </sensor>
</mujoco>
"#;

/// A tetrahedron 5 cm across.
const DECO: &str =
    "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

fn scene_json(keep_visual: bool) -> String {
    format!(
        r#"{{
  "version": 1,
  "mjcf": {{ "file": "world.xml", "keep_visual": {keep_visual} }},
  "target": {{
    "name": "block", "label": "block",
    "geometry": {{ "type": "box", "size": [0.06, 0.06, 0.06] }},
    "density": 600.0,
    "orientations": [ {{ "name": "flat" }} ]
  }},
  "candidates": {{ "on": ["table"], "spacing": 0.1 }},
  "params": {{ "seed": 0 }}
}}"#
    )
}

/// A temporary folder holding the world and both scenes (`keep.json`, `strip.json`).
fn world_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("world.xml"), WORLD).expect("world");
    std::fs::write(dir.path().join("deco.obj"), DECO).expect("mesh");
    std::fs::write(dir.path().join("keep.json"), scene_json(true)).expect("scene");
    std::fs::write(dir.path().join("strip.json"), scene_json(false)).expect("scene");
    dir
}

fn prepare(path: &Path) -> (SceneSource, PreparedScene) {
    let src = spots_core::load_scene(path).expect("scene loads");
    let scene = PreparedScene::with_backend(&src, &MujocoBackend).expect("prepares");
    (src, scene)
}

fn compiled(path: &Path) -> CompiledScene {
    compile(&prepare(path).1).expect("compiles")
}

fn body(c: &CompiledScene, name: &str) -> usize {
    c.model
        .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, name)
        .unwrap_or_else(|| panic!("no body {name:?}"))
}

#[test]
fn visual_elements_are_discarded_and_the_dynamics_kept() {
    let dir = world_dir();
    let kept = compiled(&dir.path().join("keep.json"));
    let stripped = compiled(&dir.path().join("strip.json"));
    let (k, s) = (&kept.model, &stripped.model);
    let geom = |m: &mujoco_rs::prelude::MjModel, n: &str| {
        m.name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, n)
    };
    // Kept: floor, table, ornament, deco, crate, lid, bowl, rim, target. Stripped: the
    // static ornaments and the rim of the bowl (explicit inertial) are gone; the lid stays.
    assert_eq!(k.geom_type().len(), 9);
    assert_eq!(s.geom_type().len(), 6);
    for n in ["ornament", "deco", "rim"] {
        assert!(geom(k, n).is_some() && geom(s, n).is_none(), "{n}");
    }
    assert!(
        geom(s, "lid").is_some(),
        "the lid gives the crate mass: it stays"
    );
    let mesh = |m: &mujoco_rs::prelude::MjModel| {
        m.name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_MESH, "deco")
    };
    assert!(
        mesh(k).is_some() && mesh(s).is_none(),
        "the unused mesh is discarded"
    );
    assert_eq!(k.tex_type().len(), 1);
    assert_eq!(s.tex_type().len(), 0, "the texture is discarded");
    assert_eq!(k.light_pos().len(), 1);
    assert_eq!(s.light_pos().len(), 0, "the light is deleted");
    assert_eq!(k.cam_pos().len(), 2);
    assert_eq!(s.cam_pos().len(), 1, "only the camera a sensor uses stays");
    // Every moving body's mass, inertia and centre of mass are what they were (a static
    // body's play no part in the simulation: the table lost its ornaments' mass).
    assert!(k.body_mass()[body(&kept, "table")] > s.body_mass()[body(&stripped, "table")]);
    for name in ["crate", "bowl", "spots_target"] {
        let (bk, bs) = (body(&kept, name), body(&stripped, name));
        assert_eq!(
            k.body_mass()[bk].to_bits(),
            s.body_mass()[bs].to_bits(),
            "{name}"
        );
        for a in 0..3 {
            assert_eq!(
                k.body_inertia()[bk][a].to_bits(),
                s.body_inertia()[bs][a].to_bits(),
                "{name} inertia {a}"
            );
            assert_eq!(
                k.body_ipos()[bk][a].to_bits(),
                s.body_ipos()[bs][a].to_bits(),
                "{name} centre of mass {a}"
            );
        }
    }
    let crate_ = body(&stripped, "crate");
    let lid = 2000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.04_f64.powi(3);
    let expected = 500.0 * 0.1_f64.powi(3) + lid;
    assert!(
        (s.body_mass()[crate_] - expected).abs() < 1e-9,
        "{}",
        s.body_mass()[crate_]
    );
    assert!(
        s.body_ipos()[crate_][0] > 1e-4,
        "the lid moves the centre of mass off the axis"
    );
}

#[test]
fn verdicts_are_the_same_with_and_without_visual_elements() {
    let dir = world_dir();
    let run = |name: &str| {
        let src = spots_core::load_scene(&dir.path().join(name)).expect("scene loads");
        spots_core::verify(&src, &MujocoBackend, &Default::default(), &|_| {})
            .expect("verify runs")
            .result
    };
    let (kept, stripped) = (run("keep.json"), run("strip.json"));
    assert!(kept.stats.stable > 0, "{:?}", kept.stats);
    assert_eq!(kept.tested.len(), stripped.tested.len());
    for (a, b) in kept.tested.iter().zip(&stripped.tested) {
        assert_eq!(a.stable, b.stable);
        assert_eq!(a.end, b.end);
        assert_eq!(a.start, b.start);
        assert_eq!(a.steps, b.steps, "the same rollout, step for step");
        assert_eq!(a.max_tilt_deg.to_bits(), b.max_tilt_deg.to_bits());
        assert_eq!(a.max_drift.to_bits(), b.max_drift.to_bits());
    }
}

#[test]
fn the_world_is_built_without_reading_the_file_again() {
    let dir = world_dir();
    let (_, scene) = prepare(&dir.path().join("strip.json"));
    let file = scene
        .mjcf
        .as_ref()
        .map(|m| m.file.clone())
        .expect("an MJCF world");
    drop(dir);
    assert!(!file.exists(), "the world's file is gone");
    let world = MujocoBackend
        .build_world(&scene)
        .expect("built from the prepared model");
    let mut sim = world.new_sim().expect("a simulation");
    sim.reset(&spots_core::math::Pose::from_position(
        spots_core::math::DVec3::new(0.0, 0.0, 0.45),
    ));
    sim.step(10).expect("steps");
}

#[test]
fn the_targets_contacts_follow_the_parameters_the_world_is_built_with() {
    let dir = world_dir();
    let (_, mut scene) = prepare(&dir.path().join("strip.json"));
    let solrefs = |c: &CompiledScene| -> Vec<f64> {
        let t = i32::try_from(c.target_body).expect("id");
        c.model
            .geom_bodyid()
            .iter()
            .zip(c.model.geom_solref())
            .filter(|(b, _)| **b == t)
            .map(|(_, r)| r[0])
            .collect()
    };
    let default = solrefs(&compile(&scene).expect("compiles"));
    assert!(!default.is_empty());
    for r in &default {
        assert!((r - 4.0 * scene.params.timestep).abs() < 1e-15, "{r}");
    }
    scene.params.mujoco.contact_time_constant = Some(0.011);
    for r in solrefs(&compile(&scene).expect("compiles")) {
        assert!((r - 0.011).abs() < 1e-15, "{r}");
    }
}

/// An arm link whose only mass is a visual geom's keeps it: without it the link would have
/// no mass, and MuJoCo refuses a moving body without mass.
#[test]
fn a_link_whose_mass_is_a_visual_geom_keeps_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(
        dir.path().join("world.xml"),
        r#"<mujoco>
  <worldbody>
    <body name="table" pos="0 0 0.4"><geom type="box" size="0.4 0.3 0.02"/></body>
    <body name="link" pos="0.3 0 0.6">
      <joint type="hinge" axis="0 0 1"/>
      <geom type="box" size="0.02 0.02 0.02" density="0"/>
      <geom name="shell" type="sphere" size="0.05" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"#,
    )
    .expect("world");
    std::fs::write(dir.path().join("strip.json"), scene_json(false)).expect("scene");
    let c = compiled(&dir.path().join("strip.json"));
    assert!(
        c.model
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, "shell")
            .is_some()
    );
}

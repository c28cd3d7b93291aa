//! Inline meshes (`vertices`, `faces`) and `orientations: "stable"` verify on both backends:
//! an inline box rests on a floor as its OBJ file does, and every resting orientation of a
//! box found by "stable" is verified stable.

use std::path::Path;

use spots_core::physics::PhysicsBackend;
use spots_core::pipeline::VerifyRun;
use spots_physics::RapierBackend;

/// A box of full size `s` centred on the origin: 8 corners and 12 triangles.
fn cuboid(s: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let v = (0..8)
        .map(|i| {
            [
                if i & 1 == 0 { -0.5 } else { 0.5 } * s[0],
                if i & 2 == 0 { -0.5 } else { 0.5 } * s[1],
                if i & 4 == 0 { -0.5 } else { 0.5 } * s[2],
            ]
        })
        .collect();
    let t = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ]
    .iter()
    .flat_map(|q: &[u32; 4]| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
    .collect();
    (v, t)
}

/// A scene: a floor slab with its top at z = 0, the target `geometry` (JSON) in
/// `orientations` (JSON), tried at a 3 × 3 grid of points on the floor.
fn scene(dir: &Path, geometry: &str, orientations: &str) -> std::path::PathBuf {
    let text = format!(
        r#"{{"version": 1,
"objects": [{{"name": "floor", "geometry": {{"type": "box", "size": [1, 1, 0.1]}},
  "pose": {{"position": [0, 0, -0.05]}}}}],
"target": {{"geometry": {geometry}, "orientations": {orientations}}},
"candidates": {{"grid": {{"min": [-0.1, -0.1, 0], "max": [0.1, 0.1, 0], "spacing": 0.1}}}},
"params": {{"samples": 3, "modes": 1}}}}"#
    );
    let p = dir.join("scene.json");
    std::fs::write(&p, text).expect("write");
    p
}

fn verify(path: &Path, backend: &dyn PhysicsBackend) -> VerifyRun {
    let src = spots_core::load_scene(path).expect("scene loads");
    spots_core::verify(&src, backend, &Default::default(), &|_| {}).expect("verify runs")
}

fn inline_box() -> String {
    let (v, t) = cuboid([0.08, 0.06, 0.04]);
    format!(
        r#"{{"type": "mesh", "vertices": {}, "faces": {}}}"#,
        serde_json::to_string(&v).expect("json"),
        serde_json::to_string(&t).expect("json")
    )
}

fn all_stable(run: &VerifyRun) {
    assert!(!run.result.tested.is_empty());
    for t in &run.result.tested {
        assert!(
            t.stable,
            "orientation {} (yaw {}): {:?}, tilt {:.1}°, drift {:.4} m",
            t.candidate.orientation, t.candidate.yaw_deg, t.end, t.max_tilt_deg, t.max_drift
        );
    }
}

#[test]
fn an_inline_mesh_rests_as_its_obj_file_does_in_rapier() {
    let d = tempfile::tempdir().expect("tempdir");
    let inline = verify(
        &scene(d.path(), &inline_box(), r#"[{"name": "flat"}]"#),
        &RapierBackend::default(),
    );
    all_stable(&inline);
    // The same box as an OBJ file: the same verdicts, start poses and rollouts.
    let (v, t) = cuboid([0.08, 0.06, 0.04]);
    let mut obj = String::new();
    for p in &v {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for f in &t {
        obj += &format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    std::fs::write(d.path().join("box.obj"), obj).expect("obj");
    let file = verify(
        &scene(
            d.path(),
            r#"{"type": "mesh", "file": "box.obj"}"#,
            r#"[{"name": "flat"}]"#,
        ),
        &RapierBackend::default(),
    );
    assert_eq!(inline.result.tested.len(), file.result.tested.len());
    for (a, b) in inline.result.tested.iter().zip(&file.result.tested) {
        assert_eq!((a.stable, a.start, a.steps), (b.stable, b.start, b.steps));
        assert!(
            (a.max_drift - b.max_drift).abs() < 1e-4,
            "{} {}",
            a.max_drift,
            b.max_drift
        );
    }
}

#[test]
fn every_stable_orientation_of_a_box_verifies_in_rapier() {
    let d = tempfile::tempdir().expect("tempdir");
    let run = verify(
        &scene(d.path(), &inline_box(), r#""stable""#),
        &RapierBackend::default(),
    );
    // 9 points × the box's 6 faces.
    assert_eq!(run.result.tested.len(), 54);
    all_stable(&run);
    let kinds: std::collections::BTreeSet<usize> = run
        .result
        .tested
        .iter()
        .map(|t| t.candidate.orientation)
        .collect();
    assert_eq!(kinds.len(), 6);
    // Returned candidates carry the orientation's name, with its probability.
    assert!(!run.result.candidates.is_empty());
    for c in &run.result.candidates {
        assert!(
            c.orientation.starts_with("stable_") && c.orientation.contains("(p="),
            "{}",
            c.orientation
        );
    }
    // Each resting face lies on the floor: the target's lowest point is the gap above it.
    for t in &run.result.tested {
        let z = t.start.expect("placed").position[2];
        let half = [0.02, 0.03, 0.04];
        assert!(
            half.iter().any(|h| (z - h - 0.002).abs() < 1e-3),
            "orientation {}: centre at z = {z}",
            t.candidate.orientation
        );
    }
}

#[cfg(feature = "mujoco")]
#[test]
fn inline_meshes_and_stable_orientations_verify_in_mujoco() {
    let d = tempfile::tempdir().expect("tempdir");
    let m = spots_physics::MujocoBackend;
    let inline = verify(&scene(d.path(), &inline_box(), r#"[{"name": "flat"}]"#), &m);
    all_stable(&inline);
    let run = verify(&scene(d.path(), &inline_box(), r#""stable""#), &m);
    assert_eq!(run.result.tested.len(), 54);
    all_stable(&run);
}

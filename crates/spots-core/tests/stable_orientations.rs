//! `orientations: "stable"`: the resting faces of the target's hull, most probable first.

use glam::{DQuat, DVec3};
use spots_core::load::load_scene;
use spots_core::prepare::PreparedScene;

/// Prepares a scene whose target is `geometry` (JSON) with `orientations: "stable"` and
/// `stable` (JSON, or empty), and returns its orientations.
fn stable(geometry: &str, params: &str) -> Result<Vec<(String, DQuat)>, (String, String)> {
    let params = if params.is_empty() {
        String::new()
    } else {
        format!(r#", "stable": {params}"#)
    };
    let text = format!(
        r#"{{"version": 1, "objects": [{{"name": "floor", "geometry": {{"type": "box", "size": [1, 1, 0.1]}},
  "pose": {{"position": [0, 0, -0.05]}}}}],
"target": {{"geometry": {geometry}, "orientations": "stable"{params}}},
"candidates": {{"points": [[0, 0, 0]]}}}}"#
    );
    let d = tempfile::tempdir().expect("tempdir");
    let p = d.path().join("s.json");
    std::fs::write(&p, text).expect("write");
    load_scene(&p)
        .and_then(|src| PreparedScene::new(&src))
        .map(|s| s.orientations)
        .map_err(|e| (e.field, e.message))
}

/// The probability in a `stable_K (p=P)` name.
fn p(name: &str) -> f64 {
    let at = name.find("(p=").expect("a probability") + 3;
    name[at..name.len() - 1].parse().expect("a number")
}

/// The body-frame direction that points down in orientation `q`.
fn down(q: DQuat) -> DVec3 {
    q.inverse() * -DVec3::Z
}

fn json(v: &[[f64; 3]], t: &[[u32; 3]]) -> String {
    format!(
        r#"{{"type": "mesh", "vertices": {}, "faces": {}}}"#,
        serde_json::to_string(v).expect("json"),
        serde_json::to_string(t).expect("json")
    )
}

/// A prism: the polygon `poly` (counter-clockwise, in the xy plane) from z = 0 to `h`.
fn prism(poly: &[[f64; 2]], h: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let n = poly.len() as u32;
    let mut v: Vec<[f64; 3]> = poly.iter().map(|p| [p[0], p[1], 0.0]).collect();
    v.extend(poly.iter().map(|p| [p[0], p[1], h]));
    let mut t = Vec::new();
    for i in 1..n - 1 {
        t.push([0, i + 1, i]);
        t.push([n, n + i, n + i + 1]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        t.push([i, j, n + j]);
        t.push([i, n + j, n + i]);
    }
    (v, t)
}

fn ngon(k: usize, r: f64) -> Vec<[f64; 2]> {
    (0..k)
        .map(|i| {
            let a = i as f64 / k as f64 * std::f64::consts::TAU;
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

#[test]
fn a_box_rests_on_its_six_faces_the_largest_most_probable() {
    let o = stable(
        r#"{"type": "box", "size": [0.3, 0.2, 0.1]}"#,
        r#"{"max": 6}"#,
    )
    .expect("box");
    assert_eq!(o.len(), 6, "{o:?}");
    for (k, (name, _)) in o.iter().enumerate() {
        assert!(name.starts_with(&format!("stable_{k} ")), "{name}");
    }
    let probs: Vec<f64> = o.iter().map(|(n, _)| p(n)).collect();
    assert!((probs.iter().sum::<f64>() - 1.0).abs() < 0.01, "{probs:?}");
    // The two 0.3 × 0.2 faces, then the 0.3 × 0.1, then the 0.2 × 0.1 ones.
    for (pair, axis) in [(0, DVec3::Z), (2, DVec3::Y), (4, DVec3::X)] {
        for (_, q) in &o[pair..pair + 2] {
            assert!(down(*q).dot(axis).abs() > 1.0 - 1e-6, "{:?}", down(*q));
        }
    }
    assert!(
        probs[1] > probs[2] + 0.05 && probs[3] > probs[4] + 0.02,
        "{probs:?}"
    );
    // The default keeps 6; `max` keeps fewer, the most probable.
    let two = stable(
        r#"{"type": "box", "size": [0.3, 0.2, 0.1]}"#,
        r#"{"max": 2}"#,
    )
    .expect("box");
    assert_eq!(two.len(), 2);
    assert!(down(two[0].1).z.abs() > 1.0 - 1e-6 && down(two[1].1).z.abs() > 1.0 - 1e-6);
    // A floor drops the least probable.
    let floor = stable(
        r#"{"type": "box", "size": [0.3, 0.2, 0.1]}"#,
        &format!(r#"{{"min_probability": {}}}"#, probs[3] + 0.01),
    )
    .expect("box");
    assert_eq!(floor.len(), 2);
}

#[test]
fn a_cone_rests_on_its_base_or_its_side_and_a_cylinder_too() {
    // A cone: 24-gon base of radius 0.05 at z = 0, apex at z = 0.2.
    let rim = ngon(24, 0.05);
    let mut v: Vec<[f64; 3]> = rim.iter().map(|p| [p[0], p[1], 0.0]).collect();
    v.push([0.0, 0.0, 0.2]);
    let mut t = Vec::new();
    for i in 1..23u32 {
        t.push([0, i + 1, i]);
    }
    for i in 0..24u32 {
        t.push([i, (i + 1) % 24, 24]);
    }
    let o = stable(&json(&v, &t), r#"{"max": 64, "min_probability": 0}"#).expect("cone");
    // The base and each of the 24 side faces: nothing else.
    assert_eq!(
        o.len(),
        25,
        "{:?}",
        o.iter().map(|x| &x.0).collect::<Vec<_>>()
    );
    let base = o
        .iter()
        .filter(|(_, q)| down(*q).dot(-DVec3::Z) > 1.0 - 1e-6)
        .count();
    assert_eq!(base, 1, "the base is a resting face");
    // Each side face's normal is tilted up by the half angle of the 24-gon pyramid (the
    // face passes cos(π/24) r from the axis at the rim).
    let half = (0.05 * (std::f64::consts::PI / 24.0).cos()).atan2(0.2);
    for (_, q) in o.iter().filter(|(_, q)| down(*q).dot(-DVec3::Z) < 0.9) {
        let d = down(*q);
        assert!((d.z - half.sin()).abs() < 1e-3, "{d}");
    }

    // A tall 24-gon prism (a can): both caps and every side, sides most probable.
    let (v, t) = prism(&ngon(24, 0.03), 0.3);
    let o = stable(&json(&v, &t), r#"{"max": 64, "min_probability": 0}"#).expect("can");
    assert_eq!(o.len(), 26);
    assert!(down(o[0].1).z.abs() < 1e-6, "lying on its side first");
    let caps: Vec<f64> = o
        .iter()
        .filter(|(_, q)| down(*q).z.abs() > 1.0 - 1e-6)
        .map(|(n, _)| p(n))
        .collect();
    assert_eq!(caps.len(), 2);
    assert!(caps.iter().all(|&c| c < p(&o[0].0)));
}

#[test]
fn a_prism_stands_on_its_base_and_a_face_it_tips_off_is_not_listed() {
    // An obtuse triangle, extruded 2 cm: the centre of mass (x = 1.17) projects past the
    // face along y = 0 (x in [0, 1]), so a prism set on that face tips onto its neighbour.
    let (v, t) = prism(&[[0.0, 0.0], [1.0, 0.0], [2.5, 0.3]], 0.02);
    let o = stable(&json(&v, &t), r#"{"min_probability": 0}"#).expect("prism");
    assert_eq!(
        o.len(),
        4,
        "{:?}",
        o.iter().map(|x| &x.0).collect::<Vec<_>>()
    );
    // It stands on a triangular base first.
    assert!(down(o[0].1).z.abs() > 1.0 - 1e-6 && down(o[1].1).z.abs() > 1.0 - 1e-6);
    assert!(
        o.iter().all(|(_, q)| down(*q).dot(-DVec3::Y) < 0.99),
        "the y = 0 face tips"
    );
    // Standing on its base (the face at z = 0 down), the prism's base is level.
    let (_, q) = o
        .iter()
        .find(|(_, q)| down(*q).z < -0.99)
        .expect("stands on z = 0");
    assert!((*q * DVec3::Z).z > 1.0 - 1e-9);
}

#[test]
fn stable_parameters_are_bounded_and_a_sphere_is_refused() {
    let b = r#"{"type": "box", "size": [0.3, 0.2, 0.1]}"#;
    let (f, m) = stable(b, r#"{"max": 0}"#).expect_err("max 0");
    assert_eq!(f, "target.stable.max");
    assert!(m.contains("MAX_STABLE_ORIENTATIONS"), "{m}");
    let (f, _) = stable(b, r#"{"max": 65}"#).expect_err("max 65");
    assert_eq!(f, "target.stable.max");
    let (f, _) = stable(b, r#"{"min_probability": 1.0}"#).expect_err("p 1");
    assert_eq!(f, "target.stable.min_probability");
    let (f, m) = stable(b, r#"{"min_probability": 0.9}"#).expect_err("too high a floor");
    assert_eq!(f, "target.orientations");
    assert!(m.contains("min_probability"), "{m}");
    let (f, _) = stable(r#"{"type": "sphere", "radius": 0.1}"#, "").expect_err("sphere");
    assert_eq!(f, "target.orientations");
    let (f, m) = stable(b, r#"{"maximum": 3}"#).expect_err("unknown field");
    assert!(f.starts_with("target.stable"), "{f}: {m}");
    // An array is not read as the fields in order.
    let (f, m) = stable(b, "[3, 0.1]").expect_err("an array");
    assert_eq!(f, "target.stable", "{m}");
    // Only "stable" is a keyword.
    let text = r#"{"version": 1, "objects": [{"name": "floor", "geometry": {"type": "box", "size": [1, 1, 0.1]}}],
"target": {"geometry": {"type": "box", "size": [0.1, 0.1, 0.1]}, "orientations": "upright"},
"candidates": {"points": [[0, 0, 0.05]]}}"#;
    let e = spots_core::load::parse_scene(text).expect_err("a keyword");
    assert_eq!(e.field, "target.orientations");
    assert!(e.message.contains(r#""stable""#), "{}", e.message);
}

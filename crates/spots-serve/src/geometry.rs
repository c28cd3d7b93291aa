//! The scene's collision geometry as triangle meshes for the page (docs/serve.md,
//! "geometry"): every convex part of the fixed and loose bodies in the world frame, the
//! target's in its own frame.

use parry3d::shape::SharedShape;
use serde_json::{Value, json};
use spots_core::geometry::ConvexPart;
use spots_core::math::{DVec3, Pose};
use spots_core::prepare::{Body, PreparedScene};

/// Subdivisions of round shapes (spheres, cylinders, capsules): enough to look round.
const ROUND: u32 = 16;

/// One part's triangles in `frame`, or `None` for a shape that has no mesh (degenerate).
fn part_mesh(part: &ConvexPart, frame: &Pose) -> Option<Value> {
    let shape: SharedShape = part.shape.to_parry()?;
    let (verts, tris) = if let Some(c) = shape.as_cuboid() {
        c.to_trimesh()
    } else if let Some(b) = shape.as_ball() {
        b.to_trimesh(ROUND, ROUND)
    } else if let Some(c) = shape.as_cylinder() {
        c.to_trimesh(ROUND)
    } else if let Some(c) = shape.as_capsule() {
        c.to_trimesh(ROUND, ROUND)
    } else if let Some(c) = shape.as_convex_polyhedron() {
        c.to_trimesh()
    } else {
        return None;
    };
    let pose = frame.mul(&part.parry_pose());
    let vertices: Vec<[f64; 3]> = verts
        .iter()
        .map(|v| {
            let w =
                pose.transform_point(DVec3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)));
            [w.x, w.y, w.z]
        })
        .collect();
    Some(json!({"vertices": vertices, "triangles": tris}))
}

fn parts(body: &Body, frame: &Pose) -> Vec<Value> {
    body.parts
        .iter()
        .filter_map(|p| part_mesh(p, frame))
        .collect()
}

/// The geometry answer of a prepared scene.
pub(crate) fn scene_geometry(scene: &PreparedScene) -> Value {
    let body = |b: &Body, kind: &str| json!({"name": b.name, "label": b.label, "kind": kind, "parts": parts(b, &b.pose)});
    let bodies: Vec<Value> = scene
        .fixed
        .iter()
        .map(|b| body(b, "fixed"))
        .chain(scene.loose.iter().map(|b| body(b, "loose")))
        .collect();
    let t = &scene.target;
    json!({
        "bodies": bodies,
        "target": {"name": t.name, "label": t.label, "parts": parts(t, &Pose::IDENTITY)},
    })
}

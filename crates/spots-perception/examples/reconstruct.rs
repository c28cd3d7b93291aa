//! Reconstructs a scene from a depth image and masks, and prints it as scene JSON.
//!
//! The depth image is synthesized here (160x120 pixels, ray cast with parry) so the example
//! needs no files: a table, a tray on it that the catalogue knows, and a box it does not
//! know. The table and the tray are posed by the depth fit; the unknown box becomes an
//! unknown obstacle; the scene (with a small target and candidates on the table) is
//! validated by `spots-core`, verified with the rapier backend, and printed with the
//! recommended placements.
//!
//! Run: `cargo run --release -p spots-perception --example reconstruct`

use std::collections::BTreeMap;
use std::path::PathBuf;

use glam::{DMat4, DQuat, DVec3};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::Cuboid;
use spots_core::geometry::{to_ppose, to_pvec};
use spots_core::math::Pose;
use spots_core::scene::{Geometry, Object, PoseSpec};
use spots_perception::{
    Asset, Camera, Catalogue, DepthImage, ReconstructOptions, Reconstruction, Segment, reconstruct,
};

/// Image size and focal length (pixels).
pub const W: usize = 160;
/// See [`W`].
pub const H: usize = 120;
const F: f64 = 150.0;

/// One box of the synthetic world: label, full size, centre, yaw (degrees).
pub struct TrueBox {
    /// What a detector would call it.
    pub label: &'static str,
    /// Full size, metres.
    pub size: [f64; 3],
    /// Centre in the world, metres.
    pub centre: [f64; 3],
    /// Yaw about world z, degrees.
    pub yaw_deg: f64,
}

/// The synthetic world: a table, a tray the catalogue knows, a box it does not.
pub const WORLD: [TrueBox; 3] = [
    TrueBox {
        label: "table",
        size: [0.8, 0.6, 0.04],
        centre: [0.0, 0.0, 0.73],
        yaw_deg: 0.0,
    },
    TrueBox {
        label: "tray",
        size: [0.3, 0.2, 0.06],
        centre: [0.15, 0.1, 0.78],
        yaw_deg: 25.0,
    },
    TrueBox {
        label: "cardboard box",
        size: [0.12, 0.12, 0.15],
        centre: [-0.2, -0.1, 0.825],
        yaw_deg: 0.0,
    },
];

/// A camera above the table, looking down at it from the front.
pub fn camera() -> Camera {
    let eye = DVec3::new(0.0, -0.9, 1.5);
    let at = DVec3::new(0.0, 0.0, 0.75);
    // Optical frame: z forward, x right, y down.
    let z = (at - eye).normalize();
    let x = z.cross(DVec3::Z).normalize();
    let y = z.cross(x);
    let t = DMat4::from_cols(x.extend(0.0), y.extend(0.0), z.extend(0.0), eye.extend(1.0));
    let k = [
        [F, 0.0, (W as f64 - 1.0) / 2.0],
        [0.0, F, (H as f64 - 1.0) / 2.0],
        [0.0, 0.0, 1.0],
    ];
    Camera::new(k, t).expect("a rigid camera pose")
}

/// Ray casts the world: z-depth per pixel (0 where nothing is hit) and the index of the
/// box seen there.
pub fn render(camera: &Camera) -> (Vec<f64>, Vec<Option<usize>>) {
    let shapes: Vec<_> = WORLD
        .iter()
        .map(|b| {
            let pose = Pose::new(
                DVec3::from_array(b.centre),
                DQuat::from_rotation_z(b.yaw_deg.to_radians()),
            );
            (
                to_ppose(&pose),
                Cuboid::new(to_pvec(DVec3::from_array(b.size) * 0.5)),
            )
        })
        .collect();
    let eye = camera.position();
    let mut depth = vec![0.0; W * H];
    let mut ids = vec![None; W * H];
    for v in 0..H {
        for u in 0..W {
            let p = camera.back_project(u as f64, v as f64, 1.0);
            let ray = Ray::new(to_pvec(eye), to_pvec(p - eye));
            let hit = shapes
                .iter()
                .enumerate()
                .filter_map(|(i, (pose, s))| Some((i, s.cast_ray(pose, &ray, 10.0, true)?)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, t)) = hit {
                // `p - eye` has unit z-depth, so the time of impact is the z-depth.
                depth[v * W + u] = f64::from(t);
                ids[v * W + u] = Some(i);
            }
        }
    }
    (depth, ids)
}

fn asset(name: &str, label: &str, size: [f64; 3]) -> Asset {
    Asset {
        object: Object {
            name: name.to_owned(),
            label: label.to_owned(),
            attributes: BTreeMap::new(),
            pose: PoseSpec::default(),
            fixed: true,
            geometry: Geometry::Box { size },
            receptacle: false,
            regions: Vec::new(),
            mass: None,
            density: None,
            friction: None,
            restitution: None,
        },
        base_dir: PathBuf::from("."),
    }
}

/// What [`run`] gives: the reconstruction, the scene JSON and its verification.
pub struct Outcome {
    /// Posed objects, obstacles, fits and skipped segments.
    pub reconstruction: Reconstruction,
    /// The scene, as scene-format JSON.
    pub scene: serde_json::Value,
    /// The verification of the scene (rapier backend).
    pub result: spots_core::VerifyResult,
}

/// Renders the world, reconstructs it, validates and verifies the scene.
///
/// # Errors
/// A reconstruction, validation or verification failure, as text.
pub fn run() -> Result<Outcome, String> {
    let camera = camera();
    let (depth, ids) = render(&camera);
    let image = DepthImage::new(W, H, &depth).map_err(|e| e.to_string())?;
    // The detector's masks: one per box, each with the box's label.
    let segments: Vec<Segment> = WORLD
        .iter()
        .enumerate()
        .map(|(i, b)| Segment {
            label: b.label.to_owned(),
            mask: ids.iter().map(|id| *id == Some(i)).collect(),
        })
        .collect();
    let catalogue = Catalogue::new([
        asset("table", "table", WORLD[0].size),
        asset("tray", "tray", WORLD[1].size),
    ])
    .map_err(|e| e.to_string())?;
    let rec = reconstruct(
        &segments,
        &catalogue,
        &image,
        &camera,
        &ReconstructOptions::default(),
    )
    .map_err(|e| e.to_string())?;
    let scene = serde_json::json!({
        "version": 1,
        "objects": rec.objects,
        "target": {
            "name": "cube",
            "geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
            "mass": 0.1,
            "orientations": [{"name": "upright"}],
        },
        "candidates": {"on": ["table"], "spacing": 0.05},
        "params": {"samples": 4},
    });
    let parsed = spots_core::load::parse_scene(&scene.to_string()).map_err(|e| e.to_string())?;
    let src = spots_core::load::from_scene(parsed, ".").map_err(|e| e.to_string())?;
    let run = spots_core::verify(
        &src,
        &spots_physics::RapierBackend::default(),
        &spots_core::VerifyOptions::default(),
        &|_| {},
    )
    .map_err(|e| e.to_string())?;
    Ok(Outcome {
        reconstruction: rec,
        scene,
        result: run.result,
    })
}

#[allow(dead_code)] // also compiled into the test, which calls `run` only
fn main() {
    match run() {
        Ok(Outcome {
            reconstruction: rec,
            scene,
            result,
        }) => {
            for s in &rec.skipped {
                eprintln!("segment {} ({}): {}", s.index, s.label, s.reason);
            }
            for (name, fit) in &rec.fits {
                eprintln!(
                    "{name}: position {:?}, yaw {:.2} deg, rms {:.2} mm",
                    fit.position,
                    fit.yaw_deg,
                    fit.rms * 1000.0
                );
            }
            eprintln!("{} unknown obstacle(s)", rec.obstacles);
            eprintln!(
                "{} of {} candidates stable",
                result.stats.stable, result.stats.tested
            );
            for c in &result.candidates {
                eprintln!(
                    "place at {:?}, quaternion [w, x, y, z] {:?}",
                    c.position, c.quaternion
                );
            }
            println!(
                "{}",
                serde_json::to_string_pretty(&scene).expect("JSON of plain values")
            );
        }
        Err(e) => {
            eprintln!("reconstruct: {e}");
            std::process::exit(1);
        }
    }
}

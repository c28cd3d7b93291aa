//! spots-perception: back-projection, support points, the pose fit, clustering, voxel
//! obstacles and their limits.

use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use spots_core::limits::{MAX_OBSTACLE_POINTS, MAX_OBSTACLES, MAX_PARTS};
use spots_core::scene::{Geometry, Object};
use spots_perception::obstacles::{SceneShapes, clusters};
use spots_perception::{
    Camera, DepthImage, FitOptions, ObstacleOptions, PerceptionError, UNKNOWN_LABEL,
    UNKNOWN_SOURCE, depth_to_points, fit_geometry, obstacles_from_points, support_points,
};

fn field(e: PerceptionError) -> String {
    match e {
        PerceptionError::Input { field, .. } => field,
        other => panic!("expected bad input, got {other:?}"),
    }
}

/// A grid of points on the box `[lo, hi]`'s faces that `eye` sees (each face whose outward
/// normal points towards `eye`), `step` apart, in the box's frame then posed.
fn visible_box_points(size: DVec3, pose: DMat4, eye: DVec3, step: f64) -> Vec<DVec3> {
    let h = size * 0.5;
    let eye_local = pose.inverse().transform_point3(eye);
    let mut out = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            if (eye_local[axis] - sign * h[axis]) * sign <= 0.0 {
                continue;
            }
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let (na, nb) = (
                (size[a] / step).round() as i64,
                (size[b] / step).round() as i64,
            );
            for i in 0..=na {
                for j in 0..=nb {
                    let mut p = DVec3::ZERO;
                    p[axis] = sign * h[axis];
                    p[a] = -h[a] + size[a] * i as f64 / na as f64;
                    p[b] = -h[b] + size[b] * j as f64 / nb as f64;
                    out.push(pose.transform_point3(p));
                }
            }
        }
    }
    out
}

#[test]
fn depth_to_points_inverts_the_projection() {
    let t =
        DMat4::from_rotation_translation(DQuat::from_rotation_x(2.5), DVec3::new(0.1, -0.4, 1.2));
    let k = [[300.0, 0.0, 159.5], [0.0, 310.0, 119.5], [0.0, 0.0, 1.0]];
    let cam = Camera::new(k, t).expect("camera");
    let (w, h) = (32, 24);
    let mut depth: Vec<f64> = (0..w * h).map(|i| 0.5 + (i % 7) as f64 * 0.1).collect();
    depth[3] = 0.0;
    depth[4] = f64::NAN;
    let img = DepthImage::new(w, h, &depth).expect("image");
    let pts = depth_to_points(&img, &cam, None, 1, 1.0, f64::INFINITY).expect("points");
    assert_eq!(pts.len(), w * h - 2);
    let inv = t.inverse();
    let mut n = 0;
    for v in 0..h {
        for u in 0..w {
            let z = depth[v * w + u];
            if z.is_nan() || z <= 0.0 {
                continue;
            }
            let c = inv.transform_point3(pts[n]);
            assert!((c.z - z).abs() < 1e-12);
            assert!((300.0 * c.x / c.z + 159.5 - u as f64).abs() < 1e-9);
            assert!((310.0 * c.y / c.z + 119.5 - v as f64).abs() < 1e-9);
            n += 1;
        }
    }
    // A mask, a stride and a scale.
    let mask: Vec<bool> = (0..w * h).map(|i| i % w < 4).collect();
    let masked = depth_to_points(&img, &cam, Some(&mask), 2, 0.001, f64::INFINITY).expect("pts");
    assert_eq!(masked.len(), 12 * 2); // rows 0, 2, ..; columns 0 and 2
    assert_eq!(
        field(depth_to_points(&img, &cam, Some(&mask[1..]), 1, 1.0, 1.0).unwrap_err()),
        "mask"
    );
    assert_eq!(
        field(depth_to_points(&img, &cam, None, 0, 1.0, 1.0).unwrap_err()),
        "stride"
    );
    assert_eq!(field(DepthImage::new(3, 3, &depth).unwrap_err()), "depth");
    assert_eq!(field(Camera::new([[0.0; 3]; 3], t).unwrap_err()), "K");
    assert_eq!(
        field(Camera::new(k, DMat4::from_scale(DVec3::splat(2.0))).unwrap_err()),
        "T_world_cam"
    );
}

#[test]
fn support_points_keep_every_level() {
    let mut pts = Vec::new();
    for i in 0..11 {
        for j in 0..11 {
            let p = DVec3::new(i as f64 * 0.01, j as f64 * 0.01, 0.5);
            pts.push(p);
            pts.push(p + DVec3::new(0.0, 0.0, 0.3));
        }
    }
    let s = support_points(&pts, 0.05).expect("support points");
    let mut levels: Vec<i64> = s.iter().map(|p| (p.z * 1e6).round() as i64).collect();
    levels.sort_unstable();
    levels.dedup();
    assert_eq!(levels, vec![500_000, 800_000]);
    let mut keys: Vec<[i64; 3]> = s
        .iter()
        .map(|p| (*p / 0.05).floor().as_i64vec3().to_array())
        .collect();
    let n = keys.len();
    keys.dedup();
    assert_eq!(keys.len(), n, "one point per voxel, sorted by voxel");
    assert_eq!(field(support_points(&pts, 0.0).unwrap_err()), "spacing");
}

#[test]
fn the_fit_recovers_a_pose_from_synthetic_points() {
    let size = DVec3::new(0.3, 0.2, 0.06);
    let truth = DMat4::from_rotation_translation(
        DQuat::from_rotation_z(20f64.to_radians()),
        DVec3::new(0.12, -0.05, 0.78),
    );
    let eye = DVec3::new(0.6, -0.8, 1.4);
    let pts = visible_box_points(size, truth, eye, 0.005);
    assert!(pts.len() > 1000);
    let g = Geometry::Box {
        size: size.to_array(),
    };
    let fit = fit_geometry(
        &g,
        Path::new("."),
        &pts,
        &FitOptions {
            viewpoint: Some(eye),
            ..FitOptions::default()
        },
    )
    .expect("fit");
    let p = DVec3::from_array(fit.position);
    assert!((p - truth.w_axis.truncate()).length() < 0.002, "{fit:?}");
    // A box is symmetric under a half turn.
    let err = (fit.yaw_deg - 20.0 + 90.0).rem_euclid(180.0) - 90.0;
    assert!(err.abs() < 0.5, "{fit:?}");
    assert!(fit.rms < 0.001 && fit.inlier_fraction > 0.95, "{fit:?}");
    // Too few points, bad options.
    let few = fit_geometry(&g, Path::new("."), &pts[..5], &FitOptions::default());
    assert_eq!(field(few.unwrap_err()), "points");
    let bad = FitOptions {
        max_points: 0,
        ..FitOptions::default()
    };
    assert_eq!(
        field(fit_geometry(&g, Path::new("."), &pts, &bad).unwrap_err()),
        "max_points"
    );
}

/// A dense blob of points: a grid in the box `[lo, lo + size]`, `step` apart.
fn blob(lo: DVec3, size: DVec3, step: f64) -> Vec<DVec3> {
    let n = (size / step).round().as_i64vec3();
    let mut out = Vec::new();
    for i in 0..=n.x {
        for j in 0..=n.y {
            for k in 0..=n.z {
                out.push(lo + DVec3::new(i as f64, j as f64, k as f64) * step);
            }
        }
    }
    out
}

#[test]
fn clustering_splits_separated_blobs_and_drops_noise() {
    let mut pts = blob(DVec3::ZERO, DVec3::splat(0.1), 0.01);
    let a = pts.len();
    pts.extend(blob(DVec3::new(0.3, 0.0, 0.0), DVec3::splat(0.1), 0.01));
    // Five stray points, far from both: noise.
    pts.extend((0..5).map(|i| DVec3::new(1.0, 1.0, i as f64 * 0.005)));
    let c = clusters(&pts, 0.02, 30).expect("clusters");
    assert_eq!(c.len(), 2);
    assert_eq!(c[0], (0..a).collect::<Vec<_>>());
    assert_eq!(c[1], (a..2 * a).collect::<Vec<_>>());
    // Closer than the distance, the blobs join.
    let near = [
        blob(DVec3::ZERO, DVec3::splat(0.1), 0.01),
        blob(DVec3::new(0.115, 0.0, 0.0), DVec3::splat(0.1), 0.01),
    ]
    .concat();
    assert_eq!(clusters(&near, 0.02, 30).expect("clusters").len(), 1);
    assert_eq!(clusters(&near, 0.012, 30).expect("clusters").len(), 2);
    // The same points in another order give the same clusters (as point sets).
    let mut rev = pts.clone();
    rev.reverse();
    assert_eq!(clusters(&rev, 0.02, 30).expect("clusters").len(), 2);
}

fn boxes(o: &Object) -> Vec<(DVec3, DVec3)> {
    let c = DVec3::from_array(o.pose.position);
    assert!(o.pose.quaternion.is_none() && o.pose.rpy_deg.is_none());
    let Geometry::Compound { parts } = &o.geometry else {
        panic!("an obstacle is a compound of boxes")
    };
    parts
        .iter()
        .map(|p| {
            let Geometry::Box { size } = p.geometry else {
                panic!("a part is a box")
            };
            let m = c + DVec3::from_array(p.pose.position);
            let h = DVec3::from_array(size) * 0.5;
            (m - h, m + h)
        })
        .collect()
}

#[test]
fn voxel_boxes_cover_the_points_and_are_marked_unknown() {
    // A box-shaped object's visible surface, as a camera sees it.
    let pose =
        DMat4::from_rotation_translation(DQuat::from_rotation_z(0.4), DVec3::new(-0.2, 0.1, 0.825));
    let pts = visible_box_points(
        DVec3::new(0.12, 0.1, 0.15),
        pose,
        DVec3::new(0.3, -0.9, 1.5),
        0.004,
    );
    let o = ObstacleOptions::default();
    let obs = obstacles_from_points(&pts, &o).expect("obstacles");
    assert_eq!(obs.len(), 1);
    let ob = &obs[0];
    assert_eq!(ob.name, "unknown_1");
    assert_eq!(ob.label, UNKNOWN_LABEL);
    assert_eq!(
        ob.attributes.get("source").map(String::as_str),
        Some(UNKNOWN_SOURCE)
    );
    assert!(ob.fixed && !ob.receptacle);
    let b = boxes(ob);
    assert!(b.len() <= MAX_PARTS);
    for p in &pts {
        assert!(
            b.iter()
                .any(|(lo, hi)| p.cmpge(*lo - 1e-9).all() && p.cmple(*hi + 1e-9).all()),
            "{p} is in no box"
        );
    }
    // Columns reach down to the cluster's lowest point; nothing is far from the points.
    let lowest = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    assert!(b.iter().all(|(lo, _)| (lo.z - lowest).abs() < 1e-9));
    let (lo, hi) = b.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, c), (l, h)| (a.min(*l), c.max(*h)),
    );
    let (plo, phi) = pts.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, c), p| (a.min(*p), c.max(*p)),
    );
    assert!((plo - lo).max_element() <= o.voxel + 1e-9);
    assert!((hi - phi).max_element() <= o.voxel + 1e-9);
    // A base height: every column starts there.
    let based = obstacles_from_points(
        &pts,
        &ObstacleOptions {
            base_z: Some(0.75),
            ..o.clone()
        },
    )
    .expect("obstacles");
    assert!(
        boxes(&based[0])
            .iter()
            .all(|(lo, _)| (lo.z - 0.75).abs() < 1e-9)
    );
    // The obstacles go into a scene that validates (fixed objects may overlap each other).
    let scene = serde_json::json!({
        "objects": [
            {"name": "table", "geometry": {"type": "box", "size": [1, 1, 0.04]},
             "pose": {"position": [0, 0, 0.73]}},
            obs[0],
        ],
        "target": {"geometry": {"type": "box", "size": [0.05, 0.05, 0.05]},
                   "orientations": [{"name": "upright"}]},
        "candidates": {"on": ["table"]},
    });
    let s = spots_core::load::parse_scene(&scene.to_string()).expect("parse");
    spots_core::load::validate(&s, Path::new(".")).expect("valid");
    // The same points give the same obstacles.
    assert_eq!(obstacles_from_points(&pts, &o).expect("obstacles"), obs);
}

#[test]
fn scene_shapes_tell_explained_and_supported_points() {
    let table: Object = serde_json::from_value(serde_json::json!({
        "name": "table", "geometry": {"type": "box", "size": [1, 1, 0.04]},
        "pose": {"position": [0, 0, 0.73]},
    }))
    .expect("object");
    let shapes = SceneShapes::new(&[table], Path::new(".")).expect("shapes");
    let on_table = DVec3::new(0.1, 0.1, 0.752);
    let above = DVec3::new(0.1, 0.1, 0.85);
    let beside = DVec3::new(2.0, 0.0, 0.85);
    assert!(shapes.explains(on_table, 0.01));
    assert!(!shapes.explains(above, 0.01));
    assert!(shapes.above_support(above) && !shapes.above_support(beside));
    // Unknown-segment points need no support; residual points do.
    let out = shapes.unexplained(&[beside, on_table], &[above, beside, on_table], 0.01);
    assert_eq!(out, vec![beside, above]);
}

#[test]
fn limits_give_clear_errors() {
    let o = ObstacleOptions::default();
    let many = vec![DVec3::ZERO; MAX_OBSTACLE_POINTS + 1];
    let e = obstacles_from_points(&many, &o).unwrap_err();
    assert!(
        e.to_string().contains(&MAX_OBSTACLE_POINTS.to_string()),
        "{e}"
    );
    assert_eq!(field(e), "points");
    let bad = |o: ObstacleOptions| field(obstacles_from_points(&[DVec3::ZERO], &o).unwrap_err());
    assert_eq!(
        bad(ObstacleOptions {
            voxel: 0.0,
            ..o.clone()
        }),
        "voxel"
    );
    assert_eq!(
        bad(ObstacleOptions {
            voxel: f64::NAN,
            ..o.clone()
        }),
        "voxel"
    );
    assert_eq!(
        bad(ObstacleOptions {
            cluster_distance: 5.0,
            ..o.clone()
        }),
        "cluster_distance"
    );
    assert_eq!(
        bad(ObstacleOptions {
            min_cluster_points: 0,
            ..o.clone()
        }),
        "min_cluster_points"
    );
    assert_eq!(
        bad(ObstacleOptions {
            base_z: Some(f64::INFINITY),
            ..o.clone()
        }),
        "base_z"
    );
    assert_eq!(
        field(obstacles_from_points(&[DVec3::new(f64::NAN, 0.0, 0.0)], &o).unwrap_err()),
        "points[0]"
    );
    // Too many boxes for one obstacle: a fine voxel over a wide flat cloud.
    let wide = blob(DVec3::ZERO, DVec3::new(0.5, 0.5, 0.0), 0.004);
    let fine = ObstacleOptions {
        voxel: 0.002,
        cluster_distance: 0.005,
        min_cluster_points: 1,
        ..o.clone()
    };
    let e = obstacles_from_points(&wide, &fine).unwrap_err();
    assert!(e.to_string().contains(&MAX_PARTS.to_string()), "{e}");
    // Too many obstacles: isolated points, each its own cluster.
    let spread: Vec<DVec3> = (0..=MAX_OBSTACLES)
        .map(|i| DVec3::new(i as f64 * 0.1, 0.0, 0.0))
        .collect();
    let single = ObstacleOptions {
        min_cluster_points: 1,
        ..o
    };
    let e = obstacles_from_points(&spread, &single).unwrap_err();
    assert!(e.to_string().contains(&MAX_OBSTACLES.to_string()), "{e}");
}

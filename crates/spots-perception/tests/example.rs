//! The `reconstruct` example: a depth image and masks to a validated scene, with the known
//! objects posed and the unknown box an obstacle.

#[path = "../examples/reconstruct.rs"]
mod example;

use glam::{DQuat, DVec3};
use spots_core::scene::Geometry;
use spots_perception::{UNKNOWN_LABEL, UNKNOWN_SOURCE};

#[test]
fn the_example_reconstructs_its_scene() {
    let example::Outcome {
        reconstruction: rec,
        scene,
        result,
    } = example::run().expect("the example runs");
    assert!(
        rec.skipped.iter().all(|s| s.label == "cardboard box"),
        "{:?}",
        rec.skipped
    );
    assert_eq!(rec.skipped.len(), 1);
    assert!(rec.skipped[0].reason.contains("not in the catalogue"));
    // The tray is posed within millimetres.
    let tray = &rec.fits["tray"];
    let truth = DVec3::from_array(example::WORLD[1].centre);
    assert!(
        (DVec3::from_array(tray.position) - truth).length() < 0.003,
        "{tray:?}"
    );
    let yaw_err = (tray.yaw_deg - example::WORLD[1].yaw_deg + 90.0).rem_euclid(180.0) - 90.0;
    assert!(yaw_err.abs() < 1.0, "{tray:?}");
    assert!(rec.fits.contains_key("table"));
    // One unknown obstacle, where the unknown box stands, covering its top.
    assert_eq!(rec.obstacles, 1);
    let ob = rec.objects.last().expect("objects");
    assert_eq!(ob.label, UNKNOWN_LABEL);
    assert_eq!(ob.attributes["source"], UNKNOWN_SOURCE);
    let b = &example::WORLD[2];
    let c = DVec3::from_array(ob.pose.position);
    assert!(
        (c.truncate() - DVec3::from_array(b.centre).truncate()).length() < 0.03,
        "{c}"
    );
    let Geometry::Compound { parts } = &ob.geometry else {
        panic!("a compound")
    };
    let top = parts
        .iter()
        .map(|p| {
            let Geometry::Box { size } = p.geometry else {
                panic!("boxes")
            };
            c.z + p.pose.position[2] + size[2] / 2.0
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let true_top = b.centre[2] + b.size[2] / 2.0;
    assert!(
        top >= true_top - 1e-6 && top <= true_top + 0.021,
        "top {top}"
    );
    // The scene JSON names every object once.
    let names: Vec<&str> = scene["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .map(|o| o["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["table", "tray", "unknown_1"]);
    // The verified placements keep clear of the unknown box (the cube's half diagonal is
    // under 0.036 m) and of the tray.
    assert!(result.stats.stable > 0 && !result.candidates.is_empty());
    let clear = |p: [f64; 3], t: &example::TrueBox| {
        let r = DQuat::from_rotation_z(-t.yaw_deg.to_radians());
        let local = r * (DVec3::from_array(p) - DVec3::from_array(t.centre));
        let h = DVec3::from_array(t.size) * 0.5;
        let d = (local.abs() - h).max(DVec3::ZERO).truncate().length();
        d > 0.035
    };
    let stable: Vec<[f64; 3]> = result
        .tested
        .iter()
        .filter(|t| t.stable)
        .filter_map(|t| t.start.as_ref().map(|s| s.position))
        .collect();
    assert_eq!(stable.len(), result.stats.stable);
    for p in stable
        .iter()
        .chain(result.candidates.iter().map(|c| &c.position))
    {
        assert!(clear(*p, &example::WORLD[2]), "{p:?}");
        assert!(clear(*p, &example::WORLD[1]), "{p:?}");
    }
}

/// The example's world seen without a segment for the unknown box: its points are in no
/// segment but above the table, so they still become an obstacle; with obstacles off, not.
#[test]
fn residual_points_above_a_support_become_obstacles() {
    use spots_perception::{
        Catalogue, DepthImage, ObstacleOptions, ReconstructOptions, Segment, reconstruct,
    };
    let camera = example::camera();
    let (depth, ids) = example::render(&camera);
    let image = DepthImage::new(example::W, example::H, &depth).expect("image");
    let segments: Vec<Segment> = (0..2)
        .map(|i| Segment {
            label: example::WORLD[i].label.to_owned(),
            mask: ids.iter().map(|id| *id == Some(i)).collect(),
        })
        .collect();
    let table: spots_core::scene::Object = serde_json::from_value(serde_json::json!({
        "name": "table", "label": "table",
        "geometry": {"type": "box", "size": example::WORLD[0].size},
    }))
    .expect("object");
    let mut tray = table.clone();
    tray.name = "tray".into();
    tray.label = "tray".into();
    tray.geometry = Geometry::Box {
        size: example::WORLD[1].size,
    };
    let cat = Catalogue::new([table, tray].map(|object| spots_perception::Asset {
        object,
        base_dir: ".".into(),
    }))
    .expect("catalogue");
    let rec = reconstruct(
        &segments,
        &cat,
        &image,
        &camera,
        &ReconstructOptions::default(),
    )
    .expect("reconstruct");
    assert!(rec.skipped.is_empty(), "{:?}", rec.skipped);
    assert_eq!(rec.obstacles, 1);
    let ob = rec.objects.last().expect("objects");
    let c = DVec3::from_array(ob.pose.position);
    let b = &example::WORLD[2];
    assert!(
        (c.truncate() - DVec3::from_array(b.centre).truncate()).length() < 0.03,
        "{c}"
    );
    let off = ReconstructOptions {
        obstacles: None,
        ..ReconstructOptions::default()
    };
    let rec = reconstruct(&segments, &cat, &image, &camera, &off).expect("reconstruct");
    assert_eq!(rec.obstacles, 0);
    assert_eq!(rec.objects.len(), 2);
    // Bad options are named.
    let bad = ReconstructOptions {
        max_rms: 0.0,
        ..ReconstructOptions::default()
    };
    let e = reconstruct(&segments, &cat, &image, &camera, &bad).unwrap_err();
    assert!(e.to_string().starts_with("max_rms"), "{e}");
    let bad = ReconstructOptions {
        obstacles: Some(ObstacleOptions {
            voxel: 0.0,
            ..ObstacleOptions::default()
        }),
        ..ReconstructOptions::default()
    };
    let e = reconstruct(&segments, &cat, &image, &camera, &bad).unwrap_err();
    assert!(e.to_string().starts_with("voxel"), "{e}");
    let short = [Segment {
        label: "table".into(),
        mask: vec![true; 3],
    }];
    let e = reconstruct(&short, &cat, &image, &camera, &off).unwrap_err();
    assert!(e.to_string().starts_with("segments[0].mask"), "{e}");
}

//! The `reconstruct` example: a depth image and masks to a validated scene, with the known
//! objects posed and the unknown box an obstacle.

#[path = "../examples/reconstruct.rs"]
mod example;

use glam::DVec3;
use spots_core::scene::Geometry;
use spots_perception::{UNKNOWN_LABEL, UNKNOWN_SOURCE};

#[test]
fn the_example_reconstructs_its_scene() {
    let (rec, scene) = example::run().expect("the example runs");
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
}

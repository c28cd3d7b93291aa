//! Segments (a label and a mask) with a depth image and a catalogue of known assets to
//! scene objects: each known object posed by the depth fit, everything else unknown
//! obstacles.

use std::collections::BTreeMap;
use std::path::PathBuf;

use glam::{DMat4, DQuat, DVec3};
use spots_core::scene::{Object, PoseSpec};

use crate::error::PerceptionError;
use crate::fit::{FitOptions, PoseFit, fit_geometry};
use crate::obstacles::{ObstacleOptions, SceneShapes, obstacles_from_points};
use crate::points::{Camera, DepthImage, depth_to_points};

/// A known object: a scene object whose pose is ignored (the fit gives it), and the folder
/// its mesh and URDF paths are relative to.
#[derive(Clone, Debug)]
pub struct Asset {
    /// The object as it goes into the scene (name, label, geometry, physical properties).
    pub object: Object,
    /// Where the geometry's relative paths resolve.
    pub base_dir: PathBuf,
}

/// Labels to assets. Labels match exactly, ignoring case and repeated spaces; nothing is
/// matched by similarity.
#[derive(Clone, Debug, Default)]
pub struct Catalogue {
    assets: BTreeMap<String, Asset>,
}

fn norm(label: &str) -> String {
    label
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .to_lowercase()
}

impl Catalogue {
    /// A catalogue of `assets`, each under its object's label (its name when the label is
    /// empty).
    ///
    /// # Errors
    /// An empty label and name, or two assets with the same label.
    pub fn new(assets: impl IntoIterator<Item = Asset>) -> Result<Self, PerceptionError> {
        let mut out = BTreeMap::new();
        for a in assets {
            let label = if a.object.label.is_empty() {
                &a.object.name
            } else {
                &a.object.label
            };
            let key = norm(label);
            if key.is_empty() {
                return Err(PerceptionError::input(
                    "label",
                    "an asset has an empty label",
                ));
            }
            if out.contains_key(&key) {
                return Err(PerceptionError::input(
                    "label",
                    format!("two assets have the label {label:?}"),
                ));
            }
            out.insert(key, a);
        }
        Ok(Self { assets: out })
    }

    /// The asset with this label, if any.
    pub fn get(&self, label: &str) -> Option<&Asset> {
        self.assets.get(&norm(label))
    }
}

/// One detected segment: what the detector called it and its pixels.
#[derive(Clone, Debug)]
pub struct Segment {
    /// Looked up in the [`Catalogue`].
    pub label: String,
    /// Row-major, the depth image's size.
    pub mask: Vec<bool>,
}

/// A segment that did not become a posed object, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    /// Index into the segments.
    pub index: usize,
    /// Its label.
    pub label: String,
    /// Why.
    pub reason: String,
}

/// Options of [`reconstruct`].
#[derive(Clone, Debug)]
pub struct ReconstructOptions {
    /// Pose fit options (the viewpoint is the camera's position).
    pub fit: FitOptions,
    /// A segment with fewer depth points is skipped (default 50).
    pub min_points: usize,
    /// A fit whose RMS distance is above this (metres) is skipped (default 0.005).
    pub max_rms: f64,
    /// Metres per depth unit (default 1).
    pub depth_scale: f64,
    /// `Some`: unexplained points become unknown obstacles; `None`: they are dropped.
    pub obstacles: Option<ObstacleOptions>,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        Self {
            fit: FitOptions::default(),
            min_points: 50,
            max_rms: 0.005,
            depth_scale: 1.0,
            obstacles: Some(ObstacleOptions::default()),
        }
    }
}

/// What [`reconstruct`] found.
#[derive(Clone, Debug, Default)]
pub struct Reconstruction {
    /// Posed known objects, then unknown obstacles.
    pub objects: Vec<Object>,
    /// The fit of each posed object, by name.
    pub fits: BTreeMap<String, PoseFit>,
    /// Segments that did not become posed objects.
    pub skipped: Vec<Skipped>,
    /// How many of `objects` are unknown obstacles (the last ones).
    pub obstacles: usize,
}

/// The pose spec of a matrix `T_world_object` (rotation and translation only).
pub fn pose_spec(m: DMat4) -> PoseSpec {
    let (_, q, t): (DVec3, DQuat, DVec3) = m.to_scale_rotation_translation();
    PoseSpec {
        position: t.to_array(),
        quaternion: Some([q.w, q.x, q.y, q.z]),
        rpy_deg: None,
    }
}

/// Segments to scene objects.
///
/// Each segment's label is looked up in `catalogue`. A known one is posed by
/// [`fit_geometry`] on the depth points of its mask, and skipped (reported) with fewer than
/// `min_points` points or an RMS above `max_rms`. Object names are the assets' names, with
/// `_2`, `_3`... for repeats.
///
/// With `obstacles` set, the points no posed object explains become unknown obstacles
/// ([`obstacles_from_points`]): those of segments that are not in the catalogue or were
/// skipped, and those in no segment that lie above a posed fixed object (a support), each
/// kept only when farther than `explained_distance` from every posed object.
///
/// # Errors
/// A mask of the wrong size, bad options (`max_rms` outside (0, 1] m, `min_points` above
/// [`crate::points::MAX_PIXELS`], or a bad fit or obstacle option), or a geometry the core
/// refuses.
pub fn reconstruct(
    segments: &[Segment],
    catalogue: &Catalogue,
    image: &DepthImage<'_>,
    camera: &Camera,
    o: &ReconstructOptions,
) -> Result<Reconstruction, PerceptionError> {
    if let Some(ob) = &o.obstacles {
        ob.check()?;
    }
    if !(o.max_rms.is_finite() && o.max_rms > 0.0 && o.max_rms <= 1.0) {
        return Err(PerceptionError::input(
            "max_rms",
            format!("must be in (0, 1] metres, got {}", o.max_rms),
        ));
    }
    if o.min_points > crate::points::MAX_PIXELS {
        return Err(PerceptionError::input(
            "min_points",
            format!(
                "must be at most {}, got {}",
                crate::points::MAX_PIXELS,
                o.min_points
            ),
        ));
    }
    o.fit.check()?;
    let n = image.depth.len();
    for (i, s) in segments.iter().enumerate() {
        if s.mask.len() != n {
            return Err(PerceptionError::input(
                format!("segments[{i}].mask"),
                format!("{} values for {n} pixels", s.mask.len()),
            ));
        }
    }
    let fit_opts = FitOptions {
        viewpoint: Some(camera.position()),
        ..o.fit.clone()
    };
    let mut out = Reconstruction::default();
    let mut used: BTreeMap<String, usize> = BTreeMap::new();
    let mut unknown: Vec<DVec3> = Vec::new();
    let mut shapes = SceneShapes::default();
    let mut cache = spots_core::geometry::MeshCache::default();
    for (i, s) in segments.iter().enumerate() {
        let pts = depth_to_points(
            image,
            camera,
            Some(&s.mask),
            1,
            o.depth_scale,
            f64::INFINITY,
        )?;
        let skip = |reason: String| Skipped {
            index: i,
            label: s.label.clone(),
            reason,
        };
        let Some(asset) = catalogue.get(&s.label) else {
            out.skipped
                .push(skip("label not in the catalogue".to_owned()));
            unknown.extend(pts);
            continue;
        };
        if pts.len() < o.min_points {
            out.skipped.push(skip(format!(
                "only {} depth points (need {})",
                pts.len(),
                o.min_points
            )));
            unknown.extend(pts);
            continue;
        }
        let fit = fit_geometry(&asset.object.geometry, &asset.base_dir, &pts, &fit_opts)?;
        if fit.rms.is_nan() || fit.rms > o.max_rms {
            out.skipped.push(skip(format!(
                "pose fit RMS {:.1} mm is above max_rms {:.1} mm",
                fit.rms * 1000.0,
                o.max_rms * 1000.0
            )));
            unknown.extend(pts);
            continue;
        }
        let k = used.entry(asset.object.name.clone()).or_insert(0);
        *k += 1;
        let name = if *k == 1 {
            asset.object.name.clone()
        } else {
            format!("{}_{k}", asset.object.name)
        };
        let mut obj = asset.object.clone();
        obj.name.clone_from(&name);
        obj.pose = pose_spec(fit.matrix());
        if o.obstacles.is_some() {
            shapes.add(&obj, &asset.base_dir, &format!("segments[{i}]"), &mut cache)?;
        }
        out.objects.push(obj);
        out.fits.insert(name, fit);
    }
    let Some(ob) = &o.obstacles else {
        return Ok(out);
    };
    // Pixels in no segment.
    let free: Vec<bool> = (0..n)
        .map(|p| !segments.iter().any(|s| s.mask[p]))
        .collect();
    let residual = depth_to_points(image, camera, Some(&free), 1, o.depth_scale, f64::INFINITY)?;
    let points = shapes.unexplained(&unknown, &residual, ob.explained_distance);
    let mut ob = ob.clone();
    while out.objects.iter().any(|x| x.name.starts_with(&ob.prefix)) {
        ob.prefix.push('_');
    }
    let obstacles = obstacles_from_points(&points, &ob)?;
    out.obstacles = obstacles.len();
    out.objects.extend(obstacles);
    Ok(out)
}

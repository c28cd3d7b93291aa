//! Unknown obstacles: points that no known object explains, clustered and turned into fixed
//! scene objects made of voxel boxes.
//!
//! * **Clustering**: Euclidean clustering (connected components of the graph linking points
//!   closer than [`ObstacleOptions::cluster_distance`], found with a k-d tree). Clusters of
//!   fewer than [`ObstacleOptions::min_cluster_points`] points are sensor noise and dropped.
//! * **Geometry**: the scene format has no inline convex hull, so each cluster becomes a
//!   `compound` of axis-aligned boxes on a grid of [`ObstacleOptions::voxel`]-sized cells
//!   anchored at the world origin. Each occupied cell column becomes one box from the
//!   cluster's base (its lowest point, or [`ObstacleOptions::base_z`]) up to the top of the
//!   highest occupied voxel in it: a camera sees tops and near sides, and what lies under a
//!   seen surface is taken as solid, so nothing is placed under an overhang it cannot see.
//!   Neighbouring cells along x with the same top are merged into one box. The boxes cover
//!   every point of the cluster.
//! * **Marking**: each obstacle is a fixed object labelled [`UNKNOWN_LABEL`] with the
//!   attribute `source` = [`UNKNOWN_SOURCE`], named `{prefix}_{k}` (`k` from 1, clusters in
//!   the order of their first point).
//!
//! Fixed objects may overlap each other (only loose objects are checked for
//! interpenetration), so an obstacle that dips into the table under it is valid.

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

use glam::DVec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use parry3d::math::Pose as PPose;
use parry3d::query::Ray;
use parry3d::shape::SharedShape;
use rayon::prelude::*;
use spots_core::geometry::{
    MeshCache, convex_parts, parry_compound, pose_from_spec, to_ppose, to_pvec,
};
use spots_core::limits::{MAX_OBSTACLE_POINTS, MAX_OBSTACLES, MAX_PARTS, OBSTACLE_VOXEL_RANGE};
use spots_core::scene::{Geometry, Object, Part, PoseSpec};

use crate::error::PerceptionError;
use crate::points::voxel_key;

/// The label of every unknown obstacle.
pub const UNKNOWN_LABEL: &str = "unknown obstacle";
/// The value of the `source` attribute of every unknown obstacle.
pub const UNKNOWN_SOURCE: &str = "unknown";

/// How points become obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct ObstacleOptions {
    /// Edge of the voxel grid's cells, metres (default 0.02).
    pub voxel: f64,
    /// Points closer than this (metres) belong to one cluster (default 0.02).
    pub cluster_distance: f64,
    /// Clusters with fewer points are sensor noise and dropped (default 30).
    pub min_cluster_points: usize,
    /// Extend every column down to this height (e.g. the table top) instead of the
    /// cluster's lowest point.
    pub base_z: Option<f64>,
    /// A point within this distance (metres) of a known object's surface, or inside it, is
    /// explained by it (default 0.01); see [`SceneShapes`].
    pub explained_distance: f64,
    /// Obstacle names are `{prefix}_{k}` (default `unknown`).
    pub prefix: String,
}

impl Default for ObstacleOptions {
    fn default() -> Self {
        Self {
            voxel: 0.02,
            cluster_distance: 0.02,
            min_cluster_points: 30,
            base_z: None,
            explained_distance: 0.01,
            prefix: "unknown".to_owned(),
        }
    }
}

impl ObstacleOptions {
    /// Checks every option, naming the bad one.
    ///
    /// # Errors
    /// A voxel or distance outside [`OBSTACLE_VOXEL_RANGE`], a `min_cluster_points` of 0 or
    /// above [`MAX_OBSTACLE_POINTS`], a non-finite or too distant `base_z`, or an empty
    /// prefix.
    pub fn check(&self) -> Result<(), PerceptionError> {
        let (lo, hi) = OBSTACLE_VOXEL_RANGE;
        for (field, v) in [
            ("voxel", self.voxel),
            ("cluster_distance", self.cluster_distance),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(PerceptionError::input(
                    field,
                    format!("must be from {lo} to {hi} m, got {v}"),
                ));
            }
        }
        if !(self.explained_distance.is_finite() && (0.0..=hi).contains(&self.explained_distance)) {
            return Err(PerceptionError::input(
                "explained_distance",
                format!("must be from 0 to {hi} m, got {}", self.explained_distance),
            ));
        }
        if !(1..=MAX_OBSTACLE_POINTS).contains(&self.min_cluster_points) {
            return Err(PerceptionError::input(
                "min_cluster_points",
                format!(
                    "must be from 1 to {MAX_OBSTACLE_POINTS}, got {}",
                    self.min_cluster_points
                ),
            ));
        }
        if let Some(z) = self.base_z
            && !(z.is_finite() && z.abs() <= spots_core::limits::MAX_COORDINATE)
        {
            return Err(PerceptionError::input(
                "base_z",
                format!("must be a finite height within the coordinate limit, got {z}"),
            ));
        }
        if self.prefix.is_empty() || self.prefix.chars().any(char::is_control) {
            return Err(PerceptionError::input(
                "prefix",
                "must be a non-empty printable name",
            ));
        }
        Ok(())
    }
}

fn check_points(points: &[DVec3], field: &str) -> Result<(), PerceptionError> {
    if points.len() > MAX_OBSTACLE_POINTS {
        return Err(PerceptionError::input(
            field,
            format!(
                "{} points; the obstacle builder takes at most {MAX_OBSTACLE_POINTS} \
                 (subsample them, e.g. with a stride or a voxel filter)",
                points.len()
            ),
        ));
    }
    let far = spots_core::limits::MAX_COORDINATE;
    if let Some((i, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| !(p.is_finite() && p.abs().max_element() <= far))
    {
        return Err(PerceptionError::input(
            format!("{field}[{i}]"),
            format!("must be finite and within {far} m of the origin, got {p}"),
        ));
    }
    Ok(())
}

/// Euclidean clusters of `points`: index lists (ascending), each of at least `min_points`
/// points, in the order of their first point. Two points closer than `distance` share a
/// cluster.
///
/// # Errors
/// More than [`MAX_OBSTACLE_POINTS`] points, or a non-finite point.
pub fn clusters(
    points: &[DVec3],
    distance: f64,
    min_points: usize,
) -> Result<Vec<Vec<usize>>, PerceptionError> {
    check_points(points, "points")?;
    if points.is_empty() {
        return Ok(Vec::new());
    }
    let coords: Vec<[f64; 3]> = points.iter().map(|p| p.to_array()).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&coords)
        .map_err(|e| PerceptionError::Runtime(format!("k-d tree: {e:?}")))?;
    let r2 = distance * distance;
    let mut label = vec![usize::MAX; points.len()];
    let mut out = Vec::new();
    let mut queue = VecDeque::new();
    for seed in 0..points.len() {
        if label[seed] != usize::MAX {
            continue;
        }
        let id = out.len();
        label[seed] = id;
        queue.push_back(seed);
        let mut members = vec![seed];
        while let Some(i) = queue.pop_front() {
            let near = tree
                .query(&coords[i])
                .within::<SquaredEuclidean<f64>>(r2)
                .unsorted()
                .execute();
            for n in near {
                let j = n.item as usize;
                if label[j] == usize::MAX && n.distance < r2 {
                    label[j] = id;
                    members.push(j);
                    queue.push_back(j);
                }
            }
        }
        members.sort_unstable();
        out.push(members);
    }
    Ok(out.into_iter().filter(|c| c.len() >= min_points).collect())
}

/// Fixed obstacles (scene objects) from points that no known object explains: clustered,
/// noise dropped, each cluster a compound of voxel boxes (see the module docs).
///
/// Works as well on a raw point cloud (Open3D users: `np.asarray(pcd.points)`) as on the
/// unexplained points of a reconstruction.
///
/// # Errors
/// Bad options or points, more than [`MAX_OBSTACLES`] clusters, or an obstacle needing more
/// than [`MAX_PARTS`] boxes (a coarser voxel helps).
pub fn obstacles_from_points(
    points: &[DVec3],
    o: &ObstacleOptions,
) -> Result<Vec<Object>, PerceptionError> {
    o.check()?;
    let groups = clusters(points, o.cluster_distance, o.min_cluster_points)?;
    if groups.len() > MAX_OBSTACLES {
        return Err(PerceptionError::input(
            "points",
            format!(
                "make {} obstacles; the limit is {MAX_OBSTACLES} (raise min_cluster_points or \
                 cluster_distance)",
                groups.len()
            ),
        ));
    }
    groups
        .iter()
        .enumerate()
        .map(|(k, idx)| {
            let pts: Vec<DVec3> = idx.iter().map(|&i| points[i]).collect();
            obstacle(&pts, o, &format!("{}_{}", o.prefix, k + 1))
        })
        .collect()
}

/// One obstacle from one cluster.
fn obstacle(pts: &[DVec3], o: &ObstacleOptions, name: &str) -> Result<Object, PerceptionError> {
    let v = o.voxel;
    let lowest = pts.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    let base = o.base_z.unwrap_or(lowest);
    // Column (ix, iy) -> index of its highest voxel.
    let mut top: BTreeMap<(i64, i64), i64> = BTreeMap::new();
    for p in pts {
        let [x, y, z] = voxel_key(*p, v);
        let t = top.entry((y, x)).or_insert(z);
        *t = (*t).max(z);
    }
    // Runs along x of neighbouring columns with the same top: (iy, ix0, ix1, iz).
    let mut runs: Vec<(i64, i64, i64, i64)> = Vec::new();
    for (&(y, x), &z) in &top {
        match runs.last_mut() {
            Some(r) if r.0 == y && r.2 + 1 == x && r.3 == z => r.2 = x,
            _ => runs.push((y, x, x, z)),
        }
    }
    if runs.len() > MAX_PARTS {
        return Err(PerceptionError::input(
            "voxel",
            format!(
                "obstacle {name} needs {} boxes at a {v} m voxel; the limit is {MAX_PARTS} \
                 (use a coarser voxel)",
                runs.len()
            ),
        ));
    }
    // Boxes in the world: (min, max). A box is at least one voxel tall.
    let boxes: Vec<(DVec3, DVec3)> = runs
        .iter()
        .map(|&(y, x0, x1, z)| {
            let hi_z = ((z + 1) as f64 * v).max(base + v);
            (
                DVec3::new(x0 as f64 * v, y as f64 * v, base.min(hi_z - v)),
                DVec3::new((x1 + 1) as f64 * v, (y + 1) as f64 * v, hi_z),
            )
        })
        .collect();
    let (lo, hi) = boxes.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), (l, h)| (a.min(*l), b.max(*h)),
    );
    let centre = (lo + hi) * 0.5;
    let parts = boxes
        .iter()
        .map(|(l, h)| Part {
            pose: PoseSpec {
                position: ((*l + *h) * 0.5 - centre).to_array(),
                quaternion: None,
                rpy_deg: None,
            },
            geometry: Geometry::Box {
                size: (*h - *l).to_array(),
            },
        })
        .collect();
    Ok(Object {
        name: name.to_owned(),
        label: UNKNOWN_LABEL.to_owned(),
        attributes: BTreeMap::from([("source".to_owned(), UNKNOWN_SOURCE.to_owned())]),
        pose: PoseSpec {
            position: centre.to_array(),
            quaternion: None,
            rpy_deg: None,
        },
        fixed: true,
        geometry: Geometry::Compound { parts },
        receptacle: false,
        regions: Vec::new(),
        mass: None,
        density: None,
        friction: None,
        restitution: None,
    })
}

/// The collision shapes of known scene objects, to tell which points they explain and
/// which points lie above a support (a fixed object).
#[derive(Default)]
pub struct SceneShapes {
    /// (pose, shape, fixed) per object.
    shapes: Vec<(PPose, SharedShape, bool)>,
}

impl SceneShapes {
    /// The shapes of `objects` (mesh and URDF paths relative to `base_dir`).
    ///
    /// # Errors
    /// A geometry the core refuses (named as `objects[i].geometry`).
    pub fn new(objects: &[Object], base_dir: &Path) -> Result<Self, PerceptionError> {
        let mut out = Self { shapes: Vec::new() };
        let mut cache = MeshCache::default();
        for (i, o) in objects.iter().enumerate() {
            out.add(o, base_dir, &format!("objects[{i}]"), &mut cache)?;
        }
        Ok(out)
    }

    /// Adds one object (its paths relative to `base_dir`; errors name `field`).
    ///
    /// # Errors
    /// A geometry the core refuses.
    pub fn add(
        &mut self,
        object: &Object,
        base_dir: &Path,
        field: &str,
        cache: &mut MeshCache,
    ) -> Result<(), PerceptionError> {
        let parts = convex_parts(
            &object.geometry,
            &format!("{field}.geometry"),
            base_dir,
            cache,
        )?;
        self.shapes.push((
            to_ppose(&pose_from_spec(&object.pose)),
            parry_compound(&parts),
            object.fixed,
        ));
        Ok(())
    }

    /// Whether some object's surface is within `distance` of `p` (or `p` is inside one).
    pub fn explains(&self, p: DVec3, distance: f64) -> bool {
        let q = to_pvec(p);
        self.shapes
            .iter()
            .any(|(pose, s, _)| f64::from(s.distance_to_point(pose, q, true)) <= distance)
    }

    /// Whether a ray straight down from `p` hits a fixed object (a support).
    pub fn above_support(&self, p: DVec3) -> bool {
        let ray = Ray::new(to_pvec(p), to_pvec(DVec3::NEG_Z));
        self.shapes
            .iter()
            .any(|(pose, s, fixed)| *fixed && s.cast_ray(pose, &ray, f32::MAX, true).is_some())
    }

    /// The points the objects do not explain: of `unknown` (segments that match no known
    /// object) those farther than `distance` from every object; of `residual` (points in
    /// no segment) those that are also above a support, so floors and walls stay out.
    /// Order is kept: `unknown`'s first.
    pub fn unexplained(&self, unknown: &[DVec3], residual: &[DVec3], distance: f64) -> Vec<DVec3> {
        let a = unknown.par_iter().filter(|p| !self.explains(**p, distance));
        let b = residual
            .par_iter()
            .filter(|p| self.above_support(**p) && !self.explains(**p, distance));
        let mut out: Vec<DVec3> = a.copied().collect();
        out.extend(b.copied().collect::<Vec<_>>());
        out
    }
}

//! Depth images to world points, and support points of a cloud.

use glam::{DMat3, DMat4, DVec3};

use crate::error::PerceptionError;

/// Most pixels of one depth image (100 megapixels), the same bound as the AprilTag reader's.
pub const MAX_PIXELS: usize = 100_000_000;

/// A pinhole camera: intrinsics and its pose in the world.
///
/// The optical frame is OpenCV's and ROS's (x right, y down, z forward); pixel centres are at
/// integer coordinates, as in OpenCV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Focal lengths in pixels (`K[0][0]`, `K[1][1]`).
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// Principal point in pixels (`K[0][2]`, `K[1][2]`).
    pub cx: f64,
    /// See `cx`.
    pub cy: f64,
    /// Pose of the optical frame in the world: maps camera-frame points to world points.
    pub t_world_cam: DMat4,
}

impl Camera {
    /// A camera from the 3x3 intrinsics `K` (rows) and the pose `T_world_cam`.
    ///
    /// # Errors
    /// Non-finite values, focal lengths that are not positive, or a `T_world_cam` whose
    /// rotation is not orthonormal (to 1e-6) or whose last row is not `[0, 0, 0, 1]`.
    pub fn new(k: [[f64; 3]; 3], t_world_cam: DMat4) -> Result<Self, PerceptionError> {
        if !k.iter().flatten().all(|x| x.is_finite()) {
            return Err(PerceptionError::input("K", "must be finite"));
        }
        if !(k[0][0] > 0.0 && k[1][1] > 0.0) {
            return Err(PerceptionError::input(
                "K",
                "focal lengths K[0,0] and K[1,1] must be positive",
            ));
        }
        if !t_world_cam.is_finite() {
            return Err(PerceptionError::input("T_world_cam", "must be finite"));
        }
        let r = DMat3::from_mat4(t_world_cam);
        let rtr = r.transpose() * r;
        if !rtr.abs_diff_eq(DMat3::IDENTITY, 1e-6) || t_world_cam.row(3) != glam::DVec4::W {
            return Err(PerceptionError::input(
                "T_world_cam",
                "must be a rigid transform (orthonormal rotation, last row [0, 0, 0, 1])",
            ));
        }
        Ok(Self {
            fx: k[0][0],
            fy: k[1][1],
            cx: k[0][2],
            cy: k[1][2],
            t_world_cam,
        })
    }

    /// The camera's position in the world (the viewpoint of a pose fit).
    pub fn position(&self) -> DVec3 {
        self.t_world_cam.w_axis.truncate()
    }

    /// The world point of pixel `(u, v)` (column, row) at z-depth `z`.
    pub fn back_project(&self, u: f64, v: f64, z: f64) -> DVec3 {
        let cam = DVec3::new((u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z);
        self.t_world_cam.transform_point3(cam)
    }
}

/// A depth image: z-depth along the optical axis (not ray length) in metres, row-major.
#[derive(Clone, Copy, Debug)]
pub struct DepthImage<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height` depths, row-major; zero, negative and non-finite pixels have no point.
    pub depth: &'a [f64],
}

impl<'a> DepthImage<'a> {
    /// A depth image, checking its size.
    ///
    /// # Errors
    /// `depth.len() != width * height`, or more than [`MAX_PIXELS`] pixels.
    pub fn new(width: usize, height: usize, depth: &'a [f64]) -> Result<Self, PerceptionError> {
        let n = width.checked_mul(height).filter(|n| *n <= MAX_PIXELS);
        match n {
            None => Err(PerceptionError::input(
                "depth",
                format!("{height}x{width} pixels; the limit is {MAX_PIXELS}"),
            )),
            Some(n) if n != depth.len() => Err(PerceptionError::input(
                "depth",
                format!("{} values for {height}x{width} pixels", depth.len()),
            )),
            Some(_) => Ok(Self {
                width,
                height,
                depth,
            }),
        }
    }
}

/// World-frame points of a depth image, in row-major pixel order.
///
/// Only pixels of `mask` (row-major, the image's size) when given, every `stride`-th row and
/// column, with a depth in `(0, max_depth]` after multiplying by `depth_scale` (metres per
/// unit: `0.001` for millimetre images).
///
/// # Errors
/// A mask of another size, a stride of 0, or a `depth_scale` that is not positive and finite.
pub fn depth_to_points(
    image: &DepthImage<'_>,
    camera: &Camera,
    mask: Option<&[bool]>,
    stride: usize,
    depth_scale: f64,
    max_depth: f64,
) -> Result<Vec<DVec3>, PerceptionError> {
    if stride == 0 {
        return Err(PerceptionError::input(
            "stride",
            "must be a positive integer, got 0",
        ));
    }
    if !(depth_scale.is_finite() && depth_scale > 0.0) {
        return Err(PerceptionError::input(
            "depth_scale",
            format!("must be a positive number, got {depth_scale}"),
        ));
    }
    if max_depth.is_nan() {
        return Err(PerceptionError::input(
            "max_depth",
            "must be a number, got NaN",
        ));
    }
    if let Some(m) = mask
        && m.len() != image.depth.len()
    {
        return Err(PerceptionError::input(
            "mask",
            format!(
                "{} values differ from the depth's {}x{} pixels",
                m.len(),
                image.height,
                image.width
            ),
        ));
    }
    let mut out = Vec::new();
    for v in (0..image.height).step_by(stride) {
        for u in (0..image.width).step_by(stride) {
            let i = v * image.width + u;
            if mask.is_some_and(|m| !m[i]) {
                continue;
            }
            let z = image.depth[i] * depth_scale;
            if z.is_finite() && z > 0.0 && z <= max_depth {
                out.push(camera.back_project(u as f64, v as f64, z));
            }
        }
    }
    Ok(out)
}

/// Candidate points from an observed cloud: the highest point in each `spacing`-sized voxel
/// (world z up), so every visible surface level gets points (a shelf's tiers, a rack's floor
/// and its tines). Non-finite points are dropped. Ordered by voxel (x, then y, then z index).
///
/// # Errors
/// A `spacing` that is not positive and finite.
pub fn support_points(points: &[DVec3], spacing: f64) -> Result<Vec<DVec3>, PerceptionError> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(PerceptionError::input(
            "spacing",
            format!("must be positive, got {spacing}"),
        ));
    }
    let mut keyed: Vec<([i64; 3], DVec3)> = points
        .iter()
        .filter(|p| p.is_finite())
        .map(|p| (voxel_key(*p, spacing), *p))
        .collect();
    // By voxel, then by height descending: the first of each voxel is its highest.
    keyed.sort_by(|a, b| a.0.cmp(&b.0).then(b.1.z.total_cmp(&a.1.z)));
    keyed.dedup_by(|later, first| later.0 == first.0);
    Ok(keyed.into_iter().map(|(_, p)| p).collect())
}

/// The index of the `size`-sized voxel (grid anchored at the world origin) holding `p`.
pub(crate) fn voxel_key(p: DVec3, size: f64) -> [i64; 3] {
    let k = (p / size).floor();
    [k.x as i64, k.y as i64, k.z as i64]
}

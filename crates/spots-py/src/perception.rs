//! `spots-perception` for Python: depth back-projection, support points, unexplained points
//! and unknown obstacles (the pose fit is in `fit.rs`).

use std::path::PathBuf;

use glam::{DMat4, DVec3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use spots_core::scene::Object;
use spots_perception::obstacles::{ObstacleOptions, SceneShapes, obstacles_from_points as build};
use spots_perception::points::{Camera, DepthImage};

use crate::errors::{Failure, detached};
use crate::fit::rows3;

fn to_array(points: &[DVec3]) -> Array2<f64> {
    let mut a = Array2::<f64>::zeros((points.len(), 3));
    for (i, p) in points.iter().enumerate() {
        a[[i, 0]] = p.x;
        a[[i, 1]] = p.y;
        a[[i, 2]] = p.z;
    }
    a
}

/// World-frame points `(N, 3)` of a z-depth image `(H, W)` (metres times `depth_scale`),
/// through the 3x3 intrinsics `K` and the 4x4 `T_world_cam`, in row-major pixel order.
#[pyfunction]
#[pyo3(signature = (depth, k, t_world_cam, *, mask=None, stride=1, depth_scale=1.0, max_depth=f64::INFINITY))]
#[allow(clippy::too_many_arguments)]
pub fn depth_points<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<'_, f64>,
    k: [[f64; 3]; 3],
    t_world_cam: [[f64; 4]; 4],
    mask: Option<PyReadonlyArray2<'_, bool>>,
    stride: usize,
    depth_scale: f64,
    max_depth: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = depth.as_array();
    let (h, w) = (d.nrows(), d.ncols());
    let values: Vec<f64> = d.iter().copied().collect();
    let m: Option<Vec<bool>> = match &mask {
        Some(m) => {
            let m = m.as_array();
            if m.shape() != d.shape() {
                return Err(Failure::input(
                    "mask",
                    format!(
                        "shape {:?} differs from the depth's {:?}",
                        m.shape(),
                        d.shape()
                    ),
                )
                .into_pyerr(py));
            }
            Some(m.iter().copied().collect())
        }
        None => None,
    };
    let t = DMat4::from_cols_array_2d(&t_world_cam).transpose();
    let pts = detached(py, move || {
        let camera = Camera::new(k, t)?;
        let image = DepthImage::new(w, h, &values)?;
        Ok(spots_perception::depth_to_points(
            &image,
            &camera,
            m.as_deref(),
            stride,
            depth_scale,
            max_depth,
        )?)
    })?;
    Ok(to_array(&pts).into_pyarray(py))
}

/// The highest point in each `spacing`-sized voxel of `points` `(N, 3)`, ordered by voxel.
#[pyfunction]
#[pyo3(signature = (points, *, spacing))]
pub fn support_points<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'_, f64>,
    spacing: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let p = rows3(&points, "points").map_err(|e| e.into_pyerr(py))?;
    let out = detached(py, move || {
        Ok(spots_perception::support_points(&p, spacing)?)
    })?;
    Ok(to_array(&out).into_pyarray(py))
}

/// Unknown obstacles from points `(N, 3)`: Euclidean clusters (points closer than
/// `cluster_distance`), noise clusters under `min_cluster_points` dropped, each a fixed
/// object of voxel boxes, as scene-format JSON objects.
#[pyfunction]
#[pyo3(signature = (points, *, voxel=0.02, cluster_distance=0.02, min_cluster_points=30, base_z=None, prefix="unknown".to_owned()))]
pub fn obstacles_from_points(
    py: Python<'_>,
    points: PyReadonlyArray2<'_, f64>,
    voxel: f64,
    cluster_distance: f64,
    min_cluster_points: usize,
    base_z: Option<f64>,
    prefix: String,
) -> PyResult<Vec<String>> {
    let p = rows3(&points, "points").map_err(|e| e.into_pyerr(py))?;
    let o = ObstacleOptions {
        voxel,
        cluster_distance,
        min_cluster_points,
        base_z,
        prefix,
        ..ObstacleOptions::default()
    };
    detached(py, move || {
        build(&p, &o)?
            .iter()
            .map(|x| serde_json::to_string(x).map_err(|e| Failure::Runtime(e.to_string())))
            .collect()
    })
}

/// The points no object of `objects` (scene-format JSON objects, paths relative to
/// `base_dir`) explains: of `unknown`, those farther than `distance` from every object; of
/// `residual`, those that also lie above a fixed object. `unknown`'s first.
#[pyfunction]
#[pyo3(signature = (objects, unknown, residual, *, base_dir, distance=0.01))]
pub fn unexplained_points<'py>(
    py: Python<'py>,
    objects: Vec<String>,
    unknown: PyReadonlyArray2<'_, f64>,
    residual: PyReadonlyArray2<'_, f64>,
    base_dir: PathBuf,
    distance: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let u = rows3(&unknown, "unknown").map_err(|e| e.into_pyerr(py))?;
    let r = rows3(&residual, "residual").map_err(|e| e.into_pyerr(py))?;
    if !(distance.is_finite() && (0.0..=1.0).contains(&distance)) {
        return Err(
            Failure::input("distance", format!("must be from 0 to 1 m, got {distance}"))
                .into_pyerr(py),
        );
    }
    let out = detached(py, move || {
        let objs: Vec<Object> = objects
            .iter()
            .enumerate()
            .map(|(i, t)| {
                spots_core::load::parse_format(t)
                    .map_err(|e| Failure::input(format!("objects[{i}].{}", e.field), e.message))
            })
            .collect::<Result<_, _>>()?;
        let shapes = SceneShapes::new(&objs, &base_dir)?;
        let keep = |v: &[DVec3]| {
            v.iter()
                .copied()
                .filter(|p| p.is_finite())
                .collect::<Vec<_>>()
        };
        Ok(shapes.unexplained(&keep(&u), &keep(&r), distance))
    })?;
    Ok(to_array(&out).into_pyarray(py))
}

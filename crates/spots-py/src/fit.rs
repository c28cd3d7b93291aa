//! The pose fit of `spots-perception` for Python: `PoseFit` and `fit_upright`.

use std::path::PathBuf;

use glam::DVec3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use spots_core::scene::Geometry;
use spots_perception::{FitOptions, PerceptionError, fit_geometry};

use crate::errors::{Failure, detached};

impl From<PerceptionError> for Failure {
    fn from(e: PerceptionError) -> Self {
        match e {
            PerceptionError::Input { field, message } => Failure::input(field, message),
            PerceptionError::Scene(s) => s.into(),
            PerceptionError::Runtime(m) => Failure::Runtime(m),
        }
    }
}

/// A fitted pose with its quality.
#[pyclass(module = "spots._spots", frozen, get_all)]
#[derive(Clone, Debug)]
pub struct PoseFit {
    /// Position of the object's frame in the world, metres.
    pub position: [f64; 3],
    /// Orientation `[w, x, y, z]` (a yaw about world z).
    pub quaternion: [f64; 4],
    /// The yaw about world z, degrees.
    pub yaw_deg: f64,
    /// Root mean square distance of the inliers (within 5 mm) to the fitted surface, metres.
    pub rms: f64,
    /// Fraction of the points used within 5 mm of the fitted surface.
    pub inlier_fraction: f64,
    /// How many points were used (after subsampling).
    pub points_used: usize,
    /// ICP iterations of the winning start.
    pub iterations: usize,
}

impl From<spots_perception::PoseFit> for PoseFit {
    fn from(f: spots_perception::PoseFit) -> Self {
        Self {
            position: f.position,
            quaternion: f.quaternion,
            yaw_deg: f.yaw_deg,
            rms: f.rms,
            inlier_fraction: f.inlier_fraction,
            points_used: f.points_used,
            iterations: f.iterations,
        }
    }
}

#[pymethods]
impl PoseFit {
    /// The pose as a 4x4 homogeneous matrix `T_world_object`.
    fn matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let fit = spots_perception::PoseFit {
            position: self.position,
            quaternion: self.quaternion,
            yaw_deg: self.yaw_deg,
            rms: self.rms,
            inlier_fraction: self.inlier_fraction,
            points_used: self.points_used,
            iterations: self.iterations,
        };
        let cols = fit.matrix().to_cols_array_2d();
        let mut a = Array2::<f64>::zeros((4, 4));
        for (c, col) in cols.iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                a[[r, c]] = *v;
            }
        }
        a.into_pyarray(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "PoseFit(position=[{:.4}, {:.4}, {:.4}], yaw_deg={:.2}, rms={:.5}, inliers={:.2})",
            self.position[0],
            self.position[1],
            self.position[2],
            self.yaw_deg,
            self.rms,
            self.inlier_fraction
        )
    }
}

/// The rows of an `(N, 3)` array as points (non-finite rows kept; callers filter).
pub(crate) fn rows3(a: &PyReadonlyArray2<'_, f64>, field: &str) -> Result<Vec<DVec3>, Failure> {
    let a = a.as_array();
    if a.ncols() != 3 {
        return Err(Failure::input(
            field,
            format!("expected shape (N, 3), got {:?}", a.shape()),
        ));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| DVec3::new(r[0], r[1], r[2]))
        .collect())
}

/// Fits the upright pose (yaw about world z and a translation) of an object with the given
/// geometry (scene-format JSON) to observed world-frame points `(N, 3)`, seen from
/// `viewpoint` (the camera position; without it the fit is point-to-point, slower to slide).
#[pyfunction]
#[pyo3(signature = (geometry, points, *, base_dir, viewpoint=None, yaw_deg=None, max_points=3000, iterations=300, inlier_floor=0.002))]
#[allow(clippy::too_many_arguments)]
pub fn fit_upright(
    py: Python<'_>,
    geometry: String,
    points: PyReadonlyArray2<'_, f64>,
    base_dir: PathBuf,
    viewpoint: Option<[f64; 3]>,
    yaw_deg: Option<f64>,
    max_points: usize,
    iterations: usize,
    inlier_floor: f64,
) -> PyResult<PoseFit> {
    let obs = rows3(&points, "points").map_err(|e| e.into_pyerr(py))?;
    let opts = FitOptions {
        yaw: yaw_deg.map(f64::to_radians),
        max_points,
        iterations,
        inlier_floor,
        viewpoint: viewpoint.map(DVec3::from_array),
    };
    opts.check().map_err(|e| Failure::from(e).into_pyerr(py))?;
    detached(py, move || {
        let g: Geometry = spots_core::load::parse_format(&geometry)
            .map_err(|e| Failure::input(format!("geometry.{}", e.field), e.message))?;
        Ok(fit_geometry(&g, &base_dir, &obs, &opts)?.into())
    })
}

//! Real-to-sim perception for SPOTS: from a depth image, masks and a catalogue of known
//! assets to a [`spots_core::scene::Scene`]'s objects.
//!
//! * [`points`]: depth images back-projected to world points, and support points.
//! * [`fit`]: the upright pose (a yaw about world z and a translation) of a known object
//!   from its observed surface points (robust ICP against its exact collision geometry).
//! * [`obstacles`]: points that match no known object, clustered into fixed obstacles made
//!   of voxel boxes, marked as unknown.
//! * [`reconstruct`]: segments (a label and a mask) with a depth image and a catalogue to
//!   posed scene objects and unknown obstacles, with a report of what was skipped.
//!
//! Conventions: SI units, world z up, quaternions `[w, x, y, z]` (MuJoCo's order, not
//! ROS's `[x, y, z, w]`). The camera is the optical frame of OpenCV and ROS (x right,
//! y down, z forward). Nothing here reads or writes files except the mesh and URDF files
//! an asset's geometry names, and there is no global state.

pub mod error;
pub mod fit;
pub mod obstacles;
pub mod points;
pub mod reconstruct;

pub use error::PerceptionError;
pub use fit::{FitOptions, PoseFit, fit_geometry, fit_points};
pub use obstacles::{
    ObstacleOptions, SceneShapes, UNKNOWN_LABEL, UNKNOWN_SOURCE, obstacles_from_points,
};
pub use points::{Camera, DepthImage, depth_to_points, support_points};
pub use reconstruct::{
    Asset, Catalogue, ReconstructOptions, Reconstruction, Segment, Skipped, reconstruct,
};

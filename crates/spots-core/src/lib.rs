//! # spots-core
//!
//! The engine-neutral heart of SPOTS (Stable Placement of Objects with Reasoning): the
//! scene format, candidate generation and placement, the rollout schedule and stability
//! criteria, rewards, the weighted kernel density, and sampling. Physics engines plug in
//! through [`physics::PhysicsBackend`]; `spots-physics` provides rapier3d and MuJoCo.
//!
//! Data flows one way, one module per stage:
//! [`scene`]/[`load`] -> [`prepare`] -> [`candidates`] -> [`refine`] (which are simulated)
//! -> [`rollout`] (judged by
//! [`stability`]) -> [`rewards`] -> [`density`] -> samples, all tied together by
//! [`pipeline::verify`]. A scene that comes from a client rather than a file is first kept to
//! one assets folder by [`confine`].
//!
//! Conventions: SI units, world z up, quaternions `[w, x, y, z]` (scalar first, MuJoCo's
//! order; not ROS's `[x, y, z, w]`). No global state, no printing, no file writes
//! unless asked ([`output::write_atomic`]).

mod bounded;
pub mod cancel;
pub mod candidates;
pub mod caught;
pub mod confine;
pub mod density;
pub mod error;
pub mod geometry;
pub mod json;
pub mod limits;
pub mod load;
pub mod math;
pub mod mesh;
pub mod outline;
pub mod output;
pub mod physics;
pub mod pipeline;
pub mod prepare;
pub mod reasoning;
pub mod refine;
pub mod resting;
pub mod rewards;
pub mod rollout;
pub mod scene;
pub mod schema;
pub mod shard;
pub mod stability;

pub use error::{BackendError, SceneError, SpotsError};
pub use load::{SceneSource, load_scene};
pub use pipeline::{Query, VerifyOptions, VerifyResult, VerifyRun, verify};
pub use scene::Scene;

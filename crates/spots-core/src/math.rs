//! Poses and rotations in double precision.
//!
//! Quaternions cross every API boundary as `[w, x, y, z]` (scalar first, MuJoCo's order).
//! glam stores them as `(x, y, z, w)` internally, so always go through [`quat_from_wxyz`]
//! and [`quat_to_wxyz`] rather than glam's array conversions.

pub use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// A rigid transform: rotation then translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Translation in metres.
    pub position: DVec3,
    /// Unit rotation.
    pub rotation: DQuat,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        position: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
    };

    /// Builds a pose from a position and a rotation.
    pub fn new(position: DVec3, rotation: DQuat) -> Self {
        Self { position, rotation }
    }

    /// A pure translation.
    pub fn from_position(position: DVec3) -> Self {
        Self::new(position, DQuat::IDENTITY)
    }

    /// Composition `self * other` (apply `other` first, then `self`).
    pub fn mul(&self, other: &Pose) -> Pose {
        Pose {
            position: self.position + self.rotation * other.position,
            rotation: (self.rotation * other.rotation).normalize(),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let r = self.rotation.inverse();
        Pose {
            position: -(r * self.position),
            rotation: r,
        }
    }

    /// Transforms a point.
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.position + self.rotation * p
    }

    /// The orientation as `[w, x, y, z]`.
    pub fn quat_wxyz(&self) -> [f64; 4] {
        quat_to_wxyz(self.rotation)
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.rotation.is_finite()
    }
}

/// A quaternion from `[w, x, y, z]`, normalised. Returns `None` for a zero or non-finite input.
pub fn quat_from_wxyz(q: [f64; 4]) -> Option<DQuat> {
    let [w, x, y, z] = q;
    let quat = DQuat::from_xyzw(x, y, z, w);
    let n = quat.length();
    if !n.is_finite() || n < 1e-9 {
        return None;
    }
    Some(quat / n)
}

/// A quaternion as `[w, x, y, z]`, with `w >= 0` (the canonical hemisphere).
pub fn quat_to_wxyz(q: DQuat) -> [f64; 4] {
    let q = if q.w < 0.0 { -q } else { q };
    [q.w, q.x, q.y, q.z]
}

/// Roll-pitch-yaw in degrees (URDF convention: `R = Rz(yaw) * Ry(pitch) * Rx(roll)`).
pub fn quat_from_rpy_deg(rpy: [f64; 3]) -> DQuat {
    let [r, p, y] = rpy.map(f64::to_radians);
    DQuat::from_rotation_z(y) * DQuat::from_rotation_y(p) * DQuat::from_rotation_x(r)
}

/// Geodesic angle between two rotations, in degrees, in `[0, 180]`.
pub fn angle_between_deg(a: DQuat, b: DQuat) -> f64 {
    let d = a.dot(b).abs().min(1.0);
    (2.0 * d.acos()).to_degrees()
}

/// A pose as written in outputs: position and `[w, x, y, z]` quaternion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseOut {
    /// Position in metres.
    pub position: [f64; 3],
    /// Orientation `[w, x, y, z]` (scalar first).
    pub quaternion: [f64; 4],
}

impl PoseOut {
    /// The pose again (exactly the one it was made from).
    pub fn to_pose(&self) -> Pose {
        let [w, x, y, z] = self.quaternion;
        Pose::new(
            DVec3::from_array(self.position),
            DQuat::from_xyzw(x, y, z, w),
        )
    }
}

impl From<&Pose> for PoseOut {
    fn from(p: &Pose) -> Self {
        PoseOut {
            position: p.position.to_array(),
            quaternion: p.quat_wxyz(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wxyz_round_trip_keeps_scalar_first() {
        let q = quat_from_wxyz([0.5, 0.5, 0.5, 0.5]).expect("valid");
        assert!((q.w - 0.5).abs() < 1e-12);
        assert_eq!(quat_to_wxyz(q), [0.5, 0.5, 0.5, 0.5]);
        assert!(quat_from_wxyz([0.0; 4]).is_none());
    }

    #[test]
    fn rpy_matches_urdf_convention() {
        let q = quat_from_rpy_deg([0.0, 0.0, 90.0]);
        let v = q * DVec3::X;
        assert!((v - DVec3::Y).length() < 1e-12);
        let q = quat_from_rpy_deg([90.0, 0.0, 90.0]);
        // roll first (about x), then yaw (about z): y -> z, then z stays z.
        assert!((q * DVec3::Y - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn geodesic_angle() {
        let a = DQuat::IDENTITY;
        let b = DQuat::from_rotation_x(30f64.to_radians());
        assert!((angle_between_deg(a, b) - 30.0).abs() < 1e-9);
        assert!((angle_between_deg(b, -b)).abs() < 1e-6);
    }
}

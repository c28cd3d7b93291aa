//! Resting orientations of a rigid body on a horizontal plane (`orientations: "stable"`).
//!
//! The body rests on a face of its convex hull (coplanar hull triangles merged into one
//! face). A face is a resting face when the centre of mass projects onto it (strictly inside
//! its polygon); a body set down on any other face tips over an edge of that face's polygon
//! onto the neighbouring face, and so on until it reaches a resting face (the quasi-static
//! rolling of trimesh's `compute_stable_poses`). Dropped in a uniformly random orientation,
//! the body first touches the face that the downward direction from the centre of mass
//! crosses, with probability the solid angle of that face seen from the centre of mass over
//! 4π; a resting face's probability is the sum of those of the faces that roll onto it.
//! trimesh estimates the same probabilities by sampling orientations; here they are exact
//! for the hull (no samples, no seed).

use std::collections::BTreeMap;

use parry3d::math::Vec3 as PVec3;

use crate::math::{DQuat, DVec3};

/// One resting face of a body.
#[derive(Clone, Debug, PartialEq)]
pub struct RestingFace {
    /// The face's outward unit normal, in the body frame.
    pub normal: DVec3,
    /// The probability of coming to rest on it (the resting faces' probabilities sum to 1).
    pub probability: f64,
    /// The body's orientation resting on it: the rotation taking `normal` to world -z.
    pub rotation: DQuat,
}

/// Merged hull triangles whose unit normals agree this closely (cosine) are one face
/// (about 0.25°).
const COPLANAR_COS: f64 = 1.0 - 1e-5;

/// The resting faces of the convex hull of `points` (body frame) for a body whose centre of
/// mass is `com`, most probable first (ties in the order of their normals).
///
/// # Errors
/// Fewer than 4 points, or points that span no volume.
pub fn resting_faces(points: &[DVec3], com: DVec3) -> Result<Vec<RestingFace>, String> {
    // Relative to the centre of mass, so f32 keeps the precision where it matters.
    let rel: Vec<PVec3> = points
        .iter()
        .map(|p| {
            let d = *p - com;
            PVec3::new(d.x as f32, d.y as f32, d.z as f32)
        })
        .collect();
    if rel.len() < 4 {
        return Err("the target has fewer than 4 points; it has no faces".into());
    }
    let (hv, ht) = parry3d::transformation::try_convex_hull(&rel)
        .map_err(|e| format!("the target's convex hull cannot be built: {e:?}"))?;
    let v: Vec<DVec3> = hv
        .iter()
        .map(|p| DVec3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z)))
        .collect();
    let size = v.iter().map(|p| p.length()).fold(0.0, f64::max);
    if ht.len() < 4 || size <= 0.0 {
        return Err("the target's convex hull has no volume".into());
    }
    // Hull triangles, outward (away from the centre of mass, which is inside the hull).
    let mut faces: Vec<Face> = Vec::new();
    for t in &ht {
        let [a, b, c] = t.map(|i| v[i as usize]);
        let cross = (b - a).cross(c - a);
        let area2 = cross.length();
        if area2 <= 1e-12 * size * size {
            continue;
        }
        let mut n = cross / area2;
        if n.dot(a + b + c) < 0.0 {
            n = -n;
        }
        let omega = solid_angle(a, b, c);
        match faces.iter_mut().find(|f| f.normal.dot(n) > COPLANAR_COS) {
            Some(f) => {
                f.weighted += n * area2;
                f.normal = f.weighted.normalize();
                f.solid_angle += omega;
                f.vertices.extend_from_slice(t);
            }
            None => faces.push(Face {
                normal: n,
                weighted: n * area2,
                solid_angle: omega,
                vertices: t.to_vec(),
            }),
        }
    }
    if faces.len() < 4 {
        return Err("the target's convex hull has no volume".into());
    }
    for f in &mut faces {
        f.vertices.sort_unstable();
        f.vertices.dedup();
    }
    // Which faces hold each hull vertex, to find the face across an edge.
    let mut at_vertex: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (k, f) in faces.iter().enumerate() {
        for &i in &f.vertices {
            at_vertex.entry(i).or_default().push(k);
        }
    }
    // Where a body set down on each face goes: itself (a resting face) or a neighbour.
    let next: Vec<usize> = faces
        .iter()
        .enumerate()
        .map(|(k, f)| f.roll(k, &v, size, &faces, &at_vertex))
        .collect();
    let total: f64 = faces.iter().map(|f| f.solid_angle).sum();
    let mut mass: BTreeMap<usize, f64> = BTreeMap::new();
    for (k, f) in faces.iter().enumerate() {
        // Rolling lowers the centre of mass, so it cannot cycle; the step bound makes sure.
        let mut at = Some(k);
        for _ in 0..faces.len() {
            match at {
                Some(a) if next[a] != a => at = (next[a] != usize::MAX).then_some(next[a]),
                _ => break,
            }
        }
        if let Some(a) = at.filter(|a| next[*a] == *a) {
            *mass.entry(a).or_default() += f.solid_angle / total;
        }
    }
    let mut out: Vec<RestingFace> = mass
        .into_iter()
        .map(|(k, p)| {
            let n = faces[k].normal;
            RestingFace {
                normal: n,
                probability: p,
                rotation: DQuat::from_rotation_arc(n, -DVec3::Z),
            }
        })
        .collect();
    let sum: f64 = out.iter().map(|r| r.probability).sum();
    for r in &mut out {
        r.probability /= sum;
    }
    out.sort_by(|a, b| {
        b.probability.total_cmp(&a.probability).then_with(|| {
            a.normal
                .to_array()
                .partial_cmp(&b.normal.to_array())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    });
    Ok(out)
}

/// A face of the hull: merged coplanar triangles.
struct Face {
    /// Outward unit normal (area-weighted over its triangles).
    normal: DVec3,
    /// Sum of the triangles' normals times twice their areas.
    weighted: DVec3,
    /// Solid angle it subtends at the centre of mass, sr.
    solid_angle: f64,
    /// Its hull vertices (sorted, unique).
    vertices: Vec<u32>,
}

impl Face {
    /// `me` if the centre of mass (the origin) projects strictly inside this face, else the
    /// face the body tips onto: the neighbour across the polygon edge nearest the projection
    /// (at a corner, the edge the projection lies farther outside of).
    fn roll(
        &self,
        me: usize,
        v: &[DVec3],
        size: f64,
        faces: &[Face],
        at_vertex: &BTreeMap<u32, Vec<usize>>,
    ) -> usize {
        let n = self.normal;
        let u = n.any_orthonormal_vector();
        let w = n.cross(u);
        let pts: Vec<(u32, [f64; 2])> = self
            .vertices
            .iter()
            .map(|&i| (i, [v[i as usize].dot(u), v[i as usize].dot(w)]))
            .collect();
        let poly = convex_polygon(pts);
        if poly.len() < 3 {
            return me;
        }
        // Signed distance of the origin inside each edge (counter-clockwise polygon), and
        // the distance from the origin to the edge as a segment.
        let mut best: Option<(f64, f64, u32, u32)> = None;
        let mut inside = f64::INFINITY;
        for e in 0..poly.len() {
            let (ia, a) = poly[e];
            let (ib, b) = poly[(e + 1) % poly.len()];
            let d = [b[0] - a[0], b[1] - a[1]];
            let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if len <= 0.0 {
                continue;
            }
            // Inward normal of a counter-clockwise edge: (-dy, dx).
            let signed = (-d[1] * -a[0] + d[0] * -a[1]) / len;
            inside = inside.min(signed);
            let t = ((-a[0]) * d[0] + (-a[1]) * d[1]) / (len * len);
            let t = t.clamp(0.0, 1.0);
            let c = [a[0] + t * d[0], a[1] + t * d[1]];
            let seg = (c[0] * c[0] + c[1] * c[1]).sqrt();
            let better = match best {
                None => true,
                Some((bs, bsigned, _, _)) => {
                    seg < bs - 1e-12 * size || (seg <= bs + 1e-12 * size && signed < bsigned)
                }
            };
            if signed < 0.0 && better {
                best = Some((seg, signed, ia, ib));
            }
        }
        if inside > 1e-7 * size {
            return me;
        }
        let Some((_, _, ia, ib)) = best else {
            // On the boundary (a knife edge): not a resting face; with no edge outside,
            // roll nowhere (its probability is dropped).
            return usize::MAX;
        };
        let empty = Vec::new();
        let fa = at_vertex.get(&ia).unwrap_or(&empty);
        let fb = at_vertex.get(&ib).unwrap_or(&empty);
        fa.iter()
            .copied()
            .filter(|k| *k != me && fb.contains(k))
            .max_by(|x, y| n.dot(faces[*x].normal).total_cmp(&n.dot(faces[*y].normal)))
            .unwrap_or(usize::MAX)
    }
}

/// The convex polygon (counter-clockwise) of labelled 2-D points: Andrew's monotone chain.
fn convex_polygon(mut pts: Vec<(u32, [f64; 2])>) -> Vec<(u32, [f64; 2])> {
    pts.sort_by(|a, b| a.1[0].total_cmp(&b.1[0]).then(a.1[1].total_cmp(&b.1[1])));
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<(u32, [f64; 2])> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(u32, [f64; 2])>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2].1, hull[hull.len() - 1].1, p.1) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The solid angle of triangle `a b c` seen from the origin (Van Oosterom and Strackee).
fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c)).abs();
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_has_six_equal_faces_and_the_octant_is_an_eighth_of_the_sphere() {
        let o = solid_angle(DVec3::X, DVec3::Y, DVec3::Z);
        assert!((o - std::f64::consts::PI / 2.0).abs() < 1e-12, "{o}");
        let pts: Vec<DVec3> = (0..8)
            .map(|i| {
                DVec3::new(
                    f64::from(i & 1),
                    f64::from((i >> 1) & 1),
                    f64::from((i >> 2) & 1),
                )
            })
            .collect();
        let r = resting_faces(&pts, DVec3::splat(0.5)).expect("cube");
        assert_eq!(r.len(), 6);
        for f in &r {
            assert!((f.probability - 1.0 / 6.0).abs() < 1e-6);
            assert!((f.rotation * f.normal + DVec3::Z).length() < 1e-9);
        }
    }
}

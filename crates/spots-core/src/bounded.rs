//! Counts bounded while parsing: a list or map of the scene format is refused as soon as it
//! holds one element more than its limit ([`crate::limits`]), before the rest of it is read.
//!
//! serde's own `Vec` reads every element first, so a 64 MiB scene of five million vertices
//! took seconds and gigabytes before validation counted them. The error names the field (its
//! JSON path, from `serde_path_to_error`), the limit and its name.

use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;
use std::path::PathBuf;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

use crate::limits;
use crate::scene::{Geometry, MeshCollision, Part};

/// A count limit of the scene format: its value, its name in [`crate::limits`], what it
/// counts (plural) and advice for the error.
pub(crate) trait Limit {
    const MAX: usize;
    const NAME: &'static str;
    const WHAT: &'static str;
    const HINT: &'static str = "";
}

macro_rules! limit {
    ($(#[$m:meta])* $t:ident, $max:expr, $name:literal, $what:literal $(, $hint:expr)?) => {
        $(#[$m])*
        pub(crate) struct $t;
        impl Limit for $t {
            const MAX: usize = $max;
            const NAME: &'static str = $name;
            const WHAT: &'static str = $what;
            $(const HINT: &'static str = $hint;)?
        }
    };
}

limit!(Objects, limits::MAX_OBJECTS, "MAX_OBJECTS", "objects");
limit!(
    /// Objects named by `candidates.on`.
    OnObjects,
    limits::MAX_OBJECTS,
    "MAX_OBJECTS",
    "object names"
);
limit!(Regions, limits::MAX_REGIONS, "MAX_REGIONS", "regions");
limit!(Parts, limits::MAX_PARTS, "MAX_PARTS", "parts");
limit!(
    Vertices,
    limits::MAX_MESH_VERTICES,
    "MAX_MESH_VERTICES",
    "vertices",
    MESH_HINT
);
limit!(
    Faces,
    limits::MAX_MESH_TRIANGLES,
    "MAX_MESH_TRIANGLES",
    "faces",
    MESH_HINT
);
limit!(Points, limits::MAX_CANDIDATES, "MAX_CANDIDATES", "points");
limit!(
    OrientationList,
    limits::MAX_CANDIDATES,
    "MAX_CANDIDATES",
    "orientations"
);
limit!(Yaws, limits::MAX_CANDIDATES, "MAX_CANDIDATES", "yaws");
limit!(
    PackageDirs,
    limits::MAX_PACKAGE_DIRS,
    "MAX_PACKAGE_DIRS",
    "folders"
);
limit!(
    JointPositions,
    limits::MAX_JOINT_POSITIONS,
    "MAX_JOINT_POSITIONS",
    "joints"
);
limit!(
    Attributes,
    limits::MAX_ATTRIBUTES,
    "MAX_ATTRIBUTES",
    "attributes"
);

/// The mesh limits' advice (as [`crate::geometry`]'s for mesh files, shorter: a parse error
/// is cut to about 300 characters).
const MESH_HINT: &str = "; simplify the mesh for collision first (trimesh's \
    simplify_quadric_decimation, Blender's Decimate, MeshLab's Quadric Edge Collapse), or \
    give its convex parts as a `compound`";

/// What every error of a list past its limit says (`load` tells them from other errors by it).
pub(crate) const LIMIT_MARK: &str = "(the limit, MAX_";

fn too_many<E: de::Error, L: Limit>() -> E {
    E::custom(format_args!(
        "more than {} {} {LIMIT_MARK}{}){}",
        L::MAX,
        L::WHAT,
        L::NAME.trim_start_matches("MAX_"),
        L::HINT
    ))
}

/// A list of at most `L::MAX` elements, refused while it is read.
pub(crate) struct Bounded<T, L>(pub Vec<T>, PhantomData<L>);

impl<'de, T: Deserialize<'de>, L: Limit> Deserialize<'de> for Bounded<T, L> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T, L>(PhantomData<fn() -> (T, L)>);
        impl<'de, T: Deserialize<'de>, L: Limit> Visitor<'de> for V<T, L> {
            type Value = Vec<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a sequence")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
                // As serde's own: no more than a small capacity up front, whatever the hint.
                let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1024));
                while let Some(x) = seq.next_element()? {
                    if out.len() == L::MAX {
                        return Err(too_many::<_, L>());
                    }
                    out.push(x);
                }
                Ok(out)
            }
        }
        d.deserialize_seq(V::<T, L>(PhantomData))
            .map(|v| Bounded(v, PhantomData))
    }
}

/// A map of at most `L::MAX` entries (duplicate keys counted each time), refused while it is
/// read.
pub(crate) struct BoundedMap<V, L>(pub BTreeMap<String, V>, PhantomData<L>);

impl<'de, T: Deserialize<'de>, L: Limit> Deserialize<'de> for BoundedMap<T, L> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T, L>(PhantomData<fn() -> (T, L)>);
        impl<'de, T: Deserialize<'de>, L: Limit> Visitor<'de> for V<T, L> {
            type Value = BTreeMap<String, T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Self::Value, A::Error> {
                let mut out = BTreeMap::new();
                let mut n = 0usize;
                while let Some((k, v)) = m.next_entry::<String, T>()? {
                    if n == L::MAX {
                        return Err(too_many::<_, L>());
                    }
                    n += 1;
                    out.insert(k, v);
                }
                Ok(out)
            }
        }
        d.deserialize_map(V::<T, L>(PhantomData))
            .map(|m| BoundedMap(m, PhantomData))
    }
}

/// `deserialize_with` for a bounded `Vec<T>`.
pub(crate) fn seq<'de, D, T, L>(d: D) -> Result<Vec<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
    L: Limit,
{
    Bounded::<T, L>::deserialize(d).map(|b| b.0)
}

/// `deserialize_with` for a bounded `Option<Vec<T>>` (`null` is `None`).
pub(crate) fn opt_seq<'de, D, T, L>(d: D) -> Result<Option<Vec<T>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
    L: Limit,
{
    Option::<Bounded<T, L>>::deserialize(d).map(|o| o.map(|b| b.0))
}

/// `deserialize_with` for a bounded `BTreeMap<String, T>`.
pub(crate) fn map<'de, D, T, L>(d: D) -> Result<BTreeMap<String, T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
    L: Limit,
{
    BoundedMap::<T, L>::deserialize(d).map(|b| b.0)
}

/// Every field of every [`Geometry`] variant, and the variants' tags.
const GEOMETRY_VARIANTS: [&str; 8] = [
    "box",
    "sphere",
    "cylinder",
    "capsule",
    "mesh",
    "compound",
    "urdf",
    "mjcf_body",
];

/// The fields of the variant `ty`.
fn geometry_fields(ty: &str) -> &'static [&'static str] {
    match ty {
        "box" => &["size"],
        "sphere" => &["radius"],
        "cylinder" | "capsule" => &["radius", "length"],
        "mesh" => &["file", "vertices", "faces", "scale", "collision"],
        "compound" => &["parts"],
        "urdf" => &["file", "package_dirs", "joint_positions"],
        _ => &["body"],
    }
}

/// The values of a geometry object, each read as its key comes (no buffering).
#[derive(Default)]
struct GeometryFields {
    ty: Option<String>,
    size: Option<[f64; 3]>,
    radius: Option<f64>,
    length: Option<f64>,
    file: Option<Option<PathBuf>>,
    vertices: Option<Option<Vec<[f64; 3]>>>,
    faces: Option<Option<Vec<[u32; 3]>>>,
    scale: Option<[f64; 3]>,
    collision: Option<MeshCollision>,
    parts: Option<Vec<Part>>,
    package_dirs: Option<Vec<PathBuf>>,
    joint_positions: Option<BTreeMap<String, f64>>,
    body: Option<String>,
    /// The first key that is no field of any variant.
    unknown: Option<String>,
}

/// Stores `v` in `slot`, refusing a second value for the same field.
fn once<T, E: de::Error>(slot: &mut Option<T>, v: T, field: &'static str) -> Result<(), E> {
    if slot.is_some() {
        return Err(E::duplicate_field(field));
    }
    *slot = Some(v);
    Ok(())
}

impl<'de> Deserialize<'de> for Geometry {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Geometry;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a geometry object with a `type`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Geometry, A::Error> {
                let mut g = GeometryFields::default();
                while let Some(k) = m.next_key::<String>()? {
                    match k.as_str() {
                        "type" => once(&mut g.ty, m.next_value()?, "type")?,
                        "size" => once(&mut g.size, m.next_value()?, "size")?,
                        "radius" => once(&mut g.radius, m.next_value()?, "radius")?,
                        "length" => once(&mut g.length, m.next_value()?, "length")?,
                        "file" => once(&mut g.file, m.next_value()?, "file")?,
                        "vertices" => once(
                            &mut g.vertices,
                            m.next_value::<Option<Bounded<_, Vertices>>>()?.map(|b| b.0),
                            "vertices",
                        )?,
                        "faces" => once(
                            &mut g.faces,
                            m.next_value::<Option<Bounded<_, Faces>>>()?.map(|b| b.0),
                            "faces",
                        )?,
                        "scale" => once(&mut g.scale, m.next_value()?, "scale")?,
                        "collision" => once(&mut g.collision, m.next_value()?, "collision")?,
                        "parts" => once(
                            &mut g.parts,
                            m.next_value::<Bounded<_, Parts>>()?.0,
                            "parts",
                        )?,
                        "package_dirs" => once(
                            &mut g.package_dirs,
                            m.next_value::<Bounded<_, PackageDirs>>()?.0,
                            "package_dirs",
                        )?,
                        "joint_positions" => once(
                            &mut g.joint_positions,
                            m.next_value::<BoundedMap<_, JointPositions>>()?.0,
                            "joint_positions",
                        )?,
                        "body" => once(&mut g.body, m.next_value()?, "body")?,
                        _ => {
                            m.next_value::<de::IgnoredAny>()?;
                            if g.unknown.is_none() {
                                g.unknown = Some(k);
                            }
                        }
                    }
                }
                g.finish()
            }
        }
        d.deserialize_map(V)
    }
}

impl GeometryFields {
    /// The variant `type` names, refusing fields of other variants and missing ones.
    fn finish<E: de::Error>(self) -> Result<Geometry, E> {
        let Some(ty) = self.ty.as_deref() else {
            return Err(E::missing_field("type"));
        };
        if !GEOMETRY_VARIANTS.contains(&ty) {
            return Err(E::unknown_variant(ty, &GEOMETRY_VARIANTS));
        }
        let fields = geometry_fields(ty);
        let given = [
            ("size", self.size.is_some()),
            ("radius", self.radius.is_some()),
            ("length", self.length.is_some()),
            ("file", self.file.is_some()),
            ("vertices", self.vertices.is_some()),
            ("faces", self.faces.is_some()),
            ("scale", self.scale.is_some()),
            ("collision", self.collision.is_some()),
            ("parts", self.parts.is_some()),
            ("package_dirs", self.package_dirs.is_some()),
            ("joint_positions", self.joint_positions.is_some()),
            ("body", self.body.is_some()),
        ];
        if let Some(k) = &self.unknown {
            return Err(E::unknown_field(k, fields));
        }
        if let Some((k, _)) = given.iter().find(|(k, on)| *on && !fields.contains(k)) {
            return Err(E::unknown_field(k, fields));
        }
        let need = |v: Option<f64>, f: &'static str| v.ok_or_else(|| E::missing_field(f));
        Ok(match ty {
            "box" => Geometry::Box {
                size: self.size.ok_or_else(|| E::missing_field("size"))?,
            },
            "sphere" => Geometry::Sphere {
                radius: need(self.radius, "radius")?,
            },
            "cylinder" => Geometry::Cylinder {
                radius: need(self.radius, "radius")?,
                length: need(self.length, "length")?,
            },
            "capsule" => Geometry::Capsule {
                radius: need(self.radius, "radius")?,
                length: need(self.length, "length")?,
            },
            "mesh" => Geometry::Mesh {
                file: self.file.flatten(),
                vertices: self.vertices.flatten(),
                faces: self.faces.flatten(),
                scale: self.scale.unwrap_or_else(crate::scene::unit_scale),
                collision: self.collision.unwrap_or_default(),
            },
            "compound" => Geometry::Compound {
                parts: self.parts.ok_or_else(|| E::missing_field("parts"))?,
            },
            "urdf" => Geometry::Urdf {
                file: self
                    .file
                    .flatten()
                    .ok_or_else(|| E::missing_field("file"))?,
                package_dirs: self.package_dirs.unwrap_or_default(),
                joint_positions: self.joint_positions.unwrap_or_default(),
            },
            _ => Geometry::MjcfBody {
                body: self.body.ok_or_else(|| E::missing_field("body"))?,
            },
        })
    }
}

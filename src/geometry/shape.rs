//! Collision bodies: convex parts rigidly attached to one frame, built from a URDF link's
//! `<collision>` elements or declared as obstacles.

use super::mesh;
use crate::robot::{Geometry, RobotModel};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::shape::SharedShape;
use std::fmt;
use std::path::{Path, PathBuf};

/// Why a collision body could not be built.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// A size is not positive and finite.
    #[error("{what}: {quantity} must be positive and finite, got {value}")]
    BadSize {
        /// The shape concerned.
        what: String,
        /// Radius, length, side...
        quantity: &'static str,
        /// The value given.
        value: f64,
    },
    /// A mesh file was not found.
    #[error("{what}: mesh '{filename}' not found (tried {tried}); pass the folder holding the package (for `package://NAME/...`, the folder containing NAME) with `--package-path DIR` or ROS_PACKAGE_PATH")]
    MeshNotFound {
        /// The link or obstacle concerned.
        what: String,
        /// The file name as written.
        filename: String,
        /// The paths tried, comma-separated.
        tried: String,
    },
    /// A mesh file is not STL, OBJ or COLLADA.
    #[error("mesh '{file}': only STL, OBJ and DAE (COLLADA) meshes are read")]
    MeshFormat {
        /// The file.
        file: String,
    },
    /// A mesh file could not be read or parsed.
    #[error("cannot read mesh '{file}': {source}")]
    MeshRead {
        /// The file.
        file: String,
        /// The I/O or parse error.
        #[source]
        source: std::io::Error,
    },
    /// A mesh's vertices span no volume (fewer than 4 points, or all in a plane).
    #[error("mesh '{file}' has no volume: its convex hull is degenerate")]
    DegenerateMesh {
        /// The file.
        file: String,
    },
}

/// What a part is, for descriptions and for the pairs no query supports (plane–plane).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeKind {
    /// A sphere.
    Sphere,
    /// A box.
    Box,
    /// A cylinder (axis z of its frame).
    Cylinder,
    /// A capsule (axis z of its frame).
    Capsule,
    /// A half-space below the xy plane of its frame (outward normal +z).
    Plane,
    /// The convex hull of a mesh.
    ConvexMesh,
    /// A mesh decomposed into convex parts (V-HACD).
    DecomposedMesh,
}

/// One convex part of a [`Body`]: a shape at a fixed pose in the body's frame.
#[derive(Clone)]
pub struct Part {
    /// Pose of the shape in the body frame.
    pub origin: Isometry3<f64>,
    /// What the shape is.
    pub kind: ShapeKind,
    pub(crate) shape: SharedShape,
    /// `origin` converted once.
    pub(crate) pose: Pose,
}

impl fmt::Debug for Part {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Part")
            .field("kind", &self.kind)
            .field("origin", &self.origin)
            .finish()
    }
}

/// Converts a nalgebra pose to parry's.
pub(crate) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    let t = iso.translation.vector;
    Pose::from_parts(
        Vector::new(t.x, t.y, t.z),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// Converts a parry vector to nalgebra.
pub(crate) fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn positive(what: &str, quantity: &'static str, value: f64) -> Result<f64, GeometryError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(GeometryError::BadSize {
            what: what.to_string(),
            quantity,
            value,
        })
    }
}

impl Part {
    fn new(origin: Isometry3<f64>, kind: ShapeKind, shape: SharedShape) -> Part {
        Part {
            pose: to_pose(&origin),
            origin,
            kind,
            shape,
        }
    }

    /// A sphere of `radius` centred on `origin`.
    pub fn sphere(origin: Isometry3<f64>, radius: f64) -> Result<Part, GeometryError> {
        let r = positive("sphere", "radius", radius)?;
        Ok(Part::new(origin, ShapeKind::Sphere, SharedShape::ball(r)))
    }

    /// A box of side lengths `size` centred on `origin`.
    pub fn cuboid(origin: Isometry3<f64>, size: Vector3<f64>) -> Result<Part, GeometryError> {
        let x = positive("box", "side length", size.x)?;
        let y = positive("box", "side length", size.y)?;
        let z = positive("box", "side length", size.z)?;
        Ok(Part::new(
            origin,
            ShapeKind::Box,
            SharedShape::cuboid(x / 2.0, y / 2.0, z / 2.0),
        ))
    }

    /// A cylinder of `radius` and `length` along z, centred on `origin` (URDF convention).
    pub fn cylinder(
        origin: Isometry3<f64>,
        radius: f64,
        length: f64,
    ) -> Result<Part, GeometryError> {
        let r = positive("cylinder", "radius", radius)?;
        let l = positive("cylinder", "length", length)?;
        // parry's cylinder is along y: turn +y onto +z.
        let y_to_z =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let mut part = Part::new(
            origin,
            ShapeKind::Cylinder,
            SharedShape::cylinder(l / 2.0, r),
        );
        part.pose = to_pose(&(origin * Isometry3::from_parts(Translation3::identity(), y_to_z)));
        Ok(part)
    }

    /// A capsule of `radius` whose cylindrical part of `length` lies along z, centred on
    /// `origin`.
    pub fn capsule(
        origin: Isometry3<f64>,
        radius: f64,
        length: f64,
    ) -> Result<Part, GeometryError> {
        let r = positive("capsule", "radius", radius)?;
        if !(length.is_finite() && length >= 0.0) {
            return Err(GeometryError::BadSize {
                what: "capsule".into(),
                quantity: "length",
                value: length,
            });
        }
        Ok(Part::new(
            origin,
            ShapeKind::Capsule,
            SharedShape::capsule_z(length / 2.0, r),
        ))
    }

    /// The half-space below the xy plane of `origin` (outward normal: its z axis).
    pub fn plane(origin: Isometry3<f64>) -> Part {
        Part::new(
            origin,
            ShapeKind::Plane,
            SharedShape::halfspace(Vector::new(0.0, 0.0, 1.0)),
        )
    }

    /// The convex hull of `points` (in the frame of `origin`), read from `file`.
    pub fn convex_hull(
        origin: Isometry3<f64>,
        points: &[Vector3<f64>],
        file: &str,
    ) -> Result<Part, GeometryError> {
        let pts: Vec<Vector> = points.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
        let shape = (pts.len() >= 4)
            .then(|| SharedShape::convex_hull(&pts))
            .flatten()
            .ok_or_else(|| GeometryError::DegenerateMesh {
                file: file.to_string(),
            })?;
        Ok(Part::new(origin, ShapeKind::ConvexMesh, shape))
    }

    /// The convex parts of the (possibly concave) mesh `points`, `triangles` (in the frame of
    /// `origin`), found by parry's V-HACD with its default parameters: closer to the surface
    /// of a concave mesh than its hull, at the cost of one query per part.
    pub fn convex_decomposition(
        origin: Isometry3<f64>,
        points: &[Vector3<f64>],
        triangles: &[[u32; 3]],
        file: &str,
    ) -> Result<Part, GeometryError> {
        let pts: Vec<Vector> = points.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
        let degenerate = || GeometryError::DegenerateMesh {
            file: file.to_string(),
        };
        if pts.len() < 4 || triangles.is_empty() {
            return Err(degenerate());
        }
        if triangles.iter().flatten().any(|&i| i as usize >= pts.len()) {
            return Err(degenerate());
        }
        let shape = SharedShape::convex_decomposition(&pts, triangles);
        if shape.as_compound().is_some_and(|c| c.shapes().is_empty()) {
            return Err(degenerate());
        }
        Ok(Part::new(origin, ShapeKind::DecomposedMesh, shape))
    }

    /// A radius that bounds the part around its centre (infinite for a plane), and that
    /// centre in the body frame.
    pub(crate) fn bounding_sphere(&self) -> (Vector3<f64>, f64) {
        if self.kind == ShapeKind::Plane {
            return (self.origin.translation.vector, f64::INFINITY);
        }
        let bs = self.shape.compute_bounding_sphere(&self.pose);
        (to_na(bs.center), bs.radius)
    }
}

/// Convex parts rigidly attached to one frame: a robot link's collision geometry, or an
/// obstacle.
#[derive(Clone, Debug)]
pub struct Body {
    /// The link's or obstacle's name, for diagnostics.
    pub name: String,
    /// The parts (at least one).
    pub parts: Vec<Part>,
    /// Centre (body frame) and radius of a sphere holding every part (the broad phase).
    pub(crate) bound: (Vector3<f64>, f64),
}

impl Body {
    /// A body of the given parts.
    pub fn new(name: impl Into<String>, parts: Vec<Part>) -> Body {
        let spheres: Vec<(Vector3<f64>, f64)> = parts.iter().map(Part::bounding_sphere).collect();
        let bound = match spheres.as_slice() {
            [] => (Vector3::zeros(), 0.0),
            [one] => *one,
            many => {
                let centre = many.iter().map(|s| s.0).sum::<Vector3<f64>>() / many.len() as f64;
                let radius = many
                    .iter()
                    .map(|(c, r)| (c - centre).norm() + r)
                    .fold(0.0, f64::max);
                (centre, radius)
            }
        };
        Body {
            name: name.into(),
            parts,
            bound,
        }
    }

    /// The collision geometry of link `link` of `model`, in the link frame. Meshes are
    /// resolved against `base_dir` (the URDF's folder) and `search` (see [`mesh::resolve`])
    /// and used as convex hulls. A link without `<collision>` gives a body without parts.
    pub fn from_link(
        model: &RobotModel,
        link: usize,
        base_dir: Option<&Path>,
        search: &[PathBuf],
    ) -> Result<Body, GeometryError> {
        Body::from_link_meshes(model, link, base_dir, search, false)
    }

    /// [`from_link`](Self::from_link), with the link's meshes split into convex parts
    /// (V-HACD) when `decompose` is set, for a concave link (a gripper's fingers, a tray).
    pub fn from_link_meshes(
        model: &RobotModel,
        link: usize,
        base_dir: Option<&Path>,
        search: &[PathBuf],
        decompose: bool,
    ) -> Result<Body, GeometryError> {
        Body::from_link_sources(model, link, decompose, &|filename| {
            mesh::resolve(filename, base_dir, search)
                .map(mesh::MeshSource::File)
                .map_err(|tried| mesh::tried_list(&tried))
        })
    }

    /// [`from_link_meshes`](Self::from_link_meshes) with each mesh found by `locate`, given
    /// the file name the URDF writes: the mesh, or the candidates it tried, in words.
    pub(crate) fn from_link_sources(
        model: &RobotModel,
        link: usize,
        decompose: bool,
        locate: &dyn Fn(&str) -> Result<mesh::MeshSource, String>,
    ) -> Result<Body, GeometryError> {
        let l = &model.links()[link];
        let what = format!("link '{}'", l.name);
        let mut parts = Vec::with_capacity(l.collisions.len());
        for c in &l.collisions {
            let part = match &c.geometry {
                Geometry::Sphere { radius } => Part::sphere(c.origin, *radius),
                Geometry::Box { size } => Part::cuboid(c.origin, *size),
                Geometry::Cylinder { radius, length } => Part::cylinder(c.origin, *radius, *length),
                Geometry::Capsule { radius, length } => Part::capsule(c.origin, *radius, *length),
                Geometry::Mesh { filename, scale } => {
                    let file = locate(filename).map_err(|tried| GeometryError::MeshNotFound {
                        what: what.clone(),
                        filename: filename.clone(),
                        tried,
                    })?;
                    let shown = file.shown();
                    let (points, triangles) = mesh::load_source_triangles(&file, *scale)?;
                    if decompose {
                        Part::convex_decomposition(c.origin, &points, &triangles, &shown)
                    } else {
                        Part::convex_hull(c.origin, &points, &shown)
                    }
                }
            }
            .map_err(|e| match e {
                GeometryError::BadSize {
                    quantity, value, ..
                } => GeometryError::BadSize {
                    what: what.clone(),
                    quantity,
                    value,
                },
                other => other,
            })?;
            parts.push(part);
        }
        Ok(Body::new(l.name.clone(), parts))
    }

    /// True when the body has a part.
    pub fn has_geometry(&self) -> bool {
        !self.parts.is_empty()
    }

    /// True when some part is a plane (an unbounded half-space).
    pub(crate) fn is_unbounded(&self) -> bool {
        self.parts.iter().any(|p| p.kind == ShapeKind::Plane)
    }
}

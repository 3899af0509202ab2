//! Mesh files: `package://` resolution and loading (STL, OBJ, COLLADA through mesh-loader).

use super::shape::GeometryError;
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// The folders of the ROS-style `ROS_PACKAGE_PATH` (colon-separated), in order.
pub fn ros_package_path() -> Vec<PathBuf> {
    std::env::var_os("ROS_PACKAGE_PATH")
        .map(|v| {
            std::env::split_paths(&v)
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        })
        .unwrap_or_default()
}

/// Finds a mesh file: `package://NAME/rest` as `DIR/NAME/rest` or `DIR/rest` for each folder
/// of `search`, `file://` and absolute paths as they are, relative paths beside `base_dir`
/// (the URDF's or the task's folder) and then in `search`. On failure, the candidates tried.
/// The MuJoCo export resolves its meshes with it too.
pub fn resolve(
    filename: &str,
    base_dir: Option<&Path>,
    search: &[PathBuf],
) -> Result<PathBuf, Vec<PathBuf>> {
    let mut candidates = Vec::new();
    if let Some(rest) = filename.strip_prefix("package://") {
        let without_package = rest.split_once('/').map(|(_, r)| r).unwrap_or(rest);
        for dir in search {
            candidates.push(dir.join(rest));
            candidates.push(dir.join(without_package));
        }
    } else {
        let plain = filename.strip_prefix("file://").unwrap_or(filename);
        let path = Path::new(plain);
        if path.is_absolute() {
            candidates.push(path.to_path_buf());
        } else {
            if let Some(dir) = base_dir {
                candidates.push(dir.join(path));
            }
            for dir in search {
                candidates.push(dir.join(path));
            }
        }
    }
    match candidates.iter().find(|c| c.is_file()) {
        Some(found) => Ok(found.clone()),
        None => Err(candidates),
    }
}

/// The candidates [`resolve`] tried, for an error message.
pub(crate) fn tried_list(tried: &[PathBuf]) -> String {
    tried
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every vertex of the mesh file at `path` (all its meshes), scaled per axis.
pub fn load_vertices(
    path: &Path,
    scale: Option<Vector3<f64>>,
) -> Result<Vec<Vector3<f64>>, GeometryError> {
    load_triangles(path, scale).map(|(v, _)| v)
}

/// Vertices and triangles (indices into the vertices) of a mesh.
pub(crate) type Triangles = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// Where a mesh's contents come from: a file, or bytes in memory (a host program that ships
/// its own meshes, see `lang::MemoryResources`).
#[derive(Clone, Debug)]
pub enum MeshSource {
    /// A file on disk.
    File(PathBuf),
    /// The file's bytes; `name` (the name errors give it) ends in the format's extension.
    Bytes {
        /// The name, as written where the mesh is named.
        name: String,
        /// The file's contents.
        bytes: std::sync::Arc<[u8]>,
    },
}

impl MeshSource {
    /// The name errors and parts give the mesh: the file's path, or the name in memory.
    pub fn shown(&self) -> String {
        match self {
            MeshSource::File(path) => path.display().to_string(),
            MeshSource::Bytes { name, .. } => name.clone(),
        }
    }
}

/// The vertices (scaled per axis) and triangles of the mesh file at `path`, its meshes merged.
pub fn load_triangles(
    path: &Path,
    scale: Option<Vector3<f64>>,
) -> Result<Triangles, GeometryError> {
    load_source_triangles(&MeshSource::File(path.to_path_buf()), scale)
}

/// [`load_triangles`] of a mesh from a file or from memory.
pub(crate) fn load_source_triangles(
    source: &MeshSource,
    scale: Option<Vector3<f64>>,
) -> Result<Triangles, GeometryError> {
    let file = source.shown();
    let lower = file.to_ascii_lowercase();
    if !(lower.ends_with(".stl") || lower.ends_with(".obj") || lower.ends_with(".dae")) {
        return Err(GeometryError::MeshFormat { file });
    }
    let loader = mesh_loader::Loader::default();
    let scene = match source {
        MeshSource::File(path) => loader.load(path),
        MeshSource::Bytes { name, bytes } => loader.load_from_slice(bytes, name),
    }
    .map_err(|source| GeometryError::MeshRead { file, source })?;
    let s = scale.unwrap_or(Vector3::new(1.0, 1.0, 1.0));
    let (mut points, mut triangles) = (Vec::new(), Vec::new());
    for m in &scene.meshes {
        let offset = points.len() as u32;
        points.extend(m.vertices.iter().map(|v| {
            Vector3::new(
                f64::from(v[0]) * s.x,
                f64::from(v[1]) * s.y,
                f64::from(v[2]) * s.z,
            )
        }));
        triangles.extend(
            m.faces
                .iter()
                .map(|f| [f[0] + offset, f[1] + offset, f[2] + offset]),
        );
    }
    Ok((points, triangles))
}

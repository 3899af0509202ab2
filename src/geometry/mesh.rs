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
pub fn tried_list(tried: &[PathBuf]) -> String {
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
pub type Triangles = (Vec<Vector3<f64>>, Vec<[u32; 3]>);

/// The vertices (scaled per axis) and triangles of the mesh file at `path`, its meshes merged.
pub fn load_triangles(
    path: &Path,
    scale: Option<Vector3<f64>>,
) -> Result<Triangles, GeometryError> {
    let lower = path.to_string_lossy().to_ascii_lowercase();
    if !(lower.ends_with(".stl") || lower.ends_with(".obj") || lower.ends_with(".dae")) {
        return Err(GeometryError::MeshFormat {
            file: path.display().to_string(),
        });
    }
    let scene = mesh_loader::Loader::default()
        .load(path)
        .map_err(|source| GeometryError::MeshRead {
            file: path.display().to_string(),
            source,
        })?;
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

//! Where the files a task refers to come from. The checker asks a [`Resources`] for each
//! file it needs and never opens one itself: the URDFs (`urdf("...")`), the learned models
//! (`model("...")`), the spline tables (`spline("....csv", s)`), the SRDFs
//! (`self_distances(arm, d, "....srdf")`) and the collision meshes (`mesh("...", pose)`, and
//! those of the URDFs' `<collision>` elements). [`FileResources`] reads them relative to the
//! task file's folder (meshes of a URDF relative to the URDF's, `package://` through a package
//! path); [`MemoryResources`] serves them from memory (tests, or a host program that ships its
//! own files).

use crate::geometry::mesh::{self, MeshSource};
use crate::lfd::model::LearnedModel;
use crate::lfd::LfdError;
use crate::robot::{RobotModel, UrdfError};
use crate::support::input_file::{read_text, FileKind};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A text file the checker reads besides URDFs, which sets how it is read (its size limit).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataFile {
    /// The CSV table of a `spline(...)`.
    SplineTable,
    /// The SRDF of a `self_distances(...)`.
    Srdf,
}

impl DataFile {
    fn kind(self) -> FileKind {
        match self {
            DataFile::SplineTable => FileKind::Csv,
            DataFile::Srdf => FileKind::Xml,
        }
    }
}

/// The files a task refers to, by the path written in the task (or, for a URDF's meshes, in
/// the URDF).
pub trait Resources {
    /// The URDF written `path` in the task, loaded and validated.
    fn robot(&self, path: &str) -> Result<RobotModel, UrdfError>;
    /// The learned model written `path` in the task.
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, LfdError>;
    /// The text of the data file written `path` in the task.
    fn text(&self, path: &str, kind: DataFile) -> std::io::Result<String>;
    /// The collision mesh `filename`, as written in the task (`urdf` is `None`) or in the
    /// `<collision>` of the URDF written `urdf` in the task; on failure, the candidates tried,
    /// in words.
    fn mesh(&self, filename: &str, urdf: Option<&str>) -> Result<MeshSource, String>;
    /// The name a resource's own errors give `path` (its full file name, say), so that
    /// diagnostics, which already name the path, can leave it out.
    fn source_name(&self, path: &str) -> String {
        path.to_string()
    }
    /// How paths are resolved, for the note of a diagnostic about a missing resource.
    fn path_note(&self) -> String;
}

/// Files relative to a folder (the task file's, for [`super::load_task`]).
#[derive(Clone, Debug)]
pub struct FileResources {
    base_dir: PathBuf,
    package_path: Vec<PathBuf>,
}

impl FileResources {
    /// Resolves relative paths against `base_dir`.
    pub fn new(base_dir: &Path) -> Self {
        FileResources {
            base_dir: base_dir.to_path_buf(),
            package_path: Vec::new(),
        }
    }

    /// Searches `dirs` for `package://` meshes, before ROS_PACKAGE_PATH's folders.
    pub fn with_package_path(mut self, dirs: &[PathBuf]) -> Self {
        self.package_path = dirs.to_vec();
        self
    }

    /// The folders searched for `package://` meshes: the given ones, then ROS_PACKAGE_PATH's.
    fn package_path(&self) -> Vec<PathBuf> {
        let mut dirs = self.package_path.clone();
        dirs.extend(mesh::ros_package_path());
        dirs
    }
}

impl Resources for FileResources {
    fn robot(&self, path: &str) -> Result<RobotModel, UrdfError> {
        RobotModel::from_file(self.base_dir.join(path))
    }
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, LfdError> {
        LearnedModel::load(&self.base_dir.join(path)).map(Arc::new)
    }
    fn text(&self, path: &str, kind: DataFile) -> std::io::Result<String> {
        read_text(kind.kind(), self.base_dir.join(path))
    }
    fn mesh(&self, filename: &str, urdf: Option<&str>) -> Result<MeshSource, String> {
        let search = self.package_path();
        match urdf {
            // Relative to the URDF's folder, then in the package path.
            Some(urdf) => {
                let urdf = self.base_dir.join(urdf);
                mesh::resolve(filename, urdf.parent(), &search)
                    .map_err(|tried| mesh::tried_list(&tried))
            }
            // Relative to the task's folder, then in the package path.
            None => mesh::resolve(&self.source_name(filename), None, &[])
                .or_else(|_| mesh::resolve(filename, None, &search))
                .map_err(|tried| {
                    std::iter::once(format!("{filename} in the task's folder"))
                        .chain(tried.iter().map(|p| p.display().to_string()))
                        .collect::<Vec<_>>()
                        .join(", ")
                }),
        }
        .map(MeshSource::File)
    }
    fn source_name(&self, path: &str) -> String {
        self.base_dir.join(path).display().to_string()
    }
    fn path_note(&self) -> String {
        // A task named without a folder has an empty parent: show where that is.
        let shown = if self.base_dir.as_os_str().is_empty() {
            std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
        } else {
            self.base_dir.clone()
        };
        format!(
            "paths are relative to the task file's folder ({})",
            shown.display()
        )
    }
}

/// URDF texts, learned models, data files and meshes held in memory, by the path written in
/// the task (a mesh by the file name written in the task or the URDF, `package://` and all).
#[derive(Clone, Debug, Default)]
pub struct MemoryResources {
    robots: HashMap<String, String>,
    models: HashMap<String, Arc<LearnedModel>>,
    texts: HashMap<String, String>,
    meshes: HashMap<String, Arc<[u8]>>,
}

impl MemoryResources {
    /// No resources.
    pub fn new() -> Self {
        Self::default()
    }
    /// Serves `urdf` (URDF text) as `path`.
    pub fn with_robot(mut self, path: &str, urdf: &str) -> Self {
        self.robots.insert(path.to_string(), urdf.to_string());
        self
    }
    /// Serves `model` as `path`.
    pub fn with_model(mut self, path: &str, model: Arc<LearnedModel>) -> Self {
        self.models.insert(path.to_string(), model);
        self
    }
    /// Serves `text` as the data file `path` (a spline's CSV table, an SRDF).
    pub fn with_text(mut self, path: &str, text: &str) -> Self {
        self.texts.insert(path.to_string(), text.to_string());
        self
    }
    /// Serves `bytes` (an STL, OBJ or COLLADA file) as the mesh `filename`, written so in the
    /// task's `mesh(...)` or in a URDF's `<mesh filename="...">`.
    pub fn with_mesh(mut self, filename: &str, bytes: &[u8]) -> Self {
        self.meshes.insert(filename.to_string(), Arc::from(bytes));
        self
    }
}

fn not_found() -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::NotFound, "no such resource in memory")
}

impl Resources for MemoryResources {
    fn robot(&self, path: &str) -> Result<RobotModel, UrdfError> {
        let text = self.robots.get(path).ok_or_else(|| UrdfError::Io {
            file: path.to_string(),
            source: not_found(),
        })?;
        RobotModel::from_str(text, path)
    }
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, LfdError> {
        self.models.get(path).cloned().ok_or_else(|| LfdError::Io {
            file: path.to_string(),
            source: not_found(),
        })
    }
    fn text(&self, path: &str, _kind: DataFile) -> std::io::Result<String> {
        self.texts.get(path).cloned().ok_or_else(not_found)
    }
    fn mesh(&self, filename: &str, _urdf: Option<&str>) -> Result<MeshSource, String> {
        match self.meshes.get(filename) {
            Some(bytes) => Ok(MeshSource::Bytes {
                name: filename.to_string(),
                bytes: bytes.clone(),
            }),
            None => {
                let mut names: Vec<&str> = self.meshes.keys().map(String::as_str).collect();
                names.sort_unstable();
                Err(if names.is_empty() {
                    "the meshes in memory, which are none".to_string()
                } else {
                    format!("the meshes in memory: {}", names.join(", "))
                })
            }
        }
    }
    fn path_note(&self) -> String {
        let mut names: Vec<&str> = self
            .robots
            .keys()
            .chain(self.models.keys())
            .chain(self.texts.keys())
            .chain(self.meshes.keys())
            .map(String::as_str)
            .collect();
        names.sort_unstable();
        if names.is_empty() {
            "no resources are given in memory".into()
        } else {
            format!("the resources in memory are: {}", names.join(", "))
        }
    }
}

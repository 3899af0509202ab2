//! Where a task's robots and learned models come from. The checker asks a [`Resources`] for
//! each `urdf("...")` and `model("...")` path and never opens files itself: [`FileResources`]
//! reads them relative to the task file's folder, [`MemoryResources`] serves text and models
//! held in memory (tests, or a host program that ships its own files).

use crate::lfd::model::LearnedModel;
use crate::lfd::LfdError;
use crate::robot::{RobotModel, UrdfError};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The robots and learned models a task refers to, by the path written in the task.
pub trait Resources {
    /// The URDF written `path` in the task, loaded and validated.
    fn robot(&self, path: &str) -> Result<RobotModel, UrdfError>;
    /// The learned model written `path` in the task.
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, LfdError>;
    /// The name a resource's own errors give `path` (its full file name, say), so that
    /// diagnostics, which already name the path, can leave it out.
    fn source_name(&self, path: &str) -> String {
        path.to_string()
    }
    /// How paths are resolved, for the note of a diagnostic about a missing resource.
    fn path_note(&self) -> String;
    /// Folders searched for `package://` collision meshes: ROS_PACKAGE_PATH's by default.
    fn package_path(&self) -> Vec<PathBuf> {
        crate::geometry::mesh::ros_package_path()
    }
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
}

impl Resources for FileResources {
    fn robot(&self, path: &str) -> Result<RobotModel, UrdfError> {
        RobotModel::from_file(self.base_dir.join(path))
    }
    fn model(&self, path: &str) -> Result<Arc<LearnedModel>, LfdError> {
        LearnedModel::load(&self.base_dir.join(path)).map(Arc::new)
    }
    fn source_name(&self, path: &str) -> String {
        self.base_dir.join(path).display().to_string()
    }
    fn package_path(&self) -> Vec<PathBuf> {
        let mut dirs = self.package_path.clone();
        dirs.extend(crate::geometry::mesh::ros_package_path());
        dirs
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

/// URDF texts and learned models held in memory, by path.
#[derive(Clone, Debug, Default)]
pub struct MemoryResources {
    robots: HashMap<String, String>,
    models: HashMap<String, Arc<LearnedModel>>,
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
    fn path_note(&self) -> String {
        let mut names: Vec<&str> = self
            .robots
            .keys()
            .chain(self.models.keys())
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

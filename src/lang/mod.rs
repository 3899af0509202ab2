//! The `.task` language: grammar (grammar/task.pest), syntax tree, parser, checker and
//! elaboration into the engine's [`crate::task::Task`], and diagnostics.
//!
//! The entry point is [`load_task`]; [`load_source`] does the same for text in memory and
//! [`load_source_with`] takes the robots and models from a [`Resources`] (files or memory).

pub mod ast;
mod check;
pub mod diagnostic;
pub mod format;
pub mod parser;
mod resources;
pub mod service;

pub use crate::robot::RobotModel;
pub use crate::task::builder::builtins::builtins_markdown;
pub use crate::task::builder::TaskRobot;
pub use diagnostic::{Code, Diagnostic, Diagnostics, Severity};
pub use resources::{DataFile, FileResources, MemoryResources, Resources};

use crate::expr::{InputId, VarId};
use crate::task::builder::BuiltTask;
use crate::task::Task;
use std::path::{Path, PathBuf};

/// A checked task, ready for the controller, with the names of its pieces.
#[derive(Debug)]
pub struct LoadedTask {
    /// The elaborated task.
    pub task: Task,
    /// The task file.
    pub path: PathBuf,
    /// The URDF model if the task declares exactly one robot (see [`LoadedTask::robots`]
    /// for its base pose, and for tasks with several).
    pub robot: Option<RobotModel>,
    /// Every robot, in declaration order.
    pub robots: Vec<TaskRobot>,
    /// Robot joint variables: each robot's in URDF column order, the robots in declaration
    /// order. Named `robot.joint` when the task has several robots, else by the URDF.
    pub joints: Vec<(String, VarId)>,
    /// Feature variables (array elements as `name[i]`), in declaration order.
    pub features: Vec<(String, VarId)>,
    /// Input channels, in declaration order.
    pub inputs: Vec<(String, InputId)>,
    /// Parameters with their values after `--set` overrides.
    pub params: Vec<(String, f64)>,
    /// Optional default duration (s) declared with `duration`.
    pub duration: Option<f64>,
    /// The built-in arm's compliant environment, if the task declares one (`environment`).
    pub environment: Option<crate::task::environment::Environment>,
    /// Remarks that do not refuse the task (severity [`Severity::Warning`]), e.g. URDF joints
    /// without a velocity limit, each at the declaration it concerns.
    pub warnings: Vec<Diagnostic>,
    /// The task's text, for rendering [`LoadedTask::warnings`] where they are.
    pub source: String,
}

impl LoadedTask {
    /// The task `built` (by a [`crate::task::builder::TaskBuilder`]) as loaded from `path`
    /// with text `source` and remarks `warnings`; a task built in code has no text and names
    /// itself by `path`, its builder's remarks its warnings.
    pub(crate) fn from_built(
        built: BuiltTask,
        path: impl Into<PathBuf>,
        source: &str,
        warnings: Vec<Diagnostic>,
    ) -> LoadedTask {
        LoadedTask {
            task: built.task,
            path: path.into(),
            robot: built.robot,
            robots: built.robots,
            joints: built.joints,
            features: built.features,
            inputs: built.inputs,
            params: built.params,
            duration: built.duration,
            environment: built.environment,
            warnings,
            source: source.to_string(),
        }
    }

    /// A task built in code, named `name` in messages, with its builder's remarks as
    /// warnings.
    pub fn from_code(built: BuiltTask, name: impl Into<PathBuf>) -> LoadedTask {
        let warnings = built
            .warnings
            .iter()
            .map(|w| Diagnostic::warning(Code::BadValue, w.clone(), None))
            .collect();
        LoadedTask::from_built(built, name, "", warnings)
    }

    /// Non-fatal remarks about the task's inputs, e.g. URDF joints without a velocity limit.
    /// Each displays as its message, so `eprintln!("warning: {w}")` prints what it always did.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// The warnings rendered like errors (with miette, showing where), or `None` if there are
    /// none.
    pub fn render_warnings(&self, color: bool) -> Option<String> {
        if self.warnings.is_empty() {
            return None;
        }
        Some(self.warning_report()?.render(color))
    }

    /// The warnings with the task's text, or `None` if there are none; its `Display` is the
    /// plain rustc-style form, for output that is not a terminal.
    pub fn warning_report(&self) -> Option<Diagnostics> {
        (!self.warnings.is_empty())
            .then(|| Diagnostics::new(&self.path, &self.source, self.warnings.clone()))
    }

    /// Where the task starts each robot joint (its `initial`), by joint name, in
    /// [`LoadedTask::joints`] order: what a robot side needs to stand where the task begins
    /// (`tasl robot-sim --initial-from`).
    pub fn initial_positions(&self) -> Vec<(String, f64)> {
        let vars = self.task.graph().variables();
        self.joints
            .iter()
            .map(|(name, v)| (name.clone(), vars[v.index()].initial))
            .collect()
    }

    /// The warnings as the command line prints them: graphical on a terminal, plain otherwise.
    pub fn show_warnings(&self, terminal: bool) -> Option<String> {
        let report = self.warning_report()?;
        Some(if terminal {
            report.render(true)
        } else {
            format!("{report}\n")
        })
    }
}

/// Parse, check and elaborate a .task file. `overrides` are `--set name=value` parameter
/// overrides. Relative paths in the file (URDFs, models) are relative to its folder.
pub fn load_task(path: &Path, overrides: &[(String, f64)]) -> Result<LoadedTask, Diagnostics> {
    load_task_with_package_path(path, overrides, &[])
}

/// Like [`load_task`], with `package://` collision meshes also searched for in `package_path`
/// (before ROS_PACKAGE_PATH).
pub fn load_task_with_package_path(
    path: &Path,
    overrides: &[(String, f64)],
    package_path: &[std::path::PathBuf],
) -> Result<LoadedTask, Diagnostics> {
    let source =
        crate::support::input_file::read_text(crate::support::input_file::FileKind::Task, path)
            .map_err(|e| {
                Diagnostics::new(
                    path,
                    "",
                    vec![Diagnostic::global(
                        Code::Io,
                        format!("cannot read task file: {e}"),
                    )],
                )
            })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let resources = FileResources::new(base).with_package_path(package_path);
    load_source_with(path, &source, &resources, overrides)
}

/// Like [`load_task`] for source text in memory: `path` names it in diagnostics and
/// `base_dir` resolves its relative paths.
pub fn load_source(
    path: &Path,
    source: &str,
    base_dir: &Path,
    overrides: &[(String, f64)],
) -> Result<LoadedTask, Diagnostics> {
    load_source_with(path, source, &FileResources::new(base_dir), overrides)
}

/// Like [`load_source`], with robots and models from `resources` instead of files.
pub fn load_source_with(
    path: &Path,
    source: &str,
    resources: &dyn Resources,
    overrides: &[(String, f64)],
) -> Result<LoadedTask, Diagnostics> {
    let fail = |items| Diagnostics::new(path, source, items);
    let file = parser::parse(source).map_err(fail)?;
    check::Checker::new(resources, source, overrides)
        .run(&file, path)
        .map_err(|mut items| {
            items.sort_by_key(|d: &Diagnostic| d.span.map_or(usize::MAX, |s| s.start));
            fail(items)
        })
}

/// Parses only (no checking): the syntax tree, or the syntax error.
pub fn parse_source(path: &Path, source: &str) -> Result<ast::TaskFile, Diagnostics> {
    parser::parse(source).map_err(|items| Diagnostics::new(path, source, items))
}

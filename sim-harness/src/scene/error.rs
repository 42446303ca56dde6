//! [`SceneError`]: why a scene file was refused, naming the file, the entry and the field.

use std::fmt;
use std::path::{Path, PathBuf};

/// A scene file that could not be used.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The file (or the name given to the text).
    pub file: PathBuf,
    /// The entry and field, e.g. `objects[1] "right bolt": parts[0].radius` (empty for
    /// problems with the whole file, such as TOML syntax, whose message has line and column).
    pub at: String,
    /// What is wrong.
    pub problem: String,
}

impl SceneError {
    pub(crate) fn new(file: &Path, at: impl Into<String>, problem: impl Into<String>) -> Self {
        SceneError { file: file.to_path_buf(), at: at.into(), problem: problem.into() }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.at.is_empty() {
            write!(f, "scene {}: {}", self.file.display(), self.problem)
        } else {
            write!(f, "scene {}: {}: {}", self.file.display(), self.at, self.problem)
        }
    }
}

impl std::error::Error for SceneError {}

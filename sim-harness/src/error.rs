//! [`Error`]: everything that can stop the harness from setting up a task.

use std::fmt;

use crate::robot::RobotError;
use crate::scene::SceneError;

/// Why a task environment could not be built.
#[derive(Debug)]
pub enum Error {
    /// The robot's URDF was refused.
    Robot(RobotError),
    /// A scene file was refused.
    Scene(SceneError),
    /// The controller's const arm specs did not build an arm model.
    ArmModel(marc_ik::ModelError),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Robot(e) => write!(f, "robot: {e}"),
            Error::Scene(e) => write!(f, "{e}"),
            Error::ArmModel(e) => write!(f, "arm model: {e:?}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<RobotError> for Error {
    fn from(e: RobotError) -> Self {
        Error::Robot(e)
    }
}

impl From<SceneError> for Error {
    fn from(e: SceneError) -> Self {
        Error::Scene(e)
    }
}

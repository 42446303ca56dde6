//! The error codes every function returns, and their static messages.
//!
//! A code says whether a call did its job; it is not the cycle's outcome. A sensor frame that
//! is refused (NaN, out of range, stale) still gives `MARC_STATUS_OK` and a valid command: the
//! hold command, with the reason in `MarcCycleStatus::faults`, as in the Rust API.

use core::ffi::CStr;

use marc_controller::ControllerError;
use marc_controller::bundle::BundleError;

/// What a call did: [`MarcStatus::Ok`] (0) or why it did nothing. In C the type is an
/// `int32_t` and the codes are `MARC_STATUS_*` constants.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarcStatus {
    /// Done.
    Ok = 0,
    /// A pointer argument was NULL.
    NullPointer = 1,
    /// A pointer argument was not aligned for its type (the storage: to
    /// `marc_controller_storage_align()`).
    Misaligned = 2,
    /// The storage is smaller than `marc_controller_storage_size()`.
    StorageTooSmall = 3,
    /// A length is larger than any object can be (`bundle_len` above `PTRDIFF_MAX`).
    BadLength = 4,
    /// The storage and the bundle overlap: initialising would overwrite the bundle.
    Overlap = 5,
    /// The controller pointer does not point at a controller that `marc_controller_init` set
    /// up (never initialised, or its last init failed).
    NotInitialised = 6,
    /// Bundle: fewer bytes than the header or the declared payload needs.
    BundleTruncated = 10,
    /// Bundle: not a MARC bundle (wrong magic).
    BundleBadMagic = 11,
    /// Bundle: a format version this reader does not know.
    BundleUnsupportedVersion = 12,
    /// Bundle: header flags this reader does not know.
    BundleUnsupportedFlags = 13,
    /// Bundle: written with another payload layout (schema hash) of the same version.
    BundleSchemaMismatch = 14,
    /// Bundle: bytes after the declared payload (`bundle_len` too long?).
    BundleTrailingBytes = 15,
    /// Bundle: the payload's CRC-32 does not match the header's (a corrupt copy).
    BundleCrcMismatch = 16,
    /// Bundle: the payload does not decode.
    BundleMalformed = 17,
    /// Bundle: trained for another robot model.
    BundleRobotModelMismatch = 18,
    /// Bundle: the agents do not match the task's.
    BundleWrongAgents = 19,
    /// Bundle: a network dimension differs from the compiled network's.
    BundleDimsMismatch = 20,
    /// Bundle: a tensor was refused (wrong length, NaN or infinite value, a scale not > 0).
    BundleTensor = 21,
    /// Bundle: an action scale lets a joint move faster than its speed limit.
    BundleActionScaleTooLarge = 22,
    /// Bundle: a scalar parameter is outside its allowed range.
    BundleOutOfRange = 23,
    /// Controller: a policy tensor was refused.
    PolicyRefused = 30,
    /// Controller: the arm model does not build.
    ArmModel = 31,
    /// Controller: the bundle's safety filter configuration was refused.
    FilterConfig = 32,
}

impl MarcStatus {
    /// The static, NUL-terminated message of this code.
    pub const fn message(self) -> &'static CStr {
        match self {
            MarcStatus::Ok => c"ok",
            MarcStatus::NullPointer => c"a pointer argument is NULL",
            MarcStatus::Misaligned => c"a pointer argument is not aligned for its type",
            MarcStatus::StorageTooSmall => c"storage is smaller than marc_controller_storage_size()",
            MarcStatus::BadLength => c"a length is larger than any object can be",
            MarcStatus::Overlap => c"the storage and the bundle overlap",
            MarcStatus::NotInitialised => c"not a controller set up by marc_controller_init",
            MarcStatus::BundleTruncated => c"bundle truncated: fewer bytes than it declares",
            MarcStatus::BundleBadMagic => c"not a MARC bundle (bad magic)",
            MarcStatus::BundleUnsupportedVersion => c"bundle format version not supported by this reader",
            MarcStatus::BundleUnsupportedFlags => c"unknown bundle header flags",
            MarcStatus::BundleSchemaMismatch => c"bundle payload schema differs from this reader's",
            MarcStatus::BundleTrailingBytes => c"bytes after the bundle's declared payload",
            MarcStatus::BundleCrcMismatch => c"bundle payload CRC-32 mismatch (corrupt copy)",
            MarcStatus::BundleMalformed => c"bundle payload does not decode",
            MarcStatus::BundleRobotModelMismatch => c"bundle is for another robot model",
            MarcStatus::BundleWrongAgents => c"bundle agents do not match its task",
            MarcStatus::BundleDimsMismatch => c"bundle network dimensions differ from the compiled ones",
            MarcStatus::BundleTensor => c"bundle tensor refused (length, non-finite value or scale)",
            MarcStatus::BundleActionScaleTooLarge => c"bundle action scale exceeds a joint speed limit",
            MarcStatus::BundleOutOfRange => c"bundle parameter out of its allowed range",
            MarcStatus::PolicyRefused => c"a policy tensor was refused",
            MarcStatus::ArmModel => c"the arm model does not build",
            MarcStatus::FilterConfig => c"the safety filter configuration was refused",
        }
    }

    /// Every code, for tests and tables.
    pub const fn all() -> [MarcStatus; 24] {
        [
            MarcStatus::Ok,
            MarcStatus::NullPointer,
            MarcStatus::Misaligned,
            MarcStatus::StorageTooSmall,
            MarcStatus::BadLength,
            MarcStatus::Overlap,
            MarcStatus::NotInitialised,
            MarcStatus::BundleTruncated,
            MarcStatus::BundleBadMagic,
            MarcStatus::BundleUnsupportedVersion,
            MarcStatus::BundleUnsupportedFlags,
            MarcStatus::BundleSchemaMismatch,
            MarcStatus::BundleTrailingBytes,
            MarcStatus::BundleCrcMismatch,
            MarcStatus::BundleMalformed,
            MarcStatus::BundleRobotModelMismatch,
            MarcStatus::BundleWrongAgents,
            MarcStatus::BundleDimsMismatch,
            MarcStatus::BundleTensor,
            MarcStatus::BundleActionScaleTooLarge,
            MarcStatus::BundleOutOfRange,
            MarcStatus::PolicyRefused,
            MarcStatus::ArmModel,
            MarcStatus::FilterConfig,
        ]
    }

    /// The code for an integer, if it is one.
    pub fn from_code(code: i32) -> Option<MarcStatus> {
        MarcStatus::all().into_iter().find(|s| *s as i32 == code)
    }
}

impl From<&BundleError> for MarcStatus {
    fn from(e: &BundleError) -> Self {
        match e {
            BundleError::Truncated { .. } => MarcStatus::BundleTruncated,
            BundleError::BadMagic { .. } => MarcStatus::BundleBadMagic,
            BundleError::UnsupportedVersion { .. } => MarcStatus::BundleUnsupportedVersion,
            BundleError::UnsupportedFlags { .. } => MarcStatus::BundleUnsupportedFlags,
            BundleError::SchemaMismatch { .. } => MarcStatus::BundleSchemaMismatch,
            BundleError::TrailingBytes { .. } => MarcStatus::BundleTrailingBytes,
            BundleError::CrcMismatch { .. } => MarcStatus::BundleCrcMismatch,
            BundleError::Malformed { .. } => MarcStatus::BundleMalformed,
            BundleError::RobotModelMismatch { .. } => MarcStatus::BundleRobotModelMismatch,
            BundleError::WrongAgents { .. } => MarcStatus::BundleWrongAgents,
            BundleError::DimsMismatch { .. } => MarcStatus::BundleDimsMismatch,
            BundleError::Tensor { .. } => MarcStatus::BundleTensor,
            BundleError::ActionScaleTooLarge { .. } => MarcStatus::BundleActionScaleTooLarge,
            BundleError::OutOfRange { .. } => MarcStatus::BundleOutOfRange,
        }
    }
}

impl From<&ControllerError> for MarcStatus {
    fn from(e: &ControllerError) -> Self {
        match e {
            ControllerError::Bundle(b) => MarcStatus::from(b),
            ControllerError::Policy(_) => MarcStatus::PolicyRefused,
            ControllerError::Model(_) => MarcStatus::ArmModel,
            ControllerError::Filter(_) => MarcStatus::FilterConfig,
        }
    }
}

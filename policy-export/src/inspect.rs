//! Reading a bundle back: its header field by field (as far as the bytes go), its contents
//! when the controller accepts it, and the controller's verdict.

use std::fmt;

use marc_controller::bundle::crc32::crc32;
use marc_controller::bundle::{
    Bundle, BundleError, BundlePayload, FORMAT_VERSION, FilterParams, HEADER_LEN, LoadContext, MAGIC,
    PhaseParams, SCHEMA_HASH, SHIPPED_ROBOT_MODEL_HASH,
};
use marc_controller::task::{AgentRole, TaskId};
use marc_controller::{Controller, ControllerError};

/// The 24-byte header as found in the file. A field is `None` where the file ends before it.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Length of the whole file, bytes.
    pub file_len: usize,
    /// Bytes 0..8 (`MARCBNDL` in a bundle).
    pub magic: Option<[u8; 8]>,
    /// Bytes 8..10.
    pub format_version: Option<u16>,
    /// Bytes 10..12 (reserved, 0).
    pub flags: Option<u16>,
    /// Bytes 12..16.
    pub schema_hash: Option<u32>,
    /// Bytes 16..20: the payload length the header declares.
    pub payload_len: Option<u32>,
    /// Bytes 20..24: the payload CRC-32 the header declares.
    pub crc_stored: Option<u32>,
    /// CRC-32 of every byte after the header, as present (`None` if the file is shorter than
    /// the header).
    pub crc_computed: Option<u32>,
}

fn field<const N: usize>(bytes: &[u8], at: usize) -> Option<[u8; N]> {
    bytes.get(at..at + N).and_then(|b| b.try_into().ok())
}

impl Header {
    /// Reads whatever of the header `bytes` holds; never fails.
    pub fn read(bytes: &[u8]) -> Header {
        Header {
            file_len: bytes.len(),
            magic: field::<8>(bytes, 0),
            format_version: field(bytes, 8).map(u16::from_le_bytes),
            flags: field(bytes, 10).map(u16::from_le_bytes),
            schema_hash: field(bytes, 12).map(u32::from_le_bytes),
            payload_len: field(bytes, 16).map(u32::from_le_bytes),
            crc_stored: field(bytes, 20).map(u32::from_le_bytes),
            crc_computed: bytes.get(HEADER_LEN..).map(crc32),
        }
    }

    /// Bytes after the header.
    pub fn payload_present(&self) -> usize {
        self.file_len.saturating_sub(HEADER_LEN)
    }

    /// The magic is `MARCBNDL` (`None`: not in the file).
    pub fn magic_ok(&self) -> Option<bool> {
        self.magic.map(|m| m == MAGIC)
    }

    /// The version is this reader's [`FORMAT_VERSION`].
    pub fn version_ok(&self) -> Option<bool> {
        self.format_version.map(|v| v == FORMAT_VERSION)
    }

    /// The flags are 0.
    pub fn flags_ok(&self) -> Option<bool> {
        self.flags.map(|f| f == 0)
    }

    /// The schema hash is this reader's [`SCHEMA_HASH`].
    pub fn schema_ok(&self) -> Option<bool> {
        self.schema_hash.map(|s| s == SCHEMA_HASH)
    }

    /// The file holds exactly the declared payload.
    pub fn length_ok(&self) -> Option<bool> {
        self.payload_len.map(|n| n as usize == self.payload_present())
    }

    /// The stored CRC equals the CRC of the bytes after the header.
    pub fn crc_ok(&self) -> Option<bool> {
        Some(self.crc_stored? == self.crc_computed?)
    }
}

/// One agent's record, summarised.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentSummary {
    /// Which agent.
    pub role: AgentRole,
    /// Observation length.
    pub obs_dim: u16,
    /// Hidden width.
    pub hidden_width: u16,
    /// Action length.
    pub action_dim: u16,
    /// Number of f32 network parameters.
    pub param_count: usize,
    /// Largest absolute parameter value.
    pub param_abs_max: f32,
    /// Smallest and largest observation mean.
    pub obs_mean_range: (f32, f32),
    /// Smallest and largest observation standard deviation.
    pub obs_std_range: (f32, f32),
    /// The action scales.
    pub action_scale: Vec<f32>,
}

/// A decoded bundle's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct Contents {
    /// The task.
    pub task: TaskId,
    /// The robot-model hash in the bundle.
    pub robot_model_hash: u32,
    /// `robot_model_hash` is the shipped robot's ([`SHIPPED_ROBOT_MODEL_HASH`]).
    pub shipped_robot: bool,
    /// Control cycle period, s.
    pub control_period_s: f32,
    /// Control cycles per policy decision.
    pub decimation: u16,
    /// The agents, in bundle order.
    pub agents: Vec<AgentSummary>,
    /// Safety filter parameters.
    pub filter: FilterParams,
    /// Phase machine parameters.
    pub phase: PhaseParams,
}

fn f32s(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes.as_chunks::<4>().0.iter().map(|c| f32::from_le_bytes(*c))
}

fn range(bytes: &[u8]) -> (f32, f32) {
    f32s(bytes).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

impl Contents {
    fn of(payload: &BundlePayload<'_>) -> Contents {
        let agents = payload
            .agents
            .iter()
            .map(|a| AgentSummary {
                role: a.role,
                obs_dim: a.obs_dim,
                hidden_width: a.hidden_width,
                action_dim: a.action_dim,
                param_count: a.params.len() / 4,
                param_abs_max: f32s(a.params).fold(0.0, |m, v| m.max(v.abs())),
                obs_mean_range: range(a.obs_mean),
                obs_std_range: range(a.obs_std),
                action_scale: f32s(a.action_scale).collect(),
            })
            .collect();
        Contents {
            task: payload.task,
            robot_model_hash: payload.robot_model_hash,
            shipped_robot: payload.robot_model_hash == SHIPPED_ROBOT_MODEL_HASH,
            control_period_s: payload.control_period_s,
            decimation: payload.decimation,
            agents,
            filter: payload.filter,
            phase: payload.phase,
        }
    }

    /// Time between policy decisions, s (`control_period_s · decimation`, in f32 as the
    /// controller computes it).
    pub fn decision_period_s(&self) -> f32 {
        self.control_period_s * self.decimation as f32
    }
}

/// Why the controller refuses a bundle.
#[derive(Clone, Debug, PartialEq)]
pub enum Refusal {
    /// [`Bundle::parse`] refused it.
    Bundle(BundleError),
    /// [`Controller::from_bytes`] refused it after the bundle checks passed.
    Controller(ControllerError),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::Bundle(e) => write!(f, "{e}"),
            Refusal::Controller(e) => write!(f, "{e}"),
        }
    }
}

/// A bundle the controller accepts, described.
#[derive(Clone, Debug, PartialEq)]
pub struct Inspection {
    /// The header.
    pub header: Header,
    /// The payload.
    pub contents: Contents,
}

/// A bundle the controller refuses, with what could still be read of it.
#[derive(Clone, Debug, PartialEq)]
pub struct InspectError {
    /// The header, as far as the file goes.
    pub header: Header,
    /// The payload, where it decodes and passes every check but the robot model (a bundle for
    /// another robot) or the controller's construction; `None` otherwise.
    pub contents: Option<Contents>,
    /// The controller's error.
    pub refusal: Refusal,
}

impl InspectError {
    /// The multi-line report: the header fields that could be read, the contents if they
    /// decoded, and the refusal.
    pub fn report(&self) -> impl fmt::Display + '_ {
        Report { header: &self.header, contents: self.contents.as_ref(), refusal: Some(&self.refusal) }
    }
}

impl fmt::Display for InspectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the controller refuses the bundle: {}", self.refusal)
    }
}

impl std::error::Error for InspectError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.refusal {
            Refusal::Bundle(e) => Some(e),
            Refusal::Controller(e) => Some(e),
        }
    }
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Report { header: &self.header, contents: Some(&self.contents), refusal: None }.fmt(f)
    }
}

/// Reads `bytes` as a bundle: the header field by field, then the controller's verdict
/// ([`Bundle::parse`], then [`Controller::from_bytes`]) and the decoded contents.
///
/// A refused bundle gives an [`InspectError`] that still carries the header as far as the file
/// goes and the controller's error (a CRC mismatch, a truncation, ...). A bundle for another
/// robot (only the robot-model hash differs) also carries its decoded contents.
// The error *is* the report (header, contents, refusal), built once per file: its size does
// not matter, and boxing it would only make the API clumsier.
#[allow(clippy::result_large_err)]
pub fn inspect(bytes: &[u8]) -> Result<Inspection, InspectError> {
    let header = Header::read(bytes);
    let (contents, refusal) = match Bundle::parse(bytes) {
        Ok(bundle) => {
            let contents = Contents::of(&bundle.payload);
            match Controller::from_bytes(bytes) {
                Ok(_) => return Ok(Inspection { header, contents }),
                Err(ControllerError::Bundle(e)) => (Some(contents), Refusal::Bundle(e)),
                Err(e) => (Some(contents), Refusal::Controller(e)),
            }
        }
        Err(e @ BundleError::RobotModelMismatch { found, .. }) => {
            // Everything else can still be checked, against this bundle's own robot hash.
            let context = LoadContext { robot_model_hash: found, ..LoadContext::shipped() };
            let contents = Bundle::parse_with(bytes, &context).ok().map(|b| Contents::of(&b.payload));
            (contents, Refusal::Bundle(e))
        }
        Err(e) => (None, Refusal::Bundle(e)),
    };
    Err(InspectError { header, contents, refusal })
}

/// The multi-line report behind both [`Inspection`] and [`InspectError::report`].
struct Report<'a> {
    header: &'a Header,
    contents: Option<&'a Contents>,
    refusal: Option<&'a Refusal>,
}

const MISSING: &str = "(not in the file)";

fn verdict(ok: Option<bool>) -> &'static str {
    match ok {
        Some(true) => "ok",
        Some(false) => "WRONG",
        None => "",
    }
}

fn magic_text(m: &[u8; 8]) -> String {
    if m.iter().all(|b| b.is_ascii_graphic()) {
        format!("{:?}", String::from_utf8_lossy(m))
    } else {
        format!("{m:02x?}")
    }
}

/// `v` to six decimals, trailing zeros dropped (the decision period `0.01 · 10` is
/// 0.099999994 in f32: shown as 0.1).
fn short(v: f32) -> String {
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0');
    text.strip_suffix('.').unwrap_or(text).to_string()
}

fn list(values: &[f32]) -> String {
    values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")
}

impl Report<'_> {
    fn header(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let h = self.header;
        writeln!(f, "bundle: {} bytes", h.file_len)?;
        match h.magic {
            Some(m) => writeln!(f, "  magic            {} {}", magic_text(&m), verdict(h.magic_ok()))?,
            None => writeln!(f, "  magic            {MISSING}")?,
        }
        match h.format_version {
            Some(v) if v == FORMAT_VERSION => writeln!(f, "  format version   {v} ok")?,
            Some(v) => writeln!(f, "  format version   {v} WRONG (this reader: {FORMAT_VERSION})")?,
            None => writeln!(f, "  format version   {MISSING}")?,
        }
        match h.flags {
            Some(x) => writeln!(f, "  flags            {x:#06x} {}", verdict(h.flags_ok()))?,
            None => writeln!(f, "  flags            {MISSING}")?,
        }
        match h.schema_hash {
            Some(s) if s == SCHEMA_HASH => writeln!(f, "  schema hash      {s:#010x} ok")?,
            Some(s) => writeln!(f, "  schema hash      {s:#010x} WRONG (this reader: {SCHEMA_HASH:#010x})")?,
            None => writeln!(f, "  schema hash      {MISSING}")?,
        }
        match h.payload_len {
            Some(n) => writeln!(
                f,
                "  payload length   {n} bytes declared, {} present {}",
                h.payload_present(),
                verdict(h.length_ok())
            )?,
            None => writeln!(f, "  payload length   {MISSING}")?,
        }
        match (h.crc_stored, h.crc_computed) {
            (Some(s), Some(c)) => {
                write!(f, "  payload CRC-32   stored {s:#010x}, computed {c:#010x} {}", verdict(h.crc_ok()))?;
                if h.length_ok() == Some(false) {
                    write!(f, " (over the {} bytes present)", h.payload_present())?;
                }
                writeln!(f)?;
            }
            _ => writeln!(f, "  payload CRC-32   {MISSING}")?,
        }
        Ok(())
    }

    fn contents(c: &Contents, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let roles: Vec<&str> = c.agents.iter().map(|a| a.role.name()).collect();
        writeln!(f, "payload")?;
        writeln!(f, "  task             {} (agents: {})", c.task, roles.join(", "))?;
        let robot = if c.shipped_robot { "the shipped robot's" } else { "NOT the shipped robot's" };
        writeln!(f, "  robot model      {:#010x}, {robot}", c.robot_model_hash)?;
        writeln!(
            f,
            "  timing           control period {} s, decimation {}: a decision every {} s",
            c.control_period_s,
            c.decimation,
            short(c.decision_period_s())
        )?;
        for (k, a) in c.agents.iter().enumerate() {
            writeln!(f, "  agent {k}: {}", a.role)?;
            writeln!(
                f,
                "    network        {} → {h} → {h} → {}, {} parameters ({} bytes), largest |w| {}",
                a.obs_dim,
                a.action_dim,
                a.param_count,
                4 * a.param_count,
                a.param_abs_max,
                h = a.hidden_width,
            )?;
            writeln!(f, "    obs_mean       [{}, {}]", a.obs_mean_range.0, a.obs_mean_range.1)?;
            writeln!(f, "    obs_std        [{}, {}]", a.obs_std_range.0, a.obs_std_range.1)?;
            match a.role {
                AgentRole::LeftArm | AgentRole::RightArm => {
                    writeln!(f, "    action_scale   {} rad per decision step", list(&a.action_scale))?
                }
                AgentRole::Wheels => {
                    let (steer, speed) = a.action_scale.split_at(a.action_scale.len().min(4));
                    writeln!(f, "    action_scale   steer {} rad, speed {} rad/s", list(steer), list(speed))?
                }
            }
        }
        let fl = &c.filter;
        let accel = fl.joint_acceleration_rad_s2.map_or("unlimited".to_string(), |a| format!("{a} rad/s²"));
        writeln!(
            f,
            "  safety filter    d_safe {} m, activation {} m, γ {}, joint margin {} rad, joint acceleration {accel}, at most {} QP iterations",
            fl.safety_distance_m,
            fl.activation_distance_m,
            fl.barrier_gamma,
            fl.joint_margin_rad,
            fl.max_iterations
        )?;
        let p = &c.phase;
        writeln!(
            f,
            "  phase machine    hand-over {} m, alignment {} m, IK speed {} m/s, grasp {} cycles, place tolerance {} m, lift {} m",
            p.handover_distance_m,
            p.alignment_tolerance_m,
            p.ik_speed_m_s,
            p.grasp_cycles,
            p.place_tolerance_m,
            p.lift_height_m
        )
    }
}

impl fmt::Display for Report<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.header(f)?;
        if let Some(c) = self.contents {
            Report::contents(c, f)?;
        }
        match self.refusal {
            None => write!(f, "verdict: accepted by the controller (Bundle::parse, Controller::from_bytes)"),
            Some(r) => write!(f, "verdict: REFUSED: {r}"),
        }
    }
}

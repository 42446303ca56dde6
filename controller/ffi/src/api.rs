//! The `extern "C"` functions: every exported symbol of the library is here, and so is every
//! `unsafe` block of the crate.
//!
//! The call sequence: ask [`marc_controller_storage_size`] and [`marc_controller_storage_align`],
//! provide that much storage so aligned (a `static` buffer in firmware), then
//! [`marc_controller_init`] with the bundle's bytes (in flash: borrowed, never copied), then
//! [`marc_controller_step`] once per control cycle, and [`marc_controller_reset`] to start the
//! task over. Each function checks its pointers (NULL, alignment) and the controller's
//! initialisation before it touches anything, and returns a [`MarcStatus`]. None allocates, none
//! panics, none keeps a pointer but the bundle's.
#![allow(unsafe_code)]

use core::ffi::{c_char, c_void};
use core::mem::{align_of, size_of};
use core::ptr;

use marc_controller::task::TaskId;
use marc_controller::{Controller, ControllerError, SensorFrame};

use crate::selftest;
use crate::status::MarcStatus;
use crate::types::{MARC_FAULT_BITS, MarcCommandFrame, MarcSensorFrame};
use crate::types::{
    MARC_TASK_BEAM_PLATE, MARC_TASK_BOLT_HANDOVER, MARC_TASK_BOLT_PICK_PLACE, MARC_TASK_BOX_TRANSPORT,
};

/// `"MARC"`: written last by a successful init, cleared first by every init.
const MAGIC: u32 = 0x4D41_5243;

/// A controller in caller-provided storage (opaque to C). The bundle it borrows must stay valid
/// and unchanged for as long as the controller is used (see [`marc_controller_init`]).
pub struct MarcController {
    magic: u32,
    /// What `Controller::from_bytes` returned, written by it straight into the caller's storage
    /// (a `Result` here, not a `Controller`, so that no copy of the 20 KB controller is built
    /// on the stack first and moved). `Ok` whenever the magic is set.
    controller: Result<Controller<'static>, ControllerError>,
}

/// Bytes of storage a controller needs (`sizeof` of the opaque controller on this target; it
/// differs between targets and builds, so ask at run time, or check a static buffer against it).
#[unsafe(no_mangle)]
pub extern "C" fn marc_controller_storage_size() -> usize {
    size_of::<MarcController>()
}

/// The alignment, bytes, the storage's address must have (a power of two).
#[unsafe(no_mangle)]
pub extern "C" fn marc_controller_storage_align() -> usize {
    align_of::<MarcController>()
}

/// Checks a pointer to one `T` for NULL and alignment.
fn check<T>(p: *const T) -> Result<(), MarcStatus> {
    if p.is_null() {
        Err(MarcStatus::NullPointer)
    } else if !p.is_aligned() {
        Err(MarcStatus::Misaligned)
    } else {
        Ok(())
    }
}

/// Whether `[a, a + a_len)` and `[b, b + b_len)` share a byte.
fn overlaps(a: usize, a_len: usize, b: usize, b_len: usize) -> bool {
    a_len != 0 && b_len != 0 && a < b.saturating_add(b_len) && b < a.saturating_add(a_len)
}

/// The controller behind `c`, after the pointer checks and the initialisation check.
///
/// # Safety
///
/// `c` is NULL, misaligned, or points to at least `marc_controller_storage_size()` readable
/// bytes (checked on NULL and alignment only).
unsafe fn slot<'s>(c: *const MarcController) -> Result<&'s Controller<'static>, MarcStatus> {
    check(c)?;
    // SAFETY: `c` is non-null and aligned (checked), and the caller provides storage of the
    // controller's size behind it. The magic is read alone, before a reference to the whole
    // controller exists: storage that was never initialised (zeroed `static` storage, or one
    // whose init failed) is refused here instead of being used as a controller.
    let magic = unsafe { ptr::addr_of!((*c).magic).read() };
    if magic != MAGIC {
        return Err(MarcStatus::NotInitialised);
    }
    // SAFETY: the magic is written only after `marc_controller_init` wrote a whole `Ok`
    // controller to this storage, and cleared before an init overwrites it.
    match unsafe { &*ptr::addr_of!((*c).controller) } {
        Ok(controller) => Ok(controller),
        Err(_) => Err(MarcStatus::NotInitialised),
    }
}

/// [`slot`], mutable.
///
/// # Safety
///
/// As [`slot`], and no other reference to the controller is alive (the C caller does not call
/// into the same controller from two threads or from an interrupt at once).
unsafe fn slot_mut<'s>(c: *mut MarcController) -> Result<&'s mut Controller<'static>, MarcStatus> {
    // SAFETY: the caller's contract is `slot`'s.
    unsafe { slot(c) }?;
    // SAFETY: initialised and `Ok` (checked by `slot`), exclusive by the caller's contract.
    match unsafe { &mut *ptr::addr_of_mut!((*c).controller) } {
        Ok(controller) => Ok(controller),
        Err(_) => Err(MarcStatus::NotInitialised),
    }
}

/// Sets up a controller in `storage` from the bundle at `bundle` (`bundle_len` bytes), and on
/// success writes the controller's pointer (the storage's address) to `*controller`.
///
/// The bundle is parsed and checked (magic, version, schema, CRC-32, robot model, agents,
/// dimensions, every tensor and parameter); it is borrowed, not copied: the policies read their
/// weights from it in place, so it must stay valid and unchanged while the controller is used
/// (a bundle in flash does). It needs no alignment. On any error `*controller` is NULL (when
/// `controller` itself is usable). A bad argument leaves the storage untouched; a refused
/// bundle leaves it uninitialised (a controller that was there is gone).
///
/// Errors: `MARC_STATUS_NULL_POINTER` (any pointer NULL), `MARC_STATUS_MISALIGNED` (storage
/// not aligned to `marc_controller_storage_align()`, or `controller` not aligned for a
/// pointer), `MARC_STATUS_STORAGE_TOO_SMALL`, `MARC_STATUS_BAD_LENGTH`, `MARC_STATUS_OVERLAP`,
/// and the `MARC_STATUS_BUNDLE_*` and controller codes for a bundle that is refused.
///
/// # Safety
///
/// `storage` is NULL or valid for writes of `storage_size` bytes; `bundle` is NULL or valid for
/// reads of `bundle_len` bytes, which stay unchanged until the controller is no longer used;
/// `controller` is NULL or valid for a pointer write. The storage is not in use by another call
/// at the same time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_controller_init(
    storage: *mut c_void,
    storage_size: usize,
    bundle: *const u8,
    bundle_len: usize,
    controller: *mut *mut MarcController,
) -> MarcStatus {
    if let Err(e) = check(controller.cast_const()) {
        return e;
    }
    // SAFETY: non-null and aligned (checked); the caller provides a writable pointer.
    unsafe { controller.write(ptr::null_mut()) };
    // SAFETY: the caller's contract is this function's.
    match unsafe { init(storage, storage_size, bundle, bundle_len) } {
        Ok(c) => {
            // SAFETY: as above.
            unsafe { controller.write(c) };
            MarcStatus::Ok
        }
        Err(e) => e,
    }
}

/// [`marc_controller_init`] without the out pointer.
///
/// # Safety
///
/// As [`marc_controller_init`].
unsafe fn init(
    storage: *mut c_void,
    storage_size: usize,
    bundle: *const u8,
    bundle_len: usize,
) -> Result<*mut MarcController, MarcStatus> {
    let slot = storage.cast::<MarcController>();
    check(slot)?;
    if storage_size < size_of::<MarcController>() {
        return Err(MarcStatus::StorageTooSmall);
    }
    if bundle.is_null() {
        return Err(MarcStatus::NullPointer);
    }
    if bundle_len > isize::MAX as usize {
        return Err(MarcStatus::BadLength);
    }
    if overlaps(slot as usize, size_of::<MarcController>(), bundle as usize, bundle_len) {
        return Err(MarcStatus::Overlap);
    }
    // SAFETY: `slot` is non-null and aligned (checked) and the caller's storage holds a whole
    // controller (checked against its size): the magic can be written. Clearing it first means
    // a failed init leaves storage that `slot` refuses.
    unsafe { ptr::addr_of_mut!((*slot).magic).write(0) };
    // SAFETY: `bundle` is non-null, its length fits an object (checked), and the caller
    // guarantees `bundle_len` readable bytes that stay unchanged while the controller is used:
    // that is what the `'static` borrow stands for. Nothing writes through this slice, and it
    // does not overlap the storage (checked), which is the only memory written here.
    let bytes: &'static [u8] = unsafe { core::slice::from_raw_parts(bundle, bundle_len) };
    // SAFETY: as for the magic: the storage holds a whole, aligned `MarcController`. The
    // result is written straight into it (not built on the stack and moved: each such copy
    // costs the controller's size in stack, controller/firmware/README.md); `write` does not
    // read or drop the old contents.
    unsafe { ptr::addr_of_mut!((*slot).controller).write(Controller::from_bytes(bytes)) };
    // SAFETY: just written, and nothing else refers to the storage.
    if let Err(e) = unsafe { &*ptr::addr_of!((*slot).controller) } {
        return Err(MarcStatus::from(e));
    }
    // SAFETY: as for the magic above. It goes last: only now is the storage a controller.
    unsafe { ptr::addr_of_mut!((*slot).magic).write(MAGIC) };
    Ok(slot)
}

/// One control cycle: reads `*sensor`, writes the command (and the cycle's status) to
/// `*command`. A refused frame (NaN, a joint out of range, a sequence number or timestamp that
/// did not advance, ...) is not an error: the call returns `MARC_STATUS_OK` with the hold
/// command and the reason in `command->status.faults`, as the Rust controller does. On an error
/// nothing is read or written and the controller's state is unchanged.
///
/// Errors: `MARC_STATUS_NULL_POINTER`, `MARC_STATUS_MISALIGNED` (any of the three pointers),
/// `MARC_STATUS_NOT_INITIALISED`.
///
/// # Safety
///
/// `controller` is NULL or points to storage passed to `marc_controller_init`, whose bundle is
/// still valid; `sensor` is NULL or valid for reads of a `MarcSensorFrame`; `command` is NULL or
/// valid for writes of a `MarcCommandFrame`; neither frame overlaps the controller's storage,
/// and no other call uses the same controller at the same time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_controller_step(
    controller: *mut MarcController,
    sensor: *const MarcSensorFrame,
    command: *mut MarcCommandFrame,
) -> MarcStatus {
    if let Err(e) = check(sensor).and_then(|()| check(command.cast_const())) {
        return e;
    }
    // SAFETY: the caller's contract is `slot_mut`'s.
    let c = match unsafe { slot_mut(controller) } {
        Ok(c) => c,
        Err(e) => return e,
    };
    // SAFETY: non-null and aligned (checked), readable by the caller's contract; every bit
    // pattern is a valid `MarcSensorFrame` (floats and integers only). Read by value: the
    // frame may be changed by the caller afterwards without affecting this cycle.
    let frame = unsafe { sensor.read() };
    let out = MarcCommandFrame::from(&c.step(&SensorFrame::from(&frame)));
    // SAFETY: non-null and aligned (checked), writable by the caller's contract.
    unsafe { command.write(out) };
    MarcStatus::Ok
}

/// Back to the start of the task: phases, actions, timing checks and the filter's warm start
/// are forgotten (the bundle stays borrowed). After a reset the controller answers a stream as
/// a freshly initialised one does; the next frame's sequence number and timestamp may start
/// anywhere.
///
/// Errors: `MARC_STATUS_NULL_POINTER`, `MARC_STATUS_MISALIGNED`, `MARC_STATUS_NOT_INITIALISED`.
///
/// # Safety
///
/// As for `marc_controller_step`'s `controller`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_controller_reset(controller: *mut MarcController) -> MarcStatus {
    // SAFETY: the caller's contract is `slot_mut`'s.
    match unsafe { slot_mut(controller) } {
        Ok(c) => {
            c.reset();
            MarcStatus::Ok
        }
        Err(e) => e,
    }
}

/// The bundle's task (`MARC_TASK_*`, the paper's task number 1-4), written to `*task`.
///
/// Errors: `MARC_STATUS_NULL_POINTER`, `MARC_STATUS_MISALIGNED`, `MARC_STATUS_NOT_INITIALISED`.
///
/// # Safety
///
/// As for `marc_controller_step`'s `controller`; `task` is NULL or valid for a one-byte write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_controller_task(
    controller: *const MarcController,
    task: *mut u8,
) -> MarcStatus {
    if let Err(e) = check(task.cast_const()) {
        return e;
    }
    // SAFETY: the caller's contract is `slot`'s.
    match unsafe { slot(controller) } {
        Ok(c) => {
            // SAFETY: non-null (checked; a byte is always aligned), writable by the contract.
            unsafe { task.write(task_code(c.task())) };
            MarcStatus::Ok
        }
        Err(e) => e,
    }
}

/// The `MARC_TASK_*` code of a task.
pub const fn task_code(task: TaskId) -> u8 {
    match task {
        TaskId::BoltPickPlace => MARC_TASK_BOLT_PICK_PLACE,
        TaskId::BeamPlate => MARC_TASK_BEAM_PLATE,
        TaskId::BoltHandover => MARC_TASK_BOLT_HANDOVER,
        TaskId::BoxTransport => MARC_TASK_BOX_TRANSPORT,
    }
}

/// The static, NUL-terminated message of a status code. Any `int32_t` is accepted: one that is
/// no `MARC_STATUS_*` gets "unknown status code". The string lives as long as the program; do
/// not free it.
#[unsafe(no_mangle)]
pub extern "C" fn marc_status_message(status: i32) -> *const c_char {
    match MarcStatus::from_code(status) {
        Some(s) => s.message().as_ptr(),
        None => c"unknown status code".as_ptr(),
    }
}

/// The static, NUL-terminated name of fault bit `bit` (0 is `MARC_FAULT_NON_FINITE_INPUT`, the
/// lowest bit), or NULL when `bit >= MARC_FAULT_BITS`. For logging: loop over the bits set in
/// `status.faults`.
#[unsafe(no_mangle)]
pub extern "C" fn marc_fault_name(bit: u32) -> *const c_char {
    if bit >= MARC_FAULT_BITS {
        return ptr::null();
    }
    crate::types::fault_name(bit).map_or(ptr::null(), |n| n.as_ptr())
}

/// Fills `*frame` with the first frame of the golden self-test stream for the controller's task
/// (`marc_controller::selftest::first_frame`: the start configuration, a table, the task's
/// objects and targets). See `examples/golden.c` for the whole stream.
///
/// Errors: `MARC_STATUS_NULL_POINTER`, `MARC_STATUS_MISALIGNED`, `MARC_STATUS_NOT_INITIALISED`,
/// `MARC_STATUS_ARM_MODEL`.
///
/// # Safety
///
/// As for `marc_controller_step`'s `controller`; `frame` is NULL or valid for writes of a
/// `MarcSensorFrame`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_selftest_first_frame(
    controller: *const MarcController,
    frame: *mut MarcSensorFrame,
) -> MarcStatus {
    if let Err(e) = check(frame.cast_const()) {
        return e;
    }
    // SAFETY: the caller's contract is `slot`'s.
    let c = match unsafe { slot(controller) } {
        Ok(c) => c,
        Err(e) => return e,
    };
    match selftest::first_frame(c) {
        Ok(f) => {
            // SAFETY: non-null and aligned (checked), writable by the caller's contract.
            unsafe { frame.write(MarcSensorFrame::from(&f)) };
            MarcStatus::Ok
        }
        Err(e) => e,
    }
}

/// The golden stream's edit of `*frame` before cycle `cycle` is sent: in the box-transport
/// task the handles' positions (they come 1 mm closer per cycle for the first 20 cycles, then
/// stay 5 cm ahead of the fingertips while the left arm approaches). Other tasks: no change.
/// Call it once per cycle on the stream's state, before making the frame that is sent.
///
/// Errors: `MARC_STATUS_NULL_POINTER`, `MARC_STATUS_MISALIGNED`, `MARC_STATUS_NOT_INITIALISED`,
/// `MARC_STATUS_ARM_MODEL`.
///
/// # Safety
///
/// As for `marc_controller_step`'s `controller`; `frame` is NULL or valid for reads and writes
/// of a `MarcSensorFrame`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn marc_selftest_update_targets(
    controller: *const MarcController,
    cycle: u32,
    frame: *mut MarcSensorFrame,
) -> MarcStatus {
    if let Err(e) = check(frame.cast_const()) {
        return e;
    }
    // SAFETY: the caller's contract is `slot`'s.
    let c = match unsafe { slot(controller) } {
        Ok(c) => c,
        Err(e) => return e,
    };
    // SAFETY: non-null and aligned (checked), readable by the caller's contract; any bits are
    // a valid frame.
    let mut f = unsafe { frame.read() };
    match selftest::update_targets(c, cycle, &mut f) {
        Ok(()) => {
            // SAFETY: as above, writable by the caller's contract.
            unsafe { frame.write(f) };
            MarcStatus::Ok
        }
        Err(e) => e,
    }
}

//! # marc-firmware-example: the controller on a Cortex-M4F
//!
//! A minimal `#[entry]` image for thumbv7em-none-eabihf (QEMU's `mps2-an386` board, see
//! `memory.x`) that links `marc-controller` and `marc-ik` and runs the golden determinism check
//! on the target (see [`golden`]): the committed two-arm bundle embedded in flash,
//! `Controller::from_bytes`, 10,000 cycles of `marc_controller::selftest`'s scripted stream, the
//! FNV-1a 64 hash of every command. It reports through semihosting (hash, `size_of`, stack
//! high-water marks measured by painting, SysTick ticks per cycle) and exits with code 0 only
//! when the hash is the host's ([`golden::EXPECTED_HASH`]) and a rerun after
//! `Controller::reset` gives it again; 1 otherwise.
//!
//! Run: `cargo run --release` in this folder (the runner is QEMU, see `.cargo/config.toml`).
#![no_std]
#![no_main]
#![deny(unsafe_code)]

mod golden;
mod stack;

use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use marc_controller::bundle::{AgentRecord, Bundle, BundlePayload};
use marc_controller::policy::{ActionDecoder, Mlp, Normalizer, ParamError};
use marc_controller::safety::{FilterConfig, SHIPPED_COLLISION_MODEL, SafetyFilter};
use marc_controller::task::{ARM_ACTION_DIM, OBS_DIM, POLICY_WIDTH};
use marc_controller::{Controller, ControllerError};
use marc_ik::{ArmModel, LEFT_ARM, RIGHT_ARM};
use panic_halt as _;

use golden::Timing;

/// Boot: bundle checks and decoding, `Controller` construction (both arm models, the safety
/// filter, the policy views). `main` paints the stack around this call, so the controller is
/// returned straight into `main`'s frame, where a firmware's main loop would hold it (through
/// `stack::measure` it would be copied once more, in `measure`'s frame; assigning it through
/// a `&mut`, or wrapping it in `Some(..)` or `map_err`, costs one more copy in this frame).
#[inline(never)]
fn boot() -> Result<Controller<'static>, ControllerError> {
    golden::controller()
}

/// The cycles alone, measured: the stack the control loop needs once the controller exists.
#[inline(never)]
fn cycles((controller, left): (&mut Controller<'static>, &ArmModel<f32>)) -> u64 {
    golden::run(controller, left)
}

/// The cycles again (after `Controller::reset`), timed by SysTick.
#[inline(never)]
fn cycles_timed(controller: &mut Controller<'static>, left: &ArmModel<f32>) -> (u64, Timing) {
    // SysTick counts down over 24 bits: turned into an up-counter in the top 24 bits of a u32,
    // so that `wrapping_sub` gives the elapsed ticks (times 256) across a wrap.
    let now = || (SYST_RELOAD - SYST::get_current()) << 8;
    let (hash, t) = golden::run_timed(controller, left, now);
    (hash, Timing { max: t.max >> 8, total: t.total >> 8 })
}

/// SysTick's largest reload value (24 bits).
const SYST_RELOAD: u32 = 0x00FF_FFFF;

/// Stack high-water marks of boot's steps, each measured on its own (bytes; `None`: it failed).
#[derive(Clone, Copy, Debug, Default)]
struct BootSteps {
    /// `Bundle::parse` of the embedded bundle (header, CRC-32, postcard, checks).
    parse: Option<usize>,
    /// One `ArmModel::<f32>::new` (`Controller::new` builds two, one after the other).
    arm_model: Option<usize>,
    /// `SafetyFilter::new` with two built arm models, moved in.
    filter: Option<usize>,
    /// One arm's policy views (`Normalizer::new`, `Mlp::from_le_bytes`, `ActionDecoder::new`).
    policy: Option<usize>,
    /// `Controller::new` from an already parsed payload (everything but `Bundle::parse`).
    controller_new: Option<usize>,
    /// `Controller::from_bytes`, its result returned into the caller's frame (all of boot).
    from_bytes: Option<usize>,
}

/// Measures boot's steps one by one (outside `main`'s frame: their results are dropped here).
#[inline(never)]
fn boot_steps() -> BootSteps {
    let mut steps = BootSteps::default();
    let (parsed, s) = stack::measure(Bundle::parse, golden::BUNDLE);
    steps.parse = parsed.is_ok().then_some(s.used);
    let (left, s) = stack::measure(|()| ArmModel::<f32>::new(&LEFT_ARM), ());
    steps.arm_model = left.is_ok().then_some(s.used);
    if let (Ok(left), Ok(right)) = (left, ArmModel::<f32>::new(&RIGHT_ARM)) {
        let (filter, s) = stack::measure(
            |(l, r)| SafetyFilter::new(l, r, &SHIPPED_COLLISION_MODEL, FilterConfig::<f32>::default_100hz()),
            (left, right),
        );
        steps.filter = filter.is_ok().then_some(s.used);
    }
    let Ok(bundle) = parsed else { return steps };
    if let Some(record) = bundle.payload.agents.first() {
        let (policy, s) = stack::measure(policy_views, record);
        steps.policy = policy.is_ok().then_some(s.used);
    }
    let (controller, s) = stack::measure(|p: BundlePayload<'static>| Controller::new(p), bundle.payload);
    steps.controller_new = controller.is_ok().then_some(s.used);
    let (controller, s) = stack::measure(Controller::from_bytes, golden::BUNDLE);
    steps.from_bytes = controller.is_ok().then_some(s.used);
    steps
}

/// The views `Controller::new` builds per arm agent.
type ArmPolicyViews<'a> = (
    Normalizer<'a, OBS_DIM>,
    Mlp<'a, OBS_DIM, POLICY_WIDTH, ARM_ACTION_DIM>,
    ActionDecoder<'a, ARM_ACTION_DIM>,
);

/// One arm agent's policy views, built as `Controller::new` builds them.
fn policy_views<'a>(record: &AgentRecord<'a>) -> Result<ArmPolicyViews<'a>, ParamError> {
    Ok((
        Normalizer::new(record.obs_mean, record.obs_std)?,
        Mlp::from_le_bytes(record.params)?,
        ActionDecoder::new(record.action_scale)?,
    ))
}

/// Prints a boot step's stack use.
fn print_step(name: &str, used: Option<usize>) {
    match used {
        Some(b) => hprintln!("  {:<44} {:>6} B", name, b),
        None => hprintln!("  {:<44} failed", name),
    }
}

/// Bit patterns [`sqrt_is_libms`] tries, spread evenly over the non-negative finite `f32`
/// (zero, the subnormals and the normals up to `f32::MAX`), plus the largest.
const SQRT_SAMPLES: u32 = 1 << 20;

/// Whether `marc_ik::real::sqrt::<f32>` (the FPU's `vsqrt.f32` on this target) gives libm's
/// software `sqrtf` bit for bit: both are correctly rounded, and the host uses libm's, so the
/// golden hash's equality rests on it.
fn sqrt_is_libms() -> bool {
    let step = f32::MAX.to_bits() / SQRT_SAMPLES;
    (0..=SQRT_SAMPLES).all(|k| {
        let x = f32::from_bits(if k == SQRT_SAMPLES { f32::MAX.to_bits() } else { k * step });
        marc_ik::real::sqrt(x).to_bits() == libm::sqrtf(x).to_bits()
    })
}

#[entry]
fn main() -> ! {
    // SysTick on the core clock, free-running, no interrupt (mps2-an386: 25 MHz; under QEMU's
    // `-icount shift=0` one instruction is 1 ns of virtual time, so a tick is 40 instructions).
    if let Some(mut p) = cortex_m::Peripherals::take() {
        p.SYST.disable_interrupt();
        p.SYST.set_clock_source(SystClkSource::Core);
        p.SYST.set_reload(SYST_RELOAD);
        p.SYST.clear_current();
        p.SYST.enable_counter();
    }
    hprintln!(
        "marc-firmware-example: thumbv7em-none-eabihf, f32, golden two-arm bundle ({} B in flash)",
        golden::BUNDLE.len()
    );
    hprintln!(
        "size_of: Controller {} B (SafetyFilter<f32> {} B, ArmModel<f32> {} B)",
        core::mem::size_of::<Controller<'static>>(),
        core::mem::size_of::<SafetyFilter<f32>>(),
        core::mem::size_of::<ArmModel<f32>>()
    );
    let steps = boot_steps();
    let painted = stack::paint(stack::sp());
    let mut booted = core::hint::black_box(boot as fn() -> _)();
    let boot_stack = painted.scan();
    let left = golden::left_arm();
    // Borrowed in place: moving the controller out of `booted` would copy it (22 KB) in this frame.
    let (controller, left) = match (&mut booted, &left) {
        (Ok(c), Ok(l)) => (c, l),
        (Err(e), _) => {
            hprintln!("boot failed: {:?}", e);
            debug::exit(debug::EXIT_FAILURE);
            halt();
        }
        (_, Err(e)) => {
            hprintln!("boot failed: {:?}", e);
            debug::exit(debug::EXIT_FAILURE);
            halt();
        }
    };
    hprintln!(
        "stack, boot (Controller::from_bytes): {} B high-water mark ({} B from the top of RAM, {} B painted)",
        boot_stack.used,
        boot_stack.from_top,
        boot_stack.painted
    );
    hprintln!("boot steps, each measured alone (stack high-water mark):");
    print_step("Bundle::parse", steps.parse);
    print_step("ArmModel::<f32>::new (one arm)", steps.arm_model);
    print_step("SafetyFilter::new (two arms moved in)", steps.filter);
    print_step("policy views of one arm agent", steps.policy);
    print_step("Controller::new (parsed payload)", steps.controller_new);
    print_step("Controller::from_bytes (result to the caller)", steps.from_bytes);
    let (hash, cycle_stack) = stack::measure(cycles, (&mut *controller, left));
    hprintln!(
        "stack, {} cycles alone: {} B high-water mark ({} B from the top of RAM)",
        golden::CYCLES,
        cycle_stack.used,
        cycle_stack.from_top
    );
    controller.reset();
    let (again, timing) = cycles_timed(controller, left);
    hprintln!(
        "SysTick ticks per cycle: mean {}, max {}",
        timing.total / u64::from(golden::CYCLES.max(1)),
        timing.max
    );
    hprintln!("cycles: {}", golden::CYCLES);
    hprintln!("hash: {:016x}", hash);
    let sqrt_same = sqrt_is_libms();
    hprintln!(
        "sqrt: marc_ik::real::sqrt (vsqrt.f32) {} libm's sqrtf at {} f32 values",
        if sqrt_same { "equals" } else { "DIFFERS from" },
        SQRT_SAMPLES
    );
    let ok = hash == golden::EXPECTED_HASH && sqrt_same;
    if ok {
        hprintln!("hash matches the host's {:016x}", golden::EXPECTED_HASH);
    } else {
        hprintln!("hash differs from the host's {:016x}", golden::EXPECTED_HASH);
    }
    if again != hash {
        hprintln!("rerun after Controller::reset differs: hash {:016x}", again);
    }
    debug::exit(if ok && again == hash { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    halt()
}

/// Where the image ends (semihosting exit returns only when no debugger or QEMU listens).
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

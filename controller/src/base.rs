//! The wheeled base: four steerable wheels, and the map between the wheel agent's command
//! (steer angles and wheel speeds) and the base twist `(vx, vy, ω)` the safety filter reasons
//! about.
//!
//! Wheel `i` at `(x_i, y_i)` in the base frame, steered to `θ_i` and spinning at `s_i` (rad/s,
//! radius `r`) moves its contact point at `r·s_i·(cos θ_i, sin θ_i)`. A rigid twist moves that
//! point at `(vx − ω y_i, vy + ω x_i)`. [`twist_of`] is the least-squares twist of a command
//! (exact when the wheels agree); [`wheels_for`] the command that realises a twist, each steer
//! angle kept within ±π/2 by reversing the wheel, the nearer of the two when possible.

use crate::task::WHEEL_ACTION_DIM;

/// One steerable wheel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelSpec {
    /// Steer axis position in the base frame `(x, y)`, m.
    pub position: [f64; 2],
    /// Wheel radius, m.
    pub radius: f64,
    /// Steer limit: the angle stays within `±steer_limit`, rad.
    pub steer_limit: f64,
    /// Wheel speed limit, rad/s.
    pub speed_limit: f64,
}

/// Wheels of the base, in the command's order: front left, front right, rear left, rear right.
pub const WHEELS: usize = 4;

/// The shipped base (`marc_robot.urdf`: steer joints at (±0.32, ±0.30), radius 0.15 m, steer
/// ±90°, 20 rad/s); a test in the harness checks these against the URDF.
pub const SHIPPED_WHEELS: [WheelSpec; WHEELS] = {
    const fn wheel(x: f64, y: f64) -> WheelSpec {
        WheelSpec {
            position: [x, y],
            radius: 0.15,
            steer_limit: core::f64::consts::FRAC_PI_2,
            speed_limit: 20.0,
        }
    }
    [wheel(0.32, 0.30), wheel(0.32, -0.30), wheel(-0.32, 0.30), wheel(-0.32, -0.30)]
};

/// The least-squares base twist `(vx, vy, ω)` (m/s, m/s, rad/s, base frame) of a wheel command
/// `[θ1..θ4, s1..s4]`.
pub fn twist_of(wheels: &[WheelSpec; WHEELS], command: &[f32; WHEEL_ACTION_DIM]) -> [f32; 3] {
    let (steer, speed) = command.split_at(WHEELS);
    // About the wheels' centroid the normal equations decouple.
    let n = WHEELS as f32;
    let (mut cx, mut cy) = (0.0f32, 0.0f32);
    for w in wheels {
        cx += w.position[0] as f32;
        cy += w.position[1] as f32;
    }
    let (cx, cy) = (cx / n, cy / n);
    let (mut vx, mut vy, mut moment, mut inertia) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for ((w, &theta), &s) in wheels.iter().zip(steer.iter()).zip(speed.iter()) {
        let v = w.radius as f32 * s;
        let (ux, uy) = (v * libm::cosf(theta), v * libm::sinf(theta));
        let (x, y) = (w.position[0] as f32 - cx, w.position[1] as f32 - cy);
        vx += ux;
        vy += uy;
        moment += x * uy - y * ux;
        inertia += x * x + y * y;
    }
    let omega = if inertia > 0.0 { moment / inertia } else { 0.0 };
    let (vx, vy) = (vx / n, vy / n);
    // Back from the centroid to the base origin: v_o = v_c − ω × c.
    [vx + omega * cy, vy - omega * cx, omega]
}

/// The wheel command that realises `twist` (base frame), starting from the current steer
/// angles `steer` (rad): per wheel the contact velocity's direction, reversed when that keeps
/// the angle within its limit or nearer the current one; a wheel that need not move keeps its
/// angle.
pub fn wheels_for(
    wheels: &[WheelSpec; WHEELS],
    twist: &[f32; 3],
    steer: &[f32; WHEELS],
) -> [f32; WHEEL_ACTION_DIM] {
    let [vx, vy, omega] = *twist;
    let mut out = [0.0f32; WHEEL_ACTION_DIM];
    let (angles, speeds) = out.split_at_mut(WHEELS);
    for (((w, &now), angle), speed) in
        wheels.iter().zip(steer.iter()).zip(angles.iter_mut()).zip(speeds.iter_mut())
    {
        let (x, y) = (w.position[0] as f32, w.position[1] as f32);
        let (ux, uy) = (vx - omega * y, vy + omega * x);
        let v = marc_ik::real::sqrt(ux * ux + uy * uy);
        if !(v > 1e-6) {
            *angle = now;
            *speed = 0.0;
            continue;
        }
        let limit = w.steer_limit as f32;
        let forward = libm::atan2f(uy, ux);
        let backward =
            if forward > 0.0 { forward - core::f32::consts::PI } else { forward + core::f32::consts::PI };
        let fits = |a: f32| a >= -limit && a <= limit;
        let use_forward = match (fits(forward), fits(backward)) {
            (true, false) => true,
            (false, true) => false,
            // Both within the limit (only at ±limit exactly) or neither: the nearer one.
            _ => (forward - now).abs() <= (backward - now).abs(),
        };
        let (a, sign) = if use_forward { (forward, 1.0) } else { (backward, -1.0) };
        *angle = a.clamp(-limit, limit);
        *speed = sign * v / w.radius as f32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn straight_ahead_sideways_and_turning_on_the_spot() {
        let w = &SHIPPED_WHEELS;
        // All wheels straight at 10 rad/s: 1.5 m/s forward.
        assert!(close(&twist_of(w, &[0.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 10.0]), &[1.5, 0.0, 0.0], 1e-6));
        // Steered 90° left: sideways.
        let q = core::f32::consts::FRAC_PI_2;
        assert!(close(&twist_of(w, &[q, q, q, q, 2.0, 2.0, 2.0, 2.0]), &[0.0, 0.3, 0.0], 1e-6));
        // Turning on the spot at 0.5 rad/s: every wheel tangent to its circle.
        let cmd = wheels_for(w, &[0.0, 0.0, 0.5], &[0.0; 4]);
        assert!(close(&twist_of(w, &cmd), &[0.0, 0.0, 0.5], 1e-6), "{cmd:?}");
        // A twist of zero keeps the steer angles and stops the wheels.
        assert_eq!(wheels_for(w, &[0.0; 3], &[0.1, 0.2, 0.3, 0.4]), [0.1, 0.2, 0.3, 0.4, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn any_twist_round_trips_within_the_steer_limits() {
        let mut state = 0x5EED_u64;
        let mut uniform = move |lo: f32, hi: f32| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((state >> 40) as f32 / (1u64 << 24) as f32)
        };
        for _ in 0..10_000 {
            let twist = [uniform(-1.0, 1.0), uniform(-1.0, 1.0), uniform(-2.0, 2.0)];
            let steer = [uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1.5, 1.5)];
            let cmd = wheels_for(&SHIPPED_WHEELS, &twist, &steer);
            for (a, w) in cmd.iter().take(WHEELS).zip(SHIPPED_WHEELS.iter()) {
                assert!(a.abs() <= w.steer_limit as f32 + 1e-6, "steer {a}");
            }
            let back = twist_of(&SHIPPED_WHEELS, &cmd);
            assert!(close(&back, &twist, 2e-5), "{twist:?} -> {cmd:?} -> {back:?}");
        }
    }
}

/* The golden self-test stream and its hash in C: shared by golden.c (host) and
 * ../qemu/main.c (Cortex-M4F under QEMU).
 *
 * The stream is marc_controller::selftest's (controller/src/selftest.rs): a kinematic loop at
 * MARC_SELFTEST_PERIOD_US (each command's joint targets and velocities become the next frame's
 * joint angles and velocities), a NaN joint angle at MARC_SELFTEST_NAN_CYCLE and a repeated
 * sequence number at MARC_SELFTEST_REPEAT_CYCLE. The library gives the first frame and the box
 * task's target edits (they need the arm's forward kinematics); the loop, the bad frames and
 * the FNV-1a 64 hash of every command (selftest::hash_command, field by field) are here. */
#ifndef MARC_GOLDEN_STREAM_H
#define MARC_GOLDEN_STREAM_H

#include "marc_controller.h"

#include <string.h>

/* The FNV-1a 64 offset basis. */
#define GOLDEN_FNV64_START UINT64_C(0xCBF29CE484222325)

static uint64_t fnv1a64(uint64_t h, const uint8_t *bytes, size_t n) {
    for (size_t i = 0; i < n; i++) {
        h ^= bytes[i];
        h *= UINT64_C(0x00000100000001B3);
    }
    return h;
}

/* Little-endian bytes, whatever the host's order (as Rust's to_le_bytes). */
static uint64_t fnv_u32(uint64_t h, uint32_t v) {
    const uint8_t b[4] = {(uint8_t)v, (uint8_t)(v >> 8), (uint8_t)(v >> 16), (uint8_t)(v >> 24)};
    return fnv1a64(h, b, sizeof b);
}

static uint64_t fnv_u16(uint64_t h, uint16_t v) {
    const uint8_t b[2] = {(uint8_t)v, (uint8_t)(v >> 8)};
    return fnv1a64(h, b, sizeof b);
}

static uint32_t f32_bits(float f) {
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

/* marc_controller::selftest::hash_command over the C mirror. */
static uint64_t hash_command(uint64_t h, const MarcCommandFrame *c) {
    h = fnv_u32(h, c->sequence);
    for (int arm = 0; arm < MARC_ARMS; arm++)
        for (int j = 0; j < MARC_ARM_DOF; j++) h = fnv_u32(h, f32_bits(c->arm_q_target[arm][j]));
    for (int arm = 0; arm < MARC_ARMS; arm++)
        for (int j = 0; j < MARC_ARM_DOF; j++) h = fnv_u32(h, f32_bits(c->arm_qdot[arm][j]));
    for (int w = 0; w < MARC_WHEELS; w++) h = fnv_u32(h, f32_bits(c->wheels[w]));
    const MarcCycleStatus *s = &c->status;
    const uint8_t grip[4] = {c->gripper_closed[0], c->gripper_closed[1], s->phases[0], s->phases[1]};
    h = fnv1a64(h, grip, sizeof grip);
    const uint8_t qp[5] = {s->policy_step, s->filter_outcome, s->active_constraints, s->pairs_in_qp,
                           s->intervened};
    h = fnv1a64(h, qp, sizeof qp);
    h = fnv_u16(h, s->iterations);
    h = fnv_u32(h, f32_bits(s->smallest_distance_m));
    return fnv_u32(h, s->faults);
}

/* Called with each cycle's command; return non-zero to stop the run. */
typedef int (*golden_observe)(uint32_t cycle, const MarcCommandFrame *command, void *context);

/* Runs `cycles` cycles of the stream through `ctl` from its current state; the hash of every
 * command goes to *hash. Returns MARC_STATUS_OK or the first error (the run stops there). */
static MarcStatus golden_run(MarcController *ctl, uint32_t cycles, uint64_t *hash,
                             golden_observe observe, void *context) {
    MarcSensorFrame frame;
    MarcStatus st = marc_selftest_first_frame(ctl, &frame);
    if (st != MARC_STATUS_OK) return st;
    const uint32_t nan_bits = UINT32_C(0x7FC00000); /* Rust's f32::NAN */
    float nan;
    memcpy(&nan, &nan_bits, sizeof nan);
    uint64_t h = GOLDEN_FNV64_START;
    for (uint32_t k = 0; k < cycles; k++) {
        st = marc_selftest_update_targets(ctl, k, &frame);
        if (st != MARC_STATUS_OK) return st;
        MarcSensorFrame sent = frame;
        if (k == MARC_SELFTEST_NAN_CYCLE) sent.arm_q[1][3] = nan;
        if (k == MARC_SELFTEST_REPEAT_CYCLE) sent.sequence = frame.sequence ? frame.sequence - 1 : 0;
        MarcCommandFrame cmd;
        st = marc_controller_step(ctl, &sent, &cmd);
        if (st != MARC_STATUS_OK) return st;
        if (observe && observe(k, &cmd, context)) break;
        h = hash_command(h, &cmd);
        /* The arms go where they were told; the next frame comes one period later. */
        memcpy(frame.arm_q, cmd.arm_q_target, sizeof frame.arm_q);
        memcpy(frame.arm_qdot, cmd.arm_qdot, sizeof frame.arm_qdot);
        frame.sequence += 1;
        frame.timestamp_us += MARC_SELFTEST_PERIOD_US;
    }
    *hash = h;
    return MARC_STATUS_OK;
}

#endif /* MARC_GOLDEN_STREAM_H */

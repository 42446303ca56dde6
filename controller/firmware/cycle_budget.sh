#!/usr/bin/env bash
# The cycle budget on the target: builds the firmware images (release, locked) and runs
# `cycle_budget` under QEMU's mps2-an386 with `-icount shift=0` (deterministic: one
# instruction is 1 ns of virtual time, a SysTick tick 40 instructions). The image replays the
# recorded episodes of all four tasks (streams/*.frames) with the shipped bundles, prints per
# task the mean, p50, p99 and worst instructions per cycle, the stages of the slowest cycles and
# each stage's mean and worst, and exits 1 when a task's worst cycle is over its budget, naming
# the stage that took most of it (README, "Cycle budget"). About 15 s of QEMU.
# Usage: controller/firmware/cycle_budget.sh [--no-build]
set -euo pipefail
cd "$(dirname "$0")"
if [[ "${1:-}" != "--no-build" ]]; then
    cargo build --release --locked
fi
command -v qemu-system-arm >/dev/null || { echo "qemu-system-arm is not installed" >&2; exit 1; }
timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
    -semihosting-config enable=on,target=native -icount shift=0 \
    -kernel target/thumbv7em-none-eabihf/release/cycle_budget

#!/usr/bin/env bash
# The C ABI's checks (.ci/run calls this; developers run it too: `bash controller/ffi/check.sh`):
#  1. the committed header is what cbindgen generates from the source today;
#  2. the thumbv7em static library, built with fat LTO and the panic-never feature, links with
#     --gc-sections and every function of the header kept as a root: it links only if no panic
#     is reachable from any entry point; its flash cost is printed;
#  3. examples/golden.c, built with the system C compiler against the host library, prints the
#     golden 10k-cycle hash the Rust test asserts for both golden bundles, and the Rust run's
#     hash for every shipped bundle;
#  4. where arm-none-eabi-gcc and qemu-system-arm are installed: qemu/main.c linked with the
#     library from step 2 boots on QEMU's mps2-an386 and exits 0 on the golden hash.
# Needs: cbindgen (>= 0.28) on PATH, the thumbv7em-none-eabihf target, cc.
set -euo pipefail
cd "$(dirname "$0")/../.."
ffi=controller/ffi
out=target/marc-ffi
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "--- header: include/marc_controller.h is cbindgen's output"
(cd "$ffi" && cbindgen --quiet --config cbindgen.toml --output "$tmp/marc_controller.h")
if ! diff -u "$ffi/include/marc_controller.h" "$tmp/marc_controller.h"; then
    echo "the committed header is stale: run (cd $ffi && cbindgen --config cbindgen.toml --output include/marc_controller.h)" >&2
    exit 1
fi
# The functions of the header: the library's entry points.
mapfile -t entry_points < <(grep -oE '\bmarc_[a-z_]+\(' "$ffi/include/marc_controller.h" | tr -d '(' | sort -u)
echo "${#entry_points[@]} entry points: ${entry_points[*]}"

echo "--- thumbv7em: fat LTO staticlib with the panic-never handler; link every entry point"
# `cargo rustc --crate-type staticlib`: with rlib among a build's crate types rustc does no LTO,
# and without LTO bounds checks that inlining would remove survive (this link then fails).
cargo rustc --locked -q -p marc-controller-ffi --target thumbv7em-none-eabihf --release \
    --features panic-never --crate-type staticlib
lib="$out/thumbv7em/libmarc_controller_ffi.a"
mkdir -p "$(dirname "$lib")"
cp target/thumbv7em-none-eabihf/release/libmarc_controller_ffi.a "$lib"
lld="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin/rust-lld"
roots=()
for s in "${entry_points[@]}"; do roots+=(-u "$s"); done
# An unreachable panic handler is discarded with its call to marc_ffi_must_not_panic, which is
# defined nowhere: "undefined symbol: marc_ffi_must_not_panic" means a panic path survived
# (--why-live names the chain that keeps it).
if ! "$lld" -flavor gnu --gc-sections -e marc_controller_step "${roots[@]}" \
    -o "$out/entry-points.elf" "$lib" 2>"$tmp/lld.err"; then
    cat "$tmp/lld.err" >&2
    "$lld" -flavor gnu --gc-sections -e marc_controller_step "${roots[@]}" \
        --why-live='*rust_begin_unwind*' -o /dev/null "$lib" 2>&1 | head -20 >&2 || true
    echo "a panic is reachable from the C ABI's entry points" >&2
    exit 1
fi
echo "panic-never: no panic reachable from the ${#entry_points[@]} entry points"
size_tool=$(command -v arm-none-eabi-size || command -v llvm-size || command -v size)
echo "flash cost of the library (everything the entry points reach; $size_tool -A $out/entry-points.elf):"
"$size_tool" -A "$out/entry-points.elf" | awk '$1 ~ /^\.(text|rodata|data|bss|ARM\.exidx)$/'

echo "--- host: examples/golden.c against the host library"
cargo build --locked -q -p marc-controller-ffi
cc -std=c11 -O2 -Wall -Wextra -Werror -pedantic -I"$ffi/include" "$ffi/examples/golden.c" \
    target/debug/libmarc_controller_ffi.a -lpthread -ldl -lm -o "$out/golden"
# The expected hashes: the ones controller/tests/controller_step.rs asserts (GOLDEN_HASHES, for
# golden-bolt-pick-place and golden-box-transport), read from there so there is one copy.
mapfile -t golden < <(sed -n 's/^const GOLDEN_HASHES: \[u64; 2\] = \[\(.*\)\];/\1/p' \
    controller/tests/controller_step.rs | tr -d ' _' | tr ',' '\n' | sed 's/^0x//')
[[ ${#golden[@]} == 2 ]] || { echo "GOLDEN_HASHES not found in controller_step.rs" >&2; exit 1; }
"$out/golden" controller/tests/data/golden-bolt-pick-place.bundle "${golden[0]}"
"$out/golden" controller/tests/data/golden-box-transport.bundle "${golden[1]}" | tail -n 2
cargo build --locked -q -p marc-controller-ffi --example selftest_hash
for b in policy-export/bundles/*.bundle; do
    rust=$(target/debug/examples/selftest_hash "$b" | sed -n 's/^hash: //p')
    "$out/golden" "$b" "$rust" | tail -n 1
done

echo "--- QEMU mps2-an386: qemu/main.c linked with the panic-never library"
if ! command -v arm-none-eabi-gcc >/dev/null || ! command -v qemu-system-arm >/dev/null; then
    echo "arm-none-eabi-gcc or qemu-system-arm not installed: the C firmware is not built or run"
    exit 0
fi
elf="$out/marc-ffi-qemu.elf"
arm-none-eabi-gcc -std=c11 -Os -Wall -Wextra -Werror -mcpu=cortex-m4 -mthumb -mfloat-abi=hard \
    -mfpu=fpv4-sp-d16 -ffreestanding -ffunction-sections -fdata-sections -nostdlib -Wa,--noexecstack \
    -I"$ffi/include" -I"$ffi/examples" -Wa,-I"controller/tests/data" \
    -DEXPECTED_HASH="0x${golden[0]}" -T "$ffi/qemu/link.ld" -Wl,--gc-sections \
    "$ffi/qemu/main.c" "$ffi/qemu/bundle.S" "$lib" -lgcc -o "$elf"
echo "image sections (arm-none-eabi-size -A $elf; the bundle is 71,379 B of .rodata):"
arm-none-eabi-size -A "$elf" | awk '$1 ~ /^\.(vectors|text|rodata|data|bss|ARM\.exidx)$/'
timeout 300 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic -monitor none \
    -semihosting-config enable=on,target=native -kernel "$elf"
echo "QEMU: golden hash, exit 0"

#!/usr/bin/env bash
# Builds the firmware example (release, locked) and prints its section sizes in bytes.
#
# Tool, first found: `cargo size` (cargo-binutils + rustup's llvm-tools), arm-none-eabi-size
# (Debian's binutils-arm-none-eabi), llvm-size, readelf (binutils: reads ARM ELF too).
# Exits 1 when the flash total is over FLASH_BUDGET (bytes; default 262,144, a 256 KiB part).
# Usage: controller/firmware/report.sh [--no-build]
set -euo pipefail
cd "$(dirname "$0")"

elf=target/thumbv7em-none-eabihf/release/marc-firmware-example
if [[ "${1:-}" != "--no-build" ]]; then
    cargo build --release --locked
fi
[[ -f "$elf" ]] || { echo "no $elf: build first" >&2; exit 1; }

# "name size" lines, sizes in decimal, from `size -A`-style output.
from_size_a() { awk '$1 ~ /^\./ { print $1, $2 }'; }

if cargo size --version >/dev/null 2>&1 && cargo size --release --locked -- -A >/dev/null 2>&1; then
    tool="cargo size"
    table=$(cargo size --release --locked -- -A 2>/dev/null | from_size_a)
elif command -v arm-none-eabi-size >/dev/null; then
    tool="arm-none-eabi-size"
    table=$(arm-none-eabi-size -A "$elf" | from_size_a)
elif command -v llvm-size >/dev/null; then
    tool="llvm-size"
    table=$(llvm-size -A "$elf" | from_size_a)
elif command -v readelf >/dev/null; then
    tool="readelf -S"
    # "  [ 1] .text  PROGBITS  addr off size ...": drop the "[ n]" index, size is field 5 (hex).
    table=$(readelf -S -W "$elf" | sed -nE 's/^ *\[ *[0-9]+\] +//p' \
        | while read -r name _type _addr _off size _; do
            if [[ "$name" == .* ]]; then echo "$name $((16#$size))"; fi
        done)
else
    echo "no size tool found (cargo size, arm-none-eabi-size, llvm-size, readelf)" >&2
    exit 1
fi

get() { awk -v s="$1" '$1 == s { print $2; found = 1 } END { if (!found) print 0 }' <<<"$table"; }
vt=$(get .vector_table) text=$(get .text) rodata=$(get .rodata) data=$(get .data)
bss=$(get .bss) uninit=$(get .uninit)

echo "section sizes of $elf (bytes, by $tool):"
printf '  %-14s %8d\n' .vector_table "$vt" .text "$text" .rodata "$rodata" .data "$data" \
    .bss "$bss" .uninit "$uninit"
printf '  %-14s %8d  (vector table + text + rodata + data)\n' flash $((vt + text + rodata + data))
printf '  %-14s %8d  (data + bss + uninit; the stack is the rest of RAM)\n' "static RAM" \
    $((data + bss + uninit))

# The flash goal: a 256 KiB Cortex-M4F part (override with FLASH_BUDGET=bytes). The example
# holds everything `panic_never` holds and the reporting besides, so it is the one checked.
budget=${FLASH_BUDGET:-262144}
flash=$((vt + text + rodata + data))
if ((flash > budget)); then
    echo "flash $flash B is over the budget of $budget B by $((flash - budget)) B" >&2
    exit 1
fi
echo "  within the flash budget of $budget B ($((budget - flash)) B to spare)"

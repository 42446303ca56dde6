#!/usr/bin/env bash
# Builds the firmware images (release, locked) and prints the section sizes in bytes of the
# example and of wire_loop.
#
# Tool, first found: `cargo size` (cargo-binutils + rustup's llvm-tools), arm-none-eabi-size
# (Debian's binutils-arm-none-eabi), llvm-size, readelf (binutils: reads ARM ELF too).
# Exits 1 when either one's flash total is over FLASH_BUDGET (bytes; default 262,144, a 256 KiB part).
# Usage: controller/firmware/report.sh [--no-build]
set -euo pipefail
cd "$(dirname "$0")"

dir=target/thumbv7em-none-eabihf/release
if [[ "${1:-}" != "--no-build" ]]; then
    cargo build --release --locked
fi

# "name size" lines, sizes in decimal, from `size -A`-style output.
from_size_a() { awk '$1 ~ /^\./ { print $1, $2 }'; }

if cargo size --version >/dev/null 2>&1 &&
    cargo size --release --locked --bin marc-firmware-example -- -A >/dev/null 2>&1; then
    tool="cargo size"
elif command -v arm-none-eabi-size >/dev/null; then
    tool="arm-none-eabi-size"
elif command -v llvm-size >/dev/null; then
    tool="llvm-size"
elif command -v readelf >/dev/null; then
    tool="readelf -S"
else
    echo "no size tool found (cargo size, arm-none-eabi-size, llvm-size, readelf)" >&2
    exit 1
fi

# The section table of binary $1 ("name size" lines).
table_of() {
    local elf=$dir/$1
    case $tool in
        "cargo size") cargo size --release --locked --bin "$1" -- -A 2>/dev/null | from_size_a ;;
        arm-none-eabi-size) arm-none-eabi-size -A "$elf" | from_size_a ;;
        llvm-size) llvm-size -A "$elf" | from_size_a ;;
        *)
            # "  [ 1] .text  PROGBITS  addr off size ...": drop the "[ n]" index, size is field 5 (hex).
            readelf -S -W "$elf" | sed -nE 's/^ *\[ *[0-9]+\] +//p' \
                | while read -r name _type _addr _off size _; do
                    if [[ "$name" == .* ]]; then echo "$name $((16#$size))"; fi
                done
            ;;
    esac
}

# The flash goal: a 256 KiB Cortex-M4F part (override with FLASH_BUDGET=bytes). The example
# holds everything `panic_never` holds and the reporting besides; `wire_loop` holds the
# controller, the wire codec and its own bundle (chosen at build time): both are checked.
budget=${FLASH_BUDGET:-262144}
over=0
for bin in marc-firmware-example wire_loop; do
    elf=$dir/$bin
    [[ -f "$elf" ]] || { echo "no $elf: build first" >&2; exit 1; }
    table=$(table_of "$bin")
    get() { awk -v s="$1" '$1 == s { print $2; found = 1 } END { if (!found) print 0 }' <<<"$table"; }
    vt=$(get .vector_table) text=$(get .text) rodata=$(get .rodata) data=$(get .data)
    bss=$(get .bss) uninit=$(get .uninit)

    echo "section sizes of $elf (bytes, by $tool):"
    printf '  %-14s %8d\n' .vector_table "$vt" .text "$text" .rodata "$rodata" .data "$data" \
        .bss "$bss" .uninit "$uninit"
    printf '  %-14s %8d  (vector table + text + rodata + data)\n' flash $((vt + text + rodata + data))
    printf '  %-14s %8d  (data + bss + uninit; the stack is the rest of RAM)\n' "static RAM" \
        $((data + bss + uninit))
    flash=$((vt + text + rodata + data))
    if ((flash > budget)); then
        echo "flash $flash B of $bin is over the budget of $budget B by $((flash - budget)) B" >&2
        over=1
    else
        echo "  within the flash budget of $budget B ($((budget - flash)) B to spare)"
    fi
done
exit $over

#!/usr/bin/env bash
# Instructions per control cycle, counted by valgrind's callgrind (deterministic: the same on
# every run of the same binary, unlike time). Each part runs 0 and N times; the difference over
# N is the per-call count, without the setup.
#
#   bash benches/instructions.sh            # all parts, N = 2000
#   N=500 bash benches/instructions.sh box  # one part
#   bash benches/instructions.sh --filter   # the safety filter's crowded case (filter, assembly, solve)
#   N=1 bash benches/instructions.sh replay-box-transport   # a task's recorded episodes, whole
#                                           # (divide by its cycles: controller/firmware/README.md)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
n=${N:-2000}
bench=control_cycle
default_parts=(two-arm-decision box-decision two-arm box policy)
if [ "${1:-}" = "--filter" ]; then
    shift
    bench=safety_filter
    default_parts=(filter assembly solve)
fi
bin=$(cargo bench --bench "$bench" --no-run --message-format=json 2>/dev/null |
    sed -n "s/.*\"executable\":\"\([^\"]*$bench[^\"]*\)\".*/\1/p" | tail -1)
[ -x "$bin" ] || { echo "bench binary not found" >&2; exit 1; }
count() {
    MARC_COUNT="$1:$2" valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" 2>&1 |
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=("${default_parts[@]}")
printf '| part | instructions per call |\n|---|---|\n'
for part in "${parts[@]}"; do
    base=$(count "$part" 0)
    total=$(count "$part" "$n")
    printf '| %s | %d |\n' "$part" $(( (total - base) / n ))
done

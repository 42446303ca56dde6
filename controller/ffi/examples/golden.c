/* The golden 10,000-cycle self-test in C, through the public step API (golden_stream.h).
 *
 * Reads a bundle file into memory, sets up a controller in static storage, runs the scripted
 * sensor stream of marc_controller::selftest and prints the FNV-1a 64 hash of every command:
 * the hash the Rust test golden_10k_cycle_hash asserts, for the same bundle.
 *
 * Usage: golden BUNDLE [EXPECTED_HASH_HEX]
 * Prints the hash; exits 1 on any error, and when EXPECTED_HASH_HEX is given and differs.
 * Build (from the repository root, after `cargo build -p marc-controller-ffi`):
 *   cc -std=c11 -Wall -Wextra -Werror -Icontroller/ffi/include controller/ffi/examples/golden.c \
 *      target/debug/libmarc_controller_ffi.a -lpthread -ldl -lm -o target/golden
 */
#include "golden_stream.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>

/* The controller's storage: static, as firmware would have it; init checks that it is large
 * and aligned enough (MARC_STATUS_STORAGE_TOO_SMALL / MARC_STATUS_MISALIGNED otherwise). */
static _Alignas(16) unsigned char storage[128 * 1024];

static int fail(const char *what, MarcStatus status) {
    fprintf(stderr, "%s: %s (status %d)\n", what, marc_status_message(status), (int)status);
    return 1;
}

/* Prints the cycles that gave the hold command, with their fault names. */
static int report_holds(uint32_t cycle, const MarcCommandFrame *cmd, void *context) {
    if (cmd->status.faults & MARC_FAULTS_FORCING_HOLD) {
        *(unsigned *)context += 1;
        printf("cycle %" PRIu32 ": hold command, faults", cycle);
        for (uint32_t bit = 0; bit < MARC_FAULT_BITS; bit++)
            if (cmd->status.faults & (UINT32_C(1) << bit)) printf(" [%s]", marc_fault_name(bit));
        printf("\n");
    }
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s BUNDLE [EXPECTED_HASH_HEX]\n", argv[0]);
        return 2;
    }
    /* The bundle: read into memory; the controller borrows it, so it lives until the end. */
    FILE *f = fopen(argv[1], "rb");
    if (!f) {
        perror(argv[1]);
        return 1;
    }
    static uint8_t bundle[1 << 20];
    size_t bundle_len = fread(bundle, 1, sizeof bundle, f);
    int too_long = !feof(f);
    fclose(f);
    if (too_long) {
        fprintf(stderr, "%s: larger than %zu bytes\n", argv[1], sizeof bundle);
        return 1;
    }

    /* Bad arguments give their codes (tests/abi.rs has the full set). */
    MarcController *ctl = NULL;
    const struct {
        void *storage;
        size_t size;
        const uint8_t *bundle;
        size_t len;
        MarcStatus expected;
    } bad[] = {
        {NULL, sizeof storage, bundle, bundle_len, MARC_STATUS_NULL_POINTER},
        {storage, sizeof storage, NULL, bundle_len, MARC_STATUS_NULL_POINTER},
        {storage + 1, sizeof storage - 1, bundle, bundle_len, MARC_STATUS_MISALIGNED},
        {storage, marc_controller_storage_size() - 1, bundle, bundle_len, MARC_STATUS_STORAGE_TOO_SMALL},
        {storage, sizeof storage, bundle, bundle_len - 1, MARC_STATUS_BUNDLE_TRUNCATED},
        {storage, sizeof storage, storage, 64, MARC_STATUS_OVERLAP},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        MarcStatus got = marc_controller_init(bad[i].storage, bad[i].size, bad[i].bundle, bad[i].len, &ctl);
        if (got != bad[i].expected || ctl != NULL) {
            fprintf(stderr, "bad init %zu: status %d (%s), expected %d\n", i, (int)got,
                    marc_status_message(got), (int)bad[i].expected);
            return 1;
        }
    }
    MarcCommandFrame cmd;
    MarcSensorFrame zero = {0};
    if (marc_controller_step((MarcController *)(void *)storage, &zero, &cmd) != MARC_STATUS_NOT_INITIALISED ||
        marc_controller_step(NULL, &zero, &cmd) != MARC_STATUS_NULL_POINTER) {
        fprintf(stderr, "step on bad controller pointers did not give its codes\n");
        return 1;
    }

    MarcStatus st = marc_controller_init(storage, sizeof storage, bundle, bundle_len, &ctl);
    if (st != MARC_STATUS_OK) return fail("marc_controller_init", st);
    uint8_t task = 0;
    st = marc_controller_task(ctl, &task);
    if (st != MARC_STATUS_OK) return fail("marc_controller_task", st);
    printf("bundle %s (%zu B), task %u; storage %zu B, aligned to %zu B\n", argv[1], bundle_len,
           (unsigned)task, marc_controller_storage_size(), marc_controller_storage_align());

    uint64_t h = 0;
    unsigned held = 0;
    st = golden_run(ctl, MARC_SELFTEST_CYCLES, &h, report_holds, &held);
    if (st != MARC_STATUS_OK) return fail("golden run", st);
    printf("cycles: %u, hold commands: %u\n", (unsigned)MARC_SELFTEST_CYCLES, held);
    printf("hash: %016" PRIx64 "\n", h);
    /* Reset gives the same run again. */
    uint64_t again = 0;
    st = marc_controller_reset(ctl);
    if (st != MARC_STATUS_OK) return fail("marc_controller_reset", st);
    st = golden_run(ctl, MARC_SELFTEST_CYCLES, &again, NULL, NULL);
    if (st != MARC_STATUS_OK) return fail("golden run after reset", st);
    if (again != h) {
        fprintf(stderr, "after reset the hash is %016" PRIx64 "\n", again);
        return 1;
    }
    if (argc == 3) {
        uint64_t expected = strtoull(argv[2], NULL, 16);
        if (h != expected) {
            fprintf(stderr, "hash differs from the expected %016" PRIx64 "\n", expected);
            return 1;
        }
        printf("hash matches the expected %016" PRIx64 "\n", expected);
    }
    return 0;
}

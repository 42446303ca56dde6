/* A bare-metal C firmware for QEMU's mps2-an386 (Cortex-M4F) that links the thumbv7em
 * libmarc_controller_ffi.a (built with the panic-never feature: this image links only if no
 * panic is reachable from what it calls) and runs the golden 10,000-cycle self-test from the
 * bundle embedded in flash (bundle.S). It reports through semihosting (storage size, stack
 * high-water marks by painting, the hash) and exits 0 only when the hash is EXPECTED_HASH
 * (-DEXPECTED_HASH=0x...) and a rerun after marc_controller_reset gives it again.
 *
 * No C library: a vector table, a reset handler (copy .data, zero .bss, enable the FPU, which
 * the hard-float library uses), semihosting calls. Build and run: controller/ffi/check.sh. */
#include "golden_stream.h"

#ifndef EXPECTED_HASH
#error "define EXPECTED_HASH (the golden hash of the embedded bundle)"
#endif

extern const uint8_t marc_bundle_start[], marc_bundle_end[];
extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _stack_top[];

/* The controller's storage: in .bss, so the linker proves that it fits. Its size is checked at
 * run time (marc_controller_init refuses storage that is too small or misaligned). */
#define STORAGE_BYTES (32 * 1024)
static _Alignas(16) unsigned char storage[STORAGE_BYTES];

/* ---- semihosting ---- */
static int semihost(int op, const void *arg) {
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void put(const char *s) { semihost(0x04 /* SYS_WRITE0 */, s); }

static void put_hex(uint64_t v, int digits) {
    char buf[17];
    for (int i = digits - 1; i >= 0; i--, v >>= 4) buf[i] = "0123456789abcdef"[v & 0xF];
    buf[digits] = 0;
    put(buf);
}

static void put_dec(uint32_t v) {
    char buf[11];
    int i = 10;
    buf[i] = 0;
    do {
        buf[--i] = (char)('0' + v % 10);
        v /= 10;
    } while (v && i > 0);
    put(buf + i);
}

static void __attribute__((noreturn)) exit_with(int ok) {
    /* SYS_EXIT: ADP_Stopped_ApplicationExit gives QEMU exit status 0; RunTimeErrorUnknown 1. */
    static const uint32_t success = 0x20026, failure = 0x20023;
    for (;;) semihost(0x18, (const void *)(uintptr_t)(ok ? success : failure));
}

/* ---- stack high-water mark, by painting ---- */
#define PAINT UINT32_C(0xFFC05AFE)

static inline uintptr_t sp(void) {
    uintptr_t v;
    __asm__ volatile("mov %0, sp" : "=r"(v));
    return v;
}

/* Paints from the end of .bss up to 256 bytes below the caller's stack pointer. */
static void __attribute__((noinline)) paint(uintptr_t caller_sp) {
    for (volatile uint32_t *p = _ebss; (uintptr_t)p < caller_sp - 256; p++) *p = PAINT;
}

/* Bytes from the top of RAM down to the lowest word that is no longer paint. */
static uint32_t used_from_top(void) {
    const uint32_t *p = _ebss;
    while (p < _stack_top && *p == PAINT) p++;
    return (uint32_t)((uintptr_t)_stack_top - (uintptr_t)p);
}

static void report(const char *what, MarcStatus st) {
    put(what);
    put(": ");
    put(marc_status_message(st));
    put("\n");
}

int main(void) {
    put("marc-controller-ffi C firmware (mps2-an386, Cortex-M4F)\n");
    put("storage: ");
    put_dec((uint32_t)marc_controller_storage_size());
    put(" B (static buffer ");
    put_dec(STORAGE_BYTES);
    put(" B), aligned to ");
    put_dec((uint32_t)marc_controller_storage_align());
    put(" B; bundle ");
    put_dec((uint32_t)(marc_bundle_end - marc_bundle_start));
    put(" B in flash\n");

    MarcController *ctl = NULL;
    paint(sp());
    MarcStatus st = marc_controller_init(storage, sizeof storage, marc_bundle_start,
                                         (size_t)(marc_bundle_end - marc_bundle_start), &ctl);
    uint32_t init_stack = used_from_top();
    if (st != MARC_STATUS_OK) {
        report("marc_controller_init", st);
        exit_with(0);
    }
    uint64_t h = 0, again = 0;
    paint(sp());
    st = golden_run(ctl, MARC_SELFTEST_CYCLES, &h, NULL, NULL);
    uint32_t run_stack = used_from_top();
    if (st != MARC_STATUS_OK) {
        report("golden run", st);
        exit_with(0);
    }
    put("stack from the top of RAM: init ");
    put_dec(init_stack);
    put(" B, 10,000 cycles ");
    put_dec(run_stack);
    put(" B\n");
    put("hash: ");
    put_hex(h, 16);
    put("\n");
    st = marc_controller_reset(ctl);
    if (st == MARC_STATUS_OK) st = golden_run(ctl, MARC_SELFTEST_CYCLES, &again, NULL, NULL);
    if (st != MARC_STATUS_OK) {
        report("rerun after reset", st);
        exit_with(0);
    }
    int ok = h == (uint64_t)EXPECTED_HASH && again == h;
    put(ok ? "hash matches the expected " : "hash differs from the expected ");
    put_hex((uint64_t)EXPECTED_HASH, 16);
    put(again == h ? "; the rerun after reset gives it again\n" : "; the rerun after reset differs\n");
    exit_with(ok);
}

/* ---- boot ---- */
void reset_handler(void) {
    for (uint32_t *src = _sidata, *dst = _sdata; dst < _edata;) *dst++ = *src++;
    for (uint32_t *dst = _sbss; dst < _ebss;) *dst++ = 0;
    /* CPACR: full access to CP10 and CP11 (the FPU), before any floating-point instruction. */
    *(volatile uint32_t *)0xE000ED88 |= UINT32_C(0xF) << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    main();
    exit_with(0);
}

static void fault_handler(void) {
    put("fault\n");
    exit_with(0);
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)_stack_top, /* initial stack pointer */
    reset_handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
};

/* The golden two-arm bundle in flash (.rodata): the controller borrows it in place. The path
   is found through the assembler's include path (-Wa,-I<dir of the bundle>). */
    .section .rodata.marc_bundle, "a"
    .global marc_bundle_start, marc_bundle_end
marc_bundle_start:
    .incbin "golden-bolt-pick-place.bundle"
marc_bundle_end:

/* QEMU mps2-an386 (Cortex-M4F, AN386 FPGA image): 4 MiB of code SRAM at 0, 4 MiB of SRAM at
   0x2000_0000. cortex-m-rt's link.x puts the stack at the top of RAM (_stack_start) growing down
   to the end of .bss/.uninit (_stack_end). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

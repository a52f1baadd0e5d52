/* QEMU mps2-an386 (Arm MPS2 FPGA image AN386, Cortex-M4 with FPU), DESIGN §8.
 * The DESIGN §9 budgets (flash <= 128 KiB, static RAM <= 32 KiB, stack <= 8 KiB)
 * are checked by `cargo xtask wcet`, not by these (much larger) regions. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

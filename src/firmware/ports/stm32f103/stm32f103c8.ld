/* STM32F103C8 ("Blue Pill"): 64 KB flash, 20 KB RAM (RM0008 §3.3, DS5319).
 *
 * Flash: the image in pages 0 … 55 (56 KB, of which the build allows 48 KB:
 * docs/hardware.md), pages 56 … 63 (8 KB at 0x0800'E000) reserved for an
 * uploaded sensing-table blob (FlashTableStore); the image never lands there.
 *
 * RAM: the stack first, at the bottom (0x2000'0000 up): an overflow runs
 * below RAM into reserved address space and faults (HardFault, or a lockup
 * that the watchdog ends) rather than silently corrupting .data/.bss. Then
 * .data, .bss and .noinit (kept across resets). No heap.
 */
ENTRY(Reset_Handler)

__stack_size = 2048;

MEMORY
{
  FLASH  (rx)  : ORIGIN = 0x08000000, LENGTH = 56K
  TABLES (r)   : ORIGIN = 0x0800E000, LENGTH = 8K
  RAM    (rw)  : ORIGIN = 0x20000000, LENGTH = 20K
}

/* The same area as board::kTableAreaBase/kTableAreaBytes (board.hpp). */
__table_area_start = ORIGIN(TABLES);
__table_area_size = LENGTH(TABLES);

SECTIONS
{
  .isr_vector ORIGIN(FLASH) :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
    /* The poisoned allocation functions (heap_guard.cpp): empty unless used. */
    __heap_forbidden_start = .;
    *(.heap_forbidden)
    __heap_forbidden_end = .;
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .preinit_array :
  {
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } > FLASH
  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_start = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_end = .;
  } > RAM

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  .noinit (NOLOAD) :
  {
    . = ALIGN(4);
    *(.noinit .noinit.*)
    . = ALIGN(4);
  } > RAM

  /* Destructors of statics never run (main never returns). */
  /DISCARD/ : { *(.fini_array*) *(.fini) *(.init) }

  __flash_image_end = __data_load + SIZEOF(.data);
}

ASSERT(__heap_forbidden_end == __heap_forbidden_start,
       "ropegrip: the heap is forbidden on the MCU (malloc/new/free called); -Wl,--print-gc-sections or the map file names the caller")
ASSERT(__stack_start == ORIGIN(RAM), "ropegrip: the stack must start RAM (overflow guard)")
ASSERT(__flash_image_end <= ORIGIN(TABLES), "ropegrip: the image runs into the sensing-table flash area")

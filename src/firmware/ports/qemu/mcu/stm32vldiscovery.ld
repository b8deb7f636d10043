/* The QEMU image on stm32vldiscovery (STM32F100RB): 128 KB flash, 8 KB RAM.
   Budgets (issue 6): flash <= 48 KB, RAM <= 8 KB including the stack, which
   takes all RAM above .bss and must be at least ROPEGRIP_MIN_STACK bytes. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 128K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 8K
}

ROPEGRIP_FLASH_BUDGET = 48K;
ROPEGRIP_MIN_STACK = 2K;

SECTIONS
{
  .isr_vector : ALIGN(4)
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);
  __flash_end = LOADADDR(.data) + SIZEOF(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  /* The stack: everything left, full-descending from the top of RAM. */
  __stack_limit = __bss_end;
  __stack_top = ORIGIN(RAM) + LENGTH(RAM);

  /* No heap: nothing may allocate (no_heap.cpp makes new/malloc fail to link). */
  /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) }
}

ASSERT(__flash_end - ORIGIN(FLASH) <= ROPEGRIP_FLASH_BUDGET,
       "ropegrip-qemu: flash budget of 48 KB exceeded")
ASSERT(__stack_top - __stack_limit >= ROPEGRIP_MIN_STACK,
       "ropegrip-qemu: less than 2 KB of RAM left for the stack (RAM budget 8 KB)")

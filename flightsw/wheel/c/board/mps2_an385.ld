/* Memory of QEMU's mps2-an385 (ARM AN385 application note: ZBT SSRAM1 for code at 0, SSRAM2/3 for
 * data at 0x20000000), trimmed to what a 48 MHz Cortex-M0 part of the size class offers, so a build
 * that does not fit such a part fails to link: 128 KiB flash, 16 KiB RAM. */
ENTRY(reset_handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 128K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}

STACK_BYTES = 2048;

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH

    .data : ALIGN(4)
    {
        _data_start = .;
        *(.data*)
        . = ALIGN(4);
        _data_end = .;
    } > RAM AT > FLASH
    _data_load = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        _bss_start = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        _bss_end = .;
    } > RAM

    .stack (NOLOAD) : ALIGN(8)
    {
        . += STACK_BYTES;
        _stack_top = .;
    } > RAM

    /DISCARD/ : { *(.ARM.exidx*) *(.ARM.extab*) }
}

/*
 * Start-up of the wheel controller board (QEMU mps2-an385, code built for the Cortex-M0's ARMv6-M
 * instruction set): the vector table, the reset handler that copies .data and zeroes .bss
 * (symbols of mps2_an385.ld), and the fault handlers. No heap: nothing here or in the firmware
 * allocates.
 */
#include <stdint.h>

#include "board.h"

extern uint32_t _data_start, _data_end, _data_load, _bss_start, _bss_end, _stack_top;

void reset_handler(void);
static void fault_handler(void);

void reset_handler(void)
{
    uint32_t *src = &_data_load;
    uint32_t *dst;
    for (dst = &_data_start; dst < &_data_end; dst++) {
        *dst = *src++;
    }
    for (dst = &_bss_start; dst < &_bss_end; dst++) {
        *dst = 0u;
    }
    board_main();
    for (;;) {
    }
}

/* a fault stops the board: it stops answering, and the bridge's bounded wait names the wheel */
static void fault_handler(void)
{
    for (;;) {
        __asm__ volatile ("wfi");
    }
}

/* The vector table: initial stack, reset, NMI, HardFault, the M3's MemManage, BusFault, UsageFault
 * (reserved on a Cortex-M0), SVCall, PendSV, SysTick, then the external interrupts of AN385
 * (IRQ 0: UART0 receive). A union keeps it ISO C: the first entry is data, the others code. */
typedef union {
    uint32_t *stack;
    void (*handler)(void);
} vector_t;

__attribute__((section(".vectors"), used))
static const vector_t vectors[16 + BOARD_UART_RX_IRQ + 1] = {
    {.stack = &_stack_top}, {.handler = reset_handler}, {.handler = fault_handler}, {.handler = fault_handler},
    {.handler = fault_handler}, {.handler = fault_handler}, {.handler = fault_handler}, {0}, {0}, {0}, {0},
    {.handler = fault_handler}, {.handler = fault_handler}, {0}, {.handler = fault_handler},
    {.handler = fault_handler},
    [16 + BOARD_UART_RX_IRQ] = {.handler = uart_rx_isr},
};

/*
 * ARM CMSDK APB UART (UART0 of AN385, at 0x40004000; registers from the CMSDK technical reference
 * manual, ARM DDI 0479): receive by interrupt into a ring buffer, transmit by polling. The buffer
 * holds several SLCAN lines; a byte that finds it full is dropped and counted (an overrun), the
 * line it belonged to then fails the SLCAN parse or the frame checks.
 */
#include "board.h"

#define UART0_BASE 0x40004000u
#define REG(off) (*(volatile uint32_t *)(UART0_BASE + (off)))
#define UART_DATA REG(0x00u)
#define UART_STATE REG(0x04u)
#define UART_CTRL REG(0x08u)
#define UART_INTCLEAR REG(0x0Cu)
#define UART_BAUDDIV REG(0x10u)
#define STATE_TX_FULL 1u
#define STATE_RX_FULL 2u
#define CTRL_TX_EN 1u
#define CTRL_RX_EN 2u
#define CTRL_RX_INT_EN 8u
#define INT_RX 2u
#define NVIC_ISER (*(volatile uint32_t *)0xE000E100u)

#define RX_SIZE 512u                    /* power of two */
static volatile uint8_t rx_buf[RX_SIZE];
static volatile uint32_t rx_head, rx_tail, rx_overruns;

void uart_init(uint32_t sysclk_hz, uint32_t baud)
{
    UART_BAUDDIV = sysclk_hz / baud;
    UART_CTRL = CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN;
    NVIC_ISER = 1u << BOARD_UART_RX_IRQ;
}

/* the interrupt is cleared before the drain: a byte that lands after the last look at RX_FULL
 * raises it again (cleared after, it would be lost with RX_FULL set, and the line stalled) */
void uart_rx_isr(void)
{
    UART_INTCLEAR = INT_RX;
    while (UART_STATE & STATE_RX_FULL) {
        const uint8_t b = (uint8_t)UART_DATA;
        if (rx_head - rx_tail < RX_SIZE) {
            rx_buf[rx_head & (RX_SIZE - 1u)] = b;
            rx_head++;
        } else {
            rx_overruns++;
        }
    }
}

int uart_rx_empty(void)
{
    return rx_head == rx_tail && !(UART_STATE & STATE_RX_FULL);
}

int uart_getc(void)
{
    int b;
    if (rx_head == rx_tail && (UART_STATE & STATE_RX_FULL)) {
        __asm__ volatile ("cpsid i");   /* a byte waiting without its interrupt: take it, */
        uart_rx_isr();                  /* masked, as the handler would */
        __asm__ volatile ("cpsie i");
    }
    if (rx_head == rx_tail) {
        return -1;
    }
    b = rx_buf[rx_tail & (RX_SIZE - 1u)];
    rx_tail++;
    return b;
}

void uart_write(const char *s, unsigned n)
{
    while (n--) {
        while (UART_STATE & STATE_TX_FULL) {
        }
        UART_DATA = (uint8_t)*s++;
    }
}

uint32_t uart_overruns(void)
{
    return rx_overruns;
}

/*
 * The wheel controller board: rwc.c on QEMU's mps2-an385 (CMSDK UART0, SysTick), its frames over
 * the UART in the SLCAN (Lawicel) text protocol. The numbers the host bridge shares with it are
 * given by the build (flightsw/wheel/c/build.py, from bus/slcan_board.py) as -D options:
 *     BOARD_AXIS        0 X, 1 Y, 2 Z
 *     BOARD_DONE_ID     the per-SYNC completion frame (board -> bridge only, never on the bus)
 *     BOARD_STATUS_ID   the receive-check counters, sent when one changed (board -> bridge only)
 */
#ifndef BOARD_H
#define BOARD_H

#include <stdint.h>

#if !defined(BOARD_AXIS) || !defined(BOARD_DONE_ID) || !defined(BOARD_STATUS_ID)
#error "build with -DBOARD_AXIS= -DBOARD_DONE_ID= -DBOARD_STATUS_ID= (flightsw/wheel/c/build.py)"
#endif

#define BOARD_UART_RX_IRQ 0             /* AN385: UART0 receive interrupt */
#define BOARD_SYSCLK_HZ 25000000u       /* AN385 system clock, SysTick's processor clock source */
#define BOARD_BAUD 115200u              /* divisor only: QEMU's UART runs at the socket's speed */

void board_main(void);

/* uart_cmsdk.c */
void uart_init(uint32_t sysclk_hz, uint32_t baud);
int uart_getc(void);                    /* the next received byte, -1 when none */
int uart_rx_empty(void);
void uart_write(const char *s, unsigned n);
uint32_t uart_overruns(void);           /* bytes lost because the receive buffer was full */
void uart_rx_isr(void);

#endif

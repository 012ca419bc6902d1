/*
 * The wheel controller board's main loop: SLCAN lines from the UART to rwc_receive (rwc.c, the
 * firmware's own checks), rwc_step on every SYNC it accepts, its frames back as SLCAN lines, then
 * the completion frame the lockstep bridge waits for (bus/slcan_board.py):
 *
 *     DONE (BOARD_DONE_ID, 8 bytes), one per SYNC line received, accepted or not:
 *       [0] rwc_receive's result for the SYNC (RWC_RX_SYNC: stepped)   [1] frames sent
 *       [2..3] SysTick counts in rwc_step       [4..5] counts from the SYNC line to DONE
 *       [6] lines that failed the SLCAN parse, and bytes lost to a full receive buffer (low byte)
 *       [7] the low byte of the SYNC's tick as received (so a late answer is told from a new one)
 *       (counts little endian, saturating at 0xFFFF)
 *     STATUS (BOARD_STATUS_ID, 6 bytes), before DONE when a count changed: the low byte of each
 *       rx_rejects[] counter of rwc.c (wrong_length ... tick_out_of_window)
 *
 * SysTick counts the processor clock (CLKSOURCE = 1), 24 bits down. Commands of the Lawicel set
 * that an adapter would act on (O, C, L, S, s, M, m, Z, X...) are acknowledged with CR, V and N
 * answer a version and a serial number, anything else gets BEL.
 */
#include "board.h"
#include "slcan.h"
#include "rwc.h"
#include "adcs.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_ENABLE_CPU_CLOCK 5u
#define SYST_MASK 0xFFFFFFu
#define STATUS_LEN ((uint8_t)(sizeof(((rwc_state_t *)0)->rx_rejects) / sizeof(uint32_t)))   /* rwc.h */
#define DONE_LEN 8u

static rwc_state_t st;
static uint32_t line_errors;
static uint8_t sent_rejects[STATUS_LEN];

static uint32_t now(void)
{
    return SYST_CVR;
}

static uint16_t elapsed(uint32_t start, uint32_t end)   /* SysTick counts down */
{
    const uint32_t d = (start - end) & SYST_MASK;
    return (uint16_t)(d > 0xFFFFu ? 0xFFFFu : d);
}

static void send_frame(uint16_t id, uint8_t len, const uint8_t *data)
{
    char line[SLCAN_MAX_LINE];
    uart_write(line, slcan_format(id, len, data, line));
}

static void reply(const char *s)
{
    unsigned n = 0u;
    while (s[n] != '\0') {
        n++;
    }
    uart_write(s, n);
}

static void on_sync_line(int result, const uint8_t *sync, uint32_t start)
{
    rwc_frame_t out[RWC_MAX_FRAMES];
    uint8_t done[DONE_LEN], rejects[STATUS_LEN];
    uint8_t n = 0u, i, changed = 0u;
    uint16_t step = 0u;
    uint32_t t;
    if (result == RWC_RX_SYNC) {
        t = now();
        n = rwc_step(&st, st.sync_tick, out);
        step = elapsed(t, now());
        for (i = 0u; i < n; i++) {
            send_frame(out[i].id, out[i].len, out[i].data);
        }
    }
    for (i = 0u; i < STATUS_LEN; i++) {
        rejects[i] = (uint8_t)st.rx_rejects[i];
        changed = (uint8_t)(changed | (rejects[i] != sent_rejects[i]));
        sent_rejects[i] = rejects[i];
    }
    if (changed) {
        send_frame(BOARD_STATUS_ID, STATUS_LEN, rejects);
    }
    t = elapsed(start, now());
    done[0] = (uint8_t)result;
    done[1] = n;
    done[2] = (uint8_t)step;
    done[3] = (uint8_t)(step >> 8);
    done[4] = (uint8_t)t;
    done[5] = (uint8_t)(t >> 8);
    done[6] = (uint8_t)(line_errors + uart_overruns());
    done[7] = sync[0];                                  /* SYNC TICK: bits 0..7 (bus/adcs.dbc) */
    send_frame(BOARD_DONE_ID, DONE_LEN, done);
}

static void on_line(const char *line, unsigned n, uint32_t start)
{
    uint16_t id;
    uint8_t len, data[8];
    if (n == 0u) {
        return;
    }
    switch (line[0]) {
    case 't':
        if (slcan_parse(line, n, &id, &len, data) != 0) {
            line_errors++;
            reply("\a");
            return;
        }
        {
            const int r = rwc_receive(&st, id, data, len);
            if (id == ADCS_SYNC_FRAME_ID) {
                on_sync_line(r, data, start);
            }
        }
        return;
    case 'V':
        reply("V0101\r");
        return;
    case 'N':
        reply(BOARD_AXIS == 0 ? "NRWX0\r" : BOARD_AXIS == 1 ? "NRWY0\r" : "NRWZ0\r");
        return;
    case 'F':
        reply("F00\r");
        return;
    case 'O': case 'C': case 'L': case 'S': case 's': case 'M': case 'm': case 'Z': case 'X': case 'Q':
        reply("\r");
        return;
    default:
        line_errors++;
        reply("\a");
        return;
    }
}

void board_main(void)
{
    char line[SLCAN_MAX_LINE];
    unsigned n = 0u;
    int overlong = 0;
    uint32_t start = 0u;
    rwc_init(&st, (uint8_t)BOARD_AXIS, RWC_ROTOR_INERTIA_NKGM2, 0u);
    SYST_RVR = SYST_MASK;
    SYST_CVR = 0u;
    SYST_CSR = SYST_ENABLE_CPU_CLOCK;
    uart_init(BOARD_SYSCLK_HZ, BOARD_BAUD);
    for (;;) {
        int c;
        __asm__ volatile ("cpsid i");
        if (uart_rx_empty()) {
            __asm__ volatile ("wfi");          /* a pending interrupt wakes it even masked */
        }
        __asm__ volatile ("cpsie i");
        while ((c = uart_getc()) >= 0) {
            if (c == '\r' || c == '\n') {
                if (overlong) {
                    line_errors++;
                    reply("\a");
                } else {
                    start = now();
                    on_line(line, n, start);
                }
                n = 0u;
                overlong = 0;
            } else if (n < SLCAN_MAX_LINE) {
                line[n++] = (char)c;
            } else {
                overlong = 1;
            }
        }
    }
}

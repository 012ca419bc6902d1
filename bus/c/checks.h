/* Receive checks of one listener in C, the engine's twin of bus/receiver.py with the frame
 * constants of bus/catalogue.py (bus/adcs.dbc): the same checks in the same order, the same
 * alive-counter state (the last accepted counter, the candidate held after a jump), the same
 * reasons counted. A frame specification is filled from the catalogue at run time (bus/engine.py
 * RxChecks), so nothing here knows a frame. SecOC frames are not checked here (they stay on the
 * Python path). */
#ifndef BUS_CHECKS_H
#define BUS_CHECKS_H

#include <stdint.h>

#define CHK_N_IDS 0x800u
#define CHK_MAX_SIGNALS 16u

/* results and reject reasons: bus/receiver.py REASONS order, 0 = accepted */
#define CHK_OK 0
#define CHK_NOT_CLASSIC 1
#define CHK_UNKNOWN_ID 2
#define CHK_WRONG_LENGTH 3
#define CHK_BAD_CRC 4
#define CHK_COUNTER_REPEATED 5
#define CHK_COUNTER_SKIPPED 6
#define CHK_TICK_OUT_OF_WINDOW 7
#define CHK_OUT_OF_RANGE 8
#define CHK_N_REASONS 9

typedef struct {
    uint8_t start, length, is_signed, range;   /* range: check lo <= raw <= hi */
    int64_t lo, hi;
} chk_signal_t;

typedef struct {
    uint8_t known, length, has_crc, is_tick;    /* is_tick: the counter is TICK (SYNC, TICK_DONE) */
    uint8_t n_signals, counter_index;
    uint64_t modulo;                            /* the counter's modulo, a power of two (2^32 for TICK) */
    chk_signal_t sig[CHK_MAX_SIGNALS];
} chk_spec_t;

typedef struct {
    chk_spec_t spec[CHK_N_IDS];
    int64_t last_counter[CHK_N_IDS];            /* -1: none yet */
    int64_t pending[CHK_N_IDS];                 /* the counter held after a jump, -1: none */
    uint32_t pending_run[CHK_N_IDS];            /* a time frame's: ticks in a row ending at pending */
    uint32_t resync_frames;                     /* time frames in a row that re-synchronise (bus/integrity.py) */
    uint32_t n_pending;                         /* ids with a held candidate (receiver.py: "if pending_tick") */
    uint32_t rejects[CHK_N_REASONS];
    uint32_t accepted;
} chk_rx_t;

uint32_t chk_size(void);                    /* sizeof(chk_rx_t), for a caller that allocates it */
uint32_t chk_spec_size(void);               /* sizeof(chk_spec_t): the wrapper checks its mirror */
void chk_init(chk_rx_t *rx, uint32_t resync_frames);   /* resync_frames: bus/integrity.py RESYNC_FRAMES */
/* Set the specification of `id`; returns 0, or -1 for a bad argument. */
int chk_set_spec(chk_rx_t *rx, uint16_t id, const chk_spec_t *spec);
/* out[0] = frames accepted, out[r] = frames rejected for reason r (1 .. CHK_N_REASONS - 1). */
void chk_counts(const chk_rx_t *rx, uint32_t out[CHK_N_REASONS]);
/* CRC-8 SAE J1850 (AUTOSAR E2E profile 1 style, bus/integrity.py frame_crc) over the CAN id (2 bytes,
 * little endian) and n data bytes: the one CRC of the C parts here (the engine's frames too). */
uint8_t chk_crc8(uint16_t id, const uint8_t *data, uint8_t n);
/* Check one classic 11-bit data frame; CHK_OK or the reason (counted). */
int chk_check(chk_rx_t *rx, uint16_t id, const uint8_t *data, uint8_t len);

#endif

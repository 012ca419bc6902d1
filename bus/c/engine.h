/* The tick engine: the 5 ms path of a lockstep run in C (docs/tick-engine.md). It knows no
 * device: nodes behind a small interface (receive a frame, step a tick, emit frames), frame rows
 * (tick, slot, sequence, id, dlc, data) in a bounded ring, routing by identifier, the schedule
 * (a node steps when tick % period == phase) and the time frames (SYNC, each host's TICK_DONE).
 *
 * The delivery model is the in-process bus's for a tick that does not overflow (bus/lockstep_bus.py,
 * bus/arbitration.py): what is sent in tick k is delivered at SYNC(k + 1), before SYNC(k + 1) itself,
 * in the order (slot, sequence), slot = the sending node's place in the hosts' order, so the rows
 * are in the order today's recorder logs them whatever runs in C or in Python.
 *
 * Python nodes are placeholders with a slot, a period and a phase: eng_run stops at the tick where
 * one is due or a frame it subscribed to was delivered; the caller reads the new rows
 * (eng_rows), runs its nodes, pushes what they send (eng_push, in their slot) and calls eng_run
 * again, which steps the C nodes of that tick and goes on.
 */
#ifndef BUS_ENGINE_H
#define BUS_ENGINE_H

#include <stdint.h>

#define ENG_MAX_NODES 64u          /* C and Python nodes together (a 64-bit subscriber mask) */
#define ENG_MAX_STEP_FRAMES 8u     /* frames one node may emit in one step */
#define ENG_MAX_TICK_ROWS 512u     /* rows one tick may carry (SYNC included) */
#define ENG_RING_ROWS 65536u       /* rows kept until read (a power of two) */
#define ENG_N_IDS 0x800u

typedef struct {                   /* the layout of rwc_frame_t (flightsw/wheel/c/rwc.h) */
    uint16_t id;
    uint8_t len;
    uint8_t data[8];
} eng_frame_t;

typedef struct {
    uint32_t tick;                 /* the tick it was sent in (SYNC: the tick it opens) */
    uint16_t slot;                 /* the sender's place in the hosts' order (SYNC: 0) */
    uint16_t seq;                  /* order of sending within the tick */
    uint16_t id;
    uint8_t len;
    uint8_t data[8];
} eng_row_t;

typedef void (*eng_receive_fn)(void *ctx, uint16_t id, const uint8_t *data, uint8_t len);
/* writes up to ENG_MAX_STEP_FRAMES frames into out, returns how many */
typedef uint8_t (*eng_step_fn)(void *ctx, uint32_t tick, eng_frame_t *out);

/* eng_run results */
#define ENG_DONE 0                 /* the tick limit was reached */
#define ENG_PYTHON 1               /* a Python node is due, or has frames: eng_tick() is the tick */
#define ENG_RING_FULL 2            /* rows were not read: call eng_rows, then eng_run again */
/* eng_push / eng_add_* errors */
#define ENG_E_FULL (-1)
#define ENG_E_ARG (-2)

typedef struct eng eng_t;

eng_t *eng_new(uint16_t sync_id);
void eng_free(eng_t *e);
/* A C node; returns its index or ENG_E_*. */
int eng_add_node(eng_t *e, uint16_t slot, uint32_t period, uint32_t phase, eng_receive_fn receive,
                 eng_step_fn step, void *ctx);
/* A Python node (stepped by the caller); returns its index or ENG_E_*. */
int eng_add_python(eng_t *e, uint16_t slot, uint32_t period, uint32_t phase);
/* A time frame sent every tick in slot (a host's TICK_DONE): tick (32 bits, little endian) + CRC-8. */
int eng_add_tick_frame(eng_t *e, uint16_t slot, uint16_t id);
/* The receive checks of C node `node`'s host (bus/c/checks.h; shared by the host's nodes, each
 * frame checked once per host): what fails them is counted there and not delivered. */
int eng_set_checks(eng_t *e, int node, void *rx);
/* Node `node` receives frames of `id` (a Python node: eng_run stops when one is delivered). */
int eng_subscribe(eng_t *e, int node, uint16_t id);
/* Run until tick `until` (exclusive) is reached or Python has work; see ENG_*. */
int eng_run(eng_t *e, uint32_t until);
/* The open tick (the one eng_run stopped at). */
uint32_t eng_tick(const eng_t *e);
/* Python node `node` is due in the open tick. */
int eng_due(const eng_t *e, int node);
/* A frame a Python node sent in the open tick, in its slot. */
int eng_push(eng_t *e, uint16_t slot, uint16_t id, const uint8_t *data, uint8_t len);
/* Rows not read yet, oldest first, at most max; returns how many were copied. Rows of the open
 * tick are not given until it is closed, but its SYNC is. */
uint32_t eng_rows(eng_t *e, eng_row_t *out, uint32_t max);

/* A frame layout from the DBC (bus/catalogue.py FrameSpec, filled by bus/engine.py codec_of): the
 * signals' bit positions, the alive counter's index, a CRC-8 in the last byte or not. */
#define ENG_MAX_SIGNALS 16u
typedef struct {
    uint16_t id;
    uint8_t length, has_crc, n_signals, counter_index;
    uint8_t start[ENG_MAX_SIGNALS], bits[ENG_MAX_SIGNALS];
} eng_codec_t;

/* Pack fields (the counter at counter_index) little endian, CRC appended (checks.h chk_crc8):
 * bus/catalogue.py pack. */
void eng_pack(const eng_codec_t *c, const int64_t *fields, eng_frame_t *out);
/* Signal i's raw value (unsigned) of a frame of this layout: bus/catalogue.py unpack. */
uint64_t eng_field(const eng_codec_t *c, const uint8_t *data, uint8_t i);

extern const uint16_t eng_layout[];  /* sizeof(eng_frame_t), sizeof(eng_row_t): the wrapper checks */
extern const uint16_t eng_layout_len;

#endif

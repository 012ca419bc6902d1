/*
 * The wheel controller firmware as a node of the tick engine (bus/c/engine.h): the engine's CAN
 * receive is rwc_receive (the MCU path: length, CRC, alive counter and range checked in the
 * firmware), its step is rwc_step. rwc.c is used unchanged; only tools/composition/ links this
 * file with the engine.
 */
#include <string.h>

#include "engine.h"
#include "rwc.h"

void rwc_node_receive(void *ctx, uint16_t id, const uint8_t *data, uint8_t len);
uint8_t rwc_node_step(void *ctx, uint32_t tick, eng_frame_t *out);

void rwc_node_receive(void *ctx, uint16_t id, const uint8_t *data, uint8_t len)
{
    (void)rwc_receive((rwc_state_t *)ctx, id, data, len);
}

uint8_t rwc_node_step(void *ctx, uint32_t tick, eng_frame_t *out)
{
    rwc_frame_t frames[RWC_MAX_FRAMES];
    uint8_t n = rwc_step((rwc_state_t *)ctx, tick, frames), i;
    for (i = 0; i < n && i < RWC_MAX_FRAMES; i++) {
        out[i].id = frames[i].id;
        out[i].len = frames[i].len;
        memcpy(out[i].data, frames[i].data, sizeof frames[i].data);
    }
    return n;
}

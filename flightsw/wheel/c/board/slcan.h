/*
 * SLCAN (Lawicel CAN232/CANUSB ASCII protocol) lines of classic 11-bit frames: "tIIILDD..DD"
 * (id 3 hex digits, length 1 digit 0-8, 2 hex digits a byte), ended by CR. Portable C99.
 */
#ifndef SLCAN_H
#define SLCAN_H

#include <stdint.h>

#define SLCAN_MAX_LINE 32u              /* "T" + 8 + 1 + 16 digits, with room */

/* A "t" line (without its CR) to id/len/data: 0 when well formed, -1 otherwise. */
int slcan_parse(const char *line, unsigned n, uint16_t *id, uint8_t *len, uint8_t data[8]);

/* The "t" line of a frame, CR included, into out[SLCAN_MAX_LINE]: its length. */
unsigned slcan_format(uint16_t id, uint8_t len, const uint8_t *data, char *out);

#endif

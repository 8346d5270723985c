// ground_truth_encoder: count a quadrature encoder on a free wheel riding on the treadmill
// belt and stream the cumulative count to the host, which computes the surface speed
// (assembly_line_nav ground_truth_encoder node, src/assembly_line_nav/sensing/encoder_protocol.py).
//
// Board: Arduino Uno / Nano (ATmega328P, 16 MHz). Encoder channel A on pin 2 (INT0), channel B
// on pin 3 (INT1); both edges of both channels are counted (x4 decoding).
//
// Output, 115200 8N1, one line every SAMPLE_PERIOD_US:
//   $ENC,<seq>,<micros>,<ticks>*<CRC>\r\n
//     seq     uint16 sample counter (wraps)
//     micros  uint32 micros() when the count was latched (wraps every 71.6 min)
//     ticks   int32 cumulative signed count (wraps)
//     CRC     CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of the characters between '$'
//             and '*', 4 upper-case hex digits
// Once after reset: $BOOT,<protocol version>*<CRC>\r\n
// Nothing is ever read from the host.

#include <util/crc16.h>

static const uint8_t PIN_A = 2;
static const uint8_t PIN_B = 3;
static const uint32_t BAUD = 115200;
static const uint32_t SAMPLE_PERIOD_US = 20000;  // 50 Hz
static const uint8_t PROTOCOL_VERSION = 1;

static volatile int32_t g_ticks = 0;
static volatile uint8_t g_state = 0;  // last (A << 1) | B

// Transition table indexed by (old_state << 2) | new_state: +1 forward, -1 backward,
// 0 for no change or an impossible double step (both channels changed: a missed edge).
static const int8_t QUAD_TABLE[16] = {0, -1, +1, 0, +1, 0, 0, -1, -1, 0, 0, +1, 0, +1, -1, 0};

static void onEdge() {
  // direct port read: pins 2 and 3 are PD2 and PD3
  uint8_t now = (PIND >> 2) & 0x03;
  uint8_t s = (uint8_t)(((now & 0x01) << 1) | ((now >> 1) & 0x01));  // (A << 1) | B
  g_ticks += QUAD_TABLE[(g_state << 2) | s];
  g_state = s;
}

static uint16_t crcOf(const char *text) {
  uint16_t crc = 0xFFFF;
  for (const char *p = text; *p; ++p) crc = _crc_xmodem_update(crc, (uint8_t)*p);
  return crc;
}

static void sendLine(const char *body) {
  char tail[8];
  snprintf(tail, sizeof(tail), "*%04X", crcOf(body));
  Serial.write('$');
  Serial.print(body);
  Serial.print(tail);
  Serial.print("\r\n");
}

void setup() {
  pinMode(PIN_A, INPUT_PULLUP);
  pinMode(PIN_B, INPUT_PULLUP);
  g_state = (uint8_t)((digitalRead(PIN_A) << 1) | digitalRead(PIN_B));
  attachInterrupt(digitalPinToInterrupt(PIN_A), onEdge, CHANGE);
  attachInterrupt(digitalPinToInterrupt(PIN_B), onEdge, CHANGE);
  Serial.begin(BAUD);
  char body[16];
  snprintf(body, sizeof(body), "BOOT,%u", (unsigned)PROTOCOL_VERSION);
  sendLine(body);
}

void loop() {
  static uint32_t next_us = micros() + SAMPLE_PERIOD_US;
  static uint16_t seq = 0;
  if ((int32_t)(micros() - next_us) < 0) return;
  next_us += SAMPLE_PERIOD_US;

  noInterrupts();  // latch the 32-bit count and the time together
  int32_t ticks = g_ticks;
  uint32_t t_us = micros();
  interrupts();

  char body[48];
  snprintf(body, sizeof(body), "ENC,%u,%lu,%ld", (unsigned)seq, (unsigned long)t_us,
           (long)ticks);
  sendLine(body);
  ++seq;
}

// SPDX-License-Identifier: MIT
// The floor of the live view's cost on this machine (bench/live_bench.py --floor): a server that
// does nothing but what any Foxglove WebSocket server must do to show the robot's run, with none
// of hil's work behind it: one viewer's handshake (RFC 6455 §4.2.2, foxglove.websocket.v1), a
// serverInfo with the `time` capability and an advertise, then every 1/RATE s one send of the
// same number of messageData frames of the same size as the robot's run makes (round robin over
// the viewer's subscriptions) and a Time frame; at the end a status, a close (1000) and the
// viewer's close awaited. It prints its own CPU time per second of sending, so the bench can set
// it beside what hil's live view adds to the engine.
// Usage: live_floor DURATION_S [--rate HZ] [--messages-per-s N] [--payload BYTES] [--channels N]
//   (defaults 10 Hz, 648 messages/s of 209 bytes, 8 channels: bench/live_bench.py's robot run)
// It prints "live view on ws://127.0.0.1:PORT" first, as hil run does.
#define _GNU_SOURCE  // strcasestr
#include <arpa/inet.h>
#include <netinet/in.h>
#include <openssl/evp.h>
#include <openssl/sha.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

static void die(const char* what) {
  perror(what);
  exit(1);
}
static void fail(const char* what) {
  fprintf(stderr, "live_floor: %s\n", what);
  exit(1);
}

static double cpu_s(void) {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return (double)(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         (double)(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

static uint64_t now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_REALTIME, &t);
  return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

/// A growing byte buffer.
struct buf {
  unsigned char* p;
  size_t n, cap;
};
static void put(struct buf* b, const void* data, size_t n) {
  if (b->n + n > b->cap) {
    b->cap = (b->n + n) * 2;
    b->p = realloc(b->p, b->cap);
    if (b->p == NULL) die("realloc");
  }
  memcpy(b->p + b->n, data, n);
  b->n += n;
}
static void put_le(struct buf* b, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; i++) {
    const unsigned char c = (unsigned char)(v >> (8 * i));
    put(b, &c, 1);
  }
}
/// One unmasked server frame (FIN, `opcode`) holding `n` bytes of `data`.
static void frame(struct buf* b, int opcode, const void* data, size_t n) {
  unsigned char h[10];
  size_t k = 0;
  h[k++] = (unsigned char)(0x80 | opcode);
  if (n < 126) {
    h[k++] = (unsigned char)n;
  } else if (n <= 0xFFFF) {
    h[k++] = 126;
    h[k++] = (unsigned char)(n >> 8);
    h[k++] = (unsigned char)n;
  } else {
    h[k++] = 127;
    for (int i = 7; i >= 0; i--) h[k++] = (unsigned char)(n >> (8 * i));
  }
  put(b, h, k);
  put(b, data, n);
}
static void send_all(int fd, const struct buf* b) {
  size_t off = 0;
  while (off < b->n) {
    const ssize_t w = send(fd, b->p + off, b->n - off, MSG_NOSIGNAL);
    if (w <= 0) die("send");
    off += (size_t)w;
  }
}

/// Reads one client frame (masked, RFC 6455 §5.3) into `out` (NUL-terminated); its opcode.
static int read_frame(int fd, char* out, size_t cap) {
  unsigned char h[14];
  if (recv(fd, h, 2, MSG_WAITALL) != 2) return -1;
  uint64_t n = h[1] & 0x7F;
  size_t more = n == 126 ? 2 : n == 127 ? 8 : 0;
  if (more && recv(fd, h + 2, more, MSG_WAITALL) != (ssize_t)more) return -1;
  if (n == 126) n = (uint64_t)h[2] << 8 | h[3];
  if (n == 127) {
    n = 0;
    for (int i = 0; i < 8; i++) n = n << 8 | h[2 + i];
  }
  unsigned char mask[4] = {0, 0, 0, 0};
  if ((h[1] & 0x80) && recv(fd, mask, 4, MSG_WAITALL) != 4) return -1;
  if (n >= cap) return -1;
  if (n > 0 && recv(fd, out, n, MSG_WAITALL) != (ssize_t)n) return -1;
  for (uint64_t i = 0; i < n; i++) out[i] = (char)(out[i] ^ mask[i % 4]);
  out[n] = '\0';
  return h[0] & 0x0F;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr,
            "usage: live_floor DURATION_S [--rate HZ] [--messages-per-s N] "
            "[--payload BYTES] [--channels N]\n");
    return 2;
  }
  const double duration = atof(argv[1]);
  int rate = 10, per_s = 648, payload = 209, channels = 8;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (strcmp(argv[i], "--rate") == 0)
      rate = atoi(argv[i + 1]);
    else if (strcmp(argv[i], "--messages-per-s") == 0)
      per_s = atoi(argv[i + 1]);
    else if (strcmp(argv[i], "--payload") == 0)
      payload = atoi(argv[i + 1]);
    else if (strcmp(argv[i], "--channels") == 0)
      channels = atoi(argv[i + 1]);
    else {
      fprintf(stderr, "live_floor: unknown option %s\n", argv[i]);
      return 2;
    }
  }
  if (!(duration > 0) || rate < 1 || per_s < 0 || payload < 1 || channels < 1 || channels > 64) {
    fprintf(stderr, "live_floor: bad arguments\n");
    return 2;
  }
  const int l = socket(AF_INET, SOCK_STREAM, 0);
  struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
  socklen_t len = sizeof a;
  if (l < 0 || bind(l, (struct sockaddr*)&a, sizeof a) != 0 || listen(l, 1) != 0 ||
      getsockname(l, (struct sockaddr*)&a, &len) != 0)
    die("listen");
  printf("live view on ws://127.0.0.1:%d\n", ntohs(a.sin_port));
  fflush(stdout);
  const int c = accept(l, NULL, NULL);
  if (c < 0) die("accept");

  // The opening handshake: the key's accept value (key + the RFC's GUID, SHA-1, base64).
  char req[8192];
  size_t got = 0;
  while (got < sizeof req - 1) {
    const ssize_t r = recv(c, req + got, sizeof req - 1 - got, 0);
    if (r <= 0) die("recv request");
    got += (size_t)r;
    req[got] = '\0';
    if (strstr(req, "\r\n\r\n") != NULL) break;
  }
  const char* k = strcasestr(req, "Sec-WebSocket-Key:");
  if (k == NULL) fail("the viewer's request has no Sec-WebSocket-Key");
  k += strlen("Sec-WebSocket-Key:");
  while (*k == ' ') k++;
  char key[128];
  size_t kn = strcspn(k, "\r\n");
  if (kn >= 64) fail("the viewer's Sec-WebSocket-Key is too long");
  snprintf(key, sizeof key, "%.*s258EAFA5-E914-47DA-95CA-C5AB0DC85B11", (int)kn, k);
  unsigned char sha[SHA_DIGEST_LENGTH];
  SHA1((const unsigned char*)key, strlen(key), sha);
  unsigned char accept_b64[64];
  EVP_EncodeBlock(accept_b64, sha, SHA_DIGEST_LENGTH);
  char resp[512];
  const int rn = snprintf(resp, sizeof resp,
                          "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\n"
                          "Connection: Upgrade\r\nSec-WebSocket-Accept: %s\r\n"
                          "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n",
                          accept_b64);
  struct buf b = {0};
  put(&b, resp, (size_t)rn);
  const char* info =
      "{\"op\":\"serverInfo\",\"name\":\"live_floor\",\"capabilities\":[\"time\"],"
      "\"supportedEncodings\":[],\"metadata\":{},\"sessionId\":\"1\"}";
  frame(&b, 1, info, strlen(info));
  char adv[16384];
  size_t an = (size_t)snprintf(adv, sizeof adv, "{\"op\":\"advertise\",\"channels\":[");
  for (int i = 0; i < channels; i++)
    an += (size_t)snprintf(adv + an, sizeof adv - an,
                           "%s{\"id\":%d,\"topic\":\"/floor/%d\",\"encoding\":\"json\","
                           "\"schemaName\":\"floor\",\"schema\":\"{}\","
                           "\"schemaEncoding\":\"jsonschema\"}",
                           i ? "," : "", i + 1, i);
  an += (size_t)snprintf(adv + an, sizeof adv - an, "]}");
  frame(&b, 1, adv, an);
  send_all(c, &b);
  b.n = 0;

  // The viewer's subscriptions (its ids are its own): every channel, or what it has asked for
  // when it has been quiet for 500 ms; the messages go round robin over them.
  uint32_t sub[64];
  int subs = 0;
  char msg[65536];
  while (subs < channels) {
    struct pollfd pf = {.fd = c, .events = POLLIN};
    const int ready = poll(&pf, 1, subs > 0 ? 500 : 30000);
    if (ready < 0) die("poll");
    if (ready == 0) break;
    const int op = read_frame(c, msg, sizeof msg);
    if (op < 0) fail("the viewer left before it subscribed");
    if (op != 1 || strstr(msg, "\"subscribe\"") == NULL) continue;  // not a subscribe
    for (const char* p = strstr(msg, "\"id\""); p != NULL && subs < channels;
         p = strstr(p + 1, "\"id\"")) {
      const char* v = p + 4;
      while (*v == ' ' || *v == ':') v++;
      sub[subs++] = (uint32_t)strtoul(v, NULL, 10);
    }
  }
  if (subs == 0) fail("the viewer subscribed to nothing in 30 s");

  // The run: RATE sends a second, each PER_S/RATE messageData frames and a Time frame.
  unsigned char* body = malloc((size_t)payload);
  if (body == NULL) die("malloc");
  memset(body, 'x', (size_t)payload);
  body[0] = '{';
  body[payload - 1] = '}';
  const int updates = (int)(duration * rate);
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  const double c0 = cpu_s();
  int next = 0;
  long sent_messages = 0;
  for (int u = 0; u < updates; u++) {
    t.tv_nsec += 1000000000L / rate;
    if (t.tv_nsec >= 1000000000L) {
      t.tv_nsec -= 1000000000L;
      t.tv_sec++;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL);
    b.n = 0;
    const uint64_t ts = now_ns();
    struct buf m = {0};
    // PER_S/RATE a send, the remainder spread: after u+1 sends, (u+1)*PER_S/RATE messages.
    const long per_update = (long)(u + 1) * per_s / rate - (long)u * per_s / rate;
    sent_messages += per_update;
    for (long i = 0; i < per_update; i++) {
      m.n = 0;
      const unsigned char op = 1;
      put(&m, &op, 1);
      put_le(&m, sub[next], 4);
      put_le(&m, ts, 8);
      put(&m, body, (size_t)payload);
      frame(&b, 2, m.p, m.n);
      next = (next + 1) % subs;
    }
    m.n = 0;
    const unsigned char op = 2;
    put(&m, &op, 1);
    put_le(&m, ts, 8);
    frame(&b, 2, m.p, m.n);
    free(m.p);
    send_all(c, &b);
  }
  const double c1 = cpu_s();
  b.n = 0;
  const char* end = "{\"op\":\"status\",\"level\":0,\"message\":\"the floor run has ended\"}";
  frame(&b, 1, end, strlen(end));
  const unsigned char code[2] = {0x03, 0xE8};  // 1000: normal closure
  frame(&b, 8, code, 2);
  send_all(c, &b);
  for (int i = 0; i < 1000; i++) {  // the viewer's close (or EOF)
    const int op = read_frame(c, msg, sizeof msg);
    if (op < 0 || op == 8) break;
  }
  printf("floor: %.3f ms CPU per second of sending (%d sends, %ld messages)\n",
         (c1 - c0) * 1e3 / duration, updates, sent_messages);
  close(c);
  close(l);
  free(body);
  free(b.p);
  return 0;
}

/* Exposure bracketing: cycle the probe through a schedule, discard settle frames, and accept a frame
 * for a slot only when its brightness against the previous accepted frame follows the exposure
 * ratio (a UVC camera reports the control it was given, not the exposure in effect). A sequence gap
 * or a degraded frame discards the bracket. Adaptive: one exposure while it holds the scene. */
#include "arcapture.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ar_bracketer {
  ar_bracket_desc d;
  int lo, hi;              /* the schedule: middle x 2^(stops k) for k in lo..hi (adaptive: it moves) */
  bool single;             /* adaptive: the middle exposure alone holds the scene */
  int count;               /* exposures in the bracket under way */
  int slot;                /* the slot being filled */
  int settle_left, waited;
  bool have_last;          /* a previous accepted frame to check against */
  double last_seconds;
  uint64_t last_sequence;
  bool have_sequence;
  int64_t next_id;
  ar_image samples[AR_BRACKET_MAX + 1]; /* slots, and [count] the previous accepted frame */
  uint64_t sequences[AR_BRACKET_MAX];
};

int ar_bracketer_create(ar_bracketer **out, const ar_bracket_desc *desc) {
  *out = NULL;
  ar_bracket_desc d = *desc;
  d.count = d.count > 0 ? d.count : 3;
  d.stops = d.stops > 0 ? d.stops : 2;
  d.middle_us = d.middle_us > 0 ? d.middle_us : 2000;
  d.settle_frames = d.settle_frames == 0 ? 3 : (d.settle_frames < 0 ? 0 : d.settle_frames);
  d.max_wait_frames = d.max_wait_frames > 0 ? d.max_wait_frames : 10;
  d.tolerance = d.tolerance > 0 ? d.tolerance : 0.25;
  d.min_us = d.min_us > 0 ? d.min_us : 100;
  d.max_us = d.max_us > 0 ? d.max_us : 33333;
  d.quantum_us = d.quantum_us > 0 ? d.quantum_us : 1;
  if (d.count > AR_BRACKET_MAX || !d.response || d.width < 1 || d.height < 1 || d.min_us > d.max_us) return AR_EINVAL;
  ar_bracketer *b = calloc(1, sizeof *b);
  if (!b) return AR_ENOMEM;
  b->d = d;
  b->lo = -(d.count - 1) / 2, b->hi = b->lo + d.count - 1;
  b->count = d.count;
  b->settle_left = d.settle_frames;
  for (int i = 0; i <= AR_BRACKET_MAX; i++) {
    int rc = ar_image_alloc(&b->samples[i], AR_PIX_RGB8, d.width, d.height);
    if (rc) {
      ar_bracketer_destroy(b);
      return rc;
    }
  }
  *out = b;
  return AR_OK;
}

void ar_bracketer_destroy(ar_bracketer *b) {
  if (!b) return;
  for (int i = 0; i <= AR_BRACKET_MAX; i++) ar_image_free(&b->samples[i]);
  free(b);
}

/* Step k of the schedule: middle x 2^(stops k) (a 3-exposure schedule two stops apart is k = -1, 0, 1;
 * with an even count the middle is between two steps). */
static int64_t step_us(const ar_bracketer *b, int k) {
  double offset = b->d.count % 2 ? 0 : 0.5, q = (double)b->d.quantum_us;
  return (int64_t)llround(b->d.middle_us * pow(2, b->d.stops * (k + offset)) / q) * b->d.quantum_us;
}

/* The slot's exposure: the middle one alone in a single-exposure bracket. */
static int64_t slot_us(const ar_bracketer *b, int slot) { return b->single ? step_us(b, 0) : step_us(b, b->lo + slot); }

int64_t ar_bracketer_request(const ar_bracketer *b) { return slot_us(b, b->slot); }

/* Mean of X(z_b) / X(z_a) over pixels well exposed in both (every 5th pixel, green): the exposure
 * ratio the frames show. Negative when too few pixels tell. */
static double measured_ratio(const ar_response *r, const ar_image *a, const ar_image *bimg) {
  double sum_a = 0, sum_b = 0;
  long n = 0;
  for (int y = 0; y < a->height; y += 5) {
    const uint8_t *ra = ar_image_at(a, 0, y), *rb = ar_image_at(bimg, 0, y);
    for (int x = 0; x < a->width; x += 5) {
      int za = ra[3 * x + 1], zb = rb[3 * x + 1];
      if (za < 16 || za > 239 || zb < 16 || zb > 239) continue;
      sum_a += r->exposure[1][za], sum_b += r->exposure[1][zb], n++;
    }
  }
  return n >= 20 && sum_a > 0 ? sum_b / sum_a : -1;
}

/* No clipped pixel to speak of (a light source is what matters most) and few black pixels in the
 * middle exposure: it holds the scene alone. */
static bool one_exposure_holds(const ar_image *img, char *why, size_t size) {
  long clipped = 0, black = 0, n = 0;
  for (int y = 0; y < img->height; y += 3) {
    const uint8_t *row = ar_image_at(img, 0, y);
    for (int x = 0; x < img->width * 3; x += 9) clipped += row[x] >= 250, black += row[x] <= 5, n++;
  }
  double c = (double)clipped / n, k = (double)black / n;
  snprintf(why, size, "middle exposure: %.2f %% clipped, %.2f %% black", 100 * c, 100 * k);
  return c <= 1e-4 && k < 0.005;
}

/* Pixels with a sample at or above 250 (clipped) or with all at or below 5 (black), of every pixel. */
static double share_of(const ar_image *img, bool clipped) {
  long n = 0;
  for (int y = 0; y < img->height; y++) {
    const uint8_t *p = ar_image_at(img, 0, y);
    for (int x = 0; x < img->width; x++, p += 3)
      n += clipped ? (p[0] >= 250 || p[1] >= 250 || p[2] >= 250) : (p[0] <= 5 && p[1] <= 5 && p[2] <= 5);
  }
  return (double)n / ((double)img->width * img->height);
}

#define WIDEN_SHARE 1e-4 /* clipped or black pixels that ask for one more step (26 of 512 x 512) */

/* After a complete bracket: one step more at an end the scene overflows, one step less at an end the
 * next step already holds, within the camera's range and AR_BRACKET_MAX. */
static void adapt(ar_bracketer *b, const ar_bracket *done, char *why, size_t size) {
  int n = done->count;
  double clipped = share_of(done->images[0], true), black = share_of(done->images[n - 1], false);
  int base_lo = -(b->d.count - 1) / 2, base_hi = base_lo + b->d.count - 1;
  const char *change = "";
  int64_t shorter = step_us(b, b->lo - 1), longer = step_us(b, b->hi + 1);
  if (clipped > WIDEN_SHARE && b->hi - b->lo + 1 < AR_BRACKET_MAX && shorter >= b->d.min_us && shorter < step_us(b, b->lo))
    b->lo--, change = "; one exposure shorter";
  else if (b->lo < base_lo && n > 1 && share_of(done->images[1], true) <= WIDEN_SHARE / 10)
    b->lo++, change = "; the shortest is not needed";
  if (black > WIDEN_SHARE && b->hi - b->lo + 1 < AR_BRACKET_MAX && longer <= b->d.max_us && longer > step_us(b, b->hi))
    b->hi++, change = *change ? "; one shorter, one longer" : "; one exposure longer";
  else if (b->hi > base_hi && n > 1 && share_of(done->images[n - 2], false) <= WIDEN_SHARE / 10)
    b->hi--, change = *change ? "; narrowed" : "; the longest is not needed";
  snprintf(why, size, "shortest %.3f %% clipped, longest %.3f %% black%s", 100 * clipped, 100 * black, change);
}

static void restart(ar_bracketer *b) {
  b->slot = 0;
  b->settle_left = b->d.settle_frames;
  b->waited = 0;
}

int ar_bracketer_feed(ar_bracketer *b, const ar_frame_meta *m, const ar_image *frame, ar_bracket *out) {
  if (!b || !m || !frame || frame->format != AR_PIX_RGB8 || frame->width != b->d.width || frame->height != b->d.height)
    return AR_EINVAL;
  bool gap = b->have_sequence && m->sequence != b->last_sequence + 1;
  b->last_sequence = m->sequence, b->have_sequence = true;
  if (gap || (m->flags & AR_FRAME_DEGRADED)) { /* never fuse across a drop or a damaged frame */
    b->have_last = false;
    restart(b);
    return 0;
  }
  if (b->settle_left > 0) {
    b->settle_left--;
    return 0;
  }
  double seconds = slot_us(b, b->slot) * 1e-6;
  /* A frame is known to be at the requested exposure when its brightness against the previous known
   * frame follows the exposure ratio, or when the request has been held for longer than any camera's
   * latency (max_wait_frames): at the start, after a gap, or when the chain has broken. */
  bool held = b->waited >= b->d.max_wait_frames;
  if (!held) {
    double ratio = b->have_last ? measured_ratio(b->d.response, &b->samples[AR_BRACKET_MAX], frame) : -1;
    double want = b->have_last ? seconds / b->last_seconds : 0;
    if (!b->have_last || (ratio > 0 && fabs(ratio / want - 1) > b->d.tolerance)) {
      b->waited++;
      return 0; /* not settled yet, or nothing to check against: keep the request and wait */
    }
  }
  if (held && b->slot != 0) { /* the chain broke inside a bracket: this frame starts a new chain */
    for (int y = 0; y < frame->height; y++)
      memcpy(ar_image_at(&b->samples[AR_BRACKET_MAX], 0, y), ar_image_at(frame, 0, y), (size_t)frame->width * 3);
    b->have_last = true, b->last_seconds = seconds;
    int64_t before = slot_us(b, b->slot);
    restart(b);
    b->settle_left = slot_us(b, 0) != before ? b->d.settle_frames : 0;
    return 0;
  }
  for (int y = 0; y < frame->height; y++)
    memcpy(ar_image_at(&b->samples[b->slot], 0, y), ar_image_at(frame, 0, y), (size_t)frame->width * 3);
  for (int y = 0; y < frame->height; y++)
    memcpy(ar_image_at(&b->samples[AR_BRACKET_MAX], 0, y), ar_image_at(frame, 0, y), (size_t)frame->width * 3);
  b->sequences[b->slot] = m->sequence;
  b->have_last = true, b->last_seconds = seconds, b->waited = 0;
  int64_t before = slot_us(b, b->slot);
  b->slot++;
  bool done = b->slot == b->count;
  if (done) {
    memset(out, 0, sizeof *out);
    out->id = b->next_id++;
    out->count = b->count;
    for (int i = 0; i < b->count; i++) {
      out->seconds[i] = slot_us(b, i) * 1e-6;
      out->images[i] = &b->samples[i];
      out->sequences[i] = b->sequences[i];
    }
    char why[80];
    bool holds = one_exposure_holds(&b->samples[b->single ? 0 : -b->lo], why, sizeof why);
    if (b->d.adaptive && !b->single) adapt(b, out, why, sizeof why);
    snprintf(out->decision, sizeof out->decision, "%d exposure%s; %s", b->count, b->count == 1 ? "" : "s", why);
    if (b->d.adaptive) b->single = holds && b->lo == -(b->d.count - 1) / 2 && b->hi == b->lo + b->d.count - 1;
    b->count = b->single ? 1 : b->hi - b->lo + 1;
    b->slot = 0;
  }
  /* the next request differs: its change has to settle */
  b->settle_left = slot_us(b, b->slot) != before ? b->d.settle_frames : 0;
  return done ? 1 : 0;
}

void ar_bracket_event_detail(const ar_bracket *b, char *out, size_t size) {
  int n = snprintf(out, size, "id %lld:", (long long)b->id);
  for (int k = 0; k < b->count && n >= 0 && (size_t)n + 40 < size; k++)
    n += snprintf(out + n, size - (size_t)n, " %llu@%lld", (unsigned long long)b->sequences[k],
                  (long long)llround(b->seconds[k] * 1e6));
}

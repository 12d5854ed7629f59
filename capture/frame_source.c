/* Frame sources: a V4L2 device or a replayed recording behind one interface. */
#include "arcapture.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

struct ar_frame_source {
  ar_v4l2 *device;            /* one of the two */
  ar_session session;
  ar_frame_reader *reader;
  bool real_time;
  bool started;
  int64_t wall_start, rec_start, last_rec;
};

int ar_source_open_device(ar_frame_source **out, const ar_v4l2_desc *desc) {
  *out = calloc(1, sizeof **out);
  if (!*out) return AR_ENOMEM;
  int rc = ar_v4l2_open(&(*out)->device, desc);
  if (rc) {
    free(*out);
    *out = NULL;
  }
  return rc;
}

int ar_source_open_replay(ar_frame_source **out, const char *dir, const char *stream, int first, bool real_time) {
  *out = NULL;
  ar_frame_source *s = calloc(1, sizeof *s);
  if (!s) return AR_ENOMEM;
  int rc = ar_session_open(dir, &s->session);
  int k = rc ? -1 : ar_session_find_stream(&s->session, stream ? stream : "scene");
  if (!rc && k < 0) {
    ar_log(AR_LOG_ERROR, "%s: no stream '%s'", dir, stream ? stream : "scene");
    rc = AR_EINVAL;
  }
  if (!rc) rc = ar_frame_reader_open(&s->reader, &s->session, k);
  ar_recorded_frame f;
  for (int i = 0; !rc && i < first; i++) /* skip to the first frame asked for */
    rc = ar_frame_reader_next(s->reader, &f);
  if (rc) {
    ar_source_close(s);
    return rc == AR_EOF ? AR_ERANGE : rc;
  }
  s->real_time = real_time;
  *out = s;
  return AR_OK;
}

static void sleep_ns(int64_t ns) {
  if (ns <= 0) return;
  struct timespec ts = {ns / 1000000000LL, (long)(ns % 1000000000LL)};
  nanosleep(&ts, NULL);
}

int ar_source_next(ar_frame_source *s, ar_frame_meta *meta, const uint8_t **bytes, size_t *size) {
  if (s->device) return ar_v4l2_next(s->device, meta, bytes, size);
  ar_recorded_frame f;
  int rc = ar_frame_reader_next(s->reader, &f);
  if (rc) return rc;
  *meta = f.meta, *bytes = f.bytes, *size = f.size;
  if (!s->real_time) return AR_OK;
  int64_t now = ar_now_ns();
  if (!s->started) {
    s->started = true, s->wall_start = now, s->rec_start = f.meta.t_ns;
  } else if (f.meta.t_ns - s->last_rec > 1000000000LL || now - s->wall_start > f.meta.t_ns - s->rec_start + 1000000000LL) {
    s->wall_start = now, s->rec_start = f.meta.t_ns; /* a jump or a pause: resume pacing from here, no catching up */
  } else {
    sleep_ns((f.meta.t_ns - s->rec_start) - (now - s->wall_start));
  }
  s->last_rec = f.meta.t_ns;
  return AR_OK;
}

void ar_source_close(ar_frame_source *s) {
  if (!s) return;
  ar_v4l2_close(s->device);
  ar_frame_reader_close(s->reader);
  free(s);
}

int ar_nearest_in_time(const int64_t *t, int n, int64_t x) {
  if (n <= 0) return -1;
  int lo = 0, hi = n - 1;
  while (lo < hi) { /* the first time >= x */
    int mid = (lo + hi) / 2;
    if (t[mid] < x) lo = mid + 1;
    else hi = mid;
  }
  if (lo > 0 && x - t[lo - 1] <= t[lo] - x) return lo - 1;
  return lo;
}

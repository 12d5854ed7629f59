/* Reading a session's stream for calibration: decoded frames, damaged ones left out, and whether
 * each frame's exposure is known to be in effect. */
#include "calib_internal.h"

#include <stdlib.h>
#include <string.h>

int calib_stream_open(calib_stream *s, const char *dir, const char *name) {
  memset(s, 0, sizeof *s);
  s->last_request_us = -1;
  int rc = ar_session_open(dir, &s->session);
  if (rc) return rc;
  int k = ar_session_find_stream(&s->session, name);
  if (k < 0) {
    ar_log(AR_LOG_ERROR, "%s: no stream '%s'", dir, name);
    return AR_ENOENT;
  }
  s->info = &s->session.streams[k];
  rc = ar_session_bracket_frames(dir, name, &s->bracketed, &s->n_bracketed);
  return rc ? rc : ar_frame_reader_open(&s->reader, &s->session, k);
}

/* The exposure a bracket event gives the frame, or -1. */
static int64_t bracket_exposure(const calib_stream *s, uint64_t sequence) {
  for (int i = 0; i < s->n_bracketed; i++)
    if (s->bracketed[i].sequence == sequence) return s->bracketed[i].exposure_us;
  return -1;
}

int calib_stream_next(calib_stream *s, int settle, enum ar_pixel_format format, ar_image *img, ar_recorded_frame *f,
                      bool *known) {
  for (;;) {
    int rc = ar_frame_reader_next(s->reader, f);
    if (rc) return rc;
    int64_t req = f->meta.exposure_req_us ? f->meta.exposure_req_us : f->meta.exposure_us;
    s->settled_run = req == s->last_request_us ? s->settled_run + 1 : 1;
    s->last_request_us = req;
    int64_t in_bracket_us = bracket_exposure(s, f->meta.sequence);
    if (in_bracket_us > 0) f->meta.exposure_us = in_bracket_us;
    bool bracketed = in_bracket_us > 0 || (f->meta.bracket_id >= 0 && !(f->meta.flags & AR_FRAME_SETTLING));
    *known = (s->settled_run >= settle || bracketed) && f->meta.exposure_us > 0;
    bool degraded = (f->meta.flags & AR_FRAME_DEGRADED) != 0;
    if (!degraded && ar_frame_decode(s->info->pixel_format, s->info->width, s->info->height, 0, f->bytes, f->size,
                                     format, img, &degraded) == AR_OK && !degraded)
      return AR_OK;
    ar_log(AR_LOG_WARN, "%s: frame %s left out: it is damaged (does not decode cleanly)", s->session.dir, f->filename);
  }
}

void calib_stream_close(calib_stream *s) {
  ar_frame_reader_close(s->reader);
  s->reader = NULL;
  free(s->bracketed);
  s->bracketed = NULL, s->n_bracketed = 0;
}

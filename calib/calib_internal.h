/* Inside arcalib: reading a session's stream for calibration; what the response methods share. */
#ifndef CALIB_INTERNAL_H
#define CALIB_INTERNAL_H

#include "arcalib.h"

/* One stream being read: the session (the reader points into it) and the reader, and how long the
 * current exposure has been asked for. */
typedef struct calib_stream {
  ar_session session;
  const ar_stream_info *info;
  ar_frame_reader *reader;
  int settled_run;        /* frames running with the same exposure asked for */
  int64_t last_request_us;
  ar_bracket_frame *bracketed; /* the frames of complete brackets (bracket events) */
  int n_bracketed;
} calib_stream;

int calib_stream_open(calib_stream *s, const char *dir, const char *name);

/* A bracket for response recovery: n >= 2 RGB8 images of one size, times > 0 (logged). */
int ar_response_check_bracket(const ar_image *const *images, const double *seconds, int n);
/* x[z] strictly increasing from x[128] outwards (a value that is not is set just beyond its
 * neighbour). Returns how many were set. */
int ar_response_make_increasing(double *x);
/* The next frame decoded (GRAY8 or RGB8 into img), skipping frames that do not decode cleanly or
 * are marked degraded (named in the log); *known: its exposure is known to be in effect: asked for
 * settle frames running, or in a bracket the recorder completed (a `bracket` event names it; then
 * f->meta.exposure_us is the event's), or marked in one by its index (bracket_id >= 0, not settling).
 * AR_EOF at the end. */
int calib_stream_next(calib_stream *s, int settle, enum ar_pixel_format format, ar_image *img, ar_recorded_frame *f,
                      bool *known);
void calib_stream_close(calib_stream *s);

#endif

/* arlux info: per stream, what a session holds (counts, duration, rates, exposures, gaps). */
#include "recording_internal.h"

#include <stdlib.h>
#include <string.h>

static void note_exposure(ar_stream_summary *s, int64_t us) {
  if (s->frames == 1 || us < s->exposure_min_us) s->exposure_min_us = us;
  if (s->frames == 1 || us > s->exposure_max_us) s->exposure_max_us = us;
  for (int i = 0; i < s->distinct_exposures; i++)
    if (s->exposures_us[i] == us) return;
  if (s->distinct_exposures < 64) s->exposures_us[s->distinct_exposures++] = us;
}

/* Reads one stream through the reader (which checks CRCs) and accumulates the summary. */
static int summarize_stream(const ar_session *session, int i, ar_stream_summary *s) {
  s->info = session->streams[i];
  ar_frame_reader *r;
  int rc = ar_frame_reader_open(&r, session, i);
  if (rc) return rc;
  ar_recorded_frame f;
  uint64_t last_seq = 0;
  int64_t last_bracket = -1, last_t = 0;
  int64_t period_ns = s->info.fps > 0 ? (int64_t)(1e9 / s->info.fps) : 0;
  while (ar_frame_reader_next(r, &f) == AR_OK) {
    s->frames++;
    s->bytes += (int64_t)f.size;
    note_exposure(s, f.meta.exposure_us);
    if (s->frames == 1) {
      s->first_t_ns = f.meta.t_ns;
    } else {
      if (f.meta.sequence > last_seq + 1) {
        s->sequence_gaps++;
        s->frames_missing += (int64_t)(f.meta.sequence - last_seq - 1);
      }
      if (period_ns > 0 && f.meta.t_ns - last_t > period_ns * 3 / 2) s->time_gaps++;
    }
    if (f.meta.bracket_id >= 0 && f.meta.bracket_id != last_bracket) s->brackets++;
    last_bracket = f.meta.bracket_id;
    last_seq = f.meta.sequence;
    last_t = s->last_t_ns = f.meta.t_ns;
  }
  s->skipped = ar_frame_reader_problems(r)->count;
  ar_frame_reader_close(r);
  /* the recorder (and synth) names its brackets in events.csv once they complete */
  ar_bracket_frame *bf;
  int n;
  if (ar_session_bracket_frames(session->dir, s->info.name, &bf, &n) == AR_OK) {
    int events = 0;
    for (int k = 0; k < n; k++) events += k == 0 || bf[k].bracket_id != bf[k - 1].bracket_id;
    if (events > s->brackets) s->brackets = events;
    free(bf);
  }
  s->duration_s = (double)(s->last_t_ns - s->first_t_ns) * 1e-9;
  s->rate_hz = s->frames > 1 && s->duration_s > 0 ? (s->frames - 1) / s->duration_s : 0;
  return AR_OK;
}

static int count_events(const char *dir) {
  char path[AR_PATH_MAX];
  if (ar_path_join(path, sizeof path, dir, "events.csv")) return 0;
  FILE *f;
  if (ar_input_open(path, AR_INPUT_TABLE_MAX_BYTES, &f)) return 0;
  int n = -1, c, last = '\n';
  while ((c = fgetc(f)) != EOF) {
    if (c == '\n') n++;
    last = c;
  }
  if (last != '\n') n++;
  fclose(f);
  return n < 0 ? 0 : n;
}

int ar_session_summarize(const char *dir, ar_session_summary *out) {
  memset(out, 0, sizeof *out);
  int rc = ar_session_open(dir, &out->session);
  if (rc) return rc;
  out->n_streams = out->session.n_streams;
  for (int i = 0; i < out->n_streams; i++) {
    rc = summarize_stream(&out->session, i, &out->streams[i]);
    if (rc) return rc;
  }
  out->events = count_events(dir);
  return AR_OK;
}

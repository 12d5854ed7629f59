/* A recorded session's probe brackets replayed: the frames each `bracket` event names (with the
 * exposures known to have taken effect), decoded into slots sized once. */
#include "arcapture.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOOK_AHEAD 4 /* groups a frame may skip ahead to (a bracket that lost a frame) */

struct ar_bracket_replay {
  ar_session session;
  const ar_stream_info *info;
  ar_frame_reader *reader;
  ar_bracket_frame *frames; /* every event's frames, grouped by bracket id in order */
  int n_frames;
  int group, group_end;     /* [group, group_end) of frames: the bracket being filled */
  bool filled[AR_BRACKET_MAX], damaged;
  int64_t last_t_ns;
  int skipped;
  ar_image slots[AR_BRACKET_MAX];
};

static int group_end(const ar_bracket_replay *r, int start) {
  int end = start;
  while (end < r->n_frames && r->frames[end].bracket_id == r->frames[start].bracket_id) end++;
  return end;
}

static void start_group(ar_bracket_replay *r, int start) {
  r->group = start, r->group_end = group_end(r, start);
  memset(r->filled, 0, sizeof r->filled), r->damaged = false;
}

int ar_bracket_replay_open(ar_bracket_replay **out, const char *dir, const char *stream) {
  *out = NULL;
  ar_bracket_replay *r = calloc(1, sizeof *r);
  if (!r) return AR_ENOMEM;
  int rc = ar_session_open(dir, &r->session), k = -1;
  if (!rc && (k = ar_session_find_stream(&r->session, stream)) < 0) {
    ar_log(AR_LOG_ERROR, "%s: no stream '%s'", dir, stream);
    rc = AR_ENOENT;
  }
  if (!rc) rc = ar_session_bracket_frames(dir, stream, &r->frames, &r->n_frames);
  if (!rc && r->n_frames == 0) {
    ar_log(AR_LOG_ERROR, "%s: stream '%s' has no recorded brackets (no `bracket` events: record with --bracket)", dir,
           stream);
    rc = AR_ENOTFOUND;
  }
  if (!rc) r->info = &r->session.streams[k], rc = ar_frame_reader_open(&r->reader, &r->session, k);
  for (int i = 0; !rc && i < AR_BRACKET_MAX; i++) rc = ar_image_alloc(&r->slots[i], AR_PIX_RGB8, r->info->width, r->info->height);
  for (int s = 0; !rc && s < r->n_frames; s = group_end(r, s))
    if (group_end(r, s) - s > AR_BRACKET_MAX) {
      ar_log(AR_LOG_ERROR, "%s: bracket %lld names more than %d frames", dir, (long long)r->frames[s].bracket_id,
             AR_BRACKET_MAX);
      rc = AR_EFORMAT;
    }
  if (rc) {
    ar_bracket_replay_close(r);
    return rc;
  }
  start_group(r, 0);
  *out = r;
  return AR_OK;
}

void ar_bracket_replay_close(ar_bracket_replay *r) {
  if (!r) return;
  ar_frame_reader_close(r->reader);
  free(r->frames);
  for (int i = 0; i < AR_BRACKET_MAX; i++) ar_image_free(&r->slots[i]);
  free(r);
}

void ar_bracket_replay_size(const ar_bracket_replay *r, int *width, int *height) {
  *width = r->info->width, *height = r->info->height;
}

int ar_bracket_replay_skipped(const ar_bracket_replay *r) { return r->skipped; }

/* Where the frame belongs: the slot in the group under way, after skipping the groups it passes (they
 * lost a frame); -1 when no group near names it (a settle frame, a frame outside brackets). */
static int place(ar_bracket_replay *r, uint64_t sequence) {
  for (int g = r->group, hops = 0; g < r->n_frames && hops <= LOOK_AHEAD; g = group_end(r, g), hops++)
    for (int i = g; i < group_end(r, g); i++) {
      if (r->frames[i].sequence != sequence) continue;
      for (; r->group < g; start_group(r, group_end(r, r->group))) {
        ar_log(AR_LOG_WARN, "%s: bracket %lld skipped: a frame of it is missing", r->session.dir,
               (long long)r->frames[r->group].bracket_id);
        r->skipped++;
      }
      return i - g;
    }
  return -1;
}

static bool complete(const ar_bracket_replay *r) {
  for (int i = 0; i < r->group_end - r->group; i++)
    if (!r->filled[i]) return false;
  return true;
}

/* The group under way as a bracket; then the next group. */
static void emit(ar_bracket_replay *r, ar_bracket *out) {
  memset(out, 0, sizeof *out);
  out->id = r->frames[r->group].bracket_id, out->count = r->group_end - r->group;
  for (int i = 0; i < out->count; i++) {
    out->seconds[i] = (double)r->frames[r->group + i].exposure_us * 1e-6;
    out->sequences[i] = r->frames[r->group + i].sequence;
    out->images[i] = &r->slots[i];
  }
  snprintf(out->decision, sizeof out->decision, "as recorded");
  start_group(r, r->group_end);
}

int ar_bracket_replay_next(ar_bracket_replay *r, ar_bracket *out, int64_t *t_ns) {
  while (r->group < r->n_frames) {
    ar_recorded_frame f;
    int rc = ar_frame_reader_next(r->reader, &f);
    if (rc == AR_EOF) break;
    if (rc) return rc;
    int slot = place(r, f.meta.sequence);
    if (slot < 0) continue;
    bool degraded = (f.meta.flags & AR_FRAME_DEGRADED) != 0;
    if (degraded || ar_frame_decode(r->info->pixel_format, r->info->width, r->info->height, 0, f.bytes, f.size,
                                    AR_PIX_RGB8, &r->slots[slot], &degraded) || degraded) {
      ar_log(AR_LOG_WARN, "%s: frame %s damaged: its bracket %lld is skipped", r->session.dir, f.filename,
             (long long)r->frames[r->group].bracket_id);
      r->damaged = true;
    }
    r->filled[slot] = true, r->last_t_ns = f.meta.t_ns;
    if (!complete(r)) continue;
    if (r->damaged) {
      r->skipped++;
      start_group(r, r->group_end);
      continue;
    }
    *t_ns = r->last_t_ns;
    emit(r, out);
    return 1;
  }
  for (; r->group < r->n_frames; start_group(r, r->group_end)) r->skipped++; /* named, never recorded */
  return 0;
}

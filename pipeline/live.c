/* The live run: a capture thread per camera (the probe's bracketing and exposure steering in its own),
 * a processing thread that drives the pipeline on its own GL context, and the latest frame handed to
 * the display. Probe brackets and scene frames are paired as the replay pairs them: each scene frame
 * is lit by every bracket completed by its capture time (CLOCK_MONOTONIC at dequeue), so that a
 * recording of the run replays into the same composites. Recording keeps the drivers' bytes, as
 * `arlux record` does, and closes cleanly on an unplug. */
#include "arpipeline.h"

#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define SCENE_SLOTS_EVERY 64 /* every_frame: frames that may wait for the processing */
#define SCENE_SLOTS_NEWEST 3
#define BRACKET_SLOTS 8
#define STALL_NS 2000000000LL
#define POLL_MS 20

enum { SCENE = 0, PROBE = 1 };
static const char *const role_names[2] = {"scene", "probe"};

typedef struct scene_slot {
  ar_frame_meta meta;
  int index;                   /* the frame's place among the scene frames captured, from 0 */
  uint8_t *bytes;
  size_t size, capacity;
} scene_slot;

typedef struct bracket_slot {
  ar_bracket bracket;          /* images point into this slot's */
  ar_image images[AR_BRACKET_MAX];
  int64_t t_ns;                /* its last frame's */
} bracket_slot;

typedef struct camera {
  struct ar_live *live;
  int role;
  ar_v4l2 *v;
  ar_v4l2_format format;
  char pixel_format[5];
  pthread_t thread;
  bool started;
  uint64_t last_sequence;
  bool have_sequence, restarted;
  int64_t last_frame_ns;
  int64_t exposure_req_us, exposure_us; /* the probe's manual exposure */
  ar_bracketer *bracketer;
  ar_image decoded;
} camera;

struct ar_live {
  ar_live_desc d;
  ar_pipeline_desc pd;
  ar_response probe_response;
  pthread_mutex_t lock;        /* everything below but the cameras' own fields */
  pthread_cond_t changed;
  bool stop;
  camera cams[2];
  int n_cams;
  bool probe_feed;             /* brackets come (a probe camera or a recorded probe) */
  pthread_t recorded_probe;
  bool recorded_probe_started;
  /* scene frames waiting for the processing: a ring */
  scene_slot scene[SCENE_SLOTS_EVERY];
  int scene_slots, scene_head, scene_count, scene_captured;
  /* complete probe brackets waiting: a ring */
  bracket_slot brackets[BRACKET_SLOTS];
  int bracket_head, bracket_count;
  bool probe_in_poll;          /* the probe thread waits for a frame: any later one is newer than now */
  int64_t probe_last_t_ns;     /* the last probe frame dequeued */
  /* recording */
  pthread_mutex_t record_lock;
  ar_session_writer *writer;
  int record_error;
  /* controls */
  bool controls_changed, frozen;
  ar_render_options effects;
  bool planner;
  /* processing */
  pthread_t worker;
  bool worker_started, worker_ready;
  int worker_rc;
  ar_timing *timing;
  char stage_names[AR_STAGE_COUNT][24];
  ar_stage_stats stages[AR_STAGE_COUNT];
  int n_stages;
  ar_live_view shared;         /* the latest processed frame */
  uint64_t taken_serial;       /* the last the display took */
  ar_live_status status;
};

static void deadline_in(struct timespec *ts, int ms) {
  clock_gettime(CLOCK_REALTIME, ts);
  int64_t ns = ts->tv_nsec + (int64_t)ms * 1000000LL;
  ts->tv_sec += (time_t)(ns / 1000000000LL), ts->tv_nsec = (long)(ns % 1000000000LL);
}

static void timed_wait(ar_live *l, int ms) {
  struct timespec ts;
  deadline_in(&ts, ms);
  pthread_cond_timedwait(&l->changed, &l->lock, &ts);
}

/* >>recording ------------------------------------------------------------------------------------ */

/* The responses in use, as CSV files of the session (so that its replay uses what the run used). */
static int write_response(ar_session_writer *w, const char *stream, const ar_response *r) {
  char path[AR_PATH_MAX + 64];
  snprintf(path, sizeof path, "%s/calib/response_%s.csv", ar_session_writer_dir(w), stream);
  return ar_response_save(path, r, "the response the live run used");
}

static int write_calibration(ar_live *l, ar_session_writer *w) {
  const ar_live_files *f = l->d.files;
  int rc = f ? ar_session_writer_copy(w, f->scene_camera, "calib/scene.yaml") : AR_OK;
  if (!rc && f && l->n_cams == 2) rc = ar_session_writer_copy(w, f->probe_camera, "calib/probe.yaml");
  if (!rc && f && l->n_cams == 2) rc = ar_session_writer_copy(w, f->probe_pose, "calib/probe_pose.yaml");
  if (!rc && f) rc = ar_session_writer_copy(w, f->board, "board.yaml");
  if (!rc) rc = write_response(w, "scene", &l->pd.scene_response);
  if (!rc && l->n_cams == 2) rc = write_response(w, "probe", &l->probe_response);
  return rc;
}

static void describe_stream(const camera *c, ar_stream_info *s, bool has_calibration) {
  memset(s, 0, sizeof *s);
  snprintf(s->name, sizeof s->name, "%s", role_names[c->role]);
  snprintf(s->device, sizeof s->device, "%s", ar_v4l2_path(c->v));
  s->width = c->format.width, s->height = c->format.height, s->fps = c->format.fps;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", c->pixel_format);
  if (has_calibration) snprintf(s->calibration, sizeof s->calibration, "calib/%s.yaml", role_names[c->role]);
}

/* Called with record_lock held. */
static int open_recording(ar_live *l, const char *dir) {
  ar_session_desc sd = {.dir = dir, .producer = l->d.command_line, .n_streams = l->n_cams,
                        .board = l->d.files ? "board.yaml" : NULL, .notes = "recorded by arlux run"};
  for (int i = 0; i < l->n_cams; i++) describe_stream(&l->cams[i], &sd.streams[i], l->d.files != NULL);
  ar_session_writer *w = NULL;
  int rc = ar_session_writer_create(&w, &sd);
  if (!rc) rc = write_calibration(l, w);
  if (rc) {
    ar_session_writer_close(w, ar_now_ns(), "the calibration could not be written");
    ar_log(AR_LOG_ERROR, "%s: the recording cannot be made (%s)", dir, ar_strerror(rc));
    return rc;
  }
  ar_session_writer_event(w, ar_now_ns(), NULL, "start", l->d.command_line ? l->d.command_line : "arlux run");
  for (int i = 0; i < l->n_cams; i++) {
    char detail[AR_PATH_MAX + 96];
    snprintf(detail, sizeof detail, "%s, '%s' at %s", ar_v4l2_path(l->cams[i].v), ar_v4l2_card(l->cams[i].v),
             ar_v4l2_bus(l->cams[i].v));
    ar_session_writer_event(w, ar_now_ns(), role_names[i], "camera", detail);
  }
  l->writer = w, l->record_error = 0;
  pthread_mutex_lock(&l->lock);
  l->status.recording = true, l->status.recorded[0] = l->status.recorded[1] = 0, l->status.record_end[0] = 0;
  snprintf(l->status.record_dir, sizeof l->status.record_dir, "%s", dir);
  pthread_mutex_unlock(&l->lock);
  return AR_OK;
}

/* Called with record_lock held. */
static int close_recording(ar_live *l, const char *reason) {
  if (!l->writer) return AR_OK;
  int rc = ar_session_writer_close(l->writer, ar_now_ns(), reason);
  l->writer = NULL;
  pthread_mutex_lock(&l->lock);
  l->status.recording = false;
  snprintf(l->status.record_end, sizeof l->status.record_end, "%s", reason);
  pthread_mutex_unlock(&l->lock);
  if (rc) ar_log(AR_LOG_ERROR, "%s: the recording closed with an error (%s)", l->status.record_dir, ar_strerror(rc));
  return rc ? rc : l->record_error;
}

int ar_live_record(ar_live *l, const char *dir) {
  pthread_mutex_lock(&l->record_lock);
  int rc = l->writer ? AR_ESTATE : open_recording(l, dir);
  pthread_mutex_unlock(&l->record_lock);
  return rc;
}

int ar_live_record_stop(ar_live *l, const char *reason) {
  pthread_mutex_lock(&l->record_lock);
  int rc = close_recording(l, reason);
  pthread_mutex_unlock(&l->record_lock);
  return rc;
}

/* A frame into the recording under way; a full disk or a write error closes it with the reason. */
static void record_frame(ar_live *l, const camera *c, const ar_frame_meta *m, const uint8_t *bytes, size_t size) {
  pthread_mutex_lock(&l->record_lock);
  if (l->writer) {
    int rc = ar_session_writer_frame(l->writer, c->role, m, bytes, size, ar_fourcc_extension(c->format.fourcc));
    if (rc) {
      l->record_error = rc;
      close_recording(l, rc == AR_ENOSPC ? "storage full" : "the session could not be written");
    } else {
      pthread_mutex_lock(&l->lock);
      l->status.recorded[c->role]++;
      pthread_mutex_unlock(&l->lock);
    }
  }
  pthread_mutex_unlock(&l->record_lock);
}

static void record_event(ar_live *l, int64_t t_ns, const char *stream, const char *event, const char *detail) {
  pthread_mutex_lock(&l->record_lock);
  if (l->writer) ar_session_writer_event(l->writer, t_ns, stream, event, detail);
  pthread_mutex_unlock(&l->record_lock);
}

/* >>capture -------------------------------------------------------------------------------------- */

/* A camera lost: said in the status and the recording (which closes: its data is kept), and the run
 * ends when configured so. */
static void camera_lost(ar_live *l, camera *c, const char *what) {
  char reason[200];
  snprintf(reason, sizeof reason, "%s camera lost: %.150s", role_names[c->role], what);
  ar_log(AR_LOG_ERROR, "%s", reason);
  record_event(l, ar_now_ns(), role_names[c->role], "device_lost", what);
  ar_live_record_stop(l, reason);
  pthread_mutex_lock(&l->lock);
  if (c->role == SCENE) l->status.scene_lost = true, snprintf(l->status.scene_problem, 200, "%s", reason);
  else l->status.probe_lost = true, snprintf(l->status.probe_problem, 200, "%s", reason);
  if (l->d.exit_on_unplug && !l->status.stopped)
    l->status.stopped = true, snprintf(l->status.stop_reason, sizeof l->status.stop_reason, "%s", reason);
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
}

/* No frame for STALL_NS: one restart (a stalled UVC stream often comes back), then the camera is lost. */
static bool stalled(ar_live *l, camera *c) {
  if (ar_now_ns() - c->last_frame_ns <= STALL_NS) return false;
  char detail[AR_PATH_MAX + 96];
  snprintf(detail, sizeof detail, "no frame from %s for %lld ms%s", ar_v4l2_path(c->v),
           (long long)((ar_now_ns() - c->last_frame_ns) / 1000000), c->restarted ? " after a restart" : "");
  if (!c->restarted) {
    c->restarted = true, c->last_frame_ns = ar_now_ns();
    record_event(l, ar_now_ns(), role_names[c->role], "restart", detail);
    if (ar_v4l2_restart(c->v, detail) == AR_OK) return false;
  }
  camera_lost(l, c, detail);
  return true;
}

/* The metadata the recorder writes (so that a replay sees what the run saw). */
static void complete_meta(ar_live *l, camera *c, ar_frame_meta *m) {
  if (c->have_sequence && m->sequence > c->last_sequence + 1) {
    char detail[64];
    snprintf(detail, sizeof detail, "%llu frames", (unsigned long long)(m->sequence - c->last_sequence - 1));
    record_event(l, m->t_ns, role_names[c->role], "drop", detail);
    pthread_mutex_lock(&l->lock);
    l->status.driver_drops += (int)(m->sequence - c->last_sequence - 1);
    pthread_mutex_unlock(&l->lock);
    m->flags |= AR_FRAME_DROPPED_BEFORE;
  }
  c->last_sequence = m->sequence, c->have_sequence = true, c->last_frame_ns = ar_now_ns(), c->restarted = false;
  m->exposure_req_us = c->exposure_req_us, m->exposure_us = c->exposure_us, m->gain = 1;
  snprintf(m->stream, sizeof m->stream, "%s", role_names[c->role]);
}

/* The frame into the scene ring (every_frame: waiting while it is full; else the oldest waiting is
 * dropped). False when the run stops. */
static bool queue_scene(ar_live *l, const ar_frame_meta *m, const uint8_t *bytes, size_t size) {
  pthread_mutex_lock(&l->lock);
  while (l->d.every_frame && l->scene_count == l->scene_slots && !l->stop) timed_wait(l, 100);
  if (l->stop) {
    pthread_mutex_unlock(&l->lock);
    return false;
  }
  if (l->scene_count == l->scene_slots) { /* the oldest waiting is dropped */
    l->scene_head = (l->scene_head + 1) % l->scene_slots, l->scene_count--;
    l->status.scene_dropped++;
  }
  scene_slot *s = &l->scene[(l->scene_head + l->scene_count) % l->scene_slots];
  if (size > s->capacity) {
    uint8_t *grown = realloc(s->bytes, size);
    if (!grown) {
      pthread_mutex_unlock(&l->lock);
      ar_log(AR_LOG_ERROR, "scene frame %d: no memory for its %zu bytes: dropped", l->scene_captured, size);
      return true;
    }
    s->bytes = grown, s->capacity = size;
  }
  memcpy(s->bytes, bytes, size);
  s->size = size, s->meta = *m, s->index = l->scene_captured++;
  l->scene_count++;
  l->status.scene_frames++;
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
  return true;
}

/* A complete bracket into the bracket ring (every_frame: waiting while it is full; else the oldest is
 * dropped). */
static void queue_bracket(ar_live *l, const ar_bracket *b, int64_t t_ns) {
  pthread_mutex_lock(&l->lock);
  while (l->d.every_frame && l->bracket_count == BRACKET_SLOTS && !l->stop) timed_wait(l, 100);
  if (l->bracket_count == BRACKET_SLOTS) {
    l->bracket_head = (l->bracket_head + 1) % BRACKET_SLOTS, l->bracket_count--;
    l->status.brackets_dropped++;
  }
  bracket_slot *s = &l->brackets[(l->bracket_head + l->bracket_count) % BRACKET_SLOTS];
  s->bracket = *b, s->t_ns = t_ns;
  for (int i = 0; i < b->count; i++) {
    memcpy(s->images[i].data, b->images[i]->data, s->images[i].stride * (size_t)s->images[i].height);
    s->bracket.images[i] = &s->images[i];
  }
  l->bracket_count++;
  l->status.brackets++;
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
}

/* The probe frame decoded and fed to the bracketer; a complete bracket queued (and noted in the
 * recording); the next exposure set on the camera. */
static void steer_probe(ar_live *l, camera *c, const ar_frame_meta *m, const uint8_t *bytes, size_t size) {
  bool degraded = false;
  if (ar_frame_decode(c->pixel_format, c->format.width, c->format.height, c->format.stride, bytes, size, AR_PIX_RGB8,
                      &c->decoded, &degraded))
    return;
  ar_frame_meta fm = *m;
  if (degraded) fm.flags |= AR_FRAME_DEGRADED;
  ar_bracket b;
  if (ar_bracketer_feed(c->bracketer, &fm, &c->decoded, &b) == 1) {
    char detail[400];
    ar_bracket_event_detail(&b, detail, sizeof detail);
    record_event(l, m->t_ns, "probe", "bracket", detail);
    queue_bracket(l, &b, m->t_ns);
  }
  int64_t want = ar_bracketer_request(c->bracketer), readback = 0;
  if (want == c->exposure_req_us || ar_v4l2_set_exposure(c->v, want, &readback) != AR_OK) return;
  char detail[96];
  snprintf(detail, sizeof detail, "requested %lld us, read back %lld us", (long long)want, (long long)readback);
  record_event(l, ar_now_ns(), "probe", "exposure_change", detail);
  c->exposure_req_us = want, c->exposure_us = readback;
}

static void set_probe_waiting(ar_live *l, bool in_poll) {
  pthread_mutex_lock(&l->lock);
  l->probe_in_poll = in_poll;
  if (in_poll) pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
}

/* One frame, if one comes within POLL_MS: recorded, queued (scene) or bracketed (probe). False when
 * the camera is gone. */
static bool capture_one(ar_live *l, camera *c) {
  struct pollfd fd = {.fd = ar_v4l2_fd(c->v), .events = POLLIN};
  if (c->role == PROBE) set_probe_waiting(l, true);
  int ready = poll(&fd, 1, POLL_MS);
  if (c->role == PROBE) set_probe_waiting(l, false);
  if (ready <= 0) return !stalled(l, c);
  ar_frame_meta m;
  const uint8_t *bytes;
  size_t size;
  int rc = ar_v4l2_next(c->v, &m, &bytes, &size);
  if (rc == AR_ENODEV) {
    camera_lost(l, c, ar_v4l2_path(c->v));
    return false;
  }
  if (rc) return rc == AR_EIO || rc == AR_ETIMEDOUT ? !stalled(l, c) : (camera_lost(l, c, ar_strerror(rc)), false);
  complete_meta(l, c, &m);
  if (c->role == PROBE) {
    pthread_mutex_lock(&l->lock);
    l->probe_last_t_ns = m.t_ns, l->status.probe_frames++;
    pthread_mutex_unlock(&l->lock);
  }
  record_frame(l, c, &m, bytes, size);
  bool go_on = c->role == SCENE ? queue_scene(l, &m, bytes, size) : (steer_probe(l, c, &m, bytes, size), true);
  c->last_frame_ns = ar_now_ns(); /* a wait for the processing (every_frame) is no stall */
  return go_on;
}

static bool stopping(ar_live *l) {
  pthread_mutex_lock(&l->lock);
  bool stop = l->stop;
  pthread_mutex_unlock(&l->lock);
  return stop;
}

static void *capture_thread(void *arg) {
  camera *c = arg;
  ar_live *l = c->live;
  while (!stopping(l) && capture_one(l, c)) {
  }
  if (c->role == PROBE) set_probe_waiting(l, true); /* no later frame will come: the processing need not wait */
  return NULL;
}

/* >>a recorded probe ----------------------------------------------------------------------------- */

/* Sleeps until t_ns (in short steps, to stop at once); false when the run stops. */
static bool sleep_until(ar_live *l, int64_t t_ns) {
  while (!stopping(l)) {
    int64_t left = t_ns - ar_now_ns();
    if (left <= 0) return true;
    if (left > 50000000LL) left = 50000000LL;
    struct timespec ts = {0, (long)left};
    nanosleep(&ts, NULL);
  }
  return false;
}

/* One pass over the session's recorded brackets, each released at its recorded time after the pass's
 * start (its time: now, as a live bracket's); how many. */
static int replay_probe_once(ar_live *l) {
  ar_bracket_replay *r = NULL;
  if (ar_bracket_replay_open(&r, l->d.probe_session, "probe")) return -1;
  int64_t start = ar_now_ns(), first = -1, t;
  int n = 0;
  ar_bracket b;
  while (!stopping(l) && ar_bracket_replay_next(r, &b, &t) == 1) {
    if (first < 0) first = t;
    set_probe_waiting(l, true);
    bool go_on = sleep_until(l, start + (t - first));
    set_probe_waiting(l, false);
    if (!go_on) break;
    queue_bracket(l, &b, ar_now_ns());
    n++;
  }
  ar_bracket_replay_close(r);
  return n;
}

static void *recorded_probe_thread(void *arg) {
  ar_live *l = arg;
  while (!stopping(l) && replay_probe_once(l) > 0) {
  }
  if (!stopping(l)) {
    pthread_mutex_lock(&l->lock);
    l->status.probe_lost = true;
    snprintf(l->status.probe_problem, sizeof l->status.probe_problem, "the recorded probe of %.150s gives no bracket",
             l->d.probe_session);
    pthread_mutex_unlock(&l->lock);
  }
  set_probe_waiting(l, true);
  return NULL;
}

/* >>processing ----------------------------------------------------------------------------------- */

/* Brackets completed by t_ns (the replay's pairing) into the pipeline, in order; returns with the
 * lock held. A bracket still to come is known to be later once the probe thread waits for a frame, or
 * has dequeued one later than t_ns, or is gone. */
static void feed_brackets(ar_live *l, ar_pipeline *p, int64_t t_ns) {
  for (;;) {
    if (l->bracket_count > 0 && l->brackets[l->bracket_head].t_ns <= t_ns) {
      bracket_slot *s = &l->brackets[l->bracket_head];
      bool frozen = l->frozen;
      pthread_mutex_unlock(&l->lock);
      int rc = frozen ? AR_OK : ar_pipeline_probe(p, &s->bracket, s->t_ns);
      pthread_mutex_lock(&l->lock);
      l->status.brackets_fused += !frozen && rc == AR_OK;
      l->bracket_head = (l->bracket_head + 1) % BRACKET_SLOTS, l->bracket_count--;
      pthread_cond_broadcast(&l->changed);
      continue;
    }
    bool later_known = !l->probe_feed || l->probe_in_poll || l->probe_last_t_ns > t_ns || l->status.probe_lost ||
                       (l->bracket_count > 0 && l->brackets[l->bracket_head].t_ns > t_ns);
    if (later_known || l->stop) return;
    timed_wait(l, 50);
  }
}

/* The next scene frame to process (every_frame: the oldest; else the newest, older ones dropped),
 * copied out of the ring into *mine. False when the run stops. Lock held on entry and exit. */
static bool next_scene(ar_live *l, scene_slot *mine) {
  while (l->scene_count == 0 && !l->stop) timed_wait(l, 100);
  if (l->stop) return false;
  if (!l->d.every_frame && l->scene_count > 1) {
    l->status.scene_dropped += l->scene_count - 1;
    l->scene_head = (l->scene_head + l->scene_count - 1) % l->scene_slots, l->scene_count = 1;
  }
  scene_slot *s = &l->scene[l->scene_head];
  if (s->size > mine->capacity) {
    uint8_t *grown = realloc(mine->bytes, s->size);
    if (!grown) return false;
    mine->bytes = grown, mine->capacity = s->size;
  }
  memcpy(mine->bytes, s->bytes, s->size);
  mine->size = s->size, mine->meta = s->meta, mine->index = s->index;
  l->scene_head = (l->scene_head + 1) % l->scene_slots, l->scene_count--;
  pthread_cond_broadcast(&l->changed);
  return true;
}

static int copy_image(const ar_image *src, ar_image *dst) {
  if (!dst->data || dst->width != src->width || dst->height != src->height || dst->format != src->format) {
    ar_image_free(dst);
    int rc = ar_image_alloc(dst, src->format, src->width, src->height);
    if (rc) return rc;
  }
  for (int y = 0; y < src->height; y++)
    memcpy(ar_image_at(dst, 0, y), ar_image_at(src, 0, y), (size_t)src->width * ar_pixel_size(src->format));
  return AR_OK;
}

/* The frame into a view (its images copied; the probe's only when its bracket changed). */
static int copy_view(const ar_pipeline_frame *f, ar_live_view *v) {
  if (!v->detections && !(v->detections = calloc(AR_BOARD_MAX_TAGS, sizeof *v->detections))) return AR_ENOMEM;
  int rc = copy_image(f->original, &v->original);
  if (!rc) rc = copy_image(f->composite, &v->composite);
  if (!rc && f->probe_radiance && (f->bracket_id != v->probe_bracket_id || !v->probe.data)) {
    rc = copy_image(f->probe_radiance, &v->probe);
    v->probe_bracket_id = f->bracket_id;
  }
  if (rc) return rc;
  v->frame = *f;
  memcpy(v->detections, f->detections, (size_t)f->n_detections * sizeof *v->detections);
  v->frame.detections = v->detections;
  v->frame.original = &v->original, v->frame.composite = &v->composite;
  v->frame.probe_radiance = v->probe.data ? &v->probe : NULL;
  return AR_OK;
}

/* The frame for the display (every_frame: once the display has taken the one before). */
static void publish(ar_live *l, const ar_pipeline_frame *f) {
  pthread_mutex_lock(&l->lock);
  while (l->d.every_frame && l->taken_serial < l->shared.serial && !l->stop) timed_wait(l, 100);
  if (copy_view(f, &l->shared) == AR_OK) {
    l->shared.serial++;
    l->shared.done_ns = ar_now_ns();
    l->shared.scene_queued = l->scene_count;
  }
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
}

static void keep_stage_stats(ar_live *l, const ar_pipeline *p) {
  const ar_timing *t = ar_pipeline_timing(p);
  for (int i = 0; i < ar_timing_stage_count(t) && l->n_stages < AR_STAGE_COUNT; i++) {
    ar_stage_stats st;
    if (ar_timing_stats(t, i, &st)) continue;
    snprintf(l->stage_names[l->n_stages], sizeof l->stage_names[0], "%s", st.name);
    st.name = NULL;
    l->stages[l->n_stages++] = st;
  }
}

static void process_frames(ar_live *l, ar_pipeline *p) {
  scene_slot mine = {0};
  ar_pipeline_frame f;
  pthread_mutex_lock(&l->lock);
  while (next_scene(l, &mine)) {
    feed_brackets(l, p, mine.meta.t_ns);
    bool changed = l->controls_changed;
    ar_render_options effects = l->effects;
    bool planner = l->planner;
    l->controls_changed = false;
    pthread_mutex_unlock(&l->lock);
    if (changed) ar_pipeline_set_effects(p, &effects, planner);
    int rc = ar_pipeline_scene(p, mine.index, l->cams[SCENE].pixel_format, &mine.meta, mine.bytes, mine.size, &f);
    if (rc == AR_OK) publish(l, &f);
    else if (rc == AR_EDECODE) ar_log(AR_LOG_WARN, "scene frame %d: %s", mine.index, f.note);
    else ar_log(AR_LOG_ERROR, "scene frame %d: the pipeline failed (%s)", mine.index, ar_strerror(rc));
    pthread_mutex_lock(&l->lock);
  }
  pthread_mutex_unlock(&l->lock);
  free(mine.bytes);
}

static void *processing_thread(void *arg) {
  ar_live *l = arg;
  ar_pipeline *p = NULL;
  int rc = l->d.gl_attach ? l->d.gl_attach(l->d.gl) : AR_OK;
  if (!rc) rc = ar_pipeline_create(&p, &l->pd);
  pthread_mutex_lock(&l->lock);
  l->worker_ready = true, l->worker_rc = rc;
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
  if (!rc) process_frames(l, p);
  if (p) keep_stage_stats(l, p);
  ar_pipeline_destroy(p);
  if (l->d.gl_detach) l->d.gl_detach(l->d.gl);
  return NULL;
}

/* >>start and stop ------------------------------------------------------------------------------- */

static int open_camera(ar_live *l, int role, const char *device, int width, int height) {
  camera *c = &l->cams[role];
  c->live = l, c->role = role;
  ar_v4l2_desc vd = {.device = device, .width = width, .height = height, .fps = l->d.fps, .timeout_ms = POLL_MS};
  int rc = ar_v4l2_open(&c->v, &vd);
  if (rc) return rc;
  ar_v4l2_format_of(c->v, &c->format);
  ar_fourcc_name(c->format.fourcc, c->pixel_format);
  c->last_frame_ns = ar_now_ns();
  l->n_cams = role + 1;
  return AR_OK;
}

/* The cameras must deliver the calibration's size: the pipeline's camera model is for it. */
static int check_size(const camera *c, const ar_camera *model) {
  if (c->format.width == model->width && c->format.height == model->height) return AR_OK;
  ar_log(AR_LOG_ERROR, "%s: the driver gives %dx%d frames, and the %s camera's calibration is for %dx%d: calibrate at this "
                       "size or pick a camera mode of the calibration's size",
         ar_v4l2_path(c->v), c->format.width, c->format.height, role_names[c->role], model->width, model->height);
  return AR_EINVAL;
}

static int alloc_bracket_slots(ar_live *l, int width, int height) {
  int rc = AR_OK;
  for (int s = 0; s < BRACKET_SLOTS && !rc; s++)
    for (int i = 0; i < AR_BRACKET_MAX && !rc; i++) rc = ar_image_alloc(&l->brackets[s].images[i], AR_PIX_RGB8, width, height);
  l->probe_feed = !rc;
  return rc;
}

/* A recorded probe: its frames must be the size of the probe's calibration. */
static int open_recorded_probe(ar_live *l) {
  ar_bracket_replay *r = NULL;
  int rc = ar_bracket_replay_open(&r, l->d.probe_session, "probe"), w = 0, h = 0;
  if (!rc) ar_bracket_replay_size(r, &w, &h);
  ar_bracket_replay_close(r);
  if (rc) return rc;
  if (w != l->pd.probe_camera.width || h != l->pd.probe_camera.height) {
    ar_log(AR_LOG_ERROR, "%s: the recorded probe is %dx%d, its calibration %dx%d", l->d.probe_session, w, h,
           l->pd.probe_camera.width, l->pd.probe_camera.height);
    return AR_EINVAL;
  }
  return alloc_bracket_slots(l, w, h);
}

/* The probe's bracketing: the exposures it takes, within its frame time; manual exposure set. */
static int start_bracketing(ar_live *l) {
  camera *c = &l->cams[PROBE];
  ar_bracket_desc bd = {.width = c->format.width, .height = c->format.height, .response = &l->probe_response,
                        .adaptive = l->d.adaptive, .quantum_us = 100};
  if (ar_v4l2_exposure_range(c->v, &bd.min_us, &bd.max_us) == AR_OK && c->format.fps > 0 &&
      bd.max_us > (int64_t)(1e6 / c->format.fps))
    bd.max_us = (int64_t)(1e6 / c->format.fps); /* longer would slow the frame rate */
  int rc = ar_bracketer_create(&c->bracketer, &bd);
  if (!rc) rc = ar_image_alloc(&c->decoded, AR_PIX_RGB8, bd.width, bd.height);
  if (!rc) rc = alloc_bracket_slots(l, bd.width, bd.height);
  if (rc) return rc;
  c->exposure_req_us = ar_bracketer_request(c->bracketer);
  if (ar_v4l2_set_exposure(c->v, c->exposure_req_us, &c->exposure_us) != AR_OK) {
    ar_log(AR_LOG_ERROR, "%s: the probe's bracketing needs manual exposure, which the camera refused", ar_v4l2_path(c->v));
    return AR_EINVAL;
  }
  return AR_OK;
}

/* The scene camera's exposure, manual and known: the one asked for, else the one it has now. Without
 * an exposure control, its frame time is assumed (said: the objects' brightness is then approximate). */
static void fix_scene_exposure(ar_live *l) {
  camera *c = &l->cams[SCENE];
  int64_t us = l->d.scene_exposure_us;
  if (us <= 0 && ar_v4l2_get_exposure(c->v, &us) != AR_OK) us = 0;
  if (us > 0 && ar_v4l2_set_exposure(c->v, us, &c->exposure_us) == AR_OK) {
    c->exposure_req_us = us;
    ar_log(AR_LOG_INFO, "%s: the scene camera's exposure is fixed at %lld us%s", ar_v4l2_path(c->v),
           (long long)c->exposure_us, l->d.scene_exposure_us > 0 ? "" : " (its value at the start)");
    return;
  }
  c->exposure_req_us = 0;
  c->exposure_us = c->format.fps > 0 ? (int64_t)(1e6 / c->format.fps) : 33333;
  ar_log(AR_LOG_WARN, "%s: the scene camera's exposure cannot be read or set; its frame time (%lld us) is assumed, so "
                      "the virtual objects' brightness is approximate", ar_v4l2_path(c->v), (long long)c->exposure_us);
}

static int open_cameras(ar_live *l) {
  const ar_camera *scene = &l->pd.scene_camera;
  int rc = open_camera(l, SCENE, l->d.scene_device, l->d.width ? l->d.width : scene->width,
                       l->d.height ? l->d.height : scene->height);
  if (!rc) rc = check_size(&l->cams[SCENE], scene);
  if (!rc) fix_scene_exposure(l);
  if (!rc && l->d.probe_device) {
    rc = open_camera(l, PROBE, l->d.probe_device, l->pd.probe_camera.width, l->pd.probe_camera.height);
    if (!rc) rc = check_size(&l->cams[PROBE], &l->pd.probe_camera);
    if (!rc) rc = start_bracketing(l);
  } else if (!rc && l->d.probe_session) {
    rc = open_recorded_probe(l);
  }
  return rc;
}

static int start_threads(ar_live *l) {
  if (pthread_create(&l->worker, NULL, processing_thread, l)) return AR_ENOMEM;
  l->worker_started = true;
  pthread_mutex_lock(&l->lock);
  while (!l->worker_ready) pthread_cond_wait(&l->changed, &l->lock);
  int rc = l->worker_rc;
  pthread_mutex_unlock(&l->lock);
  if (rc) return rc;
  for (int i = 0; i < l->n_cams; i++) {
    if (pthread_create(&l->cams[i].thread, NULL, capture_thread, &l->cams[i])) return AR_ENOMEM;
    l->cams[i].started = true;
  }
  if (l->d.probe_session && !l->d.probe_device) {
    if (pthread_create(&l->recorded_probe, NULL, recorded_probe_thread, l)) return AR_ENOMEM;
    l->recorded_probe_started = true;
  }
  return AR_OK;
}

int ar_live_start(ar_live **out, const ar_live_desc *desc, const ar_pipeline_desc *pd) {
  *out = NULL;
  if (!desc || !desc->scene_device || !pd || ((desc->probe_device || desc->probe_session) && !pd->has_probe))
    return AR_EINVAL;
  ar_live *l = calloc(1, sizeof *l);
  if (!l) return AR_ENOMEM;
  l->d = *desc, l->pd = *pd, l->probe_response = pd->probe_response;
  l->scene_slots = desc->every_frame ? SCENE_SLOTS_EVERY : SCENE_SLOTS_NEWEST;
  l->effects = pd->effects, l->planner = pd->planner;
  l->shared.probe_bracket_id = -2;
  if (!desc->probe_device && !desc->probe_session) l->pd.has_probe = false; /* lit by the static map */
  pthread_mutex_init(&l->lock, NULL);
  pthread_mutex_init(&l->record_lock, NULL);
  pthread_cond_init(&l->changed, NULL);
  int rc = open_cameras(l);
  if (!rc && desc->record_dir) rc = ar_live_record(l, desc->record_dir);
  if (!rc) rc = start_threads(l);
  if (rc) {
    ar_live_stop(l, NULL, NULL, NULL);
    return rc;
  }
  *out = l;
  return AR_OK;
}

int ar_live_stop(ar_live *l, ar_stage_stats *stages, char (*names)[24], int *n_stages) {
  if (n_stages) *n_stages = 0;
  if (!l) return AR_OK;
  pthread_mutex_lock(&l->lock);
  l->stop = true;
  pthread_cond_broadcast(&l->changed);
  pthread_mutex_unlock(&l->lock);
  for (int i = 0; i < 2; i++)
    if (l->cams[i].started) pthread_join(l->cams[i].thread, NULL);
  if (l->recorded_probe_started) pthread_join(l->recorded_probe, NULL);
  if (l->worker_started) pthread_join(l->worker, NULL);
  int rc = ar_live_record_stop(l, "stopped");
  for (int i = 0; n_stages && i < l->n_stages; i++) {
    if (stages) stages[i] = l->stages[i];
    if (names) snprintf(names[i], 24, "%s", l->stage_names[i]);
    *n_stages = i + 1;
  }
  for (int i = 0; i < 2; i++) {
    ar_v4l2_close(l->cams[i].v);
    ar_bracketer_destroy(l->cams[i].bracketer);
    ar_image_free(&l->cams[i].decoded);
  }
  for (int s = 0; s < SCENE_SLOTS_EVERY; s++) free(l->scene[s].bytes);
  for (int s = 0; s < BRACKET_SLOTS; s++)
    for (int i = 0; i < AR_BRACKET_MAX; i++) ar_image_free(&l->brackets[s].images[i]);
  ar_live_view_free(&l->shared);
  pthread_cond_destroy(&l->changed);
  pthread_mutex_destroy(&l->record_lock);
  pthread_mutex_destroy(&l->lock);
  free(l);
  return rc;
}

/* >>the display's side --------------------------------------------------------------------------- */

int ar_live_take(ar_live *l, ar_live_view *v) {
  pthread_mutex_lock(&l->lock);
  int taken = 0;
  if (l->shared.serial > v->serial && copy_view(&l->shared.frame, v) == AR_OK) {
    v->serial = l->taken_serial = l->shared.serial, v->done_ns = l->shared.done_ns, v->scene_queued = l->shared.scene_queued;
    pthread_cond_broadcast(&l->changed);
    taken = 1;
  }
  pthread_mutex_unlock(&l->lock);
  return taken;
}

void ar_live_wait(ar_live *l, uint64_t serial, int timeout_ms) {
  pthread_mutex_lock(&l->lock);
  if (l->shared.serial <= serial && !l->status.stopped) timed_wait(l, timeout_ms);
  pthread_mutex_unlock(&l->lock);
}

void ar_live_get_status(ar_live *l, ar_live_status *out) {
  pthread_mutex_lock(&l->lock);
  *out = l->status;
  out->lighting_frozen = l->frozen;
  pthread_mutex_unlock(&l->lock);
}

void ar_live_set_effects(ar_live *l, const ar_render_options *effects, bool planner) {
  pthread_mutex_lock(&l->lock);
  l->effects = *effects, l->planner = planner, l->controls_changed = true;
  pthread_mutex_unlock(&l->lock);
}

void ar_live_freeze_lighting(ar_live *l, bool frozen) {
  pthread_mutex_lock(&l->lock);
  l->frozen = frozen;
  pthread_mutex_unlock(&l->lock);
}

void ar_live_view_free(ar_live_view *v) {
  if (!v) return;
  ar_image_free(&v->original);
  ar_image_free(&v->composite);
  ar_image_free(&v->probe);
  free(v->detections);
  memset(v, 0, sizeof *v);
  v->probe_bracket_id = -2;
}

/* The recorder: both cameras polled together, every frame written with the driver's bytes and its
 * metadata, the probe's exposure cycled through brackets and each bracket fused as it completes,
 * and every way of stopping (end, Ctrl-C, unplug, a stall that a restart does not cure, full disk)
 * closing the session cleanly with its reason. */
#include "arcapture.h"

#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define STALL_NS 2000000000LL

typedef struct cam {
  ar_v4l2 *v;
  bool restarted; /* after a stall, once */
  ar_v4l2_format format;
  uint64_t last_sequence;
  bool have_sequence;
  int64_t last_frame_ns;
  int64_t exposure_req_us, exposure_us;
} cam;

static void describe(ar_stream_info *s, const char *name, const cam *c) {
  char buf[8];
  memset(s, 0, sizeof *s);
  snprintf(s->name, sizeof s->name, "%s", name);
  snprintf(s->device, sizeof s->device, "%s", ar_v4l2_path(c->v));
  s->width = c->format.width, s->height = c->format.height, s->fps = c->format.fps;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", ar_fourcc_name(c->format.fourcc, buf));
}

typedef struct recorder {
  const ar_record_desc *d;
  ar_record_result *r;
  ar_session_writer *w;
  cam cams[2];
  int n;
  ar_bracketer *bracketer;
  ar_hdr_fuser *fuser;
  ar_response response;
  ar_image decoded;
  int64_t start_ns, bytes;
} recorder;

static void stop_with(recorder *rc, const char *fmt, const char *arg) {
  if (!rc->r->reason[0]) snprintf(rc->r->reason, sizeof rc->r->reason, fmt, arg);
}

/* A complete bracket as an event: its id, its frames' sequences and their exposures, so that a
 * reader knows which frames' exposures are known to have taken effect. */
static void note_bracket(recorder *rc, int64_t t_ns, const ar_bracket *b) {
  char detail[400];
  ar_bracket_event_detail(b, detail, sizeof detail);
  ar_session_writer_event(rc->w, t_ns, "probe", "bracket", detail);
  rc->r->brackets++;
}

/* A complete bracket fused at once (into the fuser's buffers), its result as an `hdr` event and
 * handed to the caller. */
static void fuse_bracket(recorder *rc, int64_t t_ns, const ar_bracket *b) {
  ar_hdr_frame h;
  if (ar_hdr_fuser_fuse(rc->fuser, b->images, b->seconds, b->count, b->id, t_ns, &h)) return;
  long pixels = h.stats.valid + h.stats.saturated + h.stats.black;
  double share = pixels > 0 ? 100.0 / (double)pixels : 0;
  char detail[200];
  snprintf(detail, sizeof detail, "id %lld: valid %.1f %%, saturated %.1f %%, black %.1f %%, ghost %.1f %%, %.2f ms",
           (long long)b->id, share * (double)h.stats.valid, share * (double)h.stats.saturated,
           share * (double)h.stats.black, share * (double)h.stats.ghost, h.ms);
  ar_session_writer_event(rc->w, t_ns, "probe", "hdr", detail);
  rc->r->fused++;
  if (h.ms > rc->r->fuse_ms_max) rc->r->fuse_ms_max = h.ms;
  if (rc->d->on_hdr) rc->d->on_hdr(&h, rc->d->user);
}

/* The probe's next exposure, when bracketing: set on the device and noted as an event. */
static void steer_probe(recorder *rc, cam *c, const ar_frame_meta *m, const uint8_t *bytes, size_t size) {
  bool degraded;
  char name[5];
  if (!rc->bracketer || ar_frame_decode(ar_fourcc_name(c->format.fourcc, name), c->format.width, c->format.height,
                                        c->format.stride, bytes, size, AR_PIX_RGB8, &rc->decoded, &degraded))
    return;
  ar_frame_meta fm = *m;
  if (degraded) fm.flags |= AR_FRAME_DEGRADED;
  ar_bracket b;
  if (ar_bracketer_feed(rc->bracketer, &fm, &rc->decoded, &b) == 1) {
    note_bracket(rc, m->t_ns, &b);
    fuse_bracket(rc, m->t_ns, &b);
  }
  int64_t want = ar_bracketer_request(rc->bracketer);
  if (want == c->exposure_req_us) return;
  int64_t readback = 0;
  if (ar_v4l2_set_exposure(c->v, want, &readback) == AR_OK) {
    char detail[96];
    snprintf(detail, sizeof detail, "requested %lld us, read back %lld us", (long long)want, (long long)readback);
    ar_session_writer_event(rc->w, ar_now_ns(), "probe", "exposure_change", detail);
    c->exposure_req_us = want, c->exposure_us = readback;
  }
}

/* One frame from camera i: written, gaps noted, the probe steered. False when recording must stop. */
static bool take(recorder *rc, int i) {
  cam *c = &rc->cams[i];
  ar_frame_meta m;
  const uint8_t *bytes;
  size_t size;
  int e = ar_v4l2_next(c->v, &m, &bytes, &size);
  if (e == AR_EIO) {
    rc->r->bad++;
    return true;
  }
  if (e == AR_ETIMEDOUT) return true;
  if (e == AR_ENODEV) {
    ar_session_writer_event(rc->w, ar_now_ns(), i ? "probe" : "scene", "device_lost", ar_v4l2_path(c->v));
    stop_with(rc, "device lost: %.140s", ar_v4l2_path(c->v));
    return false;
  }
  if (e) {
    stop_with(rc, "capture error: %s", ar_strerror(e));
    return false;
  }
  if (c->have_sequence && m.sequence > c->last_sequence + 1) {
    char detail[64];
    snprintf(detail, sizeof detail, "%llu frames", (unsigned long long)(m.sequence - c->last_sequence - 1));
    ar_session_writer_event(rc->w, m.t_ns, i ? "probe" : "scene", "drop", detail);
    rc->r->drops += (int)(m.sequence - c->last_sequence - 1);
    m.flags |= AR_FRAME_DROPPED_BEFORE;
  }
  c->last_sequence = m.sequence, c->have_sequence = true, c->last_frame_ns = m.t_ns;
  m.exposure_req_us = c->exposure_req_us, m.exposure_us = c->exposure_us, m.gain = 1;
  snprintf(m.stream, sizeof m.stream, "%s", i ? "probe" : "scene");
  int w = ar_session_writer_frame(rc->w, i, &m, bytes, size, ar_fourcc_extension(c->format.fourcc));
  if (w) {
    stop_with(rc, "%s", w == AR_ENOSPC ? "storage full" : "the session could not be written");
    return false;
  }
  rc->bytes += (int64_t)size;
  rc->r->frames[i]++;
  if (i == 1) steer_probe(rc, c, &m, bytes, size);
  return true;
}

static bool time_to_stop(recorder *rc) {
  const ar_record_desc *d = rc->d;
  if (d->stop && *d->stop) return stop_with(rc, "%s", "interrupted"), true;
  if (d->max_frames > 0 && rc->r->frames[0] >= d->max_frames) return stop_with(rc, "%s", "end"), true;
  if (d->duration_s > 0 && ar_now_ns() - rc->start_ns >= (int64_t)(d->duration_s * 1e9)) return stop_with(rc, "%s", "end"), true;
  for (int i = 0; i < rc->n; i++) {
    cam *c = &rc->cams[i];
    if (ar_now_ns() - c->last_frame_ns <= STALL_NS) continue;
    char detail[AR_PATH_MAX + 96];
    snprintf(detail, sizeof detail, "no frame from %s for %lld ms%s", ar_v4l2_path(c->v),
             (long long)((ar_now_ns() - c->last_frame_ns) / 1000000), c->restarted ? " after a restart" : "");
    if (!c->restarted) { /* once: a stalled UVC stream often comes back after STREAMOFF/STREAMON */
      c->restarted = true, c->last_frame_ns = ar_now_ns();
      ar_session_writer_event(rc->w, ar_now_ns(), i ? "probe" : "scene", "restart", detail);
      if (ar_v4l2_restart(c->v, detail) == AR_OK) continue;
    }
    ar_session_writer_event(rc->w, ar_now_ns(), i ? "probe" : "scene", "error", detail);
    return stop_with(rc, "%.150s", detail), true;
  }
  return false;
}

static int open_cameras(recorder *rc) {
  const ar_record_desc *d = rc->d;
  const char *devices[2] = {d->scene_device, d->probe_device};
  for (int i = 0; i < 2 && devices[i]; i++) {
    ar_v4l2_desc vd = {.device = devices[i], .width = i ? d->probe_width : d->width,
                       .height = i ? d->probe_height : d->height, .fps = d->fps, .timeout_ms = 20};
    int e = ar_v4l2_open(&rc->cams[i].v, &vd);
    if (e) return e;
    ar_v4l2_format_of(rc->cams[i].v, &rc->cams[i].format);
    rc->cams[i].last_frame_ns = ar_now_ns();
    rc->n = i + 1;
  }
  if (rc->n == 2 && d->bracket) {
    if (d->response) rc->response = *d->response;
    else ar_response_gamma(&rc->response, 2.2);
    ar_bracket_desc bd = {.width = rc->cams[1].format.width, .height = rc->cams[1].format.height,
                          .response = &rc->response, .adaptive = d->adaptive, .quantum_us = 100};
    if (ar_v4l2_exposure_range(rc->cams[1].v, &bd.min_us, &bd.max_us) == AR_OK && rc->cams[1].format.fps > 0 &&
        bd.max_us > (int64_t)(1e6 / rc->cams[1].format.fps))
      bd.max_us = (int64_t)(1e6 / rc->cams[1].format.fps); /* longer would slow the frame rate */
    int e = ar_bracketer_create(&rc->bracketer, &bd);
    if (!e) e = ar_hdr_fuser_create(&rc->fuser, bd.width, bd.height, &rc->response, NULL);
    if (!e) e = ar_image_alloc(&rc->decoded, AR_PIX_RGB8, bd.width, bd.height);
    if (e) return e;
    int64_t readback = 0;
    rc->cams[1].exposure_req_us = ar_bracketer_request(rc->bracketer);
    if (ar_v4l2_set_exposure(rc->cams[1].v, rc->cams[1].exposure_req_us, &readback) != AR_OK) {
      ar_log(AR_LOG_ERROR, "%s: bracketing needs manual exposure, which the camera refused", ar_v4l2_path(rc->cams[1].v));
      return AR_EINVAL;
    }
    rc->cams[1].exposure_us = readback;
  }
  return AR_OK;
}

/* Which physical camera each stream is (model and USB port), as a `camera` event: /dev/videoN
 * numbers can swap between boots, and two cameras of one model differ only in the port. */
static void note_cameras(recorder *rc) {
  for (int i = 0; i < rc->n; i++) {
    ar_v4l2 *v = rc->cams[i].v;
    bool twin = i == 1 && strcmp(ar_v4l2_card(v), ar_v4l2_card(rc->cams[0].v)) == 0;
    char detail[AR_PATH_MAX + 128];
    snprintf(detail, sizeof detail, "%s, '%s' at %s%s", ar_v4l2_path(v), ar_v4l2_card(v), ar_v4l2_bus(v),
             twin ? " (the scene camera's model: told apart by the port)" : "");
    ar_session_writer_event(rc->w, rc->start_ns, i ? "probe" : "scene", "camera", detail);
    if (twin)
      ar_log(AR_LOG_WARN, "the scene and the probe are the same model ('%s'): /dev/video numbers can swap between "
             "boots; name them by /dev/v4l/by-path (the USB port) to keep their roles", ar_v4l2_card(v));
  }
}

static void free_recorder(recorder *rc) {
  for (int i = 0; i < 2; i++) ar_v4l2_close(rc->cams[i].v);
  ar_bracketer_destroy(rc->bracketer);
  ar_hdr_fuser_destroy(rc->fuser);
  ar_image_free(&rc->decoded);
}

/* The calibration folder's files that are there: named in the manifest before it is written. */
static const struct {
  const char *file, *relpath;
  int stream; /* the stream whose calibration it is; -1: none */
} calib_files[] = {{"board.yaml", "board.yaml", -1},         {"scene.yaml", "calib/scene.yaml", 0},
                   {"probe.yaml", "calib/probe.yaml", 1},    {"probe_pose.yaml", "calib/probe_pose.yaml", -1},
                   {"response_scene.csv", "calib/response_scene.csv", -1},
                   {"response_probe.csv", "calib/response_probe.csv", -1}};
#define N_CALIB_FILES (int)(sizeof calib_files / sizeof calib_files[0])

static bool calib_file(const ar_record_desc *d, int k, char *path, size_t size) {
  if (!d->calib_dir) return false;
  snprintf(path, size, "%s/%s", d->calib_dir, calib_files[k].file);
  return access(path, R_OK) == 0;
}

static void name_calibration(const recorder *rc, ar_session_desc *sd) {
  char path[AR_PATH_MAX + 32];
  for (int k = 0; k < N_CALIB_FILES; k++) {
    if (!calib_file(rc->d, k, path, sizeof path) || calib_files[k].stream >= rc->n) continue;
    if (k == 0) sd->board = calib_files[k].relpath;
    if (calib_files[k].stream >= 0)
      snprintf(sd->streams[calib_files[k].stream].calibration, sizeof sd->streams[0].calibration, "%s", calib_files[k].relpath);
  }
}

static int copy_calibration(recorder *rc) {
  char path[AR_PATH_MAX + 32];
  int e = AR_OK;
  for (int k = 0; !e && k < N_CALIB_FILES; k++)
    if (calib_file(rc->d, k, path, sizeof path) && calib_files[k].stream < rc->n)
      e = ar_session_writer_copy(rc->w, path, calib_files[k].relpath);
  return e;
}

int ar_record(const ar_record_desc *d, ar_record_result *r) {
  memset(r, 0, sizeof *r);
  if (!d || !d->out_dir || !d->scene_device) return AR_EINVAL;
  recorder rc = {.d = d, .r = r, .start_ns = ar_now_ns()};
  int e = open_cameras(&rc);
  ar_session_desc sd = {.dir = d->out_dir, .producer = d->command_line, .n_streams = rc.n};
  for (int i = 0; !e && i < rc.n; i++) describe(&sd.streams[i], i ? "probe" : "scene", &rc.cams[i]);
  if (!e) name_calibration(&rc, &sd);
  if (!e) e = ar_session_writer_create(&rc.w, &sd);
  if (!e) e = copy_calibration(&rc);
  if (e && rc.w) ar_session_writer_close(rc.w, ar_now_ns(), "the calibration could not be copied in");
  if (e) {
    free_recorder(&rc);
    return e;
  }
  ar_session_writer_event(rc.w, rc.start_ns, NULL, "start", d->command_line);
  note_cameras(&rc);
  struct pollfd fds[2];
  while (!time_to_stop(&rc)) {
    for (int i = 0; i < rc.n; i++) fds[i] = (struct pollfd){.fd = ar_v4l2_fd(rc.cams[i].v), .events = POLLIN};
    int ready = poll(fds, (nfds_t)rc.n, 200);
    bool go_on = true;
    for (int i = 0; go_on && ready > 0 && i < rc.n; i++)
      if (fds[i].revents) go_on = take(&rc, i);
    if (!go_on) break;
    if (d->progress) {
      double s = (double)(ar_now_ns() - rc.start_ns) * 1e-9;
      d->progress(r->frames[0], r->frames[1], s > 0 ? rc.bytes / s / 1e6 : 0, d->user);
    }
  }
  e = ar_session_writer_close(rc.w, ar_now_ns(), r->reason);
  free_recorder(&rc);
  return e == AR_ENOSPC ? AR_OK : e; /* a full disk is a clean stop with its reason */
}

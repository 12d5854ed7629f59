/* The replay of a recorded session through the pipeline: its probe brackets and scene frames merged
 * in monotonic time (each scene frame lit by the latest bracket fused before it), the outputs
 * written as they come (frames, video, trace), a damaged frame named and passed over. */
#include "arpipeline.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void ar_replay_defaults(ar_replay_options *o) {
  memset(o, 0, sizeof *o);
  o->format = "png";
  o->last = -1;
  o->planner = true;
  o->effects = ar_render_options_default();
}

/* >>outputs -------------------------------------------------------------------------------------- */

#define SHEET_ROWS 4
#define SHEET_CANDIDATES 48

typedef struct outputs {
  const ar_replay_options *opt;
  ar_timing *timing;          /* the outputs' own stage: "encode" (frames, video, trace) */
  FILE *trace;
  ar_video_writer *video;
  int64_t t0_ns;
  double fps;
  /* contact sheet candidates: half-size originals and composites of drawn frames */
  int n_candidates, step;
  ar_image small[SHEET_CANDIDATES][2];
  int small_index[SHEET_CANDIDATES];
} outputs;

static void halve(const ar_image *src, ar_image *dst) {
  for (int y = 0; y < dst->height; y++)
    for (int x = 0; x < dst->width; x++) {
      uint8_t *d = ar_image_at(dst, x, y);
      for (int c = 0; c < 3; c++) {
        int s = 0;
        for (int k = 0; k < 4; k++) s += ((const uint8_t *)ar_image_at(src, 2 * x + (k & 1), 2 * y + (k >> 1)))[c];
        d[c] = (uint8_t)((s + 2) / 4);
      }
    }
}

static void keep_for_sheet(outputs *o, const ar_pipeline_frame *f) {
  if (!o->opt->contact_sheet || !f->plan.draw || o->n_candidates == SHEET_CANDIDATES || f->index % o->step) return;
  ar_image *pair = o->small[o->n_candidates];
  const ar_image *src[2] = {f->original, f->composite};
  for (int i = 0; i < 2; i++) {
    if (ar_image_alloc(&pair[i], AR_PIX_RGB8, src[i]->width / 2, src[i]->height / 2)) return;
    halve(src[i], &pair[i]);
  }
  o->small_index[o->n_candidates++] = f->index;
}

/* SHEET_ROWS frames spread over the drawn ones: original left, composite right. */
static int write_sheet(outputs *o) {
  if (!o->opt->contact_sheet) return AR_OK;
  if (o->n_candidates == 0) {
    ar_log(AR_LOG_WARN, "%s: no frame had the virtual objects drawn; no contact sheet", o->opt->contact_sheet);
    return AR_OK;
  }
  int rows = o->n_candidates < SHEET_ROWS ? o->n_candidates : SHEET_ROWS, w = o->small[0][0].width, h = o->small[0][0].height;
  ar_image sheet;
  int rc = ar_image_alloc(&sheet, AR_PIX_RGB8, 2 * w + 4, rows * (h + 4) - 4);
  for (int r = 0; r < rows && !rc; r++) {
    int k = rows == 1 ? 0 : r * (o->n_candidates - 1) / (rows - 1);
    for (int i = 0; i < 2; i++)
      for (int y = 0; y < h; y++)
        memcpy(ar_image_at(&sheet, i * (w + 4), r * (h + 4) + y), ar_image_at(&o->small[k][i], 0, y), 3 * (size_t)w);
  }
  uint8_t *png = NULL;
  size_t size;
  if (!rc) rc = ar_png_encode(&sheet, &png, &size);
  if (!rc) rc = ar_file_write_atomic(o->opt->contact_sheet, png, size);
  if (rc) ar_log(AR_LOG_ERROR, "%s: the contact sheet cannot be written", o->opt->contact_sheet);
  free(png);
  ar_image_free(&sheet);
  return rc;
}

static int write_frame(const outputs *o, const ar_pipeline_frame *f, const ar_camera_tone *tone) {
  if (!o->opt->out_dir) return AR_OK;
  char path[AR_PATH_MAX + 64];
  bool exr = strcmp(o->opt->format, "exr") == 0;
  snprintf(path, sizeof path, "%s/frame_%06d.%s", o->opt->out_dir, f->index, exr ? "exr" : "png");
  int rc;
  if (exr) {
    ar_image lin;
    rc = ar_image_alloc(&lin, AR_PIX_RGBF, f->composite->width, f->composite->height);
    for (int y = 0; !rc && y < lin.height; y++)
      for (int x = 0; x < lin.width; x++)
        for (int c = 0; c < 3; c++)
          ((float *)ar_image_at(&lin, x, y))[c] = tone->linear[c][((const uint8_t *)ar_image_at(f->composite, x, y))[c]];
    if (!rc) rc = ar_exr_write(path, &lin, true);
    ar_image_free(&lin);
  } else {
    uint8_t *png = NULL;
    size_t size;
    rc = ar_png_encode(f->composite, &png, &size);
    if (!rc) rc = ar_file_write_atomic(path, png, size);
    free(png);
  }
  if (rc) ar_log(AR_LOG_ERROR, "%s: cannot be written", path);
  return rc;
}

static int write_outputs(outputs *o, const ar_pipeline_frame *f, const ar_camera_tone *tone) {
  int64_t t0 = ar_now_ns();
  int rc = write_frame(o, f, tone);
  if (!rc && o->opt->video) {
    if (!o->video) {
      o->t0_ns = f->t_ns;
      rc = ar_video_open(&o->video, o->opt->video, f->composite->width, f->composite->height, o->fps);
    }
    if (!rc) rc = ar_video_frame(o->video, f->composite, (f->t_ns - o->t0_ns) / 1000);
  }
  if (!rc && o->trace) {
    char *line = ar_trace_line(f);
    if (!line || fprintf(o->trace, "%s\n", line) < 0 || fflush(o->trace)) rc = AR_EIO;
    free(line);
    if (rc) ar_log(AR_LOG_ERROR, "%s: the trace cannot be written", o->opt->trace);
  }
  keep_for_sheet(o, f);
  if (o->timing && (o->opt->out_dir || o->opt->video || o->opt->trace)) ar_timing_add(o->timing, "encode", ar_now_ns() - t0);
  return rc;
}

static int close_outputs(outputs *o) {
  int rc = o->video ? ar_video_close(o->video) : AR_OK;
  if (o->trace && fclose(o->trace) && !rc) rc = AR_EIO;
  int sheet = write_sheet(o);
  for (int i = 0; i < o->n_candidates; i++) ar_image_free(&o->small[i][0]), ar_image_free(&o->small[i][1]);
  return rc ? rc : sheet;
}

/* >>the loop ------------------------------------------------------------------------------------- */

typedef struct probe_feed {
  ar_bracket_replay *replay;
  bool pending;
  ar_bracket bracket;
  int64_t t_ns;
  int fused;
} probe_feed;

static void probe_advance(probe_feed *p) { p->pending = p->replay && ar_bracket_replay_next(p->replay, &p->bracket, &p->t_ns) == 1; }

/* Every bracket completed by t_ns goes into the pipeline first. */
static void probe_until(probe_feed *p, ar_pipeline *pl, int64_t t_ns) {
  while (p->pending && p->t_ns <= t_ns) {
    if (ar_pipeline_probe(pl, &p->bracket, p->t_ns) == AR_OK) p->fused++;
    probe_advance(p);
  }
}

/* The stream's index lines (frames' places, the header and comments left out): the progress bar's
 * total. Only the index is read; the frames are read once, by the loop. */
static int index_lines(const ar_session *session, int stream) {
  char path[2 * AR_PATH_MAX];
  snprintf(path, sizeof path, "%s/%s", session->dir, session->streams[stream].index);
  uint8_t *text = NULL;
  size_t size = 0;
  if (ar_input_read(path, 0, &text, &size)) return 0;
  int n = 0;
  for (size_t i = 0; i < size; i++)
    if (i == 0 || text[i - 1] == '\n') n += text[i] != '#' && text[i] != '\n';
  free(text);
  return n;
}

typedef struct replay_state {
  ar_session session;
  ar_pose_file poses;
  bool missing_pose_said;
  ar_frame_reader *reader;
  probe_feed probe;
  ar_pipeline *pipeline;
  outputs out;
  ar_pipeline_frame frame;
  ar_camera_tone tone;         /* for EXR frames: the composite's bytes back to radiance */
  double tone_seconds[3];
} replay_state;

static int open_sources(const ar_replay_options *opt, const ar_pipeline_desc *desc, replay_state *s, int *stream) {
  int rc = ar_session_open(opt->session, &s->session);
  *stream = rc ? -1 : ar_session_find_stream(&s->session, "scene");
  if (!rc && *stream < 0) rc = AR_ENOTFOUND;
  if (!rc) rc = ar_frame_reader_open(&s->reader, &s->session, *stream);
  if (!rc && desc->has_probe) {
    if (ar_bracket_replay_open(&s->probe.replay, opt->session, "probe") != AR_OK)
      ar_log(AR_LOG_WARN, "%s: no recorded probe brackets: the frames pass through unlit", opt->session);
    probe_advance(&s->probe);
  }
  return rc;
}

static void count_frame(const ar_pipeline_frame *f, int rc, ar_replay_result *r) {
  if (rc == AR_EDECODE) {
    r->damaged++;
    ar_log(AR_LOG_WARN, "scene frame %d: %s", f->index, f->note);
    return;
  }
  r->frames++;
  r->without_pose += !f->pose_valid;
  r->without_lighting += !f->has_lighting;
  r->clamped += f->composite_stats.clamped;
}

static int replay_loop(const ar_replay_options *opt, replay_state *s, const ar_pipeline_desc *desc, int stream, int total,
                       ar_replay_result *r) {
  const char *pixfmt = s->session.streams[stream].pixel_format;
  int done = 0, rc = AR_OK;
  ar_recorded_frame rf;
  while (!rc && !(opt->stop && *opt->stop) && ar_frame_reader_next(s->reader, &rf) == AR_OK) {
    int index = ar_frame_reader_lines(s->reader) - 1; /* its line: damaged frames before it keep their places */
    probe_until(&s->probe, s->pipeline, rf.meta.t_ns);
    if (index < opt->first) continue;
    if (opt->last >= 0 && index > opt->last) break;
    const ar_pose *given = opt->poses ? ar_pose_file_find(&s->poses, rf.meta.sequence) : NULL;
    if (given) ar_pipeline_give_pose(s->pipeline, given);
    if (opt->poses && !given && !s->missing_pose_said) {
      ar_log(AR_LOG_WARN, "%s: no pose for scene frame %d (sequence %llu) and maybe others: those are tracked", opt->poses,
             index, (unsigned long long)rf.meta.sequence);
      s->missing_pose_said = true;
    }
    int frc = ar_pipeline_scene(s->pipeline, index, pixfmt, &rf.meta, rf.bytes, rf.size, &s->frame);
    count_frame(&s->frame, frc, r);
    if (frc && frc != AR_EDECODE) rc = frc;
    if (!frc) {
      const double *seconds = s->frame.exposure_rgb_s; /* the pipeline's: the index's, or the paper's */
      if (strcmp(opt->format, "exr") == 0 && memcmp(seconds, s->tone_seconds, sizeof s->tone_seconds) != 0 &&
          ar_camera_tone_init_rgb(&s->tone, (const double(*)[256])desc->scene_response.exposure, seconds) == AR_OK)
        memcpy(s->tone_seconds, seconds, sizeof s->tone_seconds);
      rc = write_outputs(&s->out, &s->frame, &s->tone);
      if (!rc && opt->on_frame) opt->on_frame(&s->frame, opt->user);
    }
    if (opt->progress) opt->progress(++done, total, opt->user);
  }
  return rc;
}

/* An earlier replay's frames in the output folder (frame_NNNNNN.png or .exr) go: the folder holds this
 * replay's frames only (outputs are replaced, README). */
static int remove_old_frames(const char *dir) {
  DIR *d = opendir(dir);
  if (!d) return AR_OK;
  struct dirent *e;
  int rc = AR_OK;
  while ((e = readdir(d)) && !rc) {
    unsigned n;
    char ext[8], path[AR_PATH_MAX + 300];
    if (sscanf(e->d_name, "frame_%6u.%7s", &n, ext) != 2 || strlen(e->d_name) != 16 || (strcmp(ext, "png") && strcmp(ext, "exr")))
      continue;
    snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
    if (remove(path) != 0) {
      ar_log(AR_LOG_ERROR, "%s: an earlier replay's frame cannot be removed", path);
      rc = AR_EIO;
    }
  }
  closedir(d);
  return rc;
}

int ar_replay_run(const ar_replay_options *opt, const ar_pipeline_desc *desc, ar_replay_result *r) {
  memset(r, 0, sizeof *r);
  replay_state *s = calloc(1, sizeof *s);
  if (!s) return AR_ENOMEM;
  int stream;
  int rc = open_sources(opt, desc, s, &stream);
  if (!rc && opt->poses) rc = ar_pose_file_read(opt->poses, &s->poses);
  if (!rc) rc = ar_pipeline_create(&s->pipeline, desc);
  if (!rc && opt->out_dir) rc = ar_mkdirs(opt->out_dir);
  if (!rc && opt->out_dir) rc = remove_old_frames(opt->out_dir);
  s->out.opt = opt;
  if (!rc) rc = ar_timing_create(&s->out.timing);
  int total = rc ? 0 : index_lines(&s->session, stream);
  s->out.fps = !rc && s->session.streams[stream].fps > 0 ? s->session.streams[stream].fps : 30;
  int wanted = (opt->last >= 0 && opt->last < total ? opt->last + 1 : total) - opt->first;
  if (!rc && total > 0 && opt->first >= total) {
    ar_log(AR_LOG_ERROR, "frames %d..: the session's scene stream has %d frame%s (0..%d)", opt->first, total, total == 1 ? "" : "s",
           total - 1);
    rc = AR_ERANGE;
  }
  s->out.step = wanted > 4 * SHEET_CANDIDATES ? wanted / SHEET_CANDIDATES : 1;
  if (!rc && opt->trace && !(s->out.trace = fopen(opt->trace, "w"))) {
    ar_log(AR_LOG_ERROR, "%s: the trace cannot be created", opt->trace);
    rc = AR_EIO;
  }
  int64_t t0 = ar_now_ns();
  if (!rc) rc = replay_loop(opt, s, desc, stream, wanted > 0 ? wanted : 0, r);
  r->seconds = (double)(ar_now_ns() - t0) * 1e-9;
  int closed = close_outputs(&s->out);
  if (!rc) rc = closed;
  r->brackets = s->probe.fused;
  r->brackets_skipped = s->probe.replay ? ar_bracket_replay_skipped(s->probe.replay) : 0;
  r->ao_ms = s->pipeline ? ar_pipeline_ao_ms(s->pipeline) : 0;
  if (s->reader) {
    const ar_problem_list *p = ar_frame_reader_problems(s->reader);
    for (int i = 0; i < p->count; i++) ar_problem_add(&r->problems, p->items[i].where, "%s", p->items[i].what);
  }
  const ar_timing *timings[2] = {s->pipeline ? ar_pipeline_timing(s->pipeline) : NULL, s->out.timing};
  for (int k = 0; k < 2; k++)
    for (int i = 0; timings[k] && i < ar_timing_stage_count(timings[k]) && r->n_stages < AR_STAGE_COUNT + 1; i++) {
      ar_stage_stats st;
      if (ar_timing_stats(timings[k], i, &st)) continue;
      snprintf(r->stages[r->n_stages].name, sizeof r->stages[0].name, "%s", st.name);
      r->stages[r->n_stages].stats = st;
      r->stages[r->n_stages++].stats.name = NULL;
    }
  ar_timing_destroy(s->out.timing);
  ar_pipeline_destroy(s->pipeline);
  ar_pose_file_free(&s->poses);
  ar_frame_reader_close(s->reader);
  ar_bracket_replay_close(s->probe.replay);
  free(s);
  return rc;
}

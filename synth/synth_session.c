/* arlux synth: builds the world of a preset, renders every frame of both cameras and writes the
 * session with its truth. */
#include "synth_internal.h"

#include "arcapture.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct preset {
  const char *name;
  trajectory path;
  const char *env;
  double switch_t_s; /* < 0: no light switch */
  const char *description;
  const double *probe_stand; /* tilt towards -x and spin about its axis (degrees), position (m), the id of a
                                tag on the table under it or -1; NULL: beside the board */
} preset;

/* The probe on a stand 12 cm high at the board's end, tilted 40 degrees towards it and spun 45
 * about its axis: the board lies 60 to 100 degrees off its axis, near its horizon and towards the
 * image's corner, where the circle is not cropped. Its exposure is fixed (4 ms), as a session
 * for `arlux calib probe` is recorded. */
static const double probe_on_stand[6] = {40, 45, 0.35, 0.09, 0.12, -1};

/* The probe standing level 3 cm above the table beside the board, turned 25 degrees, on a base plate
 * printed with tag 100 (4 cm) whose x is the probe image's x: what `arlux calib probe --level` reads
 * through the scene camera when the probe cannot see the board. */
static const double probe_level_on_tag[6] = {0, 25, 0.33, 0.09, 0.03, 100};

static const preset presets[] = {
    {"orbit", TRAJ_ORBIT, "sky", -1, "hand-held quarter orbit under a sky with a sun", NULL},
    {"room", TRAJ_ORBIT, "room", 1.0, "orbit in a room with a window; a lamp switches on at 1 s", NULL},
    {"closefar", TRAJ_CLOSE_FAR, "sky", -1, "straight approach from 1.45 m to 0.35 m, sky and sun", NULL},
    {"grazing", TRAJ_GRAZING, "sky", -1, "grazing views (16 to 26 degrees above the table)", NULL},
    {"static", TRAJ_STATIC, "sky", -1, "a still camera 0.6 m from the board, sky and sun", NULL},
    {"handheld", TRAJ_HANDHELD, "sky", -1, "a hand-held camera 0.5 m from the board, still for 1 s, then jerks: a quick turn and back, a quick shift and back (every 3 s)", NULL},
    {"uniform", TRAJ_STATIC, "uniform", -1, "a still camera under a uniform environment of radiance 1", NULL},
    {"topdown", TRAJ_TOPDOWN, "sky", -1, "a hand-held camera 0.45 m straight above the board (fronto-parallel)", NULL},
    {"calibration", TRAJ_CALIBRATION, "sky", -1, "views for intrinsics calibration: all around, tilted, the board in every part of the image", NULL},
    {"probe", TRAJ_STATIC, "sky", -1, "for calib probe: the probe on a stand, tilted towards a board of 5 cm tags, which it sees near its horizon; fixed probe exposure", probe_on_stand},
    {"highlight", TRAJ_HIGHLIGHT, "room", 0, "for calib material: the room with its lamp on; the camera sweeps the lamp's highlight over the bare table", NULL},
    {"probe-level", TRAJ_STATIC, "sky", -1, "for calib probe --level: the probe level beside the board on a base printed with tag 100 (4 cm), seen by the scene camera", probe_level_on_tag},
};
#define N_PRESETS (sizeof presets / sizeof presets[0])

const char *const ar_synth_preset_names[] = {"orbit", "room", "closefar", "grazing", "static", "handheld", "uniform", "topdown", "calibration", "probe", "probe-level", "highlight", NULL};

static const preset *find_preset(const char *name) {
  for (size_t i = 0; i < N_PRESETS; i++)
    if (strcmp(presets[i].name, name) == 0) return &presets[i];
  return NULL;
}

const char *ar_synth_preset_description(const char *name) {
  const preset *p = find_preset(name);
  return p ? p->description : NULL;
}

bool ar_synth_preset_takes_distance(const char *name) {
  const preset *p = find_preset(name ? name : "orbit");
  return p && (p->path == TRAJ_STATIC || p->path == TRAJ_TOPDOWN || p->path == TRAJ_HANDHELD);
}

#define FRAME_PERIOD_NS 33333333LL
#define FIRST_T_NS 1000000000LL
#define PROBE_OFFSET_NS 5000000LL
#define USB_DELAY_NS 8000000LL /* driver timestamp before our dequeue time */

/* >>world ----------------------------------------------------------------------------------- */

/* The board: 6 x 5 tags of 3 cm; the probe preset's has 4 x 3 of 5 cm, large enough for the
 * probe to read near its horizon. */
static int build_board(world *w, bool large_tags, const char *board_file) {
  int rc = board_file   ? ar_board_load(board_file, &w->board)
           : large_tags ? ar_board_make_grid(&w->board, "tag36h11", 1, 4, 3, 0.05, 0.3, 0)
                        : ar_board_make_grid(&w->board, "tag36h11", 1, 6, 5, 0.03, 0.3, 0);
  for (int i = 0; !rc && i < w->board.n_tags; i++)
    rc = ar_tag_pattern_get(w->board.family, w->board.border_bits, w->board.tags[i].id, &w->patterns[i]);
  if (rc) return rc;
  ar_board_bounds(&w->board, w->paper);
  static const double margin = 0.015;
  w->paper[0] -= margin, w->paper[1] -= margin, w->paper[2] += margin, w->paper[3] += margin;
  w->paper_albedo = 0.85;
  w->ink_albedo = 0.04;
  return AR_OK;
}

static void place_probe(ar_pose *T_board_probe, const double *stand) {
  if (!stand) { /* on the table beside the board, looking up, tilted 3 and 2 degrees, yawed 20 */
    double rvec[3] = {3 * M_PI / 180, -2 * M_PI / 180, 20 * M_PI / 180}, t[3] = {0.32, 0.09, 0.03};
    ar_pose_from_rvec(T_board_probe, rvec, t);
    return;
  }
  double tilt[3] = {0, -stand[0] * M_PI / 180, 0}, spin[3] = {0, 0, stand[1] * M_PI / 180}, zero[3] = {0};
  ar_pose T_tilt, T_spin;
  ar_pose_from_rvec(&T_tilt, tilt, stand + 2);
  ar_pose_from_rvec(&T_spin, spin, zero);
  ar_pose_compose(T_board_probe, &T_tilt, &T_spin);
}

/* The probe's base tag: centred under it on the table, turned as the probe is. */
static int place_base_tag(world *w, const double *stand) {
  w->has_base_tag = true;
  w->base_tag = (ar_board_tag){.id = (int)stand[5], .center = {stand[2], stand[3]}, .size = 0.04,
                               .rotation = stand[1] * M_PI / 180};
  return ar_tag_pattern_get(w->board.family, w->board.border_bits, w->base_tag.id, &w->base_pattern);
}

/* The scene camera: 640 x 480 by default; other sizes keep the horizontal field of view. */
static void build_cameras(world *w, int width, int height, const double *stand) {
  width = width > 0 ? width : 640;
  height = height > 0 ? height : width * 3 / 4;
  double k = width / 640.0;
  w->scene_cam = (ar_camera){.model = AR_CAMERA_PINHOLE, .width = width, .height = height,
                             .fx = 610.0 * k, .fy = 612.5 * k, .cx = (width - 1) / 2.0 + 1.8 * k,
                             .cy = (height - 1) / 2.0 - 0.8 * k, .dist = {-0.11, 0.06, 0.0006, -0.0004, -0.01}};
  w->probe_cam = (ar_camera){.model = AR_CAMERA_FISHEYE, .width = 512, .height = 512,
                             .fx = 150.0, .fy = 150.4, .cx = 255.6, .cy = 256.2,
                             .dist = {0.015, -0.004, 0.0008, -0.0001}, .max_theta = 0.55 * M_PI};
  w->scene_sensor = (sensor){.x_sat = {0.030, 0.030, 0.032}, .gamma = {2.2, 2.2, 2.2},
                             .full_well = 12000, .read_noise = 4};
  w->probe_sensor = (sensor){.x_sat = {0.020, 0.020, 0.022}, .gamma = {2.0, 2.1, 2.2},
                             .full_well = 9000, .read_noise = 5};
  w->scene_exposure_us = 8000;
  static const int64_t bracket[] = {500, 2000, 8000}; /* 3 exposures two stops apart */
  w->n_probe_exposures = 3;
  memcpy(w->probe_exposures_us, bracket, sizeof bracket);
  if (stand) /* a calibration session: one fixed exposure, known once it has settled */
    w->n_probe_exposures = 1, w->probe_exposures_us[0] = 4000;
  place_probe(&w->T_board_probe, stand);
}

static int build_world(world *w, const preset *p, const ar_synth_options *opt) {
  memset(w, 0, sizeof *w);
  int rc = build_board(w, p->probe_stand && p->probe_stand[0] > 0, opt->board_file);
  if (!rc && p->probe_stand && p->probe_stand[5] >= 0) rc = place_base_tag(w, p->probe_stand);
  if (rc) return rc;
  build_cameras(w, opt->scene_width, opt->scene_height, p->probe_stand);
  if (opt->scene_fisheye) {
    ar_camera *c = &w->scene_cam;
    double k = c->width / 640.0;
    *c = (ar_camera){.model = AR_CAMERA_FISHEYE, .width = c->width, .height = c->height, .fx = 260 * k,
                     .fy = 260.5 * k, .cx = c->cx, .cy = c->cy, .dist = {0.02, -0.005, 0.001, 0}, .max_theta = 0.55 * M_PI};
  }
  if (opt->scene_is_probe_camera) w->scene_cam = w->probe_cam;
  w->table = (material){.rho_d = {0.42, 0.30, 0.20}, .rho_s = opt->matte ? 0 : 0.06, .n = 30};
  w->probe_latency = opt->probe_latency >= 0 ? opt->probe_latency : 2;
  w->view_distance = opt->distance;
  if (opt->box) /* 6 x 5 x 8 cm, in front of the board's right end, between it and the probe */
    w->box = (box){.present = true, .min = {0.27, -0.075, 0}, .max = {0.33, -0.025, 0.08},
                   .albedo = {0.62, 0.55, 0.45}};
  if (opt->box_on_board) /* the same box on the middle of the board (0.234 x 0.195 m) */
    w->box = (box){.present = true, .min = {0.09, 0.07, 0}, .max = {0.15, 0.12, 0.08}, .albedo = {0.62, 0.55, 0.45}};
  const char *env = opt->env_file ? "file" : p->env;
  return env_build(&w->env, env, opt->env_file, p->switch_t_s, &w->table, &w->box);
}

/* >>frames ---------------------------------------------------------------------------------- */

#define MAX_PROBE_FRAMES 100000

typedef struct frame_buffers {
  ar_image radiance_scene, radiance_probe[2], rgb_scene, rgb_probe;
  ray_grid *scene_rays, *probe_rays;
  text_buf poses, probe_frames, probe_sh, probe_lights;
  /* Bracketing as the recorder does it: the bracketer asks for each probe exposure, the camera
   * applies it probe_latency frames late, and every bracket it completes becomes an event. */
  ar_bracketer *bracketer;
  ar_response probe_response;
  int64_t *requested_us; /* per probe frame: the exposure asked for */
} frame_buffers;

static void free_buffers(frame_buffers *b) {
  ar_image_free(&b->radiance_scene);
  ar_image_free(&b->radiance_probe[0]);
  ar_image_free(&b->radiance_probe[1]);
  ar_image_free(&b->rgb_scene);
  ar_image_free(&b->rgb_probe);
  ray_grid_destroy(b->scene_rays);
  ray_grid_destroy(b->probe_rays);
  free(b->poses.data);
  free(b->probe_frames.data);
  free(b->probe_sh.data);
  free(b->probe_lights.data);
  ar_bracketer_destroy(b->bracketer);
  free(b->requested_us);
}

/* The recorder's bracketer on the probe, with the probe's true response, when the probe brackets
 * (a schedule of several exposures, not held). */
static int make_bracketer(frame_buffers *b, const world *w, const ar_synth_options *opt, int frames) {
  if (w->n_probe_exposures < 2 || opt->probe_hold > 0) return AR_OK;
  for (int c = 0; c < 3; c++)
    for (int z = 0; z < 256; z++) b->probe_response.exposure[c][z] = sensor_inverse(&w->probe_sensor, c, z);
  ar_bracket_desc d = {.width = w->probe_cam.width, .height = w->probe_cam.height, .response = &b->probe_response,
                       .middle_us = w->probe_exposures_us[1], .quantum_us = 100, .max_us = 33333};
  b->requested_us = calloc((size_t)frames + 1, sizeof *b->requested_us);
  return b->requested_us ? ar_bracketer_create(&b->bracketer, &d) : AR_ENOMEM;
}

/* The probe sees a static world: its radiance is rendered once per environment state. */
static int alloc_buffers(frame_buffers *b, const world *w) {
  memset(b, 0, sizeof *b);
  const ar_camera *s = &w->scene_cam, *p = &w->probe_cam;
  int rc = ar_image_alloc(&b->radiance_scene, AR_PIX_RGBF, s->width, s->height);
  if (!rc) rc = ar_image_alloc(&b->rgb_scene, AR_PIX_RGB8, s->width, s->height);
  if (!rc) rc = ar_image_alloc(&b->rgb_probe, AR_PIX_RGB8, p->width, p->height);
  if (!rc) rc = ray_grid_create(&b->scene_rays, s);
  if (!rc) rc = ray_grid_create(&b->probe_rays, p);
  for (int st = 0; !rc && st < w->env.n_states; st++) {
    rc = ar_image_alloc(&b->radiance_probe[st], AR_PIX_RGBF, p->width, p->height);
    if (!rc) render_probe(w, &w->env.states[st], b->probe_rays, &b->radiance_probe[st]);
  }
  return rc;
}

static void expose_image(const sensor *s, const ar_image *radiance, double seconds, ar_rng *rng,
                         ar_image *out) {
  for (int y = 0; y < radiance->height; y++)
    for (int x = 0; x < radiance->width; x++) {
      const float *r = ar_image_at(radiance, x, y);
      double rgb[3] = {r[0], r[1], r[2]};
      sensor_expose(s, rgb, seconds, rng, ar_image_at(out, x, y));
    }
}

static int encode_and_write(ar_session_writer *wr, int stream, const ar_frame_meta *m,
                            const ar_image *img, const ar_synth_options *opt) {
  uint8_t *bytes;
  size_t size;
  int rc = opt->lossless ? ar_png_encode(img, &bytes, &size)
                         : ar_jpeg_encode(img, opt->jpeg_quality ? opt->jpeg_quality : 90, &bytes, &size);
  if (rc) return rc;
  rc = ar_session_writer_frame(wr, stream, m, bytes, size, opt->lossless ? "png" : "jpg");
  free(bytes);
  return rc;
}

static int env_state_at(const environment *env, int64_t t_ns) {
  double t = (double)(t_ns - FIRST_T_NS) * 1e-9;
  return env->n_states > 1 && t >= env->switch_t_s ? 1 : 0;
}

/* Per frame and stream its own generator, so that frames do not depend on each other. */
static void frame_rng(ar_rng *rng, uint64_t seed, int frame, int stream) {
  ar_rng_seed(rng, seed * 0x9E3779B97F4A7C15ULL + (uint64_t)frame * 2 + (uint64_t)stream);
}

#define BLUR_INSTANTS 8

/* The radiance the sensor integrates while the shutter is open (share of a frame, centred on the
 * frame's instant, whose pose the truth keeps): BLUR_INSTANTS renders along the trajectory averaged. */
static int render_blurred(const world *w, const preset *p, frame_buffers *b, double shutter, const double jitter[12], int i,
                          int n, const env_state *st) {
  ar_image one;
  int rc = ar_image_alloc(&one, AR_PIX_RGBF, b->radiance_scene.width, b->radiance_scene.height);
  for (int y = 0; !rc && y < b->radiance_scene.height; y++) memset(ar_image_at(&b->radiance_scene, 0, y), 0, sizeof(float) * 3 * (size_t)b->radiance_scene.width);
  for (int k = 0; !rc && k < BLUR_INSTANTS; k++) {
    ar_pose T;
    rc = trajectory_pose(p->path, w, i + shutter * ((k + 0.5) / BLUR_INSTANTS - 0.5), n, jitter, &T);
    if (rc) break;
    render_scene(w, st, b->scene_rays, &T, &one);
    for (int y = 0; y < one.height; y++) {
      float *sum = ar_image_at(&b->radiance_scene, 0, y);
      const float *add = ar_image_at(&one, 0, y);
      for (int x = 0; x < 3 * one.width; x++) sum[x] += add[x] / BLUR_INSTANTS;
    }
  }
  ar_image_free(&one);
  return rc;
}

static int scene_frame(ar_session_writer *wr, const world *w, const preset *p, frame_buffers *b,
                       const ar_synth_options *opt, const double jitter[12], int i, int n) {
  ar_pose T;
  int rc = trajectory_pose(p->path, w, i, n, jitter, &T);
  if (rc) return rc;
  ar_frame_meta m;
  ar_frame_meta_init(&m);
  m.t_ns = FIRST_T_NS + i * FRAME_PERIOD_NS;
  m.driver_t_ns = m.t_ns - USB_DELAY_NS;
  m.sequence = (uint64_t)i;
  m.exposure_req_us = m.exposure_us = w->scene_exposure_us;
  m.gain = 1;
  int state = env_state_at(&w->env, m.t_ns);
  if (opt->motion_blur > 0) rc = render_blurred(w, p, b, opt->motion_blur, jitter, i, n, &w->env.states[state]);
  else render_scene(w, &w->env.states[state], b->scene_rays, &T, &b->radiance_scene);
  if (rc) return rc;
  ar_rng rng;
  frame_rng(&rng, opt->seed, i, 0);
  expose_image(&w->scene_sensor, &b->radiance_scene, w->scene_exposure_us * 1e-6,
               opt->noiseless ? NULL : &rng, &b->rgb_scene);
  truth_scene_row(&b->poses, m.t_ns, m.sequence, &T);
  return encode_and_write(wr, 0, &m, &b->rgb_scene, opt);
}

/* The probe asks for the schedule's next exposure every frame (or every probe_hold frames); the
 * camera applies each request probe_latency frames late. The index records the request and the read-back control value (as
 * UVC cameras report it); the truth records the exposure in effect. */
static int probe_frame(ar_session_writer *wr, const world *w, frame_buffers *b,
                       const ar_synth_options *opt, int i) {
  ar_frame_meta m;
  ar_frame_meta_init(&m);
  m.t_ns = FIRST_T_NS + i * FRAME_PERIOD_NS + PROBE_OFFSET_NS;
  m.driver_t_ns = m.t_ns - USB_DELAY_NS;
  m.sequence = (uint64_t)i;
  int n = w->n_probe_exposures, hold = opt->probe_hold > 0 ? opt->probe_hold : 1, applied = i - w->probe_latency;
  m.exposure_req_us = m.exposure_us = w->probe_exposures_us[(i / hold) % n];
  m.gain = 1;
  int64_t actual_us = w->probe_exposures_us[((applied < 0 ? 0 : applied) / hold) % n];
  if (b->bracketer) {
    b->requested_us[i] = m.exposure_req_us = m.exposure_us = ar_bracketer_request(b->bracketer);
    actual_us = b->requested_us[applied < 0 ? 0 : applied];
  }
  int state = env_state_at(&w->env, m.t_ns);
  ar_rng rng;
  frame_rng(&rng, opt->seed, i, 1);
  expose_image(&w->probe_sensor, &b->radiance_probe[state], actual_us * 1e-6,
               opt->noiseless ? NULL : &rng, &b->rgb_probe);
  truth_probe_rows(&b->probe_frames, &b->probe_sh, &b->probe_lights, w, state, m.t_ns, m.sequence,
                   actual_us);
  int rc = encode_and_write(wr, 1, &m, &b->rgb_probe, opt);
  ar_bracket br;
  if (!rc && b->bracketer && ar_bracketer_feed(b->bracketer, &m, &b->rgb_probe, &br) == 1) {
    char detail[400];
    ar_bracket_event_detail(&br, detail, sizeof detail);
    rc = ar_session_writer_event(wr, m.t_ns, "probe", "bracket", detail);
  }
  return rc;
}

/* >>session --------------------------------------------------------------------------------- */

static void describe_streams(ar_session_desc *d, const world *w, bool lossless) {
  const char *fmt = lossless ? "PNG" : "MJPG";
  d->n_streams = 2;
  ar_stream_info *s = &d->streams[0];
  snprintf(s->name, sizeof s->name, "scene");
  snprintf(s->device, sizeof s->device, "synthetic:scene");
  s->width = w->scene_cam.width, s->height = w->scene_cam.height, s->fps = 30;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", fmt);
  snprintf(s->calibration, sizeof s->calibration, "calib/scene.yaml");
  s = &d->streams[1];
  snprintf(s->name, sizeof s->name, "probe");
  snprintf(s->device, sizeof s->device, "synthetic:probe");
  s->width = w->probe_cam.width, s->height = w->probe_cam.height, s->fps = 30;
  snprintf(s->pixel_format, sizeof s->pixel_format, "%s", fmt);
  snprintf(s->calibration, sizeof s->calibration, "calib/probe.yaml");
}

static int write_truth_tables(ar_session_writer *wr, frame_buffers *b) {
  struct {
    const char *rel, *header;
    text_buf *buf;
  } files[] = {
      {"truth/scene_poses.csv", "#timestamp [ns],sequence,r00,r01,r02,r10,r11,r12,r20,r21,r22,tx,ty,tz\n", &b->poses},
      {"truth/probe_frames.csv", "#timestamp [ns],sequence,exposure_actual [us],env_state\n", &b->probe_frames},
      {"truth/probe_sh.csv", NULL, &b->probe_sh},
      {"truth/probe_lights.csv", "#timestamp [ns],sequence,light,dx,dy,dz,solid_angle [sr],r,g,b\n", &b->probe_lights},
  };
  static const char *names[9] = {"L00", "L1m1", "L10", "L11", "L2m2", "L2m1", "L20", "L21", "L22"};
  for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
    text_buf out = {0};
    if (files[f].header) {
      text_printf(&out, "%s", files[f].header);
    } else {
      text_printf(&out, "#timestamp [ns],sequence");
      for (int i = 0; i < 9; i++) text_printf(&out, ",%s_r,%s_g,%s_b", names[i], names[i], names[i]);
      text_printf(&out, "\n");
    }
    if (files[f].buf->data) text_printf(&out, "%s", files[f].buf->data);
    int rc = out.data ? ar_session_writer_file(wr, files[f].rel, out.data, out.len) : AR_ENOMEM;
    free(out.data);
    if (rc) return rc;
  }
  return AR_OK;
}

static int render_all(ar_session_writer *wr, const world *w, const preset *p, frame_buffers *b,
                      const ar_synth_options *opt, int n,
                      void (*progress)(int, int, void *), void *user) {
  ar_rng rng;
  ar_rng_seed(&rng, opt->seed);
  double jitter[12];
  for (int k = 0; k < 12; k++) jitter[k] = 2 * M_PI * ar_rng_uniform(&rng);
  for (int i = 0; i < n; i++) {
    int rc = scene_frame(wr, w, p, b, opt, jitter, i, n);
    if (!rc) rc = probe_frame(wr, w, b, opt, i);
    if (rc) return rc;
    if (progress) progress(i + 1, n, user);
  }
  return write_truth_tables(wr, b);
}

int ar_synth_run(const ar_synth_options *opt, void (*progress)(int, int, void *), void *user) {
  const preset *p = find_preset(opt->preset ? opt->preset : "orbit");
  int n = opt->frames > 0 ? opt->frames : 60;
  if (!p) {
    ar_log(AR_LOG_ERROR, "synth: preset '%s' is not known", opt->preset);
    return AR_EINVAL;
  }
  world *w = calloc(1, sizeof *w);
  frame_buffers b;
  if (!w) return AR_ENOMEM;
  int rc = build_world(w, p, opt);
  if (!rc) rc = alloc_buffers(&b, w);
  else memset(&b, 0, sizeof b);
  if (!rc) rc = make_bracketer(&b, w, opt, n);
  ar_session_writer *wr = NULL;
  ar_session_desc desc = {.dir = opt->out_dir, .producer = opt->command_line, .board = "board.yaml",
                          .notes = p->description, .created_t_ns = FIRST_T_NS};
  describe_streams(&desc, w, opt->lossless);
  if (!rc) rc = ar_session_writer_create(&wr, &desc);
  if (!rc) rc = ar_session_writer_event(wr, FIRST_T_NS, NULL, "start", opt->command_line);
  if (!rc) rc = truth_write_static(wr, w, p->name, opt->seed, opt->noiseless);
  if (!rc) rc = render_all(wr, w, p, &b, opt, n, progress, user);
  int64_t end_t = FIRST_T_NS + n * FRAME_PERIOD_NS;
  int close_rc = ar_session_writer_close(wr, end_t, rc ? "synthesis failed" : "end of synthesis");
  free_buffers(&b);
  env_free(&w->env);
  free(w);
  return rc ? rc : close_rc;
}

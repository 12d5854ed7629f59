/* arpipeline: the per-frame pipeline both drivers share (replay now, the live run later): a scene
 * frame and the probe's latest fused bracket in, the augmented frame out —
 * decode -> HDR -> lighting -> pose -> planner -> render -> composite, each stage timed — with the
 * effect planner, the trace (one JSON object per frame, docs/trace-format.md), the replay of a
 * recorded session and the outputs (frames, an H.264 video). No main. */
#ifndef ARPIPELINE_H
#define ARPIPELINE_H

#include "arcalib.h"
#include "arcapture.h"
#include "arlighting.h"
#include "arrender.h"
#include "artracking.h"

#ifdef __cplusplus
extern "C" {
#endif

/* >>the effect planner ---------------------------------------------------------------------- */

/* A change is taken as invisible below this fraction of the radiance it changes (under half an
 * 8-bit code of a camera's mid-tones). */
#define AR_PLAN_VISIBLE 0.004

/* What one frame is drawn with, and why. */
typedef struct ar_plan {
  ar_render_options options;  /* the effects kept (a copy of the caller's with some turned off) */
  bool draw;                  /* false: nothing virtual in view, the frame passes through */
  int region[4];              /* the influence region in the camera's image (x y w h) */
  int render_region[4];       /* the same in the render camera's (undistorted) image */
  bool light_shadow[AR_RENDER_MAX_LIGHTS]; /* per light: its shadow is drawn */
  double light_share[AR_RENDER_MAX_LIGHTS]; /* its share of the table's irradiance */
  double penumbra_px;         /* the widest penumbra of a drawn shadow, camera pixels */
  int bracket_count;          /* exposures the next probe bracket should have (handed back to capture) */
  char reasons[10][160];       /* one line per decision: region, shadows (per light), filter, the objects' shadows, specular, the table's specular,
                                 SH order, AO, brackets */
  int n_reasons;
} ar_plan;

typedef struct ar_plan_input {
  const ar_render_scene *scene;
  const ar_render_lighting *lighting;
  const ar_camera *camera;      /* the render camera (undistorted pinhole) */
  const ar_lens_warp *warp;     /* to the camera's own image (NULL: the render camera is the camera) */
  int frame_width, frame_height; /* the camera's own image (with warp) */
  const ar_pose *T_cam_board;
  ar_render_options all;        /* every effect as the user allows it: the planner only turns off */
  bool enabled;                 /* false: all of them, reasons say "planner off" */
  const ar_hdr_stats *probe;    /* the last fused bracket's pixel counts (NULL: none) */
  int probe_pixels, bracket_count;
  bool moving;                  /* an object spins: its occlusion of the table is redone each frame */
} ar_plan_input;

/* Plans one frame. Deterministic; no allocation. */
void ar_plan_frame(const ar_plan_input *in, ar_plan *out);

/* >>the pipeline ---------------------------------------------------------------------------- */

typedef struct ar_pipeline_desc {
  const ar_scene_desc *scene;         /* virtual objects, table, phantoms, effect overrides; with no
                                         virtual object, frames are decoded, posed and lit, not drawn */
  ar_camera scene_camera;
  ar_response scene_response;         /* the scene camera's inverse response */
  const ar_board *board;              /* borrowed for the pipeline's life */
  /* The probe: its camera, its pose on the board, its response and radiometric scale (scene
   * radiance per probe radiance). Without a probe (has_probe false), static_env lights the scene. */
  bool has_probe;
  ar_camera probe_camera;
  ar_pose T_board_probe;
  ar_response probe_response;
  double probe_scale[3];
  const ar_image *static_env;         /* lat-long RGBF, borrowed (used when has_probe is false) */
  ar_render_options effects;          /* every effect allowed (the planner turns some off) */
  bool planner;                       /* plan each frame (false: every allowed effect, always) */
  int sh_order;                       /* lighting order (0: 4) */
  int msaa;                           /* 0: 4 */
  int ao_samples;                     /* 0: the scene file's, else 64 */
  double light_threshold;             /* 0: 5 (see ar_render_lighting_from_latlong) */
  ar_differential differential;       /* 0: per-pixel albedo (RATIO); ADDITIVE: the paper's */
  bool no_glossy;                     /* the ambient specular from the SH alone (no glossy maps) */
  enum ar_pose_filter pose_filter;    /* the drawn pose's filter (0: adaptive; artracking.h) */
  double paper_albedo;                /* the board's paper, for the exposure where the index has none (0: 0.85) */
} ar_pipeline_desc;

/* Stage times of one frame, ms (0: the stage did not run for it). */
/* ao: the dynamic AO of spinning objects (0 in a still scene). */
enum ar_stage { AR_STAGE_DECODE, AR_STAGE_HDR, AR_STAGE_LIGHTING, AR_STAGE_POSE, AR_STAGE_PLAN, AR_STAGE_AO,
                AR_STAGE_RENDER, AR_STAGE_COMPOSITE, AR_STAGE_COUNT };
extern const char *const ar_stage_names[AR_STAGE_COUNT];

/* The scene camera's exposure x gain per channel from the printed board's paper (paper_exposure.c):
 * the median frame value at points of the paper beside every tag, through the inverse response, over
 * the paper's radiance albedo E / pi (E: the lighting's irradiance at the board's upward normal). */
#define AR_PAPER_ALBEDO 0.85 /* office paper's, stated; --paper-albedo */
typedef struct ar_paper_exposure {
  bool valid;        /* enough paper seen, not clipped */
  bool clipped;      /* the paper's median at 250 or more: the exposure is at least seconds */
  int samples;       /* paper points in view */
  int value[3];      /* their median 8-bit value */
  double seconds[3]; /* the exposure x gain that makes them albedo E / pi */
} ar_paper_exposure;
/* AR_ENOTFOUND with too few paper points in view; AR_EDOMAIN when the light or the paper is black. */
int ar_paper_exposure_measure(const ar_image *rgb, const ar_camera *cam, const ar_board *board, const ar_pose *T_cam_board,
                              const ar_render_lighting *light, const double (*response)[256], double albedo,
                              ar_paper_exposure *out);

/* One scene frame through the pipeline. Images borrowed until the next call. */
typedef struct ar_pipeline_frame {
  int index;                  /* the frame's place in its stream (replay: its line in the index, from 0) */
  int64_t t_ns;
  uint64_t sequence;
  const ar_image *original;   /* RGB8, decoded */
  const ar_image *composite;  /* RGB8: the augmented frame */
  bool degraded;              /* the decoder warned (a cut or corrupt JPEG) */
  double exposure_s;          /* the frame's exposure (green; where the index has none, from the paper) */
  double exposure_rgb_s[3];   /* per channel: the white balance with it (the paper's), else all exposure_s */
  const char *exposure_source; /* "index", "paper" (measured this frame), "paper held" (an earlier frame's),
                                  "none" (unknown and no paper seen: 1 s) */
  ar_paper_exposure paper;    /* the paper's measure this frame (valid false: none) */
  /* pose */
  enum ar_track_state track_state;
  bool pose_valid;            /* a pose was used (measured now or, within the tracker's patience, held) */
  bool pose_reused;           /* the last good pose stood in for this frame's (none, or not finite) */
  ar_pose T_cam_board;
  double rms_px;
  int tags;
  const ar_detection *detections; /* the tags found (borrowed until the next call) */
  int n_detections;
  /* lighting */
  bool has_lighting;
  bool lighting_reused;       /* this frame's lighting was not finite: the last good one was used */
  int64_t bracket_id;         /* the fused bracket it came from (-1: the static map) */
  int64_t bracket_t_ns;
  ar_render_lighting lighting; /* board frame, scene radiance units */
  ar_lighting_frame probe;    /* the lighting pipeline's output (lights with ids, shares) */
  const ar_image *probe_radiance; /* the last fused bracket (RGBF, the probe's image; NULL: none), borrowed
                                     until the next ar_pipeline_probe */
  /* drawing */
  ar_plan plan;
  ar_composite_stats composite_stats;
  bool shadow_maps_drawn;     /* the render drew the shadow maps again (the lights or the casters changed) */
  bool shadows_baked;         /* ... baked the table's shadows in the board frame (ar_render_options) */
  bool shadows_held;          /* ... kept the maps though the lights moved, within the plan's shadow_hold */
  bool shadows_from_bake;     /* ... read them from an earlier frame's bake */
  double ms[AR_STAGE_COUNT];  /* HDR and lighting: of the bracket fused since the last scene frame */
  char note[256];             /* what went wrong with this frame, "" when nothing */
} ar_pipeline_frame;

typedef struct ar_pipeline ar_pipeline;

/* Loads the scene's meshes, bakes (or reads the cached) AO, makes the renderer on the caller's
 * current GL context (4.3 core), the lens warp, the fuser and the lighting. */
int ar_pipeline_create(ar_pipeline **out, const ar_pipeline_desc *desc);
void ar_pipeline_destroy(ar_pipeline *p);
/* A complete probe bracket (RGB8 images, exposures known) fused and turned into lighting; the
 * next scene frames are lit by it. */
int ar_pipeline_probe(ar_pipeline *p, const ar_bracket *bracket, int64_t t_ns);
/* One scene frame (the driver's bytes in its pixel format) through the rest of the pipeline.
 * A frame that cannot be decoded is AR_EDECODE (out->note says why); the pipeline goes on. */
int ar_pipeline_scene(ar_pipeline *p, int index, const char *pixel_format, const ar_frame_meta *meta,
                      const uint8_t *bytes, size_t size, ar_pipeline_frame *out);
/* The next scene frame's T_cam_board from elsewhere (an external tracker, the synthetic truth)
 * instead of the board's tags; it goes through the same check: a pose that is not finite or not
 * rigid is not drawn with, the last good one stands in (said once). */
void ar_pipeline_give_pose(ar_pipeline *p, const ar_pose *T_cam_board);
/* The effects allowed from the next scene frame on (a user toggling them in the live run) and whether
 * the planner chooses among them. */
void ar_pipeline_set_effects(ar_pipeline *p, const ar_render_options *effects, bool planner);
/* Per-stage statistics over every frame so far (ar_timing's). */
const ar_timing *ar_pipeline_timing(const ar_pipeline *p);
/* ms spent baking AO at creation (0 when it came from the cache). */
double ar_pipeline_ao_ms(const ar_pipeline *p);

/* >>the trace ------------------------------------------------------------------------------- */

/* One frame as a JSON object on one line (docs/trace-format.md), malloc'ed (caller frees). */
char *ar_trace_line(const ar_pipeline_frame *f);

/* >>video ----------------------------------------------------------------------------------- */

typedef struct ar_video_writer ar_video_writer;
/* An H.264 (libx264 through libavcodec) MP4 of RGB8 frames of width x height (even sizes; an odd
 * side is cropped by one pixel), time base 1/1000000 s; deterministic (one thread, fixed settings). */
int ar_video_open(ar_video_writer **out, const char *path, int width, int height, double fps);
/* A frame at t_us from the first (increasing). */
int ar_video_frame(ar_video_writer *v, const ar_image *rgb8, int64_t t_us);
/* Flushes the encoder and writes the file's index; frees v. The first error met, if any. */
int ar_video_close(ar_video_writer *v);

/* >>replay of a recorded session ------------------------------------------------------------ */

typedef struct ar_replay_options {
  const char *session;
  const char *scene_file;     /* NULL: SESSION/scene.yaml */
  const char *out_dir;        /* NULL: no frames written */
  const char *video;          /* NULL: no video */
  const char *trace;          /* NULL: no trace */
  const char *contact_sheet;  /* a PNG of a few composites beside their originals; NULL: none */
  const char *format;         /* frames as "png" (default) or "exr" (linear composite radiance) */
  int first, last;            /* scene frames first..last (their lines in the index, from 0, inclusive);
                                 last < 0: to the end */
  bool planner;               /* default true (set by ar_replay_defaults) */
  ar_render_options effects;  /* every effect allowed */
  int sh_order, msaa, ao_samples;
  const char *env;            /* a lat-long map instead of the probe (or when the session has none) */
  const char *poses;          /* T_cam_board per scene frame instead of tracking the board: a CSV of
                                 timestamp, sequence, r00..r22, tx ty tz (the synthetic truth's
                                 scene_poses.csv); frames it lacks are tracked (NULL: all are) */
  void (*progress)(int done, int total, void *user);
  void (*on_frame)(const ar_pipeline_frame *f, void *user); /* each frame as it is done (may be NULL) */
  volatile int *stop;         /* set (by on_frame, a key, a signal) to end the replay after this frame */
  void *user;
} ar_replay_options;

void ar_replay_defaults(ar_replay_options *o);

typedef struct ar_replay_result {
  int frames;                 /* scene frames composited */
  int damaged;                /* scene frames that could not be read or decoded (named in the log) */
  int brackets, brackets_skipped;
  int without_pose, without_lighting;
  long clamped;
  double seconds;             /* wall time of the loop */
  double ao_ms;
  int n_stages;               /* per stage over the frames (name, mean, p50, p95 ms); the pipeline's, then
                                 "encode" (writing the frames, the video and the trace) */
  struct { char name[24]; ar_stage_stats stats; } stages[AR_STAGE_COUNT + 1];
  ar_problem_list problems;   /* the session's damaged lines (caller frees) */
} ar_replay_result;

/* Replays the session's scene frames in time order; before each, the probe brackets completed by
 * then are fused (the probe's latest fused bracket, paired on monotonic time). Needs a current GL
 * context. Writes the frames, video and trace asked for. */
int ar_replay_run(const ar_replay_options *opt, const ar_pipeline_desc *base, ar_replay_result *out);
/* What the pipeline needs from a session: the scene camera and its response, the board, the probe's
 * camera, pose, response and scale (SESSION/calib/..., the synthetic truth for the responses where no
 * calibration exists, with a warning). The board is malloc'ed into *board (caller frees). */
int ar_replay_inputs(const char *session, const ar_scene_desc *scene, ar_pipeline_desc *desc, ar_board **board);


/* >>the live run --------------------------------------------------------------------------------- */

/* The files a live run's calibration came from (copied into its recordings). */
typedef struct ar_live_files {
  char scene_camera[AR_PATH_MAX + 32], probe_camera[AR_PATH_MAX + 32], probe_pose[AR_PATH_MAX + 32];
  char board[AR_PATH_MAX + 32];
} ar_live_files;

/* What the live run needs from a calibration folder laid out as a session's calib/: DIR/scene.yaml
 * (the scene camera), with a probe DIR/probe.yaml and DIR/probe_pose.yaml; the responses
 * DIR/response_scene.csv and response_probe.csv (else a synthetic session's DIR/../truth/, else a
 * gamma of 2.2, each said); the board from board_file (NULL: DIR/board.yaml, else DIR/../board.yaml,
 * where a session keeps it). The board is malloc'ed into *board (caller frees). */
int ar_live_inputs(const char *calib_dir, const char *board_file, bool probe, const ar_scene_desc *scene,
                   ar_pipeline_desc *desc, ar_board **board, ar_live_files *files);

/* The probe's camera, pose on the board, response and scale from a recorded session (its probe
 * stream's camera file, calib/probe_pose.yaml, calib/ or truth/ response) into desc; the camera file
 * and pose file named in files. */
int ar_probe_inputs_from_session(const char *session, ar_pipeline_desc *desc, ar_live_files *files);

typedef struct ar_live_desc {
  const char *scene_device;     /* required (a number, a path or a /dev/v4l/by-id name) */
  const char *probe_device;     /* NULL: lit by probe_session, else the pipeline's static_env */
  const char *probe_session;    /* without a probe camera: a session whose recorded probe brackets are
                                   fused as they were recorded, in real time, looping (the pipeline's
                                   probe calibration is that session's: ar_probe_inputs_from_session) */
  int width, height;            /* asked of the scene camera (0: its calibration's size) */
  double fps;                   /* 0: the drivers' */
  int64_t scene_exposure_us;    /* the scene camera's manual exposure; 0: its exposure now, fixed (the
                                   composite's radiometry needs it known and steady) */
  bool adaptive;                /* the probe's bracket widens and narrows with the scene (ar_bracket_desc) */
  bool every_frame;             /* every scene frame processed, in order (capture waits while 64 are queued):
                                   what the window shows is then what `arlux replay` gives of the recording.
                                   false: the newest frame is taken and older ones dropped (least latency) */
  bool exit_on_unplug;          /* a camera lost ends the run (else it goes on with what it has) */
  const char *record_dir;       /* record from the first frame (NULL: not now; see ar_live_record) */
  const ar_live_files *files;   /* the calibration, copied into recordings (may be NULL) */
  const char *command_line;     /* a recording's producer */
  /* The processing thread's GL context (4.3 core): made current on that thread before the pipeline
   * is made, released after it is destroyed. */
  int (*gl_attach)(void *gl);
  void (*gl_detach)(void *gl);
  void *gl;
} ar_live_desc;

/* The latest processed frame, as the display takes it (its own copies). */
typedef struct ar_live_view {
  uint64_t serial;              /* 1, 2, ... with each frame processed */
  ar_pipeline_frame frame;      /* its images and detections point into this view */
  ar_image original, composite; /* RGB8 */
  ar_detection *detections;     /* AR_BOARD_MAX_TAGS, allocated with the view */
  ar_image probe;               /* RGBF: the fused bracket that lit it (empty: none) */
  int64_t probe_bracket_id;
  int64_t done_ns;              /* when the pipeline finished it (CLOCK_MONOTONIC) */
  int scene_queued;             /* frames captured and not yet processed, at that time */
} ar_live_view;
void ar_live_view_free(ar_live_view *v);

typedef struct ar_live_status {
  bool scene_lost, probe_lost;  /* unplugged, or a stall a restart did not cure */
  char scene_problem[200], probe_problem[200];
  bool stopped;                 /* the run is over (stop_reason says why) */
  char stop_reason[200];
  int scene_frames, probe_frames; /* captured */
  long scene_dropped;           /* captured but not processed (a newer frame was taken) */
  int driver_drops;             /* frames the drivers' sequence numbers say were lost */
  int brackets, brackets_fused, brackets_dropped;
  bool lighting_frozen;
  bool recording;
  char record_dir[AR_PATH_MAX];
  int recorded[2];              /* scene, probe frames in the current (or last) recording */
  char record_end[200];         /* why the last recording closed ("" while it runs or none was made) */
} ar_live_status;

typedef struct ar_live ar_live;

/* Opens the cameras (the scene camera at the calibration's size, the probe bracketed with manual
 * exposure), starts a capture thread per camera and the processing thread (which makes the pipeline
 * on the desc's GL context); returns once the pipeline exists, or its error. */
int ar_live_start(ar_live **out, const ar_live_desc *desc, const ar_pipeline_desc *pipeline);
/* Copies the latest processed frame into *view when it is newer than view->serial: 1, else 0. */
int ar_live_take(ar_live *l, ar_live_view *view);
/* Waits up to timeout_ms for a frame newer than serial (or the run's end). */
void ar_live_wait(ar_live *l, uint64_t serial, int timeout_ms);
void ar_live_get_status(ar_live *l, ar_live_status *out);
/* From the next frame on: the effects allowed and the planner (combined with the scene file's). */
void ar_live_set_effects(ar_live *l, const ar_render_options *effects, bool planner);
/* Frozen: the probe's brackets are still captured (and recorded) but no longer change the lighting. */
void ar_live_freeze_lighting(ar_live *l, bool frozen);
/* Starts recording both cameras into dir (a new session, docs/recording-format.md, with the
 * calibration's files); AR_ESTATE while one is under way. */
int ar_live_record(ar_live *l, const char *dir);
/* Closes the recording under way (CLOSED with the reason); the first error it met. */
int ar_live_record_stop(ar_live *l, const char *reason);
/* Stops the threads, closes a recording, destroys the pipeline; the processing stages' statistics
 * into *stages (n_stages of them, may be NULL). The first error met. NULL is a no-op. */
int ar_live_stop(ar_live *l, ar_stage_stats *stages, char (*stage_names)[24], int *n_stages);

#ifdef __cplusplus
}
#endif
#endif

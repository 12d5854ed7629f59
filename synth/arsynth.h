/* arsynth: synthetic sessions with ground truth, in the recording format, without GL.
 *
 * The world: a table plane with a printed AprilTag board, a Phong tabletop, a distant environment
 * (procedural sky and sun, a room with a window and a switched lamp, a uniform one, or an HDR
 * file). A pinhole scene camera with distortion moves along a trajectory; a Kannala-Brandt fisheye
 * probe on the table looks up. Pixels are physically based: radiance integrated from the
 * environment, exposure, shot and read noise, a response curve, 8-bit, MJPEG (or PNG). */
#ifndef ARSYNTH_H
#define ARSYNTH_H

#include "arcore.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ar_synth_options {
  const char *out_dir;  /* created; must not hold a session */
  const char *preset;   /* NULL: "orbit"; see ar_synth_preset_names */
  uint64_t seed;        /* same seed, same bytes */
  int frames;           /* scene frames (the probe has as many); 0: 60 */
  const char *env_file; /* lat-long .exr or .hdr replacing the preset's environment, or NULL */
  const char *board_file; /* the board printed on the table (a board file), or NULL: arlux's (the
                             probe preset: 4 x 3 tags of 5 cm) */
  bool lossless;        /* PNG frames instead of MJPEG */
  bool noiseless;       /* no shot or read noise (quantisation remains) */
  bool box;             /* a real box stands on the table beside the board */
  bool box_on_board;    /* the box stands on the printed board instead (its shadow on paper and ink) */
  bool matte;           /* the tabletop without its specular lobe (rho_s = 0) */
  int scene_width;      /* the scene camera's width (height 3/4 or 9/16 of it); 0: 640 */
  int scene_height;     /* 0: 480 (or width * 3 / 4) */
  double distance;      /* static, uniform, topdown, handheld (and probe) presets: metres from the board; 0: theirs */
  bool scene_fisheye;   /* the scene camera is a Kannala-Brandt fisheye (about 150 degrees across) */
  bool scene_is_probe_camera; /* the scene camera is the probe's model (its 512 x 512 fisheye and
                                 intrinsics): the probe waved over the board, to calibrate it from */
  int jpeg_quality;     /* 0: 90 */
  int probe_latency;    /* frames an exposure change lands late; -1: the preset's (2) */
  int probe_hold;       /* frames each exposure of the schedule is asked for in a row; 0: 1 */
  double motion_blur;   /* the scene camera's shutter open this share of a frame (0..1), its motion during
                           it rendered (8 instants averaged); 0: a still instant */
  const char *command_line; /* recorded as the producer, may be NULL */
} ar_synth_options;

/* The preset names, NULL-terminated, and a one-line description of each. */
extern const char *const ar_synth_preset_names[];
const char *ar_synth_preset_description(const char *name);
/* Whether the preset's camera keeps the distance it is given (options.distance): the still, top-down
 * and hand-held ones; the others' paths set their own. */
bool ar_synth_preset_takes_distance(const char *name);

/* Writes the whole session. Progress (frames done) through progress if not NULL. */
int ar_synth_run(const ar_synth_options *opt, void (*progress)(int done, int total, void *user),
                 void *user);

#ifdef __cplusplus
}
#endif
#endif

/* What `arlux run` draws over the live composite: the views, the tags and the board's axes, the
 * probe with its lights, a sphere lit by the current lighting, the planner's decisions, the stage
 * times, the problems and the key list. Drawn into the RGB8 picture the window shows (OpenCV's
 * lines and text). */
#ifndef AR_RUN_OVERLAYS_H
#define AR_RUN_OVERLAYS_H

#include "arpipeline.h"

enum run_view { RUN_VIEW_COMPOSITE, RUN_VIEW_ORIGINAL, RUN_VIEW_DIFFERENCE, RUN_VIEW_COUNT };
extern const char *const run_view_names[RUN_VIEW_COUNT];

typedef struct run_overlays {
  bool tags, probe, sphere, planner, stats, problems, help;
} run_overlays;

/* What the overlays say beyond the frame itself. */
typedef struct run_facts {
  const ar_live_status *status;
  const ar_board *board;
  const ar_camera *scene_camera, *probe_camera; /* probe_camera NULL: lit by a static map */
  const ar_pose *T_board_probe;
  double display_fps, latency_p50_ms, latency_p95_ms;
  const ar_render_options *effects;             /* the effects the user allows now */
  bool planner;
  const char *message;                          /* the last thing a key did ("screenshot ..."), may be "" */
} run_facts;

/* The picture of the view: the composite, the camera's frame, or their difference x4 (out: the frame's
 * size, allocated when its data is NULL). */
int run_compose_view(const ar_live_view *v, enum run_view view, ar_image *out);
/* The overlays switched on (problems: a camera lost, no pose, no lighting, the recording, the last key's
 * effect). probe_rgb: the tonemapped probe (kept between
 * frames by the caller: redone when the bracket changes). */
void run_draw_overlays(ar_image *out, const ar_live_view *v, const run_overlays *o, const run_facts *facts,
                       ar_image *probe_rgb, int64_t *probe_rgb_bracket);

#endif

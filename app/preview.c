/* Pictures of the analysis commands (--preview FILE.png): what a person would rather look at than
 * read. Lines, circles and text are OpenCV's (ar_cv_draw_*); HDR data is tonemapped
 * (ar_image_tonemap). */
#include "cli.h"

#include "arcalib.h"
#include "arcapture.h"
#include "arlighting.h"
#include "artracking.h"
#include "window.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <strings.h>

static const uint8_t GREEN[3] = {40, 230, 60}, RED[3] = {240, 40, 40}, BLUE[3] = {60, 110, 255},
                     MAGENTA[3] = {255, 60, 255}, YELLOW[3] = {255, 230, 40}, WHITE[3] = {255, 255, 255};

int ar_cli_check_output_name(const char *cmd, const char *option, const char *path, const char *ext, const char *kind) {
  size_t n = path ? strlen(path) : 0, e = strlen(ext);
  if (n <= e || strcasecmp(path + n - e, ext) != 0)
    return ar_cli_usage_error(cmd, "%s '%s': the file is %s; name it *%s", option, path ? path : "", kind, ext);
  char folder[AR_PATH_MAX];
  snprintf(folder, sizeof folder, "%s", path);
  char *slash = strrchr(folder, '/');
  struct stat st;
  if (slash && slash != folder) { /* the work is not done for an output that cannot be written */
    *slash = 0;
    if (stat(folder, &st) != 0 || !S_ISDIR(st.st_mode))
      return ar_cli_usage_error(cmd, "%s '%s': the folder '%s' does not exist", option, path, folder);
  }
  return -1;
}

int ar_preview_check_name(const char *cmd, const char *path) {
  return ar_cli_check_output_name(cmd, "--preview", path, ".png", "a PNG picture");
}

int ar_preview_write(const char *path, const ar_image *rgb8) {
  uint8_t *bytes;
  size_t size;
  int rc = ar_png_encode(rgb8, &bytes, &size);
  if (rc) return rc;
  rc = ar_file_write_atomic(path, bytes, size);
  free(bytes);
  if (rc) ar_log(AR_LOG_ERROR, "%s: the picture cannot be written (%s)", path, ar_strerror(rc));
  return rc;
}

static void line(ar_image *img, double x0, double y0, double x1, double y1, const uint8_t c[3], int t) {
  double a[2] = {x0, y0}, b[2] = {x1, y1};
  ar_cv_draw_line(img, a, b, c, t);
}

static void text(ar_image *img, double x, double y, const char *s, double h, const uint8_t c[3]) {
  double at[2] = {x, y};
  ar_cv_draw_text(img, at, s, h, c);
}

/* >>track ------------------------------------------------------------------------------------------ */

/* The board's corners reprojected through the pose (magenta), its axes, the pose's RMS. */
static void draw_pose(const ar_board *board, const ar_camera *cam, const ar_board_pose *pose, ar_image *out) {
  for (int t = 0; t < board->n_tags; t++) {
    double obj[4][3], pc[3], px[2];
    ar_board_tag_corners(board, t, obj);
    for (int k = 0; k < 4; k++) {
      ar_pose_apply(&pose->T_cam_board, obj[k], pc);
      if (!ar_camera_project(cam, pc, px)) ar_cv_draw_circle(out, px, 3, MAGENTA, 1);
    }
  }
  double b[4], len;
  ar_board_bounds(board, b);
  len = 0.5 * fmin(b[2] - b[0], b[3] - b[1]);
  double o[3] = {0}, axes[3][3] = {{len, 0, 0}, {0, len, 0}, {0, 0, len}}, po[2], pa[2], pc[3];
  static const uint8_t *const colours[3] = {RED, GREEN, BLUE};
  ar_pose_apply(&pose->T_cam_board, o, pc);
  if (!ar_camera_project(cam, pc, po))
    for (int k = 0; k < 3; k++) { /* the board's axes: x red, y green, z blue */
      ar_pose_apply(&pose->T_cam_board, axes[k], pc);
      if (!ar_camera_project(cam, pc, pa)) line(out, po[0], po[1], pa[0], pa[1], colours[k], 3);
    }
  char s[96];
  snprintf(s, sizeof s, "%d tag%s, RMS %.2f px", pose->tags, pose->tags == 1 ? "" : "s", pose->rms_px);
  text(out, 8, 22, s, 16, WHITE);
}

void ar_draw_tags(ar_image *out, const ar_detection *det, int n, const ar_board *board, const ar_camera *cam,
                  const ar_board_pose *pose) {
  for (int i = 0; i < n; i++) { /* the tags: outline, the first corner marked, the id */
    const double(*c)[2] = (const double(*)[2])det[i].corners;
    for (int k = 0; k < 4; k++) line(out, c[k][0], c[k][1], c[(k + 1) % 4][0], c[(k + 1) % 4][1], GREEN, 1);
    char id[16];
    snprintf(id, sizeof id, "%d", det[i].id);
    double cx = (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4, cy = (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4;
    text(out, cx - 6, cy + 5, id, 13, GREEN);
  }
  if (pose && pose->valid) draw_pose(board, cam, pose, out);
  for (int i = 0; i < n; i++) ar_cv_draw_circle(out, det[i].corners[0], 2.5, YELLOW, -1); /* each tag's first corner, on top */
}

int ar_preview_tags(const ar_image *gray, const ar_detection *det, int n, const ar_board *board, const ar_camera *cam,
                    const ar_board_pose *pose, ar_image *out) {
  int rc = ar_overlay_from_gray(gray, out);
  if (!rc) ar_draw_tags(out, det, n, board, cam, pose);
  return rc;
}

/* >>HDR radiance ------------------------------------------------------------------------------------ */

int ar_preview_radiance(const ar_image *rgbf, const uint8_t *mask, ar_image *out) {
  int rc = ar_image_tonemap(rgbf, 1, out);
  if (rc || !mask) return rc;
  long saturated = 0, black = 0;
  for (int y = 0; y < out->height; y++) {
    uint8_t *p = ar_image_at(out, 0, y);
    const uint8_t *m = mask + (size_t)y * (size_t)out->width;
    for (int x = 0; x < out->width; x++, p += 3) {
      const uint8_t *c = m[x] == AR_HDR_SATURATED ? RED : (m[x] == AR_HDR_BLACK ? BLUE : NULL);
      if (!c) continue;
      saturated += m[x] == AR_HDR_SATURATED, black += m[x] == AR_HDR_BLACK;
      for (int k = 0; k < 3; k++) p[k] = c[k];
    }
  }
  char s[128];
  snprintf(s, sizeof s, "clipped (red) %ld, black (blue) %ld", saturated, black);
  text(out, 8, 22, s, 16, WHITE);
  return AR_OK;
}

/* >>environment, lights and SH -------------------------------------------------------------------------- */

/* The SH's radiance over a lat-long grid of w x h. */
static int sh_latlong(const ar_sh *sh, int w, int h, ar_image *out) {
  int rc = ar_image_alloc(out, AR_PIX_RGBF, w, h);
  double Y[AR_SH_MAX_COEFFS];
  for (int v = 0; !rc && v < h; v++)
    for (int u = 0; u < w; u++) {
      double d[3];
      ar_latlong_direction(w, h, u, v, d);
      ar_sh_eval(sh->order, d, Y);
      float *p = ar_image_at(out, u, v);
      for (int c = 0; c < 3; c++) {
        double L = 0;
        for (int i = 0; i < ar_sh_count(sh->order); i++) L += sh->c[i][c] * Y[i];
        p[c] = (float)fmax(L, 0);
      }
    }
  return rc;
}

int ar_preview_environment(const ar_image *map, const ar_sh *sh, const ar_light *lights, int n_lights, ar_image *out) {
  int w = map->width, h = map->height;
  ar_image recon = {0}, both = {0};
  int rc = ar_image_alloc(&both, AR_PIX_RGBF, 2 * w, h);
  /* one tonemap for both halves, so that they compare */
  if (!rc) rc = sh_latlong(sh, w, h, &recon);
  for (int y = 0; !rc && y < h; y++) {
    memcpy(ar_image_at(&both, 0, y), ar_image_at(map, 0, y), sizeof(float) * 3 * (size_t)w);
    memcpy(ar_image_at(&both, w, y), ar_image_at(&recon, 0, y), sizeof(float) * 3 * (size_t)w);
  }
  if (!rc) rc = ar_image_tonemap(&both, 1, out);
  ar_image_free(&recon), ar_image_free(&both);
  if (rc) return rc;
  for (int i = 0; i < n_lights; i++) { /* each light circled at its direction, as large as its solid angle */
    double u, v, c[2];
    ar_latlong_coords(w, h, lights[i].dir, &u, &v);
    c[0] = u, c[1] = v;
    double r = fmax(4, sqrt(lights[i].solid_angle / M_PI) / (2 * M_PI) * w);
    ar_cv_draw_circle(out, c, r + 2, YELLOW, 2);
    char s[16];
    snprintf(s, sizeof s, "%d", i);
    text(out, c[0] + r + 4, c[1] + 5, s, 14, YELLOW);
  }
  char s[96];
  text(out, 6, 18, "environment", 14, WHITE);
  snprintf(s, sizeof s, "SH order %d (lights out)", sh->order);
  text(out, w + 6, 18, s, 14, WHITE);
  return AR_OK;
}

/* >>observed against fitted ------------------------------------------------------------------------------ */

int ar_preview_scatter(const double *observed, const double *fitted, int n, const char *title, ar_image *out) {
  enum { SIZE = 512, MARGIN = 48 };
  int rc = ar_image_alloc(out, AR_PIX_RGB8, SIZE, SIZE);
  if (rc) return rc;
  memset(out->data, 24, out->stride * SIZE);
  double hi = 0;
  for (int i = 0; i < n; i++) hi = fmax(hi, fmax(observed[i], fitted[i]));
  hi = hi > 0 ? hi * 1.05 : 1;
  double span = SIZE - 2 * MARGIN;
  line(out, MARGIN, SIZE - MARGIN, SIZE - MARGIN, SIZE - MARGIN, WHITE, 1); /* axes and the diagonal */
  line(out, MARGIN, SIZE - MARGIN, MARGIN, MARGIN, WHITE, 1);
  line(out, MARGIN, SIZE - MARGIN, SIZE - MARGIN, MARGIN, YELLOW, 1);
  for (int i = 0; i < n; i++) {
    double p[2] = {MARGIN + observed[i] / hi * span, SIZE - MARGIN - fitted[i] / hi * span};
    ar_cv_draw_circle(out, p, 1.5, GREEN, -1);
  }
  char s[96];
  text(out, MARGIN, 30, title, 15, WHITE);
  snprintf(s, sizeof s, "observed radiance (0..%.3g)", hi);
  text(out, MARGIN, SIZE - 14, s, 13, WHITE);
  text(out, 4, MARGIN - 8, "fitted", 13, WHITE);
  return AR_OK;
}

/* >>intrinsics --------------------------------------------------------------------------------------- */

/* A colour for view i of n: round the hue circle. */
static void view_colour(int i, int n, uint8_t rgb[3]) {
  double h = 6.0 * i / (n > 0 ? n : 1), x = 1 - fabs(fmod(h, 2) - 1);
  double c[6][3] = {{1, x, 0}, {x, 1, 0}, {0, 1, x}, {0, x, 1}, {x, 0, 1}, {1, 0, x}};
  int k = (int)h % 6;
  for (int q = 0; q < 3; q++) rgb[q] = (uint8_t)(80 + 175 * c[k][q]);
}

int ar_preview_intrinsics(const ar_calib_views *v, const ar_intrinsics_result *r, int width, int height, ar_image *out) {
  int rc = ar_image_alloc(out, AR_PIX_RGB8, width, height);
  if (rc) return rc;
  memset(out->data, 28, out->stride * (size_t)height);
  bool covered[10][10] = {{false}};
  for (int i = 0, p = 0; i < v->views; i++)
    for (int k = 0; k < v->counts[i]; k++, p++) {
      int cx = (int)(v->image[2 * p] * 10 / width), cy = (int)(v->image[2 * p + 1] * 10 / height);
      if (cx >= 0 && cy >= 0 && cx < 10 && cy < 10) covered[cy][cx] = true;
    }
  for (int y = 0; y < height; y++) { /* the cells a point has reached, tinted */
    uint8_t *q = ar_image_at(out, 0, y);
    for (int x = 0; x < width; x++, q += 3)
      if (covered[y * 10 / height][x * 10 / width]) q[0] = 34, q[1] = 64, q[2] = 40;
  }
  static const uint8_t GRID[3] = {90, 90, 90};
  for (int k = 1; k < 10; k++) {
    line(out, k * width / 10.0, 0, k * width / 10.0, height, GRID, 1);
    line(out, 0, k * height / 10.0, width, k * height / 10.0, GRID, 1);
  }
  for (int i = 0, p = 0; i < v->views; i++) { /* each view's points in its own colour */
    uint8_t c[3];
    view_colour(i, v->views, c);
    for (int k = 0; k < v->counts[i]; k++, p++) ar_cv_draw_circle(out, &v->image[2 * p], 1.5, c, -1);
  }
  /* per-view RMS as bars along the bottom; a dropped view's bar red, full height */
  double worst = 1e-9, base = height - 8, top = height * 0.72;
  for (int i = 0; i < v->views; i++) worst = fmax(worst, r->view_rms[i]);
  double step = (width - 16.0) / (v->views > 0 ? v->views : 1);
  for (int i = 0; i < v->views; i++) {
    bool dropped = r->view_rms[i] < 0;
    double x = 8 + (i + 0.5) * step, hgt = dropped ? base - top : (base - top) * r->view_rms[i] / worst;
    uint8_t c[3];
    view_colour(i, v->views, c);
    line(out, x, base, x, base - hgt, dropped ? RED : c, (int)fmax(1, fmin(12, step * 0.7)));
  }
  char s[160];
  snprintf(s, sizeof s, "%d of %d views, RMS %.3f px, coverage %.0f %%", r->views_used, v->views, r->rms, 100 * r->coverage);
  text(out, 8, 22, s, 15, WHITE);
  snprintf(s, sizeof s, "bars: RMS per view (max %.2f px), red: dropped", worst);
  text(out, 8, 42, s, 13, WHITE);
  return AR_OK;
}

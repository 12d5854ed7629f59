/* The scene camera's exposure from what the frame shows, for footage whose index gives none (a video,
 * photos: exposure 0 means unknown) and as a check where it does: the printed board's paper is a
 * neutral Lambertian reflector of a known albedo, lit by the estimated light, so its pixels' linear
 * value X(z) (the camera's inverse response) over its radiance rho E / pi is the camera's
 * exposure x gain, per channel (the white balance with it).
 *
 * The paper: points half a cell outside the middle of each edge of every tag's black square (the white
 * ring a printed tag has, or the gap between the tags of a grid), projected through the pose and the
 * lens; the median value per channel. E: the irradiance at the board's upward normal from the
 * lighting (the ambient SH and the dominant lights, unshadowed). */
#include "arpipeline.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PAPER_OFFSET 0.06 /* of the tag's size, outside its black square: inside the white ring or gap */
#define MIN_SAMPLES 8
#define CLIPPED_VALUE 250

static int compare_bytes(const void *a, const void *b) { return *(const uint8_t *)a - *(const uint8_t *)b; }

/* The irradiance at the board's upward normal at its centre, per channel. */
static void paper_irradiance(const ar_render_lighting *l, const double centre[3], double e[3]) {
  static const double up[3] = {0, 0, 1};
  ar_sh_irradiance(&l->sh, up, e);
  for (int i = 0; i < l->n_lights; i++) {
    double dir[3], falloff = 1;
    memcpy(dir, l->lights[i].dir, sizeof dir);
    if (l->lights[i].positioned) { /* measured at the probe: the inverse square to the paper */
      double to[3], from[3], d2 = 0, m2 = 0;
      for (int k = 0; k < 3; k++) to[k] = l->lights[i].position[k] - centre[k], from[k] = l->lights[i].position[k] - l->lights[i].measured_at[k];
      for (int k = 0; k < 3; k++) d2 += to[k] * to[k], m2 += from[k] * from[k];
      for (int k = 0; k < 3; k++) dir[k] = d2 > 0 ? to[k] / sqrt(d2) : dir[k];
      falloff = d2 > 0 ? m2 / d2 : 1;
    }
    double cosine = dir[2] > 0 ? dir[2] : 0;
    for (int c = 0; c < 3; c++) e[c] += l->lights[i].irradiance[c] * cosine * falloff;
  }
}

/* The frame's bytes at the paper's points (in view, in front of the camera) into z[3][max]. */
static int sample_paper(const ar_image *rgb, const ar_camera *cam, const ar_board *board, const ar_pose *T, uint8_t (*z)[4 * AR_BOARD_MAX_TAGS]) {
  int n = 0;
  for (int i = 0; i < board->n_tags; i++) {
    double corner[4][3], centre[3] = {0, 0, 0};
    ar_board_tag_corners(board, i, corner);
    for (int k = 0; k < 4; k++)
      for (int j = 0; j < 3; j++) centre[j] += corner[k][j] / 4;
    for (int e = 0; e < 4; e++) {
      double p[3], out[3], len = 0;
      for (int j = 0; j < 3; j++) p[j] = (corner[e][j] + corner[(e + 1) % 4][j]) / 2, out[j] = p[j] - centre[j];
      for (int j = 0; j < 3; j++) len += out[j] * out[j];
      len = sqrt(len);
      if (!(len > 0)) continue;
      for (int j = 0; j < 3; j++) p[j] += out[j] / len * PAPER_OFFSET * 2 * len; /* 2 len: the tag's side */
      double pc[3], px[2];
      ar_pose_apply(T, p, pc);
      if (pc[2] <= 0 || ar_camera_project(cam, pc, px)) continue;
      int x = (int)lround(px[0]), y = (int)lround(px[1]);
      if (x < 0 || y < 0 || x >= rgb->width || y >= rgb->height) continue;
      const uint8_t *v = ar_image_at(rgb, x, y);
      for (int c = 0; c < 3; c++) z[c][n] = v[c];
      n++;
    }
  }
  return n;
}

int ar_paper_exposure_measure(const ar_image *rgb, const ar_camera *cam, const ar_board *board, const ar_pose *T_cam_board,
                              const ar_render_lighting *light, const double (*response)[256], double albedo,
                              ar_paper_exposure *out) {
  memset(out, 0, sizeof *out);
  if (!rgb || rgb->format != AR_PIX_RGB8 || !board || !light || !(albedo > 0 && albedo <= 1)) return AR_EINVAL;
  uint8_t samples[3][4 * AR_BOARD_MAX_TAGS]; /* the frame's values at the paper: 12 KB, nothing allocated */
  out->samples = sample_paper(rgb, cam, board, T_cam_board, samples);
  double b[4], centre[3] = {0, 0, 0}, e[3];
  ar_board_bounds(board, b);
  centre[0] = (b[0] + b[2]) / 2, centre[1] = (b[1] + b[3]) / 2;
  paper_irradiance(light, centre, e);
  int rc = AR_OK;
  if (out->samples < MIN_SAMPLES) rc = AR_ENOTFOUND;
  for (int c = 0; c < 3 && !rc; c++) {
    qsort(samples[c], (size_t)out->samples, 1, compare_bytes);
    int median = samples[c][out->samples / 2];
    out->value[c] = median;
    out->clipped |= median >= CLIPPED_VALUE;
    double radiance = albedo * e[c] / M_PI;
    if (!(radiance > 0) || median == 0) rc = AR_EDOMAIN;
    else out->seconds[c] = response[c][median] / radiance;
  }
  out->valid = rc == AR_OK && !out->clipped;
  return rc;
}

/* Observations of the real table in a scene frame: a grid of its pixels, each with its point on the
 * plane z = 0, the direction to the eye and its linear radiance; pixels on the board, under the
 * virtual objects, on or beside a phantom box, in a phantom's shadow or clipped are left out and
 * counted. */
#include "material_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Where the ray from eye along d meets the box, if it does before t_max. */
static bool hits_box(const double min[3], const double max[3], const double o[3], const double d[3], double t_max) {
  double t0 = 1e-6, t1 = t_max;
  for (int k = 0; k < 3; k++) {
    if (fabs(d[k]) < 1e-15) {
      if (o[k] < min[k] || o[k] > max[k]) return false;
      continue;
    }
    double a = (min[k] - o[k]) / d[k], b = (max[k] - o[k]) / d[k];
    if (a > b) {
      double t = a;
      a = b, b = t;
    }
    t0 = fmax(t0, a), t1 = fmin(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

/* On the board, under an object, or within a phantom's height of its footprint (its occlusion of
 * the room's light, which the lighting does not hold, is not small there). */
static bool excluded(const ar_table_view *v, const double p[3]) {
  for (int i = 0; i < v->n_excluded; i++)
    if (p[0] >= v->excluded[i][0] && p[0] <= v->excluded[i][2] && p[1] >= v->excluded[i][1] && p[1] <= v->excluded[i][3])
      return true;
  for (int i = 0; i < v->scene->n_phantoms; i++) {
    const double *lo = v->scene->phantoms[i].min, *hi = v->scene->phantoms[i].max, m = hi[2];
    if (p[0] >= lo[0] - m && p[0] <= hi[0] + m && p[1] >= lo[1] - m && p[1] <= hi[1] + m) return true;
  }
  return false;
}

static bool shadowed(const ar_table_view *v, const double p[3]) {
  for (int l = 0; l < v->lighting->n_lights; l++) {
    if (!v->lighting->lights[l].casts_shadow || v->lighting->lights[l].dir[2] <= 0) continue;
    for (int i = 0; i < v->scene->n_phantoms; i++)
      if (hits_box(v->scene->phantoms[i].min, v->scene->phantoms[i].max, p, v->lighting->lights[l].dir, 1e3)) return true;
  }
  return false;
}

/* Hidden from the camera by a phantom. */
static bool hidden(const ar_table_view *v, const double eye[3], const double p[3]) {
  double d[3] = {p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]};
  for (int i = 0; i < v->scene->n_phantoms; i++)
    if (hits_box(v->scene->phantoms[i].min, v->scene->phantoms[i].max, eye, d, 1 - 1e-6)) return true;
  return false;
}

static int append(ar_material_sample **samples, int *n, int *cap, const ar_material_sample *s) {
  if (*n == *cap) {
    int c = *cap ? 2 * *cap : 1024;
    ar_material_sample *m = realloc(*samples, sizeof *m * (size_t)c);
    if (!m) return AR_ENOMEM;
    *samples = m, *cap = c;
  }
  (*samples)[(*n)++] = *s;
  return AR_OK;
}

/* The linear radiance of a pixel; false when a channel is within 6 codes of 0 or 255. */
static bool pixel_radiance(const ar_table_view *v, int x, int y, double rgb[3]) {
  const uint8_t *px = (const uint8_t *)v->frame->data + (size_t)y * v->frame->stride + 3 * (size_t)x;
  for (int c = 0; c < 3; c++) {
    if (px[c] <= 6 || px[c] >= 249) return false;
    rgb[c] = v->response->exposure[c][px[c]] / v->seconds[c];
  }
  return true;
}

int ar_table_observe(const ar_table_view *v, int lighting, ar_material_sample **samples, int *n, int *cap,
                     ar_table_counts *counts) {
  if (v->frame->format != AR_PIX_RGB8 || v->frame->width != v->camera->width || v->frame->height != v->camera->height ||
      !(v->seconds[0] > 0 && v->seconds[1] > 0 && v->seconds[2] > 0)) {
    ar_log(AR_LOG_ERROR, "material: a frame must be RGB8 of the camera's size with a known exposure");
    return AR_EINVAL;
  }
  ar_pose T_board_cam;
  ar_pose_inverse(&T_board_cam, v->T_cam_board);
  const double *eye = T_board_cam.t, *ext = v->scene->table_extent;
  int stride = v->stride > 0 ? v->stride : 8;
  for (int y = stride / 2; y < v->frame->height; y += stride)
    for (int x = stride / 2; x < v->frame->width; x += stride) {
      double px[2] = {x, y}, ray[3], d[3];
      if (ar_camera_unproject(v->camera, px, ray)) continue;
      ar_pose_rotate(&T_board_cam, ray, d);
      if (!(d[2] < 0) || !(eye[2] > 0)) continue;
      double t = -eye[2] / d[2], p[3] = {eye[0] + t * d[0], eye[1] + t * d[1], 0};
      if (p[0] < ext[0] || p[0] > ext[2] || p[1] < ext[1] || p[1] > ext[3] || hidden(v, eye, p)) continue;
      counts->seen++;
      ar_material_sample s = {.normal = {0, 0, 1}, .lighting = lighting};
      if (excluded(v, p)) {
        counts->excluded++;
        continue;
      }
      if (shadowed(v, p)) {
        counts->shadowed++;
        continue;
      }
      if (!pixel_radiance(v, x, y, s.radiance)) {
        counts->clipped++;
        continue;
      }
      double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      for (int k = 0; k < 3; k++) s.view[k] = -d[k] / len;
      int rc = append(samples, n, cap, &s);
      if (rc) return rc;
      counts->kept++;
    }
  return AR_OK;
}

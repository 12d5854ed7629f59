/* Fisheye probe maps: each pixel's board-frame direction and exact solid angle, cells for
 * projection, and the SH of the part of the sphere the probe does not see. */
#include "arlighting.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define EDGE_SPLIT 8

struct ar_probe_map {
  int width, height, cell, cells_x, cells_y, max_order, n_basis;
  float *dir;      /* 3 per pixel, board frame */
  float *omega;    /* per pixel, sr; 0 when not covered */
  float *basis;    /* n_basis per cell, at the cell's mean direction */
  double *cell_omega;
  double (*cell_sum)[3]; /* scratch: sum of omega * radiance per cell */
  double *cell_seen;     /* scratch: solid angle of the cell's pixels that were usable */
  int *row_begin, *row_end; /* per row, the span of covered pixels */
  double unseen[AR_SH_MAX_COEFFS]; /* integral of Y_i over the directions not covered */
  double coverage;
};

/* Solid angle of the spherical triangle a b c (Van Oosterom & Strackee 1983). */
static double triangle_solid_angle(const double a[3], const double b[3], const double c[3]) {
  double bc[3] = {b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0]};
  double num = fabs(a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]);
  double den = 1 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
               (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]);
  return 2 * atan2(num, den);
}

static double quad_solid_angle(const double *r00, const double *r10, const double *r11, const double *r01) {
  return triangle_solid_angle(r00, r10, r11) + triangle_solid_angle(r00, r11, r01);
}

typedef struct corner_grid {
  int w, h;
  double *ray;
  unsigned char *ok;
} corner_grid;

/* Unit rays through pixel corners (camera frame); ok where the model gives one within the cap. */
static int corners_create(corner_grid *g, const ar_camera *cam, double cos_cap) {
  g->w = cam->width + 1, g->h = cam->height + 1;
  g->ray = malloc(sizeof(double) * 3 * (size_t)g->w * (size_t)g->h);
  g->ok = malloc((size_t)g->w * (size_t)g->h);
  if (!g->ray || !g->ok) return AR_ENOMEM;
  for (int y = 0; y < g->h; y++)
    for (int x = 0; x < g->w; x++) {
      size_t k = (size_t)y * g->w + x;
      double px[2] = {x - 0.5, y - 0.5};
      g->ok[k] = ar_camera_unproject(cam, px, &g->ray[3 * k]) == AR_OK && g->ray[3 * k + 2] >= cos_cap;
    }
  return AR_OK;
}

/* A pixel on the edge of the covered region: split into EDGE_SPLIT^2 quads, those whose centre is
 * covered counted. Returns the solid angle; mean_dir gets the weighted direction (camera frame). */
static double split_pixel(const ar_camera *cam, int x, int y, double cos_cap, double mean_dir[3]) {
  enum { N = EDGE_SPLIT + 1 };
  double rays[N][N][3];
  bool ok[N][N];
  for (int j = 0; j < N; j++)
    for (int i = 0; i < N; i++) {
      double px[2] = {x - 0.5 + (double)i / EDGE_SPLIT, y - 0.5 + (double)j / EDGE_SPLIT};
      ok[j][i] = ar_camera_unproject(cam, px, rays[j][i]) == AR_OK;
    }
  double total = 0;
  mean_dir[0] = mean_dir[1] = mean_dir[2] = 0;
  for (int j = 0; j < EDGE_SPLIT; j++)
    for (int i = 0; i < EDGE_SPLIT; i++) {
      if (!ok[j][i] || !ok[j][i + 1] || !ok[j + 1][i] || !ok[j + 1][i + 1]) continue;
      double px[2] = {x - 0.5 + (i + 0.5) / EDGE_SPLIT, y - 0.5 + (j + 0.5) / EDGE_SPLIT}, c[3];
      if (ar_camera_unproject(cam, px, c) != AR_OK || c[2] < cos_cap) continue;
      double w = quad_solid_angle(rays[j][i], rays[j][i + 1], rays[j + 1][i + 1], rays[j + 1][i]);
      total += w;
      for (int k = 0; k < 3; k++) mean_dir[k] += w * c[k];
    }
  return total;
}

/* Fills every pixel's direction (board frame) and solid angle. */
static void pixel_geometry(ar_probe_map *m, const ar_camera *cam, const ar_pose *T,
                           const corner_grid *g, double cos_cap) {
  for (int y = 0; y < m->height; y++)
    for (int x = 0; x < m->width; x++) {
      size_t k = (size_t)y * g->w + x, p = (size_t)y * m->width + x;
      const double *r00 = &g->ray[3 * k], *r10 = &g->ray[3 * (k + 1)];
      const double *r01 = &g->ray[3 * (k + g->w)], *r11 = &g->ray[3 * (k + g->w + 1)];
      double omega, d[3];
      if (g->ok[k] && g->ok[k + 1] && g->ok[k + g->w] && g->ok[k + g->w + 1]) {
        omega = quad_solid_angle(r00, r10, r11, r01);
        double px[2] = {x, y};
        if (ar_camera_unproject(cam, px, d) != AR_OK) omega = 0;
      } else if (g->ok[k] || g->ok[k + 1] || g->ok[k + g->w] || g->ok[k + g->w + 1]) {
        omega = split_pixel(cam, x, y, cos_cap, d);
      } else {
        omega = 0;
      }
      double n = omega > 0 ? sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) : 0;
      double b[3] = {0, 0, 1};
      if (n > 0) {
        for (int i = 0; i < 3; i++) d[i] /= n;
        ar_pose_rotate(T, d, b);
      }
      m->omega[p] = (float)(n > 0 ? omega : 0);
      for (int i = 0; i < 3; i++) m->dir[3 * p + i] = (float)b[i];
      m->coverage += n > 0 ? omega : 0;
    }
}

/* Cells: solid angle, mean direction, basis; and the SH of the unseen directions. */
static void cell_geometry(ar_probe_map *m) {
  double basis[AR_SH_MAX_COEFFS];
  memset(m->unseen, 0, sizeof m->unseen);
  m->unseen[0] = sqrt(4 * M_PI); /* the integral of Y_00 = 1 / sqrt(4 pi) over the sphere */
  for (int cy = 0; cy < m->cells_y; cy++)
    for (int cx = 0; cx < m->cells_x; cx++) {
      double sum = 0, d[3] = {0};
      for (int y = cy * m->cell; y < (cy + 1) * m->cell && y < m->height; y++)
        for (int x = cx * m->cell; x < (cx + 1) * m->cell && x < m->width; x++) {
          size_t p = (size_t)y * m->width + x;
          sum += m->omega[p];
          for (int i = 0; i < 3; i++) d[i] += m->omega[p] * m->dir[3 * p + i];
        }
      size_t c = (size_t)cy * m->cells_x + cx;
      m->cell_omega[c] = sum;
      double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (n > 0)
        for (int i = 0; i < 3; i++) d[i] /= n;
      else
        d[2] = 1;
      ar_sh_eval(m->max_order, d, basis);
      for (int i = 0; i < m->n_basis; i++) {
        m->basis[c * m->n_basis + i] = (float)basis[i];
        m->unseen[i] -= basis[i] * sum;
      }
    }
}

int ar_probe_map_create(ar_probe_map **out, const ar_probe_map_desc *desc) {
  *out = NULL;
  if (!desc || !desc->camera || ar_camera_validate(desc->camera)) return AR_EINVAL;
  const ar_camera *cam = desc->camera;
  int cell = desc->cell ? desc->cell : 8, order = desc->max_order ? desc->max_order : 2;
  if (cell < 1 || cell > 64 || order < 0 || order > AR_SH_MAX_ORDER) return AR_EINVAL;
  double cap = desc->max_theta > 0 ? desc->max_theta
                                   : (cam->model == AR_CAMERA_FISHEYE && cam->max_theta > 0 ? cam->max_theta : 0.55 * M_PI);
  ar_pose identity;
  ar_pose_identity(&identity);
  ar_probe_map *m = calloc(1, sizeof *m);
  if (!m) return AR_ENOMEM;
  m->width = cam->width, m->height = cam->height, m->cell = cell, m->max_order = order;
  m->cells_x = (cam->width + cell - 1) / cell, m->cells_y = (cam->height + cell - 1) / cell;
  m->n_basis = ar_sh_count(order);
  size_t pixels = (size_t)m->width * m->height, cells = (size_t)m->cells_x * m->cells_y;
  m->dir = malloc(pixels * 3 * sizeof *m->dir);
  m->omega = malloc(pixels * sizeof *m->omega);
  m->basis = malloc(cells * (size_t)m->n_basis * sizeof *m->basis);
  m->cell_omega = malloc(cells * sizeof *m->cell_omega);
  m->cell_sum = malloc(cells * sizeof *m->cell_sum);
  m->cell_seen = malloc(cells * sizeof *m->cell_seen);
  m->row_begin = malloc((size_t)m->height * sizeof *m->row_begin);
  m->row_end = malloc((size_t)m->height * sizeof *m->row_end);
  corner_grid g = {0};
  int rc = m->dir && m->omega && m->basis && m->cell_omega && m->cell_sum && m->cell_seen && m->row_begin && m->row_end ? corners_create(&g, cam, cos(cap)) : AR_ENOMEM;
  if (!rc) {
    pixel_geometry(m, cam, desc->T_board_probe ? desc->T_board_probe : &identity, &g, cos(cap));
    cell_geometry(m);
    for (int y = 0; y < m->height; y++) {
      const float *om = &m->omega[(size_t)y * m->width];
      int b = 0, e = m->width;
      while (b < e && !(om[b] > 0)) b++;
      while (e > b && !(om[e - 1] > 0)) e--;
      m->row_begin[y] = b, m->row_end[y] = e;
    }
  }
  free(g.ray);
  free(g.ok);
  if (rc) {
    ar_probe_map_destroy(m);
    return rc;
  }
  *out = m;
  return AR_OK;
}

void ar_probe_map_destroy(ar_probe_map *m) {
  if (!m) return;
  free(m->dir);
  free(m->omega);
  free(m->basis);
  free(m->cell_omega);
  free(m->cell_sum);
  free(m->cell_seen);
  free(m->row_begin);
  free(m->row_end);
  free(m);
}

double ar_probe_map_coverage(const ar_probe_map *m) { return m->coverage; }

double ar_probe_map_pixel(const ar_probe_map *m, int x, int y, float dir[3]) {
  size_t p = (size_t)y * m->width + x;
  for (int i = 0; i < 3; i++) dir[i] = m->dir[3 * p + i];
  return m->omega[p];
}

void ar_probe_map_arrays(const ar_probe_map *m, const float **dirs, const float **omegas) {
  *dirs = m->dir;
  *omegas = m->omega;
}

/* Sums omega * radiance per cell, a cell's run of pixels in a row at a time (no division per
 * pixel); unusable pixels add nothing and are counted. */
static long accumulate_cells(ar_probe_map *m, const ar_image *radiance, double *cell_weight) {
  long bad = 0;
  size_t cells = (size_t)m->cells_x * m->cells_y;
  memset(m->cell_sum, 0, cells * sizeof *m->cell_sum);
  memset(cell_weight, 0, cells * sizeof *cell_weight);
  for (int y = 0; y < m->height; y++) {
    const float *row = ar_image_at(radiance, 0, y);
    const float *om = &m->omega[(size_t)y * m->width];
    size_t first = (size_t)(y / m->cell) * m->cells_x;
    int begin = m->row_begin[y], end = m->row_end[y];
    for (int cx = begin / m->cell; cx * m->cell < end; cx++) {
      int x0 = cx * m->cell > begin ? cx * m->cell : begin;
      int x1 = (cx + 1) * m->cell < end ? (cx + 1) * m->cell : end;
      float r = 0, g = 0, b = 0, w = 0;
      for (int x = x0; x < x1; x++) {
        if (!(om[x] > 0)) continue;
        const float *px = row + 3 * x;
        if (!(px[0] >= 0 && px[0] <= FLT_MAX && px[1] >= 0 && px[1] <= FLT_MAX && px[2] >= 0 && px[2] <= FLT_MAX)) {
          bad++; /* NaN fails every comparison; Inf fails the upper one */
          continue;
        }
        r += om[x] * px[0], g += om[x] * px[1], b += om[x] * px[2], w += om[x];
      }
      if (w == 0) continue;
      double *sum = m->cell_sum[first + cx];
      sum[0] += r, sum[1] += g, sum[2] += b;
      cell_weight[first + cx] += w;
    }
  }
  return bad;
}

int ar_probe_project(ar_probe_map *m, const ar_image *radiance, int order, const ar_sh_fill *fill,
                     ar_sh *out, long *skipped) {
  memset(out, 0, sizeof *out);
  if (skipped) *skipped = 0;
  if (!m || !radiance || radiance->format != AR_PIX_RGBF || radiance->width != m->width ||
      radiance->height != m->height || order < 0 || order > m->max_order)
    return AR_EINVAL;
  out->order = order;
  long bad = accumulate_cells(m, radiance, m->cell_seen);
  if (skipped) *skipped = bad;
  int n = ar_sh_count(order);
  size_t cells = (size_t)m->cells_x * m->cells_y;
  /* A skipped pixel adds nothing: spreading its cell's mean over it would multiply a sun that
   * shares the cell. */
  for (size_t c = 0; c < cells; c++) {
    if (m->cell_seen[c] <= 0) continue;
    const float *b = &m->basis[c * m->n_basis];
    for (int i = 0; i < n; i++)
      for (int k = 0; k < 3; k++) out->c[i][k] += b[i] * m->cell_sum[c][k];
  }
  if (!fill || fill->kind == AR_FILL_NONE) return AR_OK;
  double L[3];
  if (fill->kind == AR_FILL_CONSTANT) {
    memcpy(L, fill->radiance, sizeof L);
  } else {
    static const double up[3] = {0, 0, 1};
    double E[3];
    ar_sh_irradiance_any(out, up, E);
    for (int k = 0; k < 3; k++) L[k] = fill->albedo[k] / M_PI * fmax(0, E[k]);
  }
  ar_probe_map_add_fill(m, L, out);
  return AR_OK;
}

void ar_probe_map_add_fill(const ar_probe_map *m, const double radiance[3], ar_sh *sh) {
  for (int i = 0; i < ar_sh_count(sh->order) && i < m->n_basis; i++)
    for (int k = 0; k < 3; k++) sh->c[i][k] += m->unseen[i] * radiance[k];
}

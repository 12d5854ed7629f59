/* The differential compositor (Debevec 1998, the paper's section 3.4): the rendered difference of
 * the proxies with and without the virtual objects added to the camera's own linearised frame, the
 * objects themselves over it, through the lens's distortion and the camera's response. */
#include "arrender.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct ar_lens_warp {
  int width, height;   /* the camera's image */
  bool identity;
  float *map;          /* 2 per camera pixel: where it lies in the render camera's image (NaN: not drawn) */
};

static bool has_distortion(const ar_camera *c) {
  for (int i = 0; i < 8; i++)
    if (c->dist[i] != 0) return true;
  return c->model == AR_CAMERA_FISHEYE;
}

/* The normalised image-plane point (x/z, y/z) of camera pixel (u, v); false beyond 63 degrees of the
 * axis (a pinhole view cannot hold a fisheye's whole field). */
static bool plane_point(const ar_camera *c, double u, double v, double out[2]) {
  double px[2] = {u, v}, ray[3];
  if (ar_camera_unproject(c, px, ray) || !(ray[2] > 0.45 * sqrt(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2])))
    return false;
  out[0] = ray[0] / ray[2], out[1] = ray[1] / ray[2];
  return true;
}

int ar_lens_warp_create(ar_lens_warp **out, const ar_camera *c, ar_camera *render) {
  *out = NULL;
  if (ar_camera_validate(c)) return AR_EINVAL;
  ar_lens_warp *w = calloc(1, sizeof *w);
  if (!w) return AR_ENOMEM;
  w->width = c->width, w->height = c->height;
  *render = *c;
  render->model = AR_CAMERA_PINHOLE;
  memset(render->dist, 0, sizeof render->dist);
  if (!has_distortion(c)) {
    w->identity = true;
    *out = w;
    return AR_OK;
  }
  /* the image's border (its outer pixel edges), undistorted, bounds the view (barrel and pincushion alike) */
  double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
  for (int i = 0; i < 2 * (c->width + c->height); i++) {
    bool along_x = i < 2 * c->width;
    int k = along_x ? i / 2 : (i - 2 * c->width) / 2, far = i % 2;
    double u = along_x ? k : far ? c->width - 0.5 : -0.5, v = along_x ? (far ? c->height - 0.5 : -0.5) : k, p[2];
    if (!plane_point(c, u, v, p)) continue;
    for (int j = 0; j < 2; j++) lo[j] = fmin(lo[j], p[j]), hi[j] = fmax(hi[j], p[j]);
  }
  double f[2] = {c->fx, c->fy}, centre[2] = {c->cx, c->cy}, side[2] = {c->width, c->height};
  int size[2];
  for (int k = 0; k < 2; k++) {
    double a = fmax(lo[k] * f[k], -centre[k] - side[k] / 2), b = fmin(hi[k] * f[k], side[k] * 1.5 - centre[k]);
    if (!(b > a)) a = -centre[k], b = side[k] - centre[k];
    size[k] = (int)ceil(b - a) + 2;
    centre[k] = -a + 1;
  }
  render->width = size[0], render->height = size[1], render->cx = centre[0], render->cy = centre[1];
  w->map = malloc(sizeof(float) * 2 * (size_t)c->width * (size_t)c->height);
  if (!w->map) return free(w), AR_ENOMEM;
  for (int y = 0; y < c->height; y++)
    for (int x = 0; x < c->width; x++) {
      float *m = w->map + 2 * ((size_t)y * c->width + x);
      double p[2];
      m[0] = m[1] = NAN;
      if (!plane_point(c, x, y, p)) continue;
      double u = render->fx * p[0] + render->cx, v = render->fy * p[1] + render->cy;
      if (u >= 0 && v >= 0 && u <= render->width - 1 && v <= render->height - 1) m[0] = (float)u, m[1] = (float)v;
    }
  *out = w;
  return AR_OK;
}

void ar_lens_warp_destroy(ar_lens_warp *w) {
  if (!w) return;
  free(w->map);
  free(w);
}

bool ar_lens_warp_is_identity(const ar_lens_warp *w) { return w->identity; }

bool ar_lens_warp_lookup(const ar_lens_warp *w, int x, int y, float uv[2]) {
  if (x < 0 || y < 0 || x >= w->width || y >= w->height) return false;
  if (w->identity) return uv[0] = (float)x, uv[1] = (float)y, true;
  const float *m = w->map + 2 * ((size_t)y * w->width + x);
  uv[0] = m[0], uv[1] = m[1];
  return m[0] >= 0;
}

void ar_lens_warp_region(const ar_lens_warp *w, const int rr[4], int cr[4]) {
  if (w->identity) {
    memcpy(cr, rr, 4 * sizeof *cr);
    return;
  }
  int x0 = w->width, y0 = w->height, x1 = -1, y1 = -1;
  for (int y = 0; y < w->height; y += 2)
    for (int x = 0; x < w->width; x += 2) {
      const float *m = w->map + 2 * ((size_t)y * w->width + x);
      if (!(m[0] >= rr[0] - 2 && m[0] <= rr[0] + rr[2] + 2 && m[1] >= rr[1] - 2 && m[1] <= rr[1] + rr[3] + 2)) continue;
      x0 = x < x0 ? x : x0, y0 = y < y0 ? y : y0, x1 = x > x1 ? x : x1, y1 = y > y1 ? y : y1;
    }
  if (x1 < 0) {
    memset(cr, 0, 4 * sizeof *cr);
    return;
  }
  /* the sampling step and the lens's stretch: two pixels more on each side */
  x0 = x0 > 2 ? x0 - 2 : 0, y0 = y0 > 2 ? y0 - 2 : 0;
  x1 = x1 + 3 < w->width ? x1 + 3 : w->width, y1 = y1 + 3 < w->height ? y1 + 3 : w->height;
  cr[0] = x0, cr[1] = y0, cr[2] = x1 - x0, cr[3] = y1 - y0;
}

/* >>the camera's response ------------------------------------------------------------------------ */

int ar_camera_tone_init(ar_camera_tone *t, const double (*exposure)[256], double seconds) {
  return ar_camera_tone_init_rgb(t, exposure, (const double[3]){seconds, seconds, seconds});
}

int ar_camera_tone_init_rgb(ar_camera_tone *t, const double (*exposure)[256], const double seconds[3]) {
  for (int c = 0; c < 3; c++)
    if (!(seconds[c] > 0) || !isfinite(seconds[c])) return AR_EINVAL;
  for (int c = 0; c < 3; c++) {
    for (int z = 0; z < 256; z++) {
      if (!isfinite(exposure[c][z]) || exposure[c][z] < 0 || (z > 0 && exposure[c][z] < exposure[c][z - 1])) return AR_EINVAL;
      t->linear[c][z] = (float)(exposure[c][z] / seconds[c]);
    }
    for (int z = 0; z < 255; z++) t->threshold[c][z] = 0.5f * (t->linear[c][z] + t->linear[c][z + 1]);
  }
  return AR_OK;
}

uint8_t ar_camera_tone_encode(const ar_camera_tone *t, int c, float radiance) {
  int lo = 0, hi = 255; /* the number of thresholds <= radiance, by bisection */
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (t->threshold[c][mid] <= radiance) lo = mid + 1;
    else hi = mid;
  }
  return (uint8_t)lo;
}

/* >>compositing ---------------------------------------------------------------------------------- */

/* Bilinear sample of an RGBAF image at (u, v) (inside it). */
static void sample(const ar_image *img, float u, float v, float out[4]) {
  int x0 = (int)u, y0 = (int)v;
  int x1 = x0 + 1 < img->width ? x0 + 1 : x0, y1 = y0 + 1 < img->height ? y0 + 1 : y0;
  float a = u - x0, b = v - y0;
  const float *p00 = ar_image_at(img, x0, y0), *p10 = ar_image_at(img, x1, y0);
  const float *p01 = ar_image_at(img, x0, y1), *p11 = ar_image_at(img, x1, y1);
  for (int k = 0; k < 4; k++)
    out[k] = (1 - b) * ((1 - a) * p00[k] + a * p10[k]) + b * ((1 - a) * p01[k] + a * p11[k]);
}

/* The render's with, without and mask at camera pixel (x, y); false where nothing was drawn. */
static bool render_at(const ar_lens_warp *w, const ar_render_output *r, int x, int y, float with[4], float without[4],
                      float mask[4]) {
  if (w->identity) {
    memcpy(mask, ar_image_at(&r->mask, x, y), sizeof(float) * 4);
    if (mask[3] <= 0) return false;
    memcpy(with, ar_image_at(&r->with, x, y), sizeof(float) * 4);
    memcpy(without, ar_image_at(&r->without, x, y), sizeof(float) * 4);
    return true;
  }
  const float *m = w->map + 2 * ((size_t)y * w->width + x);
  if (!(m[0] >= 0)) return false;
  sample(&r->mask, m[0], m[1], mask);
  if (mask[3] <= 0) return false;
  sample(&r->with, m[0], m[1], with);
  sample(&r->without, m[0], m[1], without);
  return true;
}

int ar_composite(const ar_lens_warp *w, const ar_render_output *r, const ar_image *frame, const ar_camera_tone *tone,
                 const int region[4], ar_differential mode, ar_image *out, ar_composite_stats *stats) {
  ar_composite_stats st = {0};
  if (!w || !r || !frame || frame->format != AR_PIX_RGB8 || !out || out->format != AR_PIX_RGB8 ||
      frame->width != w->width || frame->height != w->height || out->width != w->width || out->height != w->height ||
      !r->with.data || !r->without.data || !r->mask.data)
    return AR_EINVAL;
  int x0 = 0, y0 = 0, x1 = w->width, y1 = w->height;
  if (region && region[2] > 0 && region[3] > 0) {
    x0 = region[0] > 0 ? region[0] : 0, y0 = region[1] > 0 ? region[1] : 0;
    x1 = region[0] + region[2] < x1 ? region[0] + region[2] : x1, y1 = region[1] + region[3] < y1 ? region[1] + region[3] : y1;
  }
  if (out->data != frame->data)
    for (int y = 0; y < frame->height; y++) memcpy(ar_image_at(out, 0, y), ar_image_at(frame, 0, y), 3 * (size_t)frame->width);
  long pixels = 0, changed_pixels = 0, clamped = 0, not_finite = 0; /* rows on every core, sums reduced */
#pragma omp parallel for schedule(static) reduction(+ : pixels, changed_pixels, clamped, not_finite)
  for (int y = y0; y < y1; y++)
    for (int x = x0; x < x1; x++) {
      float with[4], without[4], mask[4];
      pixels++;
      if (!render_at(w, r, x, y, with, without, mask)) continue;
      const uint8_t *z = ar_image_at(frame, x, y);
      uint8_t *o = ar_image_at(out, x, y);
      float m = fminf(fmaxf(mask[0], 0), 1);
      bool changed = false;
      for (int c = 0; c < 3; c++) {
        if (m == 0 && with[c] == without[c]) continue; /* nothing of the objects here: the camera's byte */
        float orig = tone->linear[c][z[c]], f = with[c] + (1 - m) * (orig - without[c]);
        if (mode == AR_DIFFERENTIAL_RATIO && m == 0 && without[c] > 0 && isfinite(with[c] / without[c]))
          f = orig * (with[c] / without[c]); /* the proxy's albedo per pixel, from the frame */
        if (!isfinite(f)) {
          not_finite++;
          continue;
        }
        if (f < 0) f = 0, clamped++;
        o[c] = ar_camera_tone_encode(tone, c, f);
        changed |= o[c] != z[c];
      }
      changed_pixels += changed;
    }
  st = (ar_composite_stats){.pixels = pixels, .changed = changed_pixels, .clamped = clamped, .not_finite = not_finite};
  if (stats) *stats = st;
  return AR_OK;
}

/* >>the influence region ------------------------------------------------------------------------- */

static void grow(double box[4], const double px[2]) {
  box[0] = fmin(box[0], px[0]), box[1] = fmin(box[1], px[1]);
  box[2] = fmax(box[2], px[0]), box[3] = fmax(box[3], px[1]);
}

/* The bounds of the proxies' vertices that the objects' occlusion darkens by more than 0.2 % (their
 * baked AO: half the least visible change); false when there are none. */
static bool occluded_bounds(const ar_render_scene *s, double b[6]) {
  for (int k = 0; k < 3; k++) b[k] = INFINITY, b[3 + k] = -INFINITY;
  bool any = false;
  for (int i = 0; i < s->n_proxies; i++) {
    const ar_mesh *m = s->proxies[i].mesh;
    for (int v = 0; m->ao && v < m->n_vertices; v++) {
      if (m->ao[v] > 0.998f) continue;
      for (int k = 0; k < 3; k++) b[k] = fmin(b[k], m->positions[3 * v + k]), b[3 + k] = fmax(b[3 + k], m->positions[3 * v + k]);
      any = true;
    }
  }
  return any;
}

/* Grows box by the image of the rectangle x0..x1 x y0..y1 at height z (of bounds): the part in front
 * of the camera (clipped at 1 cm), its edges sampled so that the lens's curvature is followed. False
 * when a sample cannot be projected. */
static bool grow_by_rectangle(const double b[6], const ar_camera *cam, const ar_pose *T, double box[4]) {
  double corners[4][3] = {{b[0], b[1], b[2]}, {b[3], b[1], b[2]}, {b[3], b[4], b[2]}, {b[0], b[4], b[2]}}, poly[8][3];
  int n = 0;
  for (int i = 0; i < 4; i++) { /* Sutherland-Hodgman against the plane z_cam = 0.01 */
    double p[3], q[3];
    ar_pose_apply(T, corners[i], p);
    ar_pose_apply(T, corners[(i + 1) % 4], q);
    bool pin = p[2] >= 0.01, qin = q[2] >= 0.01;
    if (pin) memcpy(poly[n++], p, sizeof p);
    if (pin != qin) {
      double t = (0.01 - p[2]) / (q[2] - p[2]);
      for (int k = 0; k < 3; k++) poly[n][k] = p[k] + t * (q[k] - p[k]);
      n++;
    }
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < 16; k++) {
      const double *p = poly[i], *q = poly[(i + 1) % n];
      double t = k / 16.0, r[3] = {p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])}, px[2];
      if (ar_camera_project(cam, r, px)) return false;
      grow(box, px);
    }
  return true;
}

bool ar_influence_region(const ar_render_scene *s, const ar_render_lighting *l, const ar_camera *cam,
                         const ar_pose *T, int region[4]) {
  double b[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < s->n_objects; i++) {
    double m[6];
    ar_mesh_bounds(s->objects[i].mesh, m);
    for (int k = 0; k < 3; k++) b[k] = fmin(b[k], m[k]), b[3 + k] = fmax(b[3 + k], m[3 + k]);
  }
  region[0] = region[1] = 0, region[2] = cam->width, region[3] = cam->height;
  if (s->n_objects == 0) return false;
  /* the points whose hull holds everything the objects change: their box, its shadow down to the table
   * along every shadow-casting light, and the receivers' vertices their occlusion darkens */
  double pts[8 * (2 + AR_RENDER_MAX_LIGHTS)][3];
  int n = 0;
  for (int c = 0; c < 8; c++) {
    double p[3] = {b[(c & 1) ? 3 : 0], b[(c & 2) ? 4 : 1], b[(c & 4) ? 5 : 2]};
    memcpy(pts[n++], p, sizeof p);
    for (int i = 0; i < l->n_lights; i++) {
      if (!l->lights[i].casts_shadow || p[2] <= 0) continue;
      double d[3];
      ar_render_light_direction(l, i, p, d); /* a positioned light's rays: through the corner */
      double s_len = p[2] / fmax(d[2], 0.05); /* grazing lights: the shadow clipped 20 heights out */
      double r[3] = {p[0] - d[0] * s_len, p[1] - d[1] * s_len, 0};
      memcpy(pts[n++], r, sizeof r);
    }
  }
  ar_camera pin = *cam; /* the undistorted view: its projection holds for every point in front */
  pin.model = AR_CAMERA_PINHOLE;
  memset(pin.dist, 0, sizeof pin.dist);
  double box[4] = {INFINITY, INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < n; i++) {
    double q[3], px[2];
    ar_pose_apply(T, pts[i], q);
    if (q[2] <= 1e-3 || ar_camera_project(&pin, q, px)) return true; /* behind the camera: all of it */
    grow(box, px);
  }
  double occluded[6];
  if (occluded_bounds(s, occluded) && !grow_by_rectangle(occluded, &pin, T, box)) return true;
  int x0 = (int)floor(box[0]) - 2, y0 = (int)floor(box[1]) - 2, x1 = (int)ceil(box[2]) + 3, y1 = (int)ceil(box[3]) + 3;
  x0 = x0 < 0 ? 0 : x0, y0 = y0 < 0 ? 0 : y0, x1 = x1 > cam->width ? cam->width : x1, y1 = y1 > cam->height ? cam->height : y1;
  if (x1 <= x0 || y1 <= y0) {
    region[2] = region[3] = 0;
    return false;
  }
  region[0] = x0, region[1] = y0, region[2] = x1 - x0, region[3] = y1 - y0;
  return true;
}

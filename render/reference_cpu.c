/* The GL renderer's shading model evaluated per pixel in C, with Embree for what the camera sees and
 * for shadow rays: the check of the GL code (tests compare the two). */
#include "arrender.h"
#include "embree_mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct ref_scene {
  RTCDevice dev;
  RTCScene with, without, casters, phantoms; /* phantoms: the proxies that cast, for the virtual objects */
  const ar_render_object *by_id_with[64], *by_id_without[64];
  int n_objects;
  const ar_render_scene *scene;
  float eps;
} ref_scene;

static int build(ref_scene *r, const ar_render_scene *s) {
  if (s->n_objects + s->n_proxies > 64) return AR_ERANGE;
  r->dev = rtcNewDevice(NULL);
  if (!r->dev) return AR_ENOMEM;
  r->with = rtcNewScene(r->dev), r->without = rtcNewScene(r->dev), r->casters = rtcNewScene(r->dev);
  r->phantoms = rtcNewScene(r->dev);
  double extent = 0;
  for (int i = 0; i < s->n_objects; i++) {
    ar_embree_attach_mesh(r->dev, r->with, s->objects[i].mesh);
    ar_embree_attach_mesh(r->dev, r->casters, s->objects[i].mesh);
    r->by_id_with[i] = &s->objects[i];
  }
  for (int i = 0; i < s->n_proxies; i++) {
    ar_embree_attach_mesh(r->dev, r->with, s->proxies[i].mesh);
    ar_embree_attach_mesh(r->dev, r->without, s->proxies[i].mesh);
    if (s->proxies[i].casts_shadow) ar_embree_attach_mesh(r->dev, r->phantoms, s->proxies[i].mesh);
    r->by_id_with[s->n_objects + i] = &s->proxies[i];
    r->by_id_without[i] = &s->proxies[i];
  }
  for (int i = 0; i < s->n_objects + s->n_proxies; i++) {
    double b[6];
    ar_mesh_bounds(i < s->n_objects ? s->objects[i].mesh : s->proxies[i - s->n_objects].mesh, b);
    for (int k = 0; k < 6; k++) extent = fmax(extent, fabs(b[k]));
  }
  r->n_objects = s->n_objects;
  r->scene = s;
  r->eps = (float)fmax(1e-6, 1e-5 * extent);
  rtcCommitScene(r->with), rtcCommitScene(r->without), rtcCommitScene(r->casters), rtcCommitScene(r->phantoms);
  return AR_OK;
}

static void release(ref_scene *r) {
  if (r->with) rtcReleaseScene(r->with);
  if (r->without) rtcReleaseScene(r->without);
  if (r->casters) rtcReleaseScene(r->casters);
  if (r->phantoms) rtcReleaseScene(r->phantoms);
  if (r->dev) rtcReleaseDevice(r->dev);
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void normalise(double *v) {
  double len = sqrt(dot3(v, v));
  for (int k = 0; k < 3; k++) v[k] /= len;
}

/* sum over l of band[l] L_lm Y_lm(d), per channel. */
static void sh_filtered(const ar_sh *sh, int order, const double *band, const double d[3], double out[3]) {
  double y[AR_SH_MAX_COEFFS];
  ar_sh_eval(order, d, y);
  out[0] = out[1] = out[2] = 0;
  for (int l = 0; l <= order; l++)
    for (int m = -l; m <= l; m++)
      for (int c = 0; c < 3; c++) out[c] += band[l] * sh->c[l * (l + 1) + m][c] * y[l * (l + 1) + m];
}

/* A direction within the cone of half-angle alpha about unit d, from (u, v) in the unit square
 * (uniform in solid angle). */
static void cone_direction(const double d[3], double alpha, double u, double v, double out[3]) {
  double t[3], b[3], helper[3] = {fabs(d[2]) < 0.9 ? 0 : 1, 0, fabs(d[2]) < 0.9 ? 1 : 0};
  t[0] = helper[1] * d[2] - helper[2] * d[1], t[1] = helper[2] * d[0] - helper[0] * d[2], t[2] = helper[0] * d[1] - helper[1] * d[0];
  normalise(t);
  b[0] = d[1] * t[2] - d[2] * t[1], b[1] = d[2] * t[0] - d[0] * t[2], b[2] = d[0] * t[1] - d[1] * t[0];
  double c = 1 - u * (1 - cos(alpha)), s = sqrt(fmax(0, 1 - c * c)), phi = 2 * M_PI * v;
  for (int k = 0; k < 3; k++) out[k] = c * d[k] + s * (cos(phi) * t[k] + sin(phi) * b[k]);
}

static bool occluded_in(RTCScene scene, const double p[3], const double dir[3]) {
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  struct RTCRay ray = {.org_x = (float)p[0], .org_y = (float)p[1], .org_z = (float)p[2],
                       .dir_x = (float)dir[0], .dir_y = (float)dir[1], .dir_z = (float)dir[2],
                       .tnear = 0, .tfar = INFINITY, .mask = 0xFFFFFFFFu};
  rtcOccluded1(scene, &ctx, &ray);
  return ray.tfar < 0;
}

/* A shadow ray: the virtual objects block it; for a point on a virtual object the solid real objects too
 * (a real surface has their real shadow already). */
static bool occluded(const ref_scene *r, const double p[3], const double dir[3], bool on_virtual) {
  return occluded_in(r->casters, p, dir) || (on_virtual && occluded_in(r->phantoms, p, dir));
}

typedef struct shade_in {
  const ar_render_lighting *l;
  const ar_render_options *o;
  int order;
  double diffuse_band[AR_SH_MAX_ORDER + 1];
  bool with;
} shade_in;

/* The diffuse irradiance from the ambient SH: through the transfer tr (bands 0..2; the bands above x
 * AO) when there is one and the model takes it, else SH x AO (mesh.vert and mesh.frag). */
static void ambient_irradiance(const ref_scene *r, const shade_in *in, const ar_render_object *o, bool is_virtual,
                               const double n[3], double ao, const double *tr, double e[3]) {
  const ar_material *m = &o->material;
  bool transfer = tr && in->o->diffuse != AR_DIFFUSE_AO;
  double band[AR_SH_MAX_ORDER + 1];
  memcpy(band, in->diffuse_band, sizeof band);
  if (transfer) band[0] = band[1] = band[2] = 0;
  sh_filtered(&in->l->sh, in->order, band, n, e);
  if (!transfer) {
    for (int c = 0; c < 3; c++) e[c] = fmax(e[c], 0) * (in->o->ao_multibounce ? ar_ao_multibounce(ao, m->diffuse[c]) : ao);
    return;
  }
  double albedo[3];
  ar_render_bounce_albedo(r->scene, o, is_virtual, in->o->diffuse, albedo);
  int low = in->order < 2 ? ar_sh_count(in->order) : AR_TRANSFER_COEFFS;
  for (int c = 0; c < 3; c++) {
    double t = 0;
    for (int i = 0; i < low; i++) t += in->l->sh.c[i][c] * (tr[i] + albedo[c] / M_PI * tr[AR_TRANSFER_COEFFS + i]);
    e[c] = fmax(t + e[c] * ao, 0);
  }
}

/* The radiance leaving point p of object o toward the camera at eye: mesh.frag's model. tr: the
 * transfer at p (NULL: none). */
static void shade(const ref_scene *r, const shade_in *in, const ar_render_object *o, bool is_virtual, const double p[3],
                  double n[3], double ao, const double *tr, const double eye[3], double out[3]) {
  double v[3] = {eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]};
  normalise(v);
  if (dot3(n, v) < 0)
    for (int k = 0; k < 3; k++) n[k] = -n[k];
  bool use_ao = in->o->ambient_occlusion && (is_virtual || in->with);
  ao = use_ao ? fmin(fmax(ao, 0), 1) : 1;
  double e[3], spec[3] = {0, 0, 0};
  const ar_material *m = &o->material;
  ambient_irradiance(r, in, o, is_virtual, n, ao, use_ao ? tr : NULL, e);
  if (in->o->specular && m->specular > 0) {
    double rr[3], s[3], vn = dot3(v, n);
    ar_specular_source src;
    ar_specular_source_for(in->l, in->order, m->exponent, &src);
    for (int k = 0; k < 3; k++) rr[k] = 2 * vn * n[k] - v[k];
    if (src.glossy) {
      double a[3], b[3];
      ar_cubemap_sample(ar_glossy_level(in->l->glossy, src.lo, NULL), rr, a);
      ar_cubemap_sample(ar_glossy_level(in->l->glossy, src.hi, NULL), rr, b);
      for (int c = 0; c < 3; c++) s[c] = (1 - src.mix) * a[c] + src.mix * b[c];
    } else {
      sh_filtered(&in->l->sh, in->order, src.band, rr, s);
    }
    double cos_r = fmin(fmax(dot3(n, rr), 0), 1);
    for (int c = 0; c < 3; c++) spec[c] = m->specular * (m->exponent + 2) / (m->exponent + 1) * fmax(s[c], 0) * cos_r * ao;
  }
  for (int i = 0; i < in->l->n_lights; i++) {
    double d[3];
    ar_render_light_direction(in->l, i, p, d);
    double cos_i = dot3(n, d), falloff = ar_render_light_falloff(in->l, i, p);
    if (cos_i <= 0) continue;
    double vis = 1;
    if (in->with && in->o->shadows != AR_SHADOW_NONE && in->l->lights[i].casts_shadow && r->n_objects > 0) {
      double q[3] = {p[0] + r->eps * n[0], p[1] + r->eps * n[1], p[2] + r->eps * n[2]};
      int rays = in->o->reference_light_rays, side = (int)ceil(sqrt(rays > 1 ? rays : 1));
      if (rays <= 1) vis = occluded(r, q, d, is_virtual) ? 0 : 1;
      else {
        double alpha = sqrt(in->l->lights[i].solid_angle / M_PI), open = 0; /* stratified over the disc */
        for (int k = 0; k < side * side; k++) {
          double dir[3];
          cone_direction(d, alpha, ((k % side) + 0.5) / side, ((k / side) + 0.5) / side, dir);
          open += !occluded(r, q, dir, is_virtual);
        }
        vis = open / (side * side);
      }
    }
    double f[3];
    ar_material spec_only = *m;
    spec_only.diffuse[0] = spec_only.diffuse[1] = spec_only.diffuse[2] = 0;
    if (in->o->specular) ar_phong_eval(&spec_only, n, d, v, f);
    else f[0] = f[1] = f[2] = 0;
    for (int c = 0; c < 3; c++) {
      double el = in->l->lights[i].irradiance[c] * vis * falloff;
      e[c] += el * cos_i;
      spec[c] += f[c] * el;
    }
  }
  for (int c = 0; c < 3; c++) out[c] = m->diffuse[c] / M_PI * e[c] + spec[c];
}

/* One camera ray: radiance (rgb), coverage of anything (a), of virtual objects and of proxies. */
static void trace(const ref_scene *r, const shade_in *in, const double eye[3], const double dir[3], double out[6]) {
  memset(out, 0, sizeof(double) * 6);
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  struct RTCRayHit rh = {.ray = {.org_x = (float)eye[0], .org_y = (float)eye[1], .org_z = (float)eye[2],
                                 .dir_x = (float)dir[0], .dir_y = (float)dir[1], .dir_z = (float)dir[2],
                                 .tnear = 0, .tfar = INFINITY, .mask = 0xFFFFFFFFu},
                         .hit = {.geomID = RTC_INVALID_GEOMETRY_ID}};
  rtcIntersect1(in->with ? r->with : r->without, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
  const ar_render_object *o = in->with ? r->by_id_with[rh.hit.geomID] : r->by_id_without[rh.hit.geomID];
  bool is_virtual = in->with && (int)rh.hit.geomID < r->n_objects;
  const ar_mesh *m = o->mesh;
  const uint32_t *t = &m->indices[3 * rh.hit.primID];
  double w[3] = {1 - rh.hit.u - rh.hit.v, rh.hit.u, rh.hit.v}, n[3] = {0, 0, 0}, p[3], ao = 0;
  double tr[AR_TRANSFER_FLOATS] = {0};
  for (int c = 0; c < 3; c++) {
    for (int k = 0; k < 3; k++) n[k] += w[c] * m->normals[3 * t[c] + k];
    ao += w[c] * (m->ao ? m->ao[t[c]] : 1);
    for (int i = 0; m->transfer && i < AR_TRANSFER_FLOATS; i++) tr[i] += w[c] * m->transfer[AR_TRANSFER_FLOATS * t[c] + i];
  }
  normalise(n);
  for (int k = 0; k < 3; k++) p[k] = eye[k] + rh.ray.tfar * dir[k];
  if (m->grid_nx > 0) ao = ar_mesh_grid_ao(m, p[0], p[1]); /* as the renderer samples it */
  if (m->grid_nx > 0) ar_mesh_grid_transfer(m, p[0], p[1], tr);
  shade(r, in, o, is_virtual, p, n, ao, m->transfer ? tr : NULL, eye, out);
  out[3] = 1, out[4] = is_virtual, out[5] = !is_virtual;
}

static int alloc_output(ar_render_output *out, int w, int h) {
  ar_image *imgs[3] = {&out->with, &out->without, &out->mask};
  for (int i = 0; i < 3; i++) {
    ar_image_free(imgs[i]);
    int rc = ar_image_alloc(imgs[i], AR_PIX_RGBAF, w, h);
    if (rc) return rc;
  }
  return AR_OK;
}

int ar_render_reference(const ar_render_scene *s, const ar_render_lighting *l, const ar_camera *cam,
                        const ar_pose *T_cam_board, const ar_render_options *opt, int supersample,
                        ar_render_output *out) {
  if (supersample < 1 || supersample > 16 || ar_render_lighting_validate(l) || !ar_pose_is_valid(T_cam_board, 1e-6) ||
      ar_camera_validate(cam))
    return AR_EINVAL;
  ar_render_options o = *opt;
  if (!o.sh_order) o.sh_order = AR_SH_ORDER_DEFAULT;
  ref_scene r = {0};
  int rc = build(&r, s);
  if (!rc) rc = alloc_output(out, cam->width, cam->height);
  if (rc) {
    release(&r);
    return rc;
  }
  ar_pose board_from_cam;
  ar_pose_inverse(&board_from_cam, T_cam_board);
  shade_in in[2] = {{.l = l, .o = &o, .with = true}, {.l = l, .o = &o, .with = false}};
  for (int k = 0; k < 2; k++) {
    in[k].order = o.sh_order < l->sh.order ? o.sh_order : l->sh.order;
    for (int b = 0; b <= in[k].order; b++) in[k].diffuse_band[b] = ar_sh_cosine_band(b);
  }
#pragma omp parallel for schedule(dynamic, 4)
  for (int y = 0; y < cam->height; y++)
    for (int x = 0; x < cam->width; x++) {
      double acc[2][6] = {{0}};
      for (int sy = 0; sy < supersample; sy++)
        for (int sx = 0; sx < supersample; sx++) {
          double u = x - 0.5 + (sx + 0.5) / supersample, v = y - 0.5 + (sy + 0.5) / supersample;
          double d_cam[3] = {(u - cam->cx) / cam->fx, (v - cam->cy) / cam->fy, 1}, d[3];
          ar_pose_rotate(&board_from_cam, d_cam, d);
          normalise(d);
          for (int k = 0; k < 2; k++) {
            double one[6];
            trace(&r, &in[k], board_from_cam.t, d, one);
            for (int c = 0; c < 6; c++) acc[k][c] += one[c];
          }
        }
      double n = supersample * supersample;
      float *w = ar_image_at(&out->with, x, y), *wo = ar_image_at(&out->without, x, y), *mk = ar_image_at(&out->mask, x, y);
      for (int c = 0; c < 4; c++) w[c] = (float)(acc[0][c] / n), wo[c] = (float)(acc[1][c] / n);
      mk[0] = (float)(acc[0][4] / n), mk[1] = (float)(acc[0][5] / n), mk[2] = 0, mk[3] = (float)(acc[0][3] / n);
    }
  release(&r);
  return AR_OK;
}

/* Dynamic ambient occlusion on the GPU after Sattler et al. 2004: depth maps of the occluders from
 * K directions over the sphere, then per receiver vertex the cosine-weighted share of the directions
 * that see it (render/shaders/ao_gather.comp), in batches of BATCH maps. */
#include "arrender.h"
#include "gl_program.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BATCH 16 /* maps per compute dispatch: the shader's BATCH */

struct ar_ao_gpu {
  GLuint depth_program, gather_program;
  GLuint fbo, maps;
  int map_size;
};

int ar_ao_gpu_create(ar_ao_gpu **out) {
  *out = NULL;
  ar_ao_gpu *g = calloc(1, sizeof *g);
  if (!g) return AR_ENOMEM;
  g->depth_program = ar_gl_program("shadow.vert", ar_shader_shadow_vert, "shadow.frag", ar_shader_shadow_frag);
  g->gather_program = ar_gl_compute_program("ao_gather.comp", ar_shader_ao_gather_comp);
  glGenFramebuffers(1, &g->fbo);
  if (!g->depth_program || !g->gather_program) {
    ar_ao_gpu_destroy(g);
    return AR_EFORMAT;
  }
  *out = g;
  return ar_gl_check("ar_ao_gpu_create");
}

void ar_ao_gpu_destroy(ar_ao_gpu *g) {
  if (!g) return;
  glDeleteProgram(g->depth_program);
  glDeleteProgram(g->gather_program);
  glDeleteFramebuffers(1, &g->fbo);
  if (g->maps) glDeleteTextures(1, &g->maps);
  free(g);
}

static void make_maps(ar_ao_gpu *g, int size) {
  if (g->map_size == size) return;
  if (g->maps) glDeleteTextures(1, &g->maps);
  glGenTextures(1, &g->maps);
  glBindTexture(GL_TEXTURE_2D_ARRAY, g->maps);
  glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_DEPTH_COMPONENT32F, size, size, BATCH);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  g->map_size = size;
}

/* Direction k of n on a Fibonacci lattice: equal areas of the sphere, no pole clustering. */
static void fibonacci_direction(int k, int n, double d[3]) {
  double z = 1 - (2 * k + 1.0) / n, r = sqrt(fmax(0, 1 - z * z)), phi = k * M_PI * (3 - sqrt(5.0));
  d[0] = r * cos(phi), d[1] = r * sin(phi), d[2] = z;
}

/* The orthographic view along -d of the sphere (centre c, radius rho) to [-1, 1]^3, row-major: x y
 * on the map, depth -1 on the side d points to. */
static void map_from_board(const double d[3], const double c[3], double rho, float out[16]) {
  double u[3], v[3], a[3] = {fabs(d[0]) < 0.9 ? 1 : 0, fabs(d[0]) < 0.9 ? 0 : 1, 0};
  u[0] = a[1] * d[2] - a[2] * d[1], u[1] = a[2] * d[0] - a[0] * d[2], u[2] = a[0] * d[1] - a[1] * d[0];
  double len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
  for (int i = 0; i < 3; i++) u[i] /= len;
  v[0] = d[1] * u[2] - d[2] * u[1], v[1] = d[2] * u[0] - d[0] * u[2], v[2] = d[0] * u[1] - d[1] * u[0];
  const double *rows[3] = {u, v, d};
  double sign[3] = {1, 1, -1};
  for (int r = 0; r < 3; r++) {
    double dot = 0;
    for (int i = 0; i < 3; i++) out[4 * r + i] = (float)(sign[r] * rows[r][i] / rho), dot += rows[r][i] * c[i];
    out[4 * r + 3] = (float)(-sign[r] * dot / rho);
  }
  out[12] = out[13] = out[14] = 0, out[15] = 1;
}

/* The occluders' bounding sphere (the box's centre and half diagonal). */
static void bounding_sphere(const ar_mesh *const *occ, int n, double c[3], double *rho) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int i = 0; i < n; i++) {
    double b[6];
    ar_mesh_bounds(occ[i], b);
    for (int k = 0; k < 3; k++) lo[k] = fmin(lo[k], b[k]), hi[k] = fmax(hi[k], b[3 + k]);
  }
  double r2 = 0;
  for (int k = 0; k < 3; k++) c[k] = 0.5 * (lo[k] + hi[k]), r2 += 0.25 * (hi[k] - lo[k]) * (hi[k] - lo[k]);
  *rho = fmax(sqrt(r2), 1e-6) * 1.01; /* a margin: no caster on the map's edge */
}

/* Where each receiver vertex is looked up: moved towards the mean centroid of its triangles by up
 * to `step` (half the way at most), so that a vertex on an edge or a corner (a box's, where walls
 * meet) is looked up on its own faces, not on the silhouette that the walls' maps show. As
 * ar_ao_bake moves its rays' origins. */
static float *lookup_points(const ar_mesh *m, double step) {
  size_t nv = (size_t)m->n_vertices;
  float *p = malloc(sizeof(float) * 3 * nv);
  double *sum = calloc(4 * nv, sizeof(double));
  if (!p || !sum) {
    free(p), free(sum);
    return NULL;
  }
  for (int t = 0; t < m->n_triangles; t++) {
    double c[3] = {0, 0, 0};
    for (int j = 0; j < 3; j++)
      for (int k = 0; k < 3; k++) c[k] += m->positions[3 * m->indices[3 * t + j] + k] / 3.0;
    for (int j = 0; j < 3; j++) {
      double *s = &sum[4 * m->indices[3 * t + j]];
      s[0] += c[0], s[1] += c[1], s[2] += c[2], s[3] += 1;
    }
  }
  for (size_t v = 0; v < nv; v++) {
    const float *x = &m->positions[3 * v];
    double d[3] = {0, 0, 0}, len = 0;
    for (int k = 0; sum[4 * v + 3] > 0 && k < 3; k++) d[k] = sum[4 * v + k] / sum[4 * v + 3] - x[k], len += d[k] * d[k];
    len = sqrt(len);
    double move = len > 0 ? fmin(step, 0.5 * len) / len : 0;
    for (int k = 0; k < 3; k++) p[3 * v + k] = (float)(x[k] + move * d[k]);
  }
  free(sum);
  return p;
}

static GLuint buffer(GLenum target, const void *data, size_t bytes) {
  GLuint b;
  glGenBuffers(1, &b);
  glBindBuffer(target, b);
  glBufferData(target, (GLsizeiptr)bytes, data, GL_STATIC_DRAW);
  return b;
}

/* Draws the occluders' depth into layer `layer` seen through M. */
static void depth_layer(ar_ao_gpu *g, int layer, const float M[16], const ar_mesh *const *occ, int n,
                        const GLuint *vbo, const GLuint *ebo) {
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, g->maps, 0, layer);
  glClear(GL_DEPTH_BUFFER_BIT);
  glUniformMatrix4fv(glGetUniformLocation(g->depth_program, "light_from_board"), 1, GL_TRUE, M);
  for (int i = 0; i < n; i++) {
    glBindBuffer(GL_ARRAY_BUFFER, vbo[i]);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, NULL);
    glEnableVertexAttribArray(0);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ebo[i]);
    glDrawElements(GL_TRIANGLES, 3 * occ[i]->n_triangles, GL_UNSIGNED_INT, NULL);
  }
}

int ar_ao_gpu_compute(ar_ao_gpu *g, ar_mesh *receiver, const ar_mesh *const *occluders, int n_occluders,
                      const ar_ao_gpu_options *opt, double *ms) {
  int64_t t0 = ar_now_ns();
  int K = opt && opt->directions ? opt->directions : 128, S = opt && opt->map_size ? opt->map_size : 512;
  double max_distance = opt ? opt->max_distance : 0;
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (!receiver || receiver->n_vertices < 1 || n_occluders < 0 || n_occluders > 64 || (n_occluders && !occluders) ||
      K < 1 || K > 65536 || S < 16 || S > max_size || !(max_distance >= 0) || !isfinite(max_distance))
    return AR_EINVAL;
  if (!receiver->ao && !(receiver->ao = malloc(sizeof(float) * (size_t)receiver->n_vertices))) return AR_ENOMEM;
  const size_t nv = (size_t)receiver->n_vertices;
  double c[3], rho;
  bounding_sphere(occluders, n_occluders, c, &rho);
  float texel_world = (float)(2 * rho / S), depth_range = (float)(2 * rho);
  float *sums = calloc(2 * nv, sizeof(float)), *points = lookup_points(receiver, 2 * texel_world);
  if (!sums || !points) {
    free(sums), free(points);
    return AR_ENOMEM;
  }
  GLuint vbo[64] = {0}, ebo[64] = {0}, vao, ssbo[3];
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  for (int i = 0; i < n_occluders; i++) {
    vbo[i] = buffer(GL_ARRAY_BUFFER, occluders[i]->positions, sizeof(float) * 3 * (size_t)occluders[i]->n_vertices);
    ebo[i] = buffer(GL_ELEMENT_ARRAY_BUFFER, occluders[i]->indices, sizeof(uint32_t) * 3 * (size_t)occluders[i]->n_triangles);
  }
  ssbo[0] = buffer(GL_SHADER_STORAGE_BUFFER, points, sizeof(float) * 3 * nv);
  free(points);
  ssbo[1] = buffer(GL_SHADER_STORAGE_BUFFER, receiver->normals, sizeof(float) * 3 * nv);
  ssbo[2] = buffer(GL_SHADER_STORAGE_BUFFER, sums, sizeof(float) * 2 * nv);
  for (int i = 0; i < 3; i++) glBindBufferBase(GL_SHADER_STORAGE_BUFFER, (GLuint)i, ssbo[i]);
  make_maps(g, S);
  glUseProgram(g->gather_program);
  glUniform1i(glGetUniformLocation(g->gather_program, "n_vertices"), (GLint)nv);
  glUniform1f(glGetUniformLocation(g->gather_program, "texel_world"), texel_world);
  glUniform1f(glGetUniformLocation(g->gather_program, "depth_range"), depth_range);
  glUniform1f(glGetUniformLocation(g->gather_program, "max_distance"), (float)max_distance);
  glUniform1i(glGetUniformLocation(g->gather_program, "depth_maps"), 0);
  glBindFramebuffer(GL_FRAMEBUFFER, g->fbo);
  glDrawBuffer(GL_NONE);
  glViewport(0, 0, S, S);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.5f, 4.0f);
  for (int first = 0; first < K; first += BATCH) {
    int n = K - first < BATCH ? K - first : BATCH;
    float M[BATCH][16], dir[BATCH][3];
    glUseProgram(g->depth_program);
    for (int j = 0; j < n; j++) {
      double d[3];
      fibonacci_direction(first + j, K, d);
      for (int k = 0; k < 3; k++) dir[j][k] = (float)d[k];
      map_from_board(d, c, rho, M[j]);
      depth_layer(g, j, M[j], occluders, n_occluders, vbo, ebo);
    }
    glUseProgram(g->gather_program);
    glUniform1i(glGetUniformLocation(g->gather_program, "n_in_batch"), n);
    glUniformMatrix4fv(glGetUniformLocation(g->gather_program, "map_from_board"), n, GL_TRUE, &M[0][0]);
    glUniform3fv(glGetUniformLocation(g->gather_program, "direction"), n, &dir[0][0]);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D_ARRAY, g->maps);
    glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
    glDispatchCompute((GLuint)((nv + 63) / 64), 1, 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_FRAMEBUFFER_BARRIER_BIT);
  }
  glDisable(GL_POLYGON_OFFSET_FILL);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  glBindBuffer(GL_SHADER_STORAGE_BUFFER, ssbo[2]);
  glGetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, (GLsizeiptr)(sizeof(float) * 2 * nv), sums);
  for (size_t v = 0; v < nv; v++) receiver->ao[v] = sums[2 * v + 1] > 0 ? sums[2 * v] / sums[2 * v + 1] : 1.0f;
  receiver->revision++;
  glDeleteBuffers(3, ssbo);
  glDeleteBuffers(n_occluders, vbo);
  glDeleteBuffers(n_occluders, ebo);
  glBindVertexArray(0);
  glDeleteVertexArrays(1, &vao);
  free(sums);
  if (ms) *ms = (ar_now_ns() - t0) / 1e6;
  return ar_gl_check("ar_ao_gpu_compute");
}

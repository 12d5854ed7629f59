/* The GL renderer: shadow maps of the virtual objects per light, then the two passes of differential
 * rendering (with and without the virtual objects) into multisampled float targets, resolved and
 * read back. Draws on the caller's current context. */
#include "arrender.h"
#include "gl_program.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MESH_CACHE 16
#define FILTER_BAKED 4                  /* the mesh program's shadow filter: the board-space bake's */
#define MESH_VARIANTS 40                /* programs kept: by filter, specular, phantoms, per vertex */
#define POINTS_WIDTH 1024               /* the per-vertex bake: vertex i in cell (i % w, i / w) */
#define BAKE_TEXEL_M 0.0005             /* the bake's cell: half a millimetre (a pixel's footprint is ~1) */
#define BAKE_MAX_CELLS 2048             /* per side; a longer shadow gets coarser cells */

/* A light's shadow map. shadow_from_board takes a board point to (u w, v w, depth, w): the map's
 * u, v in [0, 1] after the division by w, its depth in [0, 1] linear in metres (not divided); w = 1
 * for an orthographic map, the distance along the axis for a perspective one. texel_m and radius_uv
 * are per metre of w (so per texel and per metre of depth difference where w = 1). */
typedef struct light_view {
  double shadow_from_board[16];
  double clip_from_board[16];   /* to its clip space, for the depth pass */
  double texel_m, depth_m, radius_uv;
  bool perspective;
} light_view;

typedef struct gl_mesh {
  const ar_mesh *mesh;      /* the key: the mesh, its arrays and counts as uploaded */
  const float *positions, *ao, *transfer;
  int n_vertices, n_triangles;
  uint32_t revision;
  GLuint vao, buffers[4], ebo; /* positions, normals, AO, transfer */
  GLuint ao_texture;        /* grid planes: the AO as a texture, the plane as one quad */
  GLuint transfer_texture;  /* grid planes with a transfer: 5 RGBA layers of its 18 floats */
  GLuint visibility_texture; /* the lights' visibility per vertex (object_shadows_per_vertex) */
  uint64_t visibility_key;  /* the shadow key it was baked with */
  int draw_count;           /* indices drawn */
  GLuint lobe_texture;      /* grid planes: the ambient lobe at (C + 1)^2 points, C = AR_PLANE_LOBE_CELLS
                             * (plane_specular_per_vertex), RGB */
  bool cull_back;           /* a closed solid (ar_mesh_is_closed_solid): its back faces culled */
} gl_mesh;

struct ar_renderer {
  int width, height, msaa;
  GLuint mesh_program, shadow_program; /* mesh_program: the variant in use */
  GLuint lobe_program;                /* takes a grid plane's ambient lobe at its points (LOBE_MODE 1) */
  GLuint shadow_linear_program;       /* perspective maps: linear depth written */
  struct { int key; GLuint program; } mesh_variants[MESH_VARIANTS]; /* compiled when first used */
  int n_variants, next_variant;
  GLuint bake_variants[FILTER_BAKED][2]; /* by shadow filter and phantoms: the visibility per light */
  GLuint msaa_fbo, msaa_color[3], msaa_depth; /* radiance (L_with), mask, L_without */
  GLuint resolve_fbo[3], resolve_color[3];
  GLuint shadow_fbo, shadow_maps;
  int shadow_size;
  /* The shadow maps are drawn again only when what they show changed (the key: the lights, the casters,
   * the filter), or the lights moved beyond the caller's shadow_hold (their structure the same); a grid
   * plane's visibility is baked in board space once the maps served two draws. */
  uint64_t shadow_key, shadow_structure;
  bool shadow_key_set;
  int shadow_key_frames;          /* draws in a row with these maps */
  struct { double dir[3], position[3], solid_angle; } drawn_lights[AR_RENDER_MAX_LIGHTS]; /* the maps' */
  light_view views[AR_RENDER_MAX_LIGHTS];
  GLuint bake_fbo, bake_texture, points_fbo;
  int bake_size[2];
  const ar_mesh *baked_plane;     /* the grid plane the bake is for (NULL: none valid) */
  double baked_extent[4];
  GLuint glossy_maps[AR_GLOSSY_MAX_LEVELS]; /* the lighting's glossy levels as cube maps */
  const ar_glossy *glossy;                  /* the key: what was uploaded, and its generation */
  unsigned glossy_generation;
  gl_mesh meshes[MESH_CACHE];
  int n_meshes, next_evict;
  float *pixels;                 /* width x height x 4, the readback */
  float sh_norm[AR_SH_MAX_COEFFS];
};

/* >>small matrices (row-major 4x4 doubles; GL takes them transposed) ---------------------------- */

static void mat4_mul(const double *a, const double *b, double *out) {
  double r[16];
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) {
      double s = 0;
      for (int k = 0; k < 4; k++) s += a[4 * i + k] * b[4 * k + j];
      r[4 * i + j] = s;
    }
  memcpy(out, r, sizeof r);
}

static void uniform_mat4(GLuint p, const char *name, const double *m) {
  float f[16];
  for (int i = 0; i < 16; i++) f[i] = (float)m[i];
  glUniformMatrix4fv(glGetUniformLocation(p, name), 1, GL_TRUE, f);
}

static void pose_mat4(const ar_pose *T, double *m) {
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) m[4 * i + j] = T->R[3 * i + j];
    m[4 * i + 3] = T->t[i];
  }
  m[12] = m[13] = m[14] = 0, m[15] = 1;
}

/* OpenCV's pinhole (x right, y down, z forward; pixel centres at integers) to GL clip space: image
 * row 0 at the top of NDC, depth near..far to -1..1. */
static void camera_projection(const ar_camera *c, double near, double far, double *P) {
  double W = c->width, H = c->height;
  double m[16] = {2 * c->fx / W, 0, 2 * (c->cx + 0.5) / W - 1, 0,
                  0, -2 * c->fy / H, 1 - 2 * (c->cy + 0.5) / H, 0,
                  0, 0, (far + near) / (far - near), -2 * far * near / (far - near),
                  0, 0, 1, 0};
  memcpy(P, m, sizeof m);
}

/* src with head after its #version line (malloc'd; NULL when out of memory). */
static char *with_head(const char *src, const char *head) {
  const char *nl = strchr(src, '\n');
  size_t first = nl ? (size_t)(nl - src) + 1 : 0, n = strlen(src) + strlen(head) + 1;
  char *text = malloc(n);
  if (!text) return NULL;
  memcpy(text, src, first);
  memcpy(text + first, head, strlen(head));
  memcpy(text + first + strlen(head), src + first, strlen(src) - first + 1);
  return text;
}

/* lobe: the ambient lobe per pixel (0), taken at a grid plane's points (1: LOBE_BAKE) or read from them
 * (2: LOBE_FROM_POINTS). */
enum { LOBE_PER_PIXEL, LOBE_BAKE, LOBE_FROM_POINTS };

/* The mesh program with its switches compiled in (SHADOW_FILTER, USE_SPECULAR, PHANTOM_SHADOWS,
 * PER_VERTEX, BAKE_VISIBILITY, LOBE_MODE after the #version line of both stages; #line keeps the
 * driver's line numbers those of the files). As uniforms they cost llvmpipe the whole PCSS body even
 * where it is switched off: it runs every branch under a mask. */
static GLuint program_variant(GLuint *p, int filter, bool specular, bool phantoms, bool per_vertex, bool bake, int lobe) {
  if (*p) return *p;
  char head[260];
  snprintf(head, sizeof head,
           "#define SHADOW_FILTER %d\n#define USE_SPECULAR %d\n#define PHANTOM_SHADOWS %d\n#define PER_VERTEX %d\n"
           "#define BAKE_VISIBILITY %d\n#define LOBE_MODE %d\n#define LOBE_CELLS %d\n#line 2\n",
           filter, specular ? 1 : 0, phantoms ? 1 : 0, per_vertex ? 1 : 0, bake ? 1 : 0, lobe, AR_PLANE_LOBE_CELLS);
  char *vert = with_head(ar_shader_mesh_vert, head), *frag = with_head(ar_shader_mesh_frag, head);
  if (vert && frag) *p = ar_gl_program("mesh.vert", vert, "mesh.frag", frag);
  free(vert), free(frag);
  return *p;
}

/* per_vertex: the lights' visibility from the mesh's vertices (object_shadows_per_vertex; the phantoms'
 * baked in, so not with phantoms); lobe_from_points: a grid plane's ambient lobe from its lobe texture
 * (plane_specular_per_vertex). */
static GLuint mesh_variant(ar_renderer *r, int filter, bool specular, bool phantoms, bool per_vertex,
                           bool lobe_from_points) {
  int key = (lobe_from_points ? 64 : 0) | (per_vertex ? 32 : 0) | filter << 2 | (specular ? 2 : 0) | (phantoms ? 1 : 0);
  for (int i = 0; i < r->n_variants; i++)
    if (r->mesh_variants[i].key == key) return r->mesh_variants[i].program;
  GLuint p = 0;
  if (!program_variant(&p, filter, specular, phantoms, per_vertex, false, lobe_from_points ? LOBE_FROM_POINTS : LOBE_PER_PIXEL))
    return 0;
  int slot = r->n_variants < MESH_VARIANTS ? r->n_variants++ : r->next_variant++ % MESH_VARIANTS;
  if (r->mesh_variants[slot].program) glDeleteProgram(r->mesh_variants[slot].program); /* GL defers it if in use */
  r->mesh_variants[slot].key = key, r->mesh_variants[slot].program = p;
  return p;
}

/* The program that bakes visibility with shadow filter `filter` (1..3), the phantoms' shadows too. */
static GLuint bake_variant(ar_renderer *r, int filter, bool phantoms) {
  return program_variant(&r->bake_variants[filter][phantoms], filter, false, phantoms, false, true, LOBE_PER_PIXEL);
}

/* >>creation ------------------------------------------------------------------------------------ */

/* K_lm of the real basis (x sqrt 2 for m != 0), R&H's normalisation, at index l(l+1)+m. */
static void sh_normalisation(float *k) {
  for (int l = 0; l <= AR_SH_MAX_ORDER; l++)
    for (int m = -l; m <= l; m++) {
      int am = abs(m);
      double ratio = 1;
      for (int i = l - am + 1; i <= l + am; i++) ratio /= i;
      double K = sqrt((2 * l + 1) / (4 * M_PI) * ratio);
      k[l * (l + 1) + m] = (float)(m == 0 ? K : sqrt(2.0) * K);
    }
}

static GLuint msaa_buffer(int samples, GLenum format, int w, int h) {
  GLuint rb;
  glGenRenderbuffers(1, &rb);
  glBindRenderbuffer(GL_RENDERBUFFER, rb);
  if (samples > 1) glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, format, w, h);
  else glRenderbufferStorage(GL_RENDERBUFFER, format, w, h);
  return rb;
}

static int make_targets(ar_renderer *r) {
  glGenFramebuffers(1, &r->msaa_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, r->msaa_fbo);
  for (int i = 0; i < 3; i++) {
    r->msaa_color[i] = msaa_buffer(r->msaa, GL_RGBA32F, r->width, r->height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0 + i, GL_RENDERBUFFER, r->msaa_color[i]);
  }
  r->msaa_depth = msaa_buffer(r->msaa, GL_DEPTH_COMPONENT32F, r->width, r->height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, r->msaa_depth);
  GLenum draw[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  glDrawBuffers(3, draw);
  bool ok = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  glGenFramebuffers(3, r->resolve_fbo);
  for (int i = 0; i < 3; i++) {
    glBindFramebuffer(GL_FRAMEBUFFER, r->resolve_fbo[i]);
    r->resolve_color[i] = msaa_buffer(1, GL_RGBA32F, r->width, r->height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, r->resolve_color[i]);
    ok &= glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (!ok) ar_log(AR_LOG_ERROR, "GL: %dx%d float targets with %d samples are not supported by %s", r->width,
                  r->height, r->msaa, ar_gl_describe());
  return ok ? AR_OK : AR_ENODEV;
}

static int make_shadow_maps(ar_renderer *r, int size) {
  if (r->shadow_size == size) return AR_OK;
  if (r->shadow_maps) glDeleteTextures(1, &r->shadow_maps);
  if (!r->shadow_fbo) glGenFramebuffers(1, &r->shadow_fbo);
  glGenTextures(1, &r->shadow_maps);
  glBindTexture(GL_TEXTURE_2D_ARRAY, r->shadow_maps);
  /* layers 0..MAX-1: the virtual casters per light; MAX..2 MAX-1: the phantoms, for the virtual objects */
  glTexStorage3D(GL_TEXTURE_2D_ARRAY, 1, GL_DEPTH_COMPONENT32F, size, size, 2 * AR_RENDER_MAX_LIGHTS);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  r->shadow_size = size;
  return ar_gl_check("shadow maps");
}

int ar_renderer_create(ar_renderer **out, const ar_renderer_desc *desc) {
  *out = NULL;
  int msaa = desc->msaa ? desc->msaa : 4;
  if (desc->width < 1 || desc->height < 1 || desc->width > 16384 || desc->height > 16384 || msaa < 1 || msaa > 16)
    return AR_EINVAL;
  GLint max_samples = 1;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  if (msaa > max_samples) {
    ar_log(AR_LOG_ERROR, "render: %d MSAA samples asked, %s offers at most %d", msaa, ar_gl_describe(), max_samples);
    return AR_EINVAL;
  }
  ar_renderer *r = calloc(1, sizeof *r);
  if (!r) return AR_ENOMEM;
  ar_gl_debug_output();
  r->width = desc->width, r->height = desc->height, r->msaa = msaa;
  r->pixels = malloc(sizeof(float) * 4 * (size_t)r->width * (size_t)r->height);
  sh_normalisation(r->sh_norm);
  r->mesh_program = mesh_variant(r, AR_SHADOW_PCSS, true, false, false, false); /* the most used, and a compile check */
  r->shadow_program = ar_gl_program("shadow.vert", ar_shader_shadow_vert, "shadow.frag", ar_shader_shadow_frag);
  r->shadow_linear_program =
      ar_gl_program("shadow.vert", ar_shader_shadow_vert, "shadow_linear.frag", ar_shader_shadow_linear_frag);
  int rc = !r->pixels                                                                      ? AR_ENOMEM
           : (!r->mesh_program || !r->shadow_program || !r->shadow_linear_program) ? AR_EFORMAT
                                                                                    : make_targets(r);
  if (rc) {
    ar_renderer_destroy(r);
    return rc;
  }
  *out = r;
  return ar_gl_check("ar_renderer_create");
}

static void release_mesh(gl_mesh *g) {
  glDeleteVertexArrays(1, &g->vao);
  glDeleteBuffers(4, g->buffers);
  glDeleteBuffers(1, &g->ebo);
  if (g->ao_texture) glDeleteTextures(1, &g->ao_texture);
  if (g->transfer_texture) glDeleteTextures(1, &g->transfer_texture);
  if (g->visibility_texture) glDeleteTextures(1, &g->visibility_texture);
  if (g->lobe_texture) glDeleteTextures(1, &g->lobe_texture);
  memset(g, 0, sizeof *g);
}

void ar_renderer_destroy(ar_renderer *r) {
  if (!r) return;
  for (int i = 0; i < r->n_meshes; i++) release_mesh(&r->meshes[i]);
  for (int i = 0; i < r->n_variants; i++) glDeleteProgram(r->mesh_variants[i].program);
  for (int f = 0; f < FILTER_BAKED; f++)
    for (int k = 0; k < 2; k++)
      if (r->bake_variants[f][k]) glDeleteProgram(r->bake_variants[f][k]);
  if (r->bake_fbo) glDeleteFramebuffers(1, &r->bake_fbo);
  if (r->points_fbo) glDeleteFramebuffers(1, &r->points_fbo);
  if (r->bake_texture) glDeleteTextures(1, &r->bake_texture);
  glDeleteProgram(r->shadow_program);
  if (r->lobe_program) glDeleteProgram(r->lobe_program);
  glDeleteProgram(r->shadow_linear_program);
  glDeleteFramebuffers(1, &r->msaa_fbo);
  glDeleteFramebuffers(3, r->resolve_fbo);
  glDeleteRenderbuffers(3, r->msaa_color);
  glDeleteRenderbuffers(1, &r->msaa_depth);
  glDeleteRenderbuffers(3, r->resolve_color);
  if (r->shadow_fbo) glDeleteFramebuffers(1, &r->shadow_fbo);
  if (r->shadow_maps) glDeleteTextures(1, &r->shadow_maps);
  glDeleteTextures(AR_GLOSSY_MAX_LEVELS, r->glossy_maps);
  free(r->pixels);
  free(r);
}

/* >>meshes on the GPU (uploaded once, again when the mesh or its AO changes) -------------------- */

/* A grid plane's transfer as a bilinear texture array: layer k holds floats 4k..4k+3 of each vertex's
 * AR_TRANSFER_FLOATS (the last layer's last two are 0). */
static void upload_grid_transfer(gl_mesh *g, const ar_mesh *m, int w, int h) {
  enum { LAYERS = (AR_TRANSFER_FLOATS + 3) / 4 };
  size_t texels = (size_t)w * (size_t)h;
  float *layers = calloc(texels * 4 * LAYERS, sizeof *layers);
  if (!layers) return; /* drawn with SH x AO instead (transfer_texture stays 0) */
  for (size_t v = 0; v < texels; v++)
    for (int i = 0; i < AR_TRANSFER_FLOATS; i++) layers[(size_t)(i / 4) * texels * 4 + 4 * v + i % 4] = m->transfer[AR_TRANSFER_FLOATS * v + i];
  glGenTextures(1, &g->transfer_texture);
  glActiveTexture(GL_TEXTURE2); /* its own unit: unit 0's array target holds the shadow maps */
  glBindTexture(GL_TEXTURE_2D_ARRAY, g->transfer_texture);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA32F, w, h, LAYERS, 0, GL_RGBA, GL_FLOAT, layers);
  free(layers);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glActiveTexture(GL_TEXTURE0);
}

/* A grid plane's vertices: (C + 1)^2 over its extent, C = AR_PLANE_LOBE_CELLS, row by row (the points
 * its ambient lobe is taken at: plane_specular_per_vertex); the plane is drawn as one quad of its corners. */
enum { LOBE_SIDE = AR_PLANE_LOBE_CELLS + 1, LOBE_POINTS = LOBE_SIDE * LOBE_SIDE };

static void grid_vertices(const ar_mesh *m, float *pos, float *nrm) {
  const double *e = m->grid_extent;
  for (int j = 0; j < LOBE_SIDE; j++)
    for (int i = 0; i < LOBE_SIDE; i++) {
      float *p = &pos[3 * (j * LOBE_SIDE + i)], *n = &nrm[3 * (j * LOBE_SIDE + i)];
      p[0] = (float)(i == LOBE_SIDE - 1 ? e[2] : e[0] + (e[2] - e[0]) * i / AR_PLANE_LOBE_CELLS);
      p[1] = (float)(j == LOBE_SIDE - 1 ? e[3] : e[1] + (e[3] - e[1]) * j / AR_PLANE_LOBE_CELLS);
      p[2] = (float)m->grid_z;
      n[0] = n[1] = 0, n[2] = 1;
    }
}

/* A grid plane as two triangles (its points for the lobe with them) and its AO (and transfer) as
 * bilinear textures. */
static void upload_grid(gl_mesh *g, const ar_mesh *m) {
  float *pos = malloc(sizeof(float) * 3 * LOBE_POINTS), *nrm = malloc(sizeof(float) * 3 * LOBE_POINTS);
  const uint32_t c = AR_PLANE_LOBE_CELLS, last = LOBE_POINTS - 1, idx[6] = {0, c, last, 0, last, c * LOBE_SIDE};
  if (!pos || !nrm) { /* drawn as nothing: the plane is not uploaded */
    free(pos), free(nrm);
    return;
  }
  grid_vertices(m, pos, nrm);
  glGenVertexArrays(1, &g->vao);
  glBindVertexArray(g->vao);
  glGenBuffers(4, g->buffers);
  const float *arrays[2] = {pos, nrm};
  for (int i = 0; i < 2; i++) {
    glBindBuffer(GL_ARRAY_BUFFER, g->buffers[i]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(sizeof(float) * 3 * LOBE_POINTS), arrays[i], GL_STATIC_DRAW);
    glVertexAttribPointer((GLuint)i, 3, GL_FLOAT, GL_FALSE, 0, NULL);
    glEnableVertexAttribArray((GLuint)i);
  }
  glGenBuffers(1, &g->ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g->ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, sizeof idx, idx, GL_STATIC_DRAW);
  glBindVertexArray(0);
  free(pos), free(nrm);
  glGenTextures(1, &g->ao_texture);
  glBindTexture(GL_TEXTURE_2D, g->ao_texture);
  int w = m->grid_nx + 1, h = m->grid_ny + 1;
  float *ones = NULL;
  if (!m->ao && (ones = malloc(sizeof(float) * (size_t)w * (size_t)h)))
    for (int i = 0; i < w * h; i++) ones[i] = 1;
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_R32F, w, h, 0, GL_RED, GL_FLOAT, m->ao ? m->ao : ones);
  free(ones);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  g->draw_count = 6;
  if (m->transfer) upload_grid_transfer(g, m, w, h);
}

static void upload(gl_mesh *g, const ar_mesh *m) {
  g->mesh = m, g->positions = m->positions, g->ao = m->ao, g->transfer = m->transfer, g->revision = m->revision;
  g->n_vertices = m->n_vertices, g->n_triangles = m->n_triangles;
  if (m->grid_nx > 0) {
    upload_grid(g, m);
    return;
  }
  g->draw_count = 3 * m->n_triangles;
  g->cull_back = ar_mesh_is_closed_solid(m);
  glGenVertexArrays(1, &g->vao);
  glBindVertexArray(g->vao);
  glGenBuffers(4, g->buffers);
  const float *arrays[2] = {m->positions, m->normals};
  for (int i = 0; i < 2; i++) {
    glBindBuffer(GL_ARRAY_BUFFER, g->buffers[i]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(sizeof(float) * 3 * (size_t)m->n_vertices), arrays[i], GL_STATIC_DRAW);
    glVertexAttribPointer((GLuint)i, 3, GL_FLOAT, GL_FALSE, 0, NULL);
    glEnableVertexAttribArray((GLuint)i);
  }
  if (m->ao) {
    glBindBuffer(GL_ARRAY_BUFFER, g->buffers[2]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(sizeof(float) * (size_t)m->n_vertices), m->ao, GL_STATIC_DRAW);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, 0, NULL);
    glEnableVertexAttribArray(2);
  } else {
    glVertexAttrib1f(2, 1.0f); /* no AO baked: open */
  }
  if (m->transfer) { /* locations 3..8: three of the 18 floats each */
    glBindBuffer(GL_ARRAY_BUFFER, g->buffers[3]);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(sizeof(float) * AR_TRANSFER_FLOATS * (size_t)m->n_vertices), m->transfer,
                 GL_STATIC_DRAW);
    for (int k = 0; k < AR_TRANSFER_FLOATS / 3; k++) {
      glVertexAttribPointer((GLuint)(3 + k), 3, GL_FLOAT, GL_FALSE, sizeof(float) * AR_TRANSFER_FLOATS,
                            (const void *)(sizeof(float) * 3 * (size_t)k));
      glEnableVertexAttribArray((GLuint)(3 + k));
    }
  }
  glGenBuffers(1, &g->ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g->ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)(sizeof(uint32_t) * 3 * (size_t)m->n_triangles), m->indices,
               GL_STATIC_DRAW);
  glBindVertexArray(0);
}

static gl_mesh *gpu_mesh(ar_renderer *r, const ar_mesh *m) {
  gl_mesh *slot = NULL;
  for (int i = 0; i < r->n_meshes && !slot; i++)
    if (r->meshes[i].mesh == m) slot = &r->meshes[i];
  if (slot && slot->positions == m->positions && slot->ao == m->ao && slot->transfer == m->transfer &&
      slot->revision == m->revision &&
      slot->n_vertices == m->n_vertices && slot->n_triangles == m->n_triangles)
    return slot;
  if (!slot) slot = r->n_meshes < MESH_CACHE ? &r->meshes[r->n_meshes++] : &r->meshes[r->next_evict++ % MESH_CACHE];
  if (slot->vao) release_mesh(slot);
  upload(slot, m);
  return slot;
}

/* Draws m with the bound program; shading: the mesh program (its AO uniforms are set). */
static void draw_mesh(ar_renderer *r, const ar_mesh *m, bool shading) {
  const gl_mesh *g = gpu_mesh(r, m);
  if (!g->vao) return; /* out of memory when it was uploaded */
  GLuint p = r->mesh_program;
  if (shading) {
    glUniform1i(glGetUniformLocation(p, "ao_from_texture"), g->ao_texture != 0);
    glUniform1i(glGetUniformLocation(p, "has_transfer"), g->transfer != NULL && (!g->ao_texture || g->transfer_texture));
    glUniform1i(glGetUniformLocation(p, "transfer_from_texture"), g->transfer_texture != 0);
  }
  if (shading && g->transfer_texture) {
    glActiveTexture(GL_TEXTURE2);
    glBindTexture(GL_TEXTURE_2D_ARRAY, g->transfer_texture);
    glActiveTexture(GL_TEXTURE0);
  }
  if (shading && g->ao_texture) {
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, g->ao_texture);
    const double *e = m->grid_extent;
    glUniform4f(glGetUniformLocation(p, "ao_extent"), (float)e[0], (float)e[1], (float)e[2], (float)e[3]);
    glUniform2f(glGetUniformLocation(p, "ao_cells"), (float)m->grid_nx, (float)m->grid_ny);
    glActiveTexture(GL_TEXTURE0);
  }
  glBindVertexArray(g->vao);
  if (!m->ao || g->ao_texture) glVertexAttrib1f(2, 1.0f);
  bool cull = shading && g->cull_back; /* the camera's view of a closed solid: its front faces hide the rest */
  if (cull) glEnable(GL_CULL_FACE);
  glDrawElements(GL_TRIANGLES, g->draw_count, GL_UNSIGNED_INT, NULL);
  if (cull) glDisable(GL_CULL_FACE);
  glBindVertexArray(0);
}

/* >>shadow maps ---------------------------------------------------------------------------------- */

static void bounds_union(const ar_render_object *o, int n, double b[6]) {
  for (int i = 0; i < n; i++) {
    double m[6];
    ar_mesh_bounds(o[i].mesh, m);
    for (int k = 0; k < 3; k++) b[k] = fmin(b[k], m[k]), b[3 + k] = fmax(b[3 + k], m[3 + k]);
  }
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* An orthographic view along the light: x y fitted to the casters (outside them nothing is shadowed)
 * with a margin for the filter, depth over casters and receivers. */
/* x, y completing unit a to a right-handed frame (x, y, a). */
static void map_axes(const double a[3], double x[3], double y[3]) {
  double helper[3] = {fabs(a[2]) < 0.9 ? 0 : 1, 0, fabs(a[2]) < 0.9 ? 1 : 0};
  x[0] = helper[1] * a[2] - helper[2] * a[1], x[1] = helper[2] * a[0] - helper[0] * a[2], x[2] = helper[0] * a[1] - helper[1] * a[0];
  double len = sqrt(dot3(x, x));
  for (int k = 0; k < 3; k++) x[k] /= len;
  y[0] = a[1] * x[2] - a[2] * x[1], y[1] = a[2] * x[0] - a[0] * x[2], y[2] = a[0] * x[1] - a[1] * x[0];
}

static void fit_light(const double dir[3], const double casters[6], const double all[6], double solid_angle,
                      int size, light_view *lv) {
  double x[3], y[3];
  map_axes(dir, x, y);
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int c = 0; c < 16; c++) {
    const double *b = c < 8 ? casters : all;
    double p[3] = {b[(c & 1) ? 3 : 0], b[(c & 2) ? 4 : 1], b[(c & 4) ? 5 : 2]};
    double q[3] = {dot3(p, x), dot3(p, y), dot3(p, dir)};
    for (int k = 0; k < 3; k++) {
      if (k < 2 && c >= 8) continue; /* receivers widen only the depth */
      lo[k] = fmin(lo[k], q[k]), hi[k] = fmax(hi[k], q[k]);
    }
  }
  double alpha = sqrt(fmax(solid_angle, 0) / M_PI), tan_a = tan(fmin(alpha, 1.2));
  double depth = fmax(hi[2] - lo[2], 1e-6);
  double margin = 0.05 * fmax(hi[0] - lo[0], hi[1] - lo[1]) + depth * tan_a;
  double half = 0.5 * fmax(hi[0] - lo[0], hi[1] - lo[1]) + margin;
  double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  double near_c = hi[2] + 1e-3 * depth, far_c = lo[2] - 1e-3 * depth;
  double dz = near_c - far_c;
  /* map coordinates in [0,1]: u = (p.x - cx) / 2half + 0.5, depth01 = (near_c - p.dir) / dz */
  double S[16] = {x[0] / (2 * half), x[1] / (2 * half), x[2] / (2 * half), 0.5 - cx / (2 * half),
                  y[0] / (2 * half), y[1] / (2 * half), y[2] / (2 * half), 0.5 - cy / (2 * half),
                  -dir[0] / dz, -dir[1] / dz, -dir[2] / dz, near_c / dz,
                  0, 0, 0, 1};
  memcpy(lv->shadow_from_board, S, sizeof S);
  double to_clip[16] = {2, 0, 0, -1, 0, 2, 0, -1, 0, 0, 2, -1, 0, 0, 0, 1};
  mat4_mul(to_clip, S, lv->clip_from_board);
  lv->texel_m = 2 * half / size;
  lv->depth_m = dz;
  lv->radius_uv = tan_a / (2 * half);
  lv->perspective = false;
}

/* A perspective map from a light at e: its axis through the casters' centre, its cone just holding
 * their box (and the penumbra's margin), its depth range holding every receiver in front of it. */
static void fit_positioned_light(const double e[3], const double casters[6], const double all[6], double solid_angle,
                                 int size, light_view *lv) {
  double a[3], x[3], y[3], len = 0;
  for (int k = 0; k < 3; k++) a[k] = 0.5 * (casters[k] + casters[3 + k]) - e[k], len += a[k] * a[k];
  len = sqrt(len);
  for (int k = 0; k < 3; k++) a[k] = len > 0 ? a[k] / len : (k == 2 ? -1 : 0);
  map_axes(a, x, y);
  double tan_half = 1e-3, near = INFINITY, far = 0;
  for (int c = 0; c < 16; c++) {
    const double *b = c < 8 ? casters : all;
    double p[3] = {b[(c & 1) ? 3 : 0] - e[0], b[(c & 2) ? 4 : 1] - e[1], b[(c & 4) ? 5 : 2] - e[2]};
    double w = dot3(p, a);
    if (w <= 1e-3) continue; /* behind the light */
    if (c < 8) tan_half = fmax(tan_half, fmax(fabs(dot3(p, x)), fabs(dot3(p, y))) / w);
    near = fmin(near, w), far = fmax(far, w);
  }
  near = fmax(0.01, 0.99 * near), far = fmax(far * 1.01, near + 1e-3);
  double tan_a = tan(fmin(sqrt(fmax(solid_angle, 0) / M_PI), 1.2));
  tan_half = fmin(tan_half * 1.05 + tan_a, 3.0); /* the penumbra's margin; at most 143 degrees across */
  double k = 1 / (2 * tan_half), dz = far - near, ae = dot3(a, e);
  double S[16] = {x[0] * k + 0.5 * a[0], x[1] * k + 0.5 * a[1], x[2] * k + 0.5 * a[2], 0,
                  y[0] * k + 0.5 * a[0], y[1] * k + 0.5 * a[1], y[2] * k + 0.5 * a[2], 0,
                  a[0] / dz, a[1] / dz, a[2] / dz, (-ae - near) / dz,
                  a[0], a[1], a[2], -ae};
  S[3] = -(S[0] * e[0] + S[1] * e[1] + S[2] * e[2]);
  S[7] = -(S[4] * e[0] + S[5] * e[1] + S[6] * e[2]);
  memcpy(lv->shadow_from_board, S, sizeof S);
  /* clip: x, y from u, v (2 u w - w), z the usual perspective depth (for clipping; the depth written
   * is the linear one), w the distance along the axis */
  double A = (far + near) / dz, B = -2 * far * near / dz;
  for (int j = 0; j < 4; j++) {
    lv->clip_from_board[j] = 2 * S[j] - S[12 + j];
    lv->clip_from_board[4 + j] = 2 * S[4 + j] - S[12 + j];
    lv->clip_from_board[8 + j] = A * S[12 + j] + (j == 3 ? B : 0);
    lv->clip_from_board[12 + j] = S[12 + j];
  }
  lv->texel_m = 2 * tan_half / size;
  lv->depth_m = dz;
  lv->radius_uv = tan_a * k;
  lv->perspective = true;
}

static int casting_proxies(const ar_render_scene *s) {
  int n = 0;
  for (int i = 0; i < s->n_proxies; i++) n += s->proxies[i].casts_shadow;
  return n;
}

/* One layer of the map array: cleared, then the casters (objects, or the proxies that cast) drawn. */
static void shadow_layer(ar_renderer *r, int layer, const ar_render_object *casters, int n, bool proxies_only) {
  glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, r->shadow_maps, 0, layer);
  glDrawBuffer(GL_NONE);
  glClear(GL_DEPTH_BUFFER_BIT);
  for (int k = 0; k < n; k++)
    if (!proxies_only || casters[k].casts_shadow) draw_mesh(r, casters[k].mesh, false);
}

/* Per light: the virtual objects' map (layer i) and, when the scene has solid real objects, theirs
 * (layer MAX + i, read for the virtual objects only: the real surfaces have the real shadow already). */
static void render_shadow_maps(ar_renderer *r, const ar_render_scene *s, const ar_render_lighting *l,
                               const ar_render_options *o, light_view *views) {
  double casters[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY}, all[6];
  bounds_union(s->objects, s->n_objects, casters);
  memcpy(all, casters, sizeof all);
  bounds_union(s->proxies, s->n_proxies, all);
  bool phantoms = casting_proxies(s) > 0;
  glUseProgram(r->shadow_program);
  glBindFramebuffer(GL_FRAMEBUFFER, r->shadow_fbo);
  glViewport(0, 0, r->shadow_size, r->shadow_size);
  glEnable(GL_DEPTH_TEST); /* without it GL writes no depth at all */
  glDepthFunc(GL_LESS);
  glDisable(GL_CULL_FACE);
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.5f, 4.0f); /* slope-scaled: steep texels get more */
  for (int i = 0; i < l->n_lights; i++) {
    if (l->lights[i].positioned)
      fit_positioned_light(l->lights[i].position, casters, all, l->lights[i].solid_angle, r->shadow_size, &views[i]);
    else
      fit_light(l->lights[i].dir, casters, all, l->lights[i].solid_angle, r->shadow_size, &views[i]);
    bool cast = l->lights[i].casts_shadow && o->shadows != AR_SHADOW_NONE;
    GLuint prog = views[i].perspective ? r->shadow_linear_program : r->shadow_program;
    glUseProgram(prog);
    uniform_mat4(prog, "light_from_board", views[i].clip_from_board);
    const double *row = &views[i].shadow_from_board[8];
    glUniform4f(glGetUniformLocation(prog, "depth_row"), (float)row[0], (float)row[1], (float)row[2], (float)row[3]);
    shadow_layer(r, i, s->objects, cast ? s->n_objects : 0, false);
    if (phantoms) shadow_layer(r, AR_RENDER_MAX_LIGHTS + i, s->proxies, cast ? s->n_proxies : 0, true);
  }
  glDisable(GL_POLYGON_OFFSET_FILL);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

/* The lighting's glossy levels as cube maps (RGB32F, linear, seamless), uploaded when they changed. */
static void upload_glossy(ar_renderer *r, const ar_glossy *g) {
  if (!g || (g == r->glossy && ar_glossy_generation(g) == r->glossy_generation)) return;
  if (!r->glossy_maps[0]) glGenTextures(AR_GLOSSY_MAX_LEVELS, r->glossy_maps);
  glEnable(GL_TEXTURE_CUBE_MAP_SEAMLESS);
  glActiveTexture(GL_TEXTURE3);
  for (int k = 0; k < ar_glossy_levels(g); k++) {
    const ar_cubemap *c = ar_glossy_level(g, k, NULL);
    glBindTexture(GL_TEXTURE_CUBE_MAP, r->glossy_maps[k]);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    for (int f = 0; f < 6; f++) {
      glPixelStorei(GL_UNPACK_ROW_LENGTH, (GLint)(c->faces[f].stride / (3 * sizeof(float))));
      glTexImage2D(GL_TEXTURE_CUBE_MAP_POSITIVE_X + (GLenum)f, 0, GL_RGB32F, c->size, c->size, 0, GL_RGB, GL_FLOAT,
                   c->faces[f].data);
    }
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_CUBE_MAP, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }
  glActiveTexture(GL_TEXTURE0);
  r->glossy = g, r->glossy_generation = ar_glossy_generation(g);
}

/* >>the table's shadows, baked in the board frame ------------------------------------------------ */

static uint64_t objects_key(uint64_t h, const ar_render_object *o, int n) {
  for (int i = 0; i < n; i++) {
    const ar_mesh *m = o[i].mesh; /* as gpu_mesh keys an upload (the mesh, its arrays, its revision), and
                                   * its bounds */
    const void *ptrs[2] = {m, m->positions};
    int ints[4] = {m->n_vertices, m->n_triangles, (int)m->revision, o[i].casts_shadow};
    double bounds[6];
    ar_mesh_bounds(m, bounds);
    h = ar_fnv1a(ar_fnv1a(ar_fnv1a(h, ptrs, sizeof ptrs), ints, sizeof ints), bounds, sizeof bounds);
  }
  return h;
}

/* A hash of what the shadow maps show but the lights' geometry: the lights' number and kinds, the
 * casters and receivers as uploaded, the filter and the map's size. */
static uint64_t shadow_structure_key(const ar_render_scene *s, const ar_render_lighting *l, const ar_render_options *o) {
  int head[6] = {(int)o->shadows, o->pcf_kernel, o->shadow_map_size, l->n_lights, s->n_objects, s->n_proxies};
  uint64_t h = ar_fnv1a(AR_FNV1A_BASIS, head, sizeof head);
  for (int i = 0; i < l->n_lights; i++) {
    int flags[2] = {l->lights[i].casts_shadow, l->lights[i].positioned};
    h = ar_fnv1a(h, flags, sizeof flags);
  }
  return objects_key(objects_key(h, s->objects, s->n_objects), s->proxies, s->n_proxies);
}

/* The structure's hash with the lights' directions, places and sizes (not their colour): all that the
 * shadow maps and the visibility show. */
static uint64_t shadow_key(uint64_t structure, const ar_render_lighting *l) {
  uint64_t h = structure;
  for (int i = 0; i < l->n_lights; i++) {
    double geometry[7] = {l->lights[i].dir[0], l->lights[i].dir[1], l->lights[i].dir[2], l->lights[i].position[0],
                          l->lights[i].position[1], l->lights[i].position[2], l->lights[i].solid_angle};
    h = ar_fnv1a(h, geometry, sizeof geometry);
  }
  return h;
}

/* Whether every shadow-casting light is within `hold` of the geometry the maps were drawn for: turned
 * by at most hold x its angular diameter, its angular radius within hold of itself, a positioned one
 * not moved. A PCSS penumbra is the light's angular diameter times the caster's height over sin^2 of
 * the elevation, which is also what the turn moves the shadow by, per radian: the shadows then move by
 * at most that fraction of their penumbra (docs/rendering.md). */
static bool lights_within_hold(const ar_renderer *r, const ar_render_lighting *l, double hold) {
  if (!(hold > 0)) return false;
  for (int i = 0; i < l->n_lights; i++) {
    if (!l->lights[i].casts_shadow) continue;
    const double *d0 = r->drawn_lights[i].dir, *d = l->lights[i].dir;
    double radius0 = sqrt(fmax(r->drawn_lights[i].solid_angle, 0) / M_PI);
    double radius = sqrt(fmax(l->lights[i].solid_angle, 0) / M_PI);
    double cross[3] = {d0[1] * d[2] - d0[2] * d[1], d0[2] * d[0] - d0[0] * d[2], d0[0] * d[1] - d0[1] * d[0]};
    double turn = atan2(sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]),
                        d0[0] * d[0] + d0[1] * d[1] + d0[2] * d[2]);
    if (!(radius0 > 0) || !(turn <= hold * 2 * radius0) || !(fabs(radius - radius0) <= hold * radius0)) return false;
    if (l->lights[i].positioned && memcmp(r->drawn_lights[i].position, l->lights[i].position, sizeof(double[3])))
      return false;
  }
  return true;
}

/* The first grid plane among the proxies (the table), or NULL. */
static const ar_mesh *bake_plane_of(const ar_render_scene *s) {
  for (int i = 0; i < s->n_proxies; i++)
    if (s->proxies[i].mesh->grid_nx > 0) return s->proxies[i].mesh;
  return NULL;
}

static void extent_add(double ext[4], double x, double y, double margin) {
  ext[0] = fmin(ext[0], x - margin), ext[1] = fmin(ext[1], y - margin);
  ext[2] = fmax(ext[2], x + margin), ext[3] = fmax(ext[3], y + margin);
}

/* Where on the plane z the casters' shadow from light i can fall: each corner of their box taken
 * along the light's rays to the plane, widened by the penumbra there and by the filter's widest
 * reach (1/16 of the map, mesh.frag). False when the shadow reaches the horizon (light at or below
 * the casters' top). */
static bool light_shadow_extent(const ar_render_lighting *l, int i, const light_view *v, int map_size,
                                const double box[6], double z, double ext[4]) {
  double tan_a = tan(fmin(sqrt(fmax(l->lights[i].solid_angle, 0) / M_PI), 1.2));
  const double *d = l->lights[i].dir, *e = l->lights[i].position;
  bool positioned = l->lights[i].positioned;
  for (int c = 0; c < 8; c++) {
    double p[3] = {box[(c & 1) ? 3 : 0], box[(c & 2) ? 4 : 1], fmax(box[(c & 4) ? 5 : 2], z)}, q[2], reach;
    if (positioned) {
      if (e[2] - p[2] < 1e-3) return false;
      double k = (e[2] - z) / (e[2] - p[2]);
      q[0] = e[0] + (p[0] - e[0]) * k, q[1] = e[1] + (p[1] - e[1]) * k;
      reach = sqrt((q[0] - e[0]) * (q[0] - e[0]) + (q[1] - e[1]) * (q[1] - e[1]) + (z - e[2]) * (z - e[2]));
    } else {
      if (d[2] < 0.02) return false;
      double k = (p[2] - z) / d[2];
      q[0] = p[0] - d[0] * k, q[1] = p[1] - d[1] * k;
      reach = 1;
    }
    double dist = sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + (z - p[2]) * (z - p[2]));
    double filter = v->texel_m * reach * (map_size / 16.0 + 4);
    extent_add(ext, p[0], p[1], filter);
    extent_add(ext, q[0], q[1], dist * tan_a + filter);
  }
  return true;
}

/* The part of the plane that any light's shadow of the virtual objects can reach, clipped to the plane;
 * false when there is none or it is unbounded (then the plane's shadows are filtered per pixel). */
static bool bake_extent(const ar_render_scene *s, const ar_render_lighting *l, const light_view *views, int map_size,
                        const ar_mesh *plane, double ext[4]) {
  double box[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  bounds_union(s->objects, s->n_objects, box);
  ext[0] = ext[1] = INFINITY, ext[2] = ext[3] = -INFINITY;
  for (int i = 0; i < l->n_lights; i++)
    if (l->lights[i].casts_shadow && !light_shadow_extent(l, i, &views[i], map_size, box, plane->grid_z, ext)) return false;
  const double *g = plane->grid_extent;
  ext[0] = fmax(ext[0], g[0]), ext[1] = fmax(ext[1], g[1]), ext[2] = fmin(ext[2], g[2]), ext[3] = fmin(ext[3], g[3]);
  return ext[2] > ext[0] && ext[3] > ext[1];
}

static int bake_cells(double length) {
  double n = ceil(length / BAKE_TEXEL_M);
  return n < 1 ? 1 : n > BAKE_MAX_CELLS ? BAKE_MAX_CELLS : (int)n;
}

/* The bake's RGBA16F target of w x h cells (bilinear, clamped), made or resized. */
static int bake_target(ar_renderer *r, int w, int h) {
  if (!r->bake_fbo) glGenFramebuffers(1, &r->bake_fbo);
  if (r->bake_texture && r->bake_size[0] == w && r->bake_size[1] == h) return AR_OK;
  if (r->bake_texture) glDeleteTextures(1, &r->bake_texture);
  glGenTextures(1, &r->bake_texture);
  glBindTexture(GL_TEXTURE_2D, r->bake_texture);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA16F, w, h);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glBindTexture(GL_TEXTURE_2D, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, r->bake_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, r->bake_texture, 0);
  bool ok = glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  r->bake_size[0] = w, r->bake_size[1] = h;
  return ok ? ar_gl_check("shadow bake target") : AR_ENODEV;
}

/* >>shading -------------------------------------------------------------------------------------- */

static void set_material(ar_renderer *r, GLuint p, const ar_render_object *o, const ar_render_lighting *l, int order,
                         bool is_virtual, bool use_ao, const ar_render_scene *s, ar_diffuse_model diffuse) {
  const ar_material *m = &o->material;
  double bounce[3];
  ar_render_bounce_albedo(s, o, is_virtual, diffuse, bounce);
  glUniform3f(glGetUniformLocation(p, "bounce_albedo"), (float)bounce[0], (float)bounce[1], (float)bounce[2]);
  glUniform1i(glGetUniformLocation(p, "transfer_allowed"), use_ao && diffuse != AR_DIFFUSE_AO);
  glUniform3f(glGetUniformLocation(p, "rho_d"), (float)m->diffuse[0], (float)m->diffuse[1], (float)m->diffuse[2]);
  glUniform1f(glGetUniformLocation(p, "rho_s"), (float)m->specular);
  glUniform1f(glGetUniformLocation(p, "exponent"), (float)m->exponent);
  ar_specular_source src;
  ar_specular_source_for(l, order, m->exponent, &src);
  float band[AR_SH_MAX_ORDER + 1];
  for (int k = 0; k <= order; k++) band[k] = (float)src.band[k];
  glUniform1fv(glGetUniformLocation(p, "specular_band"), order + 1, band);
  glUniform1i(glGetUniformLocation(p, "use_glossy"), src.glossy);
  glUniform1f(glGetUniformLocation(p, "glossy_mix"), (float)src.mix);
  if (src.glossy) {
    glActiveTexture(GL_TEXTURE3);
    glBindTexture(GL_TEXTURE_CUBE_MAP, r->glossy_maps[src.lo]);
    glActiveTexture(GL_TEXTURE4);
    glBindTexture(GL_TEXTURE_CUBE_MAP, r->glossy_maps[src.hi]);
    glActiveTexture(GL_TEXTURE0);
  }
  glUniform1i(glGetUniformLocation(p, "use_ao"), use_ao);
  glUniform1i(glGetUniformLocation(p, "is_virtual"), is_virtual);
}

static void set_lighting(ar_renderer *r, const ar_render_lighting *l, const ar_render_options *o, int order,
                         const light_view *views, const double camera_board[3]) {
  GLuint p = r->mesh_program;
  float sh[AR_SH_MAX_COEFFS][3], diffuse[AR_SH_MAX_ORDER + 1];
  for (int i = 0; i < ar_sh_count(order); i++)
    for (int c = 0; c < 3; c++) sh[i][c] = i < ar_sh_count(l->sh.order) ? (float)l->sh.c[i][c] : 0;
  for (int k = 0; k <= order; k++) diffuse[k] = (float)ar_sh_cosine_band(k);
  glUniform1i(glGetUniformLocation(p, "sh_order"), order);
  glUniform3fv(glGetUniformLocation(p, "sh"), ar_sh_count(order), &sh[0][0]);
  glUniform1fv(glGetUniformLocation(p, "sh_norm"), ar_sh_count(order), r->sh_norm);
  glUniform1fv(glGetUniformLocation(p, "diffuse_band"), order + 1, diffuse);
  glUniform3f(glGetUniformLocation(p, "camera_position"), (float)camera_board[0], (float)camera_board[1],
              (float)camera_board[2]);
  glUniform1i(glGetUniformLocation(p, "ao_multibounce"), o->ao_multibounce);
  glUniform1i(glGetUniformLocation(p, "n_lights"), l->n_lights);
  glUniform1i(glGetUniformLocation(p, "pcf_kernel"), o->pcf_kernel);
  for (int i = 0; i < l->n_lights; i++) {
    char name[64];
    const double *d = l->lights[i].dir, *e = l->lights[i].irradiance;
    snprintf(name, sizeof name, "light_dir[%d]", i);
    glUniform3f(glGetUniformLocation(p, name), (float)d[0], (float)d[1], (float)d[2]);
    snprintf(name, sizeof name, "light_irradiance[%d]", i);
    glUniform3f(glGetUniformLocation(p, name), (float)e[0], (float)e[1], (float)e[2]);
    snprintf(name, sizeof name, "light_shadowed[%d]", i);
    glUniform1i(glGetUniformLocation(p, name), l->lights[i].casts_shadow);
    snprintf(name, sizeof name, "light_positioned[%d]", i);
    glUniform1i(glGetUniformLocation(p, name), l->lights[i].positioned);
    const double *lp = l->lights[i].position;
    snprintf(name, sizeof name, "light_position[%d]", i);
    glUniform3f(glGetUniformLocation(p, name), (float)lp[0], (float)lp[1], (float)lp[2]);
    double ref2 = 0;
    for (int k = 0; k < 3; k++) ref2 += (lp[k] - l->lights[i].measured_at[k]) * (lp[k] - l->lights[i].measured_at[k]);
    snprintf(name, sizeof name, "light_distance2[%d]", i);
    glUniform1f(glGetUniformLocation(p, name), (float)ref2);
    snprintf(name, sizeof name, "shadow_from_board[%d]", i);
    uniform_mat4(p, name, views[i].shadow_from_board);
    snprintf(name, sizeof name, "light_radius_uv[%d]", i);
    glUniform1f(glGetUniformLocation(p, name), (float)views[i].radius_uv);
    snprintf(name, sizeof name, "texel_world[%d]", i);
    glUniform1f(glGetUniformLocation(p, name), (float)views[i].texel_m);
    snprintf(name, sizeof name, "depth_range[%d]", i);
    glUniform1f(glGetUniformLocation(p, name), (float)views[i].depth_m);
  }
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, r->shadow_maps);
  glUniform1i(glGetUniformLocation(p, "shadow_maps"), 0);
  /* always its own unit: two sampler types on one unit make every draw an error */
  glUniform1i(glGetUniformLocation(p, "ao_texture"), 1);
  glUniform1i(glGetUniformLocation(p, "transfer_texture"), 2);
  glUniform1i(glGetUniformLocation(p, "baked_visibility"), 5);
  glUniform1i(glGetUniformLocation(p, "vertex_visibility"), 6);
  upload_glossy(r, l->glossy);
  glUniform1i(glGetUniformLocation(p, "glossy_lo"), 3);
  glUniform1i(glGetUniformLocation(p, "glossy_hi"), 4);
}

/* Reads the region (x y w h, top-left origin) of a resolved target into an RGBAF image, rows flipped
 * (GL's first row is the image's last); the rest of the image is 0. */
static int read_target(ar_renderer *r, int target, const int *region, ar_image *img) {
  if (!img->data || img->width != r->width || img->height != r->height || img->format != AR_PIX_RGBAF) {
    ar_image_free(img);
    int rc = ar_image_alloc(img, AR_PIX_RGBAF, r->width, r->height);
    if (rc) return rc;
  }
  int x = region[0], y0 = region[1], w = region[2], h = region[3];
  if (w < r->width || h < r->height)
    for (int y = 0; y < r->height; y++) memset(ar_image_at(img, 0, y), 0, sizeof(float) * 4 * (size_t)r->width);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, r->resolve_fbo[target]);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(x, r->height - y0 - h, w, h, GL_RGBA, GL_FLOAT, r->pixels);
  for (int y = 0; y < h; y++)
    memcpy(ar_image_at(img, x, y0 + y), r->pixels + (size_t)(h - 1 - y) * 4 * (size_t)w, sizeof(float) * 4 * (size_t)w);
  return AR_OK;
}

/* The options' region clipped to the image; the whole image when none is set. */
static void draw_region(const ar_renderer *r, const ar_render_options *o, int out[4]) {
  int x0 = 0, y0 = 0, x1 = r->width, y1 = r->height;
  if (o->region[2] > 0 && o->region[3] > 0) {
    x0 = o->region[0] > 0 ? o->region[0] : 0, y0 = o->region[1] > 0 ? o->region[1] : 0;
    x1 = o->region[0] + o->region[2] < r->width ? o->region[0] + o->region[2] : r->width;
    y1 = o->region[1] + o->region[3] < r->height ? o->region[1] + o->region[3] : r->height;
  }
  if (x1 <= x0 || y1 <= y0) x0 = y0 = 0, x1 = y1 = 1; /* nothing of it in view: one pixel */
  out[0] = x0, out[1] = y0, out[2] = x1 - x0, out[3] = y1 - y0;
}

/* Resolves the multisampled targets first..last (0 L_with, 1 the mask, 2 L_without) into their
 * single-sample ones, inside the scissor. */
static void resolve(ar_renderer *r, int first, int last) {
  glBindFramebuffer(GL_READ_FRAMEBUFFER, r->msaa_fbo);
  for (int i = first; i <= last; i++) {
    glReadBuffer(GL_COLOR_ATTACHMENT0 + i);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, r->resolve_fbo[i]);
    glBlitFramebuffer(0, 0, r->width, r->height, 0, 0, r->width, r->height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
}

/* What a pass's programs are set up with (uniforms are per program). */
typedef struct pass_setup {
  const double *clip;
  const ar_render_lighting *l;
  const ar_render_options *o;
  int order;
  const light_view *views;
  const double *camera_board;
  const ar_mesh *baked_plane; /* a grid plane drawn with its shadows from the bake, or NULL */
  bool per_vertex;            /* the objects' shadows from their per-vertex bake (object_shadows_per_vertex) */
} pass_setup;

/* Makes the variant current and sets its view and lighting. */
static int use_variant(ar_renderer *r, ar_shadow_filter filter, bool specular, bool phantoms, bool per_vertex,
                       bool lobe_from_points, const pass_setup *ps) {
  r->mesh_program = mesh_variant(r, (int)filter, specular, phantoms, per_vertex, lobe_from_points);
  if (!r->mesh_program) return AR_EFORMAT;
  glUseProgram(r->mesh_program);
  glUniform1i(glGetUniformLocation(r->mesh_program, "lobe_texture"), 7);
  glUniform1i(glGetUniformLocation(r->mesh_program, "visibility_per_vertex"), per_vertex);
  uniform_mat4(r->mesh_program, "clip_from_board", ps->clip);
  set_lighting(r, ps->l, ps->o, ps->order, ps->views, ps->camera_board);
  return AR_OK;
}

/* Bakes the plane's visibility per light over ext (board frame) with the pass's filter: the plane's
 * quad drawn from above into the bake's cells, a cell's centre where a pixel's would be. */
static int bake_visibility(ar_renderer *r, const pass_setup *ps, const ar_mesh *plane, const double ext[4]) {
  int w = bake_cells(ext[2] - ext[0]), h = bake_cells(ext[3] - ext[1]);
  int rc = bake_target(r, w, h);
  if (rc) return rc;
  r->mesh_program = bake_variant(r, (int)ps->o->shadows, false);
  if (!r->mesh_program) return AR_EFORMAT;
  glUseProgram(r->mesh_program);
  glUniform2i(glGetUniformLocation(r->mesh_program, "bake_points"), 0, 0);
  double sx = ext[2] - ext[0], sy = ext[3] - ext[1];
  double clip[16] = {2 / sx, 0, 0, -(ext[0] + ext[2]) / sx, 0, 2 / sy, 0, -(ext[1] + ext[3]) / sy, 0, 0, 0, 0, 0, 0, 0, 1};
  uniform_mat4(r->mesh_program, "clip_from_board", clip);
  set_lighting(r, ps->l, ps->o, ps->order, ps->views, ps->camera_board);
  glActiveTexture(GL_TEXTURE5); /* the target is not also a bound texture */
  glBindTexture(GL_TEXTURE_2D, 0);
  glActiveTexture(GL_TEXTURE0);
  glBindFramebuffer(GL_FRAMEBUFFER, r->bake_fbo);
  glDrawBuffer(GL_COLOR_ATTACHMENT0);
  glViewport(0, 0, w, h);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);
  static const float lit[4] = {1, 1, 1, 1};
  glClearBufferfv(GL_COLOR, 0, lit);
  draw_mesh(r, plane, false);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  r->baked_plane = plane;
  memcpy(r->baked_extent, ext, sizeof r->baked_extent);
  return ar_gl_check("shadow bake");
}

/* The points framebuffer drawing into texture (false: not a complete target, nothing bound). */
static bool points_target(ar_renderer *r, GLuint texture) {
  if (!r->points_fbo) glGenFramebuffers(1, &r->points_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, r->points_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, texture, 0);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE) return true;
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return false;
}

/* The mesh's first n vertices as points, vertex i on texel (i % w, i / w) of the points target (the
 * program current, its bake_points set); unit, where the target is read from, left unbound. */
static void draw_points(const gl_mesh *g, GLenum unit, int w, int h, int n) {
  glActiveTexture(unit); /* the target is not also a bound texture */
  glBindTexture(GL_TEXTURE_2D, 0);
  glActiveTexture(GL_TEXTURE0);
  glDrawBuffer(GL_COLOR_ATTACHMENT0);
  glViewport(0, 0, w, h);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);
  glBindVertexArray(g->vao);
  glDrawArrays(GL_POINTS, 0, n);
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

/* Bakes each vertex's visibility per light (the virtual casters', times the phantoms' when the scene has
 * them) into the mesh's texture: the vertices drawn as points, vertex i on cell (i % w, i / w). */
static int bake_vertex_visibility(ar_renderer *r, const pass_setup *ps, const ar_mesh *m, bool phantoms) {
  gl_mesh *g = gpu_mesh(r, m);
  int w = POINTS_WIDTH, h = (m->n_vertices + w - 1) / w;
  if (!g->visibility_texture) {
    glGenTextures(1, &g->visibility_texture);
    glBindTexture(GL_TEXTURE_2D, g->visibility_texture);
    glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA16F, w, h);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glBindTexture(GL_TEXTURE_2D, 0);
  }
  if (!points_target(r, g->visibility_texture)) return AR_ENODEV;
  r->mesh_program = bake_variant(r, (int)ps->o->shadows, phantoms);
  if (!r->mesh_program) return AR_EFORMAT;
  glUseProgram(r->mesh_program);
  glUniform2i(glGetUniformLocation(r->mesh_program, "bake_points"), w, h);
  set_lighting(r, ps->l, ps->o, ps->order, ps->views, ps->camera_board);
  draw_points(g, GL_TEXTURE6, w, h, m->n_vertices);
  g->visibility_key = r->shadow_key;
  return ar_gl_check("per-vertex shadow bake");
}

/* The objects' per-vertex visibility baked where it is not yet for this key (object_shadows_per_vertex). */
static int bake_objects(ar_renderer *r, const ar_render_scene *s, pass_setup *ps, ar_render_output *out) {
  if (!ps->o->object_shadows_per_vertex || ps->o->shadows == AR_SHADOW_NONE) return AR_OK;
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  for (int i = 0; i < s->n_objects; i++) { /* a grid is drawn as one quad; a texture holds so many rows */
    const ar_mesh *m = s->objects[i].mesh;
    if (m->grid_nx > 0 || m->n_vertices < 1 || (m->n_vertices + POINTS_WIDTH - 1) / POINTS_WIDTH > max_size) return AR_OK;
  }
  bool phantoms = casting_proxies(s) > 0;
  ps->per_vertex = true;
  for (int i = 0; i < s->n_objects; i++) {
    const ar_mesh *m = s->objects[i].mesh;
    gl_mesh *g = gpu_mesh(r, m);
    if (g->visibility_texture && g->visibility_key == r->shadow_key && !out->shadow_maps_drawn) continue;
    int rc = bake_vertex_visibility(r, ps, m, phantoms);
    if (rc) return rc;
  }
  return AR_OK;
}

/* A proxy drawn with its shadows from the bake: the variant that reads it, the bake bound. */
static int use_bake(ar_renderer *r, const pass_setup *ps, bool lobe_from_points) {
  int rc = use_variant(r, (ar_shadow_filter)FILTER_BAKED, ps->o->specular, false, false, lobe_from_points, ps);
  if (rc) return rc;
  const double *e = r->baked_extent;
  glUniform4f(glGetUniformLocation(r->mesh_program, "baked_extent"), (float)e[0], (float)e[1], (float)e[2], (float)e[3]);
  glActiveTexture(GL_TEXTURE5);
  glBindTexture(GL_TEXTURE_2D, r->bake_texture);
  glActiveTexture(GL_TEXTURE0);
  return AR_OK;
}

/* The virtual objects, in the variant of the filter (their shadows per vertex, or with the phantoms'). */
static int draw_objects(ar_renderer *r, const ar_render_scene *s, const pass_setup *ps, ar_shadow_filter filter) {
  const ar_render_options *o = ps->o;
  bool phantoms = filter != AR_SHADOW_NONE && casting_proxies(s) > 0;
  bool per_vertex = filter != AR_SHADOW_NONE && ps->per_vertex;
  int rc = use_variant(r, filter, o->specular, phantoms && !per_vertex, per_vertex, false, ps);
  for (int i = 0; !rc && i < s->n_objects; i++) {
    set_material(r, r->mesh_program, &s->objects[i], ps->l, ps->order, true, o->ambient_occlusion, s, o->diffuse);
    if (per_vertex) {
      glActiveTexture(GL_TEXTURE6);
      glBindTexture(GL_TEXTURE_2D, gpu_mesh(r, s->objects[i].mesh)->visibility_texture);
      glActiveTexture(GL_TEXTURE0);
    }
    draw_mesh(r, s->objects[i].mesh, true);
  }
  return rc;
}

/* Whether a proxy's ambient lobe comes from its points (plane_specular_per_vertex: a glossy grid plane). */
static bool lobe_from_points(const ar_render_options *o, const ar_render_object *proxy) {
  return o->plane_specular_per_vertex && o->specular && proxy->mesh->grid_nx > 0 && proxy->material.specular > 0;
}

/* Each glossy grid plane's ambient lobe at its points for this view (plane_specular_per_vertex): drawn as
 * points, one texel each, which the plane's fragments then read bilinearly, as a grid of vertices would
 * interpolate it (a grid of triangles costs llvmpipe more than the lookups it spares: their edges' 4 x 4
 * blocks are shaded twice). */
static int bake_plane_lobes(ar_renderer *r, const ar_render_scene *s, const pass_setup *ps) {
  for (int i = 0; i < s->n_proxies; i++) {
    if (!lobe_from_points(ps->o, &s->proxies[i])) continue;
    gl_mesh *g = gpu_mesh(r, s->proxies[i].mesh);
    if (!g->vao) continue;
    if (!g->lobe_texture) {
      glGenTextures(1, &g->lobe_texture);
      glBindTexture(GL_TEXTURE_2D, g->lobe_texture);
      glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, LOBE_SIDE, LOBE_SIDE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    }
    if (!points_target(r, g->lobe_texture)) return AR_ENODEV;
    r->mesh_program = program_variant(&r->lobe_program, 0, true, false, false, false, LOBE_BAKE);
    if (!r->mesh_program) return AR_EFORMAT;
    glUseProgram(r->mesh_program);
    glUniform2i(glGetUniformLocation(r->mesh_program, "bake_points"), LOBE_SIDE, LOBE_SIDE);
    set_lighting(r, ps->l, ps->o, ps->order, ps->views, ps->camera_board);
    set_material(r, r->mesh_program, &s->proxies[i], ps->l, ps->order, false, false, s, ps->o->diffuse);
    draw_points(g, GL_TEXTURE7, LOBE_SIDE, LOBE_SIDE, LOBE_POINTS);
  }
  return ar_gl_check("the planes' ambient lobes");
}

/* The proxies in the variant of the filter (a baked plane in the bake's; a glossy grid plane's ambient
 * lobe from its points with plane_specular_per_vertex). */
static int draw_proxies(ar_renderer *r, const ar_render_scene *s, const pass_setup *ps, ar_shadow_filter filter, bool with) {
  const ar_render_options *o = ps->o;
  int rc = AR_OK, current = -1;
  for (int i = 0; !rc && i < s->n_proxies; i++) {
    const ar_mesh *m = s->proxies[i].mesh;
    bool baked = with && filter != AR_SHADOW_NONE && ps->baked_plane == m;
    bool lobe = lobe_from_points(o, &s->proxies[i]);
    int variant = (baked ? 2 : 0) | (lobe ? 1 : 0);
    if (variant != current) rc = baked ? use_bake(r, ps, lobe) : use_variant(r, filter, o->specular, false, false, lobe, ps);
    current = variant;
    if (rc) break;
    if (lobe) {
      glActiveTexture(GL_TEXTURE7);
      glBindTexture(GL_TEXTURE_2D, gpu_mesh(r, m)->lobe_texture);
      glActiveTexture(GL_TEXTURE0);
    }
    set_material(r, r->mesh_program, &s->proxies[i], ps->l, ps->order, false, with && o->ambient_occlusion, s, o->diffuse);
    draw_mesh(r, m, true);
  }
  return rc;
}

/* With: the virtual objects, then the proxies (the depth test spares the proxies' fragments the
 * objects hide), writing L_with, the mask and (unless with_only) the proxies' L_without in one draw;
 * without: the proxies alone, L_without (where the objects hid them). */
static int draw_pass(ar_renderer *r, const ar_render_scene *s, const pass_setup *ps, ar_shadow_filter filter, bool with,
                     const int *region) {
  const ar_render_options *o = ps->o;
  glBindFramebuffer(GL_FRAMEBUFFER, r->msaa_fbo);
  GLenum both[3] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, o->with_only ? GL_NONE : GL_COLOR_ATTACHMENT2};
  GLenum without_only[3] = {GL_NONE, GL_NONE, GL_COLOR_ATTACHMENT2};
  glDrawBuffers(3, with ? both : without_only);
  glViewport(0, 0, r->width, r->height);
  glEnable(GL_SCISSOR_TEST); /* clears, draws and resolves stay inside the region */
  glScissor(region[0], r->height - region[1] - region[3], region[2], region[3]);
  static const float zero[4] = {0, 0, 0, 0};
  for (int i = 0; i < 3; i++)
    if ((with ? both : without_only)[i] != GL_NONE) glClearBufferfv(GL_COLOR, i, zero);
  glClear(GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE); /* scans have holes: both sides drawn (a closed solid's back faces culled) */
  glCullFace(GL_BACK);
  int rc = with && s->n_objects > 0 ? draw_objects(r, s, ps, filter) : AR_OK;
  if (!rc) rc = draw_proxies(r, s, ps, filter, with);
  if (with) resolve(r, 0, o->with_only ? 1 : 2);
  else resolve(r, 2, 2);
  glDisable(GL_SCISSOR_TEST);
  return rc;
}

/* The pixel rectangle (x y w h, top-left origin) holding the objects' box as the camera sees it (its
 * pinhole: the renderer draws undistorted), 2 px wider, inside region; the whole region when the box
 * reaches behind the camera; w = 0 for none. */
static void objects_rect(const ar_render_scene *s, const ar_camera *c, const ar_pose *T, const int *region, int out[4]) {
  double b[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  bounds_union(s->objects, s->n_objects, b);
  ar_camera pin = *c;
  pin.model = AR_CAMERA_PINHOLE;
  memset(pin.dist, 0, sizeof pin.dist);
  double u0 = INFINITY, v0 = INFINITY, u1 = -INFINITY, v1 = -INFINITY;
  bool behind = s->n_objects == 0;
  for (int k = 0; k < 8 && !behind; k++) {
    double p[3] = {b[(k & 1) ? 3 : 0], b[(k & 2) ? 4 : 1], b[(k & 4) ? 5 : 2]}, q[3], px[2];
    ar_pose_apply(T, p, q);
    if (q[2] <= 1e-3 || ar_camera_project(&pin, q, px)) behind = true;
    else u0 = fmin(u0, px[0]), u1 = fmax(u1, px[0]), v0 = fmin(v0, px[1]), v1 = fmax(v1, px[1]);
  }
  memcpy(out, region, 4 * sizeof *out);
  if (s->n_objects == 0) out[2] = out[3] = 0;
  if (behind) return;
  double x0 = fmax(floor(u0) - 2, region[0]), y0 = fmax(floor(v0) - 2, region[1]);
  double x1 = fmin(ceil(u1) + 3, region[0] + region[2]), y1 = fmin(ceil(v1) + 3, region[1] + region[3]);
  if (x1 <= x0 || y1 <= y0) {
    out[2] = out[3] = 0;
    return;
  }
  out[0] = (int)x0, out[1] = (int)y0, out[2] = (int)(x1 - x0), out[3] = (int)(y1 - y0);
}

/* Near and far planes around everything in front of the camera. */
static void depth_planes(const ar_render_scene *s, const ar_pose *T, double *near, double *far) {
  double b[6] = {INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY};
  bounds_union(s->objects, s->n_objects, b);
  bounds_union(s->proxies, s->n_proxies, b);
  double zmax = 0;
  for (int c = 0; c < 8; c++) {
    double p[3] = {b[(c & 1) ? 3 : 0], b[(c & 2) ? 4 : 1], b[(c & 4) ? 5 : 2]}, q[3];
    ar_pose_apply(T, p, q);
    zmax = fmax(zmax, q[2]);
  }
  *far = fmax(zmax * 1.01, 0.01);
  *near = fmax(*far * 1e-4, 1e-4); /* 32-bit float depth: 1e4 range keeps sub-millimetre steps */
}

/* The shadow maps drawn again when the key changed (the views kept with them); the bake dropped then. */
static void update_shadow_maps(ar_renderer *r, const ar_render_scene *s, const ar_render_lighting *l,
                               const ar_render_options *o, ar_render_output *out) {
  out->shadow_maps_drawn = out->shadows_baked = out->shadows_from_bake = out->shadows_held = false;
  if (s->n_objects == 0) {
    memset(r->views, 0, sizeof r->views);
    r->shadow_key_set = false, r->baked_plane = NULL;
    return;
  }
  uint64_t structure = shadow_structure_key(s, l, o), key = shadow_key(structure, l);
  bool same = r->shadow_key_set && key == r->shadow_key;
  out->shadows_held = !same && r->shadow_key_set && structure == r->shadow_structure &&
                      o->shadows == AR_SHADOW_PCSS && lights_within_hold(r, l, o->shadow_hold);
  if (!same && !out->shadows_held) {
    render_shadow_maps(r, s, l, o, r->views);
    r->shadow_key = key, r->shadow_structure = structure, r->shadow_key_set = true, r->shadow_key_frames = 0;
    r->baked_plane = NULL;
    for (int i = 0; i < l->n_lights; i++) {
      memcpy(r->drawn_lights[i].dir, l->lights[i].dir, sizeof r->drawn_lights[i].dir);
      memcpy(r->drawn_lights[i].position, l->lights[i].position, sizeof r->drawn_lights[i].position);
      r->drawn_lights[i].solid_angle = l->lights[i].solid_angle;
    }
    out->shadow_maps_drawn = true;
  }
  r->shadow_key_frames++;
}

/* The table's shadows from the bake once the key held for two draws (baked now if it is not yet): a key
 * that changes every draw or two (a spinning object; a live run, whose slow frames each meet a new
 * bracket) would pay for bakes it never reads. */
static int shadows_of_plane(ar_renderer *r, const ar_render_scene *s, pass_setup *ps, ar_render_output *out) {
  const ar_mesh *plane = bake_plane_of(s);
  if (!plane || ps->o->shadows == AR_SHADOW_NONE || ps->o->shadows_per_pixel || r->shadow_key_frames < 3) return AR_OK;
  if (r->baked_plane != plane) {
    double ext[4];
    if (!bake_extent(s, ps->l, ps->views, r->shadow_size, plane, ext)) return AR_OK;
    int rc = bake_visibility(r, ps, plane, ext);
    if (rc) return rc;
    out->shadows_baked = true;
  }
  ps->baked_plane = plane;
  out->shadows_from_bake = !out->shadows_baked;
  return AR_OK;
}

static bool options_ok(const ar_render_options *o) {
  return o->sh_order >= 0 && o->sh_order <= AR_SH_MAX_ORDER && o->pcf_kernel >= 0 && o->pcf_kernel <= 15 &&
         (int)o->shadows >= 0 && o->shadows <= AR_SHADOW_PCSS && o->shadow_hold >= 0 && o->shadow_hold <= 1 &&
         o->shadow_map_size >= 0 && o->shadow_map_size <= 8192;
}

int ar_renderer_draw(ar_renderer *r, const ar_render_scene *s, const ar_render_lighting *l, const ar_camera *camera,
                     const ar_pose *T_cam_board, const ar_render_options *opt, ar_render_output *out, double *ms) {
  ar_render_options o = *opt;
  if (!options_ok(&o) || !s || s->n_objects < 0 || s->n_proxies < 0) return AR_EINVAL;
  if (!o.sh_order) o.sh_order = AR_SH_ORDER_DEFAULT;
  if (!o.pcf_kernel) o.pcf_kernel = 5;
  if (!o.shadow_map_size) o.shadow_map_size = 2048;
  if (ar_render_lighting_validate(l) || !ar_pose_is_valid(T_cam_board, 1e-6) || ar_camera_validate(camera)) {
    ar_log(AR_LOG_ERROR, "render: the lighting, the pose or the camera is not finite and valid; frame not drawn");
    return AR_EINVAL;
  }
  if (camera->width != r->width || camera->height != r->height) return AR_EINVAL;
  if (s->n_objects == 0) o.shadows = AR_SHADOW_NONE; /* nothing virtual casts a shadow */
  int64_t t0 = ar_now_ns();
  int order = o.sh_order < l->sh.order ? o.sh_order : l->sh.order;
  int rc = make_shadow_maps(r, o.shadow_map_size);
  if (rc) return rc;
  update_shadow_maps(r, s, l, &o, out);
  double near, far, P[16], V[16], clip[16];
  depth_planes(s, T_cam_board, &near, &far);
  camera_projection(camera, near, far, P);
  pose_mat4(T_cam_board, V);
  mat4_mul(P, V, clip);
  ar_pose board_from_cam;
  ar_pose_inverse(&board_from_cam, T_cam_board);
  int region[4];
  draw_region(r, &o, region);
  pass_setup ps = {.clip = clip, .l = l, .o = &o, .order = order, .views = r->views, .camera_board = board_from_cam.t};
  rc = shadows_of_plane(r, s, &ps, out);
  if (!rc) rc = bake_objects(r, s, &ps, out);
  if (!rc) rc = bake_plane_lobes(r, s, &ps);
  if (!rc) rc = draw_pass(r, s, &ps, o.shadows, true, region);
  if (rc) return rc;
  rc = read_target(r, 0, region, &out->with);
  if (!rc) rc = read_target(r, 1, region, &out->mask);
  if (!rc && !o.with_only) { /* L_without came with L_with but where the objects hid the proxies */
    int hidden[4];
    objects_rect(s, camera, T_cam_board, region, hidden);
    if (hidden[2] > 0) rc = draw_pass(r, s, &ps, AR_SHADOW_NONE, false, hidden);
    if (!rc) rc = read_target(r, 2, region, &out->without);
  } else if (!rc) {
    int none[4] = {0, 0, 1, 1};
    rc = read_target(r, 0, none, &out->without); /* allocated, zero but for one pixel */
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glUseProgram(0);
  if (ms) *ms = (double)(ar_now_ns() - t0) * 1e-6;
  int gl_rc = ar_gl_check("ar_renderer_draw");
  return rc ? rc : gl_rc;
}

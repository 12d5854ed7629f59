/* Meshes: loading through assimp, cleaning (invalid and degenerate triangles out, counted), normals,
 * transforms, and the generated proxies (plane, box). */
#include "mesh_internal.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MESH_MAX_COORD 1e6f /* m: a vertex further out is a broken file, not a scene */

void ar_mesh_free(ar_mesh *m) {
  if (!m) return;
  free(m->positions);
  free(m->normals);
  free(m->indices);
  free(m->ao);
  free(m->transfer);
  memset(m, 0, sizeof *m);
}

static bool vertex_ok(const float *p) {
  for (int k = 0; k < 3; k++)
    if (!isfinite(p[k]) || fabsf(p[k]) > MESH_MAX_COORD) return false;
  return true;
}

static void cross3(const double a[3], const double b[3], double out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The face's area-weighted normal (twice the area long). */
static void face_normal(const float *pos, const uint32_t *t, double n[3]) {
  double e1[3], e2[3];
  for (int k = 0; k < 3; k++) {
    e1[k] = (double)pos[3 * t[1] + k] - pos[3 * t[0] + k];
    e2[k] = (double)pos[3 * t[2] + k] - pos[3 * t[0] + k];
  }
  cross3(e1, e2, n);
}

/* Degenerate: a repeated corner, or an area under 1e-12 of its squared longest edge (collinear). */
static bool degenerate(const float *pos, const uint32_t *t) {
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return true;
  double n[3], longest = 0;
  face_normal(pos, t, n);
  for (int e = 0; e < 3; e++) {
    double d2 = 0;
    for (int k = 0; k < 3; k++) {
      double d = (double)pos[3 * t[e] + k] - pos[3 * t[(e + 1) % 3] + k];
      d2 += d * d;
    }
    longest = fmax(longest, d2);
  }
  return sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) <= 1e-12 * longest || longest == 0;
}

/* The triangles at each vertex (by index), in triangle order: first[v]..first[v + 1] of list. */
typedef struct vertex_faces {
  int *first, *list;
} vertex_faces;

static int vertex_faces_make(const ar_mesh *m, vertex_faces *vf) {
  vf->first = calloc((size_t)m->n_vertices + 1, sizeof *vf->first);
  vf->list = malloc(sizeof *vf->list * 3 * (size_t)(m->n_triangles + 1));
  int *fill = calloc((size_t)m->n_vertices + 1, sizeof *fill);
  if (!vf->first || !vf->list || !fill) {
    free(vf->first), free(vf->list), free(fill);
    return AR_ENOMEM;
  }
  for (int i = 0; i < 3 * m->n_triangles; i++) vf->first[m->indices[i] + 1]++;
  for (int v = 0; v < m->n_vertices; v++) vf->first[v + 1] += vf->first[v];
  for (int i = 0; i < 3 * m->n_triangles; i++) {
    uint32_t v = m->indices[i];
    vf->list[vf->first[v] + fill[v]++] = i / 3;
  }
  free(fill);
  return AR_OK;
}

#define CREASE_MAX_VALENCE 256 /* at a vertex with more triangles than this, a creased corner keeps its face's normal */

static void unit_or_up(const double a[3], float out[3]) {
  double len = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  for (int k = 0; k < 3; k++) out[k] = len > 0 ? (float)(a[k] / len) : (k == 2); /* faces that cancel (a fin): +z */
}

static double angle_cos(const double *a, const double *b) {
  double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  return la > 0 && lb > 0 ? (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (la * lb) : 1;
}

/* Whether every face at v is within half the crease angle of their area-weighted sum (then any two are
 * within the crease angle, and every corner at v takes the sum): sum filled either way. */
static bool smooth_at(const vertex_faces *vf, const double *face, uint32_t v, double cos_half_crease, double sum[3]) {
  sum[0] = sum[1] = sum[2] = 0;
  for (int j = vf->first[v]; j < vf->first[v + 1]; j++)
    for (int k = 0; k < 3; k++) sum[k] += face[3 * vf->list[j] + k];
  for (int j = vf->first[v]; j < vf->first[v + 1]; j++)
    if (angle_cos(&face[3 * vf->list[j]], sum) < cos_half_crease) return false;
  return true;
}

/* A corner's normal: the area-weighted face normals of the triangles at its vertex that turn from its
 * own triangle's by at most the crease angle (all of them on a smooth surface; its own alone at a
 * hard corner). */
static void corner_normal(const vertex_faces *vf, const double *face, int t, uint32_t v, double cos_crease, float out[3]) {
  const double *own = &face[3 * t];
  double a[3] = {0, 0, 0};
  bool few = vf->first[v + 1] - vf->first[v] <= CREASE_MAX_VALENCE;
  for (int j = vf->first[v]; j < vf->first[v + 1]; j++) {
    const double *f = &face[3 * vf->list[j]];
    if (vf->list[j] != t && (!few || angle_cos(own, f) < cos_crease)) continue;
    for (int k = 0; k < 3; k++) a[k] += f[k];
  }
  unit_or_up(a, out);
}

/* The copies of each vertex made for hard edges: copies[v] the first (-1: none), each copy's next in
 * next[] (indices from the mesh's original vertex count). */
typedef struct vertex_copies {
  int original, cap;
  int *first, *next;
} vertex_copies;

/* The vertex for corner normal n at vertex v: v itself when n is v's, an earlier copy with n, or a new
 * copy. -1 when memory runs out. */
static int vertex_with_normal(ar_mesh *m, vertex_copies *c, uint32_t v, const float n[3]) {
  if (!memcmp(&m->normals[3 * v], n, 3 * sizeof(float))) return (int)v;
  for (int u = c->first[v]; u >= 0; u = c->next[u - c->original])
    if (!memcmp(&m->normals[3 * u], n, 3 * sizeof(float))) return u;
  if (m->n_vertices == c->cap) {
    c->cap *= 2;
    float *p = realloc(m->positions, sizeof *p * 3 * (size_t)c->cap);
    if (p) m->positions = p;
    float *q = p ? realloc(m->normals, sizeof *q * 3 * (size_t)c->cap) : NULL;
    if (q) m->normals = q;
    int *nx = q ? realloc(c->next, sizeof *nx * (size_t)(c->cap - c->original)) : NULL;
    if (nx) c->next = nx;
    if (!nx) return -1;
  }
  int w = m->n_vertices++;
  memcpy(&m->positions[3 * w], &m->positions[3 * v], 3 * sizeof(float));
  memcpy(&m->normals[3 * w], n, 3 * sizeof(float));
  c->next[w - c->original] = c->first[v], c->first[v] = w;
  return w;
}

/* Each corner's normal into corner (3 floats a corner): a vertex whose faces are all within half the
 * crease angle takes their sum at once (written to m->normals too), the others per corner. */
static void corner_normals(ar_mesh *m, const vertex_faces *vf, const double *face, double crease_deg, float *corner) {
  double cos_crease = cos(crease_deg * M_PI / 180), cos_half = cos(crease_deg * M_PI / 360), sum[3];
  bool *smooth = calloc((size_t)m->n_vertices + 1, sizeof *smooth);
  for (int v = 0; smooth && v < m->n_vertices; v++)
    if ((smooth[v] = smooth_at(vf, face, (uint32_t)v, cos_half, sum))) unit_or_up(sum, &m->normals[3 * v]);
  for (int i = 0; i < 3 * m->n_triangles; i++) {
    uint32_t v = m->indices[i];
    if (smooth && smooth[v]) memcpy(&corner[3 * i], &m->normals[3 * v], 3 * sizeof(float));
    else corner_normal(vf, face, i / 3, v, cos_crease, &corner[3 * i]);
  }
  free(smooth);
}

/* The corners' normals onto the vertices: the first corner at a vertex gives it its normal, a corner
 * with another one gets a copy of the vertex (one copy per distinct normal). */
static int split_corners(ar_mesh *m, const float *corner) {
  vertex_copies copies = {.original = m->n_vertices, .cap = m->n_vertices}; /* the arrays hold at least n_vertices */
  copies.first = malloc(sizeof *copies.first * (size_t)(m->n_vertices + 1));
  copies.next = malloc(sizeof *copies.next);
  bool *given = calloc((size_t)m->n_vertices + 1, sizeof *given);
  int rc = copies.first && copies.next && given ? AR_OK : AR_ENOMEM;
  for (int v = 0; !rc && v < m->n_vertices; v++) copies.first[v] = -1;
  for (int i = 0; !rc && i < 3 * m->n_triangles; i++) {
    uint32_t v = m->indices[i];
    if (!given[v]) {
      memcpy(&m->normals[3 * v], &corner[3 * i], 3 * sizeof(float));
      given[v] = true;
      continue;
    }
    int w = vertex_with_normal(m, &copies, v, &corner[3 * i]);
    if (w < 0) rc = AR_ENOMEM;
    else m->indices[i] = (uint32_t)w;
  }
  free(copies.first), free(copies.next), free(given);
  return rc;
}

/* Normals where the file has none: smooth across edges up to the crease angle, hard across sharper
 * ones (a box's 90-degree edges stay square), the vertices of a hard edge split. A vertex's corners
 * that share a normal share the vertex (a smooth surface keeps its vertices as they are). */
static int generate_normals(ar_mesh *m, double crease_deg) {
  double *face = malloc(sizeof *face * 3 * (size_t)(m->n_triangles + 1));
  float *corner = malloc(sizeof *corner * 9 * (size_t)(m->n_triangles + 1));
  vertex_faces vf = {0};
  int rc = face && corner ? vertex_faces_make(m, &vf) : AR_ENOMEM;
  for (int t = 0; !rc && t < m->n_triangles; t++) face_normal(m->positions, &m->indices[3 * t], &face[3 * t]);
  if (!rc) corner_normals(m, &vf, face, crease_deg, corner);
  if (!rc) rc = split_corners(m, corner);
  free(face), free(corner), free(vf.first), free(vf.list);
  m->normals_generated = true;
  return rc;
}

/* Normals from the file kept when every one is finite and not zero; else all generated. */
static int fix_normals(ar_mesh *m, bool given, double crease_deg) {
  bool ok = given;
  for (int v = 0; ok && v < m->n_vertices; v++) {
    float *n = &m->normals[3 * v];
    double len = sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]);
    if (!isfinite(len) || len < 1e-12) ok = false;
    else
      for (int k = 0; k < 3; k++) n[k] = (float)(n[k] / len);
  }
  return ok ? AR_OK : generate_normals(m, crease_deg);
}

/* Keeps the valid, non-degenerate triangles and the vertices they use (renumbered). */
static bool edges_paired(const ar_mesh *m);
static double signed_volume(const ar_mesh *m);

/* A closed, consistently wound mesh of negative volume is inside out: its winding turned (and its
 * normals, where the file's agree with the inside-out winding). */
static void turn_right_side_out(ar_mesh *m, bool normals_given) {
  if (m->n_triangles < 4 || !edges_paired(m) || !(signed_volume(m) < 0)) return;
  double agree = 0;
  for (int t = 0; t < m->n_triangles; t++) {
    uint32_t *tri = &m->indices[3 * t], s = tri[1];
    double n[3];
    face_normal(m->positions, tri, n);
    for (int c = 0; c < 3 && normals_given; c++)
      for (int k = 0; k < 3; k++) agree += n[k] * m->normals[3 * tri[c] + k];
    tri[1] = tri[2], tri[2] = s;
  }
  if (agree > 0)
    for (int i = 0; i < 3 * m->n_vertices; i++) m->normals[i] = -m->normals[i];
  m->turned_right_side_out = true;
}

/* turn: a closed solid wound inside out is turned (files; generated geometry is as it is meant: a room
 * seen from inside) */
static int clean(ar_mesh *m, bool normals_given, bool turn, double crease_deg) {
  int kept = 0;
  for (int t = 0; t < m->n_triangles; t++) {
    uint32_t *tri = &m->indices[3 * t];
    bool in_range = tri[0] < (uint32_t)m->n_vertices && tri[1] < (uint32_t)m->n_vertices &&
                    tri[2] < (uint32_t)m->n_vertices;
    if (!in_range || !vertex_ok(&m->positions[3 * tri[0]]) || !vertex_ok(&m->positions[3 * tri[1]]) ||
        !vertex_ok(&m->positions[3 * tri[2]])) {
      m->dropped_invalid++;
      continue;
    }
    if (degenerate(m->positions, tri)) {
      m->dropped_degenerate++;
      continue;
    }
    memmove(&m->indices[3 * kept++], tri, 3 * sizeof *tri);
  }
  m->n_triangles = kept;
  /* The used vertices in the order they are first used, into new arrays (moving them in place would
   * overwrite vertices not yet moved). */
  size_t nv = (size_t)(m->n_vertices > 0 ? m->n_vertices : 1);
  int32_t *remap = malloc(sizeof *remap * nv);
  float *pos = malloc(sizeof *pos * 3 * nv), *nrm = malloc(sizeof *nrm * 3 * nv);
  if (!remap || !pos || !nrm) {
    free(remap), free(pos), free(nrm);
    return AR_ENOMEM;
  }
  for (int v = 0; v < m->n_vertices; v++) remap[v] = -1;
  int used = 0;
  for (int i = 0; i < 3 * kept; i++) {
    uint32_t v = m->indices[i];
    if (remap[v] < 0) {
      remap[v] = used;
      memcpy(&pos[3 * used], &m->positions[3 * v], 3 * sizeof(float));
      memcpy(&nrm[3 * used], &m->normals[3 * v], 3 * sizeof(float));
      used++;
    }
    m->indices[i] = (uint32_t)remap[v];
  }
  free(remap);
  free(m->positions), free(m->normals);
  m->positions = pos, m->normals = nrm;
  m->n_vertices = used;
  if (kept == 0) {
    ar_log(AR_LOG_ERROR, "mesh: no usable triangle (%d invalid, %d degenerate)", m->dropped_invalid,
           m->dropped_degenerate);
    return AR_EFORMAT;
  }
  if (turn) turn_right_side_out(m, normals_given);
  return fix_normals(m, normals_given, crease_deg);
}

static int allocate(ar_mesh *m, int n_vertices, int n_triangles) {
  memset(m, 0, sizeof *m);
  if (n_vertices < 0 || n_triangles < 0 || n_triangles > AR_MESH_MAX_TRIANGLES ||
      n_vertices > 3 * AR_MESH_MAX_TRIANGLES)
    return AR_ERANGE;
  m->n_vertices = n_vertices, m->n_triangles = n_triangles;
  m->positions = malloc(sizeof(float) * 3 * (size_t)(n_vertices + 1));
  m->normals = calloc(3 * (size_t)(n_vertices + 1), sizeof(float));
  m->indices = malloc(sizeof(uint32_t) * 3 * (size_t)(n_triangles + 1));
  if (!m->positions || !m->normals || !m->indices) {
    ar_mesh_free(m);
    return AR_ENOMEM;
  }
  return AR_OK;
}

int ar_mesh_from_arrays(const float *positions, int n_vertices, const uint32_t *indices, int n_triangles,
                        const float *normals, ar_mesh *out) {
  int rc = allocate(out, n_vertices, n_triangles);
  if (rc) return rc;
  memcpy(out->positions, positions, sizeof(float) * 3 * (size_t)n_vertices);
  memcpy(out->indices, indices, sizeof(uint32_t) * 3 * (size_t)n_triangles);
  if (normals) memcpy(out->normals, normals, sizeof(float) * 3 * (size_t)n_vertices);
  rc = clean(out, normals != NULL, false, AR_MESH_CREASE_DEG);
  if (rc) ar_mesh_free(out);
  return rc;
}

/* >>assimp ------------------------------------------------------------------------------------ */

typedef struct gather {
  const struct aiScene *scene;
  ar_mesh *m;
  int v, t;          /* filled so far */
  bool all_normals;
} gather;

static void count_node(const struct aiScene *s, const struct aiNode *node, long *nv, long *nt, bool *normals) {
  for (unsigned i = 0; i < node->mNumMeshes; i++) {
    const struct aiMesh *mesh = s->mMeshes[node->mMeshes[i]];
    *nv += mesh->mNumVertices;
    for (unsigned f = 0; f < mesh->mNumFaces; f++) *nt += mesh->mFaces[f].mNumIndices == 3;
    *normals &= mesh->mNormals != NULL;
  }
  for (unsigned c = 0; c < node->mNumChildren; c++) count_node(s, node->mChildren[c], nv, nt, normals);
}

static struct aiMatrix4x4 multiply(const struct aiMatrix4x4 *a, const struct aiMatrix4x4 *b) {
  const float *x = &a->a1, *y = &b->a1;
  struct aiMatrix4x4 r;
  float *o = &r.a1;
  for (int i = 0; i < 4; i++)
    for (int j = 0; j < 4; j++) {
      float s = 0;
      for (int k = 0; k < 4; k++) s += x[4 * i + k] * y[4 * k + j];
      o[4 * i + j] = s;
    }
  return r;
}

static void gather_node(gather *g, const struct aiNode *node, struct aiMatrix4x4 parent) {
  struct aiMatrix4x4 T = multiply(&parent, &node->mTransformation);
  const float *M = &T.a1;
  for (unsigned i = 0; i < node->mNumMeshes; i++) {
    const struct aiMesh *mesh = g->scene->mMeshes[node->mMeshes[i]];
    int base = g->v;
    for (unsigned v = 0; v < mesh->mNumVertices; v++, g->v++) {
      const struct aiVector3D *p = &mesh->mVertices[v];
      for (int k = 0; k < 3; k++)
        g->m->positions[3 * g->v + k] = M[4 * k] * p->x + M[4 * k + 1] * p->y + M[4 * k + 2] * p->z + M[4 * k + 3];
      if (g->all_normals) {
        const struct aiVector3D *n = &mesh->mNormals[v]; /* rotation part; renormalised by clean() */
        for (int k = 0; k < 3; k++) g->m->normals[3 * g->v + k] = M[4 * k] * n->x + M[4 * k + 1] * n->y + M[4 * k + 2] * n->z;
      }
    }
    for (unsigned f = 0; f < mesh->mNumFaces; f++) {
      const struct aiFace *face = &mesh->mFaces[f];
      if (face->mNumIndices != 3) continue; /* points and lines */
      for (int c = 0; c < 3; c++) g->m->indices[3 * g->t + c] = (uint32_t)base + face->mIndices[c];
      g->t++;
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; c++) gather_node(g, node->mChildren[c], T);
}

/* A PLY header line: "format", "comment", "obj_info", "element NAME COUNT", "property TYPE NAME" or
 * "property list TYPE TYPE NAME". */
static bool ply_line_ok(const char *line) {
  static const char *types[] = {"char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8",
                                "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  char word[5][64];
  int n = sscanf(line, "%63s %63s %63s %63s %63s", word[0], word[1], word[2], word[3], word[4]);
  if (n < 1) return true;
  if (!strcmp(word[0], "comment") || !strcmp(word[0], "obj_info")) return true;
  if (!strcmp(word[0], "format")) return n >= 3;
  if (!strcmp(word[0], "element")) {
    char *end;
    return n == 3 && strtoull(word[2], &end, 10) <= (1ull << 31) && *end == 0 && word[2][0] >= '0' && word[2][0] <= '9';
  }
  if (strcmp(word[0], "property") != 0) return false;
  bool list = n >= 2 && !strcmp(word[1], "list");
  int first = list ? 2 : 1, last = list ? 3 : 1; /* property list COUNT_TYPE ITEM_TYPE NAME | property TYPE NAME */
  if (n < last + 2) return false;
  for (int t = first; t <= last; t++) {
    bool known = false;
    for (size_t k = 0; k < sizeof types / sizeof types[0]; k++) known |= !strcmp(word[t], types[k]);
    if (!known) return false;
  }
  return true;
}

static bool printable(const char *line) {
  for (const unsigned char *c = (const unsigned char *)line; *c; c++)
    if ((*c < 32 || *c > 126) && *c != '\n' && *c != '\r' && *c != '\t') return false;
  return true;
}

/* An ASCII PLY body holds numbers and white space only. */
static bool ascii_body_ok(FILE *f) {
  for (int c; (c = fgetc(f)) != EOF;)
    if (!strchr("0123456789+-.eE \t\r\n", c)) return false;
  return true;
}

#define PLY_LAYOUT_LINES 2048

/* The header's format, element and property lines kept (for the body's check): false when full. */
static void keep_layout_line(char (*kept)[96], const char **lines, int *n, const char *line) {
  bool layout = !strncmp(line, "format", 6) || !strncmp(line, "element", 7) || !strncmp(line, "property", 8);
  if (!layout || *n == PLY_LAYOUT_LINES) return;
  snprintf(kept[*n], sizeof kept[*n], "%.95s", line);
  lines[*n] = kept[*n], (*n)++;
}

static int check_ply_lines(const char *path, FILE *f, char (*kept)[96], const char **lines) {
  char line[512];
  int n_kept = 0;
  bool ascii = false;
  for (int n = 0; n < 10000 && fgets(line, sizeof line, f); n++) {
    ascii |= !strncmp(line, "format ascii", 12);
    if (!strcmp(line, "end_header\n") || !strcmp(line, "end_header\r\n")) {
      long body = ftell(f);
      if (ascii && !ascii_body_ok(f)) {
        ar_log(AR_LOG_ERROR, "%s: an ASCII PLY body with something other than numbers in it", path);
        return AR_EFORMAT;
      }
      if (body < 0 || fseek(f, body, SEEK_SET)) return AR_EIO;
      return ar_mesh_check_ply_body(path, f, lines, n_kept);
    }
    if (!printable(line) || !ply_line_ok(line)) {
      line[strcspn(line, "\r\n")] = 0;
      ar_log(AR_LOG_ERROR, "%s: PLY header line %d '%.60s' is not a format, element, property or comment", path, n + 2,
             line);
      return AR_EFORMAT;
    }
    keep_layout_line(kept, lines, &n_kept, line);
  }
  ar_log(AR_LOG_ERROR, "%s: PLY header without end_header", path);
  return AR_EFORMAT;
}

/* A PLY file (header, then its body against the header) checked before assimp reads it: assimp 5.2's
 * PLY parser loops for ever on some malformed headers (an element count that is not a number, a
 * control character after end_header; found by fuzz_mesh) and crashes on bodies that do not hold what
 * the header says (mesh_file_check.c). */
static int check_ply_header(const char *path, FILE *f) {
  char line[512];
  if (!fgets(line, sizeof line, f) || strncmp(line, "ply", 3) != 0) return AR_OK; /* not PLY */
  char (*kept)[96] = malloc(sizeof *kept * PLY_LAYOUT_LINES);
  const char **lines = malloc(sizeof *lines * PLY_LAYOUT_LINES);
  int rc = kept && lines ? check_ply_lines(path, f, kept, lines) : AR_ENOMEM;
  free(kept), free(lines);
  return rc;
}

int ar_mesh_load(const char *path, ar_mesh *out) { return ar_mesh_load_creased(path, AR_MESH_CREASE_DEG, out); }

int ar_mesh_load_creased(const char *path, double crease_deg, ar_mesh *out) {
  memset(out, 0, sizeof *out);
  FILE *probe;
  int rc = ar_input_open(path, 2u << 30, &probe);
  if (rc) {
    if (rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return rc;
  }
  rc = check_ply_header(path, probe);
  if (!rc && !fseek(probe, 0, SEEK_SET)) rc = ar_mesh_check_off(path, probe);
  if (!rc && !fseek(probe, 0, SEEK_SET)) rc = ar_mesh_check_obj(path, probe);
  if (!rc && !fseek(probe, 0, SEEK_SET)) rc = ar_mesh_check_stl(path, probe);
  fclose(probe);
  if (rc) return rc;
  const struct aiScene *s =
      aiImportFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!s || !s->mRootNode || (s->mFlags & AI_SCENE_FLAGS_INCOMPLETE)) {
    ar_log(AR_LOG_ERROR, "%s: not a mesh assimp can read: %s", path, aiGetErrorString());
    if (s) aiReleaseImport(s);
    return AR_EFORMAT;
  }
  long nv = 0, nt = 0;
  bool normals = true;
  count_node(s, s->mRootNode, &nv, &nt, &normals);
  if (nt == 0 || nt > AR_MESH_MAX_TRIANGLES || nv > 3L * AR_MESH_MAX_TRIANGLES) {
    ar_log(AR_LOG_ERROR, "%s: %ld triangles (a mesh has 1..%d)", path, nt, AR_MESH_MAX_TRIANGLES);
    aiReleaseImport(s);
    return nt == 0 ? AR_EFORMAT : AR_ERANGE;
  }
  rc = allocate(out, (int)nv, (int)nt);
  if (!rc) {
    struct aiMatrix4x4 identity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    gather g = {.scene = s, .m = out, .all_normals = normals};
    gather_node(&g, s->mRootNode, identity);
    out->n_triangles = g.t;
    rc = clean(out, normals, true, crease_deg);
  }
  aiReleaseImport(s);
  if (rc) {
    ar_log(AR_LOG_ERROR, "%s: no usable mesh in it", path);
    ar_mesh_free(out);
  } else if (out->dropped_invalid || out->dropped_degenerate) {
    ar_log(AR_LOG_INFO, "%s: %d invalid and %d degenerate triangles dropped", path, out->dropped_invalid,
           out->dropped_degenerate);
  }
  if (!rc && out->turned_right_side_out)
    ar_log(AR_LOG_WARN, "%s: a closed solid wound inside out (negative volume): turned the right way", path);
  return rc;
}

/* >>geometry ---------------------------------------------------------------------------------- */

static double det3(const double *T) { /* of the 3x3 part of a row-major 4x4 */
  return T[0] * (T[5] * T[10] - T[6] * T[9]) - T[1] * (T[4] * T[10] - T[6] * T[8]) + T[2] * (T[4] * T[9] - T[5] * T[8]);
}

int ar_mesh_transform(ar_mesh *m, const double T[16]) {
  for (int i = 0; i < 16; i++)
    if (!isfinite(T[i])) return AR_EINVAL;
  double d = det3(T);
  if (!(fabs(d) > 1e-12)) return AR_EINVAL;
  double inv_t[9]; /* the inverse transpose of the 3x3 part: the cofactors over the determinant */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      inv_t[3 * i + j] = (T[4 * i1 + j1] * T[4 * i2 + j2] - T[4 * i1 + j2] * T[4 * i2 + j1]) / d;
    }
  for (int v = 0; v < m->n_vertices; v++) {
    float *p = &m->positions[3 * v], *n = &m->normals[3 * v];
    double q[3], r[3];
    for (int k = 0; k < 3; k++) {
      q[k] = T[4 * k] * p[0] + T[4 * k + 1] * p[1] + T[4 * k + 2] * p[2] + T[4 * k + 3];
      r[k] = inv_t[3 * k] * n[0] + inv_t[3 * k + 1] * n[1] + inv_t[3 * k + 2] * n[2];
    }
    double len = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (int k = 0; k < 3; k++) p[k] = (float)q[k], n[k] = (float)(r[k] / len);
  }
  m->grid_nx = m->grid_ny = 0; /* moved: no longer the axis-aligned grid */
  free(m->transfer);            /* directional: baked for the old orientation */
  m->transfer = NULL;
  if (d < 0) /* a mirror turns the winding inside out */
    for (int t = 0; t < m->n_triangles; t++) {
      uint32_t s = m->indices[3 * t + 1];
      m->indices[3 * t + 1] = m->indices[3 * t + 2];
      m->indices[3 * t + 2] = s;
    }
  m->revision++;
  return AR_OK;
}

void ar_mesh_bounds(const ar_mesh *m, double b[6]) {
  for (int k = 0; k < 3; k++) b[k] = INFINITY, b[3 + k] = -INFINITY;
  for (int v = 0; v < m->n_vertices; v++)
    for (int k = 0; k < 3; k++) {
      b[k] = fmin(b[k], m->positions[3 * v + k]);
      b[3 + k] = fmax(b[3 + k], m->positions[3 * v + k]);
    }
}

double ar_mesh_mean_edge(const ar_mesh *m) {
  double sum = 0;
  for (int t = 0; t < m->n_triangles; t++)
    for (int e = 0; e < 3; e++) {
      const float *a = &m->positions[3 * m->indices[3 * t + e]], *b = &m->positions[3 * m->indices[3 * t + (e + 1) % 3]];
      sum += sqrt((double)(a[0] - b[0]) * (a[0] - b[0]) + (double)(a[1] - b[1]) * (a[1] - b[1]) + (double)(a[2] - b[2]) * (a[2] - b[2]));
    }
  return m->n_triangles ? sum / (3.0 * m->n_triangles) : 0;
}

static int compare_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return (x > y) - (x < y);
}

typedef struct placed_vertex {
  float p[3];
  uint32_t index;
} placed_vertex;

static int compare_places(const void *a, const void *b) {
  const float *p = ((const placed_vertex *)a)->p, *q = ((const placed_vertex *)b)->p;
  for (int k = 0; k < 3; k++)
    if (p[k] != q[k]) return p[k] < q[k] ? -1 : 1;
  return 0;
}

/* For each vertex, one vertex at the same place: a seam's or a hard edge's copies are one. */
static uint32_t *weld_by_position(const ar_mesh *m) {
  placed_vertex *order = malloc(sizeof *order * (size_t)m->n_vertices);
  uint32_t *same = malloc(sizeof *same * (size_t)m->n_vertices);
  if (order && same) {
    for (int v = 0; v < m->n_vertices; v++) {
      memcpy(order[v].p, &m->positions[3 * v], sizeof order[v].p);
      order[v].index = (uint32_t)v;
    }
    qsort(order, (size_t)m->n_vertices, sizeof *order, compare_places);
    for (int i = 0; i < m->n_vertices; i++)
      same[order[i].index] = i > 0 && !compare_places(&order[i - 1], &order[i]) ? same[order[i - 1].index] : order[i].index;
  } else {
    free(same);
    same = NULL;
  }
  free(order);
  return same;
}

static uint64_t edge_key(uint32_t from, uint32_t to) { return (uint64_t)from << 32 | to; }

/* Each directed edge (between welded vertices) once, and its reverse there too. */
static bool edges_paired(const ar_mesh *m) {
  size_t n = 3 * (size_t)m->n_triangles;
  uint64_t *edges = malloc(n * sizeof *edges);
  uint32_t *same = weld_by_position(m);
  bool paired = edges && same;
  for (size_t e = 0; paired && e < n; e++)
    edges[e] = edge_key(same[m->indices[e]], same[m->indices[e - e % 3 + (e + 1) % 3]]);
  if (paired) qsort(edges, n, sizeof *edges, compare_u64);
  for (size_t e = 0; e < n && paired; e++) {
    uint64_t reverse = edge_key((uint32_t)edges[e], (uint32_t)(edges[e] >> 32));
    paired = (e + 1 == n || edges[e + 1] != edges[e]) && bsearch(&reverse, edges, n, sizeof *edges, compare_u64);
  }
  free(edges);
  free(same);
  return paired;
}

static double signed_volume(const ar_mesh *m) {
  double v = 0;
  for (int t = 0; t < m->n_triangles; t++) {
    const float *a = &m->positions[3 * m->indices[3 * t]], *b = &m->positions[3 * m->indices[3 * t + 1]],
                *c = &m->positions[3 * m->indices[3 * t + 2]];
    v += (double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) - (double)a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
         (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0]);
  }
  return v / 6;
}

bool ar_mesh_is_closed_solid(const ar_mesh *m) {
  return m->n_triangles >= 4 && m->grid_nx == 0 && edges_paired(m) && signed_volume(m) > 0;
}

uint64_t ar_mesh_hash(const ar_mesh *m) {
  /* the basis one digit short of FNV's (AR_FNV1A_BASIS) since the first caches: kept, their keys hold */
  uint64_t h = ar_fnv1a(1469598103934665603ull, m->positions, sizeof(float) * 3 * (size_t)m->n_vertices);
  return ar_fnv1a(h, m->indices, sizeof(uint32_t) * 3 * (size_t)m->n_triangles);
}

int ar_mesh_plane(double x0, double y0, double x1, double y1, double z, int nx, int ny, ar_mesh *out) {
  if (nx < 1 || ny < 1 || nx > 4096 || ny > 4096 || !(x1 > x0) || !(y1 > y0) || !isfinite(z)) return AR_EINVAL;
  int rc = allocate(out, (nx + 1) * (ny + 1), 2 * nx * ny);
  if (rc) return rc;
  for (int j = 0; j <= ny; j++)
    for (int i = 0; i <= nx; i++) {
      int v = j * (nx + 1) + i;
      float *p = &out->positions[3 * v], *n = &out->normals[3 * v];
      p[0] = (float)(x0 + (x1 - x0) * i / nx), p[1] = (float)(y0 + (y1 - y0) * j / ny), p[2] = (float)z;
      n[0] = 0, n[1] = 0, n[2] = 1;
    }
  int t = 0;
  for (int j = 0; j < ny; j++)
    for (int i = 0; i < nx; i++) {
      uint32_t a = (uint32_t)(j * (nx + 1) + i), b = a + 1, c = a + (uint32_t)nx + 1, d = c + 1;
      uint32_t quad[6] = {a, b, d, a, d, c};
      memcpy(&out->indices[3 * t], quad, sizeof quad);
      t += 2;
    }
  out->grid_nx = nx, out->grid_ny = ny, out->grid_z = z;
  out->grid_extent[0] = x0, out->grid_extent[1] = y0, out->grid_extent[2] = x1, out->grid_extent[3] = y1;
  return AR_OK;
}

/* Bilinear over a grid plane's vertices: n floats per vertex of values at (x, y) into out. */
static void grid_bilinear(const ar_mesh *m, const float *values, int n, double x, double y, double *out) {
  const double *e = m->grid_extent;
  double u = (x - e[0]) / (e[2] - e[0]) * m->grid_nx, v = (y - e[1]) / (e[3] - e[1]) * m->grid_ny;
  u = fmin(fmax(u, 0), m->grid_nx), v = fmin(fmax(v, 0), m->grid_ny);
  int i = (int)fmin(floor(u), m->grid_nx - 1), j = (int)fmin(floor(v), m->grid_ny - 1);
  double fu = u - i, fv = v - j;
  const float *a = &values[(size_t)n * (size_t)(j * (m->grid_nx + 1) + i)], *b = a + (size_t)n * (size_t)(m->grid_nx + 1);
  for (int k = 0; k < n; k++) out[k] = (1 - fv) * ((1 - fu) * a[k] + fu * a[n + k]) + fv * ((1 - fu) * b[k] + fu * b[n + k]);
}

double ar_mesh_grid_ao(const ar_mesh *m, double x, double y) {
  if (!m->ao) return 1;
  double ao;
  grid_bilinear(m, m->ao, 1, x, y, &ao);
  return ao;
}

bool ar_mesh_grid_transfer(const ar_mesh *m, double x, double y, double out[AR_TRANSFER_FLOATS]) {
  if (!m->transfer || m->grid_nx < 1) return false;
  grid_bilinear(m, m->transfer, AR_TRANSFER_FLOATS, x, y, out);
  return true;
}

int ar_mesh_box(const double min[3], const double max[3], bool inward, ar_mesh *out) {
  for (int k = 0; k < 3; k++)
    if (!(max[k] > min[k]) || !isfinite(min[k]) || !isfinite(max[k])) return AR_EINVAL;
  int rc = allocate(out, 24, 12);
  if (rc) return rc;
  for (int face = 0; face < 6; face++) {
    int axis = face / 2, u = (axis + 1) % 3, w = (axis + 2) % 3;
    double sign = face % 2 ? 1 : -1;
    static const int corners[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int c = 0; c < 4; c++) {
      float *p = &out->positions[3 * (4 * face + c)], *n = &out->normals[3 * (4 * face + c)];
      p[axis] = (float)(sign > 0 ? max[axis] : min[axis]);
      p[u] = (float)(corners[c][0] ? max[u] : min[u]);
      p[w] = (float)(corners[c][1] ? max[w] : min[w]);
      n[0] = n[1] = n[2] = 0;
      n[axis] = (float)(inward ? -sign : sign);
    }
    /* (u, w, axis) is right-handed: counter-clockwise in (u, w) faces +axis. */
    bool ccw = (sign > 0) != inward;
    uint32_t b = (uint32_t)(4 * face);
    uint32_t tri[6] = {b, b + 1, b + 2, b, b + 2, b + 3};
    if (!ccw) tri[1] = b + 2, tri[2] = b + 1, tri[4] = b + 3, tri[5] = b + 2;
    memcpy(&out->indices[6 * face], tri, sizeof tri);
  }
  return AR_OK;
}

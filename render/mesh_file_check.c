/* Mesh files checked before assimp reads them. A PLY file's body against its header: assimp 5.2 crashes on a cut
 * binary body and on a face index past the vertices, and allocates what a lying element count says
 * (16 GB for a count of 10^8 in a file of 300 bytes). Here every element's items are walked as the
 * header lays them out (binary: little or big endian; ASCII: one item a line), so that the file must
 * hold exactly what it declares, each list is at most MAX_LIST long, and every vertex index is one of
 * the vertices. Nothing is allocated in proportion to what the header claims. */
#include "mesh_internal.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define MAX_ELEMENTS 16
#define MAX_PROPERTIES 64
#define MAX_LIST 255 /* a face of more corners is no mesh a user renders (and assimp's fan) */

typedef struct ply_property {
  bool list, is_index;
  int count_size, size; /* bytes (binary): the list's count, the value */
  bool count_signed, value_signed, value_float;
} ply_property;

typedef struct ply_element {
  char name[64];
  uint64_t count;
  int n_properties;
  ply_property properties[MAX_PROPERTIES];
} ply_element;

typedef struct ply_layout {
  enum { PLY_ASCII, PLY_LITTLE, PLY_BIG } format;
  int n_elements;
  ply_element elements[MAX_ELEMENTS];
  uint64_t vertices;
} ply_layout;

/* A PLY type's size and kind; 0 for an unknown name. */
static int type_size(const char *t, bool *is_signed, bool *is_float) {
  static const struct { const char *name; int size; bool s, f; } types[] = {
      {"char", 1, true, false},   {"uchar", 1, false, false}, {"short", 2, true, false},   {"ushort", 2, false, false},
      {"int", 4, true, false},    {"uint", 4, false, false},  {"float", 4, true, true},    {"double", 8, true, true},
      {"int8", 1, true, false},   {"uint8", 1, false, false}, {"int16", 2, true, false},   {"uint16", 2, false, false},
      {"int32", 4, true, false},  {"uint32", 4, false, false}, {"float32", 4, true, true}, {"float64", 8, true, true}};
  for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
    if (!strcmp(t, types[i].name)) return *is_signed = types[i].s, *is_float = types[i].f, types[i].size;
  return 0;
}

static int read_layout_line(ply_layout *l, const char *line) {
  char w[5][64];
  int n = sscanf(line, "%63s %63s %63s %63s %63s", w[0], w[1], w[2], w[3], w[4]);
  if (n >= 2 && !strcmp(w[0], "format"))
    l->format = !strcmp(w[1], "ascii") ? PLY_ASCII : !strcmp(w[1], "binary_big_endian") ? PLY_BIG : PLY_LITTLE;
  if (n == 3 && !strcmp(w[0], "element")) {
    if (l->n_elements == MAX_ELEMENTS) return AR_ERANGE;
    ply_element *e = &l->elements[l->n_elements++];
    snprintf(e->name, sizeof e->name, "%s", w[1]);
    e->count = strtoull(w[2], NULL, 10), e->n_properties = 0;
    if (!strcmp(e->name, "vertex")) l->vertices = e->count;
  }
  if (n >= 3 && !strcmp(w[0], "property")) {
    if (l->n_elements == 0) return AR_EFORMAT;
    ply_element *e = &l->elements[l->n_elements - 1];
    if (e->n_properties == MAX_PROPERTIES) return AR_ERANGE;
    ply_property *p = &e->properties[e->n_properties++];
    bool list = !strcmp(w[1], "list"), f;
    *p = (ply_property){.list = list};
    if (list) p->count_size = type_size(w[2], &p->count_signed, &f), p->size = type_size(w[3], &p->value_signed, &p->value_float);
    else p->size = type_size(w[1], &p->value_signed, &p->value_float);
    const char *name = list ? w[4] : w[2];
    p->is_index = list && !strcmp(e->name, "face") && (!strcmp(name, "vertex_indices") || !strcmp(name, "vertex_index"));
    if (!p->size || (list && !p->count_size)) return AR_EFORMAT;
  }
  return AR_OK;
}

/* A binary value as a double (an integer exactly). */
static double binary_value(const uint8_t *b, int size, bool is_signed, bool is_float, bool big) {
  uint8_t v[8];
  for (int i = 0; i < size; i++) v[i] = big ? b[size - 1 - i] : b[i];
  if (is_float) {
    if (size == 4) { float x; memcpy(&x, v, 4); return x; }
    double x; memcpy(&x, v, 8); return x;
  }
  uint64_t u = 0;
  for (int i = size - 1; i >= 0; i--) u = u << 8 | v[i];
  if (is_signed && size < 8 && (u >> (8 * size - 1) & 1)) return (double)(int64_t)(u | ~0ull << (8 * size));
  return is_signed ? (double)(int64_t)u : (double)u;
}

static int fail(const char *path, const char *what, const char *element, uint64_t item) {
  ar_log(AR_LOG_ERROR, "%s: PLY %s (element '%s', item %llu)", path, what, element, (unsigned long long)item);
  return AR_EFORMAT;
}

/* One list of a binary item: its count, then its values (vertex indices checked). */
static int binary_list(FILE *f, const ply_layout *l, const ply_property *p, const char *path, const ply_element *e, uint64_t i) {
  uint8_t b[8 * MAX_LIST];
  if (fread(b, (size_t)p->count_size, 1, f) != 1) return fail(path, "body ends inside a list's count", e->name, i);
  double k = binary_value(b, p->count_size, p->count_signed, false, l->format == PLY_BIG);
  if (!(k >= 0 && k <= MAX_LIST)) return fail(path, "list longer than 255 or negative", e->name, i);
  size_t bytes = (size_t)k * (size_t)p->size;
  if (bytes && fread(b, bytes, 1, f) != 1) return fail(path, "body ends inside a list", e->name, i);
  for (int j = 0; p->is_index && j < (int)k; j++) {
    double v = binary_value(b + j * p->size, p->size, p->value_signed, p->value_float, l->format == PLY_BIG);
    if (!(v >= 0 && v < (double)l->vertices && v == floor(v))) return fail(path, "face index not one of the vertices", e->name, i);
  }
  return AR_OK;
}

static int check_binary(FILE *f, const ply_layout *l, const char *path, long remaining) {
  for (int n = 0; n < l->n_elements; n++) {
    const ply_element *e = &l->elements[n];
    long fixed = 0;
    bool lists = false;
    for (int k = 0; k < e->n_properties; k++) lists |= e->properties[k].list, fixed += e->properties[k].list ? 0 : e->properties[k].size;
    if (!lists) { /* fixed-size items: the bytes they need, skipped */
      if ((double)e->count * (double)fixed > (double)(remaining - ftell(f)))
        return fail(path, "body shorter than its items need", e->name, e->count);
      if (fseek(f, (long)(e->count * (uint64_t)fixed), SEEK_CUR)) return AR_EIO;
      continue;
    }
    if ((double)e->count > (double)(remaining - ftell(f))) return fail(path, "element count larger than the file", e->name, e->count);
    for (uint64_t i = 0; i < e->count; i++)
      for (int k = 0; k < e->n_properties; k++) {
        const ply_property *p = &e->properties[k];
        uint8_t b[8];
        if (p->list) {
          int rc = binary_list(f, l, p, path, e, i);
          if (rc) return rc;
        } else if (fread(b, (size_t)p->size, 1, f) != 1) {
          return fail(path, "body ends inside an item", e->name, i);
        }
      }
  }
  if (remaining - ftell(f) > 2) return fail(path, "body longer than its items (a count that lies)", "end", 0);
  return AR_OK;
}

/* One ASCII item (a line): as many numbers as its properties say, lists by their counts. */
static int ascii_item(const char *line, const ply_layout *l, const ply_element *e, const char *path, uint64_t i) {
  const char *s = line;
  for (int k = 0; k < e->n_properties; k++) {
    const ply_property *p = &e->properties[k];
    char *end;
    double v = strtod(s, &end);
    if (end == s) return fail(path, "line with fewer numbers than its properties", e->name, i);
    s = end;
    if (!p->list) continue;
    if (!(v >= 0 && v <= MAX_LIST && v == floor(v))) return fail(path, "list longer than 255 or not a count", e->name, i);
    for (int j = 0; j < (int)v; j++) {
      double x = strtod(s, &end);
      if (end == s) return fail(path, "list with fewer values than its count", e->name, i);
      if (p->is_index && !(x >= 0 && x < (double)l->vertices && x == floor(x)))
        return fail(path, "face index not one of the vertices", e->name, i);
      s = end;
    }
  }
  while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') s++;
  return *s ? fail(path, "line with more numbers than its properties", e->name, i) : AR_OK;
}

static int check_ascii(FILE *f, const ply_layout *l, const char *path) {
  char *line = NULL;
  size_t cap = 0;
  int rc = AR_OK;
  for (int n = 0; n < l->n_elements && !rc; n++)
    for (uint64_t i = 0; i < l->elements[n].count && !rc; i++) {
      if (getline(&line, &cap, f) < 0) rc = fail(path, "body ends before its items do (a count that lies)", l->elements[n].name, i);
      else rc = ascii_item(line, l, &l->elements[n], path, i);
    }
  while (!rc && getline(&line, &cap, f) >= 0)
    if (line[strspn(line, " \t\r\n")]) rc = fail(path, "body longer than its items (a count that lies)", "end", 0);
  free(line);
  return rc;
}

int ar_mesh_check_ply_body(const char *path, FILE *f, const char *const *header_lines, int n_lines) {
  ply_layout l = {.format = PLY_LITTLE};
  for (int i = 0; i < n_lines; i++)
    if (read_layout_line(&l, header_lines[i])) {
      ar_log(AR_LOG_ERROR, "%s: PLY header with more than %d elements or %d properties, or a property of no element", path,
             MAX_ELEMENTS, MAX_PROPERTIES);
      return AR_EFORMAT;
    }
  long body = ftell(f);
  if (body < 0 || fseek(f, 0, SEEK_END)) return AR_EIO;
  long end = ftell(f);
  if (fseek(f, body, SEEK_SET)) return AR_EIO;
  return l.format == PLY_ASCII ? check_ascii(f, &l, path) : check_binary(f, &l, path, end);
}

/* >>OFF ------------------------------------------------------------------------------------------ */

/* The next line that is not blank or a comment; false at the end. */
static bool off_line(FILE *f, char **line, size_t *cap) {
  while (getline(line, cap, f) >= 0) {
    char *s = *line + strspn(*line, " \t\r\n");
    if (*s && *s != '#') return true;
  }
  return false;
}

/* Reads up to max numbers from s; returns how many. */
static int numbers(const char *s, double *v, int max) {
  int n = 0;
  char *end;
  for (double x; n < max && (x = strtod(s, &end), end != s); s = end) v[n++] = x;
  return n;
}

static int off_fail(const char *path, const char *what, long line) {
  ar_log(AR_LOG_ERROR, "%s: OFF %s (line %ld)", path, what, line);
  return AR_EFORMAT;
}

/* Its counts, then that many vertex lines (3 numbers or more: colours may follow) and face lines (a
 * count of at most MAX_LIST, then as many indices of vertices). */
static int check_off_body(const char *path, FILE *f, char **line, size_t *cap, const char *after) {
  long at = 1;
  double head[3];
  int got = numbers(after, head, 3);
  if (got < 2) {
    if (!off_line(f, line, cap)) return off_fail(path, "file ends before its counts", at);
    at++, got = numbers(*line, head, 3);
  }
  if (got < 2 || !(head[0] >= 0 && head[1] >= 0 && head[0] == floor(head[0]) && head[1] == floor(head[1])))
    return off_fail(path, "counts are not 'vertices faces [edges]'", at);
  double v[3 + MAX_LIST + 1];
  for (double i = 0; i < head[0]; i++, at++)
    if (!off_line(f, line, cap)) return off_fail(path, "file ends before its vertices do (a count that lies)", at);
    else if (numbers(*line, v, 3) < 3) return off_fail(path, "vertex line without 3 numbers", at);
  for (double i = 0; i < head[1]; i++, at++) {
    if (!off_line(f, line, cap)) return off_fail(path, "file ends before its faces do (a count that lies)", at);
    int n = numbers(*line, v, MAX_LIST + 2);
    if (n < 1 || !(v[0] >= 1 && v[0] <= MAX_LIST && v[0] == floor(v[0]))) return off_fail(path, "face without a count of 1..255", at);
    if (n < 1 + (int)v[0]) return off_fail(path, "face with fewer indices than its count", at);
    for (int k = 1; k <= (int)v[0]; k++)
      if (!(v[k] >= 0 && v[k] < head[0] && v[k] == floor(v[k]))) return off_fail(path, "face index not one of the vertices", at);
  }
  return AR_OK;
}

int ar_mesh_check_off(const char *path, FILE *f) {
  char *line = NULL;
  size_t cap = 0;
  int rc = AR_OK;
  if (off_line(f, &line, &cap)) { /* an OFF file's first word is OFF (COFF, NOFF, STOFF: with colours, normals) */
    const char *word = line + strspn(line, " \t");
    size_t len = strcspn(word, " \t\r\n");
    if (len >= 3 && len <= 8 && !strncmp(word + len - 3, "OFF", 3)) rc = check_off_body(path, f, &line, &cap, word + len);
  }
  free(line);
  return rc;
}

/* >>OBJ ---------------------------------------------------------------------------------------- */

int ar_mesh_check_obj(const char *path, FILE *f) {
  const char *dot = strrchr(path, '.');
  if (!dot || strcasecmp(dot, ".obj") != 0) return AR_OK;
  char *line = NULL;
  size_t cap = 0;
  int rc = AR_OK;
  for (long number = 1; rc == AR_OK && getline(&line, &cap, f) > 0; number++) {
    if (line[0] != 'f' || (line[1] != ' ' && line[1] != '\t')) continue;
    long corners = 0;
    for (const char *p = line + 1; *p;) {
      p += strspn(p, " \t\r\n");
      if (!*p || *p == '#') break;
      corners++;
      p += strcspn(p, " \t\r\n");
    }
    if (corners > AR_MESH_MAX_FACE_CORNERS) {
      ar_log(AR_LOG_ERROR, "%s:%ld: a face of %ld corners, more than %d (assimp's triangulation takes the square of the "
             "count: split it)", path, number, corners, AR_MESH_MAX_FACE_CORNERS);
      rc = AR_ERANGE;
    }
  }
  free(line);
  return rc;
}

/* >>ASCII STL ---------------------------------------------------------------------------------- */

/* The next whitespace-separated word of f into w (at most size - 1 bytes); false at the end. */
static bool stl_word(FILE *f, char *w, size_t size, long *line) {
  int c;
  while ((c = fgetc(f)) != EOF && (c == ' ' || c == '\t' || c == '\r' || c == '\n')) *line += c == '\n';
  size_t n = 0;
  for (; c != EOF && c != ' ' && c != '\t' && c != '\r' && c != '\n'; c = fgetc(f))
    if (n + 1 < size) w[n++] = (char)c;
  if (c == '\n') ungetc(c, f);
  w[n] = 0;
  return n > 0;
}

static bool stl_number(FILE *f, long *line) {
  char w[64], *end;
  if (!stl_word(f, w, sizeof w, line)) return false;
  double v = strtod(w, &end);
  return end != w && !*end && isfinite(v);
}

static int stl_fail(const char *path, long line, const char *what) {
  ar_log(AR_LOG_ERROR, "%s:%ld: not an ASCII STL assimp can be given: %s", path, line, what);
  return AR_EFORMAT;
}

/* solid NAME, then facets of "facet normal N N N / outer loop / vertex X Y Z (3 times) / endloop /
 * endfacet", then endsolid: assimp 5.2's parser leaks what it built of a file that breaks this. */
static int check_stl_facets(const char *path, FILE *f) {
  char w[64];
  long line = 1;
  while (stl_word(f, w, sizeof w, &line) && strcmp(w, "facet") != 0 && strcmp(w, "endsolid") != 0) {
  } /* the solid's name */
  for (long facets = 0;; facets++) {
    if (strcmp(w, "endsolid") == 0) return facets ? AR_OK : stl_fail(path, line, "no facet");
    if (strcmp(w, "facet") != 0) return stl_fail(path, line, "a facet or endsolid expected");
    if (!stl_word(f, w, sizeof w, &line) || strcmp(w, "normal") != 0) return stl_fail(path, line, "'facet normal' expected");
    for (int k = 0; k < 3; k++)
      if (!stl_number(f, &line)) return stl_fail(path, line, "a normal of 3 finite numbers expected");
    if (!stl_word(f, w, sizeof w, &line) || strcmp(w, "outer") || !stl_word(f, w, sizeof w, &line) || strcmp(w, "loop"))
      return stl_fail(path, line, "'outer loop' expected");
    for (int v = 0; v < 3; v++) {
      if (!stl_word(f, w, sizeof w, &line) || strcmp(w, "vertex") != 0) return stl_fail(path, line, "3 vertices per facet expected");
      for (int k = 0; k < 3; k++)
        if (!stl_number(f, &line)) return stl_fail(path, line, "a vertex of 3 finite numbers expected");
    }
    if (!stl_word(f, w, sizeof w, &line) || strcmp(w, "endloop")) return stl_fail(path, line, "'endloop' after 3 vertices expected");
    if (!stl_word(f, w, sizeof w, &line) || strcmp(w, "endfacet")) return stl_fail(path, line, "'endfacet' expected");
    if (!stl_word(f, w, sizeof w, &line)) return stl_fail(path, line, "the file ends before 'endsolid'");
  }
}

int ar_mesh_check_stl(const char *path, FILE *f) {
  /* as assimp 5.2 tells them apart: binary when the size is 84 + 50 x the count at byte 80, else ASCII
   * when "solid" follows the first spaces and tabs */
  unsigned char head[84];
  size_t n = fread(head, 1, sizeof head, f);
  if (fseek(f, 0, SEEK_END)) return AR_EIO;
  long size = ftell(f);
  uint32_t count = n == 84 ? (uint32_t)head[80] | (uint32_t)head[81] << 8 | (uint32_t)head[82] << 16 | (uint32_t)head[83] << 24 : 0;
  if (n == 84 && (uint64_t)size == 84 + 50 * (uint64_t)count) return AR_OK; /* binary: assimp reads it whole */
  size_t at = strspn((const char *)head, " \t");
  if (at + 5 > n || strncmp((const char *)head + at, "solid", 5) != 0) return AR_OK; /* not STL: another format */
  if (fseek(f, (long)(at + 5), SEEK_SET)) return AR_EIO;
  return check_stl_facets(path, f);
}

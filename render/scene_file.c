/* The scene file (YAML, board frame; docs/scene-file.md): virtual objects, the table, boxes, effect
 * overrides. Every refusal names the file, the line and the key. */
#include "arrender.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

typedef struct doc {
  yaml_document_t d;
  const char *path;
} doc;

static int fail(doc *y, yaml_node_t *at, const char *key, const char *what) {
  ar_log(AR_LOG_ERROR, "%s:%zu: key '%s': %s", y->path, at ? at->start_mark.line + 1 : 0, key, what);
  return AR_EFORMAT;
}

static yaml_node_t *node(doc *y, yaml_node_item_t id) { return yaml_document_get_node(&y->d, id); }

static const char *scalar(yaml_node_t *n) {
  return n && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

/* Every key of map must be one of allowed (a typo is an error, not a silent default). */
static int known_keys(doc *y, yaml_node_t *map, const char *where, const char *const *allowed) {
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    const char *k = scalar(node(y, p->key));
    bool ok = false;
    for (int i = 0; k && allowed[i]; i++) ok |= strcmp(k, allowed[i]) == 0;
    if (!ok) {
      char key[160];
      snprintf(key, sizeof key, "%s%s", where, k ? k : "?");
      return fail(y, node(y, p->key), key, "unknown key");
    }
  }
  return AR_OK;
}

static yaml_node_t *get(doc *y, yaml_node_t *map, const char *key) {
  if (!map || map->type != YAML_MAPPING_NODE) return NULL;
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    const char *k = scalar(node(y, p->key));
    if (k && strcmp(k, key) == 0) return node(y, p->value);
  }
  return NULL;
}

static int number(doc *y, yaml_node_t *n, const char *key, double lo, double hi, double *out) {
  const char *s = scalar(n);
  char *end;
  if (!s) return fail(y, n, key, "must be a number");
  *out = strtod(s, &end);
  if (end == s || *end || !isfinite(*out)) return fail(y, n, key, "is not a finite number");
  if (*out < lo || *out > hi) {
    char what[96];
    snprintf(what, sizeof what, "%g lies outside %g..%g", *out, lo, hi);
    return fail(y, n, key, what);
  }
  return AR_OK;
}

/* A list of exactly count numbers within lo..hi. */
static int numbers(doc *y, yaml_node_t *n, const char *key, int count, double lo, double hi, double *out) {
  if (!n || n->type != YAML_SEQUENCE_NODE || n->data.sequence.items.top - n->data.sequence.items.start != count) {
    char what[64];
    snprintf(what, sizeof what, "must be a list of %d numbers", count);
    return fail(y, n, key, what);
  }
  for (int i = 0; i < count; i++) {
    int rc = number(y, node(y, n->data.sequence.items.start[i]), key, lo, hi, &out[i]);
    if (rc) return rc;
  }
  return AR_OK;
}

static int boolean(doc *y, yaml_node_t *n, const char *key, bool *out) {
  const char *s = scalar(n);
  if (s && (strcmp(s, "true") == 0 || strcmp(s, "false") == 0)) {
    *out = s[0] == 't';
    return AR_OK;
  }
  return fail(y, n, key, "must be true or false");
}

static int material(doc *y, yaml_node_t *n, const char *key, ar_material *m) {
  *m = (ar_material){.diffuse = {0.5, 0.5, 0.5}, .specular = 0, .exponent = 1};
  if (!n) return AR_OK;
  if (n->type != YAML_MAPPING_NODE) return fail(y, n, key, "must be a mapping (diffuse, specular, exponent)");
  char k[160];
  static const char *const allowed[] = {"diffuse", "specular", "exponent", NULL};
  snprintf(k, sizeof k, "%s.", key);
  int rc = known_keys(y, n, k, allowed);
  yaml_node_t *v;
  if (!rc && (v = get(y, n, "diffuse"))) rc = numbers(y, v, (snprintf(k, sizeof k, "%s.diffuse", key), k), 3, 0, 1, m->diffuse);
  if (!rc && (v = get(y, n, "specular"))) rc = number(y, v, (snprintf(k, sizeof k, "%s.specular", key), k), 0, 1, &m->specular);
  if (!rc && (v = get(y, n, "exponent"))) rc = number(y, v, (snprintf(k, sizeof k, "%s.exponent", key), k), 0, 1e6, &m->exponent);
  if (rc) return rc;
  for (int c = 0; c < 3; c++)
    if (m->diffuse[c] + m->specular > 1) return fail(y, n, key, "diffuse + specular exceeds 1 (it would make light)");
  return AR_OK;
}

/* R = Rz Ry Rx of Euler angles in degrees (x first). */
static void euler(const double deg[3], double R[9]) {
  double a = deg[0] * M_PI / 180, b = deg[1] * M_PI / 180, c = deg[2] * M_PI / 180;
  double ca = cos(a), sa = sin(a), cb = cos(b), sb = sin(b), cc = cos(c), sc = sin(c);
  double m[9] = {cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa,
                 sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa,
                 -sb, cb * sa, cb * ca};
  memcpy(R, m, sizeof m);
}

/* A similarity: rotation x uniform scale > 0, no shear, bottom row 0 0 0 1. */
static bool similarity(const double T[16]) {
  if (T[12] != 0 || T[13] != 0 || T[14] != 0 || T[15] != 1) return false;
  double s2 = T[0] * T[0] + T[4] * T[4] + T[8] * T[8];
  if (!(s2 > 1e-12)) return false;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double d = T[i] * T[j] + T[4 + i] * T[4 + j] + T[8 + i] * T[8 + j];
      if (fabs(d - (i == j ? s2 : 0)) > 1e-6 * s2) return false;
    }
  double det = T[0] * (T[5] * T[10] - T[6] * T[9]) - T[1] * (T[4] * T[10] - T[6] * T[8]) + T[2] * (T[4] * T[9] - T[5] * T[8]);
  return det > 0;
}

static int transform(doc *y, yaml_node_t *n, const char *key, double T[16]) {
  static const double identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  memcpy(T, identity, sizeof identity);
  if (!n) return AR_OK;
  if (n->type != YAML_MAPPING_NODE) return fail(y, n, key, "must be a mapping (matrix, or rotate_deg, scale, translate)");
  char k[160];
  snprintf(k, sizeof k, "%s.", key);
  static const char *const allowed[] = {"matrix", "rotate_deg", "scale", "translate", NULL};
  int rc = known_keys(y, n, k, allowed);
  if (rc) return rc;
  yaml_node_t *m = get(y, n, "matrix");
  if (m) {
    if (get(y, n, "rotate_deg") || get(y, n, "scale") || get(y, n, "translate"))
      return fail(y, n, key, "give either matrix or rotate_deg/scale/translate");
    rc = numbers(y, m, (snprintf(k, sizeof k, "%s.matrix", key), k), 16, -1e6, 1e6, T);
    if (!rc && !similarity(T)) return fail(y, m, k, "is not a rotation times a uniform scale with a 0 0 0 1 last row");
    return rc;
  }
  double deg[3] = {0, 0, 0}, scale = 1, t[3] = {0, 0, 0}, R[9];
  yaml_node_t *v;
  if ((v = get(y, n, "rotate_deg"))) rc = numbers(y, v, (snprintf(k, sizeof k, "%s.rotate_deg", key), k), 3, -3600, 3600, deg);
  if (!rc && (v = get(y, n, "scale"))) rc = number(y, v, (snprintf(k, sizeof k, "%s.scale", key), k), 1e-6, 1e6, &scale);
  if (!rc && (v = get(y, n, "translate"))) rc = numbers(y, v, (snprintf(k, sizeof k, "%s.translate", key), k), 3, -1e4, 1e4, t);
  if (rc) return rc;
  euler(deg, R);
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) T[4 * i + j] = scale * R[3 * i + j];
    T[4 * i + 3] = t[i];
  }
  return AR_OK;
}

/* The mesh path, relative to the scene file's folder unless absolute; it must exist. */
/* A file named relative to the scene file's folder, which must be a readable regular file. */
static int mesh_path(doc *y, yaml_node_t *n, const char *key, char *out, size_t size) {
  const char *s = scalar(n);
  if (!s || !*s) return fail(y, n, key, "must name a file");
  const char *slash = strrchr(y->path, '/');
  int len = s[0] == '/' || !slash ? snprintf(out, size, "%s", s)
                                  : snprintf(out, size, "%.*s/%s", (int)(slash - y->path), y->path, s);
  if (len < 0 || (size_t)len >= size) return fail(y, n, key, "the path is too long");
  FILE *f;
  if (ar_input_open(out, 0, &f)) return fail(y, n, key, "names no readable regular file");
  fclose(f);
  return AR_OK;
}

/* A turntable: deg_per_s (nonzero, at most 3600) about axis (default the board's z; any nonzero
 * direction, made unit). */
static int spin(doc *y, yaml_node_t *n, const char *key, ar_scene_object *o) {
  o->spin_deg_per_s = 0;
  o->spin_axis[0] = o->spin_axis[1] = 0, o->spin_axis[2] = 1;
  if (!n) return AR_OK;
  if (n->type != YAML_MAPPING_NODE) return fail(y, n, key, "must be a mapping (deg_per_s, axis)");
  char k[160];
  snprintf(k, sizeof k, "%s.", key);
  static const char *const allowed[] = {"deg_per_s", "axis", NULL};
  int rc = known_keys(y, n, k, allowed);
  yaml_node_t *v = get(y, n, "deg_per_s");
  if (!rc && !v) return fail(y, n, key, "needs deg_per_s");
  if (!rc) rc = number(y, v, (snprintf(k, sizeof k, "%s.deg_per_s", key), k), -3600, 3600, &o->spin_deg_per_s);
  if (!rc && o->spin_deg_per_s == 0) return fail(y, v, k, "must not be 0 (leave spin out for a still object)");
  if (!rc && (v = get(y, n, "axis"))) {
    rc = numbers(y, v, (snprintf(k, sizeof k, "%s.axis", key), k), 3, -1e3, 1e3, o->spin_axis);
    double len = sqrt(o->spin_axis[0] * o->spin_axis[0] + o->spin_axis[1] * o->spin_axis[1] + o->spin_axis[2] * o->spin_axis[2]);
    if (!rc && !(len > 1e-9)) return fail(y, v, k, "must be a direction, not 0 0 0");
    for (int i = 0; !rc && i < 3; i++) o->spin_axis[i] /= len;
  }
  return rc;
}

static int read_objects(doc *y, yaml_node_t *list, ar_scene_desc *s) {
  if (!list) return AR_OK;
  if (list->type != YAML_SEQUENCE_NODE) return fail(y, list, "objects", "must be a list");
  for (yaml_node_item_t *i = list->data.sequence.items.start; i < list->data.sequence.items.top; i++) {
    yaml_node_t *o = node(y, *i);
    char key[64];
    snprintf(key, sizeof key, "objects[%d]", s->n_objects);
    if (s->n_objects == AR_SCENE_MAX_OBJECTS) return fail(y, o, key, "too many objects");
    if (!o || o->type != YAML_MAPPING_NODE) return fail(y, o, key, "must be a mapping (mesh, transform, material)");
    char where[80];
    snprintf(where, sizeof where, "%s.", key);
    static const char *const allowed[] = {"mesh", "transform", "material", "spin", "crease_deg", NULL};
    ar_scene_object *dst = &s->objects[s->n_objects];
    char k[96];
    int rc = known_keys(y, o, where, allowed);
    if (!rc) rc = mesh_path(y, get(y, o, "mesh"), (snprintf(k, sizeof k, "%smesh", where), k), dst->mesh_path, sizeof dst->mesh_path);
    if (!rc) rc = transform(y, get(y, o, "transform"), (snprintf(k, sizeof k, "%stransform", where), k), dst->mesh_to_board);
    if (!rc) rc = material(y, get(y, o, "material"), (snprintf(k, sizeof k, "%smaterial", where), k), &dst->material);
    if (!rc) rc = spin(y, get(y, o, "spin"), (snprintf(k, sizeof k, "%sspin", where), k), dst);
    yaml_node_t *crease = get(y, o, "crease_deg");
    dst->crease_deg = 0;
    if (!rc && crease) rc = number(y, crease, (snprintf(k, sizeof k, "%screase_deg", where), k), 0.001, 180, &dst->crease_deg);
    if (rc) return rc;
    s->n_objects++;
  }
  return AR_OK;
}

static int read_table(doc *y, yaml_node_t *t, ar_scene_desc *s) {
  s->table_extent[0] = -0.25, s->table_extent[1] = -0.25, s->table_extent[2] = 0.5, s->table_extent[3] = 0.5;
  s->table_material = (ar_material){.diffuse = {0.5, 0.5, 0.5}};
  s->has_table = true;
  if (!t) return AR_OK;
  if (t->type != YAML_MAPPING_NODE) return fail(y, t, "table", "must be a mapping (extent, material or material_file, present)");
  static const char *const allowed[] = {"extent", "material", "material_file", "present", NULL};
  int rc = known_keys(y, t, "table.", allowed);
  yaml_node_t *v;
  if (!rc && (v = get(y, t, "present"))) rc = boolean(y, v, "table.present", &s->has_table);
  if (!rc && (v = get(y, t, "extent"))) {
    rc = numbers(y, v, "table.extent", 4, -100, 100, s->table_extent);
    if (!rc && !(s->table_extent[2] > s->table_extent[0] && s->table_extent[3] > s->table_extent[1]))
      return fail(y, v, "table.extent", "must be [x0, y0, x1, y1] with x1 > x0 and y1 > y0");
  }
  if (!rc && get(y, t, "material") && get(y, t, "material_file"))
    return fail(y, t, "table.material_file", "give the material or a material file, not both");
  if (!rc) rc = material(y, get(y, t, "material"), "table.material", &s->table_material);
  if (!rc && (v = get(y, t, "material_file"))) {
    char path[1024];
    rc = mesh_path(y, v, "table.material_file", path, sizeof path);
    if (!rc && ar_material_file_read(path, &s->table_material))
      return fail(y, v, "table.material_file", "is not a usable material file (see above)");
  }
  return rc;
}

static int read_phantoms(doc *y, yaml_node_t *list, ar_scene_desc *s) {
  if (!list) return AR_OK;
  if (list->type != YAML_SEQUENCE_NODE) return fail(y, list, "phantoms", "must be a list");
  for (yaml_node_item_t *i = list->data.sequence.items.start; i < list->data.sequence.items.top; i++) {
    yaml_node_t *o = node(y, *i);
    char key[64], k[96];
    snprintf(key, sizeof key, "phantoms[%d]", s->n_phantoms);
    if (s->n_phantoms == AR_SCENE_MAX_PHANTOMS) return fail(y, o, key, "too many phantom boxes");
    if (!o || o->type != YAML_MAPPING_NODE) return fail(y, o, key, "must be a mapping (min, max, material)");
    char where[80];
    snprintf(where, sizeof where, "%s.", key);
    static const char *const allowed[] = {"min", "max", "material", NULL};
    int rc = known_keys(y, o, where, allowed);
    double *lo = s->phantoms[s->n_phantoms].min, *hi = s->phantoms[s->n_phantoms].max;
    if (!rc) rc = numbers(y, get(y, o, "min"), (snprintf(k, sizeof k, "%smin", where), k), 3, -100, 100, lo);
    if (!rc) rc = numbers(y, get(y, o, "max"), (snprintf(k, sizeof k, "%smax", where), k), 3, -100, 100, hi);
    if (!rc && !(hi[0] > lo[0] && hi[1] > lo[1] && hi[2] > lo[2])) return fail(y, o, key, "max must exceed min on every axis");
    if (!rc) rc = material(y, get(y, o, "material"), (snprintf(k, sizeof k, "%smaterial", where), k), &s->phantoms[s->n_phantoms].material);
    if (rc) return rc;
    s->n_phantoms++;
  }
  return AR_OK;
}

static int read_room(doc *y, yaml_node_t *r, ar_scene_desc *s) {
  if (!r) return AR_OK;
  if (r->type != YAML_MAPPING_NODE) return fail(y, r, "room", "must be a mapping (ceiling_z, or min and max)");
  static const char *const allowed[] = {"ceiling_z", "min", "max", NULL};
  int rc = known_keys(y, r, "room.", allowed);
  yaml_node_t *c = get(y, r, "ceiling_z"), *lo = get(y, r, "min"), *hi = get(y, r, "max");
  if (!rc && c && (lo || hi)) return fail(y, r, "room", "give either ceiling_z or min and max");
  if (!rc && c) {
    rc = number(y, c, "room.ceiling_z", 0.05, 100, &s->room_ceiling_z);
    s->room_kind = 1;
  } else if (!rc) {
    if (!lo || !hi) return fail(y, r, "room", "a box needs both min and max");
    rc = numbers(y, lo, "room.min", 3, -1000, 1000, s->room_min);
    if (!rc) rc = numbers(y, hi, "room.max", 3, -1000, 1000, s->room_max);
    if (!rc && !(s->room_max[0] > s->room_min[0] && s->room_max[1] > s->room_min[1] && s->room_max[2] > s->room_min[2]))
      return fail(y, r, "room", "max must exceed min on every axis");
    s->room_kind = 2;
  }
  return rc;
}

static int read_effects(doc *y, yaml_node_t *e, ar_scene_desc *s) {
  if (!e) return AR_OK;
  if (e->type != YAML_MAPPING_NODE) return fail(y, e, "effects", "must be a mapping");
  static const char *const allowed[] = {"shadows", "pcf_kernel", "ambient_occlusion", "ao_samples", "specular",
                                        "sh_order", NULL};
  int rc = known_keys(y, e, "effects.", allowed);
  yaml_node_t *v;
  double x;
  if (!rc && (v = get(y, e, "shadows"))) {
    static const char *names[] = {"none", "hard", "pcf", "pcss"};
    const char *str = scalar(v);
    s->effects.shadows = -1;
    for (int i = 0; str && i < 4; i++)
      if (strcmp(str, names[i]) == 0) s->effects.shadows = (ar_shadow_filter)i;
    if ((int)s->effects.shadows < 0) return fail(y, v, "effects.shadows", "must be none, hard, pcf or pcss");
    s->set.shadows = true;
  }
  if (!rc && (v = get(y, e, "pcf_kernel"))) {
    rc = number(y, v, "effects.pcf_kernel", 1, 15, &x);
    if (!rc && fmod(x, 2) != 1) return fail(y, v, "effects.pcf_kernel", "must be odd: 1, 3, ..., 15");
    s->effects.pcf_kernel = (int)x, s->set.pcf_kernel = true;
  }
  if (!rc && (v = get(y, e, "ambient_occlusion"))) rc = boolean(y, v, "effects.ambient_occlusion", &s->effects.ambient_occlusion), s->set.ambient_occlusion = true;
  if (!rc && (v = get(y, e, "specular"))) rc = boolean(y, v, "effects.specular", &s->effects.specular), s->set.specular = true;
  if (!rc && (v = get(y, e, "ao_samples"))) {
    rc = number(y, v, "effects.ao_samples", 1, 65536, &x);
    s->ao_samples = (int)x;
  }
  if (!rc && (v = get(y, e, "sh_order"))) {
    rc = number(y, v, "effects.sh_order", 1, AR_SH_MAX_ORDER, &x);
    if (!rc && x != floor(x)) return fail(y, v, "effects.sh_order", "must be whole");
    s->effects.sh_order = (int)x, s->set.sh_order = true;
  }
  return rc;
}

static int read_scene(doc *y, ar_scene_desc *s) {
  yaml_node_t *root = yaml_document_get_root_node(&y->d);
  if (!root || root->type != YAML_MAPPING_NODE) return fail(y, root, "(top)", "the file is empty or not a mapping");
  static const char *const allowed[] = {"objects", "table", "phantoms", "room", "effects", NULL};
  int rc = known_keys(y, root, "", allowed);
  if (!rc) rc = read_objects(y, get(y, root, "objects"), s);
  if (!rc) rc = read_table(y, get(y, root, "table"), s);
  if (!rc) rc = read_phantoms(y, get(y, root, "phantoms"), s);
  if (!rc) rc = read_room(y, get(y, root, "room"), s);
  if (!rc) rc = read_effects(y, get(y, root, "effects"), s);
  if (!rc && s->n_objects == 0) return fail(y, root, "objects", "a scene needs at least one virtual object");
  return rc;
}

/* Reads path as one YAML document and hands it to read (with out); the read's code, or the file's or
 * the parser's error, named with the file and line. */
static int load_document(const char *path, int (*read)(doc *y, void *out), void *out) {
  uint8_t *text;
  size_t size;
  int rc = ar_input_read_text(path, &text, &size);
  if (rc) {
    if (rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return rc;
  }
  yaml_parser_t parser;
  doc y = {.path = path};
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_string(&parser, text, size);
  if (yaml_parser_load(&parser, &y.d)) {
    rc = read(&y, out);
    yaml_document_delete(&y.d);
  } else {
    ar_log(AR_LOG_ERROR, "%s:%zu: YAML: %s", path, parser.problem_mark.line + 1, parser.problem ? parser.problem : "error");
    rc = AR_EFORMAT;
  }
  yaml_parser_delete(&parser);
  free(text);
  return rc;
}

static int read_scene_document(doc *y, void *out) { return read_scene(y, out); }

int ar_scene_load(const char *path, ar_scene_desc *s) {
  memset(s, 0, sizeof *s);
  snprintf(s->path, sizeof s->path, "%s", path);
  return load_document(path, read_scene_document, s);
}

/* >>the material file of arlux calib material ---------------------------------------------------- */

static int read_material_file(doc *y, ar_material *m) {
  yaml_node_t *root = yaml_document_get_root_node(&y->d);
  if (!root || root->type != YAML_MAPPING_NODE) return fail(y, root, "(top)", "the file is empty or not a mapping");
  static const char *const allowed[] = {"material", "specular_identifiable", "reason", "full_fit", "confidence_95",
                                        "diffuse_linear", "virtual_light", "cost", "rms_relative", "evaluations",
                                        "frames", "samples", NULL};
  int rc = known_keys(y, root, "", allowed);
  yaml_node_t *v = get(y, root, "material");
  if (!rc && !v) return fail(y, root, "material", "is missing");
  return rc ? rc : material(y, v, "material", m);
}

static int read_material_document(doc *y, void *out) { return read_material_file(y, out); }

int ar_material_file_read(const char *path, ar_material *m) { return load_document(path, read_material_document, m); }

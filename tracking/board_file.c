/* Board files in YAML (libyaml's document API): Kalibr AprilGrid keys or an explicit tag list. */
#include "artracking.h"
#include "families.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <yaml.h>

typedef struct doc {
  yaml_document_t d;
  const char *path;
} doc;

static yaml_node_t *lookup(doc *y, yaml_node_t *map, const char *key) {
  if (!map || map->type != YAML_MAPPING_NODE) return NULL;
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(&y->d, p->key);
    if (k && k->type == YAML_SCALAR_NODE && strcmp((const char *)k->data.scalar.value, key) == 0)
      return yaml_document_get_node(&y->d, p->value);
  }
  return NULL;
}

/* Every key of a mapping is one of allowed (a typo is not a default) and said once (the first of two
 * would win without a word). */
static int check_keys(doc *y, yaml_node_t *map, const char *where, const char *const *allowed) {
  if (!map || map->type != YAML_MAPPING_NODE) return AR_OK;
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(&y->d, p->key);
    const char *name = k && k->type == YAML_SCALAR_NODE ? (const char *)k->data.scalar.value : "";
    bool known = false;
    for (int i = 0; allowed[i] && !known; i++) known = strcmp(name, allowed[i]) == 0;
    if (!known) {
      char list[256] = "";
      for (int i = 0; allowed[i]; i++) snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "", allowed[i]);
      ar_log(AR_LOG_ERROR, "%s: key '%s%s' is not a board key (%s)", y->path, where, name, list);
      return AR_EFORMAT;
    }
    for (yaml_node_pair_t *q = map->data.mapping.pairs.start; q < p; q++) {
      yaml_node_t *kq = yaml_document_get_node(&y->d, q->key);
      if (kq && kq->type == YAML_SCALAR_NODE && strcmp((const char *)kq->data.scalar.value, name) == 0) {
        ar_log(AR_LOG_ERROR, "%s: key '%s%s' is given twice", y->path, where, name);
        return AR_EFORMAT;
      }
    }
  }
  return AR_OK;
}

/* A key whose value must be a word: its text, fallback when absent, NULL (logged) when it is a
 * mapping or a list. */
static const char *word(doc *y, yaml_node_t *node, const char *key, const char *fallback) {
  if (!node) return fallback;
  if (node->type == YAML_SCALAR_NODE) return (const char *)node->data.scalar.value;
  ar_log(AR_LOG_ERROR, "%s: key '%s' must be a word, not a %s", y->path, key, node->type == YAML_MAPPING_NODE ? "mapping" : "list");
  return NULL;
}

static int number(doc *y, yaml_node_t *node, const char *key, double *out) {
  if (!node || node->type != YAML_SCALAR_NODE) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is missing or not a number", y->path, key);
    return AR_EFORMAT;
  }
  char *end;
  *out = strtod((const char *)node->data.scalar.value, &end);
  if (*end || end == (char *)node->data.scalar.value || !isfinite(*out)) {
    ar_log(AR_LOG_ERROR, "%s: key '%s': '%s' is not a number", y->path, key, node->data.scalar.value);
    return AR_EFORMAT;
  }
  return AR_OK;
}

static int optional_number(doc *y, yaml_node_t *map, const char *key, double fallback, double *out) {
  yaml_node_t *n = lookup(y, map, key);
  if (!n) {
    *out = fallback;
    return AR_OK;
  }
  return number(y, n, key, out);
}

static int read_grid(doc *y, yaml_node_t *root, const char *family, int border, ar_board *b) {
  double cols, rows, size, spacing, first;
  int rc = number(y, lookup(y, root, "tagCols"), "tagCols", &cols);
  if (!rc) rc = number(y, lookup(y, root, "tagRows"), "tagRows", &rows);
  if (!rc) rc = number(y, lookup(y, root, "tagSize"), "tagSize", &size);
  if (!rc) rc = number(y, lookup(y, root, "tagSpacing"), "tagSpacing", &spacing);
  if (!rc) rc = optional_number(y, root, "firstId", 0, &first);
  if (rc) return rc;
  /* Every number checked in double, before any int arithmetic can overflow. */
  if (cols < 1 || rows < 1 || cols != floor(cols) || rows != floor(rows) || !(size > 0 && size < 1e3) ||
      !(spacing >= 0 && spacing < 1e3)) {
    ar_log(AR_LOG_ERROR, "%s: tagCols/tagRows must be whole and >= 1, tagSize within (0, 1000) m, tagSpacing within "
           "[0, 1000)", y->path);
    return AR_EFORMAT;
  }
  if (cols * rows > AR_BOARD_MAX_TAGS) {
    ar_log(AR_LOG_ERROR, "%s: tagCols x tagRows = %.0f tags, more than the %d a board may have", y->path, cols * rows,
           AR_BOARD_MAX_TAGS);
    return AR_ERANGE;
  }
  int codes = ar_family_code_count(family);
  if (codes < 0) return AR_EFORMAT;
  if (first < 0 || first != floor(first) || first + cols * rows > codes) {
    ar_log(AR_LOG_ERROR, "%s: key 'firstId' %.0f: the grid's ids %.0f..%.0f must lie within the %d codes of %s", y->path,
           first, first, first + cols * rows - 1, codes, family);
    return AR_ERANGE;
  }
  return ar_board_make_grid(b, family, border, (int)cols, (int)rows, size, spacing, (int)first);
}

static int read_tag(doc *y, yaml_node_t *item, int codes, ar_board_tag *t) {
  double id, size, rotation, c[2];
  yaml_node_t *center = lookup(y, item, "center");
  static const char *const allowed[] = {"id", "size", "center", "rotation", NULL};
  int rc = check_keys(y, item, "tags[].", allowed);
  if (!rc) rc = number(y, lookup(y, item, "id"), "tags[].id", &id);
  if (!rc) rc = number(y, lookup(y, item, "size"), "tags[].size", &size);
  if (!rc) rc = optional_number(y, item, "rotation", 0, &rotation);
  if (rc) return rc;
  if (!center || center->type != YAML_SEQUENCE_NODE || center->data.sequence.items.top - center->data.sequence.items.start != 2) {
    ar_log(AR_LOG_ERROR, "%s: key 'tags[].center' must be [x, y]", y->path);
    return AR_EFORMAT;
  }
  for (int k = 0; k < 2; k++) {
    rc = number(y, yaml_document_get_node(&y->d, center->data.sequence.items.start[k]), "tags[].center", &c[k]);
    if (rc) return rc;
  }
  if (id < 0 || id != floor(id) || id >= codes || !(size > 0) || !(size < 1e3) || !(fabs(c[0]) < 1e3) ||
      !(fabs(c[1]) < 1e3) || !(fabs(rotation) <= 360)) {
    ar_log(AR_LOG_ERROR, "%s: tag id %.0f: tags[].id must be whole within 0..%d (the family's codes), tags[].size "
           "within (0, 1000) m, the centre within 1000 m and the rotation within +-360 deg", y->path, id, codes - 1);
    return AR_ERANGE;
  }
  *t = (ar_board_tag){.id = (int)id, .center = {c[0], c[1]}, .size = size, .rotation = rotation * M_PI / 180};
  return AR_OK;
}

static int read_list(doc *y, yaml_node_t *tags, const char *family, int border, ar_board *b) {
  memset(b, 0, sizeof *b);
  snprintf(b->family, sizeof b->family, "%s", family);
  b->border_bits = border;
  if (!tags || tags->type != YAML_SEQUENCE_NODE) {
    ar_log(AR_LOG_ERROR, "%s: neither 'target_type: aprilgrid' nor a 'tags:' list", y->path);
    return AR_EFORMAT;
  }
  int codes = ar_family_code_count(family);
  if (codes < 0) return AR_EFORMAT;
  for (yaml_node_item_t *i = tags->data.sequence.items.start; i < tags->data.sequence.items.top; i++) {
    if (b->n_tags == AR_BOARD_MAX_TAGS) {
      ar_log(AR_LOG_ERROR, "%s: key 'tags' lists more than %d tags", y->path, AR_BOARD_MAX_TAGS);
      return AR_ERANGE;
    }
    int rc = read_tag(y, yaml_document_get_node(&y->d, *i), codes, &b->tags[b->n_tags]);
    if (rc) return rc;
    if (ar_board_find(b, b->tags[b->n_tags].id) >= 0) {
      ar_log(AR_LOG_ERROR, "%s: tag id %d is listed twice", y->path, b->tags[b->n_tags].id);
      return AR_EFORMAT;
    }
    const ar_board_tag *t = &b->tags[b->n_tags];
    for (int k = 0; k < b->n_tags; k++) { /* the black squares (a circle around each: any rotation) apart */
      const ar_board_tag *o = &b->tags[k];
      if (hypot(t->center[0] - o->center[0], t->center[1] - o->center[1]) < (t->size + o->size) / 2) {
        ar_log(AR_LOG_ERROR, "%s: tags %d and %d lie on one another (centres %.4g m apart, sizes %.4g and %.4g m)", y->path,
               o->id, t->id, hypot(t->center[0] - o->center[0], t->center[1] - o->center[1]), o->size, t->size);
        return AR_EFORMAT;
      }
    }
    b->n_tags++;
  }
  return b->n_tags ? AR_OK : AR_EFORMAT;
}

static int read_board(doc *y, ar_board *b) {
  yaml_node_t *root = yaml_document_get_root_node(&y->d);
  if (!root || root->type != YAML_MAPPING_NODE) {
    ar_log(AR_LOG_ERROR, "%s: empty, or not a YAML mapping", y->path);
    return AR_EFORMAT;
  }
  static const char *const allowed[] = {"target_type", "tagCols", "tagRows", "tagSize", "tagSpacing", "tagFamily",
                                        "borderBits", "firstId", "tags", NULL};
  if (check_keys(y, root, "", allowed)) return AR_EFORMAT;
  const char *family = word(y, lookup(y, root, "tagFamily"), "tagFamily", "tag36h11");
  const char *type = word(y, lookup(y, root, "target_type"), "target_type", NULL);
  if (!family || (lookup(y, root, "target_type") && !type)) return AR_EFORMAT;
  double border;
  int rc = optional_number(y, root, "borderBits", 1, &border);
  if (rc) return rc;
  if (border != 1 && border != 2) {
    ar_log(AR_LOG_ERROR, "%s: key 'borderBits' must be 1 or 2", y->path);
    return AR_EFORMAT;
  }
  if (type && strcmp(type, "aprilgrid") == 0) return read_grid(y, root, family, (int)border, b);
  if (type) { /* a word: printed as one (a mapping's "value" is no string) */
    ar_log(AR_LOG_ERROR, "%s: key 'target_type' '%s' is not 'aprilgrid'", y->path, type);
    return AR_EFORMAT;
  }
  return read_list(y, lookup(y, root, "tags"), family, (int)border, b);
}

int ar_board_load(const char *path, ar_board *b) {
  memset(b, 0, sizeof *b);
  uint8_t *text;
  size_t size;
  int read_rc = ar_input_read_text(path, &text, &size);
  if (read_rc) {
    if (read_rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return read_rc;
  }
  yaml_parser_t parser;
  doc y = {.path = path};
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_string(&parser, text, size);
  int rc = yaml_parser_load(&parser, &y.d) ? read_board(&y, b) : AR_EFORMAT;
  if (rc == AR_EFORMAT && parser.error != YAML_NO_ERROR)
    ar_log(AR_LOG_ERROR, "%s:%zu: YAML: %s", path, parser.problem_mark.line + 1, parser.problem ? parser.problem : "error");
  if (parser.error == YAML_NO_ERROR) yaml_document_delete(&y.d);
  yaml_parser_delete(&parser);
  free(text);
  return rc;
}

int ar_board_find(const ar_board *b, int id) {
  for (int i = 0; i < b->n_tags; i++)
    if (b->tags[i].id == id) return i;
  return -1;
}

/* Calibration files: OpenCV's through the bridge; ROS camera_info and Kalibr camchain YAML read
 * with libyaml and written by hand with 17 significant digits (round trips are exact). */
#include "arcalib.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <yaml.h>

ar_calib_format ar_calib_format_named(const char *name) {
  if (!name) return 0;
  if (strcmp(name, "opencv") == 0) return AR_CALIB_OPENCV;
  if (strcmp(name, "ros") == 0) return AR_CALIB_ROS;
  if (strcmp(name, "kalibr") == 0) return AR_CALIB_KALIBR;
  return 0;
}

ar_calib_format ar_calib_detect(const char *path) {
  FILE *f;
  if (ar_input_open(path, AR_INPUT_TEXT_MAX_BYTES, &f)) return 0;
  char line[512];
  ar_calib_format found = 0;
  bool data = false, cam0 = false, intrinsics = false, matrix = false;
  for (int n = 0; fgets(line, sizeof line, f) && n < 200; n++) {
    if (n == 0 && strncmp(line, "%YAML:1.0", 9) == 0) found = AR_CALIB_OPENCV;
    if (strstr(line, "!!opencv-matrix")) found = AR_CALIB_OPENCV;
    cam0 |= strncmp(line, "cam0:", 5) == 0;
    intrinsics |= strstr(line, "intrinsics:") != NULL;
    matrix |= strncmp(line, "camera_matrix:", 14) == 0;
    data |= strstr(line, "data:") != NULL;
  }
  fclose(f);
  if (found) return found;
  if (cam0 && intrinsics) return AR_CALIB_KALIBR;
  if (matrix && data) return AR_CALIB_ROS;
  return 0;
}

/* >>reading YAML ---------------------------------------------------------------------------- */

typedef struct doc {
  yaml_document_t d;
  const char *path;
} doc;

static yaml_node_t *key(doc *y, yaml_node_t *map, const char *name) {
  if (!map || map->type != YAML_MAPPING_NODE) return NULL;
  for (yaml_node_pair_t *p = map->data.mapping.pairs.start; p < map->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(&y->d, p->key);
    if (k && k->type == YAML_SCALAR_NODE && strcmp((const char *)k->data.scalar.value, name) == 0)
      return yaml_document_get_node(&y->d, p->value);
  }
  return NULL;
}

static int scalar_number(doc *y, yaml_node_t *n, const char *name, double *out) {
  char *end;
  if (!n || n->type != YAML_SCALAR_NODE) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is missing or not a number", y->path, name);
    return AR_EFORMAT;
  }
  *out = strtod((const char *)n->data.scalar.value, &end);
  if (*end || end == (char *)n->data.scalar.value || !isfinite(*out)) {
    ar_log(AR_LOG_ERROR, "%s: key '%s': '%s' is not a finite number", y->path, name, n->data.scalar.value);
    return AR_EFORMAT;
  }
  return AR_OK;
}

/* A sequence of numbers: *count gets its length (at most max). */
static int numbers(doc *y, yaml_node_t *n, const char *name, double *out, int max, int *count) {
  *count = 0;
  if (!n || n->type != YAML_SEQUENCE_NODE) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is missing or not a list", y->path, name);
    return AR_EFORMAT;
  }
  for (yaml_node_item_t *i = n->data.sequence.items.start; i < n->data.sequence.items.top; i++) {
    if (*count == max) {
      ar_log(AR_LOG_ERROR, "%s: key '%s' has more than %d values", y->path, name, max);
      return AR_EFORMAT;
    }
    int rc = scalar_number(y, yaml_document_get_node(&y->d, *i), name, &out[(*count)++]);
    if (rc) return rc;
  }
  return AR_OK;
}

/* An image side: a whole number of pixels within 1..AR_CAMERA_MAX_SIDE, checked before the cast. */
static int image_side(doc *y, double v, const char *name, int *out) {
  if (!(v >= 1 && v <= AR_CAMERA_MAX_SIDE && v == floor(v))) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' %g must be a whole number of pixels within 1..%d", y->path, name, v,
           AR_CAMERA_MAX_SIDE);
    return AR_EFORMAT;
  }
  *out = (int)v;
  return AR_OK;
}

static const char *text(yaml_node_t *n) {
  return n && n->type == YAML_SCALAR_NODE ? (const char *)n->data.scalar.value : NULL;
}

/* A ROS matrix's rows and cols, where it gives them, as its data says. */
static int ros_shape(doc *y, yaml_node_t *m, const char *name, int rows, int cols) {
  yaml_node_t *r = key(y, m, "rows"), *c = key(y, m, "cols");
  double nr = rows, nc = cols;
  char k[64];
  int rc = r ? scalar_number(y, r, (snprintf(k, sizeof k, "%s.rows", name), k), &nr) : AR_OK;
  if (!rc && c) rc = scalar_number(y, c, (snprintf(k, sizeof k, "%s.cols", name), k), &nc);
  if (!rc && (nr != rows || nc != cols)) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' says rows %g, cols %g, but its data is %dx%d", y->path, name, nr, nc, rows, cols);
    rc = AR_EFORMAT;
  }
  return rc;
}

static int read_ros(doc *y, yaml_node_t *root, ar_camera *c) {
  double w, h, K[9], D[8];
  int nk, nd, rc = scalar_number(y, key(y, root, "image_width"), "image_width", &w);
  if (!rc) rc = scalar_number(y, key(y, root, "image_height"), "image_height", &h);
  if (!rc) rc = numbers(y, key(y, key(y, root, "camera_matrix"), "data"), "camera_matrix.data", K, 9, &nk);
  if (!rc && nk != 9) {
    ar_log(AR_LOG_ERROR, "%s: key 'camera_matrix.data' must have 9 values, not %d", y->path, nk);
    rc = AR_EFORMAT;
  }
  if (!rc) rc = ar_camera_matrix_check(K, y->path, "camera_matrix.data");
  if (!rc) rc = numbers(y, key(y, key(y, root, "distortion_coefficients"), "data"), "distortion_coefficients.data", D, 8, &nd);
  if (!rc) rc = ros_shape(y, key(y, root, "camera_matrix"), "camera_matrix", 3, 3);
  if (!rc) rc = ros_shape(y, key(y, root, "distortion_coefficients"), "distortion_coefficients", 1, nd);
  if (rc) return rc;
  const char *model = text(key(y, root, "distortion_model"));
  bool fisheye = model && (strcmp(model, "equidistant") == 0 || strcmp(model, "fisheye") == 0);
  if (model && !fisheye && strcmp(model, "plumb_bob") != 0 && strcmp(model, "rational_polynomial") != 0) {
    ar_log(AR_LOG_ERROR, "%s: key 'distortion_model' '%s' is not plumb_bob, rational_polynomial or equidistant", y->path, model);
    return AR_EFORMAT;
  }
  int width, height;
  rc = image_side(y, w, "image_width", &width);
  if (!rc) rc = image_side(y, h, "image_height", &height);
  if (rc) return rc;
  if ((fisheye && nd != 4) || (!fisheye && nd != 5 && nd != 8 && nd != 4)) {
    ar_log(AR_LOG_ERROR, "%s: key 'distortion_coefficients.data' has %d values for model %s", y->path, nd, model ? model : "plumb_bob");
    return AR_EFORMAT;
  }
  *c = (ar_camera){.model = fisheye ? AR_CAMERA_FISHEYE : AR_CAMERA_PINHOLE, .width = width, .height = height,
                   .fx = K[0], .fy = K[4], .cx = K[2], .cy = K[5]};
  for (int i = 0; i < nd; i++) c->dist[i] = D[i];
  return AR_OK;
}

static int read_kalibr(doc *y, yaml_node_t *root, ar_camera *c) {
  yaml_node_t *cam = key(y, root, "cam0");
  double in[4], d[8], res[2];
  int ni, nd, nr, rc = numbers(y, key(y, cam, "intrinsics"), "cam0.intrinsics", in, 4, &ni);
  if (!rc) rc = numbers(y, key(y, cam, "distortion_coeffs"), "cam0.distortion_coeffs", d, 8, &nd);
  if (!rc) rc = numbers(y, key(y, cam, "resolution"), "cam0.resolution", res, 2, &nr);
  if (rc) return rc;
  const char *model = text(key(y, cam, "camera_model")), *dist = text(key(y, cam, "distortion_model"));
  if (ni != 4 || nr != 2 || !model || strcmp(model, "pinhole") != 0 || !dist ||
      (strcmp(dist, "radtan") != 0 && strcmp(dist, "equidistant") != 0) || nd != 4) {
    ar_log(AR_LOG_ERROR, "%s: cam0 must be camera_model pinhole with intrinsics [fu, fv, pu, pv], resolution "
           "[w, h] and distortion_model radtan or equidistant with 4 distortion_coeffs", y->path);
    return AR_EFORMAT;
  }
  bool fisheye = strcmp(dist, "equidistant") == 0;
  int width, height;
  rc = image_side(y, res[0], "cam0.resolution[0]", &width);
  if (!rc) rc = image_side(y, res[1], "cam0.resolution[1]", &height);
  if (rc) return rc;
  *c = (ar_camera){.model = fisheye ? AR_CAMERA_FISHEYE : AR_CAMERA_PINHOLE, .width = width, .height = height,
                   .fx = in[0], .fy = in[1], .cx = in[2], .cy = in[3]};
  for (int i = 0; i < 4; i++) c->dist[i] = d[i];
  return AR_OK;
}

static int read_yaml(const char *path, ar_calib_format fmt, ar_camera *c) {
  uint8_t *bytes;
  size_t size;
  int read_rc = ar_input_read_text(path, &bytes, &size);
  if (read_rc) return read_rc;
  yaml_parser_t parser;
  doc y = {.path = path};
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_string(&parser, bytes, size);
  int rc = AR_EFORMAT;
  if (yaml_parser_load(&parser, &y.d)) {
    yaml_node_t *root = yaml_document_get_root_node(&y.d);
    if (!root) ar_log(AR_LOG_ERROR, "%s: empty", path);
    else rc = fmt == AR_CALIB_ROS ? read_ros(&y, root, c) : read_kalibr(&y, root, c);
    yaml_document_delete(&y.d);
  } else {
    ar_log(AR_LOG_ERROR, "%s:%zu: YAML: %s", path, parser.problem_mark.line + 1, parser.problem ? parser.problem : "error");
  }
  yaml_parser_delete(&parser);
  free(bytes);
  return rc;
}

int ar_calib_read(const char *path, ar_camera *cam, ar_calib_format *format) {
  memset(cam, 0, sizeof *cam);
  FILE *probe;
  int open_rc = ar_input_open(path, AR_INPUT_TEXT_MAX_BYTES, &probe);
  if (open_rc) {
    if (open_rc != AR_EFORMAT && open_rc != AR_ERANGE) ar_log(AR_LOG_ERROR, "%s: cannot be read", path);
    return open_rc;
  }
  fclose(probe);
  uint8_t *text;
  size_t size;
  char key[64];
  int repeated = ar_input_read(path, AR_INPUT_TEXT_MAX_BYTES, &text, &size) ? 0 : ar_yaml_repeated_key((char *)text, size, key, sizeof key);
  free(text);
  if (repeated) {
    ar_log(AR_LOG_ERROR, "%s:%d: key '%s' is given twice (which one is meant?)", path, repeated, key);
    return AR_EFORMAT;
  }
  ar_calib_format f = ar_calib_detect(path);
  if (format) *format = f;
  if (!f) {
    ar_log(AR_LOG_ERROR, "%s: not an OpenCV, ROS camera_info or Kalibr camchain calibration file", path);
    return AR_EFORMAT;
  }
  if (f == AR_CALIB_OPENCV) return ar_cv_read_camera(path, cam);
  int rc = read_yaml(path, f, cam);
  if (!rc && ar_camera_validate(cam)) {
    ar_log(AR_LOG_ERROR, "%s: the camera it describes is not valid (focal lengths, size)", path);
    rc = AR_EFORMAT;
  }
  return rc;
}

/* >>writing --------------------------------------------------------------------------------- */

static bool rational(const ar_camera *c) { return c->dist[5] != 0 || c->dist[6] != 0 || c->dist[7] != 0; }

static int write_ros(FILE *f, const ar_camera *c) {
  bool fe = c->model == AR_CAMERA_FISHEYE;
  int nd = fe ? 4 : (rational(c) ? 8 : 5);
  fprintf(f, "image_width: %d\nimage_height: %d\ncamera_name: arlux\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
             "  data: [%.17g, 0, %.17g, 0, %.17g, %.17g, 0, 0, 1]\n", c->width, c->height, c->fx, c->cx, c->fy, c->cy);
  fprintf(f, "distortion_model: %s\ndistortion_coefficients:\n  rows: 1\n  cols: %d\n  data: [",
          fe ? "equidistant" : (nd == 8 ? "rational_polynomial" : "plumb_bob"), nd);
  for (int i = 0; i < nd; i++) fprintf(f, "%s%.17g", i ? ", " : "", c->dist[i]);
  fprintf(f, "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
             "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [%.17g, 0, %.17g, 0, 0, %.17g, %.17g, 0, 0, 0, 1, 0]\n",
          c->fx, c->cx, c->fy, c->cy);
  return ferror(f) ? AR_EIO : AR_OK;
}

static int write_kalibr(FILE *f, const ar_camera *c) {
  bool fe = c->model == AR_CAMERA_FISHEYE;
  fprintf(f, "cam0:\n  camera_model: pinhole\n  intrinsics: [%.17g, %.17g, %.17g, %.17g]\n  distortion_model: %s\n"
             "  distortion_coeffs: [%.17g, %.17g, %.17g, %.17g]\n  resolution: [%d, %d]\n",
          c->fx, c->fy, c->cx, c->cy, fe ? "equidistant" : "radtan", c->dist[0], c->dist[1], c->dist[2], c->dist[3],
          c->width, c->height);
  return ferror(f) ? AR_EIO : AR_OK;
}

int ar_calib_write(const char *path, ar_calib_format format, const ar_camera *c) {
  if (!c || ar_camera_validate(c)) return AR_EINVAL;
  if (format == AR_CALIB_OPENCV) return ar_cv_write_camera(path, c, -1);
  if (format == AR_CALIB_KALIBR && c->model == AR_CAMERA_PINHOLE && (c->dist[4] != 0 || rational(c))) {
    ar_log(AR_LOG_ERROR, "%s: Kalibr's radtan model has k1 k2 p1 p2 only; this camera's k3%s would be lost", path,
           rational(c) ? " and rational k4..k6" : "");
    return AR_EDOMAIN;
  }
  if (format != AR_CALIB_ROS && format != AR_CALIB_KALIBR) return AR_EINVAL;
  char tmp[2048];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  FILE *f = fopen(tmp, "w");
  if (!f) return AR_EIO;
  int rc = format == AR_CALIB_ROS ? write_ros(f, c) : write_kalibr(f, c);
  if (fclose(f) != 0 && !rc) rc = AR_EIO;
  if (!rc && rename(tmp, path) != 0) rc = AR_EIO;
  if (rc) remove(tmp);
  return rc;
}

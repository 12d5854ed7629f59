/* Intrinsics calibration: OpenCV's solvers (calibrateCamera, fisheye::calibrate) through the bridge,
 * with our checks around them: per-view errors through our own projection, views far worse than the
 * rest dropped and the solve repeated, and how much of the image and of the angles the views span. */
#include "arcalib.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The views with keep[v] set, copied into out (ar_calib_views_free releases it). */
static int select_views(const ar_calib_views *all, const bool *keep, ar_calib_views *out) {
  int total = 0;
  for (int v = 0; v < all->views; v++) total += all->counts[v];
  *out = (ar_calib_views){0};
  out->counts = malloc(sizeof(int) * (size_t)all->views);
  out->object = malloc(sizeof(double) * 3 * (size_t)total);
  out->image = malloc(sizeof(double) * 2 * (size_t)total);
  if (!out->counts || !out->object || !out->image) {
    ar_calib_views_free(out);
    return AR_ENOMEM;
  }
  for (int v = 0, from = 0, to = 0; v < all->views; from += all->counts[v], v++) {
    if (!keep[v]) continue;
    memcpy(out->object + 3 * to, all->object + 3 * from, sizeof(double) * 3 * all->counts[v]);
    memcpy(out->image + 2 * to, all->image + 2 * from, sizeof(double) * 2 * all->counts[v]);
    out->counts[out->views++] = all->counts[v];
    to += all->counts[v];
  }
  return AR_OK;
}

/* RMS reprojection error of one view through our projection (px); +inf where a point cannot be
 * projected. */
static double view_rms(const ar_camera *cam, const ar_pose *T, const double *object, const double *image, int n) {
  double sum = 0;
  for (int i = 0; i < n; i++) {
    double p[3], px[2];
    ar_pose_apply(T, object + 3 * i, p);
    if (ar_camera_project(cam, p, px)) return INFINITY;
    sum += (px[0] - image[2 * i]) * (px[0] - image[2 * i]) + (px[1] - image[2 * i + 1]) * (px[1] - image[2 * i + 1]);
  }
  return sqrt(sum / n);
}

static int compare_doubles(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static void coverage(const ar_calib_views *all, const bool *keep, int width, int height, ar_intrinsics_result *out) {
  bool cell[10][10] = {{false}};
  for (int v = 0, k = 0; v < all->views; v++)
    for (int i = 0; i < all->counts[v]; i++, k++) {
      int cx = (int)(10 * all->image[2 * k] / width), cy = (int)(10 * all->image[2 * k + 1] / height);
      if (keep[v] && cx >= 0 && cx < 10 && cy >= 0 && cy < 10) cell[cy][cx] = true;
    }
  int hit = 0;
  for (int y = 0; y < 10; y++)
    for (int x = 0; x < 10; x++) hit += cell[y][x];
  out->coverage = hit / 100.0;
}

/* One solve on the kept views; fills view_rms for them (through our projection) and the tilt. When
 * the fisheye condition check fails, AR_EDOMAIN with *ill the failing view (of all). */
static int solve(const ar_calib_views *all, const bool *keep, const ar_intrinsics_desc *d, ar_intrinsics_result *out,
                 int *ill) {
  ar_calib_views kept;
  int rc = select_views(all, keep, &kept);
  ar_pose *poses = rc ? NULL : malloc(sizeof(ar_pose) * (size_t)(kept.views ? kept.views : 1));
  if (!rc && !poses) rc = AR_ENOMEM;
  int ill_kept = -1;
  if (!rc && d->start && d->model == AR_CAMERA_FISHEYE)
    rc = ar_cv_calibrate_fisheye_from(&kept, d->start, &out->camera, &out->rms, poses);
  else if (!rc)
    rc = ar_cv_calibrate_camera(&kept, d->rational, &out->camera, &out->rms, poses, &ill_kept);
  *ill = ill_kept == AR_CV_SOME_VIEW ? AR_CV_SOME_VIEW : -1;
  for (int v = 0, j = 0; ill_kept >= 0 && v < all->views; v++)
    if (keep[v] && j++ == ill_kept) *ill = v;
  out->max_tilt_deg = 0;
  for (int v = 0, j = 0, from = 0; !rc && v < all->views; from += all->counts[v], v++) {
    out->view_rms[v] = -1;
    if (!keep[v]) continue;
    out->view_rms[v] = view_rms(&out->camera, &poses[j], all->object + 3 * from, all->image + 2 * from, all->counts[v]);
    double tilt = acos(fmin(1, fabs(poses[j].R[8]))) * 180 / M_PI; /* target z in camera vs the axis */
    out->max_tilt_deg = fmax(out->max_tilt_deg, tilt);
    j++;
  }
  free(poses);
  ar_calib_views_free(&kept);
  return rc;
}

static int check_inputs(const ar_calib_views *views, int width, int height, const ar_intrinsics_desc *d) {
  if (!views || views->views < AR_INTRINSICS_MIN_VIEWS || views->views > AR_INTRINSICS_MAX_VIEWS) {
    ar_log(AR_LOG_ERROR, "intrinsics: %d views: %d..%d are needed", views ? views->views : 0, AR_INTRINSICS_MIN_VIEWS,
           AR_INTRINSICS_MAX_VIEWS);
    return AR_EINVAL;
  }
  if (width <= 0 || height <= 0 || (d->model != AR_CAMERA_PINHOLE && d->model != AR_CAMERA_FISHEYE)) {
    ar_log(AR_LOG_ERROR, "intrinsics: image size %dx%d or camera model %d is not usable", width, height, d->model);
    return AR_EINVAL;
  }
  for (int v = 0, k = 0; v < views->views; v++) {
    if (views->counts[v] < 4) {
      ar_log(AR_LOG_ERROR, "intrinsics: view %d has %d points: at least 4 are needed", v, views->counts[v]);
      return AR_EINVAL;
    }
    for (int i = 0; i < views->counts[v]; i++, k++)
      if (!isfinite(views->image[2 * k]) || !isfinite(views->image[2 * k + 1]) || !isfinite(views->object[3 * k]) ||
          !isfinite(views->object[3 * k + 1]) || !isfinite(views->object[3 * k + 2])) {
        ar_log(AR_LOG_ERROR, "intrinsics: view %d point %d is not finite", v, i);
        return AR_EINVAL;
      }
  }
  return AR_OK;
}

/* Spread of 2-D points along their narrower principal axis relative to the wider (0: a line). */
static double flatness(const double *p, int stride, int n) {
  double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
  for (int i = 0; i < n; i++) mx += p[stride * i] / n, my += p[stride * i + 1] / n;
  for (int i = 0; i < n; i++) {
    double dx = p[stride * i] - mx, dy = p[stride * i + 1] - my;
    sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
  }
  double tr = sxx + syy, det = sxx * syy - sxy * sxy, disc = sqrt(fmax(0, tr * tr / 4 - det));
  double big = tr / 2 + disc, small = tr / 2 - disc;
  return big > 0 ? sqrt(fmax(0, small) / big) : 0;
}

/* Views whose target points or image points lie on a line (within 1e-4 of their extent) say
 * nothing about the focal length: named and left out. Returns how many are kept. */
static int drop_collinear_views(const ar_calib_views *views, bool *keep) {
  int kept = 0;
  for (int v = 0, k = 0; v < views->views; k += views->counts[v], v++) {
    double fo = flatness(views->object + 3 * k, 3, views->counts[v]), fi = flatness(views->image + 2 * k, 2, views->counts[v]);
    keep[v] = fo > 1e-4 && fi > 1e-4;
    if (!keep[v]) ar_log(AR_LOG_WARN, "intrinsics: view %d dropped: its points are collinear", v);
    kept += keep[v];
  }
  return kept;
}

/* The view to leave out when the fisheye solve's initial extrinsics fail on a view it does not name:
 * the first kept view that fails so alone, else the one whose corners reach furthest from the image
 * centre (beyond the field the intermediate intrinsics can undistort). */
static int find_failing_view(const ar_calib_views *views, const bool *keep, const ar_intrinsics_desc *d,
                             int width, int height, ar_intrinsics_result *scratch) {
  bool only[AR_INTRINSICS_MAX_VIEWS];
  int furthest = -1;
  double reach = -1;
  for (int v = 0, k0 = 0; v < views->views; k0 += views->counts[v++]) {
    if (!keep[v]) continue;
    for (int k = 0; k < views->views; k++) only[k] = k == v;
    int ill;
    if (solve(views, only, d, scratch, &ill) == AR_EDOMAIN && ill == AR_CV_SOME_VIEW) return v;
    for (int i = 0; i < views->counts[v]; i++) {
      double r = hypot(views->image[2 * (k0 + i)] - width / 2.0, views->image[2 * (k0 + i) + 1] - height / 2.0);
      if (r > reach) reach = r, furthest = v;
    }
  }
  if (furthest >= 0)
    ar_log(AR_LOG_WARN, "intrinsics: the fisheye solve failed at a view's initial extrinsics; leaving out view %d, "
                        "whose corners reach furthest from the centre (%.0f px)", furthest, reach);
  return furthest;
}

int ar_intrinsics_calibrate(const ar_calib_views *views, int width, int height, const ar_intrinsics_desc *desc,
                            ar_intrinsics_result *out) {
  ar_intrinsics_desc d = *desc;
  if (!(d.drop_factor > 0)) d.drop_factor = 3;
  if (!(d.drop_floor_px > 0)) d.drop_floor_px = 0.5;
  int rc = check_inputs(views, width, height, &d);
  if (rc) return rc;
  memset(out, 0, sizeof *out);
  out->camera = (ar_camera){.model = d.model, .width = width, .height = height};
  bool keep[AR_INTRINSICS_MAX_VIEWS];
  int used = drop_collinear_views(views, keep);
  for (;;) {
    int ill;
    rc = used < AR_INTRINSICS_MIN_VIEWS ? AR_EINVAL : solve(views, keep, &d, out, &ill);
    if (rc == AR_EDOMAIN && ill == AR_CV_SOME_VIEW) ill = find_failing_view(views, keep, &d, width, height, out);
    if (rc == AR_EDOMAIN && ill >= 0) {
      ar_log(AR_LOG_WARN, "intrinsics: view %d dropped: it makes the fisheye solve ill-conditioned; solving again", ill);
      keep[ill] = false, used--;
      continue;
    }
    if (rc == AR_EINVAL) ar_log(AR_LOG_ERROR, "intrinsics: %d usable views left: at least %d are needed", used, AR_INTRINSICS_MIN_VIEWS);
    if (rc == AR_EDOMAIN) ar_log(AR_LOG_ERROR, "intrinsics: the fisheye solve failed and no view could be blamed");
    if (rc) return rc;
    double sorted[AR_INTRINSICS_MAX_VIEWS];
    int n = 0, worst = -1;
    for (int v = 0; v < views->views; v++)
      if (keep[v]) {
        sorted[n++] = out->view_rms[v];
        if (worst < 0 || out->view_rms[v] > out->view_rms[worst]) worst = v;
      }
    qsort(sorted, n, sizeof *sorted, compare_doubles);
    double median = sorted[n / 2], limit = fmax(d.drop_factor * median, d.drop_floor_px);
    if (out->view_rms[worst] <= limit || used <= AR_INTRINSICS_MIN_VIEWS) break;
    ar_log(AR_LOG_WARN, "intrinsics: view %d dropped: RMS %.3f px against the median %.3f px; solving again", worst,
           out->view_rms[worst], median);
    keep[worst] = false, used--;
  }
  out->views_used = used;
  coverage(views, keep, width, height, out);
  return AR_OK;
}

/* True when the newest view has the same target points as an earlier one, seen within 1 px RMS
 * (a camera held still adds nothing but weight); *earlier gets that view. */
static bool repeats_a_view(const ar_calib_views *v, int first, int count, int *earlier) {
  for (int e = 0, start = 0; e < v->views; start += v->counts[e++]) {
    if (v->counts[e] != count || memcmp(v->object + 3 * start, v->object + 3 * first, sizeof(double) * 3 * count)) continue;
    double sum = 0;
    for (int i = 0; i < 2 * count; i++) {
      double d = v->image[2 * start + i] - v->image[2 * first + i];
      sum += d * d;
    }
    if (sum / count < 1.0) return *earlier = e, true;
  }
  return false;
}

/* Room for one more view of count points; *first gets the index of its first point. */
static int grow_views(ar_calib_views *views, int count, int *first) {
  if (views->views >= AR_INTRINSICS_MAX_VIEWS) return AR_ERANGE;
  int total = 0;
  for (int v = 0; v < views->views; v++) total += views->counts[v];
  int *counts = realloc(views->counts, sizeof(int) * (size_t)(views->views + 1));
  if (counts) views->counts = counts;
  double *object = realloc(views->object, sizeof(double) * 3 * (size_t)(total + count));
  if (object) views->object = object;
  double *image = realloc(views->image, sizeof(double) * 2 * (size_t)(total + count));
  if (image) views->image = image;
  if (!counts || !object || !image) return AR_ENOMEM;
  *first = total;
  return AR_OK;
}

/* Keeps the points written at first as a view unless they repeat an earlier one. */
static int commit_view(ar_calib_views *views, int first, int count, int *earlier) {
  *earlier = -1;
  if (repeats_a_view(views, first, count, earlier)) return AR_EEXIST;
  views->counts[views->views++] = count;
  return AR_OK;
}

int ar_intrinsics_add_tags(ar_calib_views *views, const ar_board *board, const ar_detection *det, int n, int min_tags,
                           int *earlier) {
  int on_board = 0, k;
  *earlier = -1;
  for (int i = 0; i < n; i++) on_board += ar_board_find(board, det[i].id) >= 0;
  if (on_board < min_tags || on_board == 0) return AR_ERANGE;
  int rc = grow_views(views, 4 * on_board, &k);
  if (rc) return rc;
  int first = k;
  for (int i = 0; i < n; i++) {
    int tag = ar_board_find(board, det[i].id);
    if (tag < 0) continue;
    double corners[4][3];
    ar_board_tag_corners(board, tag, corners);
    for (int c = 0; c < 4; c++, k++) {
      memcpy(views->object + 3 * k, corners[c], sizeof corners[c]);
      views->image[2 * k] = det[i].corners[c][0], views->image[2 * k + 1] = det[i].corners[c][1];
    }
  }
  return commit_view(views, first, 4 * on_board, earlier);
}

int ar_intrinsics_add_chessboard(ar_calib_views *views, int cols, int rows, double square, const double *corners,
                                 int *earlier) {
  *earlier = -1;
  if (cols < 2 || rows < 2 || !(square > 0) || !corners) return AR_EINVAL;
  int first, n = cols * rows;
  int rc = grow_views(views, n, &first);
  if (rc) return rc;
  for (int i = 0; i < n; i++) {
    double *o = views->object + 3 * (first + i);
    o[0] = (i % cols) * square, o[1] = (i / cols) * square, o[2] = 0;
    views->image[2 * (first + i)] = corners[2 * i], views->image[2 * (first + i) + 1] = corners[2 * i + 1];
  }
  return commit_view(views, first, n, earlier);
}

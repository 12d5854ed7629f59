// The OpenCV bridge: the one C++ translation unit of arlux. Every entry point is extern "C",
// catches every exception, and returns an AR_* code.
#include "arcore.h"

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include <yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

namespace {

cv::Mat camera_matrix(const ar_camera *cam) {
  return (cv::Mat_<double>(3, 3) << cam->fx, 0, cam->cx, 0, cam->fy, cam->cy, 0, 0, 1);
}

bool is_rational(const ar_camera *cam) {
  return cam->dist[5] != 0 || cam->dist[6] != 0 || cam->dist[7] != 0;
}

cv::Mat distortion(const ar_camera *cam) {
  int n = cam->model == AR_CAMERA_FISHEYE ? 4 : (is_rational(cam) ? 8 : 5);
  cv::Mat d(1, n, CV_64F);
  for (int i = 0; i < n; i++) d.at<double>(0, i) = cam->dist[i];
  return d;
}

template <typename F> int guarded(const char *what, F f) {
  try {
    return f();
  } catch (const cv::Exception &e) {
    ar_log(AR_LOG_ERROR, "%s: OpenCV: %s", what, e.what());
  } catch (const std::exception &e) {
    ar_log(AR_LOG_ERROR, "%s: %s", what, e.what());
  } catch (...) {
    ar_log(AR_LOG_ERROR, "%s: unknown C++ exception", what);
  }
  return AR_EOPENCV;
}

/* A YAML file (not XML) checked by libyaml before OpenCV's reader sees it: OpenCV 4.6's YAML parser
 * loops for ever on some malformed files (fuzz_camera found one, kept in fuzz/findings/camera); a
 * file libyaml parses into a mapping is one OpenCV reads. OpenCV's "%YAML:1.0" directive (not YAML's
 * own syntax) is read as "%YAML 1.1". */
int yaml_checked(const std::string &content, const char *path) {
  size_t first = content.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && content[first] == '<') return AR_OK; /* XML */
  std::string text = content;
  if (text.compare(0, 5, "%YAML") == 0) text.replace(0, std::min(text.find('\n'), text.size()), "%YAML 1.1");
  yaml_parser_t parser;
  yaml_document_t doc;
  yaml_parser_initialize(&parser);
  yaml_parser_set_input_string(&parser, (const unsigned char *)text.data(), text.size());
  int rc = AR_OK;
  if (!yaml_parser_load(&parser, &doc)) {
    ar_log(AR_LOG_ERROR, "%s:%zu: YAML: %s", path, parser.problem_mark.line + 1, parser.problem ? parser.problem : "error");
    rc = AR_EFORMAT;
  } else {
    yaml_node_t *root = yaml_document_get_root_node(&doc);
    if (!root || root->type != YAML_MAPPING_NODE) {
      ar_log(AR_LOG_ERROR, "%s: not a YAML mapping of keys", path);
      rc = AR_EFORMAT;
    }
    yaml_document_delete(&doc);
  }
  yaml_parser_delete(&parser);
  return rc;
}

/* Opens an OpenCV YAML/XML file from memory after ar_input_read_text checked it: a regular file,
 * bounded in size and nesting (FileStorage's parser recurses and overflows the stack otherwise). */
int open_storage(const char *path, cv::FileStorage &fs) {
  uint8_t *text;
  size_t size;
  int rc = ar_input_read_text(path, &text, &size);
  if (rc) {
    if (rc == AR_ENOENT) ar_log(AR_LOG_ERROR, "%s: cannot be opened", path);
    return rc;
  }
  if (size == 0) {
    free(text);
    ar_log(AR_LOG_ERROR, "%s: the file is empty", path);
    return AR_EFORMAT;
  }
  std::string content((const char *)text, size);
  free(text);
  rc = yaml_checked(content, path);
  if (rc) return rc;
  fs.open(content, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  if (!fs.isOpened()) {
    ar_log(AR_LOG_ERROR, "%s: cannot be read as an OpenCV YAML/XML file", path);
    return AR_EFORMAT;
  }
  return AR_OK;
}

/* The declared rows x cols of an !!opencv-matrix equal to the wanted ones and to its data's count. */
int checked_shape(const cv::FileNode &node, const char *path, const char *key, int rows, int cols) {
  if (!node["rows"].isInt() || !node["cols"].isInt() || !node["data"].isSeq() || (int)node["rows"] != rows ||
      (int)node["cols"] != cols || node["data"].size() != (size_t)rows * (size_t)cols) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' must be a %dx%d !!opencv-matrix with %d values", path, key, rows, cols, rows * cols);
    return AR_EFORMAT;
  }
  return AR_OK;
}

/* An !!opencv-matrix of floats whose declared shape is one of the allowed (rows x cols, cols 0:
 * any count up to max_values) and whose data holds exactly rows x cols numbers, checked before
 * OpenCV allocates it. */
int checked_matrix(const cv::FileNode &node, const char *path, const char *key, int rows, int max_values, cv::Mat &out) {
  if (!node.isMap() || !node["rows"].isInt() || !node["cols"].isInt() || !node["data"].isSeq()) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is not an !!opencv-matrix with rows, cols and data", path, key);
    return AR_EFORMAT;
  }
  int r = (int)node["rows"], c = (int)node["cols"];
  std::string dt = node["dt"].isString() ? (std::string)node["dt"] : "d";
  size_t n = node["data"].size();
  bool shape_ok = rows > 0 ? (r == rows && c == rows) : ((r == 1 || c == 1) && r >= 1 && c >= 1 && r * c <= max_values);
  if (!shape_ok || (size_t)r * (size_t)c != n) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' declares %dx%d with %zu values; %s", path, key, r, c, n,
           rows > 0 ? "it must be 3x3 with 9" : "it must be one row or column of its values");
    return AR_EFORMAT;
  }
  if (dt != "d" && dt != "f") {
    ar_log(AR_LOG_ERROR, "%s: key '%s' has dt '%s'; a calibration's values are floats ('d' or 'f')", path, key, dt.c_str());
    return AR_EFORMAT;
  }
  for (cv::FileNodeIterator it = node["data"].begin(); it != node["data"].end(); ++it)
    if (!(*it).isReal() && !(*it).isInt()) {
      ar_log(AR_LOG_ERROR, "%s: key '%s' holds a value that is not a number", path, key);
      return AR_EFORMAT;
    }
  node >> out;
  out.convertTo(out, CV_64F);
  return AR_OK;
}

/* A whole number within [1, AR_CAMERA_MAX_SIDE] (OpenCV wraps larger numbers into int, which lands
 * outside this range too). */
int image_side(const cv::FileStorage &fs, const char *path, const char *key, int *out) {
  cv::FileNode n = fs[key];
  if (!n.isInt() || (int)n < 1 || (int)n > AR_CAMERA_MAX_SIDE) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' must be a whole number of pixels within 1..%d", path, key, AR_CAMERA_MAX_SIDE);
    return AR_EFORMAT;
  }
  *out = (int)n;
  return AR_OK;
}

/* The distortion model's name: OpenCV's own files have none (plumb_bob, or rational with 8). */
int distortion_model(const cv::FileStorage &fs, const char *path, ar_camera_model *model) {
  cv::FileNode n = fs["distortion_model"];
  std::string name = n.empty() ? "plumb_bob" : (n.isString() ? (std::string)n : "");
  static const char *pinhole[] = {"plumb_bob", "rational_polynomial", "radtan", "pinhole"};
  for (const char *p : pinhole)
    if (name == p) return *model = AR_CAMERA_PINHOLE, (int)AR_OK;
  if (name == "fisheye" || name == "equidistant") return *model = AR_CAMERA_FISHEYE, (int)AR_OK;
  ar_log(AR_LOG_ERROR, "%s: key 'distortion_model' '%s' is not plumb_bob, rational_polynomial, fisheye or equidistant",
         path, name.c_str());
  return AR_EFORMAT;
}

int read_camera(const char *path, ar_camera *cam) {
  cv::FileStorage fs;
  int rc = open_storage(path, fs);
  if (rc) return rc;
  const char *keys[] = {"camera_matrix", "distortion_coefficients", "image_width", "image_height"};
  for (const char *key : keys)
    if (fs[key].empty()) {
      ar_log(AR_LOG_ERROR, "%s: key '%s' is missing", path, key);
      return AR_EFORMAT;
    }
  cv::Mat K, D;
  rc = checked_matrix(fs["camera_matrix"], path, "camera_matrix", 3, 9, K);
  if (!rc) rc = checked_matrix(fs["distortion_coefficients"], path, "distortion_coefficients", 0, 14, D);
  if (!rc) rc = distortion_model(fs, path, &cam->model);
  if (!rc) rc = image_side(fs, path, "image_width", &cam->width);
  if (!rc) rc = image_side(fs, path, "image_height", &cam->height);
  if (rc) return rc;
  int n = (int)D.total();
  bool n_ok = cam->model == AR_CAMERA_FISHEYE ? n == 4 : (n == 4 || n == 5 || n == 8);
  if (!n_ok) {
    ar_log(AR_LOG_ERROR, "%s: key 'distortion_coefficients' has %d values; the %s model takes %s", path, n,
           cam->model == AR_CAMERA_FISHEYE ? "fisheye" : "pinhole", cam->model == AR_CAMERA_FISHEYE ? "4" : "4, 5 or 8");
    return AR_EFORMAT;
  }
  double k9[9];
  for (int i = 0; i < 9; i++) k9[i] = K.at<double>(i / 3, i % 3);
  if (ar_camera_matrix_check(k9, path, "camera_matrix")) return AR_EFORMAT;
  for (int i = 0; i < n; i++) cam->dist[i] = D.at<double>(i);
  cam->fx = K.at<double>(0, 0), cam->fy = K.at<double>(1, 1);
  cam->cx = K.at<double>(0, 2), cam->cy = K.at<double>(1, 2);
  if (!fs["max_theta"].empty()) fs["max_theta"] >> cam->max_theta;
  if (ar_camera_validate(cam)) return AR_EFORMAT; /* its message says what (one line: the caller names the file) */
  return AR_OK;
}

} // namespace

extern "C" int ar_cv_project_points(const ar_camera *cam, const double *points, int n,
                                    double *pixels) {
  return guarded("projectPoints", [&]() {
    if (n <= 0) return (int)AR_EINVAL;
    std::vector<cv::Point3d> obj(n);
    for (int i = 0; i < n; i++) obj[i] = {points[3 * i], points[3 * i + 1], points[3 * i + 2]};
    std::vector<cv::Point2d> img;
    cv::Vec3d zero(0, 0, 0);
    if (cam->model == AR_CAMERA_FISHEYE)
      cv::fisheye::projectPoints(obj, img, zero, zero, camera_matrix(cam), distortion(cam));
    else
      cv::projectPoints(obj, zero, zero, camera_matrix(cam), distortion(cam), img);
    for (int i = 0; i < n; i++) pixels[2 * i] = img[i].x, pixels[2 * i + 1] = img[i].y;
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_write_camera(const char *path, const ar_camera *cam, double rms) {
  return guarded(path, [&]() {
    std::string tmp = std::string(path) + ".tmp";
    {
      cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
      if (!fs.isOpened()) return (int)AR_EIO;
      fs << "image_width" << cam->width << "image_height" << cam->height;
      fs << "camera_matrix" << camera_matrix(cam);
      fs << "distortion_model"
         << (cam->model == AR_CAMERA_FISHEYE ? "fisheye" : (is_rational(cam) ? "rational_polynomial" : "plumb_bob"));
      fs << "distortion_coefficients" << distortion(cam);
      if (cam->model == AR_CAMERA_FISHEYE && cam->max_theta > 0) fs << "max_theta" << cam->max_theta;
      if (rms >= 0) fs << "avg_reprojection_error" << rms;
      fs.release();
    }
    if (std::rename(tmp.c_str(), path) != 0) return (int)AR_EIO;
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_read_camera(const char *path, ar_camera *cam) {
  *cam = ar_camera{};
  return guarded(path, [&]() { return read_camera(path, cam); });
}

extern "C" int ar_cv_write_matrices(const char *path, const ar_cv_named_matrix *m, int n, const char *producer) {
  return guarded(path, [&]() {
    std::string tmp = std::string(path) + ".tmp";
    {
      cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
      if (!fs.isOpened()) return (int)AR_EIO;
      if (producer) fs << "producer" << producer;
      for (int i = 0; i < n; i++) {
        if (m[i].rows * m[i].cols == 1) fs << m[i].key << m[i].data[0];
        else fs << m[i].key << cv::Mat(m[i].rows, m[i].cols, CV_64F, m[i].data);
      }
      fs.release();
    }
    if (std::rename(tmp.c_str(), path) != 0) return (int)AR_EIO;
    return (int)AR_OK;
  });
}

static int read_matrix(const cv::FileStorage &fs, const char *path, ar_cv_named_matrix *m) {
  cv::FileNode node = fs[m->key];
  m->found = !node.empty();
  if (!m->found) {
    if (m->optional) return AR_OK;
    ar_log(AR_LOG_ERROR, "%s: key '%s' is missing", path, m->key);
    return AR_EFORMAT;
  }
  cv::Mat v;
  if (node.isReal() || node.isInt()) v = (cv::Mat_<double>(1, 1) << (double)node);
  else if (node.isMap()) {
    int rc = checked_shape(node, path, m->key, m->rows, m->cols);
    if (rc) return rc;
    node >> v;
  } else {
    ar_log(AR_LOG_ERROR, "%s: key '%s' is neither a number nor an !!opencv-matrix", path, m->key);
    return AR_EFORMAT;
  }
  if (v.empty() || v.rows != m->rows || v.cols != m->cols) {
    ar_log(AR_LOG_ERROR, "%s: key '%s' must be %dx%d, not %dx%d", path, m->key, m->rows, m->cols, v.rows, v.cols);
    return AR_EFORMAT;
  }
  v.convertTo(v, CV_64F);
  for (int i = 0; i < m->rows * m->cols; i++) {
    double x = v.at<double>(i / m->cols, i % m->cols);
    if (!std::isfinite(x)) {
      ar_log(AR_LOG_ERROR, "%s: key '%s' holds a value that is not a finite number", path, m->key);
      return AR_EFORMAT;
    }
    m->data[i] = x;
  }
  return AR_OK;
}

extern "C" int ar_cv_read_matrices(const char *path, ar_cv_named_matrix *m, int n) {
  return guarded(path, [&]() {
    cv::FileStorage fs;
    int rc = open_storage(path, fs);
    if (rc) return rc;
    for (int i = 0; i < n; i++) {
      int rc = read_matrix(fs, path, &m[i]);
      if (rc) return rc;
    }
    return (int)AR_OK;
  });
}

/* Half the smallest distance between neighbouring corners along rows, as cornerSubPix's half window
 * (2 to 5 px), so that the window never reaches the next corner. */
static int subpix_half_window(const std::vector<cv::Point2f> &c, int cols) {
  double d = 1e9;
  for (size_t i = 0; i + 1 < c.size(); i++)
    if ((int)(i % cols) != cols - 1) d = std::min(d, (double)cv::norm(c[i + 1] - c[i]));
  return std::max(2, std::min(5, (int)(d / 2) - 1));
}

extern "C" int ar_cv_find_chessboard(const ar_image *gray, int cols, int rows, double *corners, bool *found) {
  *found = false;
  return guarded("findChessboardCorners", [&]() {
    if (!gray || gray->format != AR_PIX_GRAY8 || cols < 2 || rows < 2) return (int)AR_EINVAL;
    cv::Mat img(gray->height, gray->width, CV_8UC1, gray->data, gray->stride);
    std::vector<cv::Point2f> c;
    if (!cv::findChessboardCorners(img, cv::Size(cols, rows), c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      return (int)AR_OK;
    int w = subpix_half_window(c, cols);
    cv::cornerSubPix(img, c, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    for (size_t i = 0; i < c.size(); i++) corners[2 * i] = c[i].x, corners[2 * i + 1] = c[i].y;
    *found = true;
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_refine_corners(const ar_image *gray, double *points, int n, int half_window) {
  return guarded("cornerSubPix", [&]() {
    if (!gray || gray->format != AR_PIX_GRAY8 || n < 0 || half_window < 1) return (int)AR_EINVAL;
    if (n == 0) return (int)AR_OK;
    cv::Mat img(gray->height, gray->width, CV_8UC1, gray->data, gray->stride);
    std::vector<cv::Point2f> c((size_t)n);
    for (int i = 0; i < n; i++) c[(size_t)i] = cv::Point2f((float)points[2 * i], (float)points[2 * i + 1]);
    cv::cornerSubPix(img, c, cv::Size(half_window, half_window), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    for (int i = 0; i < n; i++) points[2 * i] = c[(size_t)i].x, points[2 * i + 1] = c[(size_t)i].y;
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_aruco_detect(const ar_image *gray, int refine, ar_cv_marker *out, int max, int *count) {
  *count = 0;
  return guarded("aruco::detectMarkers", [&]() {
    if (!gray || gray->format != AR_PIX_GRAY8 || refine < 0 || refine > 2) return (int)AR_EINVAL;
    cv::Mat img(gray->height, gray->width, CV_8UC1, gray->data, gray->stride);
    static const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
    cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
    static const int methods[3] = {cv::aruco::CORNER_REFINE_NONE, cv::aruco::CORNER_REFINE_SUBPIX,
                                   cv::aruco::CORNER_REFINE_APRILTAG};
    params->cornerRefinementMethod = methods[refine];
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dict, corners, ids, params);
    *count = (int)ids.size();
    for (int i = 0; i < (int)ids.size() && i < max; i++) {
      out[i].id = ids[i];
      for (int k = 0; k < 4; k++) out[i].corners[k][0] = corners[i][k].x, out[i].corners[k][1] = corners[i][k].y;
    }
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_read_float_image(const char *path, ar_image *img) {
  *img = ar_image{};
  return guarded(path, [&]() {
    cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (m.empty() || m.depth() != CV_32F || (m.channels() != 3 && m.channels() != 4)) {
      ar_log(AR_LOG_ERROR, "%s: OpenCV cannot read it as a 3 or 4 channel float image", path);
      return (int)AR_EFORMAT;
    }
    int rc = ar_image_alloc(img, AR_PIX_RGBF, m.cols, m.rows);
    if (rc) return rc;
    int ch = m.channels();
    for (int y = 0; y < m.rows; y++) {
      const float *src = m.ptr<float>(y); /* B G R (A) */
      float *dst = static_cast<float *>(ar_image_at(img, 0, y));
      for (int x = 0; x < m.cols; x++)
        for (int c = 0; c < 3; c++) dst[3 * x + c] = src[ch * x + 2 - c];
    }
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_solve_pnp(const double *object, const double *normalised, int n, bool planar,
                               ar_pose solutions[2], int *count) {
  *count = 0;
  return guarded("solvePnP", [&]() {
    if (n < 4) return (int)AR_EINVAL;
    std::vector<cv::Point3d> obj(n);
    std::vector<cv::Point2d> img(n);
    for (int i = 0; i < n; i++) {
      obj[i] = {object[3 * i], object[3 * i + 1], object[3 * i + 2]};
      img[i] = {normalised[2 * i], normalised[2 * i + 1]};
    }
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D;
    std::vector<cv::Mat> rvecs, tvecs;
    cv::solvePnPGeneric(obj, img, K, D, rvecs, tvecs, false, planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP);
    /* With more than one tag the second planar solution is far worse: only a single tag keeps two. */
    int m = (int)std::min<size_t>(n == 4 ? 2 : 1, rvecs.size());
    for (int k = 0; k < m; k++) {
      double rv[3] = {rvecs[k].at<double>(0), rvecs[k].at<double>(1), rvecs[k].at<double>(2)};
      double tv[3] = {tvecs[k].at<double>(0), tvecs[k].at<double>(1), tvecs[k].at<double>(2)};
      ar_pose_from_rvec(&solutions[k], rv, tv);
    }
    *count = m;
    return m > 0 ? (int)AR_OK : (int)AR_ENOCONVERGE;
  });
}

extern "C" int ar_cv_merge_debevec(const ar_image *const *images, const double *seconds, int n,
                                   const double (*response)[256], int threads, ar_image *out) {
  return guarded("MergeDebevec", [&]() {
    if (n < 1 || !out || out->format != AR_PIX_RGBF) return (int)AR_EINVAL;
    std::vector<cv::Mat> src;
    std::vector<float> times;
    for (int i = 0; i < n; i++) {
      src.emplace_back(images[i]->height, images[i]->width, CV_8UC3, images[i]->data, images[i]->stride);
      times.push_back((float)seconds[i]);
    }
    cv::Mat resp(256, 1, CV_32FC3);
    for (int z = 0; z < 256; z++)
      for (int c = 0; c < 3; c++) resp.at<cv::Vec3f>(z)[c] = (float)std::max(response[c][z], 1e-30);
    cv::Mat dst;
    int before = cv::getNumThreads();
    cv::setNumThreads(threads);
    cv::createMergeDebevec()->process(src, dst, times, resp);
    cv::setNumThreads(before);
    for (int y = 0; y < out->height; y++)
      std::memcpy(ar_image_at(out, 0, y), dst.ptr<float>(y), (size_t)out->width * 3 * sizeof(float));
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_least_squares(const double *A, const double *b, int m, int n, double *x) {
  return guarded("least squares", [&]() {
    if (m < n || n < 1) return (int)AR_EINVAL;
    cv::Mat a(m, n, CV_64F, const_cast<double *>(A)), bb(m, 1, CV_64F, const_cast<double *>(b)), xx;
    if (!cv::solve(a, bb, xx, cv::DECOMP_SVD)) return (int)AR_ENOCONVERGE;
    for (int i = 0; i < n; i++) x[i] = xx.at<double>(i);
    return (int)AR_OK;
  });
}

/* A bracket as OpenCV's images and times (the images borrowed). */
static void bracket_mats(const ar_image *const *images, const double *seconds, int n, std::vector<cv::Mat> &src,
                         std::vector<float> &times) {
  for (int i = 0; i < n; i++) {
    src.emplace_back(images[i]->height, images[i]->width, CV_8UC3, images[i]->data, images[i]->stride);
    times.push_back((float)seconds[i]);
  }
}

/* An OpenCV response (256 x 1, 3 channels) as ours, X(128) = 1 per channel. */
static void normalised_response(const cv::Mat &resp, double (*response)[256]) {
  for (int c = 0; c < 3; c++) {
    double mid = resp.at<cv::Vec3f>(128)[c];
    for (int z = 0; z < 256; z++) response[c][z] = resp.at<cv::Vec3f>(z)[c] / mid;
  }
}

extern "C" int ar_cv_calibrate_debevec(const ar_image *const *images, const double *seconds, int n, int samples,
                                       double (*response)[256]) {
  return guarded("CalibrateDebevec", [&]() {
    std::vector<cv::Mat> src;
    std::vector<float> times;
    bracket_mats(images, seconds, n, src, times);
    cv::Mat resp;
    cv::createCalibrateDebevec(samples > 0 ? samples : 70)->process(src, resp, times);
    normalised_response(resp, response);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_calibrate_robertson(const ar_image *const *images, const double *seconds, int n, int max_iter,
                                         double threshold, double (*response)[256]) {
  return guarded("CalibrateRobertson", [&]() {
    std::vector<cv::Mat> src;
    std::vector<float> times;
    bracket_mats(images, seconds, n, src, times);
    cv::Mat resp;
    cv::createCalibrateRobertson(max_iter > 0 ? max_iter : 30, threshold > 0 ? (float)threshold : 0.01f)
        ->process(src, resp, times);
    normalised_response(resp, response);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_read_point_views(const char *path, int dims, double **values, int **counts, int *views) {
  *values = nullptr, *counts = nullptr, *views = 0;
  return guarded(path, [&]() {
    cv::FileStorage fs;
    int rc = open_storage(path, fs);
    if (rc) return rc;
    std::vector<double> all;
    std::vector<int> n;
    for (int v = 0;; v++) {
      cv::FileNode node = fs["image_" + std::to_string(v)];
      if (node.empty()) break;
      std::vector<double> nums;
      node >> nums;
      if (nums.empty() || nums.size() % dims != 0) {
        ar_log(AR_LOG_ERROR, "%s: image_%d has %zu numbers, not a multiple of %d", path, v, nums.size(), dims);
        return (int)AR_EFORMAT;
      }
      all.insert(all.end(), nums.begin(), nums.end());
      n.push_back((int)(nums.size() / dims));
    }
    if (n.empty()) {
      ar_log(AR_LOG_ERROR, "%s: no image_0 key", path);
      return (int)AR_EFORMAT;
    }
    *values = static_cast<double *>(malloc(sizeof(double) * all.size()));
    *counts = static_cast<int *>(malloc(sizeof(int) * n.size()));
    if (!*values || !*counts) {
      free(*values), free(*counts);
      *values = nullptr, *counts = nullptr;
      return (int)AR_ENOMEM;
    }
    std::copy(all.begin(), all.end(), *values);
    std::copy(n.begin(), n.end(), *counts);
    *views = (int)n.size();
    return (int)AR_OK;
  });
}

/* The view fisheye::calibrate's CALIB_CHECK_COND names ("Ill-conditioned matrix for input array N"), or -1. */
static int ill_conditioned_view(const cv::Exception &e) {
  const char *key = "Ill-conditioned matrix for input array ";
  const char *at = std::strstr(e.what(), key);
  return at ? std::atoi(at + std::strlen(key)) : -1;
}

/* The views' points as OpenCV's vectors. */
static void view_points(const ar_calib_views *views, std::vector<std::vector<cv::Point3d>> &obj,
                        std::vector<std::vector<cv::Point2d>> &img) {
  obj.assign((size_t)views->views, {}), img.assign((size_t)views->views, {});
  for (int v = 0, k = 0; v < views->views; v++)
    for (int i = 0; i < views->counts[v]; i++, k++) {
      obj[(size_t)v].emplace_back(views->object[3 * k], views->object[3 * k + 1], views->object[3 * k + 2]);
      img[(size_t)v].emplace_back(views->image[2 * k], views->image[2 * k + 1]);
    }
}

/* K, D and the views' poses into cam (intrinsics and distortion) and poses (may be NULL). */
static void solved(const cv::Mat &K, cv::Mat D, const std::vector<cv::Mat> &rvecs, const std::vector<cv::Mat> &tvecs,
                   ar_camera *cam, ar_pose *poses) {
  cam->fx = K.at<double>(0, 0), cam->fy = K.at<double>(1, 1);
  cam->cx = K.at<double>(0, 2), cam->cy = K.at<double>(1, 2);
  memset(cam->dist, 0, sizeof cam->dist);
  D = D.reshape(1, 1);
  for (int i = 0; i < (int)D.total() && i < 8; i++) cam->dist[i] = D.at<double>(0, i);
  for (size_t v = 0; poses && v < rvecs.size(); v++) {
    cv::Mat r = rvecs[v].reshape(1, 3), t = tvecs[v].reshape(1, 3);
    r.convertTo(r, CV_64F), t.convertTo(t, CV_64F);
    double rv[3] = {r.at<double>(0), r.at<double>(1), r.at<double>(2)};
    double tv[3] = {t.at<double>(0), t.at<double>(1), t.at<double>(2)};
    ar_pose_from_rvec(&poses[v], rv, tv);
  }
}

static const cv::TermCriteria fisheye_stop(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 1e-6);

extern "C" int ar_cv_calibrate_camera(const ar_calib_views *views, bool rational, ar_camera *cam, double *rms,
                                      ar_pose *poses, int *ill_view) {
  *ill_view = -1;
  return guarded("calibration", [&]() {
    std::vector<std::vector<cv::Point3d>> obj;
    std::vector<std::vector<cv::Point2d>> img;
    view_points(views, obj, img);
    cv::Size size(cam->width, cam->height);
    cv::Mat K, D;
    std::vector<cv::Mat> rvecs, tvecs;
    if (cam->model == AR_CAMERA_FISHEYE) {
      int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_CHECK_COND | cv::fisheye::CALIB_FIX_SKEW;
      try {
        *rms = cv::fisheye::calibrate(obj, img, size, K, D, rvecs, tvecs, flags, fisheye_stop);
      } catch (const cv::Exception &e) {
        *ill_view = ill_conditioned_view(e);
        if (*ill_view < 0 && std::strstr(e.what(), "InitExtrinsics")) *ill_view = AR_CV_SOME_VIEW;
        if (*ill_view == -1) throw;
        return (int)AR_EDOMAIN;
      }
    } else {
      /* calibrateCamera takes single-precision points only */
      std::vector<std::vector<cv::Point3f>> objf(obj.size());
      std::vector<std::vector<cv::Point2f>> imgf(img.size());
      for (size_t v = 0; v < obj.size(); v++) {
        for (const auto &p : obj[v]) objf[v].emplace_back((float)p.x, (float)p.y, (float)p.z);
        for (const auto &p : img[v]) imgf[v].emplace_back((float)p.x, (float)p.y);
      }
      *rms = cv::calibrateCamera(objf, imgf, size, K, D, rvecs, tvecs, rational ? cv::CALIB_RATIONAL_MODEL : 0);
    }
    solved(K, D, rvecs, tvecs, cam, poses);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_calibrate_fisheye_from(const ar_calib_views *views, const ar_camera *guess, ar_camera *cam,
                                            double *rms, ar_pose *poses) {
  return guarded("fisheye calibration from a first solve", [&]() {
    if (guess->model != AR_CAMERA_FISHEYE) return (int)AR_EINVAL;
    std::vector<std::vector<cv::Point3d>> obj;
    std::vector<std::vector<cv::Point2d>> img;
    view_points(views, obj, img);
    cv::Mat K = (cv::Mat_<double>(3, 3) << guess->fx, 0, guess->cx, 0, guess->fy, guess->cy, 0, 0, 1);
    cv::Mat D = (cv::Mat_<double>(4, 1) << guess->dist[0], guess->dist[1], guess->dist[2], guess->dist[3]);
    std::vector<cv::Mat> rvecs, tvecs;
    int flags = cv::fisheye::CALIB_USE_INTRINSIC_GUESS | cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC |
                cv::fisheye::CALIB_FIX_SKEW;
    *rms = cv::fisheye::calibrate(obj, img, cv::Size(guess->width, guess->height), K, D, rvecs, tvecs, flags,
                                  fisheye_stop);
    *cam = *guess;
    solved(K, D, rvecs, tvecs, cam, poses);
    return (int)AR_OK;
  });
}

extern "C" void ar_calib_views_free(ar_calib_views *v) {
  free(v->counts), free(v->object), free(v->image);
  *v = ar_calib_views{};
}

/* >>drawing (pictures of the analysis commands) --------------------------------------------------- */

static bool drawable(const ar_image *img) { return img && img->format == AR_PIX_RGB8 && img->data; }

static cv::Mat rgb_view(ar_image *img) { return cv::Mat(img->height, img->width, CV_8UC3, img->data, img->stride); }

/* Our images are R G B; OpenCV takes the colour as given, so R stays first. */
static cv::Scalar colour(const uint8_t rgb[3]) { return cv::Scalar(rgb[0], rgb[1], rgb[2]); }

/* Sub-pixel coordinates as OpenCV's fixed point (4 fractional bits). */
static cv::Point fixed(const double p[2]) { return cv::Point((int)lround(p[0] * 16), (int)lround(p[1] * 16)); }

extern "C" int ar_cv_draw_line(ar_image *img, const double a[2], const double b[2], const uint8_t rgb[3], int thickness) {
  if (!drawable(img) || !std::isfinite(a[0]) || !std::isfinite(a[1]) || !std::isfinite(b[0]) || !std::isfinite(b[1]))
    return AR_EINVAL;
  return guarded("drawing a line", [&]() {
    cv::Mat m = rgb_view(img);
    cv::line(m, fixed(a), fixed(b), colour(rgb), thickness < 1 ? 1 : thickness, cv::LINE_AA, 4);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_draw_circle(ar_image *img, const double c[2], double radius, const uint8_t rgb[3], int thickness) {
  if (!drawable(img) || !std::isfinite(c[0]) || !std::isfinite(c[1]) || !(radius >= 0 && radius < 1e6)) return AR_EINVAL;
  return guarded("drawing a circle", [&]() {
    cv::Mat m = rgb_view(img);
    cv::circle(m, fixed(c), (int)lround(radius * 16), colour(rgb), thickness < 0 ? cv::FILLED : (thickness ? thickness : 1),
               cv::LINE_AA, 4);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_draw_page_text(ar_image *img, const double at[2], const char *text, double height_px,
                                    bool right_aligned, uint8_t value) {
  if (!img || img->format != AR_PIX_GRAY8 || !img->data || !text || !std::isfinite(at[0]) || !std::isfinite(at[1]) ||
      !(height_px > 0 && height_px < 2000))
    return AR_EINVAL;
  return guarded("drawing text", [&]() {
    cv::Mat m(img->height, img->width, CV_8UC1, img->data, img->stride);
    double scale = height_px / 22.0; /* Hershey simplex: 22 px tall at scale 1 */
    int thick = std::max(1, (int)lround(height_px / 12)), base = 0;
    cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
    cv::Point p((int)lround(right_aligned ? at[0] - size.width : at[0]), (int)lround(at[1]));
    cv::putText(m, text, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(value), thick, cv::LINE_AA);
    return (int)AR_OK;
  });
}

extern "C" int ar_cv_draw_text(ar_image *img, const double at[2], const char *text, double height_px, const uint8_t rgb[3]) {
  if (!drawable(img) || !text || !std::isfinite(at[0]) || !std::isfinite(at[1]) || !(height_px > 0 && height_px < 1000))
    return AR_EINVAL;
  return guarded("drawing text", [&]() {
    cv::Mat m = rgb_view(img);
    double scale = height_px / 22.0; /* Hershey simplex: 22 px tall at scale 1 */
    int thick = height_px > 24 ? 2 : 1;
    cv::Point p((int)lround(at[0]), (int)lround(at[1]));
    cv::putText(m, text, p, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
    cv::putText(m, text, p, cv::FONT_HERSHEY_SIMPLEX, scale, colour(rgb), thick, cv::LINE_AA);
    return (int)AR_OK;
  });
}

/* Environment maps as users have them: lat-long (equirectangular, 2:1), Debevec's angular map (a
 * square "light probe": the radius from the centre is the angle from the view direction, linearly, to
 * 180 degrees at the rim) and a mirror ball (a square photo of a chrome sphere seen from afar: the
 * sphere's normal at image point (s, t) reflects the view ray). A square map is one or the other, and
 * only the user knows which; any other shape is neither (a 512 x 768 photo is no lat-long map).
 *
 * The square formats' frame: the photo's up is the zenith (+z of the board frame), its view direction
 * (into the picture) azimuth 0 (+x), its right -y (so that x, y, z are right-handed). They are
 * resampled into a lat-long map (bilinear), turned by an azimuth. */
#include "arlighting.h"

#include <math.h>
#include <string.h>

const char *ar_env_format_name(enum ar_env_format f) {
  switch (f) {
  case AR_ENV_LATLONG: return "latlong";
  case AR_ENV_ANGULAR: return "angular";
  case AR_ENV_MIRROR_BALL: return "mirror-ball";
  default: return "guess";
  }
}

bool ar_env_format_parse(const char *name, enum ar_env_format *out) {
  static const enum ar_env_format all[] = {AR_ENV_LATLONG, AR_ENV_ANGULAR, AR_ENV_MIRROR_BALL};
  for (int i = 0; i < 3; i++)
    if (strcmp(name, ar_env_format_name(all[i])) == 0) return *out = all[i], true;
  return false;
}

int ar_env_format_check(int width, int height, enum ar_env_format asked, enum ar_env_format *format) {
  bool latlong = width == 2 * height, square = width == height;
  if (asked == AR_ENV_GUESS) {
    if (latlong) return *format = AR_ENV_LATLONG, AR_OK;
    if (square) {
      ar_log(AR_LOG_ERROR, "a square %dx%d map is an angular map or a mirror ball: say which (--env-format angular|mirror-ball)",
             width, height);
      return AR_EINVAL;
    }
  } else if ((asked == AR_ENV_LATLONG && latlong) || (asked != AR_ENV_LATLONG && square)) {
    return *format = asked, AR_OK;
  }
  ar_log(AR_LOG_ERROR, "a %dx%d image is not an environment map: a lat-long map is twice as wide as high, an angular "
                       "map or a mirror ball square", width, height);
  return AR_EFORMAT;
}

/* The square map's point (s, t in -1..1, t up) that sees direction d of the photo's frame (x right,
 * y up, z towards the camera); false where the format has none. */
static bool square_point(enum ar_env_format f, const double d[3], double *s, double *t) {
  double side = sqrt(d[0] * d[0] + d[1] * d[1]);
  if (f == AR_ENV_ANGULAR) { /* Debevec: r = acos(-d_z) / pi */
    double r = acos(fmax(-1, fmin(1, -d[2]))) / M_PI;
    *s = side > 0 ? d[0] / side * r : 0, *t = side > 0 ? d[1] / side * r : 0;
    return true;
  }
  /* mirror ball: the normal halfway between the reflected direction and the view back to the camera */
  double h[3] = {d[0], d[1], d[2] + 1}, len = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
  if (!(len > 1e-9)) return false; /* straight behind the ball */
  *s = h[0] / len, *t = h[1] / len;
  return true;
}

static void bilinear(const ar_image *img, double x, double y, float out[3]) {
  x = fmin(fmax(x, 0), img->width - 1), y = fmin(fmax(y, 0), img->height - 1);
  int x0 = (int)x, y0 = (int)y, x1 = x0 + 1 < img->width ? x0 + 1 : x0, y1 = y0 + 1 < img->height ? y0 + 1 : y0;
  double fx = x - x0, fy = y - y0;
  const float *a = ar_image_at(img, x0, y0), *b = ar_image_at(img, x1, y0), *c = ar_image_at(img, x0, y1),
              *d = ar_image_at(img, x1, y1);
  for (int k = 0; k < 3; k++)
    out[k] = (float)((1 - fy) * ((1 - fx) * a[k] + fx * b[k]) + fy * ((1 - fx) * c[k] + fx * d[k]));
}

int ar_env_to_latlong(const ar_image *in, enum ar_env_format format, double rotate_deg, double scale, ar_image *out) {
  memset(out, 0, sizeof *out);
  if (!in || in->format != AR_PIX_RGBF || !(scale > 0) || !isfinite(rotate_deg)) return AR_EINVAL;
  bool square = format == AR_ENV_ANGULAR || format == AR_ENV_MIRROR_BALL;
  int h = square ? in->height : in->height, w = 2 * h;
  int rc = ar_image_alloc(out, AR_PIX_RGBF, w, h);
  if (rc) return rc;
  double turn = rotate_deg * M_PI / 180, c = cos(turn), s = sin(turn);
  for (int v = 0; v < h; v++)
    for (int u = 0; u < w; u++) {
      double d[3], r[3];
      ar_latlong_direction(w, h, u, v, d);
      r[0] = c * d[0] + s * d[1], r[1] = -s * d[0] + c * d[1], r[2] = d[2]; /* the map turned by +rotate about z */
      float *o = ar_image_at(out, u, v);
      if (!square) {
        double x, y;
        ar_latlong_coords(in->width, in->height, r, &x, &y);
        x = fmod(x + in->width, in->width);
        bilinear(in, x, y, o);
      } else {
        double photo[3] = {-r[1], r[2], -r[0]}, ps, pt; /* board (x fwd, y left, z up) to photo (right, up, back) */
        if (square_point(format, photo, &ps, &pt)) bilinear(in, (ps + 1) / 2 * in->width - 0.5, (1 - pt) / 2 * in->height - 0.5, o);
        else memset(o, 0, 3 * sizeof *o);
      }
      for (int k = 0; k < 3; k++) o[k] = (float)(o[k] * scale);
    }
  return AR_OK;
}

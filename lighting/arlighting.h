/* arlighting: lighting reconstruction in pure C (no GL). So far: real spherical harmonics of any
 * order (Ramamoorthi & Hanrahan 2001 ordering and normalisation), their projection from lat-long
 * environment maps with exact texel solid angles, and order-2 irradiance by R&H's Eq. 13.
 * Fisheye probes, deringing, dominant lights and glossy maps come with the lighting issue. */
#ifndef ARLIGHTING_H
#define ARLIGHTING_H

#include "arcore.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AR_SH_MAX_ORDER 8
#define AR_SH_MAX_COEFFS ((AR_SH_MAX_ORDER + 1) * (AR_SH_MAX_ORDER + 1))

/* Coefficients per channel: (order + 1)^2; index of (l, m) is l * (l + 1) + m. */
static inline int ar_sh_count(int order) { return (order + 1) * (order + 1); }

/* The real basis at a unit direction: out[ar_sh_count(order)]. Y_1^-1 = 0.488603 y,
 * Y_1^0 = 0.488603 z, Y_1^1 = 0.488603 x (no Condon-Shortley phase, as R&H). */
int ar_sh_eval(int order, const double dir[3], double *out);

/* RGB coefficients of radiance: c[i][channel]. */
typedef struct ar_sh {
  int order;
  double c[AR_SH_MAX_COEFFS][3];
} ar_sh;

/* Projects a lat-long RGBF (or RGBAF) map (DESIGN.md's convention: top row +z, left edge azimuth 0
 * along +x, azimuth toward +y) with exact per-row solid angles. Non-finite and negative texels are
 * skipped and counted in *skipped (may be NULL). */
int ar_sh_project_latlong(const ar_image *env, int order, ar_sh *out, long *skipped);

/* Irradiance at a unit normal from order >= 2 coefficients (R&H 2001, Eq. 13). */
void ar_sh_irradiance(const ar_sh *sh, const double normal[3], double rgb[3]);

/* Irradiance at a unit normal from coefficients of any order: sum over l of A_l L_lm Y_lm(n), with
 * A_l the clamped cosine's zonal factors (A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4, 0 for odd l > 1). */
void ar_sh_irradiance_any(const ar_sh *sh, const double normal[3], double rgb[3]);
/* The clamped cosine's factor A_l. */
double ar_sh_cosine_band(int l);

/* Rotates coefficients by R (row-major, det +1): the coefficients of L(R^T d). Exact for order <= 2
 * (bands are rotated by least squares on 2l+1 sample directions, which is exact). */
int ar_sh_rotate(const ar_sh *in, const double R[9], ar_sh *out);

/* Deringing: a Gaussian window w_l = exp(-lambda l (l + 1)), lambda the smallest (to 1e-4) for which
 * the windowed clamped-cosine kernel is >= 0 everywhere, so that the irradiance of any non-negative
 * environment is >= 0. Fills w[0..order]. */
int ar_sh_dering_window(int order, double *w);
/* Multiplies band l by w[l]. */
void ar_sh_apply_window(ar_sh *sh, const double *w);

/* >>fisheye probe maps ---------------------------------------------------------------------- */

/* Per probe pixel: its direction in the board frame and its solid angle; pixels grouped into
 * cells of cell x cell pixels for projection. Precomputed once per calibration. */
typedef struct ar_probe_map ar_probe_map;

typedef struct ar_probe_map_desc {
  const ar_camera *camera;     /* a FISHEYE (or pinhole) model; borrowed for the call */
  const ar_pose *T_board_probe; /* the probe's pose on the board; NULL: identity */
  double max_theta;            /* radians from the axis that count as covered; 0: the model's */
  int cell;                    /* pixels per cell side for projection (1..64); 0: 8 */
  int max_order;               /* highest SH order projected with this map (0..8); 0: 2 */
} ar_probe_map_desc;

/* Caller frees with ar_probe_map_destroy. Solid angles are those of the spherical quadrilaterals
 * spanned by the pixel's corner rays (exact tiling of the covered region); pixels on the edge of
 * the covered region are split 8 x 8. */
int ar_probe_map_create(ar_probe_map **out, const ar_probe_map_desc *desc);
void ar_probe_map_destroy(ar_probe_map *m);
/* The covered solid angle (sr). */
double ar_probe_map_coverage(const ar_probe_map *m);
/* Pixel (x, y): its board-frame direction and solid angle (0 when not covered). */
double ar_probe_map_pixel(const ar_probe_map *m, int x, int y, float dir[3]);

/* What fills the directions the probe does not see (a fisheye looking up misses the table side). */
typedef struct ar_sh_fill {
  enum { AR_FILL_NONE, AR_FILL_CONSTANT, AR_FILL_GROUND } kind;
  double radiance[3]; /* AR_FILL_CONSTANT: the radiance of the unseen directions */
  double albedo[3];   /* AR_FILL_GROUND: the table's albedo; radiance = albedo / pi * E(+z) */
} ar_sh_fill;

/* Projects a probe radiance image (RGBF, the camera's size) onto SH of the given order in the board
 * frame. Pixels not finite or negative are skipped and counted (*skipped may be NULL); a cell of
 * skipped pixels keeps its direction with the rest of its pixels. No allocation. */
int ar_probe_project(ar_probe_map *m, const ar_image *radiance, int order,
                     const ar_sh_fill *fill, ar_sh *out, long *skipped);

/* >>lat-long maps --------------------------------------------------------------------------- */

/* The unit direction of lat-long texel centre (u + 0.5, v + 0.5) and the texel's solid angle. */
void ar_latlong_direction(int width, int height, double u, double v, double dir[3]);
double ar_latlong_texel_solid_angle(int width, int height, int row);
/* Continuous texel coordinates (u, v) of a direction (inverse of ar_latlong_direction). */
void ar_latlong_coords(int width, int height, const double dir[3], double *u, double *v);

#ifdef __cplusplus
}
#endif
#endif

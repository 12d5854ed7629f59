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

/* The unit direction of lat-long texel centre (u + 0.5, v + 0.5) and the texel's solid angle. */
void ar_latlong_direction(int width, int height, double u, double v, double dir[3]);
double ar_latlong_texel_solid_angle(int width, int height, int row);
/* Continuous texel coordinates (u, v) of a direction (inverse of ar_latlong_direction). */
void ar_latlong_coords(int width, int height, const double dir[3], double *u, double *v);

#ifdef __cplusplus
}
#endif
#endif

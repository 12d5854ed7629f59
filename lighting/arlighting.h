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
/* The defaults every command shares: the SH order the lighting is shaded with, and a light as a
 * region brighter than this many times the environment's mean luminance. */
#define AR_SH_ORDER_DEFAULT 4
#define AR_LIGHT_THRESHOLD_DEFAULT 5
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
/* The per-pixel arrays themselves (row-major; 3 floats a direction), borrowed from the map. */
void ar_probe_map_arrays(const ar_probe_map *m, const float **dirs, const float **omegas);

/* What fills the directions the probe does not see (a fisheye looking up misses the table side). */
typedef struct ar_sh_fill {
  enum { AR_FILL_NONE, AR_FILL_CONSTANT, AR_FILL_GROUND } kind;
  double radiance[3]; /* AR_FILL_CONSTANT: the radiance of the unseen directions */
  double albedo[3];   /* AR_FILL_GROUND: the table's albedo; radiance = albedo / pi * E(+z) */
} ar_sh_fill;

/* Projects a probe radiance image (RGBF, the camera's size) onto SH of the given order in the board
 * frame. Pixels not finite or negative are skipped (they add nothing) and counted (*skipped may be
 * NULL). No allocation. */
int ar_probe_project(ar_probe_map *m, const ar_image *radiance, int order,
                     const ar_sh_fill *fill, ar_sh *out, long *skipped);
/* Adds a constant radiance over the directions the probe does not see to sh. */
void ar_probe_map_add_fill(const ar_probe_map *m, const double radiance[3], ar_sh *sh);

/* >>dominant lights ------------------------------------------------------------------------ */

#define AR_MAX_LIGHTS 8

/* An environment as a grid of samples: a lat-long map, or a probe image with its map. */
typedef struct ar_env_view {
  const ar_image *radiance;   /* RGBF */
  const ar_probe_map *probe;  /* NULL: radiance is a lat-long map (wraps in azimuth, at the poles) */
} ar_env_view;

/* The scene model that lights are placed on (the paper intersects their rays with it). */
typedef struct ar_scene_model {
  enum { AR_SCENE_NONE, AR_SCENE_CEILING, AR_SCENE_ROOM } kind;
  double ceiling_z;            /* AR_SCENE_CEILING: the plane z = ceiling_z (board frame, m) */
  double room_min[3], room_max[3]; /* AR_SCENE_ROOM: the room's box, the probe inside it */
  double origin[3];            /* where the rays start: the probe's position (board frame) */
} ar_scene_model;

typedef struct ar_light {
  int id;                 /* stable over time once tracked (ar_light_tracker); -1 before */
  double dir[3];          /* radiance-weighted centroid, unit, board frame */
  double solid_angle;     /* sr */
  double radiance[3];     /* mean radiance above the local background */
  double power[3];        /* radiance x solid angle: what was taken out of the environment */
  bool placed;            /* position and area are known (the scene model was hit) */
  double position[3];     /* on the scene model, metres */
  double area;            /* m^2 of the scene model it covers */
  double share;           /* its share of the irradiance at an upward normal (0..1) */
  double shadow_physical; /* = share: the part of the irradiance a blocker of the light removes */
  double shadow_paper;    /* 1 - L00(ambient) / L00(all): the paper's inverse normalised L00 */
} ar_light;

typedef struct ar_light_options {
  double threshold;  /* bright = luminance above threshold x the environment's mean; 0: AR_LIGHT_THRESHOLD_DEFAULT */
  double min_share;  /* lights with a smaller share stay in the SH; 0: 0.05 */
  int max_lights;    /* 0: 4 */
  ar_scene_model scene;
  /* When set: the SH (order >= 2, no fill) of the same environment, already projected; its L00
   * gives the mean and the integral and its irradiance the upward one, saving a pass. */
  const ar_sh *environment_sh;
  double coverage;   /* with environment_sh: the covered solid angle (0: 4 pi) */
} ar_light_options;

typedef struct ar_light_extractor ar_light_extractor;

/* Scratch for grids of width x height samples; no allocation per call afterwards. Caller frees with
 * ar_light_extractor_destroy. */
int ar_light_extractor_create(ar_light_extractor **out, int width, int height);
void ar_light_extractor_destroy(ar_light_extractor *x);
/* Finds the dominant lights (connected bright regions on the sphere, largest power first) and
 * writes into residual (RGBF, same size, may alias nothing) the environment with each light
 * replaced by its local background, so that residual + lights = environment (energy conserved).
 * residual may be NULL. */
int ar_lights_extract(ar_light_extractor *x, const ar_env_view *env, const ar_light_options *opt,
                      ar_light *lights, int *n_lights, ar_image *residual);

/* The SH (of the given order) of what the last ar_lights_extract took out of the environment:
 * subtracting it from the environment's SH gives the residual's without projecting again. */
int ar_lights_removed_sh(const ar_light_extractor *x, const ar_env_view *env, int order, ar_sh *out);

/* Keeps lights' identities over time: matched by direction (within match_deg), new ones get new
 * ids; lights that appear or vanish are reported as events. */
typedef struct ar_light_tracker {
  double match_deg; /* 0: 10 */
  int n;
  ar_light last[AR_MAX_LIGHTS];
  int next_id;
} ar_light_tracker;

typedef struct ar_light_events {
  int appeared, vanished; /* counts this frame */
  int appeared_ids[AR_MAX_LIGHTS], vanished_ids[AR_MAX_LIGHTS];
} ar_light_events;

void ar_light_track(ar_light_tracker *t, ar_light *lights, int n, ar_light_events *events);

/* A temporal filter for SH: exponential smoothing (alpha per frame) that resets at once on a jump
 * (a relative change of L00 above jump, e.g. a light switch) or when lights appear or vanish. */
typedef struct ar_sh_filter {
  double alpha; /* 0: 0.3 */
  double jump;  /* 0: 0.15 */
  bool primed;
  ar_sh state;
} ar_sh_filter;

/* Returns true when the filter reset on this frame. */
bool ar_sh_filter_update(ar_sh_filter *f, const ar_sh *measured, bool lights_changed, ar_sh *out);

/* >>the per-frame lighting pipeline ------------------------------------------------------- */

/* What every fused probe frame goes through: SH of what the probe sees, the dominant lights taken
 * out (as light sources) and tracked, the ground fill, deringing, and the temporal filter. */
typedef struct ar_lighting_desc {
  ar_probe_map_desc probe;  /* camera, pose, cell (see ar_probe_map_desc) */
  int order;                /* 0: 2 */
  ar_light_options lights;  /* environment_sh is set by the pipeline */
  double ground_albedo[3];  /* the table's albedo, for the fill; all 0: no fill */
  bool dering;              /* the window applied to an ambient SH whose irradiance goes negative somewhere */
  ar_sh_filter filter;      /* alpha, jump (0: defaults) */
} ar_lighting_desc;

typedef struct ar_lighting_frame {
  int64_t t_ns;                 /* the probe frame's timestamp */
  ar_sh sh;                     /* filtered ambient SH (lights taken out), board frame */
  int n_lights;
  ar_light lights[AR_MAX_LIGHTS]; /* with stable ids */
  ar_light_events events;
  bool filter_reset;            /* this frame replaced the filter's state (a jump, a switch) */
  long skipped;                 /* unusable probe pixels */
  double ms_sh, ms_lights, ms_total;
} ar_lighting_frame;

typedef struct ar_lighting ar_lighting;

int ar_lighting_create(ar_lighting **out, const ar_lighting_desc *desc);
void ar_lighting_destroy(ar_lighting *l);
/* One probe frame (RGBF radiance, the camera's size). No allocation. */
int ar_lighting_update(ar_lighting *l, const ar_image *radiance, int64_t t_ns, ar_lighting_frame *out);

/* >>cube maps and glossy maps ------------------------------------------------------------- */

/* A cube map in the board frame: faces +x, -x, +y, -y, +z, -z (index 0..5), each size x size RGB
 * floats; face texel (u, v) at s = 2 (u + 0.5) / size - 1, t = 2 (v + 0.5) / size - 1 looks along
 * +x: (1, -t, -s), -x: (-1, -t, s), +y: (s, 1, t), -y: (s, -1, -t), +z: (s, -t, 1), -z: (-s, -t, -1)
 * (OpenGL's face layout, here with the board's axes). */
typedef struct ar_cubemap {
  int size;
  ar_image faces[6]; /* RGBF */
} ar_cubemap;

int ar_cubemap_alloc(ar_cubemap *c, int size); /* caller frees with ar_cubemap_free */
void ar_cubemap_free(ar_cubemap *c);
/* The unit direction through texel (u, v) of a face, and the texel's exact solid angle. */
void ar_cubemap_direction(int size, int face, double u, double v, double dir[3]);
double ar_cubemap_texel_solid_angle(int size, double u, double v);
/* The map's radiance along unit direction d: bilinear within the face (clamped at its edges). */
void ar_cubemap_sample(const ar_cubemap *c, const double d[3], double out[3]);
/* SH projection of a cube map (non-finite and negative texels skipped and counted). */
int ar_sh_project_cubemap(const ar_cubemap *c, int order, ar_sh *out, long *skipped);

/* Prefiltered maps for Phong lobes: level k holds, at each direction r, the environment averaged
 * with the normalised lobe (n_k + 1) / (2 pi) cos^n_k: broad lobes (n <= sh_limit) from SH of order
 * 8 (exact convolution in SH), narrow ones by importance sampling the lobe in a lat-long source. */
#define AR_GLOSSY_MAX_LEVELS 8

typedef struct ar_glossy_desc {
  int levels;                             /* 0: 5 */
  double exponents[AR_GLOSSY_MAX_LEVELS]; /* 0: 1, 4, 16, 64, 256 */
  int sizes[AR_GLOSSY_MAX_LEVELS];        /* face size per level; 0: 16, 16, 32, 64, 128 */
  double sh_limit;                        /* 0: 8 */
  int samples;                            /* lobe samples a texel for narrow lobes; 0: 36 */
  int source_width;                       /* the lat-long source's width (height half); 0: 512 */
} ar_glossy_desc;

typedef struct ar_glossy ar_glossy;

int ar_glossy_create(ar_glossy **out, const ar_glossy_desc *desc);
void ar_glossy_destroy(ar_glossy *g);
/* Refilters every level from a lat-long source (RGBF) and its order-8 SH (from the same source).
 * No allocation. ms_per_level (may be NULL) gets each level's time. */
int ar_glossy_update(ar_glossy *g, const ar_image *latlong, const ar_sh *sh8, double *ms_per_level);
/* Level k's cube map (borrowed until destroy) and exponent. */
const ar_cubemap *ar_glossy_level(const ar_glossy *g, int k, double *exponent);
int ar_glossy_levels(const ar_glossy *g);
/* Changes with every update, unique in the process (a renderer re-uploads the maps when it changes). */
unsigned ar_glossy_generation(const ar_glossy *g);
/* The Phong lobe's SH factors: (lobe * L)_lm = factor_l L_lm. */
double ar_phong_band(double n, int l);

/* Resamples a probe image into a lat-long map (bilinear in the probe; directions the probe does not
 * see get fill_radiance). */
int ar_probe_to_latlong(const ar_camera *probe, const ar_pose *T_board_probe, const ar_image *radiance,
                        const double fill_radiance[3], ar_image *latlong);

/* >>lat-long maps --------------------------------------------------------------------------- */

/* The unit direction of lat-long texel centre (u + 0.5, v + 0.5) and the texel's solid angle. */
void ar_latlong_direction(int width, int height, double u, double v, double dir[3]);
double ar_latlong_texel_solid_angle(int width, int height, int row);
/* Continuous texel coordinates (u, v) of a direction (inverse of ar_latlong_direction). */
void ar_latlong_coords(int width, int height, const double dir[3], double *u, double *v);

/* >>environment maps as users have them (env_formats.c) -------------------------------------- */

enum ar_env_format { AR_ENV_GUESS = 0, AR_ENV_LATLONG, AR_ENV_ANGULAR, AR_ENV_MIRROR_BALL };
const char *ar_env_format_name(enum ar_env_format f); /* "latlong", "angular", "mirror-ball", "guess" */
bool ar_env_format_parse(const char *name, enum ar_env_format *out);
/* The format of a width x height map: the one asked for if the shape fits it (lat-long 2:1, the
 * others square), or guessed (GUESS: 2:1 is lat-long; a square is ambiguous and refused). Logs why. */
int ar_env_format_check(int width, int height, enum ar_env_format asked, enum ar_env_format *format);
/* A lat-long map (2 H x H for an input H high) of any format, turned by rotate_deg about the zenith
 * (the map's azimuth 0 moves to +rotate_deg) and scaled; the square formats' frame: the photo's up is
 * the zenith, its view direction azimuth 0. RGBF in and out; caller frees out. */
int ar_env_to_latlong(const ar_image *in, enum ar_env_format format, double rotate_deg, double scale, ar_image *out);

#ifdef __cplusplus
}
#endif
#endif

/* arbench: what accuracy costs in time. Each benchmark prints a table, or with json one object
 * {"bench": NAME, "machine": "...", "rows": [{<knobs>, "error": e, "ms": t, ...}]}. */
#ifndef ARBENCH_H
#define ARBENCH_H

#include <stdbool.h>

/* SH order and resolution against irradiance error and time on the real maps in data_dir (the
 * shared/data folder), per-map errors at order 2, and the per-frame cost from a 512^2 probe. */
int ar_bench_sh(const char *data_dir, bool quick, bool json); /* quick: city.exr alone */
/* Light extraction: direction and energy error against time, lat-long and probe. */
int ar_bench_lights(bool json);
/* Tag decimation against pose error and time on a synthetic session (640x480, noise, MJPEG). */
int ar_bench_track(bool quick, bool json); /* quick: 640x480 alone, no jitter table */
/* HDR fusion against OpenCV's MergeDebevec (one core), bandwidth, exposures and spacing. */
int ar_bench_hdr(const char *data_dir, bool quick, bool json); /* quick: the 640x480 peer case */
/* Response recovery (ours against OpenCV) and intrinsics against the number of views. */
int ar_bench_calib(const char *data_dir, bool quick, bool json); /* quick: fewer sample counts and views */

/* AO samples (5..150) against the deviation from a 4096-sample bake and bake time, per sampling
 * scheme, on the bunny, dragon and Happy Buddha (the paper's Table 1); quick: the small bunny, 1024. */
int ar_bench_ao(const char *data_dir, bool quick, bool json);
/* Shadow filters (hard, PCF 3/5/7, PCSS) against the physical soft shadow of the CPU reference (rays
 * over the light's disc): the error of the table's with / without ratio near the object, and ms. */
int ar_bench_shadows(const char *data_dir, bool quick, bool json);
/* GL frame time (both passes, shadows, AO, specular, readback) by mesh, resolution and MSAA. */
int ar_bench_render(const char *data_dir, bool quick, bool json);

/* The replay of the bundled session: fps and per-stage ms, the planner against every effect over the
 * whole frame, the differential's second pass, a matte scene with and without the planner; quick:
 * frames 45..52. source_dir: the checkout. */
int ar_bench_replay(const char *source_dir, bool quick, bool json);

/* The table's material: the paper's experiment (50 random Phong materials, 1000 samples, 100
 * genomes) with the paper's GA and ours, noise-free and noisy; ours against NLopt's CRS2-LM,
 * ISRES, DIRECT-L, MLSL (BOBYQA) and multistart LM on the same cost and budget; population,
 * samples and budget against error and time. quick: 3 materials, a budget of 5000, the paper's (noise-free and 1 %) and the peers' tables. */
int ar_bench_material(bool quick, bool json);

/* >>the gap to Cycles ------------------------------------------------------------------------- */

/* One comparison: a lat-long map of data/hdr_envmaps_blender_cc0 and a mesh of data/meshes_stanford. */
typedef struct ar_cycles_case {
  const char *map, *mesh;
  double max_object_mean, max_object_p90, max_shadow_mae; /* what test_render_cycles allows */
} ar_cycles_case;
extern const ar_cycles_case ar_cycles_cases[];
extern const int ar_cycles_n_cases;

typedef struct ar_cycles_gap {
  double object_mean, object_p90; /* relative luminance error over the object's pixels */
  double object_bias;             /* mean signed relative error (ours - Cycles) / Cycles */
  double shadow_mae;              /* table within 0.12 m of the object: mean |ratio - Cycles' ratio| */
  double shadow_bias;             /* the same, signed: mean (ratio - Cycles' ratio); < 0 ours too dark */
  double reference_noise;         /* the path tracer's per-pixel relative noise (std) on the table */
  int object_pixels, table_pixels;
  double ours_ms, cycles_ms;      /* cycles_ms: when the references were made in this call */
} ar_cycles_gap;

/* The committed reference EXRs of a case: SOURCE/bench/cycles/MAP-MESH-with.exr and -without.exr. */
void ar_cycles_reference_paths(const char *source_dir, const ar_cycles_case *c, char with[1200], char without[1200]);
/* How ours renders a case: the approximations whose cost the bench measures. */
typedef struct ar_cycles_variant {
  const char *name;
  double light_threshold;  /* 0: the lighting module's 20 */
  int max_lights, sh_order;
  bool multibounce, ambient_occlusion;
  int shadows;             /* an ar_shadow_filter */
  int diffuse;             /* an ar_diffuse_model */
  bool fill_unshadowed;    /* the object's transfer baked without the table (its fill seen whole) */
} ar_cycles_variant;
/* The variant `arlux render` draws by default, and the others the bench compares. */
extern const ar_cycles_variant ar_cycles_default;

/* Renders the case with the GL renderer (current context) and measures the gap to the references;
 * make_samples > 0: first makes them with Blender (that many samples per pixel). variant: NULL is
 * ar_cycles_default. */
int ar_cycles_measure(const char *source_dir, const char *data_dir, const ar_cycles_case *c, int make_samples,
                      const ar_cycles_variant *variant, ar_cycles_gap *gap);
/* Every case as a table (opens its own headless context). */
int ar_bench_cycles(const char *source_dir, const char *data_dir, int make_samples, bool quick, bool json); /* quick: the first case */

#endif

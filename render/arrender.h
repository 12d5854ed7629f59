/* arrender: virtual meshes lit by the captured light (Korn et al., section 3) — meshes, ambient
 * occlusion baked with Embree, shadow maps (hard, PCF, PCSS), SH irradiance and Phong shading on
 * the GPU through OpenGL 4.3 core, and the same model evaluated on the CPU as a reference.
 *
 * GL: every ar_renderer call draws on the caller's current context (a window's, or a headless one
 * from ar_gl_headless_create); nothing here opens a window. Coordinates: the board frame
 * (DESIGN.md: metres, z up out of the table), cameras in OpenCV's convention (x right, y down,
 * z forward). Radiance: linear, the lighting module's units. */
#ifndef ARRENDER_H
#define ARRENDER_H

#include "arcore.h"
#include "arlighting.h"

#ifdef __cplusplus
extern "C" {
#endif

/* >>meshes ---------------------------------------------------------------------------------- */

#define AR_MESH_MAX_TRIANGLES 20000000 /* a file with more is refused before it is copied */
#define AR_TRANSFER_COEFFS 9          /* the diffuse transfer's SH coefficients (order 2; ar_ao_options) */
#define AR_TRANSFER_FLOATS (2 * AR_TRANSFER_COEFFS)

/* A triangle mesh, validated: every vertex finite and within 1e6 m, every index in range, no
 * degenerate triangle (zero area), normals unit length. */
typedef struct ar_mesh {
  int n_vertices;
  int n_triangles;
  float *positions;    /* 3 x n_vertices, metres */
  float *normals;      /* 3 x n_vertices, unit */
  uint32_t *indices;   /* 3 x n_triangles, counter-clockwise seen from outside */
  float *ao;           /* n_vertices: the cosine-weighted unoccluded fraction (1: open); NULL until baked */
  float *transfer;     /* AR_TRANSFER_FLOATS x n_vertices, or NULL: the diffuse transfer (ar_ao_bake with
                        * .transfer): the SH-order-2 light that reaches the vertex, open and bounced */
  int dropped_degenerate;  /* triangles of zero area (or repeated corners) taken out */
  int dropped_invalid;     /* triangles with a non-finite or huge corner taken out */
  bool normals_generated;  /* the file had none (or bad ones): area-weighted face normals, smooth
                            * up to the crease angle, hard edges' vertices split */
  bool turned_right_side_out; /* a closed solid wound inside out (negative volume), turned */
  uint32_t revision;       /* bumped by whatever changes the arrays in place (ar_mesh_transform,
                            * ar_ao_gpu_compute): the renderer uploads the mesh again */
  /* ar_mesh_plane's grid (grid_nx > 0): its vertices are (grid_nx + 1) x (grid_ny + 1) samples over
   * grid_extent (x0 y0 x1 y1) at height grid_z; the renderer draws it as one quad with the AO as a
   * bilinear texture (a fine grid of triangles would cost llvmpipe 1 us each). */
  int grid_nx, grid_ny;
  double grid_extent[4], grid_z;
} ar_mesh;

/* Loads PLY, OBJ, glTF (anything assimp reads) into one mesh: every mesh of the file under its node
 * transforms, triangulated, identical vertices joined, then cleaned: invalid and degenerate triangles
 * out, a closed solid wound inside out turned (with a warning), normals where the file has none smooth
 * across edges up to crease_deg and hard across sharper ones. Errors name the file and assimp's
 * reason. Caller frees with ar_mesh_free. */
#define AR_MESH_CREASE_DEG 60.0
int ar_mesh_load_creased(const char *path, double crease_deg, ar_mesh *out);
/* ar_mesh_load_creased at AR_MESH_CREASE_DEG. */
int ar_mesh_load(const char *path, ar_mesh *out);
/* A mesh from arrays (copied), cleaned as ar_mesh_load does but never turned (a room box is meant to
 * be seen from inside): the entry for generated and test geometry. normals may be NULL (generated at
 * AR_MESH_CREASE_DEG). */
int ar_mesh_from_arrays(const float *positions, int n_vertices, const uint32_t *indices, int n_triangles,
                        const float *normals, ar_mesh *out);
void ar_mesh_free(ar_mesh *m);
/* Applies T (4x4, row-major; its 3x3 part may scale) to the positions and the normals (by the
 * inverse transpose, renormalised). AR_EINVAL when T is not finite or singular. */
int ar_mesh_transform(ar_mesh *m, const double T[16]);
/* Axis-aligned bounds: min xyz, max xyz. */
void ar_mesh_bounds(const ar_mesh *m, double bounds[6]);
/* The mean length of the triangles' edges (m; 0 for no triangle). */
double ar_mesh_mean_edge(const ar_mesh *m);
/* Whether the mesh bounds a solid seen from outside: every edge shared by exactly two triangles that
 * run it in opposite directions (closed, consistently wound; vertices at the same place are one), and a positive
 * signed volume (counter-clockwise from outside). Its back faces are then always hidden by its front
 * faces, and the renderer culls them. */
bool ar_mesh_is_closed_solid(const ar_mesh *m);
/* A 64-bit FNV-1a hash of the positions and indices (the AO cache's key). */
uint64_t ar_mesh_hash(const ar_mesh *m);
/* The rectangle [x0, x1] x [y0, y1] at height z with normal +z as an nx x ny grid of quads (its
 * vertices carry the table's ambient occlusion). */
int ar_mesh_plane(double x0, double y0, double x1, double y1, double z, int nx, int ny, ar_mesh *out);
/* A grid plane's AO at (x, y): bilinear between its vertices (1 when not baked). */
double ar_mesh_grid_ao(const ar_mesh *m, double x, double y);
/* A grid plane's transfer at (x, y) (AR_TRANSFER_FLOATS), bilinear as the AO; false when not baked. */
bool ar_mesh_grid_transfer(const ar_mesh *m, double x, double y, double out[AR_TRANSFER_FLOATS]);
/* An axis-aligned box, outward normals (flat faces: 24 vertices). inward: normals point inside. */
int ar_mesh_box(const double min[3], const double max[3], bool inward, ar_mesh *out);

/* >>materials ------------------------------------------------------------------------------- */

/* The paper's Phong BRDF: f = rho_d / pi + (n + 2) / (2 pi) rho_s cos^n(gamma), gamma the angle
 * between the mirror direction of the light and the view. Energy-conserving when rho_d + rho_s <= 1
 * per channel. */
typedef struct ar_material {
  double diffuse[3];   /* rho_d, 0..1 */
  double specular;     /* rho_s, 0..1 */
  double exponent;     /* n >= 0 */
} ar_material;

/* AR_OK, or AR_ERANGE with a message naming `what` when a value is out of its range. */
int ar_material_validate(const ar_material *m, const char *what);
/* The material of a file written by arlux calib material (its `material` mapping; docs/calibration.md),
 * checked as a scene file's material is. */
int ar_material_file_read(const char *path, ar_material *m);
/* The BRDF times cos(theta_in) for unit normal n, light direction l and view direction v (both
 * pointing away from the surface), per channel: finite for any n (cos^0 = 1, no pow(0, 0)). */
void ar_phong_eval(const ar_material *m, const double n[3], const double l[3], const double v[3], double out[3]);

/* >>ambient occlusion (Embree 3) ------------------------------------------------------------ */

typedef enum ar_ao_sampling {
  AR_AO_HAMMERSLEY = 0,  /* low-discrepancy, rotated per vertex (Cranley-Patterson) */
  AR_AO_STRATIFIED,      /* jittered floor(sqrt N)^2 strata, the rest at random */
  AR_AO_RANDOM,          /* plain Monte Carlo (the paper's "random sample positions") */
} ar_ao_sampling;

typedef struct ar_ao_options {
  int samples;            /* rays per vertex, cosine-weighted; 0: 64 */
  ar_ao_sampling sampling;
  uint64_t seed;          /* the same seed, the same values */
  double max_distance;    /* m; 0: unbounded */
  int threads;            /* 0: every core */
  bool transfer;          /* also receiver->transfer, from the same rays (they find the hit point) */
  const ar_mesh *table;   /* a grid plane under the receiver, its AO baked, or NULL: a transfer ray that
                           * leaves downward and meets it counts with the table's AO there (below) */
} ar_ao_options;

/* The diffuse transfer of a vertex (Sloan et al. 2002's shadowed transfer, with one bounce): for the
 * SH coefficients L_i (i = l (l + 1) + m, order 2), its irradiance is
 *   E = sum_i L_i (open_i + albedo_b / pi * bounce_i)
 * where open_i = the integral of Y_i(w) cos over the directions that reach the sky, and bounce_i =
 * the integral over the blocked directions of A_l Y_i(n_hit) cos: the unoccluded irradiance at the
 * blocking surface, which leaves it with the occluder's albedo albedo_b (ar_render_bounce_albedo).
 * Per vertex: open_0..8, then bounce_0..8 (AR_TRANSFER_FLOATS). The lighting's lower hemisphere is the
 * table's fill (the table lit by the whole room); with .table, an open ray that meets the table counts
 * with the table's AO at that point: under and beside the object the table it sees is the table the
 * object darkens (its sky hidden, and, taken as the same share, its lights). */

/* Bakes receiver->ao (allocated here): per vertex, the cosine-weighted fraction of its hemisphere
 * not blocked by any of the occluders (which may include the receiver itself). The meshes are
 * validated already (ar_mesh_* made them), so Embree never sees a NaN. *ms: bake time (may be NULL). */
int ar_ao_bake(ar_mesh *receiver, const ar_mesh *const *occluders, int n_occluders, const ar_ao_options *opt,
               double *ms);
/* AO brightened for the interreflections of surroundings of the given albedo (Jimenez et al. 2016:
 * a cubic fit to path-traced multi-bounce AO): max(ao, ((a ao + b) ao + c) ao). */
double ar_ao_multibounce(double ao, double albedo);
/* The baked AO (and the transfer, when opt->transfer) read from, or written to, a cache file beside
 * path (key: the mesh's hash and the options). AR_ENOENT when there is none. */
int ar_ao_cache_load(const char *path, ar_mesh *m, const ar_ao_options *opt);
int ar_ao_cache_save(const char *path, const ar_mesh *m, const ar_ao_options *opt);

/* >>dynamic ambient occlusion on the GPU (Sattler et al. 2004) ------------------------------ */

/* For meshes that move or change, where a bake would have to be redone: the occluders' depth seen
 * from K directions spread evenly over the sphere (a Fibonacci lattice), orthographic maps fitted
 * to the occluders' bounding sphere; per receiver vertex (a compute pass) the cosine-weighted share
 * of its hemisphere's directions from which the map sees it, the same quantity ar_ao_bake samples
 * with rays. Only the occluder nearest the open side is seen along a direction, so max_distance
 * counts that one (a nearer one hidden behind it from outside is missed). Needs a current GL 4.3
 * context; everything stays on it (draws on the caller's context, as the renderer). */
typedef struct ar_ao_gpu ar_ao_gpu;
typedef struct ar_ao_gpu_options {
  int directions;       /* depth maps; 0: 128 */
  int map_size;         /* texels a side; 0: 512 */
  double max_distance;  /* m; 0: unbounded */
} ar_ao_gpu_options;
int ar_ao_gpu_create(ar_ao_gpu **out);
void ar_ao_gpu_destroy(ar_ao_gpu *g);
/* receiver->ao (allocated when missing) from the occluders (which may include the receiver); its
 * revision bumped. *ms: wall time including the readback (may be NULL). */
int ar_ao_gpu_compute(ar_ao_gpu *g, ar_mesh *receiver, const ar_mesh *const *occluders, int n_occluders,
                      const ar_ao_gpu_options *opt, double *ms);

/* >>lighting for the renderer --------------------------------------------------------------- */

#define AR_RENDER_MAX_LIGHTS 4

/* What a frame is lit with: the ambient SH (lights taken out, the table's fill below the horizon)
 * and the dominant lights, all in the board frame. */
typedef struct ar_render_lighting {
  ar_sh sh;                 /* radiance SH, order 1..8 */
  int n_lights;
  struct {
    double dir[3];          /* unit, toward the light */
    double irradiance[3];   /* at normal incidence: radiance x solid angle */
    double solid_angle;     /* sr: the penumbra of PCSS */
    bool casts_shadow;
    bool positioned;        /* a light at position (board frame, m; the room model placed it): its
                             * direction is taken per point, its shadow map is a perspective one, and
                             * its irradiance (measured at measured_at: the probe) falls off with the
                             * square of the distance */
    double position[3], measured_at[3];
  } lights[AR_RENDER_MAX_LIGHTS];
  const ar_glossy *glossy;  /* borrowed, may be NULL: the ambient (lights taken out) prefiltered for
                             * Phong lobes; the specular term reads it where the SH order cannot
                             * resolve a material's lobe */
} ar_render_lighting;

/* Where the ambient specular of a Phong lobe of exponent n comes from: the SH filtered by the lobe's
 * factors (band), or, when the lighting has glossy maps and the lobe is narrower than the SH order
 * resolves (its factor at order + 1 above 0.05), glossy levels lo and hi mixed by mix (log-linear
 * in the exponent; beyond the last level, the last). The GL renderer and the CPU reference both. */
typedef struct ar_specular_source {
  bool glossy;
  int lo, hi;
  double mix;
  double band[AR_SH_MAX_ORDER + 1];
} ar_specular_source;
void ar_specular_source_for(const ar_render_lighting *l, int order, double exponent, ar_specular_source *out);

/* From a lat-long HDR map: SH of order `order`, up to max_lights dominant lights taken out
 * (ar_lights_extract), and the lower hemisphere replaced by the table: its albedo times the
 * irradiance the upper hemisphere gives an upward normal, over pi (what the object sees below the
 * horizon is the table, not the map's floor). light_threshold: a light is luminance above it times the
 * map's mean (0: the lighting module's 20, suns; 5 also takes bright patches of sky as area lights). */
/* glossy (may be NULL; its source_width the map's width): refiltered from the map with the lights
 * taken out and the table below the horizon, and lent to out. */
int ar_render_lighting_from_latlong(const ar_image *env, int order, int max_lights, double light_threshold,
                                    const double table_albedo[3], ar_glossy *glossy, ar_render_lighting *out);
/* Refilters g (its source_width the map's width) from a lat-long map's ambient: the table below the
 * horizon as above, the dominant lights (as above) replaced by their background. */
int ar_render_glossy_update(ar_glossy *g, const ar_image *env, int max_lights, double light_threshold,
                            const double table_albedo[3]);
/* From a frame of the lighting pipeline (the probe's ambient SH with the table's fill, its tracked
 * lights, positioned where the room model placed them, measured at probe_position (may be NULL when
 * none is placed)), times scale (scene-camera radiance per probe radiance, per channel; NULL: 1): the first
 * AR_RENDER_MAX_LIGHTS lights (largest power first), a light above the table casting a shadow. */
int ar_render_lighting_from_frame(const ar_lighting_frame *f, const double scale[3], const double probe_position[3],
                                  ar_render_lighting *out);
/* A positioned light's irradiance at p relative to where it was measured: |position - measured_at|^2
 * / |position - p|^2 (1 for a distant light). */
double ar_render_light_falloff(const ar_render_lighting *l, int i, const double p[3]);
/* The unit direction from p toward light i (its dir for a distant light). */
void ar_render_light_direction(const ar_render_lighting *l, int i, const double p[3], double d[3]);
/* AR_OK when every value is finite (SH, directions unit, irradiance >= 0). */
int ar_render_lighting_validate(const ar_render_lighting *l);

/* >>scene ----------------------------------------------------------------------------------- */

typedef enum ar_shadow_filter { AR_SHADOW_NONE = 0, AR_SHADOW_HARD, AR_SHADOW_PCF, AR_SHADOW_PCSS } ar_shadow_filter;

/* What is drawn: virtual objects (their AO baked, already in the board frame) and proxies of the real
 * scene (the table plane with its AO from the objects). Borrowed for the draw. */
typedef struct ar_render_object {
  const ar_mesh *mesh;
  ar_material material;
  bool casts_shadow;  /* a proxy that is a solid real object (a phantom box): its shadow falls on the
                         virtual objects (the real surfaces have its real shadow already); virtual
                         objects always cast */
} ar_render_object;

typedef struct ar_render_scene {
  const ar_render_object *objects; /* virtual */
  int n_objects;
  const ar_render_object *proxies; /* real: the table plane, boxes */
  int n_proxies;
} ar_render_scene;

/* How the ambient light reaches a diffuse surface where AO is on. */
typedef enum ar_diffuse_model {
  AR_DIFFUSE_TRANSFER = 0,       /* the mesh's baked transfer (the sky it sees, and one bounce off what
                                  * hides the rest) where it has one, else SH irradiance x AO */
  AR_DIFFUSE_TRANSFER_NO_BOUNCE, /* the transfer's open part alone: what the bounce adds (benchmarks) */
  AR_DIFFUSE_AO,                 /* the paper's SH irradiance x AO (ao_multibounce where set) */
} ar_diffuse_model;

/* The albedo of what blocks a surface's sky, for the transfer's bounce (AR_TRANSFER_COEFFS): a
 * virtual object's own (it hides its sky from itself: the table below is the lighting's fill); a real
 * surface's, the mean of the virtual objects' (they are what the table's transfer was baked
 * against); 0 for AR_DIFFUSE_TRANSFER_NO_BOUNCE. */
void ar_render_bounce_albedo(const ar_render_scene *s, const ar_render_object *o, bool is_virtual,
                             ar_diffuse_model model, double out[3]);

typedef struct ar_render_options {
  int sh_order;            /* order used in shading; 0: AR_SH_ORDER_DEFAULT */
  ar_shadow_filter shadows;
  int pcf_kernel;          /* PCF: a kernel of k x k taps; 0: 5 */
  int shadow_map_size;     /* texels; 0: 2048 */
  bool ambient_occlusion;  /* use the baked AO (a mesh without AO counts as open) */
  bool ao_multibounce;     /* AO brightened for the light its surroundings bounce back (Jimenez et al.
                            * 2016's fit for the surface's albedo): AO alone ignores interreflection */
  bool specular;
  ar_diffuse_model diffuse; /* where AO is on: the meshes' transfer (default) or the paper's SH x AO */
  int region[4];            /* x y w h (pixels, top-left origin): only this rectangle is drawn and read back
                            * (the influence region; the rest of the outputs is 0); w = 0: the whole image */
  bool with_only;           /* benchmarks: L_with alone (L_without not drawn, left 0): the cost of the
                            * differential's second pass */
  int reference_light_rays; /* ar_render_reference only: shadow rays per light spread over its disc
                             * (its solid angle): the physical soft shadow; 0: one ray (hard) */
  bool shadows_per_pixel;   /* GL: the table's shadows filtered per pixel in every draw; by default, once
                             * the lights and the casters held still for two draws, they are baked in the
                             * board frame (half-millimetre cells, the same filter) and read back while
                             * they hold (the lights change with each fused bracket, the camera each
                             * frame): the bake's proof and benchmarks */
  bool object_shadows_per_vertex; /* GL: the lights' shadows on the virtual objects (theirs on themselves,
                             * the phantoms') filtered at their vertices when the lights or the casters
                             * change and interpolated over the triangles, not per pixel: for penumbrae
                             * wider than the meshes' edges (the effect planner's call). All lights or
                             * none: llvmpipe runs a filter that a per-light switch turns off */
  double shadow_hold;        /* GL, PCSS: the shadow maps (and the bakes from them) kept while every
                             * shadow-casting light stays within this fraction of its geometry when they
                             * were drawn (turned by at most shadow_hold x its angular diameter, its
                             * angular radius within shadow_hold of itself, a positioned one unmoved;
                             * the same lights and casters): its shadows move by at most that fraction
                             * of their penumbra. 0: drawn again at any change (the effect planner's
                             * call: the lights move a little with each fused bracket) */
  bool plane_specular_per_vertex; /* GL: a grid plane's (the table's) ambient specular, the lobe's lookup in
                             * the glossy maps or the SH about the mirror direction, taken at the vertices
                             * of AR_PLANE_LOBE_CELLS^2 quads over it and interpolated, not per pixel (the
                             * lights' lobes stay per pixel): for lobes wide against a cell's angle from the
                             * camera (the effect planner's call) */
} ar_render_options;

/* The grid of quads a plane is drawn as with plane_specular_per_vertex (one quad otherwise). */
#define AR_PLANE_LOBE_CELLS 32

/* What one frame's draw gives: linear float RGBA (a: coverage of anything drawn), width x height,
 * the caller's camera; nothing drawn is 0. */
typedef struct ar_render_output {
  ar_image with;     /* RGBAF: proxies + virtual objects */
  ar_image without;  /* RGBAF: proxies only */
  ar_image mask;     /* RGBAF, MSAA-resolved coverage: r the virtual objects', g the proxies' where no
                      * object hides them, b 0, a anything drawn */
  /* What the draw did with the shadows (GL): the maps drawn again (the lights or the casters changed
   * since the last draw); the table's shadows baked in the board frame in this draw, or read from the
   * bake of an earlier one (else filtered per pixel); the maps kept though the lights moved (within
   * shadow_hold). */
  bool shadow_maps_drawn, shadows_baked, shadows_from_bake, shadows_held;
} ar_render_output;
void ar_render_output_free(ar_render_output *o);

/* >>scene file and scene ------------------------------------------------------------------- */

#define AR_SCENE_MAX_OBJECTS 8
#define AR_SCENE_MAX_PHANTOMS 8

typedef struct ar_scene_object {
  char mesh_path[1024];      /* resolved against the scene file's folder */
  double mesh_to_board[16];  /* row-major similarity: rotation x uniform scale, translation (m) */
  ar_material material;
  double spin_deg_per_s;     /* a turntable: turning about spin_axis (board frame, unit) through the
                              * placement point (mesh_to_board's translation); 0: still */
  double spin_axis[3];
  double crease_deg;         /* where the mesh has no normals: edges sharper than this stay hard (0: 60) */
} ar_scene_object;

/* A scene file as read (docs/scene-file.md). */
typedef struct ar_scene_desc {
  char path[1024];
  int n_objects;
  ar_scene_object objects[AR_SCENE_MAX_OBJECTS];
  bool has_table;            /* the table plane z = 0 (default true) */
  double table_extent[4];    /* x0 y0 x1 y1, m (default -0.25 -0.25 0.5 0.5) */
  ar_material table_material;
  /* Phantom boxes: real objects on the table, axis-aligned in the board frame. Drawn in both passes
   * as proxies, they hide the virtual objects behind them and receive their shadows. */
  int n_phantoms;
  struct { double min[3], max[3]; ar_material material; } phantoms[AR_SCENE_MAX_PHANTOMS];
  /* The room the lights are placed on (their rays from the probe meet it): a ceiling height, or a box
   * (board frame, m); room_kind 0: none (lights stay directions). */
  int room_kind;             /* 0 none, 1 ceiling, 2 box */
  double room_ceiling_z, room_min[3], room_max[3];
  int ao_samples;            /* effects.ao_samples (0: the caller's default) */
  ar_render_options effects; /* the overrides; valid where `set` says so */
  struct { bool shadows, pcf_kernel, ambient_occlusion, specular, sh_order; } set;
} ar_scene_desc;

/* Reads and checks a scene file: unknown keys, wrong types, missing meshes, a transform that is
 * not a similarity, materials out of range (rho_d + rho_s > 1, n < 0) are refused with the file,
 * line and key. */
int ar_scene_load(const char *path, ar_scene_desc *out);
/* What every command draws by default: SH of order AR_SH_ORDER_DEFAULT, PCSS shadows (PCF 5 x 5 where
 * PCF is asked for), AO with its multi-bounce brightening, specular, the meshes' diffuse transfer. */
ar_render_options ar_render_options_default(void);
/* The options a scene's overrides make of base. */
ar_render_options ar_scene_options(const ar_scene_desc *d, ar_render_options base);

/* A scene ready to draw: meshes loaded into the board frame, AO baked (or read from the cache beside
 * the mesh, else in $XDG_CACHE_HOME/arlux), the table a grid whose AO is the objects' occlusion. */
typedef struct ar_scene {
  ar_mesh meshes[AR_SCENE_MAX_OBJECTS];
  ar_mesh table;
  ar_mesh phantoms[AR_SCENE_MAX_PHANTOMS];
  ar_render_object objects[AR_SCENE_MAX_OBJECTS];
  ar_render_object proxies[1 + AR_SCENE_MAX_PHANTOMS]; /* the table (when present), then the phantoms */
  ar_render_scene view;      /* what ar_renderer_draw takes; borrows the above */
  double ao_ms;              /* time spent baking (0 when every AO came from the cache) */
  int ao_cache_hits;
  ar_mesh rest[AR_SCENE_MAX_OBJECTS]; /* a spinning object at angle 0 (its n_vertices 0 when it is still) */
  ar_ao_options table_ao;    /* the table's AO as baked (its reach: max_distance) */
} ar_scene;

/* table_cells: the table grid's quads per metre (0: 400, a 2.5 mm grid). The objects and the table are
 * baked with their diffuse transfer (ao->transfer is set here). */
int ar_scene_build(const ar_scene_desc *d, const ar_ao_options *ao, int table_cells_per_m, ar_scene *out);
void ar_scene_free(ar_scene *s);
/* True when an object of the scene spins. */
bool ar_scene_moves(const ar_scene *s);
/* Turns each spinning object to its angle at t_s seconds from the start: deg_per_s x t_s about its
 * axis through its placement point (its own AO, rigid, turns with it). */
int ar_scene_turn(ar_scene *s, const ar_scene_desc *d, double t_s);
/* Redoes on the GPU (dynamic AO, Sattler et al.) the occlusion that moving objects change: the
 * table's within the baked AO's reach of the objects (beyond it the table stays open, as baked) and,
 * with several objects, the objects' of one another. *ao_ms: its time. */
int ar_scene_dynamic_ao(ar_scene *s, const ar_scene_desc *d, ar_ao_gpu *gpu, const ar_ao_gpu_options *o,
                        double *ao_ms);

/* >>GL renderer ----------------------------------------------------------------------------- */

typedef struct ar_renderer ar_renderer;

typedef struct ar_renderer_desc {
  int width, height;   /* the camera's image */
  int msaa;            /* samples; 0: 4; 1: none */
} ar_renderer_desc;

/* Compiles the shaders and makes the targets on the current context (GL 4.3 core or later).
 * Compile and link errors are logged with the shader's name and the driver's log. */
int ar_renderer_create(ar_renderer **out, const ar_renderer_desc *desc);
void ar_renderer_destroy(ar_renderer *r);
/* Draws the scene from camera (pinhole intrinsics, distortion ignored: the compositor warps) at pose
 * T_cam_board, lit by lighting, into out (images allocated on the first call, reused after).
 * Non-finite lighting or pose is refused (AR_EINVAL) before anything reaches GL. *ms: GPU time of the
 * draw (may be NULL). */
int ar_renderer_draw(ar_renderer *r, const ar_render_scene *scene, const ar_render_lighting *lighting,
                     const ar_camera *camera, const ar_pose *T_cam_board, const ar_render_options *opt,
                     ar_render_output *out, double *ms);

/* >>the differential compositor and the lens ------------------------------------------------ */

/* The lens: the renderer draws an undistorted pinhole view with a margin (render camera); the warp
 * maps each pixel of the camera's own image (pinhole with radial-tangential or rational distortion,
 * or fisheye) to where it lies in that view. A camera without distortion is drawn as it is and the
 * warp is the identity: every pixel reads its own texel. */
typedef struct ar_lens_warp ar_lens_warp;
/* *render: same focal lengths, the principal point moved by the margin; at most 2x the camera's
 * size a side (pixels of a wide fisheye beyond that are left as the camera saw them). */
int ar_lens_warp_create(ar_lens_warp **out, const ar_camera *camera, ar_camera *render);
void ar_lens_warp_destroy(ar_lens_warp *w);
bool ar_lens_warp_is_identity(const ar_lens_warp *w);
/* Where camera pixel (x, y) lies in the render camera's image; false where the render does not
 * cover it (the pixel stays the camera's). */
bool ar_lens_warp_lookup(const ar_lens_warp *w, int x, int y, float uv[2]);
/* The rectangle of the camera's image whose pixels read the render inside render_region (both x y w
 * h); w = 0 when none does. */
void ar_lens_warp_region(const ar_lens_warp *w, const int render_region[4], int camera_region[4]);

/* A camera's response both ways, for one exposure: the linear radiance of each 8-bit value
 * (X(z) / seconds) and the values back (the nearest z, midpoints between neighbours: a value read
 * and written unchanged comes back as the same byte). */
typedef struct ar_camera_tone {
  float linear[3][256];
  float threshold[3][255]; /* z = how many thresholds lie at or below the radiance */
} ar_camera_tone;
/* exposure[c][z]: the inverse response (X of each value, increasing); seconds > 0. */
int ar_camera_tone_init(ar_camera_tone *t, const double (*exposure)[256], double seconds);
/* The same with one exposure per channel (exposure x gain with the white balance). */
int ar_camera_tone_init_rgb(ar_camera_tone *t, const double (*exposure)[256], const double seconds[3]);
uint8_t ar_camera_tone_encode(const ar_camera_tone *t, int channel, float radiance);

typedef struct ar_composite_stats {
  long pixels;      /* pixels of the region composited */
  long changed;     /* of them, bytes that differ from the frame's */
  long clamped;     /* negative results set to 0 */
  long not_finite;  /* results that were not finite: the frame's byte kept */
} ar_composite_stats;

/* How the objects' change of the proxies enters the frame. The paper's L_orig + L_with - L_without
 * takes the proxy's one albedo for every pixel of it, so a shadow on a printed board darkens white
 * paper too little and black ink below zero (clamped). RATIO gives each proxy pixel its own albedo,
 * the one the frame shows (rho = rho_proxy L_orig / L_without): L_orig + (L_with - L_without) rho /
 * rho_proxy = L_orig L_with / L_without. */
typedef enum ar_differential {
  AR_DIFFERENTIAL_RATIO = 0, /* the default */
  AR_DIFFERENTIAL_ADDITIVE,  /* the paper's, one albedo per proxy */
} ar_differential;

/* Differential rendering into the camera's frame (RGB8), inside region (x y w h of the camera's
 * image; w = 0: all): L_orig = the frame linearised, m = the virtual objects' coverage,
 * final = L_with + (1 - m) (L_orig - L_without) (so L_orig + L_with - L_without on the proxies,
 * L_with on the objects, L_orig where nothing is drawn); with RATIO, proxy pixels the objects do not
 * cover (m = 0) take L_orig L_with / L_without instead (where L_without > 0). Re-encoded through the
 * tone. Outside the region, and wherever nothing was drawn, out is the frame byte for byte. out: RGB8
 * of the frame's size (the caller's). */
int ar_composite(const ar_lens_warp *w, const ar_render_output *r, const ar_image *frame, const ar_camera_tone *tone,
                 const int region[4], ar_differential mode, ar_image *out, ar_composite_stats *stats);

/* The influence region: the rectangle (x y w h) of a pinhole camera's image (its distortion is
 * ignored: give the render camera) that the virtual objects, their shadows from the lights that cast
 * them (down to the table plane z = 0) and their occlusion of the proxies (their baked AO) can change,
 * grown by 2 px for the filters; the whole image when an object or a shadow reaches behind the
 * camera. False when it is empty (nothing in view). */
bool ar_influence_region(const ar_render_scene *scene, const ar_render_lighting *lighting, const ar_camera *camera,
                         const ar_pose *T_cam_board, int region[4]);

/* >>CPU reference --------------------------------------------------------------------------- */

/* The same shading model as the GL renderer, per pixel in C with Embree for visibility: AO
 * interpolated from the vertices, hard shadows by rays (PCF/PCSS by the same taps over the same
 * shadow-map geometry is not modelled: the reference is exact visibility), `supersample` x
 * supersample rays per pixel. For tests at low resolution. */
int ar_render_reference(const ar_render_scene *scene, const ar_render_lighting *lighting, const ar_camera *camera,
                        const ar_pose *T_cam_board, const ar_render_options *opt, int supersample,
                        ar_render_output *out);

/* >>headless GL (EGL) ----------------------------------------------------------------------- */

typedef struct ar_gl_headless ar_gl_headless;

/* A GL 4.3+ core context without a display (EGL: Mesa's surfaceless platform, or the EGL device
 * platform of an NVIDIA driver), made current on this thread. When none can be made, the message
 * says what the driver offered (vendor, renderer, version). */
int ar_gl_headless_create(ar_gl_headless **out);
void ar_gl_headless_destroy(ar_gl_headless *g);
/* "vendor / renderer / version" of the current context. */
const char *ar_gl_describe(void);

#ifdef __cplusplus
}
#endif
#endif

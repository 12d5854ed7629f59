/* The renderer: meshes load and are cleaned, AO against analytic cases, the GL image against the CPU
 * reference of the same model, shadows where geometry puts them, and the hard numerical cases. */
#include "arrender.h"

#include <epoxy/gl.h>
#include "test_util.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* >>helpers ----------------------------------------------------------------------------------- */

/* A UV sphere (stacks x slices) of radius r about c, outward normals. */
static void make_sphere(const double c[3], double r, int stacks, int slices, ar_mesh *out) {
  int nv = (stacks + 1) * (slices + 1), nt = 2 * stacks * slices;
  float *p = malloc(sizeof(float) * 3 * (size_t)nv), *n = malloc(sizeof(float) * 3 * (size_t)nv);
  uint32_t *idx = malloc(sizeof(uint32_t) * 3 * (size_t)nt);
  for (int i = 0; i <= stacks; i++)
    for (int j = 0; j <= slices; j++) {
      double th = M_PI * i / stacks, ph = 2 * M_PI * (j % slices) / slices; /* the seam's copies exact */
      double st = i == 0 || i == stacks ? 0 : sin(th), d[3] = {st * cos(ph), st * sin(ph), cos(th)}; /* the poles' */
      int v = i * (slices + 1) + j;
      for (int k = 0; k < 3; k++) p[3 * v + k] = (float)(c[k] + r * d[k]), n[3 * v + k] = (float)d[k];
    }
  int t = 0;
  for (int i = 0; i < stacks; i++)
    for (int j = 0; j < slices; j++) {
      uint32_t a = (uint32_t)(i * (slices + 1) + j), b = a + 1, cc = a + (uint32_t)slices + 1, d = cc + 1;
      uint32_t q[6] = {a, cc, b, b, cc, d};
      memcpy(&idx[3 * t], q, sizeof q);
      t += 2;
    }
  assert_int_equal(ar_mesh_from_arrays(p, nv, idx, nt, n, out), AR_OK);
  free(p), free(n), free(idx);
}

/* Sky of radiance sky (uniform above the horizon, the table's fill below is added by nothing here)
 * and one distant light: a lighting built by hand, order 2. */
static ar_render_lighting sky_and_sun(double sky, const double dir[3], double sun, double solid_angle) {
  ar_render_lighting l = {.sh.order = 2, .n_lights = sun > 0 ? 1 : 0};
  for (int c = 0; c < 3; c++) l.sh.c[0][c] = sky * sqrt(4 * M_PI); /* constant radiance: L00 = L sqrt(4 pi) */
  if (sun > 0) {
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    for (int k = 0; k < 3; k++) l.lights[0].dir[k] = dir[k] / len;
    for (int c = 0; c < 3; c++) l.lights[0].irradiance[c] = sun;
    l.lights[0].solid_angle = solid_angle;
    l.lights[0].casts_shadow = true;
  }
  return l;
}

static ar_camera small_camera(int w, int h, double f) {
  return (ar_camera){.model = AR_CAMERA_PINHOLE, .width = w, .height = h, .fx = f, .fy = f, .cx = w / 2.0 - 0.5,
                     .cy = h / 2.0 - 0.5};
}

static ar_pose look(double ex, double ey, double ez, double tx, double ty, double tz) {
  ar_pose T;
  double e[3] = {ex, ey, ez}, t[3] = {tx, ty, tz}, up[3] = {0, 0, 1};
  assert_int_equal(ar_pose_look_at(&T, e, t, up), AR_OK);
  return T;
}

static ar_gl_headless *gl;

/* The headless context, or a visible skip where this machine has no GL 4.3. */
static void need_gl(void) {
  if (!gl && ar_gl_headless_create(&gl)) tu_skip("no headless OpenGL 4.3 context on this machine");
}

/* PSNR in dB of a against b's rgb, peak = b's largest value. */
static double psnr(const ar_image *a, const ar_image *b) {
  double se = 0, peak = 0;
  for (int y = 0; y < a->height; y++)
    for (int x = 0; x < a->width; x++) {
      const float *p = ar_image_at(a, x, y), *q = ar_image_at(b, x, y);
      for (int c = 0; c < 3; c++) se += (p[c] - q[c]) * (double)(p[c] - q[c]), peak = fmax(peak, q[c]);
    }
  double mse = se / (3.0 * a->width * a->height);
  if (!(peak > 0)) fail_msg("PSNR: the reference is blank (nothing to compare)"); /* two blank renders pass no bound */
  return mse > 0 ? 10 * log10(peak * peak / mse) : 200; /* identical: as high as any bound */
}

/* The same over the pixels that both renderers cover wholly or not at all (no edge): what the shading
 * gives, without the anti-aliasing's differences (4 MSAA samples against 16 rays). */
static double psnr_interior(const ar_render_output *a, const ar_render_output *b, const ar_image *ia, const ar_image *ib) {
  double se = 0, peak = 0;
  long n = 0;
  for (int y = 0; y < ia->height; y++)
    for (int x = 0; x < ia->width; x++) {
      const float *ma = ar_image_at(&a->mask, x, y), *mb = ar_image_at(&b->mask, x, y);
      bool flat = true;
      for (int c = 0; c < 4; c++) flat &= ma[c] == mb[c] && (ma[c] == 0 || ma[c] == 1);
      if (!flat) continue;
      const float *p = ar_image_at(ia, x, y), *q = ar_image_at(ib, x, y);
      for (int c = 0; c < 3; c++) se += (p[c] - q[c]) * (double)(p[c] - q[c]), peak = fmax(peak, q[c]);
      n++;
    }
  if (n == 0 || !(peak > 0)) fail_msg("PSNR: no pixel both renders cover alike, or a blank reference (nothing to compare)");
  return se > 0 ? 10 * log10(peak * peak / (se / (3.0 * n))) : 200; /* identical: as high as any bound */
}

static bool all_finite(const ar_image *img) {
  for (int y = 0; y < img->height; y++)
    for (int x = 0; x < img->width; x++) {
      const float *p = ar_image_at(img, x, y);
      for (int c = 0; c < 4; c++)
        if (!isfinite(p[c]) || p[c] < -1e-6f) return false;
    }
  return true;
}

/* >>meshes ------------------------------------------------------------------------------------ */

static void stanford_meshes_load(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent: the Stanford meshes");
  struct { const char *file; int faces; } cases[] = {
      {"stanford-bunny.obj", 69451}, {"bun_zipper_res3.ply", 3851}, {"dragon_vrip_res4.ply", 11102},
      {"dragon_vrip_res3.ply", 47794}, {"happy_buddha_100k_photon.obj", 100000}};
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    char path[4200];
    snprintf(path, sizeof path, "%s/meshes_stanford/%s", data, cases[i].file);
    ar_mesh m;
    assert_int_equal(ar_mesh_load(path, &m), AR_OK);
    /* SOURCES.md's face counts: every face is kept or counted as dropped, none silently lost */
    assert_int_equal(m.n_triangles + m.dropped_degenerate + m.dropped_invalid, cases[i].faces);
    assert_true(m.dropped_degenerate < cases[i].faces / 100);
    double c[3] = {0, 0, 0}, outward = 0;
    for (int v = 0; v < m.n_vertices; v++)
      for (int k = 0; k < 3; k++) c[k] += m.positions[3 * v + k] / m.n_vertices;
    for (int v = 0; v < m.n_vertices; v++) {
      double d = 0, len = 0;
      for (int k = 0; k < 3; k++) d += m.normals[3 * v + k] * (m.positions[3 * v + k] - c[k]), len += m.normals[3 * v + k] * m.normals[3 * v + k];
      assert_true(fabs(len - 1) < 1e-4); /* unit, never NaN: holes and non-manifold edges included */
      outward += d;
    }
    assert_true(outward > 0); /* the normals point out of the scan */
    ar_mesh_free(&m);
  }
}

static void bunny_bounds_match_sources(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent: the Stanford meshes");
  char path[4200];
  snprintf(path, sizeof path, "%s/meshes_stanford/bun_zipper_res3.ply", data);
  ar_mesh m;
  assert_int_equal(ar_mesh_load(path, &m), AR_OK);
  double b[6], want[6] = {-0.094364, 0.033414, -0.061672, 0.060935, 0.184813, 0.058465};
  ar_mesh_bounds(&m, b);
  for (int k = 0; k < 6; k++) assert_true(fabs(b[k] - want[k]) < 1e-6);
  ar_mesh_free(&m);
}

static void bad_triangles_dropped_and_counted(void **state) {
  (void)state;
  float p[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, NAN, 0, 0, 2, 0, 0, 1, 1, 0};
  uint32_t idx[] = {0, 1, 2,   /* good */
                    0, 1, 3,   /* a NaN corner */
                    0, 1, 99,  /* out of range */
                    0, 0, 2,   /* repeated corner */
                    0, 1, 4};  /* collinear */
  ar_mesh m;
  assert_int_equal(ar_mesh_from_arrays(p, 6, idx, 5, NULL, &m), AR_OK);
  assert_int_equal(m.n_triangles, 1);
  assert_int_equal(m.dropped_invalid, 2);
  assert_int_equal(m.dropped_degenerate, 2);
  assert_int_equal(m.n_vertices, 3); /* the unused ones go too */
  assert_true(m.normals_generated);
  assert_true(fabs(m.normals[2] - 1) < 1e-6);
  ar_mesh_free(&m);
  uint32_t only_bad[] = {0, 0, 2, 0, 1, 4};
  assert_int_equal(ar_mesh_from_arrays(p, 6, only_bad, 2, NULL, &m), AR_EFORMAT);
}

/* A box as users have it: 8 shared corners, no normals (an OBJ written by hand or by a modeller's
 * "no normals" export). Its 90-degree edges stay hard: each face flat, its corners split (24); with a
 * crease angle above 90 degrees it is smoothed round (8 corners, normals along the diagonals). The
 * same box wound inside out is turned the right way, with a warning. */
static void write_box_obj(const char *path, bool inside_out) {
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n", f);
  static const int quads[6][4] = {{1, 4, 3, 2}, {5, 6, 7, 8}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 4, 8, 7}, {4, 1, 5, 8}};
  for (int q = 0; q < 6; q++)
    if (inside_out) fprintf(f, "f %d %d %d %d\n", quads[q][3], quads[q][2], quads[q][1], quads[q][0]);
    else fprintf(f, "f %d %d %d %d\n", quads[q][0], quads[q][1], quads[q][2], quads[q][3]);
  fclose(f);
}

static int axis_aligned_normals(const ar_mesh *m) {
  int n = 0;
  for (int v = 0; v < m->n_vertices; v++) {
    const float *q = &m->normals[3 * v];
    n += fabsf(fabsf(q[0]) + fabsf(q[1]) + fabsf(q[2]) - 1) < 1e-6f;
  }
  return n;
}

/* Each vertex normal points out of the box (from its centre through the vertex's face side). */
static bool normals_point_out(const ar_mesh *m) {
  for (int v = 0; v < m->n_vertices; v++) {
    double out = 0;
    for (int k = 0; k < 3; k++) out += (m->positions[3 * v + k] - 0.5) * m->normals[3 * v + k];
    if (!(out > 0)) return false;
  }
  return true;
}

static void box_without_normals_keeps_its_edges(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/arlux-box-%d.obj", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)getpid());
  write_box_obj(path, false);
  ar_mesh m;
  assert_int_equal(ar_mesh_load(path, &m), AR_OK);
  assert_true(m.normals_generated);
  assert_int_equal(m.n_triangles, 12);
  assert_int_equal(m.n_vertices, 24);                 /* each corner once per face */
  assert_int_equal(axis_aligned_normals(&m), 24);      /* flat faces: no normal averaged over a 90 degree edge */
  assert_true(normals_point_out(&m));
  assert_true(ar_mesh_is_closed_solid(&m));            /* the split corners are one by place */
  assert_false(m.turned_right_side_out);
  ar_mesh_free(&m);
  assert_int_equal(ar_mesh_load_creased(path, 120, &m), AR_OK);
  assert_int_equal(m.n_vertices, 8);                   /* smoothed round above 90 degrees: each corner's */
  for (int v = 0; v < 8; v++)                          /* normal between its three faces' (area-weighted) */
    for (int k = 0; k < 3; k++) assert_true(fabsf(m.normals[3 * v + k]) > 0.3f);
  assert_true(normals_point_out(&m));
  ar_mesh_free(&m);
  write_box_obj(path, true);
  assert_int_equal(ar_mesh_load(path, &m), AR_OK);
  assert_true(m.turned_right_side_out);
  assert_true(ar_mesh_is_closed_solid(&m));
  assert_true(normals_point_out(&m));
  ar_mesh_free(&m);
  unlink(path);
}

/* PLY files whose body does not hold what the header says, refused before assimp reads them (it crashed
 * on the first two and took 16 GB for the third): binary and ASCII, cut, an index past the vertices, a
 * count that lies, a list longer than its values. A whole file still loads. */
static void write_ply(const char *path, bool ascii, int faces_said, int bad_index, long cut) {
  char hdr[400];
  snprintf(hdr, sizeof hdr, "ply\nformat %s 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
           "element face %d\nproperty list uchar int vertex_indices\nend_header\n", ascii ? "ascii" : "binary_little_endian",
           faces_said);
  static const float v[4][3] = {{0, 0, 0}, {0.05f, 0, 0}, {0, 0.05f, 0}, {0, 0, 0.05f}};
  int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  f[3][2] = bad_index ? bad_index : 3;
  char body[600];
  size_t n = 0;
  for (int i = 0; i < 4; i++) {
    if (ascii) n += (size_t)snprintf(body + n, sizeof body - n, "%g %g %g\n", v[i][0], v[i][1], v[i][2]);
    else memcpy(body + n, v[i], 12), n += 12;
  }
  for (int i = 0; i < 4; i++) {
    if (ascii) n += (size_t)snprintf(body + n, sizeof body - n, "3 %d %d %d\n", f[i][0], f[i][1], f[i][2]);
    else body[n++] = 3, memcpy(body + n, f[i], 12), n += 12;
  }
  FILE *out = fopen(path, "wb");
  assert_non_null(out);
  fputs(hdr, out);
  fwrite(body, 1, cut > 0 ? n - (size_t)cut : n, out);
  fclose(out);
}

static void damaged_ply_refused_before_assimp(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/arlux-ply-%d.ply", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)getpid());
  ar_mesh m;
  for (int ascii = 0; ascii < 2; ascii++) {
    write_ply(path, ascii, 4, 0, 0);
    assert_int_equal(ar_mesh_load(path, &m), AR_OK);
    assert_int_equal(m.n_triangles, 4);
    ar_mesh_free(&m);
    ar_log_set_level(AR_LOG_SILENT);
    write_ply(path, ascii, 4, 0, 7); /* cut inside the last face */
    assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT);
    write_ply(path, ascii, 4, 99999999, 0); /* an index past the 4 vertices */
    assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT);
    write_ply(path, ascii, 100000000, 0, 0); /* a face count that lies */
    assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT);
    write_ply(path, ascii, 3, 0, 0); /* fewer faces said than there are: the rest is left over */
    assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT);
    ar_log_set_level(AR_LOG_WARN);
  }
  unlink(path);
}

/* ar_mesh_load without its messages (the cases below are refused on purpose). */
static int load_quietly(const char *path, ar_mesh *m) {
  ar_log_set_level(AR_LOG_SILENT);
  int rc = ar_mesh_load(path, m);
  ar_log_set_level(AR_LOG_WARN);
  return rc;
}

/* Mesh files of one kind (their text, what each is): the first loads with ok_triangles, each other is
 * refused (AR_EFORMAT) before assimp reads it. */
static void check_mesh_cases(const char *kind, const char *const (*cases)[2], size_t n, int ok_triangles) {
  char path[600];
  snprintf(path, sizeof path, "%s/arlux-%s-%d.%s", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", kind, (int)getpid(), kind);
  for (size_t i = 0; i < n; i++) {
    assert_true(tu_write_file(path, cases[i][0], strlen(cases[i][0])));
    ar_mesh m;
    int rc = load_quietly(path, &m);
    print_message("%s, %s: %s\n", kind, cases[i][1], rc ? ar_errname(rc) : "loaded");
    if (i == 0) {
      assert_int_equal(rc, AR_OK);
      assert_int_equal(m.n_triangles, ok_triangles);
      ar_mesh_free(&m);
    } else {
      assert_int_equal(rc, AR_EFORMAT);
    }
  }
  unlink(path);
}

/* OFF files that do not hold what their counts say, refused before assimp reads them (it aborted in an
 * assertion on the cut one and took 1.6 GB for the lying count); a whole one loads. */
static void damaged_off_refused_before_assimp(void **state) {
  (void)state;
  static const char *const cases[][2] = {
      {"OFF\n4 4 0\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n", "ok"},
      {"OFF\n4 4 0\n0 0 0\n", "cut after its first vertex"},
      {"OFF\n4 100000000 0\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n3 0 2 1\n", "a face count that lies"},
      {"OFF\n4 4 0\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 99\n", "an index past the vertices"},
      {"OFF 4 1 0\n0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n300 0 1 2\n", "a face of 300 corners"}};
  check_mesh_cases("off", cases, sizeof cases / sizeof cases[0], 4);
}

/* An OBJ polygon of 1001 corners is refused at once (one of 100000 kept assimp's triangulation busy
 * for 40 s); a 1000-corner disc loads and triangulates. */
static void obj_polygons_of_too_many_corners_refused(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/arlux-poly-%d.obj", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)getpid());
  for (int corners = 1000; corners <= 1001; corners++) {
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    for (int i = 0; i < corners; i++) fprintf(f, "v %.6f %.6f 0\n", cos(2 * M_PI * i / corners), sin(2 * M_PI * i / corners));
    fputs("f", f);
    for (int i = 1; i <= corners; i++) fprintf(f, " %d", i);
    fputs("\n", f);
    fclose(f);
    ar_mesh m;
    int rc = load_quietly(path, &m);
    if (corners == 1000) {
      assert_int_equal(rc, AR_OK);
      assert_int_equal(m.n_triangles, 998);
      ar_mesh_free(&m);
    } else {
      assert_int_equal(rc, AR_ERANGE);
    }
  }
  unlink(path);
}

/* ASCII STL files that break the facet structure are refused before assimp (which leaked what it had
 * built of them); a whole one loads. */
static void damaged_ascii_stl_refused_before_assimp(void **state) {
  (void)state;
  static const char *const cases[][2] = {
      {"solid a\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.05 0 0\n  vertex 0 0.05 0\n endloop\nendfacet\nendsolid a\n", "ok"},
      {"solid a\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.05 0 0\n endloop\nendfacet\nendsolid a\n", "two vertices"},
      {"solid a\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.05 0 0\n  vertex 0 0.05 nope\n endloop\nendfacet\nendsolid\n", "a word for a number"},
      {"solid a\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.05 0 0\n  vertex 0 0.05 0\n", "cut before endloop"},
      {"solid a\nendsolid a\n", "no facet"},
      {"  \tsolid a\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.05 0 0\n endloop\nendfacet\nendsolid a\n",
       "spaces before solid (assimp reads it as ASCII too)"}};
  check_mesh_cases("stl", cases, sizeof cases / sizeof cases[0], 1);
  char path[600];
  snprintf(path, sizeof path, "%s/arlux-stl-binary-%d.stl", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)getpid());
  /* a binary STL whose 80-byte header begins with "solid" (exporters write that) is binary, as its
   * size says: it loads */
  uint8_t binary[84 + 50] = {0};
  memcpy(binary, "solid but binary", 16);
  binary[80] = 1;
  float tri[12] = {0, 0, 1, 0, 0, 0, 0.05f, 0, 0, 0, 0.05f, 0};
  memcpy(binary + 84, tri, sizeof tri);
  assert_true(tu_write_file(path, binary, sizeof binary));
  ar_mesh m;
  assert_int_equal(ar_mesh_load(path, &m), AR_OK);
  assert_int_equal(m.n_triangles, 1);
  ar_mesh_free(&m);
  unlink(path);
}

/* Closed solids (their back faces culled when drawn) told from open or inside-out meshes. */
static void closed_solids_told_from_open_meshes(void **state) {
  (void)state;
  double c[3] = {0, 0, 0.1}, lo[3] = {0, 0, 0}, hi[3] = {0.1, 0.2, 0.3};
  ar_mesh sphere, box, room, plane, vase;
  make_sphere(c, 0.05, 12, 16, &sphere); /* its seam and poles are copies of vertices: one by place */
  assert_true(ar_mesh_is_closed_solid(&sphere));
  assert_int_equal(ar_mesh_box(lo, hi, false, &box), AR_OK);
  assert_true(ar_mesh_is_closed_solid(&box));
  assert_int_equal(ar_mesh_box(lo, hi, true, &room), AR_OK);
  assert_false(ar_mesh_is_closed_solid(&room)); /* closed, but seen from inside */
  assert_int_equal(ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 4, 4, &plane), AR_OK);
  assert_false(ar_mesh_is_closed_solid(&plane));
  double mirror[16] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  assert_int_equal(ar_mesh_transform(&sphere, mirror), AR_OK);
  assert_true(ar_mesh_is_closed_solid(&sphere)); /* the mirror turned its winding back */
  sphere.n_triangles--; /* a hole */
  assert_false(ar_mesh_is_closed_solid(&sphere));
  sphere.n_triangles++;
  uint32_t t = sphere.indices[7]; /* one triangle wound the wrong way */
  sphere.indices[7] = sphere.indices[8], sphere.indices[8] = t;
  assert_false(ar_mesh_is_closed_solid(&sphere));
  assert_int_equal(ar_mesh_load(ARLUX_SOURCE_DIR "/recordings/meshes/vase.obj", &vase), AR_OK);
  assert_true(ar_mesh_is_closed_solid(&vase)); /* the demo's vase: walls 4 mm thick */
  const char *data = tu_shared_data();
  if (data) { /* the scans have holes */
    char path[4200];
    snprintf(path, sizeof path, "%s/meshes_stanford/bun_zipper_res3.ply", data);
    ar_mesh bunny;
    assert_int_equal(ar_mesh_load(path, &bunny), AR_OK);
    assert_false(ar_mesh_is_closed_solid(&bunny));
    ar_mesh_free(&bunny);
  }
  ar_mesh_free(&sphere), ar_mesh_free(&box), ar_mesh_free(&room), ar_mesh_free(&plane), ar_mesh_free(&vase);
}

static void unreadable_meshes_refused(void **state) {
  (void)state;
  char path[600];
  snprintf(path, sizeof path, "%s/cut.ply", tu_scratch);
  const char *cut = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0";
  assert_true(tu_write_file(path, cut, strlen(cut)));
  ar_mesh m;
  assert_int_not_equal(ar_mesh_load(path, &m), AR_OK);
  assert_true(tu_write_file(path, "", 0));
  assert_int_not_equal(ar_mesh_load(path, &m), AR_OK);
  assert_int_not_equal(ar_mesh_load("/dev/zero", &m), AR_OK);
  snprintf(path, sizeof path, "%s/huge.obj", tu_scratch);
  const char *huge = "v 0 0 0\nv 1e38 0 0\nv 0 1e38 0\nf 1 2 3\n";
  assert_true(tu_write_file(path, huge, strlen(huge)));
  assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT); /* 1e38 is past any scene: no usable triangle */
  /* what fuzz_mesh found (assimp's PLY parser looped for ever on them): refused at once */
  DIR *d = opendir(ARLUX_SOURCE_DIR "/fuzz/findings/mesh");
  assert_non_null(d);
  int found = 0;
  for (struct dirent *e; (e = readdir(d));) {
    if (e->d_name[0] == '.') continue;
    snprintf(path, sizeof path, "%s/fuzz/findings/mesh/%s", ARLUX_SOURCE_DIR, e->d_name);
    int64_t t0 = ar_now_ns();
    assert_int_equal(ar_mesh_load(path, &m), AR_EFORMAT);
    assert_true(ar_now_ns() - t0 < 30000000000LL); /* refused, not looping for ever (30 s: any loaded machine) */
    found++;
  }
  closedir(d);
  assert_true(found >= 2);
}

/* >>ambient occlusion ------------------------------------------------------------------------- */

static void ao_inside_a_closed_box_is_dark(void **state) {
  (void)state;
  double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
  ar_mesh box;
  assert_int_equal(ar_mesh_box(lo, hi, true, &box), AR_OK);
  const ar_mesh *occ[1] = {&box};
  assert_int_equal(ar_ao_bake(&box, occ, 1, &(ar_ao_options){.samples = 256, .seed = 3}, NULL), AR_OK);
  float worst = 0;
  for (int v = 0; v < box.n_vertices; v++) worst = fmaxf(worst, box.ao[v]);
  print_message("closed box: largest AO %.4f\n", worst);
  assert_true(worst < 0.02f);
  ar_mesh_free(&box);
}

static void ao_of_an_open_plane_is_one(void **state) {
  (void)state;
  ar_mesh plane;
  assert_int_equal(ar_mesh_plane(-1, -1, 1, 1, 0, 8, 8, &plane), AR_OK);
  const ar_mesh *occ[1] = {&plane};
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &(ar_ao_options){.samples = 256}, NULL), AR_OK);
  for (int v = 0; v < plane.n_vertices; v++) assert_true(plane.ao[v] == 1.0f);
  ar_mesh_free(&plane);
}

/* A sphere of radius r centred h above a point blocks sin^2(alpha) = (r / h)^2 of its cosine-weighted
 * hemisphere: AO = 1 - (r/h)^2 = 0.75 here, for every sampling scheme within its noise. */
static void ao_under_a_sphere_is_analytic(void **state) {
  (void)state;
  double c[3] = {0, 0, 0.1};
  ar_mesh sphere, plane;
  make_sphere(c, 0.05, 96, 192, &sphere);
  assert_int_equal(ar_mesh_plane(-0.5, -0.5, 0.5, 0.5, 0, 10, 10, &plane), AR_OK);
  int centre = 5 * 11 + 5, corner = 0;
  const ar_mesh *occ[1] = {&sphere};
  ar_ao_sampling kinds[3] = {AR_AO_HAMMERSLEY, AR_AO_STRATIFIED, AR_AO_RANDOM};
  double tol[3] = {0.01, 0.01, 0.04}; /* random: 4 sigma of 1024 Bernoulli draws is 0.054 x 0.75 */
  for (int k = 0; k < 3; k++) {
    assert_int_equal(ar_ao_bake(&plane, occ, 1, &(ar_ao_options){.samples = 1024, .sampling = kinds[k], .seed = 7}, NULL), AR_OK);
    assert_true(fabs(plane.ao[centre] - 0.75) < tol[k]);
    /* 0.71 m off the axis the sphere covers under 0.5 % of the cosine-weighted hemisphere */
    assert_true(plane.ao[corner] > 0.99f - tol[k]);
  }
  ar_mesh_free(&sphere);
  ar_mesh_free(&plane);
}

/* >>the diffuse transfer (open sky and one bounce) ------------------------------------------------ */

/* An open plane sees the whole hemisphere: its transfer is the clamped cosine's, A_l Y_lm(z) (Funk-Hecke):
 * pi Y00 exactly, 2 pi / 3 Y10(z) and pi / 4 Y20(z) within the samples' noise, the other m 0; no bounce. */
static void transfer_of_an_open_plane_is_the_cosine(void **state) {
  (void)state;
  ar_mesh plane;
  assert_int_equal(ar_mesh_plane(-1, -1, 1, 1, 0, 4, 4, &plane), AR_OK);
  const ar_mesh *occ[1] = {&plane};
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &(ar_ao_options){.samples = 1024, .transfer = true}, NULL), AR_OK);
  assert_non_null(plane.transfer);
  double z[3] = {0, 0, 1}, y[AR_TRANSFER_COEFFS];
  ar_sh_eval(2, z, y);
  for (int v = 0; v < plane.n_vertices; v++) {
    const float *t = &plane.transfer[AR_TRANSFER_FLOATS * v];
    for (int i = 0; i < AR_TRANSFER_COEFFS; i++) {
      double want = ar_sh_cosine_band(i < 1 ? 0 : i < 4 ? 1 : 2) * y[i];
      assert_true(fabs(t[i] - want) < (i == 0 ? 1e-5 : 0.01));
      assert_true(t[AR_TRANSFER_COEFFS + i] == 0.0f);
    }
  }
  ar_mesh_free(&plane);
}

/* Under a sphere that hides the cone of half-angle alpha (sin alpha = r / h) about the zenith, the
 * Y10 part of the open transfer is 2 pi Y10(z) cos^3(alpha) / 3 (0.6495 of the open plane's); and in a
 * white furnace (uniform sky, albedo 1) every vertex receives pi L whatever hides it: open_0 +
 * bounce_0 / pi = pi Y00 for the plane and for the sphere itself. */
static void transfer_under_a_sphere_is_analytic_and_conserves(void **state) {
  (void)state;
  double c[3] = {0, 0, 0.1};
  ar_mesh sphere, plane;
  make_sphere(c, 0.05, 48, 96, &sphere);
  assert_int_equal(ar_mesh_plane(-0.5, -0.5, 0.5, 0.5, 0, 10, 10, &plane), AR_OK);
  const ar_mesh *occ[2] = {&sphere, &plane};
  ar_ao_options o = {.samples = 1024, .seed = 5, .transfer = true};
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &o, NULL), AR_OK);
  assert_int_equal(ar_ao_bake(&sphere, occ, 2, &o, NULL), AR_OK);
  const float *centre = &plane.transfer[AR_TRANSFER_FLOATS * (5 * 11 + 5)];
  double cos_a = sqrt(0.75), y10 = 0.488603;
  print_message("under the sphere: open Y10 %.4f (analytic %.4f), AO %.4f\n", centre[2], 2 * M_PI * y10 * pow(cos_a, 3) / 3,
                plane.ao[5 * 11 + 5]);
  assert_true(fabs(centre[2] - 2 * M_PI * y10 * pow(cos_a, 3) / 3) < 0.01);
  assert_true(centre[AR_TRANSFER_COEFFS + 2] < 0); /* the sphere's underside faces down: it lights the plane from above with what it gets from below */
  double y00 = 0.5 / sqrt(M_PI), worst = 0, least_ao = 1;
  const ar_mesh *meshes[2] = {&plane, &sphere};
  for (int k = 0; k < 2; k++)
    for (int v = 0; v < meshes[k]->n_vertices; v++) {
      const float *t = &meshes[k]->transfer[AR_TRANSFER_FLOATS * v];
      worst = fmax(worst, fabs(t[0] + t[AR_TRANSFER_COEFFS] / M_PI - M_PI * y00));
      least_ao = fmin(least_ao, meshes[k]->ao[v]);
    }
  print_message("white furnace: largest |E / pi L - 1| %.2g; least AO %.3f\n", worst / (M_PI * y00), least_ao);
  assert_true(worst < 1e-5);
  assert_true(least_ao < 0.5); /* the sphere's underside: the bounce carries half its light */
  ar_mesh_free(&sphere);
  ar_mesh_free(&plane);
}

/* A sphere resting on a table: with the table given, the transfer of its underside sees the table it
 * darkens (its fill counted with the table's AO where the rays meet it), the top sees no table and
 * keeps every value; and the cache tells the two bakes apart. */
static void transfer_sees_the_table_the_object_darkens(void **state) {
  (void)state;
  double c[3] = {0, 0, 0.05};
  ar_mesh sphere, table;
  make_sphere(c, 0.05, 32, 64, &sphere);
  assert_int_equal(ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 60, 60, &table), AR_OK);
  const ar_mesh *occ[1] = {&sphere};
  assert_int_equal(ar_ao_bake(&table, occ, 1, &(ar_ao_options){.samples = 256, .transfer = true}, NULL), AR_OK);
  ar_ao_options alone = {.samples = 256, .seed = 2, .transfer = true}, on_table = alone;
  on_table.table = &table;
  assert_int_equal(ar_ao_bake(&sphere, occ, 1, &alone, NULL), AR_OK);
  float *open_alone = malloc(sizeof(float) * AR_TRANSFER_FLOATS * (size_t)sphere.n_vertices);
  memcpy(open_alone, sphere.transfer, sizeof(float) * AR_TRANSFER_FLOATS * (size_t)sphere.n_vertices);
  char path[600];
  snprintf(path, sizeof path, "%s/sphere.ao", tu_scratch);
  assert_int_equal(ar_ao_cache_save(path, &sphere, &alone), AR_OK);
  assert_int_equal(ar_ao_bake(&sphere, occ, 1, &on_table, NULL), AR_OK);
  int bottom = 0, top = 0;
  for (int v = 0; v < sphere.n_vertices; v++) {
    if (sphere.positions[3 * v + 2] < sphere.positions[3 * bottom + 2]) bottom = v;
    if (sphere.positions[3 * v + 2] > sphere.positions[3 * top + 2]) top = v;
  }
  const float *a = &open_alone[AR_TRANSFER_FLOATS * bottom], *b = &sphere.transfer[AR_TRANSFER_FLOATS * bottom];
  print_message("the sphere's underside: open Y00 %.4f alone, %.4f seeing the table (its AO under it %.3f)\n", a[0], b[0],
                ar_mesh_grid_ao(&table, 0, 0));
  assert_true(b[0] < 0.6 * a[0]);
  assert_memory_equal(&open_alone[AR_TRANSFER_FLOATS * top], &sphere.transfer[AR_TRANSFER_FLOATS * top], sizeof(float) * AR_TRANSFER_FLOATS);
  assert_int_equal(ar_ao_cache_load(path, &sphere, &on_table), AR_ENOENT);
  assert_int_equal(ar_ao_cache_load(path, &sphere, &alone), AR_OK);
  free(open_alone);
  ar_mesh_free(&sphere);
  ar_mesh_free(&table);
}

/* >>dynamic AO (GPU, Sattler et al. 2004): the same analytic cases, and the bake as the reference ----- */

static ar_ao_gpu *dynamic_ao(void) {
  need_gl();
  ar_ao_gpu *g;
  assert_int_equal(ar_ao_gpu_create(&g), AR_OK);
  return g;
}

static void dynamic_ao_meets_the_analytic_cases(void **state) {
  (void)state;
  ar_ao_gpu *g = dynamic_ao();
  ar_ao_gpu_options o = {.directions = 512, .map_size = 256};
  /* a closed sphere seen from inside: every direction meets the far side (a closed box's vertices are
   * its corners only, where the walls meet within the maps' bias: contact closer than two texels is
   * not resolved by depth maps) */
  ar_mesh box, plane, sphere;
  make_sphere((double[3]){0, 0, 0}, 1, 24, 48, &box);
  for (int v = 0; v < 3 * box.n_vertices; v++) box.normals[v] = -box.normals[v];
  const ar_mesh *occ[1] = {&box};
  uint32_t revision = box.revision;
  assert_int_equal(ar_ao_gpu_compute(g, &box, occ, 1, &o, NULL), AR_OK);
  assert_true(box.revision != revision); /* the renderer uploads it again */
  float worst = 0;
  for (int v = 0; v < box.n_vertices; v++) worst = fmaxf(worst, box.ao[v]);
  /* an open plane: nothing above it, not even itself at grazing directions */
  assert_int_equal(ar_mesh_plane(-1, -1, 1, 1, 0, 8, 8, &plane), AR_OK);
  occ[0] = &plane;
  assert_int_equal(ar_ao_gpu_compute(g, &plane, occ, 1, &o, NULL), AR_OK);
  float darkest = 1;
  for (int v = 0; v < plane.n_vertices; v++) darkest = fminf(darkest, plane.ao[v]);
  /* a sphere of radius r at height h over a point: AO = 1 - (r/h)^2 = 0.75 (ao_under_a_sphere_is_analytic) */
  make_sphere((double[3]){0, 0, 0.1}, 0.05, 48, 96, &sphere);
  ar_mesh_free(&plane);
  assert_int_equal(ar_mesh_plane(-0.5, -0.5, 0.5, 0.5, 0, 10, 10, &plane), AR_OK);
  occ[0] = &sphere;
  double ms = 0;
  assert_int_equal(ar_ao_gpu_compute(g, &plane, occ, 1, &o, &ms), AR_OK);
  int centre = 5 * 11 + 5, corner = 0;
  print_message("dynamic AO, %d directions of %d^2: inside a closed sphere largest %.4f, open plane smallest %.4f, under the "
                "sphere %.4f (analytic 0.75), far corner %.4f, %.0f ms\n", o.directions, o.map_size, worst, darkest,
                plane.ao[centre], plane.ao[corner], ms);
  assert_true(worst < 0.02f);
  assert_true(darkest == 1.0f);
  /* 512 directions: about 34 fall in the sphere's cap, each worth 1/128 of the cosine weight */
  assert_true(fabs(plane.ao[centre] - 0.75) < 0.02);
  assert_true(plane.ao[corner] > 0.98f);
  ar_mesh_free(&box), ar_mesh_free(&plane), ar_mesh_free(&sphere);
  ar_ao_gpu_destroy(g);
}

/* The bunny's own occlusion and the table's under it: dynamic AO against the Embree bake of 1024
 * rays (its noise: 0.5 / sqrt(1024) = 0.016 at most per vertex). */
static void dynamic_ao_matches_the_bake(void **state) {
  (void)state;
  const char *data = tu_shared_data();
  if (!data) tu_skip("../shared/data is absent: the Stanford bunny");
  ar_ao_gpu *g = dynamic_ao();
  char path[4200];
  snprintf(path, sizeof path, "%s/meshes_stanford/bun_zipper_res3.ply", data);
  ar_mesh bunny, table, ref_bunny = {0}, ref_table = {0};
  assert_int_equal(ar_mesh_load(path, &bunny), AR_OK);
  double b[6];
  ar_mesh_bounds(&bunny, b);
  double T[16] = {1, 0, 0, -0.5 * (b[0] + b[3]), 0, 0, -1, 0.5 * (b[2] + b[5]), 0, 1, 0, -b[1], 0, 0, 0, 1};
  assert_int_equal(ar_mesh_transform(&bunny, T), AR_OK); /* y up to z up, standing on z = 0 */
  assert_int_equal(ar_mesh_plane(-0.15, -0.15, 0.15, 0.15, 0, 60, 60, &table), AR_OK);
  const ar_mesh *occ[1] = {&bunny};
  ar_ao_options bake = {.samples = 1024, .seed = 5};
  ar_mesh *meshes[2] = {&bunny, &table}, *refs[2] = {&ref_bunny, &ref_table};
  const char *names[2] = {"the bunny's own", "the table's"};
  for (int i = 0; i < 2; i++) {
    assert_int_equal(ar_ao_bake(meshes[i], occ, 1, &bake, NULL), AR_OK);
    refs[i]->ao = meshes[i]->ao, meshes[i]->ao = NULL;
    double ms = 0;
    assert_int_equal(ar_ao_gpu_compute(g, meshes[i], occ, 1, &(ar_ao_gpu_options){.directions = 256}, &ms), AR_OK);
    double sum = 0, worst = 0;
    int n = meshes[i]->n_vertices, over = 0;
    for (int v = 0; v < n; v++) {
      double e = fabs(meshes[i]->ao[v] - refs[i]->ao[v]);
      sum += e, worst = fmax(worst, e), over += e > 0.1;
    }
    print_message("%s AO, 256 directions against 1024 rays: mean |error| %.4f, worst %.3f, %d of %d vertices over 0.1 (%.0f ms)\n",
                  names[i], sum / n, worst, over, n, ms);
    /* the coarse scan has a few vertices whose rays start inside overlapping faces (the bake says 0 on
     * the top of the head): the mean and 95 % of the vertices, not the worst */
    assert_true(sum / n < 0.03);
    assert_true(over < n / 20);
    free(refs[i]->ao);
  }
  ar_mesh_free(&bunny), ar_mesh_free(&table);
  ar_ao_gpu_destroy(g);
}

/* A bar on a turntable (scene file `spin`): turned a quarter in a second, its occlusion of the table
 * turns with it, and the GPU's table AO matches an Embree bake of the bar where it stands then. */
static void spinning_object_carries_its_table_occlusion(void **state) {
  (void)state;
  ar_ao_gpu *g = dynamic_ao();
  char obj[700], path[700];
  snprintf(obj, sizeof obj, "%s/bar.obj", tu_scratch);
  snprintf(path, sizeof path, "%s/spin.yaml", tu_scratch);
  tu_write_box_obj(obj, (double[3]){-0.08, -0.015, 0.005}, (double[3]){0.08, 0.015, 0.045});
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fprintf(f, "objects:\n  - {mesh: bar.obj, transform: {translate: [0.1, 0, 0]}, spin: {deg_per_s: 90}}\n"
             "table:\n  extent: [-0.1, -0.2, 0.3, 0.2]\n");
  fclose(f);
  ar_scene_desc *d = calloc(1, sizeof *d);
  ar_scene s;
  assert_int_equal(ar_scene_load(path, d), AR_OK);
  assert_int_equal(ar_scene_build(d, &(ar_ao_options){.samples = 64, .seed = 1}, 100, &s), AR_OK);
  assert_true(ar_scene_moves(&s));
  /* the table 6 cm out along the bar's length from its pivot (0.1, 0), and as far across */
  double along = ar_mesh_grid_ao(&s.table, 0.16, 0), across = ar_mesh_grid_ao(&s.table, 0.1, 0.06);
  assert_int_equal(ar_scene_turn(&s, d, 1.0), AR_OK); /* 90 degrees */
  double b[6];
  ar_mesh_bounds(&s.meshes[0], b);
  assert_true(fabs(b[0] - 0.085) < 1e-4 && fabs(b[4] - 0.08) < 1e-4); /* now across: x 0.085..0.115, y -0.08..0.08 */
  uint32_t revision = s.table.revision;
  double ms = 0;
  assert_int_equal(ar_scene_dynamic_ao(&s, d, g, NULL, &ms), AR_OK);
  assert_true(s.table.revision != revision);
  double along_after = ar_mesh_grid_ao(&s.table, 0.16, 0), across_after = ar_mesh_grid_ao(&s.table, 0.1, 0.06);
  /* the reference: the bar as it stands now, baked onto the same grid with the same reach */
  ar_mesh ref;
  const double *e = s.table.grid_extent;
  assert_int_equal(ar_mesh_plane(e[0], e[1], e[2], e[3], 0, s.table.grid_nx, s.table.grid_ny, &ref), AR_OK);
  const ar_mesh *occ[1] = {&s.meshes[0]};
  ar_ao_options bake = s.table_ao;
  bake.samples = 1024;
  assert_int_equal(ar_ao_bake(&ref, occ, 1, &bake, NULL), AR_OK);
  double sum = 0, worst = 0;
  int n = 0;
  for (int v = 0; v < ref.n_vertices; v++)
    if (ref.ao[v] < 0.999f || s.table.ao[v] < 0.999f) {
      double err = fabs(ref.ao[v] - s.table.ao[v]);
      sum += err, worst = fmax(worst, err), n++;
    }
  print_message("turntable: the table 6 cm along the bar %.3f -> %.3f, across %.3f -> %.3f after 90 degrees; dynamic AO "
                "against a 1024-ray bake over the %d occluded vertices: mean |error| %.4f, worst %.3f (%.0f ms)\n",
                along, along_after, across, across_after, n, sum / n, worst, ms);
  assert_true(along < 0.3 && across > 0.8);             /* under the bar's end: dark; 4.5 cm beside it: open */
  assert_true(along_after > 0.8 && across_after < 0.3); /* a quarter turn later, the other way round */
  assert_true(n > 100 && sum / n < 0.02 && worst < 0.15);
  ar_mesh_free(&ref);
  ar_scene_free(&s);
  free(d);
  ar_ao_gpu_destroy(g);
}

static void ao_is_deterministic_and_cached(void **state) {
  (void)state;
  double c[3] = {0, 0, 0.1};
  ar_mesh sphere, plane;
  make_sphere(c, 0.05, 16, 32, &sphere);
  assert_int_equal(ar_mesh_plane(-0.2, -0.2, 0.2, 0.2, 0, 16, 16, &plane), AR_OK);
  const ar_mesh *occ[1] = {&sphere};
  ar_ao_options o = {.samples = 32, .seed = 11};
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &o, NULL), AR_OK);
  float first[17 * 17];
  memcpy(first, plane.ao, sizeof first);
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &(ar_ao_options){.samples = 32, .seed = 11, .threads = 1}, NULL), AR_OK);
  assert_memory_equal(first, plane.ao, sizeof first); /* threads do not change a value */
  char path[600];
  snprintf(path, sizeof path, "%s/plane.ao", tu_scratch);
  assert_int_equal(ar_ao_cache_save(path, &plane, &o), AR_OK);
  free(plane.ao), plane.ao = NULL;
  assert_int_equal(ar_ao_cache_load(path, &plane, &(ar_ao_options){.samples = 33, .seed = 11}), AR_ENOENT);
  assert_int_equal(ar_ao_cache_load(path, &plane, &o), AR_OK);
  assert_memory_equal(first, plane.ao, sizeof first);
  plane.positions[0] += 0.001f; /* another mesh: another key */
  assert_int_equal(ar_ao_cache_load(path, &plane, &o), AR_ENOENT);
  plane.positions[0] -= 0.001f;
  /* with the transfer: the same AO (the same rays), the transfer back as saved, and a cache of the AO
   * alone is not one with a transfer */
  ar_ao_options ot = {.samples = 32, .seed = 11, .transfer = true};
  assert_int_equal(ar_ao_cache_load(path, &plane, &ot), AR_ENOENT);
  assert_int_equal(ar_ao_bake(&plane, occ, 1, &ot, NULL), AR_OK);
  assert_memory_equal(first, plane.ao, sizeof first);
  float transfer[17 * 17 * AR_TRANSFER_FLOATS];
  memcpy(transfer, plane.transfer, sizeof transfer);
  assert_int_equal(ar_ao_cache_save(path, &plane, &ot), AR_OK);
  free(plane.transfer), plane.transfer = NULL;
  assert_int_equal(ar_ao_cache_load(path, &plane, &o), AR_ENOENT);
  assert_int_equal(ar_ao_cache_load(path, &plane, &ot), AR_OK);
  assert_memory_equal(transfer, plane.transfer, sizeof transfer);
  ar_mesh_free(&sphere);
  ar_mesh_free(&plane);
}

/* >>the GL renderer against the CPU reference ------------------------------------------------- */

typedef struct test_scene {
  ar_mesh object, table;
  ar_render_object objects[1], proxies[1];
  ar_render_scene view;
} test_scene;

/* A sphere (and a small box on it) on a table grid, their AO baked. */
static void make_scene(test_scene *s, double specular, double exponent) {
  memset(s, 0, sizeof *s);
  double c[3] = {0, 0, 0.05};
  make_sphere(c, 0.05, 32, 64, &s->object);
  assert_int_equal(ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 120, 120, &s->table), AR_OK);
  const ar_mesh *occ[1] = {&s->object};
  assert_int_equal(ar_ao_bake(&s->object, occ, 1, &(ar_ao_options){.samples = 64, .transfer = true}, NULL), AR_OK);
  assert_int_equal(ar_ao_bake(&s->table, occ, 1, &(ar_ao_options){.samples = 64, .transfer = true}, NULL), AR_OK);
  s->objects[0] = (ar_render_object){.mesh = &s->object, .material = {.diffuse = {0.6, 0.5, 0.4}, .specular = specular, .exponent = exponent}};
  s->proxies[0] = (ar_render_object){.mesh = &s->table, .material = {.diffuse = {0.4, 0.4, 0.4}}};
  s->view = (ar_render_scene){.objects = s->objects, .n_objects = 1, .proxies = s->proxies, .n_proxies = 1};
}

/* A grey (0.5) axis-aligned box, with or without a grey 0.6 m table grid under it; no AO baked. */
static void make_box_scene(const double lo[3], const double hi[3], bool table, test_scene *s) {
  memset(s, 0, sizeof *s);
  assert_int_equal(ar_mesh_box(lo, hi, false, &s->object), AR_OK);
  s->objects[0] = (ar_render_object){.mesh = &s->object, .material = {.diffuse = {0.5, 0.5, 0.5}}};
  s->view = (ar_render_scene){.objects = s->objects, .n_objects = 1, .proxies = s->proxies};
  if (!table) return;
  assert_int_equal(ar_mesh_plane(-0.3, -0.3, 0.3, 0.3, 0, 60, 60, &s->table), AR_OK);
  s->proxies[0] = (ar_render_object){.mesh = &s->table, .material = {.diffuse = {0.5, 0.5, 0.5}}};
  s->view.n_proxies = 1;
}

static void free_scene(test_scene *s) {
  ar_mesh_free(&s->object);
  ar_mesh_free(&s->table);
}

static void draw_both(const test_scene *s, const ar_render_lighting *l, const ar_camera *cam, const ar_pose *T,
                      const ar_render_options *o, ar_render_output *gpu, ar_render_output *cpu) {
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = cam->width, .height = cam->height, .msaa = 4}), AR_OK);
  assert_int_equal(ar_renderer_draw(r, &s->view, l, cam, T, o, gpu, NULL), AR_OK);
  ar_renderer_destroy(r);
  assert_int_equal(ar_render_reference(&s->view, l, cam, T, o, 4, cpu), AR_OK);
}

/* Each effect alone and all together: the GL image within 40 dB of the CPU reference at 160 x 120. */
static void gl_matches_cpu_reference(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0.3, 30);
  double sun_dir[3] = {0.5, -0.3, 0.8};
  ar_render_lighting lit = sky_and_sun(0.3, sun_dir, 2.0, 6.8e-5);
  lit.sh.order = 4;
  /* some structure: l = 1, 2, 3 (seen by the specular lobe only) and 4 (A_4 = -pi/24: diffuse too) */
  lit.sh.c[2][0] = 0.2, lit.sh.c[3][1] = -0.1, lit.sh.c[6][2] = 0.05, lit.sh.c[12][0] = 0.03;
  lit.sh.c[20][0] = 0.4, lit.sh.c[22][1] = -0.3, lit.sh.c[17][2] = 0.3;
  ar_camera cam = small_camera(160, 120, 150);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  struct { const char *name; ar_render_options o; } cases[] = {
      {"SH only", {.sh_order = 2}},
      {"SH order 4", {.sh_order = 4}},
      {"AO (transfer)", {.sh_order = 2, .ambient_occlusion = true}},
      {"SH x AO", {.sh_order = 2, .ambient_occlusion = true, .diffuse = AR_DIFFUSE_AO}},
      {"no bounce", {.sh_order = 2, .ambient_occlusion = true, .diffuse = AR_DIFFUSE_TRANSFER_NO_BOUNCE}},
      {"hard shadows", {.sh_order = 2, .shadows = AR_SHADOW_HARD}},
      {"specular", {.sh_order = 2, .specular = true}},
      {"multi-bounce AO", {.sh_order = 2, .ambient_occlusion = true, .ao_multibounce = true, .diffuse = AR_DIFFUSE_AO}},
      {"all", {.sh_order = 4, .ambient_occlusion = true, .ao_multibounce = true, .shadows = AR_SHADOW_HARD, .specular = true}},
  };
  ar_render_output previous = {0}, transfer = {0};
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    ar_render_output gpu = {0}, cpu = {0};
    draw_both(&s, &lit, &cam, &T, &cases[i].o, &gpu, &cpu);
    double db_with = psnr(&gpu.with, &cpu.with), db_without = psnr(&gpu.without, &cpu.without);
    double in_with = psnr_interior(&gpu, &cpu, &gpu.with, &cpu.with), in_without = psnr_interior(&gpu, &cpu, &gpu.without, &cpu.without);
    print_message("%-14s with %.1f dB (%.1f dB off the edges), without %.1f dB (%.1f)\n", cases[i].name, db_with, in_with,
                  db_without, in_without);
    assert_true(db_with >= 40);
    assert_true(db_without >= 40);
    /* off the edges the two agree to float precision, but for shadow edges, where the map's texels
     * and the rays disagree by up to a texel */
    double floor_db = cases[i].o.shadows ? 45 : 50;
    assert_true(in_with >= floor_db);
    assert_true(in_without >= floor_db);
    if (i == 1) assert_true(psnr_interior(&gpu, &previous, &gpu.with, &previous.with) < 50); /* order 4 is not order 2 */
    if (i == 3 || i == 4) { /* SH x AO is not the transfer, and the transfer's bounce shows */
      double db = psnr_interior(&gpu, &transfer, &gpu.with, &transfer.with);
      print_message("%-14s against the transfer: %.1f dB\n", cases[i].name, db);
      assert_true(db < 50);
    }
    if (i == 2) ar_render_output_free(&transfer), transfer = gpu, gpu = (ar_render_output){0};
    if (i != 2) {
      ar_render_output_free(&previous);
      previous = gpu, gpu = (ar_render_output){0};
    }
    ar_render_output_free(&gpu);
    ar_render_output_free(&cpu);
  }
  ar_render_output_free(&previous);
  ar_render_output_free(&transfer);
  free_scene(&s);
}

/* A dim sky with a bright window (0.25 sr, 40x the sky) left in the ambient (no lights taken out). */
static void window_sky(ar_image *env) {
  assert_int_equal(ar_image_alloc(env, AR_PIX_RGBF, 256, 128), AR_OK);
  for (int y = 0; y < 128; y++)
    for (int x = 0; x < 256; x++) {
      double d[3];
      ar_latlong_direction(256, 128, x + 0.5, y + 0.5, d);
      double L = 0.2 + 0.1 * d[2];
      if (d[2] > 0.25 && d[2] < 0.55 && fabs(atan2(d[1], d[0]) - 2.3) < 0.25) L = 8;
      float *p = ar_image_at(env, x, y);
      p[0] = (float)L, p[1] = (float)(0.9 * L), p[2] = (float)(0.8 * L);
    }
}

/* A shiny sphere (rho_s 0.5, n = 256) reflecting the window: the lobe from the glossy maps, in GL as
 * on the CPU (40 dB), and sharper than the SH of order 4 can draw it (its highlight peaks higher). */
static void glossy_maps_serve_narrow_lobes(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0.5, 256);
  s.objects[0].material.diffuse[0] = s.objects[0].material.diffuse[1] = s.objects[0].material.diffuse[2] = 0.3;
  ar_image env;
  window_sky(&env);
  ar_glossy *g;
  assert_int_equal(ar_glossy_create(&g, &(ar_glossy_desc){.source_width = 256}), AR_OK);
  ar_render_lighting lit, sh_only;
  const double table[3] = {0.4, 0.4, 0.4};
  assert_int_equal(ar_render_lighting_from_latlong(&env, 4, 0, 0, table, g, &lit), AR_OK);
  sh_only = lit, sh_only.glossy = NULL;
  ar_camera cam = small_camera(160, 120, 150);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  ar_render_options o = {.sh_order = 4, .specular = true};
  ar_render_output gpu = {0}, cpu = {0}, sh_gpu = {0}, unused = {0};
  draw_both(&s, &lit, &cam, &T, &o, &gpu, &cpu);
  draw_both(&s, &sh_only, &cam, &T, &o, &sh_gpu, &unused);
  double db = psnr(&gpu.with, &cpu.with), inner = psnr_interior(&gpu, &cpu, &gpu.with, &cpu.with);
  double peak[2] = {0, 0};
  for (int y = 0; y < 120; y++)
    for (int x = 0; x < 160; x++) {
      const float *m = ar_image_at(&gpu.mask, x, y);
      if (m[0] < 1) continue;
      peak[0] = fmax(peak[0], ((const float *)ar_image_at(&gpu.with, x, y))[0]);
      peak[1] = fmax(peak[1], ((const float *)ar_image_at(&sh_gpu.with, x, y))[0]);
    }
  print_message("glossy maps (n = 256): GL against the CPU reference %.1f dB (%.1f dB off the edges); the highlight "
                "peaks at %.3f, with the SH of order 4 at %.3f\n", db, inner, peak[0], peak[1]);
  assert_true(db >= 40 && inner >= 45);
  assert_true(peak[0] > 2 * peak[1]);
  ar_render_output_free(&gpu), ar_render_output_free(&cpu), ar_render_output_free(&sh_gpu), ar_render_output_free(&unused);
  ar_glossy_destroy(g);
  ar_image_free(&env);
  free_scene(&s);
}

/* The same check fails when the GL image is wrong: a 5 % brighter object is far below 40 dB. */
static void psnr_check_catches_a_wrong_image(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0, 1);
  double sun_dir[3] = {0.5, -0.3, 0.8};
  ar_render_lighting lit = sky_and_sun(0.3, sun_dir, 2.0, 6.8e-5);
  ar_camera cam = small_camera(160, 120, 150);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  ar_render_output gpu = {0}, cpu = {0};
  draw_both(&s, &lit, &cam, &T, &(ar_render_options){.sh_order = 2}, &gpu, &cpu);
  s.objects[0].material.diffuse[0] *= 1.05;
  ar_render_output brighter = {0};
  assert_int_equal(ar_render_reference(&s.view, &lit, &cam, &T, &(ar_render_options){.sh_order = 2}, 4, &brighter), AR_OK);
  assert_true(psnr_interior(&gpu, &brighter, &gpu.with, &brighter.with) < 50);
  ar_render_output_free(&gpu), ar_render_output_free(&cpu), ar_render_output_free(&brighter);
  free_scene(&s);
}

/* The table's ambient lobe from its 33 x 33 points (plane_specular_per_vertex), bilinear between them,
 * against per pixel on a glossy table (rho_s 0.3): under a smooth sky (SH of order 4, the SH path) a lobe
 * n = 30 (about 10 degrees wide; a cell spans 3) comes out the same to 0.4 % in all but 0.1 % of the
 * table's pixels; mirroring a window (the glossy maps' path) a lobe n = 3000 (1 degree) does not. The
 * planner's proof of the rule is in test_pipeline. */
static double lobe_points_error(double exponent, const ar_render_lighting *lit, double *largest) {
  test_scene s;
  make_scene(&s, 0.1, 30);
  s.proxies[0].material = (ar_material){.diffuse = {0.4, 0.4, 0.4}, .specular = 0.3, .exponent = exponent};
  ar_camera cam = small_camera(160, 120, 150);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 160, .height = 120}), AR_OK);
  ar_render_options per_pixel = {.sh_order = 4, .specular = true}, points = per_pixel;
  points.plane_specular_per_vertex = true;
  ar_render_output a = {0}, b = {0};
  assert_int_equal(ar_renderer_draw(r, &s.view, lit, &cam, &T, &per_pixel, &a, NULL), AR_OK);
  assert_int_equal(ar_renderer_draw(r, &s.view, lit, &cam, &T, &points, &b, NULL), AR_OK);
  long table = 0, off = 0;
  *largest = 0;
  for (int y = 0; y < 120; y++)
    for (int x = 0; x < 160; x++) {
      const float *m = ar_image_at(&a.mask, x, y), *p = ar_image_at(&a.with, x, y), *q = ar_image_at(&b.with, x, y);
      if (m[1] < 1) continue; /* the table's pixels, wholly */
      double e = 0;
      for (int c = 0; c < 3; c++) e = fmax(e, fabs(p[c] - q[c]) / fmax(p[c], 1e-6));
      for (int c = 0; c < 3; c++) assert_true(((const float *)ar_image_at(&b.without, x, y))[c] > 0);
      *largest = fmax(*largest, e);
      table++, off += e > 0.004;
    }
  assert_true(table > 5000);
  ar_render_output_free(&a), ar_render_output_free(&b);
  ar_renderer_destroy(r);
  free_scene(&s);
  return (double)off / table;
}

static void table_lobe_from_points_matches_per_pixel(void **state) {
  (void)state;
  need_gl();
  double sun[3] = {0, 0, 1}, wide_largest, sharp_largest;
  ar_render_lighting smooth = sky_and_sun(0.3, sun, 0, 0);
  smooth.sh.order = 4;
  smooth.sh.c[2][0] = 0.2, smooth.sh.c[3][1] = -0.1, smooth.sh.c[6][2] = 0.05, smooth.sh.c[12][0] = 0.03;
  double wide = lobe_points_error(30, &smooth, &wide_largest);
  ar_image env;
  window_sky(&env);
  ar_glossy *g;
  assert_int_equal(ar_glossy_create(&g, &(ar_glossy_desc){.source_width = 256}), AR_OK);
  ar_render_lighting window;
  const double table[3] = {0.4, 0.4, 0.4};
  assert_int_equal(ar_render_lighting_from_latlong(&env, 4, 0, 0, table, g, &window), AR_OK);
  double sharp = lobe_points_error(3000, &window, &sharp_largest);
  print_message("the table's lobe from its points against per pixel: n = 30 under a smooth sky, %.3f %% of its pixels "
                "off by more than 0.4 %% (largest %.2f %%); n = 3000 mirroring a window, %.1f %% (largest %.0f %%)\n",
                100 * wide, 100 * wide_largest, 100 * sharp, 100 * sharp_largest);
  assert_true(wide < 1e-3);
  assert_true(sharp > 0.01 && sharp_largest > 0.05);
  ar_glossy_destroy(g);
  ar_image_free(&env);
}

/* >>shadows ------------------------------------------------------------------------------------ */

/* A box floating 5 cm over the table, the sun straight overhead: the table under it gets the sky
 * only, with / without = E_sky / (E_sky + E_sun), every filter; around it, 1. */
static void overhead_light_shadows_the_footprint(void **state) {
  (void)state;
  need_gl();
  double lo[3] = {-0.05, -0.05, 0.05}, hi[3] = {0.05, 0.05, 0.1}, up[3] = {0, 0, 1};
  test_scene s;
  make_box_scene(lo, hi, true, &s);
  ar_render_lighting lit = sky_and_sun(0.2, up, 3.0, 6.8e-5);
  double e_sky = 0.2 * M_PI, want = e_sky / (e_sky + 3.0);
  ar_camera cam = small_camera(200, 200, 180);
  ar_pose T = look(0.0, -0.45, 0.5, 0, 0, 0);
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 200, .height = 200, .msaa = 4}), AR_OK);
  ar_shadow_filter filters[3] = {AR_SHADOW_HARD, AR_SHADOW_PCF, AR_SHADOW_PCSS};
  for (int f = 0; f < 3; f++) {
    ar_render_output out = {0};
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &(ar_render_options){.shadows = filters[f]}, &out, NULL), AR_OK);
    int under = 0, around = 0;
    for (double y = -0.3; y <= 0.3; y += 0.01)
      for (double x = -0.3; x <= 0.3; x += 0.01) {
        double p[3] = {x, y, 0}, q[3], px[2];
        ar_pose_apply(&T, p, q);
        ar_camera_project(&cam, q, px);
        int u = (int)lround(px[0]), v = (int)lround(px[1]);
        if (u < 1 || v < 1 || u >= 199 || v >= 199) continue;
        const float *m = ar_image_at(&out.mask, u, v), *w = ar_image_at(&out.with, u, v), *wo = ar_image_at(&out.without, u, v);
        if (m[0] > 0 || m[1] < 1) continue; /* hidden by the box, or an edge */
        double ratio = w[1] / wo[1], inside = fmax(fabs(x), fabs(y));
        if (inside < 0.04) assert_true(fabs(ratio - want) < 0.02), under++;
        else if (inside > 0.065) assert_true(fabs(ratio - 1) < 0.01), around++;
      }
    assert_true(under > 10);
    assert_true(around > 100);
    ar_render_output_free(&out);
  }
  ar_renderer_destroy(r);
  free_scene(&s);
}

/* A lamp 0.4 m straight above a box floating 5..10 cm over the table: its perspective map puts the
 * shadow's edge where the rays from the lamp past the box's top edges meet the table, 5 cm x 0.4 /
 * 0.3 = 6.67 cm from the centre (a distant light from the same direction: 5 cm); an off-axis lamp in
 * GL as on the CPU (rays toward the lamp from every point), each filter finite. */
static void positioned_light_casts_a_perspective_shadow(void **state) {
  (void)state;
  need_gl();
  double lo[3] = {-0.05, -0.05, 0.05}, hi[3] = {0.05, 0.05, 0.1}, up[3] = {0, 0, 1};
  test_scene s;
  make_box_scene(lo, hi, true, &s);
  ar_render_lighting lamp = sky_and_sun(0.2, up, 3.0, 1e-4), sun = lamp;
  lamp.lights[0].positioned = true, lamp.lights[0].position[2] = 0.4;
  ar_camera cam = small_camera(200, 200, 180);
  ar_pose T = look(0.0, -0.45, 0.5, 0, 0, 0);
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 200, .height = 200, .msaa = 4}), AR_OK);
  ar_render_output out[2];
  memset(out, 0, sizeof out);
  const ar_render_lighting *lits[2] = {&lamp, &sun};
  for (int k = 0; k < 2; k++)
    assert_int_equal(ar_renderer_draw(r, &s.view, lits[k], &cam, &T, &(ar_render_options){.shadows = AR_SHADOW_HARD}, &out[k], NULL), AR_OK);
  int ring[2] = {0, 0}, ring_n = 0, outside_lit = 0, outside_n = 0;
  for (double y = -0.2; y <= 0.2; y += 0.0025)
    for (double x = -0.2; x <= 0.2; x += 0.0025) {
      double p[3] = {x, y, 0}, q[3], px[2], inside = fmax(fabs(x), fabs(y));
      ar_pose_apply(&T, p, q);
      ar_camera_project(&cam, q, px);
      int u = (int)lround(px[0]), v = (int)lround(px[1]);
      if (u < 1 || v < 1 || u >= 199 || v >= 199) continue;
      bool ring_here = inside > 0.055 && inside < 0.062, out_here = inside > 0.072 && inside < 0.1;
      if (!ring_here && !out_here) continue;
      for (int k = 0; k < 2; k++) {
        const float *m = ar_image_at(&out[k].mask, u, v), *w = ar_image_at(&out[k].with, u, v), *wo = ar_image_at(&out[k].without, u, v);
        if (m[0] > 0 || m[1] < 1) goto next; /* hidden by the box, or an edge */
        bool dark = w[1] / wo[1] < 0.5;
        if (ring_here) ring[k] += dark;
        if (out_here && k == 0) outside_lit += !dark;
      }
      ring_n += ring_here, outside_n += out_here;
    next:;
    }
  print_message("lamp 0.4 m above: of %d table points 5.5..6.2 cm out, %d in the lamp's shadow, %d in a distant light's; "
                "%d of %d points 7.2..10 cm out lit\n", ring_n, ring[0], ring[1], outside_lit, outside_n);
  assert_true(ring_n > 50 && ring[0] > 0.9 * ring_n && ring[1] < 0.1 * ring_n);
  assert_true(outside_lit > 0.95 * outside_n);
  /* its irradiance, measured under it on the table, falls off with the square of the distance: at
   * 15 cm out the table's radiance is 0.5 / pi (E_sky + E cos falloff), cos = 0.4 / 0.427, falloff
   * 0.16 / 0.1825; at the centre 0.5 / pi (E_sky + E) */
  double where[2][3] = {{0, 0, 0}, {0.15, 0, 0}}, want[2], got[2];
  want[0] = 0.5 / M_PI * (0.2 * M_PI + 3.0), want[1] = 0.5 / M_PI * (0.2 * M_PI + 3.0 * (0.4 / sqrt(0.1825)) * (0.16 / 0.1825));
  for (int k = 0; k < 2; k++) {
    double q[3], px[2];
    ar_pose_apply(&T, where[k], q);
    ar_camera_project(&cam, q, px);
    got[k] = ((const float *)ar_image_at(&out[0].without, (int)lround(px[0]), (int)lround(px[1])))[1];
  }
  print_message("the lamp's falloff: the table at the centre %.4f (want %.4f), 15 cm out %.4f (want %.4f)\n", got[0], want[0],
                got[1], want[1]);
  for (int k = 0; k < 2; k++) assert_true(fabs(got[k] / want[k] - 1) < 0.01);
  ar_render_output_free(&out[0]), ar_render_output_free(&out[1]);
  ar_renderer_destroy(r);
  free_scene(&s);
  /* off axis, against the CPU reference; the filters stay finite */
  test_scene b;
  make_scene(&b, 0.3, 30);
  ar_render_lighting off = sky_and_sun(0.3, (double[3]){0.3, -0.2, 0.9}, 2.0, 1e-4);
  off.lights[0].positioned = true;
  off.lights[0].position[0] = 0.12, off.lights[0].position[1] = -0.08, off.lights[0].position[2] = 0.3;
  ar_camera small = small_camera(160, 120, 150);
  ar_pose Tb = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  ar_render_output gpu = {0}, cpu = {0};
  draw_both(&b, &off, &small, &Tb, &(ar_render_options){.sh_order = 2, .shadows = AR_SHADOW_HARD, .specular = true}, &gpu, &cpu);
  double db = psnr(&gpu.with, &cpu.with), inner = psnr_interior(&gpu, &cpu, &gpu.with, &cpu.with);
  print_message("an off-axis lamp 0.3 m up: GL against the CPU reference %.1f dB (%.1f dB off the edges)\n", db, inner);
  assert_true(db >= 40 && inner >= 45);
  ar_render_output_free(&gpu), ar_render_output_free(&cpu);
  for (int f = AR_SHADOW_PCF; f <= AR_SHADOW_PCSS; f++) {
    ar_renderer *rr;
    ar_render_output o = {0};
    assert_int_equal(ar_renderer_create(&rr, &(ar_renderer_desc){.width = 160, .height = 120, .msaa = 4}), AR_OK);
    assert_int_equal(ar_renderer_draw(rr, &b.view, &off, &small, &Tb, &(ar_render_options){.shadows = (ar_shadow_filter)f}, &o, NULL), AR_OK);
    assert_true(all_finite(&o.with));
    ar_render_output_free(&o);
    ar_renderer_destroy(rr);
  }
  free_scene(&b);
}

/* The PCSS penumbra on the table behind a plate's edge h = 0.1 m above it, the light 30 degrees off
 * the zenith and 10 degrees across: on the table it spans h (tan 35 - tan 25) = 23.4 mm. Measured
 * from above at 1 px per mm as the width of the line fitted to the ramp (lit 5..95 %), within a
 * pixel. */
static void pcss_penumbra_matches_geometry(void **state) {
  (void)state;
  need_gl();
  double lo[3] = {-0.2, -0.2, 0.09}, hi[3] = {0.0, 0.2, 0.1}, up[3] = {-0.5, 0, sqrt(0.75)};
  test_scene s;
  make_box_scene(lo, hi, true, &s);
  double alpha = 5.0 * M_PI / 180, omega = M_PI * alpha * alpha; /* a light 10 degrees across */
  ar_render_lighting lit = sky_and_sun(0.0, up, 3.0, omega);
  lit.sh.c[0][0] = lit.sh.c[0][1] = lit.sh.c[0][2] = 1e-3;
  /* from 1 m above x = 0.05, looking down: 1000 px per metre on the table */
  ar_camera cam = small_camera(200, 64, 1000);
  ar_pose T;
  double R[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1}, t[3] = {-0.06, 0, 1};
  memcpy(T.R, R, sizeof R), memcpy(T.t, t, sizeof t);
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 200, .height = 64, .msaa = 4}), AR_OK);
  ar_render_output out = {0};
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &(ar_render_options){.shadows = AR_SHADOW_PCSS, .shadow_map_size = 4096}, &out, NULL), AR_OK);
  /* row 31.5 is y = 0; on the table x = (u - 99.5) / 1000 + 0.06: the plate hides u < 40 */
  double su = 0, sf = 0, suu = 0, suf = 0;
  int n = 0;
  for (int u = 45; u < 200; u++) {
    const float *w = ar_image_at(&out.with, u, 32), *wo = ar_image_at(&out.without, u, 32);
    double f = w[1] / wo[1];
    if (f < 0.05 || f > 0.95) continue;
    su += u, sf += f, suu += (double)u * u, suf += u * f, n++;
  }
  double slope = (n * suf - su * sf) / (n * suu - su * su), width = 1 / slope;
  double want = 0.1 * (tan(M_PI / 6 + alpha) - tan(M_PI / 6 - alpha)) * 1000; /* px */
  print_message("PCSS penumbra %.1f px wide, geometry %.1f px\n", width, want);
  assert_true(n > 10);
  assert_true(fabs(width - want) <= 1.0);
  ar_render_output_free(&out);
  ar_renderer_destroy(r);
  free_scene(&s);
}

/* A flat box top lit at 5 degrees above its plane: every pixel of it equally lit (no acne), as the
 * reference says. */
static void no_acne_at_grazing_light(void **state) {
  (void)state;
  need_gl();
  double lo[3] = {-0.2, -0.2, 0.0}, hi[3] = {0.2, 0.2, 0.02};
  double dir[3] = {cos(5 * M_PI / 180), 0, sin(5 * M_PI / 180)};
  test_scene s;
  make_box_scene(lo, hi, false, &s);
  ar_render_lighting lit = sky_and_sun(0.05, dir, 3.0, 6.8e-5);
  ar_camera cam = small_camera(160, 120, 200);
  ar_pose T = look(0.0, -0.5, 0.5, 0, 0, 0.02);
  ar_shadow_filter filters[3] = {AR_SHADOW_HARD, AR_SHADOW_PCF, AR_SHADOW_PCSS};
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 160, .height = 120, .msaa = 4}), AR_OK);
  double lit_top = 0.5 / M_PI * (0.05 * M_PI + 3.0 * dir[2]);
  for (int f = 0; f < 3; f++) {
    ar_render_output out = {0};
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &(ar_render_options){.shadows = filters[f]}, &out, NULL), AR_OK);
    int top = 0;
    for (int v = 0; v < 120; v++)
      for (int u = 0; u < 160; u++) {
        double d_cam[3] = {(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1}, d[3];
        ar_pose inv;
        ar_pose_inverse(&inv, &T);
        ar_pose_rotate(&inv, d_cam, d);
        double t = (0.02 - inv.t[2]) / d[2], x = inv.t[0] + t * d[0], y = inv.t[1] + t * d[1];
        if (fabs(x) > 0.18 || fabs(y) > 0.18) continue; /* the top face, away from its edges */
        const float *w = ar_image_at(&out.with, u, v);
        assert_true(fabs(w[1] - lit_top) < 0.01 * lit_top);
        top++;
      }
    assert_true(top > 1000);
    ar_render_output_free(&out);
  }
  ar_renderer_destroy(r);
  free_scene(&s);
}

/* >>hard cases --------------------------------------------------------------------------------- */

static void hard_cases_stay_finite(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0.5, 0);
  double sun_dir[3] = {0.2, 0.1, 0.9};
  ar_render_lighting blinding = sky_and_sun(0.01, sun_dir, 1e5 * 0.01 * M_PI, 6.8e-5); /* a sun 1e5 x the sky */
  ar_camera cam = small_camera(96, 72, 90);
  ar_pose outside = look(0.35, -0.3, 0.25, 0, 0, 0.04), inside = look(0.0, 0.0, 0.05, 0.1, 0.1, 0.05);
  ar_pose away = look(0.35, -0.3, 0.25, 2, -2, 0.25); /* the object behind the view */
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 96, .height = 72}), AR_OK);
  ar_render_options all = {.ambient_occlusion = true, .shadows = AR_SHADOW_PCSS, .specular = true};
  double exponents[3] = {0, 1e4, 1e6};
  const ar_pose *poses[3] = {&outside, &inside, &away};
  for (int e = 0; e < 3; e++)
    for (int p = 0; p < 3; p++) {
      s.objects[0].material.exponent = exponents[e];
      ar_render_output out = {0};
      assert_int_equal(ar_renderer_draw(r, &s.view, &blinding, &cam, poses[p], &all, &out, NULL), AR_OK);
      assert_true(all_finite(&out.with));
      assert_true(all_finite(&out.without));
      ar_render_output_free(&out);
    }
  /* the object outside the view: nothing of it drawn, with = without */
  ar_render_output out = {0};
  ar_pose side = look(0.0, -0.6, 0.05, 0.0, -2.0, 0.05);
  assert_int_equal(ar_renderer_draw(r, &s.view, &blinding, &cam, &side, &all, &out, NULL), AR_OK);
  for (int v = 0; v < 72; v++)
    for (int u = 0; u < 96; u++) assert_true(((float *)ar_image_at(&out.mask, u, v))[0] == 0);
  /* non-finite lighting and poses never reach GL */
  ar_render_lighting bad = blinding;
  bad.sh.c[1][0] = NAN;
  assert_int_equal(ar_renderer_draw(r, &s.view, &bad, &cam, &outside, &all, &out, NULL), AR_EINVAL);
  bad = blinding;
  bad.lights[0].irradiance[0] = INFINITY;
  assert_int_equal(ar_renderer_draw(r, &s.view, &bad, &cam, &outside, &all, &out, NULL), AR_EINVAL);
  ar_pose nan_pose = outside;
  nan_pose.t[0] = NAN;
  assert_int_equal(ar_renderer_draw(r, &s.view, &blinding, &cam, &nan_pose, &all, &out, NULL), AR_EINVAL);
  ar_render_output_free(&out);
  ar_renderer_destroy(r);
  free_scene(&s);
}

static void phong_is_finite_at_the_extremes(void **state) {
  (void)state;
  double n[3] = {0, 0, 1}, l[3] = {0, 0.6, 0.8}, v[3] = {0, -0.6, 0.8}, out[3];
  double exps[4] = {0, 1, 1e4, 1e6};
  for (int i = 0; i < 4; i++) {
    ar_material m = {.diffuse = {0.3, 0.3, 0.3}, .specular = 0.7, .exponent = exps[i]};
    ar_phong_eval(&m, n, l, v, out);
    for (int c = 0; c < 3; c++) assert_true(isfinite(out[c]) && out[c] >= 0);
  }
  /* n = 0 is a constant lobe: (0 + 2) / 2 pi, even where cos gamma = 0 */
  double grazing_v[3] = {1, 0, 1e-9};
  ar_material flat = {.specular = 1, .exponent = 0};
  ar_phong_eval(&flat, n, l, grazing_v, out);
  assert_true(fabs(out[0] - 1 / M_PI * 0.8) < 1e-9);
  ar_material bad = {.diffuse = {0.8, 0.8, 0.8}, .specular = 0.3, .exponent = 10};
  assert_int_equal(ar_material_validate(&bad, "test"), AR_ERANGE);
  bad = (ar_material){.diffuse = {0.5, 0.5, 0.5}, .exponent = -1};
  assert_int_equal(ar_material_validate(&bad, "test"), AR_ERANGE);
}

/* A real wall (a phantom proxy) between the sun and a virtual sphere: the sphere's sunlit side falls
 * into the wall's shadow (its sun term gone: under half the unshadowed radiance there), while the real
 * table's L_with does not change at all (its real shadow is in the camera's image already); the CPU
 * reference, which traces the same rule, finds the same shadowed pixels (within 10 %). */
static void phantoms_shadow_the_virtual_objects_only(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0, 1);
  double lo[3] = {0.08, -0.12, 0}, hi[3] = {0.1, 0.12, 0.2}, sun[3] = {0.7071, 0, 0.7071};
  ar_mesh wall;
  assert_int_equal(ar_mesh_box(lo, hi, false, &wall), AR_OK);
  ar_render_object proxies[2] = {s.proxies[0], {.mesh = &wall, .material = {.diffuse = {0.5, 0.5, 0.5}}}};
  s.view.proxies = proxies, s.view.n_proxies = 2;
  ar_render_lighting lit = sky_and_sun(0.1, sun, 3.0, 6.8e-5);
  ar_camera cam = small_camera(160, 120, 150);
  ar_pose T = look(-0.05, -0.35, 0.2, 0.02, 0, 0.04);
  ar_render_options o = {.sh_order = 2, .shadows = AR_SHADOW_HARD};
  ar_render_output cast = {0}, open = {0}, cpu = {0}, vertex = {0};
  proxies[1].casts_shadow = true;
  draw_both(&s, &lit, &cam, &T, &o, &cast, &cpu);
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 160, .height = 120, .msaa = 4}), AR_OK);
  ar_render_options per_vertex = o;
  per_vertex.object_shadows_per_vertex = true;
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &per_vertex, &vertex, NULL), AR_OK);
  proxies[1].casts_shadow = false;
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &o, &open, NULL), AR_OK);
  ar_renderer_destroy(r);
  int darkened = 0, darkened_cpu = 0, darkened_vertex = 0, table = 0;
  double table_change = 0;
  for (int y = 0; y < 120; y++)
    for (int x = 0; x < 160; x++) {
      const float *m = ar_image_at(&cast.mask, x, y), *a = ar_image_at(&cast.with, x, y), *b = ar_image_at(&open.with, x, y);
      const float *mc = ar_image_at(&cpu.mask, x, y), *c = ar_image_at(&cpu.with, x, y);
      if (m[0] == 1) darkened += a[1] < 0.5 * b[1];
      if (m[0] == 1 && mc[0] == 1) darkened_cpu += c[1] < 0.5 * b[1];
      if (m[0] == 1) darkened_vertex += ((const float *)ar_image_at(&vertex.with, x, y))[1] < 0.5 * b[1];
      if (m[0] == 0 && m[1] == 1) table_change = fmax(table_change, fabs(a[1] - b[1])), table++;
    }
  double db = psnr(&cast.with, &cpu.with);
  print_message("sphere pixels in the wall's shadow: GL %d (%d with the shadows per vertex), CPU %d; table pixels %d "
                "(largest change %.2g); GL against CPU %.1f dB\n", darkened, darkened_vertex, darkened_cpu, table,
                table_change, db);
  assert_true(darkened > 30);
  assert_true(abs(darkened_cpu - darkened) < darkened / 10); /* the same shadow on the sphere */
  assert_true(abs(darkened_vertex - darkened) < darkened / 5); /* a hard edge between vertices 5 mm apart */
  assert_true(table > 1000);
  assert_true(table_change < 1e-6);
  assert_true(db >= 30); /* a hard shadow's edge across the sphere: the map's texels against rays */
  ar_render_output_free(&cast);
  ar_render_output_free(&open);
  ar_render_output_free(&cpu);
  ar_render_output_free(&vertex);
  ar_mesh_free(&wall);
  free_scene(&s);
}

/* Table pixels (proxy coverage, no object) whose radiance differs by more than 1/64 of itself: one code
 * of an 8-bit gamma-2.2 camera at mid-grey (2.2 / 128). */
static double table_fraction_apart(const ar_render_output *a, const ar_render_output *b, int *table) {
  int n = 0, apart = 0;
  for (int y = 0; y < a->with.height; y++)
    for (int x = 0; x < a->with.width; x++) {
      const float *m = ar_image_at(&a->mask, x, y), *p = ar_image_at(&a->with, x, y), *q = ar_image_at(&b->with, x, y);
      if (m[0] != 0 || m[1] != 1) continue;
      n++;
      for (int c = 0; c < 3; c++)
        if (fabsf(p[c] - q[c]) > fmaxf(p[c], q[c]) / 64) {
          apart++;
          break;
        }
    }
  *table = n;
  return n ? (double)apart / n : 1;
}

/* The table's shadows baked in the board frame once the lights held for two draws: the first two draws
 * of new lights filter per pixel, the third bakes, the fourth reads the bake; the bake's table matches the
 * per-pixel filter to a code but in 0.1 % of the table's pixels (its half-millimetre cells against the
 * pixels' centres, at the shadow's edge), hard and soft; a light that moves draws the maps again. */
static void table_shadows_from_the_bake_match_per_pixel(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0, 1);
  double dir[3] = {0.5, -0.3, 0.8};
  ar_camera cam = small_camera(320, 240, 300);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  struct { ar_shadow_filter filter; double solid_angle; } cases[] = {{AR_SHADOW_HARD, 6.8e-5}, {AR_SHADOW_PCSS, 0.05}};
  for (int k = 0; k < 2; k++) {
    ar_render_lighting lit = sky_and_sun(0.3, dir, 2.0, cases[k].solid_angle);
    ar_render_options o = {.sh_order = 2, .ambient_occlusion = true, .shadows = cases[k].filter};
    ar_renderer *r;
    assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = cam.width, .height = cam.height}), AR_OK);
    ar_render_output out[4], per_pixel = {0}, moved = {0};
    memset(out, 0, sizeof out);
    for (int i = 0; i < 4; i++) assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &o, &out[i], NULL), AR_OK);
    assert_true(out[0].shadow_maps_drawn && !out[0].shadows_baked && !out[0].shadows_from_bake);
    assert_true(!out[1].shadow_maps_drawn && !out[1].shadows_baked && !out[1].shadows_from_bake);
    assert_true(!out[2].shadow_maps_drawn && out[2].shadows_baked && !out[2].shadows_from_bake);
    assert_true(!out[3].shadow_maps_drawn && !out[3].shadows_baked && out[3].shadows_from_bake);
    ar_render_options direct = o;
    direct.shadows_per_pixel = true;
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &direct, &per_pixel, NULL), AR_OK);
    assert_false(per_pixel.shadows_from_bake);
    int table;
    double baked = table_fraction_apart(&out[2], &per_pixel, &table), reused = table_fraction_apart(&out[3], &per_pixel, &table);
    int shadowed = 0;
    for (int y = 0; y < cam.height; y++)
      for (int x = 0; x < cam.width; x++) {
        const float *m = ar_image_at(&out[0].mask, x, y), *a = ar_image_at(&out[0].with, x, y), *b = ar_image_at(&out[0].without, x, y);
        shadowed += m[0] == 0 && m[1] == 1 && a[1] < 0.9f * b[1];
      }
    print_message("%s: %d table pixels, %d in the shadow; baked against per pixel %.3f %% apart by a code, read back "
                  "%.3f %%\n", k ? "PCSS" : "hard", table, shadowed, 100 * baked, 100 * reused);
    assert_true(shadowed > 200);
    assert_true(baked <= 0.001 && reused <= 0.001);
    double turned[3] = {0.51, -0.3, 0.8}, len = sqrt(0.51 * 0.51 + 0.09 + 0.64);
    for (int c = 0; c < 3; c++) lit.lights[0].dir[c] = turned[c] / len;
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &o, &moved, NULL), AR_OK);
    assert_true(moved.shadow_maps_drawn && !moved.shadows_from_bake);
    ar_renderer_destroy(r);
    for (int i = 0; i < 4; i++) ar_render_output_free(&out[i]);
    ar_render_output_free(&per_pixel);
    ar_render_output_free(&moved);
  }
  free_scene(&s);
}

/* dir turned by angle (rad) toward the zenith or away from it, about the horizontal axis across it */
static void tilted(const double dir[3], double angle, double out[3]) {
  double h = sqrt(dir[0] * dir[0] + dir[1] * dir[1]), el = atan2(dir[2], h) + angle;
  out[0] = dir[0] / h * cos(el), out[1] = dir[1] / h * cos(el), out[2] = sin(el);
}

/* Draws the lit scene with o on r (its state carried from earlier draws) and on a new renderer, whose
 * maps are drawn for these very lights: the fraction of the table's pixels a code apart. */
static double apart_from_fresh(ar_renderer *r, const test_scene *s, const ar_render_lighting *lit, const ar_camera *cam,
                               const ar_pose *T, const ar_render_options *o, ar_render_output *out) {
  ar_renderer *fresh;
  ar_render_output exact = {0};
  assert_int_equal(ar_renderer_create(&fresh, &(ar_renderer_desc){.width = cam->width, .height = cam->height}), AR_OK);
  assert_int_equal(ar_renderer_draw(r, &s->view, lit, cam, T, o, out, NULL), AR_OK);
  assert_int_equal(ar_renderer_draw(fresh, &s->view, lit, cam, T, o, &exact, NULL), AR_OK);
  int table;
  double apart = table_fraction_apart(out, &exact, &table);
  ar_render_output_free(&exact);
  ar_renderer_destroy(fresh);
  return apart;
}

/* PCSS's shadow maps kept while the light turns by under shadow_hold of its angular diameter from where
 * the maps were drawn (not from the last draw: no drift), its size within shadow_hold: the table then
 * matches maps drawn for the turned light to a code; beyond it, or with another filter, or a hold of 0,
 * the maps are drawn again; held through a turn of half the diameter, the shadow is visibly off. */
static void shadow_maps_held_while_the_lights_move_a_little(void **state) {
  (void)state;
  need_gl();
  test_scene s;
  make_scene(&s, 0, 1);
  double dir[3] = {0.5, -0.3, 0.8}, len = sqrt(0.25 + 0.09 + 0.64);
  for (int c = 0; c < 3; c++) dir[c] /= len;
  ar_camera cam = small_camera(320, 240, 300);
  ar_pose T = look(0.35, -0.3, 0.25, 0, 0, 0.04);
  const double solid_angle = 0.05, diameter = 2 * sqrt(solid_angle / M_PI), hold = 0.004;
  ar_render_lighting lit = sky_and_sun(0.3, dir, 2.0, solid_angle);
  ar_render_options o = {.sh_order = 2, .ambient_occlusion = true, .shadows = AR_SHADOW_PCSS, .shadow_hold = hold};
  ar_renderer *r;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = cam.width, .height = cam.height}), AR_OK);
  ar_render_output out = {0};
  struct { double turn, size; bool held; } steps[] = {
      {0, 1, false},                      /* the first draw */
      {0.5 * hold * diameter, 1, true},   /* half the hold: kept */
      {0.9 * hold * diameter, 1, true},   /* 0.4 of it from the last draw, 0.9 from the maps': kept */
      {1.3 * hold * diameter, 1, false},  /* 0.4 from the last draw, 1.3 from the maps': drawn */
      {1.3 * hold * diameter, 1.01, false}, /* the radius 0.5 % larger */
  };
  for (int k = 0; k < 5; k++) {
    tilted(dir, steps[k].turn, lit.lights[0].dir);
    lit.lights[0].solid_angle = solid_angle * steps[k].size;
    double apart = apart_from_fresh(r, &s, &lit, &cam, &T, &o, &out);
    print_message("turn %.2f of the hold, size x %.2f: maps %s, %.3f %% of the table a code apart from fresh maps\n",
                  steps[k].turn / (hold * diameter), steps[k].size, out.shadows_held ? "kept" : "drawn", 100 * apart);
    assert_true(out.shadows_held == steps[k].held && out.shadow_maps_drawn == !steps[k].held);
    assert_true(apart <= 0.001);
    ar_render_output_free(&out);
  }
  /* another filter, or no hold: drawn at any change */
  ar_render_options pcf = o, none = o;
  pcf.shadows = AR_SHADOW_PCF, none.shadow_hold = 0;
  const ar_render_options *exact[2] = {&pcf, &none};
  for (int k = 0; k < 2; k++) {
    tilted(dir, 0, lit.lights[0].dir);
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, exact[k], &out, NULL), AR_OK);
    ar_render_output_free(&out);
    tilted(dir, 0.1 * hold * diameter, lit.lights[0].dir);
    assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, exact[k], &out, NULL), AR_OK);
    assert_true(out.shadow_maps_drawn && !out.shadows_held);
    ar_render_output_free(&out);
  }
  /* held through half the light's diameter: the shadow is visibly where the old light put it */
  ar_render_options loose = o;
  loose.shadow_hold = 1;
  tilted(dir, 0, lit.lights[0].dir);
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &loose, &out, NULL), AR_OK);
  ar_render_output_free(&out);
  tilted(dir, 0.5 * diameter, lit.lights[0].dir);
  double off = apart_from_fresh(r, &s, &lit, &cam, &T, &loose, &out);
  print_message("held through half the diameter: %.2f %% of the table a code apart\n", 100 * off);
  assert_true(out.shadows_held && off > 0.01);
  ar_render_output_free(&out);
  /* a hold outside [0, 1] is refused */
  ar_render_options bad = o;
  bad.shadow_hold = NAN;
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &bad, &out, NULL), AR_EINVAL);
  bad.shadow_hold = 2;
  assert_int_equal(ar_renderer_draw(r, &s.view, &lit, &cam, &T, &bad, &out, NULL), AR_EINVAL);
  ar_renderer_destroy(r);
  free_scene(&s);
}

/* A GL error with ARLUX_GL_DEBUG=1 reaches the log through KHR_debug, naming what was wrong. */
static char debug_message[1024];
static void keep_message(enum ar_log_level level, const char *message, void *user) {
  (void)user;
  if (level == AR_LOG_ERROR && strstr(message, "KHR_debug")) snprintf(debug_message, sizeof debug_message, "%s", message);
}

static void gl_errors_reach_the_log(void **state) {
  (void)state;
  need_gl();
  setenv("ARLUX_GL_DEBUG", "1", 1);
  ar_renderer *r = NULL;
  assert_int_equal(ar_renderer_create(&r, &(ar_renderer_desc){.width = 32, .height = 32, .msaa = 1}), AR_OK);
  ar_log_set_hook(keep_message, NULL);
  debug_message[0] = 0;
  glBindTexture(0x1234, 0); /* not a texture target: GL_INVALID_ENUM */
  ar_log_set_hook(NULL, NULL);
  while (glGetError() != GL_NO_ERROR) {
  }
  glDisable(GL_DEBUG_OUTPUT);
  unsetenv("ARLUX_GL_DEBUG");
  ar_renderer_destroy(r);
  print_message("the driver said: %s\n", debug_message);
  assert_non_null(strstr(debug_message, "GL (KHR_debug)"));
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(stanford_meshes_load),
      cmocka_unit_test(bunny_bounds_match_sources),
      cmocka_unit_test(bad_triangles_dropped_and_counted),
      cmocka_unit_test(unreadable_meshes_refused),
      cmocka_unit_test(box_without_normals_keeps_its_edges),
      cmocka_unit_test(damaged_ply_refused_before_assimp),
      cmocka_unit_test(damaged_off_refused_before_assimp),
      cmocka_unit_test(obj_polygons_of_too_many_corners_refused),
      cmocka_unit_test(damaged_ascii_stl_refused_before_assimp),
      cmocka_unit_test(closed_solids_told_from_open_meshes),
      cmocka_unit_test(ao_inside_a_closed_box_is_dark),
      cmocka_unit_test(ao_of_an_open_plane_is_one),
      cmocka_unit_test(ao_under_a_sphere_is_analytic),
      cmocka_unit_test(ao_is_deterministic_and_cached),
      cmocka_unit_test(dynamic_ao_meets_the_analytic_cases),
      cmocka_unit_test(dynamic_ao_matches_the_bake),
      cmocka_unit_test(spinning_object_carries_its_table_occlusion),
      cmocka_unit_test(phong_is_finite_at_the_extremes),
      cmocka_unit_test(gl_matches_cpu_reference),
      cmocka_unit_test(psnr_check_catches_a_wrong_image),
      cmocka_unit_test(transfer_of_an_open_plane_is_the_cosine),
      cmocka_unit_test(transfer_under_a_sphere_is_analytic_and_conserves),
      cmocka_unit_test(transfer_sees_the_table_the_object_darkens),
      cmocka_unit_test(glossy_maps_serve_narrow_lobes),
      cmocka_unit_test(table_lobe_from_points_matches_per_pixel),
      cmocka_unit_test(overhead_light_shadows_the_footprint),
      cmocka_unit_test(pcss_penumbra_matches_geometry),
      cmocka_unit_test(positioned_light_casts_a_perspective_shadow),
      cmocka_unit_test(no_acne_at_grazing_light),
      cmocka_unit_test(hard_cases_stay_finite),
      cmocka_unit_test(phantoms_shadow_the_virtual_objects_only),
      cmocka_unit_test(table_shadows_from_the_bake_match_per_pixel),
      cmocka_unit_test(shadow_maps_held_while_the_lights_move_a_little),
      cmocka_unit_test(gl_errors_reach_the_log),
  };
  int failures = cmocka_run_group_tests(tests, tu_scratch_setup, tu_scratch_teardown);
  ar_gl_headless_destroy(gl);
  return tu_exit_code(failures);
}

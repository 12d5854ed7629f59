/* Inside the meshes: the checks a file passes before assimp parses it. */
#ifndef AR_MESH_INTERNAL_H
#define AR_MESH_INTERNAL_H

#include "arrender.h"

#include <stdio.h>

/* The body of a PLY file (f just past end_header) against its header's lines: AR_OK, or AR_EFORMAT
 * logged with the file, the element and the item (mesh_file_check.c). */
int ar_mesh_check_ply_body(const char *path, FILE *f, const char *const *header_lines, int n_lines);

/* An OFF file (f at its start; any other file passes): its counts against its lines, each face's
 * indices among the vertices; AR_EFORMAT logged with the file and the line (mesh_file_check.c). */
int ar_mesh_check_off(const char *path, FILE *f);
/* An OBJ file's faces (by the .obj extension): none with more than AR_MESH_MAX_FACE_CORNERS corners
 * (a 100000-corner polygon keeps assimp's triangulation busy for 40 s). */
#define AR_MESH_MAX_FACE_CORNERS 1000
int ar_mesh_check_obj(const char *path, FILE *f);
/* An ASCII STL (it begins with "solid" and holds no NUL): its facets whole, as assimp 5.2 leaks what it
 * built of one that is not. */
int ar_mesh_check_stl(const char *path, FILE *f);

#endif

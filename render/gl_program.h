/* Internal to render: GL programs from the embedded shader sources. */
#ifndef AR_GL_PROGRAM_H
#define AR_GL_PROGRAM_H

#include <epoxy/gl.h>
#include <stdbool.h>

/* The embedded sources (shaders_embedded.c, generated from render/shaders). */
extern const char ar_shader_mesh_vert[], ar_shader_mesh_frag[], ar_shader_shadow_vert[], ar_shader_shadow_frag[],
    ar_shader_ao_gather_comp[], ar_shader_shadow_linear_frag[];

/* Compiles and links a vertex and a fragment shader; on failure logs the file name and the driver's
 * log and returns 0. */
GLuint ar_gl_program(const char *vert_name, const char *vert, const char *frag_name, const char *frag);
/* A compute program, with the same reporting. */
GLuint ar_gl_compute_program(const char *name, const char *source);
/* In debug builds: the GL errors since the last call, logged with `where`; AR_OK or AR_EIO. */
int ar_gl_check(const char *where);
/* In debug builds, or with ARLUX_GL_DEBUG=1: the driver's KHR_debug messages (GL 4.3 or the extension)
 * logged as they happen, synchronously (errors as errors, the rest as warnings, notifications off),
 * on the current context. True when installed. */
bool ar_gl_debug_output(void);
#endif

/* GL programs: compile and link with the driver's log and the shader's file name on failure. */
#include "arrender.h"
#include "gl_program.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static GLuint compile(GLenum kind, const char *name, const char *source) {
  GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, NULL);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096] = "";
    glGetShaderInfoLog(s, sizeof log, NULL, log);
    ar_log(AR_LOG_ERROR, "render/shaders/%s: does not compile: %s", name, log);
    glDeleteShader(s);
    return 0;
  }
  return s;
}

/* Links the shaders (0 ends the list) into a program; 0 and the driver's log on failure. */
static GLuint link(const char *names, const GLuint *shaders, int n) {
  GLuint p = glCreateProgram();
  for (int i = 0; i < n; i++) glAttachShader(p, shaders[i]);
  glLinkProgram(p);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096] = "";
    glGetProgramInfoLog(p, sizeof log, NULL, log);
    ar_log(AR_LOG_ERROR, "render/shaders/%s: do not link: %s", names, log);
    glDeleteProgram(p);
    p = 0;
  }
  return p;
}

GLuint ar_gl_program(const char *vert_name, const char *vert, const char *frag_name, const char *frag) {
  GLuint s[2] = {compile(GL_VERTEX_SHADER, vert_name, vert), compile(GL_FRAGMENT_SHADER, frag_name, frag)};
  char names[256];
  snprintf(names, sizeof names, "%s + %s", vert_name, frag_name);
  GLuint p = s[0] && s[1] ? link(names, s, 2) : 0;
  for (int i = 0; i < 2; i++)
    if (s[i]) glDeleteShader(s[i]);
  return p;
}

GLuint ar_gl_compute_program(const char *name, const char *source) {
  GLuint s = compile(GL_COMPUTE_SHADER, name, source);
  GLuint p = s ? link(name, &s, 1) : 0;
  if (s) glDeleteShader(s);
  return p;
}

int ar_gl_check(const char *where) {
#ifdef NDEBUG
  (void)where;
  return AR_OK;
#else
  int rc = AR_OK;
  for (GLenum e; (e = glGetError()) != GL_NO_ERROR;) {
    ar_log(AR_LOG_ERROR, "GL: error 0x%04x in %s", (unsigned)e, where);
    rc = AR_EIO;
  }
  return rc;
#endif
}

static void GLAPIENTRY on_debug_message(GLenum source, GLenum type, GLuint id, GLenum severity, GLsizei length,
                                        const GLchar *message, const void *user) {
  (void)source, (void)id, (void)length, (void)user;
  bool error = type == GL_DEBUG_TYPE_ERROR || severity == GL_DEBUG_SEVERITY_HIGH;
  ar_log(error ? AR_LOG_ERROR : AR_LOG_WARN, "GL (KHR_debug): %s", message);
}

bool ar_gl_debug_output(void) {
#ifdef NDEBUG
  const char *asked = getenv("ARLUX_GL_DEBUG");
  if (!asked || strcmp(asked, "1") != 0) return false;
#endif
  if (epoxy_gl_version() < 43 && !epoxy_has_gl_extension("GL_KHR_debug")) return false;
  glEnable(GL_DEBUG_OUTPUT);
  glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS); /* the message while the call that caused it is on the stack */
  glDebugMessageCallback(on_debug_message, NULL);
  glDebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DEBUG_SEVERITY_NOTIFICATION, 0, NULL, GL_FALSE);
  return true;
}

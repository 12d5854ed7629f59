/* The window on GLFW 3.3 with an OpenGL 3.3 core context (libepoxy): each frame a texture drawn over
 * the whole window by one triangle. */
#include "window.h"

#include <epoxy/gl.h>

#include <GLFW/glfw3.h>

#include <stdlib.h>
#include <string.h>

#define KEY_QUEUE 64

struct ar_window {
  GLFWwindow *glfw;
  int width, height;
  GLuint texture, program, vao;
  int keys[KEY_QUEUE]; /* typed since the last ar_window_keys */
  int n_keys;
};

static void push_key(ar_window *w, int key) {
  if (w->n_keys < KEY_QUEUE) w->keys[w->n_keys++] = key;
}

/* Characters as typed (the keyboard's layout applied). */
static void on_char(GLFWwindow *g, unsigned int codepoint) {
  ar_window *w = glfwGetWindowUserPointer(g);
  if (w && codepoint < 128) push_key(w, (int)codepoint);
}

/* Esc and F1, which type no character. */
static void on_key(GLFWwindow *g, int key, int scancode, int action, int mods) {
  (void)scancode, (void)mods;
  ar_window *w = glfwGetWindowUserPointer(g);
  if (!w || action != GLFW_PRESS) return;
  if (key == GLFW_KEY_ESCAPE) push_key(w, AR_KEY_ESCAPE);
  if (key == GLFW_KEY_F1) push_key(w, 'h');
}

static const char *vertex_shader =
    "#version 330 core\n"
    "out vec2 uv;\n"
    "void main() {\n"
    "  vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);\n"
    "  uv = vec2((p.x + 1.0) / 2.0, (1.0 - p.y) / 2.0); /* image row 0 at the top */\n"
    "  gl_Position = vec4(p, 0.0, 1.0);\n"
    "}\n";

static const char *fragment_shader =
    "#version 330 core\n"
    "in vec2 uv;\n"
    "out vec4 colour;\n"
    "uniform sampler2D frame;\n"
    "void main() { colour = vec4(texture(frame, uv).rgb, 1.0); }\n";

static void on_glfw_error(int code, const char *what) { ar_log(AR_LOG_ERROR, "window: GLFW error %d: %s", code, what); }

static GLuint compile(GLenum kind, const char *source) {
  GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, NULL);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[512] = "";
    glGetShaderInfoLog(s, sizeof log, NULL, log);
    ar_log(AR_LOG_ERROR, "window: a shader does not compile: %s", log);
    glDeleteShader(s);
    return 0;
  }
  return s;
}

static int make_program(ar_window *w) {
  GLuint vs = compile(GL_VERTEX_SHADER, vertex_shader), fs = compile(GL_FRAGMENT_SHADER, fragment_shader);
  if (!vs || !fs) return AR_EINVAL;
  w->program = glCreateProgram();
  glAttachShader(w->program, vs), glAttachShader(w->program, fs);
  glLinkProgram(w->program);
  glDeleteShader(vs), glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(w->program, GL_LINK_STATUS, &ok);
  if (!ok) {
    ar_log(AR_LOG_ERROR, "window: the shaders do not link");
    return AR_EINVAL;
  }
  glGenVertexArrays(1, &w->vao);
  glGenTextures(1, &w->texture);
  glBindTexture(GL_TEXTURE_2D, w->texture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, w->width, w->height, 0, GL_RGB, GL_UNSIGNED_BYTE, NULL);
  return AR_OK;
}

int ar_window_open(ar_window **out, const char *title, int width, int height) {
  *out = NULL;
  if (width < 1 || height < 1) return AR_EINVAL;
  glfwSetErrorCallback(on_glfw_error);
  if (!getenv("DISPLAY") && !getenv("WAYLAND_DISPLAY")) return AR_ENODEV; /* the caller says so, in one line */
  if (!glfwInit()) return AR_ENODEV;
  ar_window *w = calloc(1, sizeof *w);
  if (!w) return AR_ENOMEM;
  w->width = width, w->height = height;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, GLFW_TRUE);
  w->glfw = glfwCreateWindow(width, height, title, NULL, NULL);
  if (!w->glfw) {
    ar_window_close(w);
    return AR_ENODEV;
  }
  glfwSetWindowUserPointer(w->glfw, w);
  glfwSetCharCallback(w->glfw, on_char);
  glfwSetKeyCallback(w->glfw, on_key);
  glfwMakeContextCurrent(w->glfw);
  glfwSwapInterval(0);
  int rc = make_program(w);
  if (rc) {
    ar_window_close(w);
    return rc;
  }
  *out = w;
  return AR_OK;
}

/* The frame over the window, its aspect kept (bars where the window is wider or taller). */
static void draw(ar_window *w) {
  int fw, fh;
  glfwGetFramebufferSize(w->glfw, &fw, &fh);
  glViewport(0, 0, fw, fh);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  int vw = fw, vh = (int)((long)fw * w->height / w->width);
  if (vh > fh) vh = fh, vw = (int)((long)fh * w->width / w->height);
  glViewport((fw - vw) / 2, (fh - vh) / 2, vw, vh);
  glUseProgram(w->program);
  glBindVertexArray(w->vao);
  glBindTexture(GL_TEXTURE_2D, w->texture);
  glDrawArrays(GL_TRIANGLES, 0, 3);
}

bool ar_window_show(ar_window *w, const ar_image *rgb8, const char *title) {
  if (!w || !rgb8 || rgb8->format != AR_PIX_RGB8 || rgb8->width != w->width || rgb8->height != w->height) return false;
  glfwMakeContextCurrent(w->glfw);
  glBindTexture(GL_TEXTURE_2D, w->texture);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  for (int y = 0; y < rgb8->height; y++) /* row by row: any stride */
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, y, w->width, 1, GL_RGB, GL_UNSIGNED_BYTE, ar_image_at(rgb8, 0, y));
  draw(w);
  glfwSwapBuffers(w->glfw);
  if (title) glfwSetWindowTitle(w->glfw, title);
  glfwPollEvents();
  bool quit = glfwWindowShouldClose(w->glfw) || glfwGetKey(w->glfw, GLFW_KEY_ESCAPE) == GLFW_PRESS ||
              glfwGetKey(w->glfw, GLFW_KEY_Q) == GLFW_PRESS;
  return !quit;
}

void ar_window_wait_events(ar_window *w, double seconds) {
  (void)w;
  glfwWaitEventsTimeout(seconds);
}

bool ar_window_closed(ar_window *w) { return glfwWindowShouldClose(w->glfw); }

int ar_window_keys(ar_window *w, int *keys, int max) {
  int n = w->n_keys < max ? w->n_keys : max;
  memcpy(keys, w->keys, (size_t)n * sizeof *keys);
  memmove(w->keys, w->keys + n, (size_t)(w->n_keys - n) * sizeof *keys);
  w->n_keys -= n;
  return n;
}

void ar_window_size(ar_window *w, int *width, int *height) { glfwGetFramebufferSize(w->glfw, width, height); }

/* >>a context for another thread ------------------------------------------------------------------ */

void *ar_window_worker_context(ar_window *w) {
  (void)w;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
  const char *debug = getenv("ARLUX_GL_DEBUG"); /* the driver's full KHR_debug messages (render/gl_program.c) */
#ifdef NDEBUG
  glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, debug && debug[0] == '1' ? GLFW_TRUE : GLFW_FALSE);
#else
  (void)debug;
  glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, GLFW_TRUE);
#endif
  GLFWwindow *hidden = glfwCreateWindow(16, 16, "arlux pipeline", NULL, NULL);
  glfwWindowHint(GLFW_VISIBLE, GLFW_TRUE);
  glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, GLFW_FALSE);
  if (!hidden) ar_log(AR_LOG_ERROR, "window: no OpenGL 4.3 core context for the pipeline on this display");
  return hidden;
}

int ar_window_context_attach(void *context) {
  if (!context) return AR_ENODEV;
  glfwMakeContextCurrent(context);
  return AR_OK;
}

void ar_window_context_detach(void *context) {
  (void)context;
  glfwMakeContextCurrent(NULL);
}

void ar_window_context_destroy(void *context) {
  if (context) glfwDestroyWindow(context);
}

int ar_window_read(ar_window *w, ar_image *rgb8) {
  if (!w) return AR_EINVAL;
  if (!rgb8->data) {
    int rc = ar_image_alloc(rgb8, AR_PIX_RGB8, w->width, w->height);
    if (rc) return rc;
  }
  int fw, fh;
  glfwGetFramebufferSize(w->glfw, &fw, &fh);
  if (rgb8->format != AR_PIX_RGB8 || rgb8->width != w->width || rgb8->height != w->height || fw != w->width ||
      fh != w->height)
    return AR_EINVAL; /* read back at the frame's size only */
  glfwMakeContextCurrent(w->glfw);
  draw(w); /* the last frame again into the back buffer, read before any swap */
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  for (int y = 0; y < w->height; y++) /* GL's rows run bottom up */
    glReadPixels(0, w->height - 1 - y, w->width, 1, GL_RGB, GL_UNSIGNED_BYTE, ar_image_at(rgb8, 0, y));
  return glGetError() == GL_NO_ERROR ? AR_OK : AR_EIO;
}

void ar_window_close(ar_window *w) {
  if (!w) return;
  if (w->glfw) {
    glfwMakeContextCurrent(w->glfw);
    if (w->texture) glDeleteTextures(1, &w->texture);
    if (w->vao) glDeleteVertexArrays(1, &w->vao);
    if (w->program) glDeleteProgram(w->program);
    glfwDestroyWindow(w->glfw);
  }
  /* GLFW stays initialised until the process ends: glfwTerminate unloads Mesa's GL driver, whose
   * last allocations then have no owner left (LeakSanitizer reports them) */
  free(w);
}

#version 430 core
// A perspective map's depth, linear in the distance along the light's axis (the rasteriser's is not):
// the receivers compare in the same units as an orthographic map's. The slope-scaled offset the
// polygon offset gives the orthographic maps, here by hand (polygon offset leaves gl_FragDepth alone).
in float v_depth;
void main() { gl_FragDepth = clamp(v_depth + 1.5 * fwidth(v_depth) + 1e-6, 0.0, 1.0); }

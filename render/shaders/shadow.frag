#version 430 core
// Depth only: the rasteriser writes gl_FragCoord.z (slope-scaled polygon offset set by the caller).
void main() {}

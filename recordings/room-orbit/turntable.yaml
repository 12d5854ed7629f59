# The bundled session with a virtual bar on a turntable (docs/scene-file.md, objects[].spin): it turns
# at 60 degrees a second about the board's z axis through its placement point, and its occlusion of
# the table is redone each frame on the GPU (dynamic AO). `arlux replay recordings/room-orbit
# --scene recordings/room-orbit/turntable.yaml --video bar.mp4`
objects:
  - mesh: ../meshes/bar.obj
    transform: {translate: [0.2, 0.15, 0]}
    material: {diffuse: [0.7, 0.3, 0.25], specular: 0.1, exponent: 40}
    spin: {deg_per_s: 60}
table:
  extent: [-0.15, -0.2, 0.55, 0.45]
  material: {diffuse: [0.42, 0.3, 0.2], specular: 0.06, exponent: 30}   # truth/world.json's tabletop
phantoms:   # the real box (truth/world.json's box)
  - {min: [0.27, -0.075, 0], max: [0.33, -0.025, 0.08], material: {diffuse: [0.62, 0.55, 0.45]}}

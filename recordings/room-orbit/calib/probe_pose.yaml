%YAML:1.0
---
producer: arlux synth (the synthetic truth)
R_board_probe: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.3910968585349452e-01, -3.4269691012100711e-01,
       -2.5136143890124897e-02, 3.4088828692853668e-01,
       9.3835609285663191e-01, -5.7297633753617308e-02,
       4.3222375814829482e-02, 4.5240145803814261e-02,
       9.9804065820815702e-01 ]
t_board_probe: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 3.2000000000000001e-01, 8.9999999999999997e-02,
       2.9999999999999999e-02 ]
frames: 0.
avg_reprojection_error: 0.
spread_deg: 0.
spread_m: 0.
radiometric_scale: !!opencv-matrix
   rows: 1
   cols: 3
   dt: d
   data: [ 1., 1., 1. ]
radiometric_scale_spread: !!opencv-matrix
   rows: 1
   cols: 3
   dt: d
   data: [ 0., 0., 0. ]
radiometric_samples: 0.

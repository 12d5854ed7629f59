image_width: 640
image_height: 480
camera_name: arlux
camera_matrix:
  rows: 3
  cols: 3
  data: [610, 0, 321.30000000000001, 0, 612.5, 238.69999999999999, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.11, 0.059999999999999998, 0.00059999999999999995, -0.00040000000000000002, -0.01]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [610, 0, 321.30000000000001, 0, 0, 612.5, 238.69999999999999, 0, 0, 0, 1, 0]

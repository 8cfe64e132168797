image_width: 32
image_height: 24
camera_name: view_000
camera_matrix:
  rows: 3
  cols: 3
  data: [27.71281292110204, 0, 15.5, 0, 27.71281292110204, 11.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [27.71281292110204, 0, 15.5, 0, 0, 27.71281292110204, 11.5, 0, 0, 0, 1, 0]

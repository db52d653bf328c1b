%YAML:1.0
---
format_version: 1
calibration_date: "2026-12-18T10:00:00Z"
lscan_version: "0.1.0"
source: seed
image_width: 1280
image_height: 1024
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2.5e+03, 5.0e-03, 6.4e+02, 0., 2.5e+03, 5.1e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -8.0e-02, 1.2e-01, 5.0e-04, -3.0e-04, 0. ]
laser_plane: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 2.0e-02, 5.269e+00, 1.67335e+02 ]
laser_plane_normal: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -3.7291917036418615e-03, -9.8245555432444842e-01, 1.8645958518209307e-01 ]
laser_plane_distance_mm: 3.1201214686445546e+01
T_end_cam: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 141.9, 0., 1., 0., 75.8, 0., 0., 1., 51.6, 0., 0., 0., 1. ]
residuals:
   reprojection_px: 0.1
sigmas:
   fx: 0.5
warnings:
   - "few views"
format: lscan-sim-truth
views:
  -
     view: 0
   T_base_end: !!opencv-matrix
      rows: 4
      cols: 4
      dt: d
      data: [ 1., 0., 0., 400, 0., 1., 0., -100, 0., 0., 1., 600, 0., 0., 0., 1. ]
   T_base_target: !!opencv-matrix
      rows: 4
      cols: 4
      dt: d
      data: [ 1., 0., 0., 500, 0., 1., 0., 0, 0., 0., 1., 0, 0., 0., 0., 1. ]
  -
     view: 1
   T_base_end: !!opencv-matrix
      rows: 4
      cols: 4
      dt: d
      data: [ 1., 0., 0., 401, 0., 1., 0., -100, 0., 0., 1., 600, 0., 0., 0., 1. ]
   T_base_target: !!opencv-matrix
      rows: 4
      cols: 4
      dt: d
      data: [ 1., 0., 0., 500, 0., 1., 0., 0, 0., 0., 1., 0, 0., 0., 0., 1. ]

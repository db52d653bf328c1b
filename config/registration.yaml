# Pose measurement (`lscan pose --config`): the model's closest-point grid, the sampling of the
# CAD mesh, point-to-plane ICP and the global alignment by point pair features. Every key is
# optional; the values below are the built-in defaults (the option structs in registration/), so
# this file changes nothing until you edit it. An unknown key, a value of the wrong type or out of
# its range is an error naming the file, line, key and allowed range.
# `lscan config show --registration FILE` prints the effective configuration. Millimetres;
# degrees where the key says _deg. See docs/formats.md, "Configuration files".

model:                        # registration/registration_model.hpp
  band_mm: 20                 # (0, 1000] queries answered up to this distance from the model;
                              # at least icp.max_correspondence_mm
  fine_band_mm: 3             # (0, 1000] width of the fine grid around the surface, <= band_mm
  voxel_mm: 0                 # [0, 100] fine grid cell; 0: 1.5 x the median point spacing
  neighbours: 16              # [1, 64] k of the neighbour graph
  max_cells: 16777216         # [1024, 2^31] cells per grid at most (4 B each)

sampling:                     # registration/model_sampling.hpp: the model cloud from the mesh
  point_count: 50000          # [100, 5e7]
  seed: 1                     # [0, 2^53] same seed and mesh: same cloud

icp:                          # registration/icp.hpp; also the refinement of global_alignment
  max_iterations: 60          # [1, 100000]
  max_correspondence_mm: 15   # (0, 1000] gate of the first iteration, <= model.band_mm
  min_correspondence_mm: 1    # (0, 1000] floor of the shrinking gate, <= max_correspondence_mm
  kernel: tukey               # none, huber or tukey (robust weights)
  kernel_scale_mm: 1          # (0, 1000] Huber threshold / Tukey width at the gate's floor
  coarse_point_count: 15000   # [0, 1e8] scan points of the coarse iterations; 0: all
  translation_tolerance_mm: 0.0001       # (0, 10] converged when a step moves less than both
  rotation_tolerance_deg: 5.729577951308232e-05  # (0, 10] (1e-6 rad)
  inlier_distance_mm: 2       # (0, 1000] a scan point within this of the model is an inlier
  region_margin_mm: 0         # [0, 1000] the model's bounding region: its box grown by this
                              # (0: 5 % of its diagonal); the scan points in it count
  min_fitness: 0.75           # [0, 1] acceptance: inliers / scan points in the region
  min_condition_ratio: 0.001  # [0, 1] acceptance: conditioning of the geometry
  min_weak_share: 0.002       # [0, 1] acceptance: the weakest direction must be held as strongly
                              # as this share of the points lying square to it would hold it
  max_inlier_rmse_mm: 1       # (0, 1000] acceptance: point-to-plane RMS of the inliers
  execution: parallel         # parallel (TBB) or serial (the reference)

global_alignment:             # registration/global_alignment.hpp
  voxel_mm: 0                 # [0, 1000] sampling of both clouds; 0: 5 % of the model's diagonal
  angle_bins: 30              # [4, 360] bins over 2 pi of the feature angles
  reference_stride: 5         # [1, 100000] every n-th downsampled scan point is a reference
  normal_radius_mm: 0         # [0, 1000] scan normal radius; 0: 2 x voxel_mm
  hypotheses_refined: 8       # [1, 10000] strongest pose clusters screened by ICP
  min_fitness_margin: 0.02    # [0, 1] a distinct pose this close to the best: ambiguous
  min_fitness: 0.9            # [0, 1] a pose found with no guess must put this share of the
                              # scan points in the model's bounding region on the model
                              # (stricter than icp.min_fitness: another object of similar size
                              # reaches 0.8)
  min_coverage: 0.9           # [0, 1] ... and cover this share of the model's surface the sensor
                              # should have seen at the pose (registration/view_coverage.hpp)
  min_seen_share: 0.3         # [0, 1] ... and have had this share of its visible side in view:
                              # less is "too little of the part seen"
  coverage_cell_mm: 0         # [0, 1000] cell of the coverage test; 0: icp.inlier_distance_mm

support:                      # apps/pose_measurement.hpp: the plane the part stands on, removed
  enabled: true               # false: the cloud holds the part (and clutter) only
  plane: auto                 # auto: found in every cloud (the plane below the part, seen on any
                              # side); given: normal_x/y/z and offset_mm (n . p = offset, base
                              # frame, mm; any scale, either sign), the cell's set-up
  normal_x: 0                 # [-1e6, 1e6]
  normal_y: 0                 # [-1e6, 1e6]
  normal_z: 1                 # [-1e6, 1e6]
  offset_mm: 0                # [-1e9, 1e9]
  inlier_mm: 0.5              # (0, 1000] RANSAC inlier distance
  keep_above_mm: 1.5          # [0, 1000] points closer to the plane than this (or below) go
  min_share: 0.05             # (0, 1] a support holds this share of the points at least
  min_margin_mm: 5            # [0, 1e6] and reaches this far past the other points' footprint
  min_sides: 1                # [0, 4] on this many of its 4 sides
  min_above_share: 0.9        # [0, 1] with this share of the other points on the sensor's side
  max_planes: 3               # [1, 20] planes tried (the farthest support candidate wins)
  sample_points: 4000         # [100, 1e7] RANSAC on a subset of this size

covariance:                   # registration/pose_covariance.hpp: the robot's reported-pose error
                              # in every measured pose's covariance (docs/conventions.md)
  robot_drift_mm: 0.05        # [0, 100] 1-sigma per base axis of the slowly varying error
  robot_drift_deg: 0.005      # [0, 10] the same for the rotation about the flange
  robot_drift_period_s: 0     # [0, 1e6] correlation cos(2 pi dt / period); 0: common to a sweep
  robot_jitter_mm: 0          # [0, 100] 1-sigma per axis, independent between frames
  robot_jitter_deg: 0         # [0, 10]
symmetry:                     # registration/model_symmetry.hpp: a part with a symmetry (a
                              # cylinder, a plain block) has a family of equally good poses
  source: auto                # auto: detected from the model; the pose is reported up to it
                              # (lscan pose --json: symmetry, free_axis_base); none: ignored

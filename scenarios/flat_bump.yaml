# flat_bump: a user's mistake above a flat surface (paper §V, Fig. 6): the operator traces a
# line across the 300 x 200 mm plate and, mid-way, lifts the pen 5 mm off it over 40 mm. There
# is no edge to register to (the path runs over the scanned face), and the surface fusion takes
# the bump back onto it.
name: flat_bump
description: IA20 cell; a line across the plate with a 5 mm bump off the surface mid-way
seed: 42

cell:
  model: ../models/cell.xml
  workpiece: ../models/workpieces/plate_300x200.xml
  task: surface_line
  work_pose:              # the work-object platform on the table
    xyz_mm: [650, 0, 300]
    rpy_deg: [0, 0, 0]

devices:
  tracker:
    driver: sim
    rate_hz: 120
  camera:
    driver: sim
    width: 640
    height: 480
    fx: 580
    fy: 580
  robot:
    driver: sim
    kinematic_errors:
      link_sigma_mm: 0.5
      joint_zero_sigma_deg: 0.05
    e_joint_deg: 0

operator:
  speed_mm_s: 40
  lateral_rms_mm: 0.8
  mistake_mm: 5           # the pen rises 5 mm off the plate ...
  mistake_length_mm: 40   # ... over 40 mm of the line ...
  mistake_at: 0.5         # ... half way along it

pipeline:
  frames:
    symmetric_tool: true  # the contact tool is round: x need not turn with the path

calibration:
  robot:
    poses: 20
  test_offset_mm: 10

expect:
  # Where across the plate the line runs only the hand says: a face has no edge to register
  # to. The best line through the hand's stroke (an Ornstein-Uhlenbeck error of 0.8 mm RMS with
  # a 0.7 s correlation time at 40 mm/s, REFERENCE.md section 4, over the 205 mm line) lies up
  # to 1.57 mm, on average 0.80 mm, off the true line in 95 % of strokes; the robot's corrected
  # run adds its share. What the scan decides, the height off the face, keeps the bounds of
  # the edge tasks.
  reconstructed_max_mm: 1.5
  executed_corrected_max_mm: 2.0
  executed_corrected_mean_mm: 0.9
  executed_corrected_normal_max_mm: 1.0
  executed_corrected_normal_mean_mm: 0.4
  orientation_mean_deg: 2.0

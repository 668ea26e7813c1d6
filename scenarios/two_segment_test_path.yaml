# two_segment_test_path: thesis §8.1, Fig. 8.1: a synthetic test path of two straight segments
# (590 mm together) with translations in all three directions and turns about two axes, given
# to the robot instead of taught. The robot executes it, the tracker records the TCP, the local
# calibration improvement (§7.2) corrects it, and a second execution is compared with the
# desired path: this exercises execution and local correction alone (no teach, no scan).
name: two_segment_test_path
description: IA20 cell; the thesis's two-segment accuracy test path, executed and corrected
seed: 42

cell:
  model: ../models/cell.xml
  workpiece: ../models/workpieces/plate_300x200.xml
  task: top_front_edge      # the workpiece's curve for `check`; the truth here is the path
  work_pose:
    xyz_mm: [650, 0, 300]
    rpy_deg: [0, 0, 0]

devices:
  tracker:
    driver: sim
    rate_hz: 120
  camera:
    driver: sim
  robot:
    driver: sim
    kinematic_errors:
      link_sigma_mm: 0.5
      joint_zero_sigma_deg: 0.05
    e_joint_deg: 0

calibration:
  robot:
    poses: 20
  test_offset_mm: 0         # the test run is the path itself (§8.1)
  given_path:               # TCP waypoints in the work body's frame, tool pointing down
    spacing_mm: 2
    waypoints:
      - {xyz_mm: [-200, -100, 120], rpy_deg: [180, 0, 0]}
      - {xyz_mm: [100, -20, 220], rpy_deg: [170, 15, 0]}    # 326 mm, turned about x and y
      - {xyz_mm: [180, 220, 150], rpy_deg: [180, 0, 0]}     # 263 mm: 589 mm in all

expect:                     # thesis §8.1: about 1.1 mm max, 0.4 mm mean after correction
  executed_corrected_max_mm: 1.0
  executed_corrected_mean_mm: 0.4

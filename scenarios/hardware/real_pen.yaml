# Operator training with the real pen and no robot time: a person traces the real workpiece in
# front of OptiTrack Motive (NatNet); the robot, its tool and scanner, and the Kinect are the
# twin's. The twin's workpiece is placed where Motive sees the real one (rigid body `work`), so
# Motive's ground plane must put the real work where the twin's robot reaches it (the cell's
# platform: about 650 mm in front of the robot's base). Scored against the twin's truth:
#   tracetwin score scenarios/hardware/real_pen.yaml --json
#   tracetwin ui scenarios/hardware/real_pen.yaml --train --trainee NAME
# Each attempt starts two takes in Motive (the pen's pivot calibration, then the tracing): stop
# each in Motive when done. To rehearse without Motive: `tracetwin serve natnet
# scenarios/default.yaml` streams the twin's own operator (tests/real_pen.sh).
name: real_pen
description: a person's pen and workpiece from OptiTrack (NatNet); robot, scanner and Kinect simulated
seed: 42

cell:                     # the twin: the workpiece the person traces, and where its task lies
  model: ../../models/cell.xml
  workpiece: ../../models/workpieces/box_250x120.xml
  task: top_front_edge
  work_pose:              # where the twin's work starts; it then follows the tracked one
    xyz_mm: [650, 0, 300]
    rpy_deg: [0, 0, 0]

devices:
  tracker:
    driver: mixed
    twin:                 # the twin's tracker: it sees the simulated robot's tool and scanner
      rate_hz: 120
    real:                 # the person's pen and the work, from Motive
      driver: natnet
      server: 127.0.0.1   # the Motive PC
      local: 127.0.0.1    # this machine's address on that network
      rate_hz: 120        # Motive's frame rate: the twin's must match
      timeout_s: 5
      bodies:
        - {name: pen, asset: pen}
        - {name: work, asset: work}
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
  test_offset_mm: 10

expect:
  reconstructed_max_mm: 1.5
  executed_corrected_max_mm: 1.0
  executed_corrected_mean_mm: 0.4
  orientation_mean_deg: 2.0

# A real cell: OptiTrack Motive (NatNet), a Kinect v1 (libfreenect) and a Motoman IA20 on its
# controller running MotoROS. The same pipeline as the twin's scenarios; only the drivers
# differ. No `cell:` section: nothing on a real cell knows the ground truth, so the report
# holds what the pipeline measures itself (self-consistency, registration, calibration).
#
# Bringing a cell up, in order (each step is one command; addresses below are examples):
#   1. tracetwin check scenarios/hardware/real_cell.yaml       the config, without devices
#   2. tracetwin probe tracker scenarios/hardware/real_cell.yaml --seconds 5
#        Motive must stream (Edit > Settings > Streaming: broadcast on, unicast unless
#        `multicast: true` below, rigid bodies named as in `bodies:`); expect ~120 Hz and a
#        valid fraction near 1 for every body in view.
#   3. tracetwin probe camera scenarios/hardware/real_cell.yaml
#        the Kinect on USB (udev rules from libfreenect for non-root access); expect a
#        valid fraction over 0.5 and the median depth of what it looks at.
#   4. tracetwin probe robot scenarios/hardware/real_cell.yaml
#        MotoROS running (INIT_ROS job, remote mode, servo power available); prints joints.
#   5. tracetwin calibrate robot scenarios/hardware/real_cell.yaml --out calibration/robot.yaml
#        moves the robot through 20 poses around where it stands: clear the cell first.
#   6. tracetwin run scenarios/hardware/real_cell.yaml --record rec/first
#        the operator traces the path while Motive records (the run starts the take; stop it
#        in Motive when the path is traced). The recording reruns offline:
#        tracetwin run --replay rec/first
# To rehearse all of this without a cell: scenarios/hardware/loopback.yaml.
name: real_cell
description: IA20 cell, OptiTrack over NatNet, Kinect v1 through libfreenect, MotoROS
seed: 1                   # seeds only the choice of calibration poses here

devices:
  tracker:
    driver: natnet
    server: 192.168.1.10  # the Motive PC
    local: 192.168.1.20   # this machine's address on that network
    multicast: false      # Motive's transmission type; multicast uses 239.255.42.99:1511
    request_version: "4.1"
    rate_hz: 120          # Motive's camera frame rate (thesis §2.1: Flex 13 at 120 FPS)
    timeout_s: 2
    left_handed: false    # true for the old Tracking Tools' left-handed stream (thesis §4.1)
    bodies:               # the pipeline's name → the rigid body's name in Motive
      - {name: pen, asset: pen}
      - {name: tool, asset: tool}
      - {name: scanner, asset: kinect}
      - {name: work, asset: work_platform}
  camera:
    driver: freenect
    index: 0
    fx: 580               # REFERENCE.md §2; calibrate your Kinect for better (585-594 px)
    fy: 580
    cx: 319.5
    cy: 239.5
    baseline_mm: 75
    doff: 1090
  robot:
    driver: motoros
    host: 192.168.1.31    # the DX100/DX200/YRC1000 controller
    motion_port: 50240
    state_port: 50241
    timeout_s: 5
    point_period_ms: 40   # streamed trajectory points of a planned move
    e_joint_deg: 0        # E held by the IK (the controller API's 6 of 7 joints, §2.3)

pipeline:
  resample_mm: 1.5

calibration:
  pen:
    body: pen
    tip_mm: [0, 0, -150]  # the pen tip in the pen's rigid-body frame: pivot-calibrate it
                          # (Motive's pivot tool; `tracetwin calibrate pen` is the twin's)
  tool:
    body: tool
    body_tcp_xyz_mm: [0, 0, 200]    # the TCP in the tool's rigid-body frame, calibrated (the
                                    # robot's 4-point TCP method, or pivot it in a cone); left
                                    # out, the run asks the operator to (stage tool calibration)
    flange_tcp_xyz_mm: [0, 0, 200]  # the TCP in the flange frame (the tool's drawing)
  robot:
    poses: 20             # robot-tracker calibration as the run's first stage; after step 5
    # file: calibration/robot.yaml    # use the calibrated file instead (no poses then)
  scanner:
    body: scanner
    body_scanner_xyz_mm: [37.5, 0, 21]  # the Kinect mount's CAD value: the starting guess of
                                        # the run's hand-eye stage (scanner calibration)
    # file: calibration/scanner.yaml    # or `tracetwin calibrate scanner` once, used as it is
  work_body: work
  test_offset_mm: 10      # the test run 10 mm off the surface (thesis §8.1)

expect:
  self_consistency_corrected_max_mm: 1.0   # thesis §8.1/§10: about 1 mm

# The three real drivers against the twin's emulators on this machine: what `real_cell.yaml`
# does on a real cell, with the cell replaced by
#   tracetwin serve cell scenarios/default.yaml --speed 8        (NatNet + MotoROS)
#   tracetwin dump fakenect scenarios/default.yaml DIR            (the Kinect, as a recording)
# and this run started with LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect FAKENECT_PATH=DIR.
# tests/e2e_loopback.sh does exactly that and compares the self-consistency figures with the
# pure simulation run of default.yaml. No `cell:`: nothing here knows the ground truth.
name: loopback
description: natnet + freenect (fakenect) + motoros drivers against the twin's emulators
seed: 42                  # the same as default.yaml: the same calibration poses

devices:
  tracker:
    driver: natnet
    server: 127.0.0.1
    local: 127.0.0.1
    rate_hz: 120
    timeout_s: 5
  camera:
    driver: freenect      # fakenect replays the frames the twin captured
    fx: 580
    fy: 580
  robot:
    driver: motoros
    host: 127.0.0.1
    e_joint_deg: 0

pipeline:
  resample_mm: 1.5

calibration:
  tool:                   # no one at an emulated cell jogs the tool's tip into the cone: the
    body_tcp_xyz_mm: [0, 0, 200]  # drawing's TCP (self-consistency does not depend on it)
  robot:
    poses: 20
  test_offset_mm: 10

expect:                   # what a run without ground truth can check: itself
  self_consistency_corrected_max_mm: 2.0
  self_consistency_corrected_mean_mm: 0.8

# A real cell whose motion-capture server does not answer (nothing listens on the discard
# port): every run of it ends in a named error, quickly.
name: unreachable_cell
description: natnet + freenect + motoros drivers, no server behind them
devices:
  tracker:
    driver: natnet
    server: 127.0.0.1
    local: 127.0.0.1
    command_port: 9
    data_port: 10
    timeout_s: 0.5
  camera:
    driver: freenect
    fx: 580
    fy: 580
  robot:
    driver: motoros
    host: 127.0.0.1
    timeout_s: 0.5
    e_joint_deg: 0
calibration:
  tool:
    body_tcp_xyz_mm: [0, 0, 200]
expect:
  self_consistency_corrected_max_mm: 2.0

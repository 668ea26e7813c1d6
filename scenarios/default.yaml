# The default scenario: the IA20 cell with the 250 x 120 mm box (thesis Fig. 6.17a).
name: default
description: IA20 cell, simulated tracker, Kinect and robot
seed: 42

cell:
  model: ../models/cell.xml

devices:
  tracker:
    driver: sim
    rate_hz: 120          # thesis §2.1: Flex 13 at 120 FPS
  camera:
    driver: sim           # Kinect v1 defaults, REFERENCE.md §2
    width: 640
    height: 480
    fx: 580
    fy: 580
  robot:
    driver: sim

pipeline:
  resample_mm: 1.5        # thesis §6.2, Fig. 6.2

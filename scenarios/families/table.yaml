# A family of tasks across the table: every workpiece in models/, placed anywhere the default
# platform pose (650, 0 mm) moves to within the table's reachable middle and turned any way,
# demonstrated by hands of different pace and steadiness. `tracetwin generate` draws the files;
# `tracetwin sweep` runs them (scenarios/sweeps/family.yaml).
family: table
base: ../default.yaml        # the cell, devices, calibrations and accuracy bounds
count: 40
seed: 1
dx_mm: [-100, 100]           # the platform's origin along the robot's x (0.55-0.75 m out)
dy_mm: [-150, 150]           # and across (the table's middle 0.3 m)
yaw_deg: [0, 360]            # any turn about the table's normal
reach_margin_deg: 5          # placed where the arm reaches the task (a joint 5 deg inside its limits)
scan_reach: true             # and holds a scanner pose that sees the face beyond the task's edge
workpieces:
  - file: ../../models/workpieces/box_250x120.xml
    tasks: [top_front_edge, top_corner]
    size_pct: [80, 120]
  - file: ../../models/workpieces/cube_100.xml
    tasks: [top_corner]
  - file: ../../models/workpieces/cylinder_150.xml
    tasks: [top_arc]
    size_pct: [80, 120]
  - file: ../../models/workpieces/wedge_200x120.xml
    tasks: [top_front_edge, top_corner]
  - file: ../../models/workpieces/l_part_200x160.xml
    tasks: [top_front_edge, inner_corner]
  - file: ../../models/workpieces/freeform_wave.xml
    tasks: [front_top_edge]
operator:                    # within REFERENCE.md section 4: 20-80 mm/s, lateral RMS 0.5-1.5 mm
  speed_mm_s: [30, 50]
  lateral_rms_mm: [0.5, 1.0]

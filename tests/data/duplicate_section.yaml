name: duplicate_section
seed: 7
cell:
  model: ../../models/cell.xml
  workpiece: ../../models/workpieces/box_250x120.xml
devices:
  tracker:
    driver: sim
  camera:
    driver: sim
  robot:
    driver: sim
pipeline:
  resample_mm: 2.0
pipeline:
  resample_mm: -5

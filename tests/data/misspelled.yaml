name: misspelled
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
  resampel_mm: 1.5

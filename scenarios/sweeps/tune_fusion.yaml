# The surface fusion's weight and radius tuned against ground truth with NLopt (Sbplx), over a
# straight edge, a corner and an arc at two seeds, checked on two seeds it does not see:
#   tracetwin tune scenarios/sweeps/tune_fusion.yaml --jobs 2
# (each evaluation is 6 fresh runs; over recordings instead, give replays: [DIR, ...] and
# check_replays, and minimise reconstructed_max_mm: compute only, no simulation).
name: tune_fusion
scenarios: [../default.yaml, ../cube_corner.yaml, ../cylinder_arc.yaml]
seeds: [1, 2]
tune:
  parameters:
    pipeline.fusion.alpha: [0, 1]
    pipeline.fusion.radius_mm: [8, 30]
  metric: executed_corrected_max_mm
  percentile: 90
  miss_penalty: 1.0
  max_evaluations: 12
  check_seeds: [3, 4]

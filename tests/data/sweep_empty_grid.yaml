scenarios: [../../scenarios/two_segment_test_path.yaml]
seeds: [1]
grid:
  pipeline.fusion.alpha: []

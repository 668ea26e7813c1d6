scenarios: [../../scenarios/two_segment_test_path.yaml]
seeds: [1]
sets:
  - {pipeline.fusion.alpha: 0.5}
  - {pipeline.fusion.alfa: 0.5}

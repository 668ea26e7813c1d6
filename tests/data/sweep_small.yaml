# A small sweep for the tests: a twin scenario that runs in seconds and a cell that cannot be
# reached (every run an error row), two seeds, two fusion weights.
name: small
scenarios: [../../scenarios/two_segment_test_path.yaml, unreachable_cell.yaml]
seeds: [1, 2]
grid:
  pipeline.fusion.alpha: [0.3, 0.7]

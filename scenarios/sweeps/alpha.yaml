# The paper's Fig. 8 study, on the twin: the surface fusion's weight α between the hand's
# path (α = 1: the path alone, smoothed) and the scanned surface (α = 0: the scan alone),
# over a straight edge, a corner, an arc and a bump on a face, three seeds each.
#   tracetwin sweep scenarios/sweeps/alpha.yaml --jobs 2
#   sqlite3 out/sweeps/alpha.sqlite "SELECT json_extract(parameters, '$.\"pipeline.fusion.alpha\"') AS alpha,
#     round(avg(reconstructed_max_mm), 3) FROM runs GROUP BY alpha"
name: alpha
scenarios: [../default.yaml, ../cube_corner.yaml, ../cylinder_arc.yaml, ../flat_bump.yaml]
seed_range: [1, 3]
grid:
  pipeline.fusion.alpha: [0, 0.25, 0.5, 0.75, 1]

# The scenario library (the folder above: its .yaml files) at the seed each is written at, with
# the defaults: the README's figures table.
#   tracetwin sweep scenarios/sweeps/library.yaml --jobs 2
#   sqlite3 -header -column out/sweeps/library.sqlite "SELECT scenario_name,
#     round(json_extract(metrics, '$.demonstrated.max_mm'), 2) AS demo_max,
#     round(reconstructed_max_mm, 2) AS rec_max,
#     round(executed_initial_max_mm, 2) AS init_max,
#     round(executed_corrected_max_mm, 2) AS corr_max,
#     round(executed_corrected_mean_mm, 2) AS corr_mean,
#     round(orientation_mean_deg, 2) AS ori_mean, pass FROM runs ORDER BY 1"
name: library
scenarios: [..]
seeds: [42]

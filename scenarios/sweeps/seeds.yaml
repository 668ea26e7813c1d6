# Every scenario of the library (the folder above: its .yaml files) at seeds 1-10 with the
# defaults: how often a run stays within its scenario's bounds away from the seed it was
# written at.
#   tracetwin sweep scenarios/sweeps/seeds.yaml --jobs 2
#   sqlite3 out/sweeps/seeds.sqlite "SELECT scenario_name, sum(pass), count(*) FROM runs GROUP BY 1"
name: seeds
scenarios: [..]
seed_range: [1, 10]

# The generated family of tasks across the table (scenarios/families/table.yaml), each at the
# seed its file gives: how often the pipeline meets the bounds on parts, placements and hands
# it was not written for (the README's family line).
#   tracetwin generate scenarios/families/table.yaml --out out/families/table
#   tracetwin sweep scenarios/sweeps/family.yaml --jobs 2
#   sqlite3 -header -column out/sweeps/family.sqlite "SELECT sum(pass) AS within_bounds,
#     count(*) AS runs FROM runs"
name: family
scenarios: [../../out/families/table]
own_seeds: true             # each file at the seed generate gave it

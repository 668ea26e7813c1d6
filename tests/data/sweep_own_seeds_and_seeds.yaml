# own_seeds beside seeds: each scenario at its own seed or at the listed ones, not both.
name: own_seeds_and_seeds
scenarios: [../../scenarios/default.yaml]
seeds: [1]
own_seeds: true

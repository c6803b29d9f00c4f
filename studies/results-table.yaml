# The results table of `blend figures` (docs/figures.md) as a study: its 96
# rows (3 methods x 4 patches x 4 bases x 2 splits), one job each, in the
# table's order. results.csv equals figs/table_results/results.csv of
# `blend figures --out figs` byte for byte.
#   snakemake --cores 2 -s experiments/workflow/Snakefile --configfile studies/results-table.yaml
study: results-table
patches:
  - {name: bumps, scene: bumps}
  - {name: scratches, scene: scratches}
  - {name: cages, scene: cages}
  - {name: noise, scene: noise}
bases:
  - {name: plane, scene: plane}
  - {name: cylinder, scene: cylinder}
  - {name: blade, scene: blade}
  - {name: fandisk, scene: fandisk}
methods: [arap, biharmonic, lattice]
options:
  segment.split: [whole, paper]
metrics: [tilt_change_max_deg, shape_rms, rigid_residual_max, height_error_max]

# Real-data robustness: relief disks cut from the detail sources, placed over
# the real bases and a generated blade at 10 seeded random vertices each,
# transferred with the defaults and no references (docs/sweep.md's placement
# sweep as a study). Meshes come from data_root: $BLEND_DATA, else
# ../shared/data next to the checkout. It tracks the success rate
# (plots/success.png) and the timings (timings.csv, plots/timings.png: the
# seconds per stage, per base). The metrics are those a transfer report
# measures on these disks: their reliefs have no upright axis, so the tilt
# columns are empty (docs/metrics.md, has_axis), and the distance to the
# base is at round-off.
#   snakemake --cores 2 -s experiments/workflow/Snakefile --configfile studies/robustness.yaml
study: robustness
patches:
  - name: beast
    disk: {file: beast.obj, center: relief, radius: 0.08}
  - name: ogre
    disk: {file: ogre.obj, center: relief, radius: 0.08}
    repair: true
bases:
  - {name: cheburashka, file: cheburashka.obj}
  - {name: homer, file: homer.obj}
  - {name: decimated-knight, file: decimated-knight.off}
  - {name: fandisk, file: fandisk.obj}
  - {name: bumpy-cube, file: bumpy-cube.obj}
  - name: blade
    generate: {kind: blade}
placements:
  - name: random
    random: {positions: 10, seed: 1, size: 0.2, lift: 0.02}
methods: [arap]
metrics: [shape_rms, rigid_residual_max, area_ratio_p05, flipped_faces]

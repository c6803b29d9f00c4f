# A tiny study for the workflow tests (tests/workflow/test_workflow.py):
# 2 patches x 1 base x 2 methods x 2 thresholds = 8 cases, one patch too
# large for the base, so that its cases fail (CannotFit, exit 4).
study: tiny
patches:
  - name: bump
    generate: {kind: bump, resolution: 17, count: 1, size: 0.5}
  - name: too-large
    generate: {kind: bump, resolution: 17, count: 1, size: 1.0}
bases:
  - name: plane
    generate: {kind: plane, resolution: 21}
methods: [arap, biharmonic]
options:
  segment.threshold: [0.3, 0.4]
metrics: [tilt_change_max_deg, shape_rms]

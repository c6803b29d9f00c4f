# A tiny study for the workflow tests (tests/workflow/test_workflow.py):
# 3 patches x 1 base x 2 methods x 2 thresholds = 12 cases. One patch is too
# large for the base, so that its cases fail (CannotFit, exit 4); one is too
# large for its own curved support, so that making it fails (exit 3) and its
# cases are rows of a failed input.
study: tiny
patches:
  - name: bump
    generate: {kind: bump, resolution: 17, count: 1, size: 0.5}
  - name: too-large
    generate: {kind: bump, resolution: 17, count: 1, size: 1.5}
  - name: too-curved
    generate: {kind: bump, resolution: 17, count: 1, size: 0.5, support: sphere, support_radius: 0.1}
bases:
  - name: plane
    generate: {kind: plane, resolution: 21}
methods: [arap, biharmonic]
options:
  segment.threshold: [0.3, 0.4]
metrics: [tilt_change_max_deg, shape_rms]

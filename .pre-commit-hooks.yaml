# pre-commit hook of taskc: validate spec files before they are committed.
# Use from another repository's .pre-commit-config.yaml (see docs/validate-in-ci.md):
#
#   - repo: https://github.com/<org>/taskc
#     rev: v0.1.0
#     hooks:
#       - id: taskc-validate
#         files: ^specs/.*\.ya?ml$   # where your specs are
- id: taskc-validate
  name: taskc validate
  description: Check taskc spec files (YAML syntax, keys and types, URDF links and joints, names, geometry).
  entry: taskc validate
  language: python
  types: [yaml]
  files: (^|/)specs/.+\.ya?ml$

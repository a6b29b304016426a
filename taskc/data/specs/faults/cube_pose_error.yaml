# yaml-language-server: $schema=../../schemas/taskc-faults.schema.json
# The cube of panda_pick_place.yaml lies 1.5 cm (along x) and 10 deg (about z) away from where
# the spec says: `taskc run BUNDLE --sim --faults specs/faults/cube_pose_error.yaml`.
version: 1
faults:
  - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], rotation_deg: [0.0, 0.0, 10.0]}

# yaml-language-server: $schema=../../schemas/taskc-faults.schema.json
# The Panda of panda_pick_place.yaml is miscalibrated: each revolute joint is 0.015-0.02 rad from
# where its encoder says (the campaigns' largest calibration error), about 1.5 cm at the gripper:
# `taskc run BUNDLE --sim --faults specs/faults/joint_offsets.yaml`.
version: 1
faults:
  - {type: joint_offset, joint: panda_joint1, offset_rad: 0.02}
  - {type: joint_offset, joint: panda_joint2, offset_rad: -0.02}
  - {type: joint_offset, joint: panda_joint3, offset_rad: 0.015}
  - {type: joint_offset, joint: panda_joint4, offset_rad: 0.02}
  - {type: joint_offset, joint: panda_joint5, offset_rad: -0.015}
  - {type: joint_offset, joint: panda_joint6, offset_rad: 0.02}
  - {type: joint_offset, joint: panda_joint7, offset_rad: -0.02}

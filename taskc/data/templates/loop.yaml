# yaml-language-server: $schema=../schemas/taskc-template.schema.json
#
# Built-in controller template for loop transitions (paper IV-B, Fig. 6).
version: 1
kind: loop
description: "Motion inside one state (transit, transfer); with an object held by two grippers, one gripper's pose in the other is held."
tasks:
  # Level 1: system tasks (PlaCo hard constraints).
  - {type: fixed_base, level: 1, priority: hard}
  - {type: joint_limits, level: 1, priority: hard}
  - {type: velocity_limits, level: 1, priority: hard}
  # Level 2, only when an object is held by two grippers: relative pose of one gripper in the
  # other, by vision when possible, else by encoders with the reference frozen at segment start.
  - type: relative_pose
    relation: gripper_in_gripper
    requires: double_grasp
    level: 2
    priority: scaled
    gain: 20.0
    vision: {use: true, min_visible_fraction: 1.0, min_tag_pixels: 15}
    fallback: {measure: kinematics, reference: frozen_at_start}
  # Level 3: posture task tracking the planned joint trajectory, T*(t) = T(Gamma(t)) (eq. 5).
  - {type: posture, level: 3, priority: soft, weight: 1.0e-3, gain: 50.0}
gripper: {at_start: keep, at_end: keep}

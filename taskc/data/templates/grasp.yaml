# yaml-language-server: $schema=../schemas/taskc-template.schema.json
#
# Built-in controller template for grasp transitions (paper IV-B, Fig. 6).
version: 1
kind: grasp
description: "Approach the handle from pregrasp; the object's pose in the gripper is servoed (eq. 7) when the camera sees its tag."
tasks:
  # Level 1: system tasks (PlaCo hard constraints).
  - {type: fixed_base, level: 1, priority: hard}
  - {type: joint_limits, level: 1, priority: hard}
  - {type: velocity_limits, level: 1, priority: hard}
  # Level 2: relative pose of the object in the gripper; visual servoing when both carry visual
  # features and the tag is predicted visible, else encoders + estimated object pose.
  - type: relative_pose
    relation: object_in_gripper
    level: 2
    priority: scaled
    gain: 20.0
    # No visual servoing on a change of hands (an object another gripper of the same robot holds):
    # the kinematic fallback there, as in the paper's box flip (Fig. 8).
    vision: {use: true, min_visible_fraction: 1.0, min_tag_pixels: 15, hand_change: false}
    fallback: {measure: kinematics, reference: plan}
  # Level 3: posture task tracking the planned joint trajectory, T*(t) = T(Gamma(t)) (eq. 5).
  - {type: posture, level: 3, priority: soft, weight: 1.0e-3, gain: 50.0}
gripper: {at_start: open, at_end: close}

# yaml-language-server: $schema=../schemas/taskc-template.schema.json
#
# Built-in controller template for other transitions (paper IV-B, Fig. 6).
version: 1
kind: other
description: "Any other transition: no transition-specific task (paper IV-B g)."
tasks:
  # Level 1: system tasks (PlaCo hard constraints).
  - {type: fixed_base, level: 1, priority: hard}
  - {type: joint_limits, level: 1, priority: hard}
  - {type: velocity_limits, level: 1, priority: hard}
  # Level 2: none.
  # Level 3: posture task tracking the planned joint trajectory, T*(t) = T(Gamma(t)) (eq. 5).
  - {type: posture, level: 3, priority: soft, weight: 1.0e-3, gain: 50.0}
gripper: {at_start: keep, at_end: keep}

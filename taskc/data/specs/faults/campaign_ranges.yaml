# yaml-language-server: $schema=../../schemas/taskc-fault-ranges.schema.json
# The default ranges of `taskc campaign` (the paper-experiment issue's): each [low, high] bounds a
# magnitude; directions and signs are drawn (docs/runtime.md, "Campaigns").
version: 1
ranges:
  object_pose_error: {offset_m: [0, 0.02], rotation_deg: [0, 15]}   # in the table plane, about world z
  slip: {offset_m: [0, 0.015], rotation_deg: [0, 10]}               # along gripper x, about gripper y
  joint_offset: {offset_rad: [0, 0.02]}                            # every revolute joint
  vision_noise: {position_m: [0, 0.002], angle_deg: [0, 1]}         # standard deviations
  vision_latency: {latency_s: [0, 0.1]}
  vision_dropout: {probability: [0, 0.3]}

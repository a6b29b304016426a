# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# A mobile manipulator: a Panda on a planar base (x, y, yaw: `base: planar`) carries a cube
# 2 m along a long side table, farther than its arm reaches from any one place, so the base
# must drive. The base is planned like the arm's joints: sampled within base_bounds (default
# base_pose +- 2 m) and any yaw, interpolated and timed on Pinocchio's planar Lie group.
# World frame = the base's start on the floor; SI units, quaternions [x, y, z, w].
version: 1
name: mobile_panda
description: A Panda on a planar base moves a 5 cm cube from x = -1 to x = +1 along a side table.

robots:
  - name: panda
    urdf: pybullet_data:franka_panda/panda.urdf
    base: planar
    base_pose: {position: [0, 0, 0]}
    locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
    grippers:
      - name: gripper
        link: panda_hand
        pose: {position: [0, 0, 0.105]}
        clearance: 0.05
        bodies: [panda_hand, panda_leftfinger, panda_rightfinger]
        joints:
          - {joint: panda_finger_joint1, open: 0.04, closed: 0.0}
          - {joint: panda_finger_joint2, open: 0.04, closed: 0.0}

objects:
  - name: cube
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    mass: 0.1
    handles:
      - name: top_x
        pose: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: top_y
        pose: {position: [0, 0, 0], orientation: [0.7071067811865476, 0.7071067811865476, 0, 0]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
    contact_surfaces:
      - name: bottom   # normal -z, out of the cube
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]

environment:
  obstacles:
    - name: side_table
      shape: {type: box, size: [3.0, 0.4, 0.05]}
      pose: {position: [0, 0.65, 0.275]}
  contact_surfaces:
    - name: side_table_top   # normal +z
      polygon: [[-1.5, 0.45, 0.3], [1.5, 0.45, 0.3], [1.5, 0.85, 0.3], [-1.5, 0.85, 0.3]]

task:
  initial:
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}
    objects:
      cube: {pose: {position: [-1.0, 0.6, 0.325]}}
  goal:
    objects:
      cube: {pose: {position: [1.0, 0.6, 0.325]}}

planner:
  seed: 0
  timeout_s: 60

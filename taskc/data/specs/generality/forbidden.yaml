# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# A rule set that forbids every grasp of the only handle: the cube cannot move, and the
# spec must be refused before any search, naming the rule and the handle.
version: 1
name: generality_forbidden
description: Panda pick-and-place whose grasp rules forbid the cube's only handle (an error).

robots:
  - name: panda
    urdf: pybullet_data:franka_panda/panda.urdf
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
      - name: top
        pose: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
    contact_surfaces:
      - name: bottom   # normal -z, out of the cube
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]

environment:
  obstacles:
    - name: table
      shape: {type: box, size: [0.6, 1.2, 0.05]}
      pose: {position: [0.5, 0, -0.025]}
  contact_surfaces:
    - name: table_top   # normal +z
      polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]


grasp_rules:
  # forbids the only grasp of the only handle: the cube can never be moved
  - {grippers: [panda/gripper], handles: [cube/top], allow: false}

task:
  initial:
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}
    objects:
      cube: {pose: {position: [0.45, -0.15, 0.025]}}
  goal:
    objects:
      cube: {pose: {position: [0.45, 0.15, 0.025]}}
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}

planner:
  seed: 0
  timeout_s: 60

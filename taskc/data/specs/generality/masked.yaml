# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# Masked-grasp transport: a can grasped from the top with its rotation about its axis left
# free by the handle's mask, moved 30 cm along the table.
version: 1
name: generality_masked
description: Panda moves a can 0.30 m with a grasp that leaves rotation about the can's axis free.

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
  - name: can
    shape: {type: cylinder, radius: 0.025, length: 0.1}
    mass: 0.1
    handles:
      # A top grasp along the can's axis: handle z points down the axis (the approach), fingers
      # close along handle y. The mask leaves the rotation about handle z (the can's axis) free:
      # the hand may take the can at any angle about it.
      - name: top
        pose: {position: [0, 0, 0.03], orientation: [1, 0, 0, 0]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
        mask: [true, true, true, true, true, false]
    contact_surfaces:
      - name: bottom   # normal -z (an octagon inside the 2.5 cm disc)
        polygon: [[0.025, 0, -0.05], [0.017678, -0.017678, -0.05], [0, -0.025, -0.05], [-0.017678, -0.017678, -0.05],
                  [-0.025, 0, -0.05], [-0.017678, 0.017678, -0.05], [0, 0.025, -0.05], [0.017678, 0.017678, -0.05]]

environment:
  obstacles:
    - name: table
      shape: {type: box, size: [0.6, 1.2, 0.05]}
      pose: {position: [0.5, 0, -0.025]}
  contact_surfaces:
    - name: table_top   # normal +z
      polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]

task:
  initial:
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}
    objects:
      can: {pose: {position: [0.45, -0.15, 0.05]}}
  goal:
    objects:
      can: {pose: {position: [0.45, 0.15, 0.05]}}
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}

planner:
  seed: 0
  timeout_s: 60

# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# Regrasp: a cube turned upside down by one hand. No grasp can turn it by more than
# about 90 deg between two placements, so the plan must set it down on a side face and regrasp.
version: 1
name: generality_flip
description: Panda turns a 5 cm cube upside down, 0.30 m away, regrasping on a side face.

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
      # Eight grasps, all with the fingers on the +-y faces (closing along object y), approached
      # in the x-z plane every 45 deg: y0 from +z (a top grasp when upright), y45 from between
      # +z and -x, ... Handle z is the approach direction, into the cube. A hand reaches the cube
      # on the table within about 45 deg of vertical, so one pick-and-place turns it by at most
      # 90 deg about y: upside down takes two (a regrasp on a side face in between).
      - name: y0
        pose: {position: [0, 0, 0], orientation: [0, 1, 0, 1e-16]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y45
        pose: {position: [0, 0, 0], orientation: [0, 0.9238795325112867, 0, -0.3826834323650897]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y90
        pose: {position: [0, 0, 0], orientation: [0, 0.7071067811865476, 0, -0.7071067811865475]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y135
        pose: {position: [0, 0, 0], orientation: [0, 0.3826834323650899, 0, -0.9238795325112867]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y180
        pose: {position: [0, 0, 0], orientation: [0, 1e-16, 0, -1]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y225
        pose: {position: [0, 0, 0], orientation: [0, -0.3826834323650897, 0, -0.9238795325112868]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y270
        pose: {position: [0, 0, 0], orientation: [0, -0.7071067811865475, 0, -0.7071067811865477]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
      - name: y315
        pose: {position: [0, 0, 0], orientation: [0, -0.9238795325112865, 0, -0.3826834323650903]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
    contact_surfaces:
      # the four faces the cube can stand on when turned about y; normals point out of the cube
      - name: bottom
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]
      - name: top
        polygon: [[-0.025, -0.025, 0.025], [0.025, -0.025, 0.025], [0.025, 0.025, 0.025], [-0.025, 0.025, 0.025]]
      - name: plus_x
        polygon: [[0.025, -0.025, -0.025], [0.025, 0.025, -0.025], [0.025, 0.025, 0.025], [0.025, -0.025, 0.025]]
      - name: minus_x
        polygon: [[-0.025, -0.025, -0.025], [-0.025, -0.025, 0.025], [-0.025, 0.025, 0.025], [-0.025, 0.025, -0.025]]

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
      cube: {pose: {position: [0.45, -0.15, 0.025]}}
  goal:
    objects:
      cube: {pose: {position: [0.45, 0.15, 0.025], orientation: [0, 1, 0, 0]}}
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}

planner:
  seed: 0
  timeout_s: 60

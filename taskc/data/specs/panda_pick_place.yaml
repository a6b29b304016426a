# yaml-language-server: $schema=../schemas/taskc-spec.schema.json
#
# The built-in example: a Panda (shipped with PyBullet, nothing to download)
# moves a 5 cm cube from one place on a table to another.
version: 1
name: panda_pick_place
description: Panda picks a 5 cm cube at A on the table and places it at B, 0.30 m away.

robots:
  - name: panda
    urdf: pybullet_data:franka_panda/panda.urdf
    base_pose: {position: [0, 0, 0]}
    locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
    grippers:
      - name: gripper
        link: panda_hand
        # Between the finger pads; z points out of the hand (the approach direction).
        pose: {position: [0, 0, 0.105]}
        clearance: 0.05
        bodies: [panda_hand, panda_leftfinger, panda_rightfinger]
        joints:
          - {joint: panda_finger_joint1, open: 0.04, closed: 0.0}
          - {joint: panda_finger_joint2, open: 0.04, closed: 0.0}
    camera:
      name: wrist_camera
      link: panda_hand
      # On a bracket at the flange, 10 cm off the hand axis on the side the fingers do not move
      # to (hand x), 7 cm clear of the hand's shell (|x| <= 3.2 cm), looking along the approach
      # direction, tilted 0.6 rad towards the fingers: it sees the cube on the table from
      # pregrasp to grasp, and the side of a held cube (its tags 11-14) past the hand, whatever the
      # slip; the hand hides part of the cube's top. Nothing of the robot is within the near
      # plane (1 cm), so what the renderer draws is what the lens would see. Wide angle (fx
      # 300 px: 94 deg across): the tag stays in the image when the cube lies centimetres from
      # where the spec says (a 600 px lens loses it, and visual servoing with it).
      pose: {position: [0.1, 0, 0], rpy: [0.6, 0, -1.5707963267948966]}
      near: 0.01
      intrinsics: {width: 640, height: 480, fx: 300, fy: 300, cx: 320.5, cy: 239.5}

objects:
  - name: cube
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    mass: 0.1
    handles:
      # Top grasps: handle z points down into the cube (the approach direction),
      # fingers close along the handle y axis.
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
    tags:
      - {id: 0, size: 0.04, pose: {position: [0, 0, 0.025]}}   # top
      # One on each side face: the wrist camera sees the side facing it while the cube is held
      # (the top is under the hand), whichever handle holds it.
      - {id: 11, size: 0.04, pose: {position: [0.025, 0, 0], rpy: [0, 1.5707963267948966, 0]}}     # +x
      - {id: 12, size: 0.04, pose: {position: [0, 0.025, 0], rpy: [-1.5707963267948966, 0, 0]}}    # +y
      - {id: 13, size: 0.04, pose: {position: [-0.025, 0, 0], rpy: [0, -1.5707963267948966, 0]}}   # -x
      - {id: 14, size: 0.04, pose: {position: [0, -0.025, 0], rpy: [1.5707963267948966, 0, 0]}}    # -y

environment:
  obstacles:
    - name: table
      shape: {type: box, size: [0.6, 1.2, 0.05]}
      pose: {position: [0.5, 0, -0.025]}
      # AprilTags on the top face (z = 0.025 in the table frame), where the wrist camera sees one
      # of them beside the cube (10-14 cm from it) all along the lift at A and the put at B,
      # whichever of the two handles holds it, two per handle so that one stays in view when
      # the cube lies 2 cm / 15 deg off: lift and put servo on the cube's pose in the table top,
      # so an error of the arm's own joints cancels.
      tags:
        - {id: 3, size: 0.04, pose: {position: [-0.12, -0.10, 0.025]}}   # lift at A, top_y
        - {id: 9, size: 0.04, pose: {position: [0.01, -0.09, 0.025]}}    # lift at A, top_y and top_x
        - {id: 4, size: 0.04, pose: {position: [0.0, -0.22, 0.025]}}     # lift at A, top_x
        - {id: 2, size: 0.04, pose: {position: [-0.12, 0.20, 0.025]}}    # put at B, top_y
        - {id: 10, size: 0.04, pose: {position: [0.01, 0.21, 0.025]}}    # put at B, top_y and top_x
        - {id: 1, size: 0.04, pose: {position: [0.0, 0.08, 0.025]}}      # put at B, top_x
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
      cube: {pose: {position: [0.45, 0.15, 0.025]}}
    # Back to the ready pose once the cube is placed.
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}

planner:
  seed: 0
  timeout_s: 60

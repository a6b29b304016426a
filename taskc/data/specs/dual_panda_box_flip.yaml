# yaml-language-server: $schema=../schemas/taskc-spec.schema.json
#
# The paper's experiment on two arms: two Pandas face each other across a table
# and turn a box upside down.
#
# Why this needs a handover: the box has handles on its top and bottom faces
# only, and it can stand only on its bottom or its top face (its two contact
# surfaces). Holding the top handle, a gripper comes from above, so it can pick
# the box upright but never put it down upside down (it would have to be under
# the box, in the table); holding the bottom handle it is the reverse. One arm
# can therefore never turn the box over; the sequence is: `left` picks it by the
# top, turns it over in the air, `right` takes it by the (now upward) bottom
# face, `left` lets go, `right` puts it down.
#
# Object frame: the centre of the box; its z axis is the long (0.12 m) edge.
version: 1
name: dual_panda_box_flip
description: Two Pandas across a table turn a 6 x 6 x 12 cm box upside down, handing it over in the air.

robots:
  - name: left
    urdf: pybullet_data:franka_panda/panda.urdf
    # At y = -0.55, its x axis (the arm's forward direction) towards the table centre.
    base_pose: {position: [0, -0.55, 0], rpy: [0, 0, 1.5707963267948966]}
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
      pose: {position: [0.05, 0, 0.03], rpy: [0, 0, -1.5707963267948966]}
      intrinsics: {width: 640, height: 480, fx: 600, fy: 600, cx: 320.5, cy: 239.5}

  - name: right
    urdf: pybullet_data:franka_panda/panda.urdf
    # At y = +0.55, facing the left arm.
    base_pose: {position: [0, 0.55, 0], rpy: [0, 0, -1.5707963267948966]}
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
    camera:
      name: wrist_camera
      link: panda_hand
      pose: {position: [0.05, 0, 0.03], rpy: [0, 0, -1.5707963267948966]}
      intrinsics: {width: 640, height: 480, fx: 600, fy: 600, cx: 320.5, cy: 239.5}

objects:
  - name: box
    shape: {type: box, size: [0.06, 0.06, 0.12]}
    mass: 0.2
    handles:
      # Handle z is the approach direction, into the face; the fingers close
      # along handle y, across the 6 cm of the face. The handle origin (where
      # the finger pads meet) is 2 cm inside the face. Names give the
      # direction of the handle x axis in the object frame.
      - name: top_x      # on the +z face, approached downwards (handle z = -z)
        pose: {position: [0, 0, 0.04], orientation: [1, 0, 0, 0]}
        clearance: 0.03
        approach_axis: [0, 0, 1]
      - name: top_y
        pose: {position: [0, 0, 0.04], orientation: [0.7071067811865476, 0.7071067811865476, 0, 0]}
        clearance: 0.03
        approach_axis: [0, 0, 1]
      - name: bottom_x   # on the -z face, approached upwards (handle z = +z)
        pose: {position: [0, 0, -0.04], orientation: [0, 0, 0, 1]}
        clearance: 0.03
        approach_axis: [0, 0, 1]
      - name: bottom_y
        pose: {position: [0, 0, -0.04], orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]}
        clearance: 0.03
        approach_axis: [0, 0, 1]
    contact_surfaces:
      # Normals point out of the box: -z for the bottom, +z for the top.
      - name: bottom
        polygon: [[-0.03, -0.03, -0.06], [-0.03, 0.03, -0.06], [0.03, 0.03, -0.06], [0.03, -0.03, -0.06]]
      - name: top
        polygon: [[-0.03, -0.03, 0.06], [0.03, -0.03, 0.06], [0.03, 0.03, 0.06], [-0.03, 0.03, 0.06]]
    tags:
      # AprilTag 36h11, 4 cm black edge, one per face; tag z points out of its face.
      - {id: 10, size: 0.04, pose: {position: [0, 0, 0.06]}}
      - {id: 11, size: 0.04, pose: {position: [0, 0, -0.06], orientation: [1, 0, 0, 0]}}
      - {id: 12, size: 0.04, pose: {position: [0.03, 0, 0], orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}}
      - {id: 13, size: 0.04, pose: {position: [-0.03, 0, 0], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}
      - {id: 14, size: 0.04, pose: {position: [0, 0.03, 0], orientation: [-0.7071067811865476, 0, 0, 0.7071067811865476]}}
      - {id: 15, size: 0.04, pose: {position: [0, -0.03, 0], orientation: [0.7071067811865476, 0, 0, 0.7071067811865476]}}

environment:
  obstacles:
    - name: table
      shape: {type: box, size: [0.8, 0.6, 0.05]}
      pose: {position: [0, 0, -0.025]}
      # As on the paper's table: AprilTags on the top face (z = 0.025 in the table frame, its
      # centre), beside where the box stands, so that a wrist camera sees the box and one of
      # them while it lifts or puts the box: put/lift servo on the box's pose in the table top.
      tags:
        - {id: 20, size: 0.04, pose: {position: [0.04, 0, 0.025]}}
        - {id: 21, size: 0.04, pose: {position: [0.1, -0.14, 0.025]}}
        - {id: 22, size: 0.04, pose: {position: [0.1, 0.04, 0.025]}}
  contact_surfaces:
    - name: table_top   # normal +z
      polygon: [[-0.4, -0.3, 0], [0.4, -0.3, 0], [0.4, 0.3, 0], [-0.4, 0.3, 0]]

task:
  initial:
    robots:
      left: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
             panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
             panda_joint7: 0.7853981633974483}
      right: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}
    objects:
      box: {pose: {position: [0, -0.08, 0.06]}}   # upright, standing on its bottom face
  goal:
    objects:
      # Upside down (rotated pi about x), standing on its top face, 16 cm further along y.
      box: {pose: {position: [0, 0.08, 0.06], orientation: [1, 0, 0, 0]}}

grasp_rules:
  # Both grippers may take either face (this is also the default without rules;
  # written out as an example of the syntax: full regexes over scoped names).
  - grippers: ["(left|right)/gripper"]
    handles: ["box/(top|bottom)_[xy]"]

planner:
  seed: 0
  timeout_s: 120
  # Keep every arm joint 0.15 rad inside its limits (the default is 0.02): a hand change planned
  # with the receiving arm's elbow (joint 4) 0.02 rad from its stretched limit could not follow a
  # slipped box (campaign seeds 8 and 22: the grasp ended 34-137 mm off); with 0.15 both succeed.
  joint_limit_margin: 0.15

# yaml-language-server: $schema=../schemas/taskc-spec.schema.json
#
# The HPP comparison scene (../shared/scenes/panda-box-hpp.md): a Panda from
# example-robot-data 6.0.0 moves a 5 cm box on hpp_tutorial's table from A to B.
# hpp_tutorial's table.urdf and box.urdf are not available here: they are written
# as primitive shapes with the exact world geometry HPP builds from them.
# World frame = panda_link0. Lengths in m, angles in rad, quaternions [x, y, z, w].
version: 1
name: hpp_panda_box
description: >-
  HPP reference scene: Panda (example-robot-data) picks a 5 cm box at A = (0.45, -0.15)
  on the table and places it at B = (0.45, 0.15), arm in the Franka ready pose at both ends.

robots:
  - name: panda
    urdf: example-robot-data:panda_description/urdf/panda.urdf
    srdf: example-robot-data:panda_description/srdf/panda.srdf
    base_pose: {position: [0, 0, 0]}
    # HPP locks both finger joints graph-wide at 0.035 (a 0.07 gap for the 0.05 box).
    locked_joints: {panda_finger_joint1: 0.035, panda_finger_joint2: 0.035}
    grippers:
      - name: gripper
        # panda_hand_tcp = panda_joint7 + (0, 0, 0.107 + 0.1034 = 0.2104), rotated -pi/4 about z
        # (panda_link8 then panda_hand_joint rpy 0 0 -pi/4, then panda_hand_tcp_joint): hpp_tutorial's
        # `panda/gripper` with an identity offset.
        link: panda_hand_tcp
        pose: {position: [0, 0, 0]}
        clearance: 0.05
        bodies: [panda_hand, panda_leftfinger, panda_rightfinger]
        joints:
          - {joint: panda_finger_joint1, open: 0.035, closed: 0.0}
          - {joint: panda_finger_joint2, open: 0.035, closed: 0.0}

objects:
  - name: box
    # hpp_tutorial box.urdf: a 0.05 cube on a free-flyer (collision half-sides 0.025).
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    mass: 0.1
    handles:
      # At the box centre, rotated pi about the box y axis (wxyz (0, 0, 1, 0)):
      # handle x = -x_box, y = y_box, z = -z_box; approaching direction (0, 0, 1) points down.
      - name: handle
        pose: {position: [0, 0, 0], orientation: [0, 1, 0, 0]}
        clearance: 0.025
        approach_axis: [0, 0, 1]
        mask: [true, true, true, true, true, true]
    contact_surfaces:
      # The bottom face, normal -z (out of the box).
      - name: surface
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]

environment:
  obstacles:
    # hpp_tutorial table.urdf rooted at (-0.3, 0, -0.73): top plate 1.6 x 0.6 x 0.025 at
    # (0.5, 0, -0.0125) with yaw 1.57 (not pi/2), upper face z = 0; four legs r 0.025, length 0.70.
    - name: table_top
      shape: {type: box, size: [1.6, 0.6, 0.025]}
      pose: {position: [0.5, 0, -0.0125], rpy: [0, 0, 1.57]}
    - name: table_leg_0
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.2244, -0.7748, -0.38]}
    - name: table_leg_1
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.7744, -0.7752, -0.38]}
    - name: table_leg_2
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.7756, 0.7748, -0.38]}
    - name: table_leg_3
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.2256, 0.7752, -0.38]}
  contact_surfaces:
    # table.srdf `table/pancake_table_table_top`: the quad at z = 0 (normal +z), corners as HPP has them.
    - name: pancake_table_table_top
      polygon: [[0.2006, 0.8002, 0], [0.1994, -0.7998, 0], [0.7994, -0.8002, 0], [0.8006, 0.7998, 0]]

task:
  initial:
    robots:
      # Franka "ready" pose (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4); TCP at (0.3069, 0, 0.4869), z down.
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}
    objects:
      # A: box centre 0.0251 above the table (HPP's placement margin 1e-4), identity orientation.
      box: {pose: {position: [0.45, -0.15, 0.0251]}}
  goal:
    objects:
      box: {pose: {position: [0.45, 0.15, 0.0251]}}
    robots:
      panda: {panda_joint1: 0.0, panda_joint2: -0.7853981633974483, panda_joint3: 0.0,
              panda_joint4: -2.356194490192345, panda_joint5: 0.0, panda_joint6: 1.5707963267948966,
              panda_joint7: 0.7853981633974483}

planner:
  seed: 0
  timeout_s: 60
  max_iterations: 5000
  error_threshold: 1.0e-4        # graph.errorThreshold(1e-4)
  max_projection_iterations: 40  # graph.maxIterations(40)
  extend_step: 1.0
  shortcut_iterations: 100       # RandomShortcut, 100 iterations
  preplacement_distance: 0.05    # setPreplacementDistance("box", 0.05)
  placement_margin: 1.0e-4       # pyhpp's default normal margin

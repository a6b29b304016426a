# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# HPP's benchmark `baxter-manipulation-boxes` (humanoid-path-planner/hpp_benchmark,
# future/baxter-manipulation-boxes): Baxter, two grippers, exchanges two 3 cm boxes
# lying 10 cm apart on a table. Either gripper may take either box; the swap needs a
# buffer placement or a handover.
# Assets: example-robot-data (Baxter), hpp-environments (the box, with its SRDF), and
# hpp_tutorial's table, written as shapes (hpp_tutorial pulls HPP itself: see
# specs/hpp_panda_box.yaml for the same table 0.3 m closer and 0.73 m lower).
# World frame = the table's root; Baxter's base at z = 0.926. Lengths in m, angles in
# rad, quaternions [x, y, z, w] (the SRDFs write w first).
version: 1
name: hpp_baxter_boxes
description: >-
  HPP benchmark baxter-manipulation-boxes: Baxter exchanges two boxes at (0.7, 0) and
  (0.8, 0) on a table, with either of its two grippers.

robots:
  - name: baxter
    urdf: package://example-robot-data/robots/baxter_description/urdf/baxter.urdf
    srdf: package://example-robot-data/robots/baxter_description/srdf/baxter_manipulation.srdf
    base_pose: {position: [0, 0, 0.926]}
    # The script locks the four fingers and the head graph-wide.
    locked_joints: {l_gripper_l_finger_joint: 0.02, l_gripper_r_finger_joint: -0.02,
                    r_gripper_l_finger_joint: 0.02, r_gripper_r_finger_joint: -0.02, head_pan: 0.0}
    grippers:
      # baxter_manipulation.srdf: on {right,left}_gripper at (0, 0, -0.005), wxyz (-0.7071, 0, 0.7071, 0).
      - name: r_gripper
        link: right_gripper
        pose: {position: [0, 0, -0.005], orientation: [0, 0.7071067811865476, 0, -0.7071067811865476]}
        clearance: 0.025
      - name: l_gripper
        link: left_gripper
        pose: {position: [0, 0, -0.005], orientation: [0, 0.7071067811865476, 0, -0.7071067811865476]}
        clearance: 0.025

objects:
  # hpp-environments' box: its handle `handle2` (the only one the script uses; wxyz
  # (0, 0, 0.7071, 0.7071)) and its contact `box_surface` (two squares, the faces x = -0.015
  # and x = +0.015: surfaces box_surface_0 and _1) are read from its SRDF, as HPP reads them.
  - name: box0
    urdf: package://hpp_environments/urdf/baxter_benchmark/box.urdf
    srdf: package://hpp_environments/srdf/baxter_benchmark/box.srdf
    srdf_handles: [handle2]
  - name: box1
    urdf: package://hpp_environments/urdf/baxter_benchmark/box.urdf
    srdf: package://hpp_environments/srdf/baxter_benchmark/box.srdf
    srdf_handles: [handle2]

environment:
  obstacles:
    # hpp_tutorial table.urdf at the identity: top plate 1.6 x 0.6 x 0.025 at (0.8, 0, 0.7175)
    # with yaw 1.57, upper face z = 0.73; four legs r 0.025, length 0.70.
    - name: table_top
      shape: {type: box, size: [1.6, 0.6, 0.025]}
      pose: {position: [0.8, 0, 0.7175], rpy: [0, 0, 1.57]}
    - name: table_leg_0
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.5244, -0.7748, 0.35]}
    - name: table_leg_1
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [1.0744, -0.7752, 0.35]}
    - name: table_leg_2
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [1.0756, 0.7748, 0.35]}
    - name: table_leg_3
      shape: {type: cylinder, radius: 0.025, length: 0.70}
      pose: {position: [0.5256, 0.7752, 0.35]}
  contact_surfaces:
    # table.srdf `pancake_table_table_top`, normal +z.
    - name: pancake_table_table_top
      polygon: [[0.5006, 0.8002, 0.73], [0.4994, -0.7998, 0.73], [1.0994, -0.8002, 0.73], [1.1006, 0.7998, 0.73]]

task:
  initial:
    # Baxter at its neutral configuration (every joint 0), as HPP's getCurrentConfig.
    objects:
      # Turned -pi/2 about y (wxyz... xyzw [0, -0.7071, 0, 0.7071]): the box's x up, its
      # -x face on the table (centre 0.73 + 0.015, with the 1e-4 placement margin).
      box0: {pose: {position: [0.7, 0, 0.7451], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}
      box1: {pose: {position: [0.8, 0, 0.7451], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}
  goal:
    objects:
      box0: {pose: {position: [0.8, 0, 0.7451], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}
      box1: {pose: {position: [0.7, 0, 0.7451], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}

planner:
  timeout_s: 60
  max_iterations: 5000
  error_threshold: 1.0e-3        # ps.setErrorThreshold(1e-3)
  max_projection_iterations: 40  # ps.setMaxIterProjection(40)

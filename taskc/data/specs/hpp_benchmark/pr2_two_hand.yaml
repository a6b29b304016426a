# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# HPP's benchmark `pr2-manipulation-two-hand` (humanoid-path-planner/hpp_benchmark,
# future/pr2-manipulation-two-hand): PR2 in hpp_tutorial's kitchen moves a box 0.8 m along
# the pancake table and turns it over, with either hand (each may take either of the box's two
# handles; a handover is allowed).
# Assets: example-robot-data (PR2, its manipulation SRDF), hpp_tutorial's kitchen_area.urdf
# (173 joints, every one held at 0; 146 boxes), found through `package_dirs` below (the HPP
# virtualenv of benchmarks/hpp_peer, which installs hpp-tutorial) or ROS_PACKAGE_PATH. The box
# is hpp_tutorial's box of the benchmark's time (hpp_tutorial 9.0.2's has one handle and
# another size), in assets/.
# HPP's PR2 has a planar root (rootJointType planar) that the script locks at (-3.2, -4, yaw 0):
# here `base: planar` with `base_locked`. Lengths in m, angles in rad, quaternions [x, y, z, w].
version: 1
name: hpp_pr2_two_hand
description: >-
  HPP benchmark pr2-manipulation-two-hand: PR2 (planar base held at (-3.2, -4)) moves a box
  from (-2.5, -3.6) to (-2.5, -4.4) on the kitchen's pancake table, turned over, with either hand.

robots:
  - name: pr2
    urdf: package://example-robot-data/robots/pr2_description/urdf/pr2.urdf
    srdf: package://example-robot-data/robots/pr2_description/srdf/pr2_manipulation.srdf
    base: planar
    base_locked: true           # ps.lockPlanarJoint("pr2/root_joint", ..., [-3.2, -4, 1, 0])
    base_pose: {position: [-3.2, -4.0, 0]}
    # The script locks the fingers (0.5), the head, the torso (0.2) and the laser graph-wide;
    # the fingers' mimic joints (tips, parallel roots) are held at 0 as in its q_init.
    locked_joints:
      l_gripper_l_finger_joint: 0.5
      l_gripper_r_finger_joint: 0.5
      r_gripper_l_finger_joint: 0.5
      r_gripper_r_finger_joint: 0.5
      l_gripper_l_finger_tip_joint: 0.0
      l_gripper_r_finger_tip_joint: 0.0
      l_gripper_l_parallel_root_joint: 0.0
      l_gripper_r_parallel_root_joint: 0.0
      r_gripper_l_finger_tip_joint: 0.0
      r_gripper_r_finger_tip_joint: 0.0
      r_gripper_l_parallel_root_joint: 0.0
      r_gripper_r_parallel_root_joint: 0.0
      head_pan_joint: 0.0
      head_tilt_joint: 0.0
      torso_lift_joint: 0.2
      laser_tilt_mount_joint: 0.0
    grippers:
      # pr2_manipulation.srdf: on {l,r}_gripper_tool_frame at the identity, clearance 0.03.
      - name: l_gripper
        link: l_gripper_tool_frame
        clearance: 0.03
        bodies: [l_gripper_palm_link, l_gripper_l_finger_link, l_gripper_r_finger_link,
                 l_gripper_l_finger_tip_link, l_gripper_r_finger_tip_link]
      - name: r_gripper
        link: r_gripper_tool_frame
        clearance: 0.03
        bodies: [r_gripper_palm_link, r_gripper_l_finger_link, r_gripper_r_finger_link,
                 r_gripper_l_finger_tip_link, r_gripper_r_finger_tip_link]

objects:
  # Handles `handle` and `handle2` (both at the centre) and contact `box_surface` (the faces
  # x = -0.015 and x = +0.015: box_surface_0 and _1) read from the SRDF, as HPP reads them.
  - name: box
    urdf: assets/pr2_box.urdf
    srdf: assets/pr2_box.srdf
    srdf_handles: [handle, handle2]
    srdf_contacts: [box_surface]

environment:
  obstacles:
    - name: kitchen_area
      urdf: package://hpp_tutorial/urdf/kitchen_area.urdf
      package_dirs: [../../../../benchmarks/hpp_peer/.venv-hpp/lib/python3.11/site-packages/cmeel.prefix/share]
  contact_surfaces:
    # kitchen_area.srdf `pancake_table_table_top` (1.6 x 0.6 at z = 0.73, the table turned
    # 1.57 about z at (-2.1, -4.77)), in the world frame, normal +z.
    - name: pancake_table_table_top
      polygon: [[-2.1, -4.77, 0.73], [-2.0987, -3.17, 0.73], [-2.6987, -3.1695, 0.73], [-2.7, -4.7695, 0.73]]

task:
  initial:
    # PR2 at its neutral configuration (getCurrentConfig), torso 0.2.
    robots:
      pr2: {torso_lift_joint: 0.2}
    objects:
      # Turned +pi/2 about y: its +x face on the table (centre 0.73 + 0.015, with the 1e-4 margin).
      box: {pose: {position: [-2.5, -3.6, 0.7451], orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}}
  goal:
    objects:
      # Turned -pi/2 about y: its -x face on the table.
      box: {pose: {position: [-2.5, -4.4, 0.7451], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}

planner:
  timeout_s: 60
  max_iterations: 5000           # ps.setMaxIterPathPlanning(5000)
  error_threshold: 1.0e-3        # setErrorThreshold(1e-3)
  max_projection_iterations: 40  # setMaxIterProjection(40)

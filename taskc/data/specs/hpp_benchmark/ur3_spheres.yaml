# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# HPP's benchmark `ur3-spheres` (humanoid-path-planner/hpp_benchmark, future/ur3-spheres):
# a UR3 with a two-finger gripper swaps two 2 cm spheres lying on the ground. The grasp
# leaves the sphere free to turn about the vertical (the handle's x axis, its approach),
# and the exchange needs a third, buffer placement somewhere on the ground.
# Assets: example-robot-data (the UR3) and hpp-environments (ground, spheres), both found
# through `package://` in example-robot-data's share directory (`pip install 'taskc[hpp]'`).
# World frame = the UR3 base_link. Lengths in m, angles in rad, quaternions [x, y, z, w]
# (HPP's SRDF writes w first: each pose below says what it was there).
version: 1
name: hpp_ur3_spheres
description: >-
  HPP benchmark ur3-spheres: a UR3 exchanges two spheres lying 10 cm apart on the ground;
  the grasp is free about the vertical, a buffer placement is needed.

robots:
  - name: ur3
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    # HPP widens or narrows three joints "to increase the workspace and avoid some collisions".
    joint_limits:
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
    grippers:
      # ur3_gripper.srdf `gripper`: on tool0 at (0, 0, 0.055), wxyz (0.5, -0.5, -0.5, -0.5);
      # x out of the fingers (HPP approaches along the gripper's x).
      - name: gripper
        link: tool0
        pose: {position: [0, 0, 0.055], orientation: [-0.5, -0.5, -0.5, 0.5]}
        clearance: 0.03

objects:
  - name: sphere0
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    handles: &sphere_handles
      # sphere.srdf `handle`: wxyz (0.7071, 0, 0.7071, 0) = pi/2 about y: x points down.
      # The benchmark frees the rotation about the handle's x axis (the vertical).
      - name: handle
        pose: {orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}
        clearance: 0.025
        approach_axis: [1, 0, 0]
        mask: [true, true, true, false, true, true]
    contact_surfaces: &sphere_contacts
      # HPP's placement: centre at z = 0.02 with roll = pitch = 0, anywhere in x, y, yaw.
      # A 2 mm square at the bottom of the 2 cm sphere, normal -z, says the same.
      - name: bottom
        polygon: [[-0.001, -0.001, -0.02], [-0.001, 0.001, -0.02], [0.001, 0.001, -0.02],
                  [0.001, -0.001, -0.02]]
  - name: sphere1
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    handles: *sphere_handles
    contact_surfaces: *sphere_contacts

environment:
  obstacles:
    # construction_set/ground.urdf: a 2 x 1 x 0.02 box (collision centred at z = -0.02).
    - name: ground
      urdf: package://hpp_environments/urdf/construction_set/ground.urdf
  contact_surfaces:
    # The benchmark's placement has no polygon: the sphere may rest anywhere its bounds
    # allow (x, y in [-1, 1]); the ground's extent (x in [-1, 1], y in [-0.5, 0.5]) bounds it.
    - name: ground
      polygon: [[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]]

task:
  initial:
    robots:
      ur3: {shoulder_pan_joint: 0.5235987755982988, shoulder_lift_joint: -1.5707963267948966,
            elbow_joint: 1.5707963267948966, wrist_1_joint: 0, wrist_2_joint: 0, wrist_3_joint: 0}
    objects:
      sphere0: {pose: {position: [0.2, 0, 0.02]}}
      sphere1: {pose: {position: [0.3, 0, 0.02]}}
  goal:
    objects:
      sphere0: {pose: {position: [0.3, 0, 0.02]}}
      sphere1: {pose: {position: [0.2, 0, 0.02]}}
    robots:
      ur3: {shoulder_pan_joint: 0.5235987755982988, shoulder_lift_joint: -1.5707963267948966,
            elbow_joint: 1.5707963267948966, wrist_1_joint: 0, wrist_2_joint: 0, wrist_3_joint: 0}

planner:
  timeout_s: 60
  max_iterations: 5000           # ps.setMaxIterPathPlanning(5000)
  error_threshold: 1.0e-4        # ps.setErrorThreshold(1e-4)
  max_projection_iterations: 40  # ps.setMaxIterProjection(40)
  preplacement_distance: 0.08    # preplace_sphere: centre at z = 0.1, placement at 0.02
  placement_margin: 0.0          # the benchmark places the centre at exactly 0.02

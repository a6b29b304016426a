# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# HPP's benchmark `construction-set-mrrt` (humanoid-path-planner/hpp_benchmark,
# future/construction-set-mrrt, the default graph: the states of one safe assembly sequence):
# two UR3s, 0.5 m apart and facing each other, assemble two 2 cm spheres onto the magnets at
# the two ends of an 8 cm rod (cylinder0) and put the assembly down; a second rod (cylinder1)
# stays where it lies. r0 takes the spheres, r1 the rod.
# Assets: example-robot-data (the UR3s) and hpp-environments (ground, spheres, rods), both
# found through `package://` in example-robot-data's share directory (`pip install 'taskc[hpp]'`).
# World frame = HPP's. Lengths in m, angles in rad, quaternions [x, y, z, w] (HPP's SRDF writes
# w first: each pose below says what it was there).
version: 1
name: hpp_construction_set
description: >-
  HPP benchmark construction-set-mrrt: two UR3s put two spheres on the magnets at the ends of a
  rod (one sphere after the other) and set the assembly down, through the 9 grasp states of one
  safe sequence.

robots:
  - name: r0
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    base_pose: {position: [-0.25, 0, 0]}
    # HPP widens or narrows three joints "to increase the workspace and avoid some collisions".
    joint_limits: &ur3_limits
      shoulder_pan_joint: [-3.141592653589793, 4.0]
      shoulder_lift_joint: [-3.141592653589793, 0.0]
      elbow_joint: [-2.6, 2.6]
    grippers: &ur3_grippers
      # ur3_gripper.srdf `gripper`: on tool0 at (0, 0, 0.055), wxyz (0.5, -0.5, -0.5, -0.5);
      # x out of the fingers (HPP approaches along the gripper's x).
      - name: gripper
        link: tool0
        pose: {position: [0, 0, 0.055], orientation: [-0.5, -0.5, -0.5, 0.5]}
        clearance: 0.03
  - name: r1
    urdf: package://example-robot-data/robots/ur_description/urdf/ur3_gripper.urdf
    srdf: package://example-robot-data/robots/ur_description/srdf/ur3_gripper.srdf
    # HPP: [0.25, 0, 0], xyzw (0, 0, 1, 0): turned by pi about z, facing r0.
    base_pose: {position: [0.25, 0, 0], orientation: [0, 0, 1, 0]}
    joint_limits: *ur3_limits
    grippers: *ur3_grippers

objects:
  - name: sphere0
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    handles: &sphere_handles
      # sphere.srdf `handle`: wxyz (0.7071, 0, 0.7071, 0), rigid; what a robot's gripper takes.
      - name: handle
        pose: {orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}
        clearance: 0.025
      # sphere.srdf `magnet`: identity, position only (a sphere on a magnet turns freely).
      - name: magnet
        clearance: 0.025
        mask: [true, true, true, false, false, false]
    contact_surfaces: &part_contacts
      # HPP's placement: centre at z = 0.025 with roll = pitch = 0, anywhere in x, y, yaw.
      # A 2 mm square 2.5 cm below the centre, normal -z, says the same.
      - name: bottom
        polygon: [[-0.001, -0.001, -0.025], [-0.001, 0.001, -0.025], [0.001, 0.001, -0.025],
                  [0.001, -0.001, -0.025]]
  - name: sphere1
    urdf: package://hpp_environments/urdf/construction_set/sphere.urdf
    handles: *sphere_handles
    contact_surfaces: *part_contacts
  - name: cylinder0
    urdf: package://hpp_environments/urdf/construction_set/cylinder_08.urdf
    handles: &rod_handles
      # cylinder_08.srdf `handle`: wxyz (0.7071, 0, 0.7071, 0), rigid.
      - name: handle
        pose: {orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}
        clearance: 0.015
    grippers: &rod_magnets
      # cylinder_08.srdf `magnet0` at (-0.062, 0, 0), wxyz (0, 0, 0, 1): turned by pi about z;
      # `magnet1` at (0.062, 0, 0), identity. Both x axes point out of the rod's ends.
      - name: magnet0
        pose: {position: [-0.062, 0, 0], orientation: [0, 0, 1, 0]}
        clearance: 0.015
      - name: magnet1
        pose: {position: [0.062, 0, 0]}
        clearance: 0.015
    contact_surfaces: *part_contacts
  - name: cylinder1
    urdf: package://hpp_environments/urdf/construction_set/cylinder_08.urdf
    handles: *rod_handles
    grippers: *rod_magnets
    contact_surfaces: *part_contacts

environment:
  obstacles:
    # construction_set/ground.urdf: a 2 x 1 x 0.02 box (collision centred at z = -0.02).
    - name: ground
      urdf: package://hpp_environments/urdf/construction_set/ground.urdf
  contact_surfaces:
    # The benchmark's placement has no polygon: x, y within the objects' bounds [-1, 1];
    # the ground's extent (y in [-0.5, 0.5]) bounds it.
    - name: ground
      polygon: [[-1, -0.5, 0], [1, -0.5, 0], [1, 0.5, 0], [-1, 0.5, 0]]

# HPP's makeRule: one rule per state of the assembly sequence, each naming what every gripper
# holds ("" : nothing; `.*` stands for the grippers not named before it). No other state exists.
state_rules:
  - {grippers: [".*"], handles: [""]}
  - {grippers: [r0/gripper, ".*"], handles: [sphere0/handle, ""]}
  - {grippers: [r0/gripper, r1/gripper, ".*"], handles: [sphere0/handle, cylinder0/handle, ""]}
  - {grippers: [r0/gripper, r1/gripper, cylinder0/magnet0, ".*"],
     handles: [sphere0/handle, cylinder0/handle, sphere0/magnet, ""]}
  - {grippers: [r1/gripper, cylinder0/magnet0, ".*"], handles: [cylinder0/handle, sphere0/magnet, ""]}
  - {grippers: [r0/gripper, r1/gripper, cylinder0/magnet0, ".*"],
     handles: [sphere1/handle, cylinder0/handle, sphere0/magnet, ""]}
  - {grippers: [r0/gripper, r1/gripper, cylinder0/magnet0, cylinder0/magnet1, ".*"],
     handles: [sphere1/handle, cylinder0/handle, sphere0/magnet, sphere1/magnet, ""]}
  - {grippers: [r1/gripper, cylinder0/magnet0, cylinder0/magnet1, ".*"],
     handles: [cylinder0/handle, sphere0/magnet, sphere1/magnet, ""]}
  - {grippers: [cylinder0/magnet0, cylinder0/magnet1, ".*"], handles: [sphere0/magnet, sphere1/magnet, ""]}

task:
  initial:
    robots:
      r0: &q0 {shoulder_pan_joint: 0.5235987755982988, shoulder_lift_joint: -1.5707963267948966,
               elbow_joint: 1.5707963267948966, wrist_1_joint: 0, wrist_2_joint: 0, wrist_3_joint: 0}
      r1: *q0
    objects:
      sphere0: {pose: {position: [0, -0.08, 0.025]}}
      sphere1: {pose: {position: [-0.05, -0.16, 0.025]}}
      cylinder0: {pose: {position: [0.45, -0.16, 0.025]}}
      cylinder1: {pose: {position: [0.5, -0.08, 0.025]}}
  goal:
    # HPP's q_goal: the spheres on the rod's magnets, the rod at (0, -0.15), the arms back.
    # As HPP's, xyzw (c = sqrt(2)/2): sphere0 (c, 0, -c, 0), pi/2 about y from its magnet, its
    # handle's x along the rod, inwards; sphere1 (c, 0, c, 0), a turn by pi from its magnet (the
    # free rotation's leaf parameter is compared on SO(3), so angle pi is no singularity).
    objects:
      sphere0: {pose: {position: [-0.062, -0.15, 0.025],
                       orientation: [0.7071067811865476, 0, -0.7071067811865476, 0]}}
      sphere1: {pose: {position: [0.062, -0.15, 0.025],
                       orientation: [0.7071067811865476, 0, 0.7071067811865476, 0]}}
      cylinder0: {pose: {position: [0, -0.15, 0.025]}}
      cylinder1: {pose: {position: [0.5, -0.08, 0.025]}}
    robots:
      r0: *q0
      r1: *q0

planner:
  timeout_s: 120
  error_threshold: 1.0e-4        # ps.setErrorThreshold(1e-4)
  max_projection_iterations: 40  # ps.setMaxIterProjection(40)
  preplacement_distance: 0.05    # preplace_*: centre at z = 0.075, placement at 0.025
  placement_margin: 0.0          # the benchmark places the centre at exactly 0.025

# Corpus: the second rule forbids the only handle to every gripper (the first allowed it)
version: 1
name: corpus
robots:
  - name: panda
    urdf: pybullet_data:franka_panda/panda.urdf
    locked_joints: {panda_finger_joint1: 0.04, panda_finger_joint2: 0.04}
    grippers:
      - name: gripper
        link: panda_hand
        pose: {position: [0, 0, 0.105]}
        clearance: 0.05
        joints:
          - {joint: panda_finger_joint1, open: 0.04, closed: 0.0}
objects:
  - name: cube
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    mass: 0.1
    handles:
      - name: top
        pose: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}
        approach_axis: [0, 0, 1]
    contact_surfaces:
      - name: bottom
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]
    tags:
      - {id: 0, size: 0.04, pose: {position: [0, 0, 0.025]}}
environment:
  obstacles:
    - name: table
      shape: {type: box, size: [0.6, 1.2, 0.05]}
      pose: {position: [0.5, 0, -0.025]}
  contact_surfaces:
    - name: table_top
      polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]
task:
  initial:
    robots:
      panda: {panda_joint2: -0.5, panda_joint4: -2.0}
    objects:
      cube: {pose: {position: [0.45, -0.15, 0.025]}}
  goal:
    objects:
      cube: {pose: {position: [0.45, 0.15, 0.025]}}
grasp_rules:
  - grippers: ["panda/.*"]
    handles: ["cube/top"]
  - grippers: [".*"]
    handles: ["cube/.*"]
    allow: false

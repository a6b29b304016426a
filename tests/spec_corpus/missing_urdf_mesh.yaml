# Corpus: the robot's URDF names a mesh file that does not exist
version: 1
name: corpus
robots:
  - name: arm
    urdf: models/two_link_missing_mesh.urdf
    base_pose: {position: [0.45, 0, 0.1]}   # within the two-link arm's 0.3 m of both cube poses
    grippers:
      - name: gripper
        link: hand
        clearance: 0.05
objects:
  - name: cube
    shape: {type: box, size: [0.05, 0.05, 0.05]}
    handles:
      - name: top
        pose: {position: [0, 0, 0], orientation: [1, 0, 0, 0]}
        approach_axis: [0, 0, 1]
    contact_surfaces:
      - name: bottom
        polygon: [[-0.025, -0.025, -0.025], [-0.025, 0.025, -0.025], [0.025, 0.025, -0.025], [0.025, -0.025, -0.025]]
environment:
  contact_surfaces:
    - name: table_top
      polygon: [[0.2, -0.6, 0], [0.8, -0.6, 0], [0.8, 0.6, 0], [0.2, 0.6, 0]]
task:
  initial:
    robots:
      arm: {joint1: 0.0}
    objects:
      cube: {pose: {position: [0.45, -0.15, 0.025]}}
  goal:
    objects:
      cube: {pose: {position: [0.45, 0.15, 0.025]}}

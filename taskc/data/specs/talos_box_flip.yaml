# yaml-language-server: $schema=../schemas/taskc-spec.schema.json
#
# The paper's experiment (Fig. 8) on its robot: TALOS (example-robot-data's Pyrene model),
# standing in front of a table, turns a box upside down with a change of hand.
#
# TALOS has a floating base: its free-flyer root starts at base_pose (the SRDF's
# half-sitting posture, soles on the ground z = 0); every state and transition keeps both
# feet where they are and the centre of mass over their support polygon (docs/humanoid.md).
#
# Why a change of hand: the box has handles on its top and bottom faces only and can stand
# on either; a hand holding the top handle comes from above, so it cannot put the box down
# upside down. The left hand picks the box by its top, turns it over in the air, the right
# hand takes it by the (now upward) bottom face, the left lets go, the right puts it down.
#
# World frame: on the ground between the feet, x forward, z up.
version: 1
name: talos_box_flip
description: TALOS standing in front of a table turns a 6 x 6 x 12 cm box upside down, changing hands.

robots:
  - name: talos
    urdf: example-robot-data:talos_data/robots/talos_reduced_box.urdf
    srdf: example-robot-data:talos_data/srdf/talos.srdf
    base: floating
    feet: [left_sole_link, right_sole_link]
    # The half-sitting base height: both soles at z = 0 (the SRDF posture, ankle roll 0 instead of its
    # -0.0017 rad, which tilts the soles).
    base_pose: {position: [0, 0, 1.01927]}
    # Quasi-static balance holds for slow motions only: a base accelerating at a moves the zero-moment
    # point a·h/g (h ~ 0.9 m) away from the CoM's projection; 0.3 m/s² keeps that under 3 cm.
    acceleration_limit: 0.3
    velocity_scale: 0.5
    # Grippers open during planning. The head camera looks down at the table where the hands work:
    # head_1 (pitch) 0.7 rad down, head_2 (yaw) 0, and the torso's yaw (torso_1) locked at 0 so that
    # the table stays in front of the head (a torso turned 0.8 rad, as the planner drew it, put the box
    # out of the image). The visual servoing of the approaches needs the box in view (docs/humanoid.md).
    locked_joints: {gripper_left_joint: -0.5, gripper_right_joint: -0.5, head_1_joint: 0.7,
                    head_2_joint: 0.0, torso_1_joint: 0.0}
    grippers:
      - name: left_gripper
        link: gripper_left_base_link
        # Between the fingertips, z out of the hand along the fingers, closing along y.
        pose: {position: [0, 0, -0.14], orientation: [1, 0, 0, 0]}
        clearance: 0.05
        bodies: [gripper_left_base_link, gripper_left_motor_double_link, gripper_left_inner_double_link,
                 gripper_left_fingertip_1_link, gripper_left_fingertip_2_link,
                 gripper_left_motor_single_link, gripper_left_inner_single_link,
                 gripper_left_fingertip_3_link]
        joints:
          - {joint: gripper_left_joint, open: -0.5, closed: 0.0}
      - name: right_gripper
        link: gripper_right_base_link
        pose: {position: [0, 0, -0.14], orientation: [1, 0, 0, 0]}
        clearance: 0.05
        bodies: [gripper_right_base_link, gripper_right_motor_double_link, gripper_right_inner_double_link,
                 gripper_right_fingertip_1_link, gripper_right_fingertip_2_link,
                 gripper_right_motor_single_link, gripper_right_inner_single_link,
                 gripper_right_fingertip_3_link]
        joints:
          - {joint: gripper_right_joint, open: -0.5, closed: 0.0}
    camera:
      # The head's RGB-D optical frame (z forward, x right, y down: the OpenCV convention), 4 cm ahead:
      # the lens looks out of the head, whose collision hull (coarser than the head) wraps the optical
      # frame's origin up to 3.5 cm ahead of it. A wide 1280 x 960 lens (77 x 62 degrees): the box on the
      # table is 63-67 degrees below the horizon, and its side tags seen obliquely from above must keep
      # 15 px edges (40-50 px here; the 640 x 480 / fx 600 lens saw them at 10-14 px, when in the image).
      name: head_camera
      link: rgbd_optical_frame
      pose: {position: [0, 0, 0.04]}
      intrinsics: {width: 1280, height: 960, fx: 800, fy: 800, cx: 639.5, cy: 479.5}

objects:
  - name: box
    shape: {type: box, size: [0.06, 0.06, 0.12]}
    mass: 0.2
    handles:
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
      - name: bottom
        polygon: [[-0.03, -0.03, -0.06], [-0.03, 0.03, -0.06], [0.03, 0.03, -0.06], [0.03, -0.03, -0.06]]
      - name: top
        polygon: [[-0.03, -0.03, 0.06], [0.03, -0.03, 0.06], [0.03, 0.03, 0.06], [-0.03, 0.03, 0.06]]
    # 5 cm AprilTags, z out of the face: one on the top and bottom faces, two on each side face (its upper
    # and lower halves). The head sees the box from above; the hand holding it by a top or bottom handle
    # hides the top (bottom) face and the half of the side faces next to it, the other half stays in view.
    tags:
      - {id: 10, size: 0.05, pose: {position: [0, 0, 0.06]}}
      - {id: 11, size: 0.05, pose: {position: [0, 0, -0.06], orientation: [1, 0, 0, 0]}}
      - {id: 12, size: 0.05, pose: {position: [0.03, 0, 0.03], orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}}   # +x face
      - {id: 13, size: 0.05, pose: {position: [0.03, 0, -0.03], orientation: [0, 0.7071067811865476, 0, 0.7071067811865476]}}
      - {id: 14, size: 0.05, pose: {position: [-0.03, 0, 0.03], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}   # -x face
      - {id: 15, size: 0.05, pose: {position: [-0.03, 0, -0.03], orientation: [0, -0.7071067811865476, 0, 0.7071067811865476]}}
      - {id: 16, size: 0.05, pose: {position: [0, 0.03, 0.03], orientation: [-0.7071067811865476, 0, 0, 0.7071067811865476]}}   # +y face
      - {id: 17, size: 0.05, pose: {position: [0, 0.03, -0.03], orientation: [-0.7071067811865476, 0, 0, 0.7071067811865476]}}
      - {id: 18, size: 0.05, pose: {position: [0, -0.03, 0.03], orientation: [0.7071067811865476, 0, 0, 0.7071067811865476]}}   # -y face
      - {id: 19, size: 0.05, pose: {position: [0, -0.03, -0.03], orientation: [0.7071067811865476, 0, 0, 0.7071067811865476]}}

environment:
  obstacles:
    - name: table
      # Top at z = 0.75, front edge 0.30 m in front of the feet.
      shape: {type: box, size: [0.4, 0.8, 0.05]}
      pose: {position: [0.5, 0, 0.725]}
      tags:
        - {id: 20, size: 0.04, pose: {position: [-0.1, 0.0, 0.025]}}
        - {id: 21, size: 0.04, pose: {position: [-0.1, 0.25, 0.025]}}
        - {id: 22, size: 0.04, pose: {position: [-0.1, -0.25, 0.025]}}
  contact_surfaces:
    - name: table_top   # normal +z
      polygon: [[0.3, -0.4, 0.75], [0.7, -0.4, 0.75], [0.7, 0.4, 0.75], [0.3, 0.4, 0.75]]

task:
  initial:
    robots:
      talos: {leg_left_3_joint: -0.411354, leg_left_4_joint: 0.859395, leg_left_5_joint: -0.448041,
              leg_left_6_joint: 0.0, leg_right_3_joint: -0.411354, leg_right_4_joint: 0.859395,
              leg_right_5_joint: -0.448041, leg_right_6_joint: 0.0, torso_2_joint: 0.006761,
              arm_left_1_joint: 0.25847, arm_left_2_joint: 0.173046, arm_left_3_joint: -0.0002,
              arm_left_4_joint: -0.525366, arm_left_7_joint: 0.1, arm_right_1_joint: -0.25847,
              arm_right_2_joint: -0.173046, arm_right_3_joint: 0.0002, arm_right_4_joint: -0.525366,
              arm_right_7_joint: 0.1}
    objects:
      box: {pose: {position: [0.42, 0.12, 0.81]}}   # upright on the table, in front of the left hand
  goal:
    objects:
      # Upside down, standing on its top face, in front of the right hand.
      box: {pose: {position: [0.42, -0.12, 0.81], orientation: [1, 0, 0, 0]}}

grasp_rules:
  - grippers: ["talos/(left|right)_gripper"]
    handles: ["box/(top|bottom)_[xy]"]

planner:
  seed: 0
  timeout_s: 60

controller:
  # Visual servoing at 2/s (the tasks' 20/s when measured by kinematics): an error the head camera sees is
  # corrected over half a second, not in one jerk of the arm, which tips the standing robot over (the paper
  # keeps the gain low too, Fig. 9). With the box 1.4 cm off its spec pose, 20/s and 5/s fell, 2/s holds.
  gains: {visual_servoing: 2.0}

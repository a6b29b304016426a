# yaml-language-server: $schema=../../schemas/taskc-spec.schema.json
#
# HPP's benchmark `pyrene-on-the-ground` (humanoid-path-planner/hpp_benchmark,
# future/pyrene-on-the-ground): TALOS (Pyrene, example-robot-data's talos_full_v2) moves from one
# whole-body configuration to another under HPP's sliding stability
# (createSlidingStabilityConstraint): the feet keep their relative pose and may slide together on
# the ground, the centre of mass fixed relative to the left foot. Nothing to manipulate: the task is
# a goal configuration of the robot (joints and base pose), no objects.
#
# The configurations: HPP's script gives q1 and q2 and projects both on the sliding stability whose
# right-hand sides come from the half-sitting posture q0 (`applyConstraints`); the start and the goal
# below are q1 and q2 projected so by taskc's projector (benchmarks/hpp_peer/pyrene_configs.py has
# q0, q1, q2; taskc's right-hand sides then come from this start, which satisfies q0's to 1e-11).
# Base bounds: the script's setJointBounds("root_joint") is x, y in [-3, 3], z in [0, 1]; z goes to
# 1.1 here and in the HPP port: projected, q1's base stands above z = 1 (1.0005 here), and under
# z <= 1 neither taskc's projector nor HPP 9.0.2's (applyConstraints fails) projects q1.
# World frame: HPP's (the ground is z = 0). Lengths in m, angles in rad, quaternions [x, y, z, w].
version: 1
name: hpp_pyrene_on_the_ground
description: >-
  HPP benchmark pyrene-on-the-ground: TALOS moves between two whole-body configurations, its feet
  sliding together on the ground, the centre of mass fixed relative to them.

robots:
  - name: pyrene
    urdf: example-robot-data:talos_data/robots/talos_full_v2.urdf
    srdf: example-robot-data:talos_data/srdf/talos.srdf
    base: floating
    feet: [left_sole_link, right_sole_link]   # the first is the reference foot (HPP: the left ankle)
    balance: sliding
    base_bounds: [[-3, 3], [-3, 3], [0, 1.1]]
    base_pose: {position: [0.461865000504862, 0.76914827399305, 1.00052808984791],
                orientation: [0.0445480301190972, -0.0112952937320804, -0.000545361783098848, 0.998943237592877]}
    # The script's "locked-hands": every gripper joint and both torso joints at their q0 values.
    locked_joints: {gripper_left_inner_double_joint: 0, gripper_left_fingertip_1_joint: 0,
                    gripper_left_fingertip_2_joint: 0, gripper_left_inner_single_joint: 0,
                    gripper_left_fingertip_3_joint: 0, gripper_left_joint: 0, gripper_left_motor_single_joint: 0,
                    gripper_right_inner_double_joint: 0, gripper_right_fingertip_1_joint: 0,
                    gripper_right_fingertip_2_joint: 0, gripper_right_inner_single_joint: 0,
                    gripper_right_fingertip_3_joint: 0, gripper_right_joint: 0,
                    gripper_right_motor_single_joint: 0, torso_1_joint: 0, torso_2_joint: 0.006761}

task:
  initial:
    robots:
      pyrene: {leg_left_1_joint: 0.00733061922645635, leg_left_2_joint: -0.0774590474530135,
              leg_left_3_joint: -0.453219582686951, leg_left_4_joint: 0.923222725717509,
              leg_left_5_joint: -0.446829486347949, leg_left_6_joint: -0.0115258814604194,
              leg_right_1_joint: 0.00734960930168501, leg_right_2_joint: -0.0782758603010884,
              leg_right_3_joint: -0.497644204962645, leg_right_4_joint: 1.01558942112295,
              leg_right_5_joint: -0.494770082262483, leg_right_6_joint: -0.010708849227547,
              arm_left_1_joint: 0.240787828256097, arm_left_2_joint: 0.284203911741728,
              arm_left_3_joint: 0.0210508138939974, arm_left_4_joint: -0.597359139401823,
              arm_left_5_joint: -0.00145550522704977, arm_left_6_joint: 0.00665019325402978,
              arm_left_7_joint: 0.0884550941179233, arm_right_1_joint: 1.03906661639789,
              arm_right_2_joint: -0.105515091491031, arm_right_3_joint: -0.0566245092760536,
              arm_right_4_joint: -1.74846530702092, arm_right_5_joint: 0.00224828767002059,
              arm_right_6_joint: 0.00157999369763456, arm_right_7_joint: 0.0710575685446289,
              head_1_joint: -0.000173549715642785, head_2_joint: 0.000191441506331593}
  goal:
    robots:
      pyrene: {leg_left_1_joint: 0.00125028875513538, leg_left_2_joint: -0.0109909361143875,
              leg_left_3_joint: -0.552789190476455, leg_left_4_joint: 0.955041608165203,
              leg_left_5_joint: -0.491101443104716, leg_left_6_joint: -0.0067760721279561,
              leg_right_1_joint: 0.00124936383566494, leg_right_2_joint: -0.0110013180914826,
              leg_right_3_joint: -0.561799758363746, leg_right_4_joint: 0.973418872871543,
              leg_right_5_joint: -0.500468150094008, leg_right_6_joint: -0.00676564903719399,
              arm_left_1_joint: 0.255485185196184, arm_left_2_joint: 0.213374857180426,
              arm_left_3_joint: 0.00634870697494827, arm_left_4_joint: -0.56717842022422,
              arm_left_5_joint: -0.000790419032731589, arm_left_6_joint: 0.00268307838430097,
              arm_left_7_joint: 0.0932834297179593, arm_right_1_joint: -0.501906814199296,
              arm_right_2_joint: -0.77016098098412, arm_right_3_joint: 2.42549265439323,
              arm_right_4_joint: -1.87888777583415, arm_right_5_joint: 0.00192328477495778,
              arm_right_6_joint: 0.00735072738076316, arm_right_7_joint: 0.0695034162622327,
              head_1_joint: -0.00126975827740315, head_2_joint: 4.8427253478493e-05}
    base_poses:
      pyrene: {position: [-0.0379261199821529, 0.245839854197989, 1.00007386890978],
               orientation: [0.00884133771733827, 0.0444164418541683, -0.000593921506464346, 0.998973802307962]}

planner:
  seed: 0
  timeout_s: 60
  # HPP's script projects paths with a Progressive projector of step 0.2 (and validates them
  # continuously, Dichotomy 0). taskc keeps a projected point every 4 validation steps: 0.05 puts
  # them 0.2 apart (20 cm of the fastest body point). It also makes 5 cm the resolution at which
  # nearly touching pairs stop being split (every other pair is certified continuously); taskc
  # check re-tests the plans finer. With the default 0.01, 3 of 10 seeds solve within 60 s on the
  # loaded machine (docs/humanoid.md, "Sliding balance").
  validation_step: 0.05

# Expected issues of each wrong spec of this folder (`<case>.yaml`).
#
# Each case lists every issue `load_spec` must report (no more, no fewer):
# 1-based line and column, dotted path, a fragment of the message and, where
# given, of the hint; severity is "error" unless said otherwise.
# `valid_base.yaml` is the valid spec most cases are one edit away from.

# --- YAML itself
syntax_unclosed_bracket:
  - {line: 17, column: 47, path: "", message: "YAML syntax error: expected ',' or ']'"}
syntax_tab_indent:
  - {line: 12, column: 1, path: "", message: "found character '\\t'", hint: "spaces, not tabs"}
duplicate_key:
  - {line: 13, column: 9, path: "robots[0].grippers[0].clearance", message: "duplicate key `clearance` (first given at line 12)"}
two_documents:
  - {line: 3, column: 1, path: "", message: "expected a single document"}
undefined_alias:
  - {line: 3, column: 9, path: "", message: "undefined alias 'robots'"}
empty_file:
  - {line: 1, column: 1, path: "", message: "the file is empty"}
comments_only:
  - {line: 1, column: 1, path: "", message: "the file is empty"}
top_level_list:
  - {line: 1, column: 1, path: "", message: "a spec must be a mapping", hint: "taskc init"}
scalar_document:
  - {line: 1, column: 1, path: "", message: "got 'just some text'"}

# --- keys and types (the pydantic models)
unknown_key_typo:
  - {line: 12, column: 9, path: "robots[0].grippers[0].clearence", message: "unknown key `clearence`", hint: "did you mean `clearance`?"}
unknown_top_level_key:
  - {line: 45, column: 1, path: "planer", message: "unknown key `planer`", hint: "did you mean `planner`?"}
wrong_type_number:
  - {line: 18, column: 11, path: "objects[0].mass", message: "expected a number, got 'heavy'"}
wrong_type_list:
  - {line: 13, column: 17, path: "robots[0].grippers[0].bodies", message: "expected a list, got 'panda_hand'"}
missing_required_key:   # points at the gripper mapping that lacks `link`
  - {line: 9, column: 9, path: "robots[0].grippers[0].link", message: "missing required key `link`", hint: "robot link the gripper frame"}
missing_name:
  - {line: 16, column: 5, path: "objects[0].name", message: "missing required key `name`"}
unknown_shape_type:
  - {line: 31, column: 21, path: "environment.obstacles[0].shape.type", message: "unknown shape type `cuboid`", hint: "box, cylinder, sphere, mesh"}
missing_shape_type:
  - {line: 31, column: 14, path: "environment.obstacles[0].shape", message: "missing key `type`", hint: "box, cylinder, sphere, mesh"}
vector_too_short:
  - {line: 32, column: 24, path: "environment.obstacles[0].pose.position", message: "expected at least 3 items, got 2", hint: "[x, y, z]"}
negative_clearance:
  - {line: 12, column: 20, path: "robots[0].grippers[0].clearance", message: "must be >= 0, got -0.05"}
bad_name:
  - {line: 16, column: 11, path: "objects[0].name", message: "'my cube' is not a valid name", hint: "letters, digits"}
wrong_version:
  - {line: 2, column: 10, path: "version", message: "expected 1, got 2"}
nan_value:
  - {line: 32, column: 25, path: "environment.obstacles[0].pose.position[0]", message: "expected a finite number, got nan"}
inf_value:
  - {line: 18, column: 11, path: "objects[0].mass", message: "expected a finite number, got inf"}
huge_number:   # 1e400 overflows to infinity
  - {line: 18, column: 11, path: "objects[0].mass", message: "expected a finite number, got inf"}
zero_quaternion:
  - {line: 21, column: 50, path: "objects[0].handles[0].pose.orientation", message: "zero quaternion"}
orientation_and_rpy:
  - {line: 21, column: 15, path: "objects[0].handles[0].pose", message: "either `orientation` or `rpy`, not both"}
urdf_and_shape:
  - {line: 16, column: 5, path: "objects[0]", message: "exactly one of `urdf` or `shape`"}
bool_as_number:   # YAML is typed: no silent `true` -> 1.0
  - {line: 18, column: 11, path: "objects[0].mass", message: "expected a number, got true"}
quoted_number:
  - {line: 12, column: 20, path: "robots[0].grippers[0].clearance", message: "expected a number, got '0.05'"}
several_errors:   # all of a file's errors at once
  - {line: 12, column: 20, path: "robots[0].grippers[0].clearance", message: "expected a number, got 'fast'"}
  - {line: 13, column: 9, path: "robots[0].grippers[0].lnk", message: "unknown key `lnk`", hint: "did you mean `link`?"}

# --- cross-checks: files and URDFs
missing_urdf:
  - {line: 6, column: 11, path: "robots[0].urdf", message: "URDF `models/my_robot.urdf` not found"}
missing_package_urdf:
  - {line: 6, column: 11, path: "robots[0].urdf", message: "searched:"}
missing_mesh:
  - {line: 17, column: 31, path: "objects[0].shape.file", message: "mesh `meshes/cube.stl` not found"}
unknown_link:
  - {line: 10, column: 15, path: "robots[0].grippers[0].link", message: "link `panda_hnd` is not in the URDF", hint: "did you mean `panda_hand`?"}
unknown_joint:
  - {line: 7, column: 48, path: "robots[0].locked_joints.panda_finger_joint3", message: "joint `panda_finger_joint3` is not in the URDF"}
fixed_joint_value:
  - {line: 39, column: 15, path: "task.initial.robots.panda.panda_joint8", message: "`panda_joint8` is fixed"}
joint_out_of_limits:
  - {line: 39, column: 49, path: "task.initial.robots.panda.panda_joint4", message: "0.5 is outside the limits of joint `panda_joint4` [-3.1416, 0]"}
finger_value_out_of_limits:
  - {line: 14, column: 48, path: "robots[0].grippers[0].joints[0].open", message: "0.08 is outside the limits"}

# --- cross-checks: names and references
duplicate_handle_names:
  - {line: 23, column: 15, path: "objects[0].handles[1].name", message: "duplicate handle name `top`"}
duplicate_body_names:
  - {line: 30, column: 13, path: "environment.obstacles[0].name", message: "duplicate name `cube`", hint: "objects[0]"}
duplicate_tag_ids:
  - {line: 28, column: 14, path: "objects[0].tags[1].id", message: "tag id 0 is already used"}
unknown_robot_in_task:
  - {line: 39, column: 7, path: "task.initial.robots.pand", message: "no robot is named `pand`", hint: "did you mean `panda`?"}
unknown_object_in_goal:
  - {line: 44, column: 7, path: "task.goal.objects.cub", message: "no object is named `cub`", hint: "did you mean `cube`?"}
missing_initial_pose:
  - {line: 38, column: 5, path: "task.initial.objects", message: "object `cube` has no initial pose"}
bad_regex:
  - {line: 46, column: 16, path: "grasp_rules[0].grippers[0]", message: "invalid regular expression 'panda/(gripper'"}
regex_matches_nothing:
  - {line: 47, column: 15, path: "grasp_rules[0].handles[0]", message: "pattern 'cube/side' matches no handle", hint: "cube/top"}

# --- cross-checks: geometry
nonconvex_polygon:
  - {line: 35, column: 16, path: "environment.contact_surfaces[0].polygon", message: "not convex"}
nonplanar_polygon:
  - {line: 35, column: 16, path: "environment.contact_surfaces[0].polygon", message: "not planar"}
degenerate_polygon:
  - {line: 35, column: 16, path: "environment.contact_surfaces[0].polygon", message: "degenerate"}
nonunit_quaternion:   # a warning only: the spec loads, normalized
  - {line: 21, column: 50, path: "objects[0].handles[0].pose.orientation", message: "norm 2, not 1", severity: warning}

valid_base: []
missing_urdf_mesh:
  - {line: 6, column: 11, path: "robots[0].urdf", message: "mesh `meshes/hand.stl` of link `hand` in two_link_missing_mesh.urdf not found", hint: "package_dirs"}
ordinary_aliases: []   # anchors, aliases and a merge key as people write them: valid
alias_bomb:   # 9 anchors of 9 aliases each: refused at the alias past the budget, before expanding
  - {line: 53, column: 8, path: "", message: "alias `*d` makes aliases repeat more than 10000 nodes", hint: "write the repeated entries out"}
alias_cycle:
  - {line: 5, column: 5, path: "", message: "alias `*loop` refers to a node that contains it", hint: "a spec is a tree"}

# --- cross-checks: grasps and reach
rules_forbid_every_grasp:   # at the handle; the message names the rule and its line
  - {line: 20, column: 9, path: "objects[0].handles[0]", message: "no gripper may grasp handle `cube/top`: grasp_rules[1] (line 48) forbids it", hint: "allow it in a later rule"}
goal_out_of_reach:   # the Panda's URDF chain + gripper offset: 1.42 m at most
  - {line: 44, column: 31, path: "task.goal.objects.cube.pose.position", message: "object `cube` at [2, 0.15, 0.025] (goal pose) is out of reach of every gripper allowed to grasp it: 2.01 m from robot `panda`'s base, which reaches at most 1.42 m", hint: "base_pose"}

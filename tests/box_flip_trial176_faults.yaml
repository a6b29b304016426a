{
 "version": 1,
 "faults": [
  {
   "type": "object_pose_error",
   "object": "box",
   "offset_m": [
    0.00013440009946960214,
    -6.0938674781017275e-05,
    0.0
   ],
   "rotation_deg": [
    0.0,
    0.0,
    4.555527882764542
   ]
  },
  {
   "type": "slip",
   "object": "box",
   "after": "first_grasp",
   "offset_m": [
    0.0015045745390471388,
    0.0,
    0.0
   ],
   "rotation_deg": [
    0.0,
    -9.692825321651949,
    0.0
   ]
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint1",
   "offset_rad": -0.01253663446658423
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint2",
   "offset_rad": 0.0024491331133808126
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint3",
   "offset_rad": -0.0015893724889989547
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint4",
   "offset_rad": -0.006928225948524085
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint5",
   "offset_rad": 0.011945243114661401
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint6",
   "offset_rad": -0.015242889646164538
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint7",
   "offset_rad": 0.014283913629947947
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint1",
   "offset_rad": -0.01469417995258888
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint2",
   "offset_rad": -0.018300306422981916
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint3",
   "offset_rad": -0.009828217544095809
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint4",
   "offset_rad": 0.015056443629656708
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint5",
   "offset_rad": -0.013654010551818039
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint6",
   "offset_rad": 0.019275409015386897
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint7",
   "offset_rad": 0.00699381617592997
  },
  {
   "type": "vision_noise",
   "position_m": 0.0018791000723192538,
   "angle_deg": 0.37443484834972607
  },
  {
   "type": "vision_latency",
   "latency_s": 0.0396726070007869
  },
  {
   "type": "vision_dropout",
   "probability": 0.05798235083278314
  }
 ]
}
